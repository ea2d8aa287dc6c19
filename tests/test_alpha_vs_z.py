"""α against Z across generators (bridges.paper.alpha_vs_z), the DEM deck and its dumps."""

import math
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

import bridges as br
from bridges import plot
from bridges.paper import alpha_vs_z as avz
from bridges.paper import fidelity

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
DECK = ROOT / "scripts" / "lammps" / "pour.in"
TOLS = (1e-3, 1e-2, 5e-2)


@pytest.fixture(scope="module")
def shaken():
    return br.simulate(n=150, amplitude=0.05, cycles=3, seed=3,
                       settings=br.ShakeSettings(box=(5.0, 5.0)))


def _measured(rng, tolerances=TOLS, per=300):
    """Synthetic measurements: linear sizes geometric with α growing with the tolerance."""
    out = {}
    for k, tol in enumerate(tolerances):
        alpha = 0.5 + 0.3 * k
        sizes = 1 + rng.geometric(1 - math.exp(-alpha), per)
        out[tol] = avz.Measured(sizes, np.ones(per, bool), 4.5 + k + rng.normal(0, 0.01),
                                0.8 - 0.1 * k, 0.1, 0.0, 0.59)
    return out


# --------------------------------------------------------------------------- branch share
def test_branch_share_counts_members_with_three_mutual_partners():
    # a star: grain 0 mutual with 1, 2 and 3; grain 4 in no bridge
    star = SimpleNamespace(label=np.array([0, 0, 0, 0, -1]),
                           mutual_edges=np.array([[0, 1], [0, 2], [0, 3]]))
    assert avz.branch_share(star) == 0.25
    empty = SimpleNamespace(label=np.full(3, -1), mutual_edges=np.zeros((0, 2), int))
    assert math.isnan(avz.branch_share(empty))


def test_branch_share_of_a_real_packing_matches_the_backbone_degrees(shaken):
    bs = br.find_bridges(shaken, tol=1e-3)
    degrees = [np.bincount(b.backbone.ravel(), minlength=len(shaken))[b.members] for b in bs]
    expected = np.mean(np.concatenate(degrees) == 3)
    assert avz.branch_share(bs) == pytest.approx(expected)
    # a path has no branch node: the share is 0 exactly when every bridge is a simple path
    assert (avz.branch_share(bs) == 0) == all(b.kind == "linear" for b in bs)


# -------------------------------------------------------------------------------- measure
def test_measure_agrees_with_find_bridges_at_each_tolerance(shaken):
    found = avz.measure(shaken, tolerances=(1e-2, 1e-3))
    assert list(found) == [1e-3, 1e-2]  # increasing
    for tol, m in found.items():
        bs = br.find_bridges(shaken, tol=tol)
        assert np.array_equal(m.sizes, bs.sizes) and np.array_equal(m.linear, bs.linear)
        assert m.fraction_in_bridges == bs.fraction_in_bridges
        mobile = ~shaken.fixed
        expected = br.contact_network(shaken, tol=tol).coordination()[mobile].mean()
        assert m.z == pytest.approx(expected)
        assert m.unsupported == bs.n_unsupported / bs.n_mobile
    assert found[1e-2].z > found[1e-3].z


def test_measure_refuses_bad_input(shaken):
    with pytest.raises(TypeError, match="Packing"):
        avz.measure(np.zeros((3, 3)), tolerances=TOLS)
    with pytest.raises(ValueError, match="at least one"):
        avz.measure(shaken, tolerances=())
    with pytest.raises(ValueError):
        avz.measure(shaken, tolerances=(-1.0,))


def test_measure_all_caches_per_key_and_reads_nothing_on_a_hit(tmp_path, shaken):
    calls = []

    def loader():
        calls.append(1)
        return shaken

    first = avz.measure_all([("k1", loader)], tolerances=TOLS, cache=tmp_path)
    again = avz.measure_all([("k1", loader)], tolerances=TOLS, cache=tmp_path)
    assert len(calls) == 1 and len(list((tmp_path / "alpha_vs_z").glob("*.npz"))) == 1
    for tol in TOLS:
        a, b = first[0][tol], again[0][tol]
        assert np.array_equal(a.sizes, b.sizes) and np.array_equal(a.linear, b.linear)
        np.testing.assert_equal([a.z, a.fraction_in_bridges, a.unsupported, a.phi,
                                 a.branch_share], [b.z, b.fraction_in_bridges, b.unsupported,
                                                   b.phi, b.branch_share])  # NaN == NaN
    # other tolerances are another entry; no cache stores nothing
    avz.measure_all([("k1", loader)], tolerances=(1e-3,), cache=tmp_path)
    avz.measure_all([("k1", shaken)], tolerances=TOLS, cache=None)
    assert len(calls) == 2 and len(list((tmp_path / "alpha_vs_z").glob("*.npz"))) == 2


