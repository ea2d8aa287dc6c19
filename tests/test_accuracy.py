"""bridges.paper.accuracy: the measurements behind notebooks/accuracy_cost.py, on tiny inputs."""

import csv

import numpy as np
import pytest

import bridges as br
from bridges.datasets import jittered_fcc
from bridges.paper import accuracy


def test_write_csv_round_trips_floats(tmp_path):
    rows = [{"x": 0.1 + 0.2, "name": "a", "default": True}, {"x": 1e-300, "name": "b",
                                                              "default": False}]
    accuracy.write_csv(rows, tmp_path / "rows.csv")
    with open(tmp_path / "rows.csv", newline="") as handle:
        back = list(csv.DictReader(handle))
    assert [float(r["x"]) for r in back] == [0.1 + 0.2, 1e-300]
    assert [r["default"] for r in back] == ["True", "False"]
    with pytest.raises(ValueError, match="no rows"):
        accuracy.write_csv([], tmp_path / "empty.csv")


def test_fit_methods_recover_known_laws():
    rows = accuracy.fit_methods(0.5, 2.5, bridges=400, repeats=20, boot_sizes=[20])
    by = {(r["law"], r["method"]): r for r in rows}
    for law in ("alpha", "tau"):
        mle = by[law, "mle"]
        assert mle["default"] and abs(mle["bias"]) < 3 * mle["spread"] / np.sqrt(20) + 0.01
        assert mle["cpu_seconds"] > 0
    assert by["alpha", "lsq"]["bias"] < 0 < by["alpha", "bootstrap"]["spread"]


def test_contact_tolerance_sweep_filters_one_search():
    packings = [jittered_fcc((3, 3, 3), 0.05, seed) for seed in (1, 2)]
    rows = accuracy.contact_tolerance(packings, [0.01, 0.02, 0.05], reference=0.02)
    assert [r["tol"] for r in rows] == [0.01, 0.02, 0.05]
    assert [r["default"] for r in rows] == [False, True, False]
    assert np.all(np.diff([r["Z"] for r in rows]) > 0)
    direct = br.find_bridges(packings[0], tol=0.05)
    second = br.find_bridges(packings[1], tol=0.05)
    assert rows[-1]["linear"] == direct.n_linear + second.n_linear


def test_partial_volume_models_against_exact():
    rows = {r["model"]: r for r in accuracy.partial_volume_cost(radius_voxels=3.0, grains=2)}
    assert rows["exact"]["rms_error"] == 0.0 and rows["analytic"]["default"]
    assert rows["supersampled 8^3"]["rms_error"] < rows["supersampled 2^3"]["rms_error"]


def test_plain_watershed_finds_a_separated_pair(pair_scan):
    volume, _ = pair_scan
    found = accuracy.plain_watershed(np.asarray(volume), 1.0, (-7.0, -7.0, -7.0),
                                     min_distance=3)
    assert len(found.packing) == 2


def test_configurations_cost_extrapolates_to_the_paper():
    rng = np.random.default_rng(3)
    tables = []
    for _ in range(6):
        sizes = np.r_[1 + rng.geometric(0.4, size=40), rng.integers(7, 20, size=8)]
        kinds = ["linear"] * 40 + ["complex"] * 8
        tables.append(br.BridgeTable({
            "size": sizes, "kind": kinds, "base_extension": np.ones(48),
            "theta": np.ones(48), "end_to_end": np.sqrt(sizes - 1.0) + rng.random(48),
            "n_base": sizes + 2, "members": [tuple(range(s)) for s in sizes],
            "base": [tuple(range(100, 102 + s)) for s in sizes]}))
    rows = accuracy.configurations_cost(tables, 2.0, 2, [2, 6], n_boot=50)
    assert [r["configurations"] for r in rows] == [2, 6, 200]
    assert rows[-1]["extrapolated"] and rows[-1]["default"] and rows[-1]["cpu_seconds"] == 200
    np.testing.assert_allclose(rows[-1]["alpha_stderr"],
                               rows[1]["alpha_stderr"] * np.sqrt(6 / 200))
