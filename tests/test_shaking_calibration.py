import numpy as np
import pytest

import bridges as br
from bridges.shaking._calibration import calibration_table, settings_for_phi
from bridges.shaking._order import bond_order

TABLE = """# test table
amplitude,mc_sweeps,mc_step,mc_bias,phi
0.1,20,0.1,0.3,0.57
0.01,20,0.1,0.3,0.59
0.01,100,0.05,0.6,0.60
0.001,100,0.05,0.6,0.62
"""


@pytest.fixture
def table_path(tmp_path):
    path = tmp_path / "table.csv"
    path.write_text(TABLE)
    return path


def test_interpolates_log_amplitude_within_a_branch(table_path):
    amplitude, settings = settings_for_phi(0.58, path=table_path)
    assert amplitude == pytest.approx(np.sqrt(0.1 * 0.01))
    assert (settings.mc_sweeps, settings.mc_step, settings.mc_bias) == (20, 0.1, 0.3)
    amplitude, settings = settings_for_phi(0.61, br.ShakeSettings(box=(5, 5)), path=table_path)
    assert amplitude == pytest.approx(np.sqrt(0.01 * 0.001))
    assert settings.mc_sweeps == 100 and settings.box == (5.0, 5.0)
    assert br.amplitude_for_phi(0.59, path=table_path) == pytest.approx(0.01)


def test_phi_outside_the_table_is_refused(table_path):
    with pytest.raises(ValueError, match="outside the calibrated range"):
        settings_for_phi(0.65, path=table_path)
    with pytest.raises(ValueError, match="outside"):
        settings_for_phi(0.595, path=table_path)  # between branches: no branch brackets it


def test_stored_table_was_made_by_the_script_and_phi_falls_with_amplitude():
    table = calibration_table()
    header = "\n".join(table["header"])
    assert "python scripts/calibrate.py" in header and "scale: n=" in header
    assert "diameter_sd=0: scale: n=1630" in header and "each row from a fresh deposit" in header
    keys = np.column_stack([table["diameter_sd"], table["mc_sweeps"], table["mc_step"],
                            table["mc_bias"]])
    for key in np.unique(keys, axis=0):  # each distribution and MC setting is one branch
        branch = np.all(keys == key, axis=1)
        phis = table["phi"][branch][np.argsort(-table["amplitude"][branch])]
        assert len(phis) >= 2
        # from the highest amplitude down to the densest row φ rises; a fresh deposit
        # shaken more weakly still packs no denser (the branch saturated)
        densest = int(np.argmax(phis))
        assert densest >= 1 and np.all(np.diff(phis[:densest + 1]) > 0)
    assert np.all((table["phi"] > 0.5) & (table["phi"] < 0.7))
    # the paper's packing fractions are reachable by the amplitude alone: one MC setting
    chosen = {settings_for_phi(phi)[1] for phi in (0.58, 0.59, 0.60, 0.62)}
    assert len(chosen) == 1


def test_bond_order_of_fcc_and_of_a_shaken_bed():
    cells = 6
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    grid = np.stack(np.meshgrid(*[np.arange(cells)] * 3, indexing="ij"), -1).reshape(-1, 3)
    a = np.sqrt(2.0)  # nearest neighbours at distance 1
    centres = ((grid[:, None, :] + basis[None]) * a).reshape(-1, 3) + np.array([0, 0, 0.5])
    fcc = br.Packing(centres, 0.5, box=(cells * a, cells * a), floor=0.0)
    order = bond_order(fcc, margin=1)
    assert order.q_local == pytest.approx(0.5745, abs=1e-3)
    assert order.q_global == pytest.approx(0.5745, abs=1e-3)
    assert order.solid_fraction == 1.0
    bed = br.simulate(n=450, amplitude=0.1, cycles=3, seed=1,
                      settings=br.ShakeSettings(box=(6.0, 6.0)))
    disordered = bond_order(bed, margin=2)
    assert disordered.q_global < 0.15 and disordered.solid_fraction < 0.2
    with pytest.raises(ValueError, match="ell"):
        bond_order(bed, ell=0)


POLY_TABLE = """# test table with two size distributions
amplitude,mc_sweeps,mc_step,mc_bias,diameter_sd,phi
0.1,20,0.1,0.3,0,0.57
0.01,20,0.1,0.3,0,0.59
0.1,20,0.1,0.3,0.1,0.58
0.01,20,0.1,0.3,0.1,0.61
"""


def test_rows_are_chosen_by_the_size_distribution(tmp_path):
    path = tmp_path / "table.csv"
    path.write_text(POLY_TABLE)
    mono, _ = settings_for_phi(0.58, path=path)
    poly, settings = settings_for_phi(0.58, br.ShakeSettings(diameter_sd=0.1), path=path)
    assert mono == pytest.approx(np.sqrt(0.1 * 0.01))
    assert poly == pytest.approx(0.1)
    assert settings.diameter_sd == 0.1
    with pytest.raises(ValueError, match="outside the calibrated range"):
        settings_for_phi(0.60, path=path)  # only the polydisperse rows reach it
    assert settings_for_phi(0.60, br.ShakeSettings(diameter_sd=0.1), path=path)[0] < 0.1
    with pytest.raises(ValueError, match=r"no rows for diameter_sd = 0\.2"):
        settings_for_phi(0.58, br.ShakeSettings(diameter_sd=0.2), path=path)
    with pytest.raises(TypeError, match="ShakeSettings"):
        settings_for_phi(0.58, {"diameter_sd": 0.1}, path=path)