# --------------------------------------------------------------------------------- series
def test_series_pools_packings_with_the_recipe(rng):
    measured = [_measured(rng) for _ in range(4)]
    rows = avz.series("synthetic", "k", measured, n_boot=50)
    assert [r["tol"] for r in rows] == list(TOLS)
    assert all(tuple(r) == avz.COLUMNS for r in rows)
    for k, row in enumerate(rows):
        tables = [m[row["tol"]].table() for m in measured]
        assert row["alpha"] == pytest.approx(br.recipe.alpha(tables).value)
        assert row["alpha"] == pytest.approx(0.5 + 0.3 * k, abs=0.1)
        assert row["alpha_err"] > 0 and row["packings"] == 4
        assert row["z"] == pytest.approx(np.mean([m[row["tol"]].z for m in measured]))
        assert row["fraction_in_bridges"] == pytest.approx(0.8 - 0.1 * k)
    # too few bridges of n >= 7 for τ at the largest α: NaN with the reason in the note
    assert all(math.isfinite(r["tau"]) or "tau" in r["note"] for r in rows)


def test_series_refuses_no_packing_or_mixed_tolerances(rng):
    with pytest.raises(ValueError, match="no packing"):
        avz.series("g", "k", [])
    with pytest.raises(ValueError, match="different tolerances"):
        avz.series("g", "k", [_measured(rng), _measured(rng, tolerances=(1e-3,))])


def test_crossing_interpolates_in_z():
    rows = [{"z": 4.0, "alpha": 0.4}, {"z": 5.0, "alpha": 0.6}, {"z": 6.0, "alpha": 0.9},
            {"z": 7.0, "alpha": math.nan}]
    assert avz.crossing(rows, 0.5) == pytest.approx(4.5)
    assert avz.crossing(rows[::-1], 0.75) == pytest.approx(5.5)
    assert avz.crossing(rows, 0.3) is None
    with pytest.raises(ValueError):
        avz.crossing(rows, 0.5, quantity="nope")


def test_collapse_finds_one_curve_and_each_generator_offset():
    def row(generator, z, alpha, unsupported=0.0):
        return {"generator": generator, "z": z, "alpha": alpha, "alpha_err": 0.01,
                "unsupported": unsupported}

    on_curve = [row("a", z, 0.1 * z * z) for z in (4.0, 5.0, 6.0, 7.0)]
    shifted = [row("b", z, 0.1 * z * z + 0.05) for z in (4.5, 5.5, 6.5)]
    fit = avz.collapse([*on_curve, row("a", 3.0, 9.0, unsupported=0.5)])  # left out
    assert fit["rows"] == 4 and fit["chi2_dof"] == pytest.approx(0, abs=1e-12)
    np.testing.assert_allclose(fit["coefficients"], [0.1, 0, 0], atol=1e-10)
    both = avz.collapse(on_curve + shifted)
    assert both["by_generator"]["b"][1] > 0 > both["by_generator"]["a"][1]
    assert both["chi2_dof"] > 1
    with pytest.raises(ValueError, match="too few"):
        avz.collapse(on_curve[:3])


def test_reach_places_values_among_the_supported_rows_only():
    def row(knob, z, alpha, unsupported=0.0):
        return {"generator": "g", "knob": knob, "tol": 1e-3, "z": z, "alpha": alpha,
                "alpha_err": 0.01, "unsupported": unsupported}

    # α = 0.1 (Z - 2)^2 + 0.5 on the supported rows: lowest 0.6 at Z = 3 (no row there)
    rows = [row("a", z, 0.1 * (z - 2) ** 2 + 0.5) for z in (4.0, 5.0, 6.0)]
    rows += [row("b", z, 0.1 * (z - 2) ** 2 + 0.5) for z in (4.5, 5.5)]
    rows.append(row("a", 2.0, 0.3, unsupported=0.4))     # below every value, unsupported
    text = avz.reach(rows, [0.49, 0.45, 0.49], source="here.csv")
    assert "2 series of 1 generators (g; here.csv)" in text
    assert ("runs from 0.900 ± 0.010 (g, a, tol 0.001, Z = 4.00) to 2.1 over "
            "Z = 4.00..6.00") in text
    assert "the paper's α (0.45, 0.49) lie below every supported row" in text
    assert "χ²/dof = 0.0" in text
    assert "is lowest, 0.5, at Z = 2.00, outside the supported range of Z" in text
    mixed = avz.reach(rows, [0.3, 1.0, 3.0])
    assert ("1 of the paper's α (1) lies within the supported range; 1 of the paper's α "
            "(0.3) lies below every supported row; 1 of the paper's α (3) lies above every "
            "supported row") in mixed
    assert avz.reach([row("a", 2.0, 0.3, unsupported=0.4)], [0.5]) == ""
    with pytest.raises(ValueError, match="targets is empty"):
        avz.reach(rows, [])
    with pytest.raises(ValueError, match="quantity"):
        avz.reach(rows, [0.5], quantity="nu")


