"""The fidelity study: linear rules, the ν recipe, stationarity, the study."""

import math

import numpy as np
import pytest

import bridges as br
from bridges import fits
from bridges.paper import fidelity
from bridges.shaking import stationarity


# ------------------------------------------------------------------------ linear rules
def _chain_packing():
    """Two grains resting on each other and on four fixed grains (a linear dimer)."""
    h = np.sqrt(0.5)
    centres = [[0, 0, h], [1, 0, h], [-0.5, -0.5, 0], [-0.5, 0.5, 0],
               [1.5, -0.5, 0], [1.5, 0.5, 0]]
    return br.Packing(centres, 0.5, fixed=[False, False, True, True, True, True])


@pytest.fixture(scope="module")
def shaken():
    return br.simulate(n=300, amplitude=0.05, cycles=3, seed=4,
                       settings=br.ShakeSettings(box=(5.0, 5.0)))


def test_linear_rules_relabel_without_changing_the_bridges(shaken):
    found = {rule: br.find_bridges(shaken, tol=1e-3, linear_rule=rule)
             for rule in ("path", "base", "loops")}
    path, base, loops = found["path"], found["base"], found["loops"]
    for other in (base, loops):
        assert np.array_equal(other.label, path.label)
        assert np.array_equal(other.table()["end_to_end"], path.table()["end_to_end"],
                              equal_nan=True)
    # every simple path is loop-free; "loops" only adds trees
    assert np.all(loops.linear[path.linear])
    assert loops.n_linear >= path.n_linear
    # "base": n + 2 distinct base particles
    table = base.table()
    assert np.array_equal(base.linear, table["n_base"] == table["size"] + 2)
    assert path.linear_rule == "path" and loops.linear_rule == "loops"


def test_linear_rule_default_is_the_path_and_bad_rules_are_refused():
    p = _chain_packing()
    assert [b.kind for b in br.find_bridges(p, tol=1e-6)] == ["linear"]
    assert [b.kind for b in br.find_bridges(p, tol=1e-6, linear_rule="base")] == ["linear"]
    with pytest.raises(ValueError, match="linear_rule"):
        br.find_bridges(p, tol=1e-6, linear_rule="tree")
    with pytest.raises(TypeError, match="linear_rule"):
        br.find_bridges(p, tol=1e-6, linear_rule=1)


# -------------------------------------------------------------------------- ν recipe
def _tables(rng, configurations=20, per=150, nu=0.6):
    tables = []
    for _ in range(configurations):
        size = rng.integers(2, 10, per)
        r = (size - 1.0) ** nu * np.exp(0.15 * rng.standard_normal(per))
        r[size == 2] = 1.0 + 1e-6 * rng.standard_normal(np.sum(size == 2))  # a contact
        tables.append({"size": size, "kind": np.array(["linear"] * per), "end_to_end": r})
    return tables


def test_nu_is_not_pinned_by_the_near_exact_dimer():
    tables = _tables(np.random.default_rng(1))
    moments = br.stats.mean_square(tables, "end_to_end")
    pinned = fits.scaling(moments.links, moments.rms,
                          weights=(moments.rms / moments.rms_err) ** 2, sigma_floor=0)
    honest = fits.nu(tables)
    floored = fits.nu(tables, weighting="counting")
    assert honest.method == "lsq" and floored.method == "wls"
    # the pinned line passes through R_2 = 1 exactly
    assert abs(pinned.params["log_prefactor"]) < 1e-5
    boot = fits.bootstrap(fits.nu, tables, n_boot=100, seed=2)
    assert abs(honest.value - 0.6) < 4 * boot.stderr
    assert floored.params["sigma_floor"] == fits.NU_SIGMA_FLOOR


def test_nu_leaves_out_rare_sizes_and_nan_lengths():
    table = {"size": np.array([2] * 12 + [3] * 12 + [4] * 12 + [5] * 3),
             "kind": np.array(["linear"] * 39),
             "end_to_end": np.array([1.0] * 12 + [1.5] * 12 + [1.9] * 12 + [9.0] * 3)}
    fit = fits.nu(table)
    assert fit.n_used == 3 and fit.n_max == 3  # links 1..3; the size seen 3 times is out
    table["end_to_end"] = table["end_to_end"].copy()
    table["end_to_end"][-1] = np.nan
    assert fits.nu(table).value == fit.value
    with pytest.raises(ValueError, match="at least 3 points"):  # n = 2, 3: two points
        fits.nu(table, n_max=3)


