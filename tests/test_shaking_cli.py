import numpy as np
import pytest

import bridges as br
from bridges.cli import main
from bridges.shaking import ShakeSettings, load_state

ARGS = ["simulate", "--n", "60", "--amplitude", "0.2", "--seed", "4", "--box", "4", "4",
        "--quiet", "--every", "1"]


def test_simulate_writes_a_resumable_state(tmp_path, capsys):
    out = tmp_path / "run.npz"
    assert main([*ARGS, "--cycles", "2", "-o", str(out)]) == 0
    _, state = load_state(out)
    assert state["cycle"] == 2 and state["seed"] == 4
    assert "wrote" in capsys.readouterr().out
    assert main([*ARGS, "--cycles", "4", "-o", str(out)]) == 0
    assert "resuming" in capsys.readouterr().out
    expected = br.simulate(n=60, amplitude=0.2, cycles=4, seed=4,
                           settings=ShakeSettings(box=(4.0, 4.0)))
    assert br.load(out) == expected
    assert main([*ARGS, "--cycles", "4", "-o", str(out)]) == 0
    assert "already has 4 cycles" in capsys.readouterr().out


def test_resuming_with_other_parameters_is_refused(tmp_path, capsys):
    out = tmp_path / "run.npz"
    assert main([*ARGS, "--cycles", "1", "-o", str(out)]) == 0
    changed = [a if a != "0.2" else "0.3" for a in ARGS]
    assert main([*changed, "--cycles", "2", "-o", str(out)]) == 2
    assert "other amplitude" in capsys.readouterr().err


@pytest.mark.parametrize("extra", [[], ["--phi", "0.58"]])
def test_simulate_needs_exactly_one_of_phi_and_amplitude(tmp_path, capsys, extra):
    args = [a for a in ARGS if a not in ("--amplitude", "0.2")] + extra
    if extra:
        args += ["--amplitude", "0.1"]
    assert main([*args, "--cycles", "1", "-o", str(tmp_path / "x.npz")]) == 2
    assert "exactly one of --phi and --amplitude" in capsys.readouterr().err


def test_simulate_at_a_calibrated_phi(tmp_path):
    table = br.shaking.calibration_table()
    phi = float(np.median(table["phi"]))
    out = tmp_path / "phi.npz"
    args = ["simulate", "--n", "60", "--phi", str(phi), "--box", "4", "4", "--quiet"]
    assert main([*args, "--cycles", "1", "-o", str(out)]) == 0
    _, state = load_state(out)
    amplitude, settings = br.settings_for_phi(phi, ShakeSettings(box=(4.0, 4.0)))
    assert state["amplitude"] == amplitude and state["settings"] == settings