def test_csv_round_trip_and_markdown(tmp_path, rng):
    rows = avz.series("synthetic", "k", [_measured(rng) for _ in range(3)], n_boot=30)
    path = avz.write_csv(rows, tmp_path / "a.csv", comment="made by a test")
    assert path.read_text().startswith("# made by a test\n")
    back = avz.read_csv(path)
    assert [r["tol"] for r in back] == list(TOLS) and back[0]["packings"] == 3
    assert back[0]["alpha"] == pytest.approx(rows[0]["alpha"], rel=1e-5)
    text = avz.markdown_table(back)
    assert text.count("\n") == 2 + len(rows) and "| synthetic | k | 0.001 | 3 |" in text
    (tmp_path / "bad.csv").write_text("generator,knob\nx,y\n")
    with pytest.raises(ValueError, match="missing columns"):
        avz.read_csv(tmp_path / "bad.csv")
    note = avz.write_markdown(back, tmp_path / "a.md", reference_alpha=0.6, comment="c")
    body = note.read_text()
    assert body.startswith("<!-- c -->") and "α = 0.6 at Z =" in body
    assert "## One curve?" in body and "too few" in body  # 3 rows: no quadratic
    more = back + avz.series("other", "k", [_measured(rng) for _ in range(3)], n_boot=30)
    body = avz.write_markdown(more, tmp_path / "b.md").read_text()
    assert "a quadratic in Z through the 6 supported rows" in body and "other 3 rows" in body
    assert "smallest α with grains supported" in body


def test_against_z_draws_every_series(rng):
    rows = (avz.series("MC shaking", "default", [_measured(rng) for _ in range(2)], n_boot=20)
            + avz.series("LAMMPS pour", "mu=0.5", [_measured(rng) for _ in range(2)],
                         n_boot=20))
    rows[0]["unsupported"] = 0.5  # drawn hollow
    ax = plot.against_z(rows, reference=(0.49, 0.02, "a reference"))
    assert len(ax.get_legend().get_texts()) == 4
    ax = plot.against_z(rows, quantity="fraction_in_bridges")
    assert ax.get_ylabel() == "fraction in bridges"
    figure = plot.against_z_panels(rows, reference=(0.49, 0.02, "a reference"))
    alpha, tau, fraction = figure.axes
    assert [ax.get_title() for ax in figure.axes] == [
        "α against Z", "τ against Z", "fraction in bridges against Z"]
    # the reference is drawn on the α panel only
    assert "a reference" in _texts(alpha) and "a reference" not in _texts(tau)
    assert fraction.get_ylabel() == "fraction in bridges"


def _texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_collapse_lines_and_the_committed_note(tmp_path, rng):
    # enough bridges of n >= 7 at every tolerance for τ
    rows = [row for generator, knob in (("MC shaking", "default"), ("LAMMPS pour", "mu=0.5"))
            for row in avz.series(generator, knob, [_measured(rng, per=3000) for _ in range(3)],
                                  n_boot=30)]
    alpha, tau = avz.collapse_lines(rows)
    fit = avz.collapse(rows)
    assert alpha.startswith(f"alpha: one quadratic in Z through {fit['rows']} supported rows, "
                            f"chi2/dof {fit['chi2_dof']:.1f}")
    assert alpha.endswith(", ".join(f"{g} {mean:+.3f}"
                                    for g, (_, mean, _) in fit["by_generator"].items()))
    assert tau.startswith("tau: ")
    with pytest.raises(ValueError, match="too few"):
        avz.collapse_lines(rows[:3])
    made = avz.provenance("quick", phi=0.59, n_boot=30, n=500, runs=3, configs=3, every=20,
                          equilibrate=60)
    assert "MC shaking phi 0.59, N=500, 3 runs x 3 configurations, every 20, burn-in 60;" in made
    reference = br.paper.results.Reference("simulation.0.59", "alpha", 0.6, 0.02, "Fig. 3", "")
    csv_file, note = avz.write_note(rows, tmp_path, reference=reference, comment=made)
    assert csv_file == tmp_path / "alpha_vs_z.csv" and note == tmp_path / "alpha_vs_z.md"
    assert avz.read_csv(csv_file)[0]["generator"] == "MC shaking"
    body = note.read_text()
    assert body.startswith(f"<!-- {made} -->")
    assert "The paper's α = 0.6 ± 0.02 (Fig. 3)" in body and "α = 0.6 at Z =" in body


