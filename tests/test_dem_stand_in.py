"""The DEM stand-in for the paper's monodisperse beads (bridges.paper.experiment.POURS) and
the script that pours it (scripts/dem_pours.py)."""

import dataclasses
import gzip
import importlib.util
import shutil

import numpy as np
import pytest

import bridges as br
from bridges import paths
from bridges.paper import alpha_vs_z as avz
from bridges.paper import experiment
from bridges.paper.experiment import BEADS, POURS, SCALES

STAND_IN = POURS["mono-dem"]


def _script():
    spec = importlib.util.spec_from_file_location(
        "dem_pours", paths.ROOT / "scripts" / "dem_pours.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def poured():
    return STAND_IN.packing()


def _box_bounds(path):
    with gzip.open(path, "rt") as handle:
        lines = [next(handle) for _ in range(9)]
    start = next(i for i, line in enumerate(lines) if line.startswith("ITEM: BOX BOUNDS"))
    return [tuple(float(v) for v in line.split()[:2]) for line in lines[start + 1:start + 4]]


def test_the_stand_in_is_the_committed_pour_of_as_many_grains_as_the_beads(poured):
    assert STAND_IN.beads is BEADS["mono"] and STAND_IN.system == "experiment.mono:dem"
    assert len(poured) == BEADS["mono"].count
    (xlo, xhi), (ylo, yhi), (zlo, _) = _box_bounds(STAND_IN.path)
    assert poured.floor == zlo == 0.0  # the floor is the box's lower z, the wall's plane
    assert poured.box == pytest.approx((xhi - xlo, yhi - ylo))
    assert np.all(poured.radii == 0.5)  # the deck pours equal unit spheres
    assert poured.centres[:, 2].min() == pytest.approx(0.5, abs=1e-3)  # on the floor
    # the box keeps the bed of the deck's smaller pours: as many grains per floor area
    witness = avz.dem_packings(experiment.dem_data(), grains=SCALES["paper"].n)
    small = witness[("pour", 0.1)][0][1]()
    assert len(poured) / poured.box[0] ** 2 == pytest.approx(len(small) / small.box[0] ** 2)
    # it is no witness of the alpha(Z) study: those pours keep their own size
    assert all(len(loader()) == SCALES["paper"].n for items in witness.values()
               for _, loader in items[:1])


def test_the_stand_in_friction_is_the_rule_of_the_script():
    script = _script()
    rows, _ = script.read_manifest()
    (row,) = [r for r in rows.values() if int(r["grains"]) == BEADS["mono"].count]
    assert STAND_IN.path.name == row["file"] and row["state"] == "pour"
    assert float(row["mu"]) == script.stand_in_mu(rows, BEADS["mono"].phi)
    assert float(row["box"]) == pytest.approx(script.box_width(BEADS["mono"].count), rel=1e-5)


def test_the_rule_takes_the_friction_of_nearest_mean_phi(monkeypatch):
    script = _script()
    size = script.default_grains()
    rows = {f"{mu}{seed}": {"state": "pour", "grains": size, "mu": mu, "phi": phi}
            for mu, seed, phi in [(0.1, 1, 0.630), (0.1, 2, 0.626), (0.3, 1, 0.615),
                                  (0.3, 2, 0.619)]}
    rows["big"] = {"state": "pour", "grains": 10 * size, "mu": 0.5, "phi": 0.623}
    rows["tap"] = {"state": "tap", "grains": size, "mu": 0.5, "phi": 0.623}
    assert script.stand_in_mu(rows, 0.623) == 0.1  # |0.628 - 0.623| < |0.617 - 0.623|
    assert script.stand_in_mu(rows, 0.620) == 0.3
    with pytest.raises(ValueError, match="no untapped pours"):
        script.stand_in_mu({"big": rows["big"]}, 0.623)
    assert script.box_width(size) == pytest.approx(float(script.deck_defaults()["L"]))
    assert script.box_width(4 * size) == pytest.approx(2 * script.box_width(size))
    assert script.stem(0.1, 1, size) == "mu0.1_seed1"
    assert script.stem(0.1, 1, 4 * size) == f"n{4 * size}_mu0.1_seed1"


def test_the_quick_scale_scans_disjoint_windows_and_the_paper_scale_the_whole_pour(poured):
    quick = SCALES["quick"]
    windows = experiment.pour_windows(STAND_IN, quick)
    assert len(windows) == quick.scans
    for window, side in windows:
        assert window.box is None and window.floor == poured.floor
        assert np.all((window.centres[:, :2] >= 0) & (window.centres[:, :2] < side))
        assert len(window) == pytest.approx(quick.bead_count(BEADS["mono"]), rel=0.1)
    # disjoint: no grain of the pour in two windows (window k starts k / scans along the
    # diagonal, so its grains shifted back are the pour's)
    box = poured.box[0]
    placed = []
    for k, (window, _) in enumerate(windows):
        back = window.centres.copy()
        back[:, :2] = np.mod(back[:, :2] + k * box / quick.scans, box)
        placed.append({tuple(c) for c in np.round(back, 6)})
    pour = {tuple(c) for c in np.round(poured.centres, 6)}
    assert placed[0] <= pour and placed[1] <= pour and not placed[0] & placed[1]
    ((whole, side),) = experiment.pour_windows(STAND_IN, SCALES["paper"])
    assert whole == poured and side == poured.box[0]
    crowded = dataclasses.replace(quick, scans=5)
    with pytest.raises(ValueError, match="do not fit"):
        experiment.pour_windows(STAND_IN, crowded)
    with pytest.raises(ValueError, match="no independent scan"):
        experiment.scans(STAND_IN, quick, independent=True)


def test_the_stand_in_is_a_system_of_the_quick_scale_beside_the_scans(monkeypatch):
    # the imaging is tested elsewhere: here a perfect segmentation, and no shaken beads
    def perfect(truth, scene, key, path):
        return (br.Packing(truth.centres, truth.radii), np.zeros(len(truth), bool),
                scene.grid(truth.centres, truth.radii)[1])

    monkeypatch.setattr(experiment, "_segmented", perfect)
    monkeypatch.setattr(experiment, "BEADS", {})
    found = experiment.systems("quick", tol=1e-3, tol_scan=0.01, which=("experiment",),
                               cache=None)
    assert [s.key for s in found] == ["experiment.mono:dem", "experiment.mono:dem:truth"]
    scan, truth = found
    assert scan.experiment and scan.tol == 0.01 and scan.target == BEADS["mono"].phi
    quick = SCALES["quick"]
    assert len(scan.configurations) == quick.scans * quick.blocks**2
    assert scan.phi == pytest.approx(truth.phi) and 0.55 < scan.phi < 0.66
    assert sum(len(t) for t in truth.configurations) > 0


def test_the_script_refuses_a_stand_in_without_pours_to_choose_from(tmp_path, monkeypatch):
    script = _script()
    monkeypatch.setattr(script, "OUT", tmp_path)
    with pytest.raises(SystemExit):
        script.main(["--stand-in"])


@pytest.mark.slow
def test_the_script_pours_any_grain_count_in_a_box_of_the_same_bed(tmp_path, monkeypatch):
    lmp = shutil.which("lmp") or shutil.which("lmp_serial")
    if lmp is None:
        pytest.skip("LAMMPS (lmp or lmp_serial, Debian's lammps package) is not installed")
    script = _script()
    monkeypatch.setattr(script, "OUT", tmp_path)
    assert script.main(["--grains", "60", "--mu", "0.1", "--seeds", "1", "--taps", "0",
                        "--lmp", lmp]) == 0
    rows, _ = script.read_manifest()
    (row,) = rows.values()
    assert row["file"] == "pour_n60_mu0.1_seed1.dump.gz" and int(row["grains"]) == 60
    packing = br.read_lammps_dump(tmp_path / row["file"])
    assert packing.box[0] == pytest.approx(script.box_width(60))
    assert float(row["box"]) == pytest.approx(packing.box[0], rel=1e-5)
    assert (tmp_path / "README.md").is_file()
