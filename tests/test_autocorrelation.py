"""Integrated autocorrelation time (bridges.shaking.autocorrelation_time) and its table."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import bridges as br
from bridges.shaking import autocorrelation_time


def ar1(coefficient: float, runs: int, samples: int, seed: int) -> np.ndarray:
    """Stationary AR(1) runs x_t = a x_{t-1} + e_t (the first sample drawn at equilibrium)."""
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((runs, samples))
    noise[:, 0] /= math.sqrt(1 - coefficient**2)
    # x[t] = a x[t-1] + e[t], one step at a time across the runs (scipy.signal.lfilter would
    # do it, at 0.6 s of import in a fast suite that needs it nowhere else)
    series = np.empty_like(noise)
    series[:, 0] = noise[:, 0]
    for t in range(1, samples):
        series[:, t] = coefficient * series[:, t - 1] + noise[:, t]
    return series


@pytest.mark.parametrize("coefficient", [0.5, 0.8, 0.9])
def test_ar1_tau_is_one_plus_a_over_one_minus_a(coefficient):
    exact = (1 + coefficient) / (1 - coefficient)
    result = autocorrelation_time(ar1(coefficient, 8, 4000, seed=round(coefficient * 10)))
    # the window bias is ~exp(-5) of tau and the centring bias ~tau/4000: both well
    # inside the statistical error allowed here
    assert abs(result.tau_int - exact) < 4 * result.tau_int_err
    assert result.tau_int_err < 0.15 * exact
    assert result.window >= 5 * result.tau_int
    assert result.acf[0] == pytest.approx(1.0)
    assert result.acf[1] == pytest.approx(coefficient, abs=0.03)


def test_white_noise_has_tau_one():
    result = autocorrelation_time(np.random.default_rng(3).standard_normal(20_000))
    assert abs(result.tau_int - 1.0) < 4 * result.tau_int_err
    assert result.effective_samples == pytest.approx(20_000, rel=0.1)
    assert result.mean_err == pytest.approx(1 / math.sqrt(20_000), rel=0.1)


def test_reported_error_matches_the_spread_of_estimates():
    estimates, errors = [], []
    for seed in range(40):
        result = autocorrelation_time(ar1(0.8, 1, 3000, seed=100 + seed))
        estimates.append(result.tau_int)
        errors.append(result.tau_int_err)
    assert np.mean(estimates) == pytest.approx(9.0, rel=0.08)
    assert 0.6 < np.std(estimates, ddof=1) / np.mean(errors) < 1.6


def test_runs_are_pooled_about_their_own_means():
    runs = ar1(0.7, 4, 2000, seed=5)
    pooled = autocorrelation_time(runs)
    shifted = autocorrelation_time(runs + 100.0 * np.arange(4)[:, np.newaxis])
    assert shifted.tau_int == pytest.approx(pooled.tau_int)
    assert (pooled.runs, pooled.samples) == (4, 2000)
    single = autocorrelation_time(runs[0])
    assert single.tau_int == pytest.approx(autocorrelation_time(runs[:1]).tau_int)
    # four runs pin tau down better than one
    assert pooled.tau_int_err < single.tau_int_err


def test_interval_converts_to_time_and_effective_configurations():
    result = autocorrelation_time(ar1(0.5, 4, 5000, seed=8), interval=5)
    assert result.tau_int_time == pytest.approx(5 * result.tau_int)
    assert result.tau_int_time_err == pytest.approx(5 * result.tau_int_err)
    # the AR(1) model at tau_int = 3 samples: a = 0.5, so rho(2 samples = 10 cycles) = 0.25
    assert result.correlation(10, tau_int=3.0) == pytest.approx(0.25)
    assert result.effective_configurations(100, 2, 10, tau_int=3.0) == pytest.approx(160)
    # far apart they are independent, and one configuration per run always is
    assert result.effective_configurations(100, 2, 500) == pytest.approx(200, rel=1e-6)
    assert result.effective_configurations(100, 1, 10) == 100
    assert result.correlation(10, tau_int=0.8) == 0.0
    assert result.effective_configurations(10, 3, 5) < result.effective_configurations(10, 3, 50)


@pytest.mark.parametrize("series, message", [
    (np.full(100, 0.59), "no variance"),
    (np.repeat([[1.0], [2.0]], 50, axis=1), "no variance"),
    (np.r_[np.random.default_rng(0).standard_normal(50), np.nan], "NaN"),
    (np.r_[np.random.default_rng(0).standard_normal(50), np.inf], "NaN or infinite"),
    (np.arange(9.0) % 2, "too short"),
    # a random walk: correlated over its whole length
    (np.cumsum(np.random.default_rng(1).standard_normal(200)), "too short for its correlations"),
    (np.zeros((2, 3, 20)), "shape"),
])
def test_hard_cases_are_clear_errors(series, message):
    with pytest.raises(ValueError, match=message):
        autocorrelation_time(series)


def test_bad_parameters_are_refused():
    series = ar1(0.5, 1, 500, seed=2)
    with pytest.raises(ValueError, match="interval"):
        autocorrelation_time(series, interval=0)
    with pytest.raises(ValueError, match="c must be positive"):
        autocorrelation_time(series, c=-1)
    result = autocorrelation_time(series)
    with pytest.raises(ValueError, match="spacing"):
        result.effective_configurations(10, 2, 0)
    with pytest.raises(ValueError, match="runs"):
        result.effective_configurations(0, 2, 5)


def test_result_arrays_are_read_only():
    result = autocorrelation_time(ar1(0.5, 1, 500, seed=4))
    with pytest.raises(ValueError):
        result.acf[0] = 2.0


# -------------------------------------------------------------- the script and its table
def _script():
    spec = importlib.util.spec_from_file_location(
        "decorrelation_script", Path(__file__).parents[1] / "scripts" / "decorrelation.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_script_remakes_the_table_from_stored_series(tmp_path):
    script = _script()
    protocol = script.Protocol(equilibrate=20, sampled=2000, every=5)
    correlated = ar1(0.9, 2, protocol.cycles // protocol.every, seed=11)
    rows = [{"phi_target": 0.6, "run": run, "seed": run, "amplitude": 0.05,
             "cycle": (k + 1) * protocol.every, "phi": 0.6 + 1e-3 * value,
             "z": 4.5 + 0.01 * value, "fraction_in_bridges": 0.8,  # constant: no tau
             "n_linear": int(200 + 10 * value), "run_cpu_s": 1.0}
            for run in range(2) for k, value in enumerate(correlated[run])]
    script.write_series(tmp_path / "decorrelation_series.csv", rows)
    # every run present: nothing is shaken
    assert script.main(["--runs", "2", "--phi", "0.6", "--equilibrate", "20", "--sampled",
                        "2000", "--every", "5", "--out", str(tmp_path)]) == 0
    table = br.shaking.read_decorrelation(tmp_path / "decorrelation.csv")
    assert {(row.quantity, row.spacing) for row in table} == {
        (q, s) for q in ("phi", "z", "fraction_in_bridges", "n_linear") for s in (500, 50)}
    phi_close = next(r for r in table if (r.quantity, r.spacing) == ("phi", 50))
    phi_far = next(r for r in table if (r.quantity, r.spacing) == ("phi", 500))
    # the sampled part only (after cycle 20, i.e. 4 samples), in cycles of 5
    direct = autocorrelation_time(correlated[:, 4:], interval=5)
    assert (phi_close.samples, phi_close.runs, phi_close.interval) == (400, 2, 5)
    assert phi_close.tau_int_cycles == pytest.approx(direct.tau_int_time, rel=1e-5)
    assert phi_close.tau_int_err == pytest.approx(direct.tau_int_time_err, rel=1e-5)
    assert abs(phi_close.tau_int_cycles - 95) < 4 * phi_close.tau_int_err  # 19 samples
    assert phi_close.effective_configurations == pytest.approx(
        direct.effective_configurations(100, 2, 50), rel=1e-5)
    assert phi_far.effective_configurations == pytest.approx(200, rel=1e-3)
    assert phi_close.error_inflation > phi_far.error_inflation >= 1.0
    assert math.isnan(next(r.tau_int_cycles for r in table
                           if r.quantity == "fraction_in_bridges"))
    note = (tmp_path / "decorrelation.md").read_text()
    assert "no variance" in note and "| 0.6 | 0.6001 | φ (bulk) |" in note
    summary = br.shaking.decorrelation_summary(table)
    assert summary in note


def test_independent_spacing_of_the_ar1_model():
    # tau_int = 3 samples of 5 cycles: a = 0.5, and sqrt(1 + 0.5 ** k) <= 1.01 from k = 5.64
    spacing = br.shaking.independent_spacing(15.0, 5.0)
    assert spacing == pytest.approx(5 * math.log(1.01**2 - 1) / math.log(0.5))
    assert math.sqrt(1 + 0.5 ** (spacing / 5)) == pytest.approx(1.01)
    assert br.shaking.independent_spacing(4.0, 5.0) == 0.0  # below one sample: independent
    assert br.shaking.independent_spacing(15.0, 5.0, tolerance=0.1) < spacing
    with pytest.raises(ValueError, match="tau_int"):
        br.shaking.independent_spacing(-1.0, 5.0)


def _rows(quantity, tau, err, inflation_close):
    common = {"phi": 0.6, "quantity": quantity, "tau_int_cycles": tau, "tau_int_err": err,
              "samples": 300, "runs": 2, "interval": 5.0, "configurations": 200,
              "effective_err": 0.0}
    return [br.shaking.DecorrelationRow(**common, spacing=500.0, effective_configurations=200,
                                        error_inflation=1.0),
            br.shaking.DecorrelationRow(**common, spacing=50.0, effective_configurations=150,
                                        error_inflation=inflation_close)]


def test_summary_names_the_slowest_quantity_and_the_bridges():
    rows = _rows("phi", 80.0, 20.0, 1.12) + _rows("n_linear", 5.0, 1.0, 1.0)
    summary = br.shaking.decorrelation_summary(rows)
    assert summary.startswith("phi at φ 0.6 decorrelates slowest (tau_int = 80 ± 20 cycles)")
    assert "was more than needed" in summary and "1.120 times" in summary
    assert "bridge statistics decorrelate within 5.0 ± 1.0 cycles (n_linear" in summary
    # slow enough that even 500 cycles are barely independent
    slow = br.shaking.decorrelation_summary(_rows("z", 400.0, 100.0, 2.0))
    assert "500 cycles apart was needed" in slow and "bridge statistics" not in slow
    nothing = _rows("z", math.nan, math.nan, math.nan)
    assert "too short" in br.shaking.decorrelation_summary(nothing)


def test_read_decorrelation_refuses_a_broken_table(tmp_path):
    with pytest.raises(FileNotFoundError):
        br.shaking.read_decorrelation(tmp_path / "absent.csv")
    broken = tmp_path / "broken.csv"
    broken.write_text("phi,quantity\n0.6,phi\n")
    with pytest.raises(ValueError, match="lacks the columns"):
        br.shaking.read_decorrelation(broken)