@pytest.mark.parametrize(("call", "error", "match"), [
    (lambda: fits.scaling([1, 2, 3], [1, 2, 3]), TypeError, "weights"),
    (lambda: fits.scaling([1, 2, 3], [1, 2, 3], weights=[1, 1, 1]), ValueError,
     "sigma_floor"),
    (lambda: fits.scaling([1, 2, 3], [1, 2, 3], weights=None, sigma_floor=0.1), ValueError,
     "sigma_floor"),
    (lambda: fits.nu({"size": [2], "kind": ["linear"], "end_to_end": [1.0]},
                     weighting="x"), ValueError, "weighting"),
])
def test_scaling_and_nu_refuse_unsaid_choices(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_sigma_floor_caps_the_weights():
    x = np.array([1.0, 2.0, 4.0, 8.0])
    y = x**0.6 * np.array([1.0, 1.05, 0.97, 1.02])
    pinned = fits.scaling(x, y, weights=[1e12, 1, 1, 1], sigma_floor=0)
    capped = fits.scaling(x, y, weights=[1e12, 1, 1, 1], sigma_floor=1.0)
    plain = fits.scaling(x, y, weights=[1, 1, 1, 1], sigma_floor=0)
    assert capped.value == pytest.approx(plain.value)
    assert pinned.value != pytest.approx(plain.value)


# ----------------------------------------------------------------------- stationarity
def test_stationarity_finds_the_end_of_a_transient():
    cycles = np.arange(0, 600, 5)
    rng = np.random.default_rng(3)
    phi = 0.6 - 0.05 * np.exp(-cycles / 50) + 0.001 * rng.standard_normal((4, len(cycles)))
    result = stationarity(cycles, phi)
    assert 100 <= result.burn_in <= 350
    assert result.reached_before(400) and not result.reached_before(50)
    assert result.steady_phi == pytest.approx(0.6, abs=0.002)


def test_stationarity_refuses_a_series_still_drifting():
    cycles = np.arange(0, 300, 5)
    phi = 0.55 + 1e-4 * cycles + 1e-4 * np.random.default_rng(0).standard_normal(len(cycles))
    result = stationarity(cycles, phi)
    assert result.burn_in is None and math.isnan(result.steady_phi)
    assert not result.reached_before(300)


def test_stationarity_checks_its_input():
    with pytest.raises(ValueError, match="increasing"):
        stationarity(np.array([0, 5, 5, 10]), [1.0, 1.0, 1.0, 1.0], min_points=4)
    with pytest.raises(ValueError, match="shape"):
        stationarity(np.arange(5), np.ones(4))


# ------------------------------------------------------------------------- the study
def test_knobs_are_unique_and_cover_the_issue():
    keys = [k.key for k in fidelity.KNOBS]
    assert len(keys) == len(set(keys))
    names = {k.name for k in fidelity.KNOBS}
    for wanted in ("contact tol", "triplet rule", "linear rule", "alpha fit", "tau fit",
                   "nu range", "settling steps", "settling eps", "settling scheme",
                   "MC sweeps", "MC step", "MC bias", "protocol", "burn-in", "system size",
                   "box aspect", "base roughness", "polydispersity", "supports"):
        assert wanted in names
    with pytest.raises(ValueError, match="not both"):
        fidelity.knob("x", "y", tol=1e-2, n=100)
    with pytest.raises(ValueError, match="supports must be one of"):
        fidelity.knob("supports", "settled", supports="settled")


def test_box_keeps_the_paper_bed_height():
    assert fidelity.box_for(1630) == (10.0, 10.0)
    assert fidelity.box_for(6520)[0] == pytest.approx(20.0)


@pytest.mark.slow
def test_study_runs_end_to_end(tmp_path):
    knobs = [k for k in fidelity.KNOBS if k.key in ("contact tol=0.01", "alpha fit=LSQ every bin",
                                                    "polydispersity=17%")]
    result = fidelity.study(0.59, knobs, n=300, runs=2, configs=2, every=5, equilibrate=15,
                            n_boot=20, executor=br.ensemble.SerialExecutor(), cache=tmp_path)
    assert [r["knob"] for r in result.rows] == ["default", "contact tol", "alpha fit",
                                                "polydispersity"]
    # a measurement knob on the same configurations: the fraction is paired, exact zero
    assert result.rows[2]["d_fraction"] == 0.0
    assert result.rows[1]["z"] > result.default["z"]
    assert result.to_csv(tmp_path / "t.csv").read_text().count("\n") == 5
    assert result.effects_csv(tmp_path / "e.csv").is_file()
    names = {h.quantity for h in result.headlines("fidelity", "quick")}
    assert {"alpha", "tau", "nu", "fraction_in_bridges", "linear_share_n10"} <= names


@pytest.mark.slow
def test_a_failing_simulation_knob_is_reported_not_fatal(tmp_path, monkeypatch):
    run = br.ensemble.run

    def failing(*args, polydispersity=0.0, **kwargs):
        if polydispersity:
            raise RuntimeError("ensemble task ... failed (ValueError: overlaps)")
        return run(*args, polydispersity=polydispersity, **kwargs)

    monkeypatch.setattr(fidelity.ensemble, "run", failing)
    knobs = [k for k in fidelity.KNOBS if k.key == "polydispersity=17%"]
    result = fidelity.study(0.59, knobs, n=300, runs=2, configs=2, every=5, equilibrate=15,
                            n_boot=20, executor=br.ensemble.SerialExecutor(), cache=tmp_path)
    failed = result.rows[1]
    assert failed["failed"].endswith("(ValueError: overlaps)") and failed["configurations"] == 0
    assert math.isnan(failed["d_alpha"])
    assert not any(e["knob"] == "polydispersity" for e in result.effects())
    assert fidelity.read_rows(result.to_csv(tmp_path / "t.csv"))[1]["failed"] == failed["failed"]


def _constructed_study():
    """A FidelityStudy from hand-made rows: the default and two knobs."""
    def row(group, name, value, shift):
        out = {"group": group, "knob": name, "value": value, "configurations": 4,
               "failed": ""}
        for q in fidelity.QUANTITIES:
            out[q], out[f"{q}_err"] = 0.5 + shift, 0.01
            out[f"d_{q}"], out[f"d_{q}_err"] = shift, (0.0 if group == "default" else 0.02)
        return out

    failed = {**row("simulation", "base roughness", "base d=2", math.nan),
              "configurations": 0, "failed": "ensemble task ... failed (overlaps)"}
    rows = (row("default", "default", "", 0.0), row("measurement", "contact tol", "0.01", 0.1),
            row("simulation", "settling scheme", "layered 2 d", -0.3), failed)
    burn = stationarity(np.arange(0, 100, 5), np.full(20, 0.59))
    return fidelity.FidelityStudy(0.59, rows, burn, {})


def test_the_knob_table_and_effects_files(tmp_path):
    study = _constructed_study()
    text = study.markdown(["alpha", "fraction"])
    lines = text.splitlines()
    assert lines[0] == ("| knob (default: values; others: Δ) | configurations | α | "
                        "fraction in bridges |")
    assert lines[2] == "| **default** | 4 | 0.500 ± 0.010 | 0.500 ± 0.010 |"
    assert lines[4] == "| settling scheme: layered 2 d | 4 | -0.300 ± 0.020 | -0.300 ± 0.020 |"
    # a knob whose simulation failed is listed, with why, and has no effects
    assert lines[5] == "| base roughness: base d=2 | 0 | failed | failed |"
    assert lines[-1] == "- base roughness: base d=2: ensemble task ... failed (overlaps)"
    with pytest.raises(ValueError, match="quantity"):
        study.markdown(["beta"])
    # the effects file names the quantities as the results table does, largest first
    effects = br.paper.results.read_effects(study.effects_csv(tmp_path / "effects.csv"))
    assert [e.label for e in effects if e.quantity == "fraction_in_bridges"] == [
        "settling scheme layered 2 d", "contact tol 0.01"]
    written = study.to_csv(tmp_path / "table.csv", comment="made by a test\nsecond line")
    assert written.read_text().startswith("# made by a test\n# second line\ngroup,knob,")
    # the CSV reads back into the same table
    assert fidelity.markdown_table(fidelity.read_rows(written)) == study.markdown()
    page = study.write_markdown(tmp_path / "t.md", comment="made by a test").read_text()
    assert page == "<!-- made by a test -->\n\n" + study.markdown()


def test_layered_settling_is_a_knob():
    (layered,) = [k for k in fidelity.KNOBS if k.key == "settling scheme=layered 2 d"]
    assert dict(layered.simulation.settings) == {"settling": "layered", "settling_layer": 2.0}


def test_a_kept_study_is_read_back_and_never_run_again(tmp_path, monkeypatch):
    made = _constructed_study()
    study = fidelity.FidelityStudy(made.phi, made.rows, made.burn_in,
                                   {"n": 300, "runs": 2, "configs": 2, "every": 5,
                                    "equilibrate": 15, "seed": 0, "n_boot": 20})
    files = study.write(tmp_path, comment="made by a test")
    assert sorted(f.name for f in files) == ["fidelity_effects.csv", "fidelity_study.json",
                                             "fidelity_table.csv", "fidelity_table.md"]
    back = fidelity.read_study(tmp_path)
    assert back.markdown() == study.markdown() and back.parameters == study.parameters
    assert math.isnan(back.rows[3]["alpha"]) and back.rows[3]["failed"] == made.rows[3]["failed"]
    assert back.burn_in.burn_in == study.burn_in.burn_in
    np.testing.assert_array_equal(back.burn_in.phi, study.burn_in.phi)
    knobs = [fidelity.knob("contact tol", "0.01", tol=0.01),
             fidelity.knob("settling scheme", "layered 2 d",
                           settings=(("settling", "layered"), ("settling_layer", 2.0))),
             fidelity.knob("base roughness", "base d=2", settings=(("base_diameter", 2.0),))]

    def refuse(*args, **kwargs):
        raise AssertionError("ran a study that is kept")

    monkeypatch.setattr(fidelity, "study", refuse)
    kept, how = fidelity.kept_study(tmp_path, 0.59, knobs, n=300, runs=2, configs=2, every=5,
                                    equilibrate=15, n_boot=20, executor=None)
    assert kept is not None and "not run again" in how
    # another φ, other knobs or other parameters are another study
    assert fidelity.committed_study(tmp_path, 0.60, knobs) is None
    assert fidelity.committed_study(tmp_path, 0.59, knobs[:2]) is None
    assert fidelity.committed_study(tmp_path, 0.59, knobs, runs=3) is None
    assert fidelity.committed_study(tmp_path / "none", 0.59, knobs) is None
    left_out, how = fidelity.kept_study(tmp_path, 0.59, knobs, compute=False, n=300, runs=3)
    assert left_out is None and "left out" in how


# ------------------------------------------------------------------------- the report
def test_a_report_shakes_the_simulation_knobs_asked_for_and_every_measurement_knob():
    assert fidelity.chosen_knobs("all") == fidelity.KNOBS
    chosen = fidelity.chosen_knobs(["protocol=weak MC phase", "polydispersity=17%"])
    measured = [k for k in fidelity.KNOBS if k.group == "measurement"]
    assert [k for k in chosen if k.group == "measurement"] == measured
    assert [k.key for k in chosen if k.group == "simulation"] == ["protocol=weak MC phase",
                                                                 "polydispersity=17%"]
    # a measurement knob costs no simulation: it is no simulation knob to ask for
    for wrong in ("MC branch=none", measured[0].key):
        with pytest.raises(ValueError, match="no simulation knob"):
            fidelity.chosen_knobs([wrong])


def test_the_expected_time_scales_each_ensemble_by_its_burn_in_and_size():
    protocol = {"n": 500, "runs": 3, "configs": 3, "every": 20, "equilibrate": 60}
    measured = fidelity.chosen_knobs([])
    # the default alone: 3 runs x (60 + 2 x 20) cycles
    assert fidelity.expected_time(measured, 0.6, 2, **protocol) == (
        f"{len(measured)} knobs (0 simulation); expected about 2 min from an empty cache "
        "(300 grain-scaled cycles)")
    longer = fidelity.chosen_knobs(["burn-in=x2", "system size=N=1630"])
    # + 3 x (120 + 40) for the burn-in, + 300 x 1630 / 500 for the system size
    assert fidelity.expected_time(longer, 0.6, 2, **protocol).endswith(
        "(1758 grain-scaled cycles)")


def test_provenance_names_the_notebook_the_protocol_and_the_knobs():
    made = fidelity.provenance("quick", ["protocol=weak MC phase"], phi=0.59, n_boot=100,
                               n=500, runs=3, configs=3, every=20, equilibrate=60)
    assert made == ("generated by notebooks/fidelity.py (bridges.paper.fidelity.study) at "
                    "scale quick: phi 0.59, N=500, 3 runs x 3 configurations, every 20, "
                    "burn-in 60, 100 bootstrap resamples; knobs: ['protocol=weak MC phase']")


def test_the_report_lines_of_a_study():
    made = _constructed_study()
    study = fidelity.FidelityStudy(made.phi, made.rows, made.burn_in, {"equilibrate": 60})
    assert fidelity.default_text(study) == (
        "default at target φ 0.59: measured φ 0.5000 ± 0.0100, 4 configurations")
    burn_in, *calibration = fidelity.burn_in_lines(study)
    assert burn_in.startswith("burn-in by the stationarity test: ")
    assert "(kept from 60)" in burn_in and "reached before the first kept configuration: " \
        f"{study.burn_in.reached_before(60)}" in burn_in
    # the monodisperse rows of the calibration, with or without a study
    table = br.shaking.calibration_table()
    assert len(calibration) == int(np.sum(table["diameter_sd"] == 0)) > 0
    assert fidelity.burn_in_lines(None) == calibration
    assert calibration[0].startswith(f"calibration row A={table['amplitude'][0]:g}, ")
    # the largest effects by quantity: the layered scheme (-0.3) before the tolerance (+0.1)
    alpha, fraction = fidelity.largest_effects(study, ["alpha", "fraction"], top=1)
    assert alpha == f"{'α':<24}settling scheme layered 2 d: -0.300 ± 0.020"
    assert fraction.startswith("fraction in bridges")
    assert len(fidelity.largest_effects(study)) == len(fidelity.TABLE_QUANTITIES)
    ours, tol = fidelity.beside_sources(study)
    assert ours == ("ours: fraction in bridges 0.500 ± 0.010 at Z = 0.50 (tol 1e-3); "
                    f"p = e^-α = {math.exp(-0.5):.3f}; ν = 0.500 ± 0.010")
    assert tol == f"  tol   0.01: Z = 0.60, fraction 0.600, p = e^-α = {math.exp(-0.6):.3f}"


def test_a_branch_that_cannot_reach_phi_is_a_row_not_a_crash(tmp_path):
    # the weak MC phase saturates far below 0.62 from fresh deposits
    knobs = [fidelity.knob("protocol", "weak MC phase", branch=1)]
    result = fidelity.study(0.62, knobs, n=300, runs=1, configs=1, every=2, equilibrate=2,
                            n_boot=5, executor=br.ensemble.SerialExecutor(), cache=tmp_path)
    unreachable = result.rows[1]
    assert unreachable["failed"].startswith("not reachable: phi = 0.62 is outside branch 1")
    assert unreachable["configurations"] == 0 and math.isnan(unreachable["alpha"])


# ------------------------------------------------------------------- recorded supports
SUPPORTS_KNOB = "supports=recorded by the settling"


def test_the_supports_knob_is_a_measurement_of_every_report():
    (recorded,) = [k for k in fidelity.KNOBS if k.key == SUPPORTS_KNOB]
    assert recorded.group == "measurement" and recorded.measurement.supports == "recorded"
    assert recorded in fidelity.chosen_knobs("all") and recorded in fidelity.chosen_knobs([])


def test_the_supports_knob_analyses_the_recorded_triplets_of_the_defaults_states(tmp_path):
    (recorded,) = [k for k in fidelity.KNOBS if k.key == SUPPORTS_KNOB]
    protocol = {"n": 300, "runs": 2, "configs": 2, "every": 2, "equilibrate": 2}
    serial = br.ensemble.SerialExecutor()
    result = fidelity.study(0.59, [recorded], **protocol, n_boot=10, executor=serial,
                            cache=tmp_path)
    default, row = result.rows
    assert (row["group"], row["knob"], row["value"]) == ("measurement", "supports",
                                                         "recorded by the settling")
    # the default's very states, so the same contacts: Z and φ move by an exact zero
    assert row["configurations"] == default["configurations"] == 4
    assert row["d_z"] == 0.0 and row["d_phi"] == 0.0 and row["d_z_err"] == 0.0
    # the default was shaken with the record, the plain ensemble's states: both are cached
    shaken = fidelity.knob_ensemble(0.59, None, **protocol, record_supports=True,
                                    executor=serial, cache=tmp_path)
    plain = fidelity.knob_ensemble(0.59, None, **protocol, executor=serial, cache=tmp_path)
    assert shaken.computed == plain.computed == 0
    assert [c.key for c in shaken] == [c.key for c in plain]
    # the row is the measure of bridges_from_triplets of the recorded triplets
    records = []
    for configuration in shaken:
        packing = configuration.packing()
        bridges = br.bridges_from_triplets(packing, packing.supports)
        z = br.contact_network(packing, tol=1e-3).coordination()[~packing.fixed].mean()
        records.append((bridges.table(), z, bridges.fraction_in_bridges,
                        packing.packing_fraction(margin=3.0)))
    expected = fidelity.measure(records, fidelity.Measurement())
    for q in fidelity.QUANTITIES:
        assert row[q] == pytest.approx(expected[q], nan_ok=True), q
    assert row["fraction"] != default["fraction"]
    # and it is a row of the table and of its CSV
    assert "| supports: recorded by the settling | 4 |" in result.markdown()
    back = fidelity.read_rows(result.to_csv(tmp_path / "table.csv"))
    assert [(r["knob"], r["value"]) for r in back][1] == ("supports", "recorded by the settling")