def test_a_table_without_the_column_is_monodisperse(table_path):
    assert settings_for_phi(0.58, path=table_path)[0] == pytest.approx(np.sqrt(0.1 * 0.01))
    with pytest.raises(ValueError, match="no rows"):
        settings_for_phi(0.58, br.ShakeSettings(diameter_sd=0.1), path=table_path)


def test_stored_table_has_rows_for_the_experiment_beads():
    from bridges.paper.experiment import BEADS

    for beads in BEADS.values():
        wanted = br.ShakeSettings(diameter_sd=beads.diameter_sd)
        low, high = br.shaking.calibrated_range(wanted)
        assert low < beads.phi and high > beads.phi - 0.005  # reached, or nearly
        amplitude, settings = settings_for_phi(np.clip(beads.phi, low, high), wanted)
        assert amplitude > 0 and settings.diameter_sd == beads.diameter_sd
    header = "\n".join(calibration_table()["header"])
    assert "--diameter-sd 0.075" in header


def test_calibration_script_keeps_the_other_distributions_rows(tmp_path):
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "scripts" / "calibrate.py"
    spec = importlib.util.spec_from_file_location("calibrate", script)
    calibrate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(calibrate)
    output = tmp_path / "table.csv"
    for sd in (0.0, 0.1):
        assert calibrate.main(["--n", "200", "--box", "4", "4", "--cycles", "2", "--burn", "0",
                               "--every", "1", "--rows", "smoke", "--diameter-sd", str(sd),
                               "-o", str(output)]) == 0
    table = calibration_table(output)
    assert sorted(table["diameter_sd"].tolist()) == [0.0, 0.0, 0.1, 0.1]
    header = "\n".join(table["header"])
    assert header.count("produced by") == 2
    assert "# diameter_sd=0: " in header and "# diameter_sd=0.1: " in header


def test_calibrated_range_of_each_distribution(tmp_path):
    path = tmp_path / "table.csv"
    path.write_text(POLY_TABLE)
    assert br.shaking.calibrated_range(path=path) == (0.57, 0.59)
    assert br.shaking.calibrated_range(br.ShakeSettings(diameter_sd=0.1), path=path) == (0.58,
                                                                                         0.61)
    with pytest.raises(ValueError, match="no rows"):
        br.shaking.calibrated_range(br.ShakeSettings(diameter_sd=0.3), path=path)


BURN_IN_TABLE = """# test table with burn-in columns
amplitude,mc_sweeps,mc_step,mc_bias,phi,burn_in,burn_in_run
0.3,20,0.1,0.3,0.55,5,300
0.1,20,0.1,0.3,0.57,50,300
0.01,20,0.1,0.3,0.59,nan,300
0.01,100,0.05,0.6,0.60,40,300
0.001,100,0.05,0.6,0.62,nan,0
"""


def test_burn_in_for_phi_is_the_larger_of_the_bracketing_rows(tmp_path):
    from bridges.shaking import burn_in_for_phi

    path = tmp_path / "table.csv"
    path.write_text(BURN_IN_TABLE)
    assert burn_in_for_phi(0.56, path=path) == 50
    assert burn_in_for_phi(0.55, path=path) == 5        # on a row: that row alone
    assert burn_in_for_phi(0.58, path=path) is None     # not stationary within its run
    assert burn_in_for_phi(0.61, path=path) is None     # a row not measured
    with pytest.raises(ValueError, match="outside"):
        burn_in_for_phi(0.65, path=path)
    path = tmp_path / "plain.csv"                       # (tables are cached by path)
    path.write_text(TABLE)                              # no burn-in columns at all
    assert burn_in_for_phi(0.58, path=path) is None
    # a fresh run that settled looser than the row: not a burn-in for that phi
    reached = BURN_IN_TABLE.replace("burn_in_run\n", "burn_in_run,burn_in_phi\n")
    lines = reached.splitlines()
    lines[2:] = [line + ("," + ("0.54" if line.startswith("0.3,") else "0.57"))
                 for line in lines[2:]]
    path = tmp_path / "reached.csv"
    path.write_text("\n".join(lines) + "\n")
    assert burn_in_for_phi(0.56, path=path) is None     # row 0.55 reached only 0.54
    assert burn_in_for_phi(0.58, path=path) is None


def test_ensemble_equilibrates_for_the_calibrated_burn_in(monkeypatch):
    import bridges.ensemble as ensemble

    monkeypatch.setattr(ensemble, "burn_in_for_phi", lambda phi, settings: 120)
    phi = float(np.median(calibration_table()["phi"]))
    checked = ensemble.validate(phi, runs=1, configs=1, every=10, equilibrate="calibrated")
    assert checked["equilibrate"] == 120
    with pytest.warns(UserWarning, match="shorter than the calibrated burn-in of 120"):
        ensemble.validate(phi, runs=1, configs=1, every=10, equilibrate=50)
    with pytest.raises(ValueError, match="integer or 'calibrated'"):
        ensemble.validate(phi, runs=1, configs=1, every=10, equilibrate="auto")
    with pytest.raises(ValueError, match="needs phi"):
        ensemble.validate(amplitude=0.1, runs=1, configs=1, every=10, equilibrate="calibrated")
    monkeypatch.setattr(ensemble, "burn_in_for_phi", lambda phi, settings: None)
    with pytest.raises(ValueError, match="no burn-in that reaches"):
        ensemble.validate(phi, runs=1, configs=1, every=10, equilibrate="calibrated")