# ----------------------------------------------------------------------------- DEM dumps
def test_dem_packings_read_the_manifest_with_the_package_reader(tmp_path):
    shutil.copy(DATA / "lammps_pour.dump.gz", tmp_path / "pour_a.dump.gz")
    shutil.copy(DATA / "lammps_pour.dump.gz", tmp_path / "tap_a_1.dump.gz")
    (tmp_path / "pours.csv").write_text(
        "# LAMMPS (test)\nfile,state,mu,seed,tap\npour_a.dump.gz,pour,0.5,1,0\n"
        "tap_a_1.dump.gz,tap,0.5,1,1\n")
    groups = avz.dem_packings(tmp_path)
    assert set(groups) == {("pour", 0.5), ("tap", 0.5)}
    (key, loader), = groups[("pour", 0.5)]
    assert key == groups[("tap", 0.5)][0][0]  # same bytes, same key
    assert loader() == br.read_lammps_dump(DATA / "lammps_pour.dump.gz")
    (tmp_path / "tap_a_1.dump.gz").unlink()
    with pytest.raises(FileNotFoundError, match="tap_a_1"):
        avz.dem_packings(tmp_path)
    with pytest.raises(FileNotFoundError, match="manifest"):
        avz.dem_packings(tmp_path / "nowhere")


def test_the_committed_dem_data_are_whole():
    directory = ROOT / "paper" / "data" / "dem"
    if not (directory / "pours.csv").exists():
        pytest.skip("no committed DEM data yet (python scripts/dem_pours.py)")
    groups = avz.dem_packings(directory)
    assert {mu for state, mu in groups if state == "pour"} >= {0.1, 0.3, 0.5}
    _key, loader = groups[("pour", 0.5)][0]
    packing = loader()
    assert len(packing) == 1630 and packing.box == (10.0, 10.0) and packing.floor == 0.0


def test_knob_ensemble_refuses_a_measurement_knob():
    measurement = next(k for k in fidelity.KNOBS if k.group == "measurement")
    with pytest.raises(ValueError, match="simulation knob"):
        fidelity.knob_ensemble(0.59, measurement, n=50, runs=1, configs=1, every=1,
                               equilibrate=1)


@pytest.mark.slow
def test_the_dem_deck_pours_and_taps_a_reduced_bed(tmp_path):
    lmp = shutil.which("lmp") or shutil.which("lmp_serial")
    if lmp is None:
        pytest.skip("LAMMPS (lmp or lmp_serial, Debian's lammps package) is not installed")
    # the deck of paper/data/dem/ at 200 grains in a 5 x 5 box, one tap, a looser rest
    reduced = {"natoms": 200, "L": 5.0, "height": 30.0, "fall_steps": 50000, "ke_max": 1e-6,
               "taps": 1, "mu": 0.3, "seed": 7, "dump": "pour.dump", "tapstem": "tap"}
    command = [lmp, "-in", str(DECK), "-log", "log.lammps", "-screen", "none"]
    for name, value in reduced.items():
        command += ["-var", name, str(value)]
    subprocess.run(command, check=True, cwd=tmp_path, timeout=900)
    log = (tmp_path / "log.lammps").read_text()
    states = [line.split() for line in log.splitlines() if line.startswith("bridges-dem:")]
    assert [s[1] for s in states] == ["pour", "tap1"] and all(s[-1] == "1" for s in states)
    assert all(float(s[5]) < 1e-6 for s in states)
    for name in ("pour.dump", "tap1.dump"):
        packing = br.read_lammps_dump(tmp_path / name)
        assert len(packing) == 200 and packing.box == (5.0, 5.0) and packing.floor == 0.0
        assert np.all(packing.radii == 0.5)
        assert br.overlaps(packing).max_depth < 1e-3  # kn 2e5: overlaps ~1e-5 d
        assert packing.centres[:, 2].min() == pytest.approx(0.5, abs=1e-3)  # on the floor
        found = avz.measure(packing, tolerances=TOLS)
        assert found[1e-3].unsupported < 0.05 and found[1e-3].fraction_in_bridges > 0.3
        assert found[5e-2].z > found[1e-3].z > 4.0
