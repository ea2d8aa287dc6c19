"""Fits of α, τ, ν: recovery on samples of known laws, stderr against the spread over seeds,
LSQ bias next to MLE, agreement with brute-force likelihood maximisation, bad input, bootstrap.
"""

import dataclasses
import functools
import math

import mpmath
import numpy as np
import pytest
from scipy import optimize, special

import bridges as br
from bridges import fits
from bridges._hurwitz import log_moments


# ------------------------------------------------------------------------------ samplers
def sample_exponential(alpha, n_min, size, rng, n_max=None):
    """P(n) ∝ e^{-αn} on n >= n_min (exact: shifted geometric), truncated by rejection."""
    if n_max is None:
        return n_min - 1 + rng.geometric(-np.expm1(-alpha), size=size)
    out = np.empty(0, dtype=np.int64)
    while len(out) < size:
        draw = n_min - 1 + rng.geometric(-np.expm1(-alpha), size=2 * size)
        out = np.concatenate([out, draw[draw <= n_max]])
    return out[:size]


@functools.lru_cache
def _power_law_survival(tau, n_min, table=10**5):
    n = np.arange(n_min, n_min + table)
    return n, special.zeta(tau, n) / special.zeta(tau, n_min)


def sample_power_law(tau, n_min, size, rng):
    """P(n) ∝ n^-τ on n >= n_min by inversion of the exact survival function (scipy zeta);
    beyond the table (mass ~1e-7 here) the asymptotic ζ(τ, n) ≈ (n - 1/2)^{1-τ}/(τ - 1)."""
    n, survival = _power_law_survival(tau, n_min)
    u = 1.0 - rng.random(size)
    k = np.searchsorted(-survival, -u, side="right")
    out = n_min + k - 1
    tail = k == len(n)
    z = special.zeta(tau, n_min)
    out[tail] = np.floor(0.5 + (u[tail] * z * (tau - 1)) ** (-1 / (tau - 1)))
    return out


def test_power_law_sampler_matches_the_law():
    x = sample_power_law(2.5, 7, 200_000, np.random.default_rng(0))
    observed = np.bincount(x)[7:12] / len(x)
    expected = np.arange(7, 12) ** -2.5 / special.zeta(2.5, 7)
    assert np.allclose(observed, expected, atol=4 * np.sqrt(expected / len(x)))


def spread_over_seeds(fit, sampler, seeds):
    """Mean estimate, spread (std) of the estimates and mean reported stderr over seeds."""
    results = [fit(sampler(np.random.default_rng(seed))) for seed in seeds]
    values = np.array([r.value for r in results])
    return values.mean(), values.std(ddof=1), np.mean([r.stderr for r in results])


# ---------------------------------------------------------------------------- exponential
@pytest.mark.parametrize("alpha", [0.2, 0.46, 1.5])
@pytest.mark.parametrize("n_max", [None, 10])
def test_exponential_recovers_alpha_within_its_stderr(alpha, n_max):
    sizes = sample_exponential(alpha, 2, 20_000, np.random.default_rng(11), n_max)
    fit = fits.exponential(sizes, n_min=2, n_max=n_max)
    assert abs(fit.value - alpha) < 3 * fit.stderr
    assert fit.n_used == 20_000 and fit.method == "mle"


@pytest.mark.parametrize("n_max", [None, 10])
def test_exponential_stderr_matches_the_spread_over_seeds(n_max):
    mean, spread, stderr = spread_over_seeds(
        lambda s: fits.exponential(s, n_max=n_max),
        lambda rng: sample_exponential(0.5, 2, 2000, rng, n_max), range(200))
    assert 1 / 1.25 < spread / stderr < 1.25
    assert abs(mean - 0.5) < 4 * spread / np.sqrt(200)  # no detectable bias


def test_exponential_mle_equals_brute_force_likelihood_maximum():
    rng = np.random.default_rng(5)
    sizes = sample_exponential(0.4, 3, 3000, rng, n_max=12)
    for n_max in (None, 12):
        top = 10_000 if n_max is None else n_max  # e^{-0.4 * 10^4}: the tail is nothing
        n = np.arange(3, top + 1)

        def minus_log_likelihood(alpha, n=n):
            return alpha * sizes.sum() + len(sizes) * special.logsumexp(-alpha * n)

        brute = optimize.minimize_scalar(minus_log_likelihood, bounds=(1e-3, 5),
                                         method="bounded", options={"xatol": 1e-10}).x
        assert fits.exponential(sizes, n_min=3, n_max=n_max).value == pytest.approx(brute,
                                                                                    abs=1e-7)


def test_exponential_truncated_law_allows_growth():
    """Inside a finite range P(n) may grow with n (α < 0); the MLE finds it."""
    rng = np.random.default_rng(8)
    sizes = 12 - sample_exponential(0.3, 0, 5000, rng, n_max=10)  # P(n) ∝ e^{+0.3 n}, 2..12
    fit = fits.exponential(sizes, n_min=2, n_max=12)
    assert abs(fit.value + 0.3) < 3 * fit.stderr


def test_exponential_log_norm_normalises_the_fitted_law():
    sizes = sample_exponential(0.5, 2, 5000, np.random.default_rng(1))
    for n_max in (None, 9):
        fit = fits.exponential(sizes, n_max=n_max)
        n = np.arange(2, 2000 if n_max is None else n_max + 1)
        total = np.exp(fit.params["log_norm"] - fit.value * n).sum()
        assert total == pytest.approx(1.0, rel=1e-12)
        assert fit.params["p"] == pytest.approx(math.exp(-fit.value))


# ------------------------------------------------------------------------------ power law
@pytest.mark.parametrize("tau", [1.5, 2.1, 2.6])
def test_power_law_recovers_tau_within_its_stderr(tau):
    sizes = sample_power_law(tau, 7, 20_000, np.random.default_rng(21))
    fit = fits.power_law(sizes, n_min=7)
    assert abs(fit.value - tau) < 3 * fit.stderr


def test_power_law_ignores_sizes_below_n_min():
    rng = np.random.default_rng(3)
    sizes = np.concatenate([sample_power_law(2.0, 7, 3000, rng), rng.integers(2, 7, 5000)])
    fit = fits.power_law(sizes, n_min=7)
    assert fit.n_used == 3000
    assert abs(fit.value - 2.0) < 3 * fit.stderr


def test_power_law_stderr_matches_the_spread_over_seeds():
    mean, spread, stderr = spread_over_seeds(
        fits.power_law, lambda rng: sample_power_law(2.5, 7, 1000, rng), range(150))
    assert 1 / 1.25 < spread / stderr < 1.25
    assert abs(mean - 2.5) < 4 * spread / np.sqrt(150)


def test_power_law_mle_equals_brute_force_likelihood_maximum():
    """Our likelihood equation against scipy's Hurwitz zeta in the raw likelihood."""
    sizes = sample_power_law(2.2, 7, 4000, np.random.default_rng(4))
    log_sum = np.log(sizes).sum()
    brute = optimize.minimize_scalar(
        lambda tau: tau * log_sum + len(sizes) * np.log(special.zeta(tau, 7)),
        bounds=(1.05, 5), method="bounded", options={"xatol": 1e-10}).x
    fit = fits.power_law(sizes, n_min=7)
    assert fit.value == pytest.approx(brute, abs=1e-6)
    assert fit.params["log_norm"] == pytest.approx(-np.log(special.zeta(fit.value, 7)),
                                                   rel=1e-10)


@pytest.mark.parametrize(("tau", "n_min"), [(1.01, 1), (1.5, 7), (2.6, 7), (3.0, 1), (8, 50)])
def test_hurwitz_moments_against_mpmath(tau, n_min):
    mpmath.mp.dps = 50
    zeta = mpmath.zeta(tau, n_min)
    mean = -mpmath.zeta(tau, n_min, derivative=1) / zeta
    variance = mpmath.zeta(tau, n_min, derivative=2) / zeta - mean**2
    log_zeta, our_mean, our_variance = log_moments(tau, n_min)
    assert log_zeta == pytest.approx(float(mpmath.log(zeta)), rel=1e-11, abs=1e-12)
    assert our_mean == pytest.approx(float(mean), rel=1e-12)
    assert our_variance == pytest.approx(float(variance), rel=1e-10)


# -------------------------------------------------------------------------- LSQ vs MLE bias
def test_lsq_bias_next_to_mle(num_regression):
    """Mean error over 100 seeded samples of 1000 bridges, each estimator; LSQ is the worse.

    LSQ drops the empty sizes of the tail and takes logs of small counts: both bias α down
    and τ down. The table is kept beside this test (test_fits/test_lsq_bias_next_to_mle.csv);
    its rows: α on n >= 2, α on 2..10 (truncated law), τ on n >= 7.
    """
    seeds = range(100)
    rows = {}
    for method in ("mle", "lsq"):
        for true, fit, sampler in [
            (0.5, lambda s, m=method: fits.exponential(s, method=m),
             lambda rng: sample_exponential(0.5, 2, 1000, rng)),
            (0.5, lambda s, m=method: fits.exponential(s, n_max=10, method=m),
             lambda rng: sample_exponential(0.5, 2, 1000, rng, n_max=10)),
            (2.5, lambda s, m=method: fits.power_law(s, method=m),
             lambda rng: sample_power_law(2.5, 7, 1000, rng)),
        ]:
            mean, spread, stderr = spread_over_seeds(fit, sampler, seeds)
            rows.setdefault("bias_" + method, []).append(mean - true)
            rows.setdefault("spread_" + method, []).append(spread)
            rows.setdefault("mean_stderr_" + method, []).append(stderr)
    bias_mle, bias_lsq = np.abs(rows["bias_mle"]), np.abs(rows["bias_lsq"])
    assert np.all(bias_mle < bias_lsq)
    assert np.all(np.array(rows["spread_mle"]) < np.array(rows["spread_lsq"]))
    num_regression.check({k: np.array(v) for k, v in rows.items()}, default_tolerance={
        "rtol": 1e-9, "atol": 1e-12})


# -------------------------------------------------------------------------------- scaling
def test_scaling_recovers_nu_with_weights_and_stderr_matches_spread():
    x = np.arange(1.0, 10.0)
    sigma = 0.02 * (1 + x / 5)  # errors of ln y, growing with x

    def sample(rng):
        return 1.3 * x**0.6 * np.exp(sigma * rng.standard_normal(len(x)))

    fit = fits.scaling(x, sample(np.random.default_rng(0)), weights=1 / sigma**2,
                       sigma_floor=0)
    assert abs(fit.value - 0.6) < 3 * fit.stderr and fit.method == "wls"
    mean, spread, stderr = spread_over_seeds(
        lambda y: fits.scaling(x, y, weights=1 / sigma**2, sigma_floor=0), sample,
        range(300))
    assert 1 / 1.2 < spread / stderr < 1.2
    assert abs(mean - 0.6) < 4 * spread / np.sqrt(300)


def test_scaling_unweighted_stderr_matches_spread():
    x = np.arange(1.0, 12.0)
    mean, spread, stderr = spread_over_seeds(
        lambda y: fits.scaling(x, y, weights=None),
        lambda rng: x**0.6 * np.exp(0.03 * rng.standard_normal(len(x))), range(300))
    # the residual-scaled stderr fluctuates with chi^2; on average it matches the spread
    assert 1 / 1.25 < spread / stderr < 1.25
    assert abs(mean - 0.6) < 4 * spread / np.sqrt(300)


def test_scaling_exact_power_law():
    x = np.array([1.0, 2.0, 4.0, 8.0])
    fit = fits.scaling(x, 3 * x**0.588, weights=None)
    assert fit.value == pytest.approx(0.588, rel=1e-12)
    assert fit.params["log_prefactor"] == pytest.approx(np.log(3), rel=1e-12)
    assert fit.stderr < 1e-12


# ------------------------------------------------------------------------------ the Fit
def test_fit_is_frozen_and_readable():
    fit = fits.exponential([2, 2, 3, 4, 2, 5, 3])
    with pytest.raises(dataclasses.FrozenInstanceError):
        fit.value = 1.0
    with pytest.raises(TypeError):
        fit.params["alpha"] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        fit.covariance[0, 0] = 1.0
    assert str(fit).startswith("α = ") and "(mle, n=2..∞, 7 bridges)" in str(fit)
    assert repr(fit) == f"Fit({fit})"
    assert fit.param_stderr == {"alpha": pytest.approx(fit.stderr)}


def test_lsq_fits_carry_two_parameter_covariance():
    sizes = sample_exponential(0.5, 2, 5000, np.random.default_rng(2))
    fit = fits.exponential(sizes, method="lsq")
    assert fit.param_names == ("alpha", "log_norm") and fit.covariance.shape == (2, 2)
    assert fit.stderr == pytest.approx(np.sqrt(fit.covariance[0, 0]))
    assert fit.n_max == sizes.max()


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: fits.exponential([]), "empty"),
        (lambda: fits.exponential([1, 1, 1]), "no sizes in the fit range"),
        (lambda: fits.exponential([2, 3, np.nan]), "NaN or inf"),
        (lambda: fits.exponential([2, 3, -4]), "non-negative"),
        (lambda: fits.exponential([2, 3.5]), "whole numbers"),
        (lambda: fits.exponential([2, 2, 2]), "two populated sizes"),
        (lambda: fits.exponential([5, 5], n_max=5, n_min=2), "two populated sizes"),
        (lambda: fits.exponential([2, 3], n_min=0), "n_min"),
        (lambda: fits.exponential([2, 3], n_max=2), "n_max"),
        (lambda: fits.exponential([2, 3], method="ols"), "method"),
        (lambda: fits.exponential([2, 3], n_max=10**7), "use n_max=None"),
        (lambda: fits.exponential([2, 3, 3], method="lsq"), "at least 3 points"),
        (lambda: fits.exponential([[2, 3]]), "1-D"),
        (lambda: fits.exponential(["a"]), "real numbers"),
        (lambda: fits.power_law([1, 2, 3]), "no sizes in the fit range"),
        (lambda: fits.power_law([7, 7, 7]), "two populated sizes"),
        (lambda: fits.power_law([7, 8, np.inf]), "NaN or inf"),
        (lambda: fits.power_law([7, 8, 9], bin_ratio=1.0, method="lsq"), "bin_ratio"),
        (lambda: fits.scaling([1.0], [2.0], weights=None), "at least 3 points"),
        (lambda: fits.scaling([1.0, 2.0], [2.0, 3.0], weights=None), "at least 3 points"),
        (lambda: fits.scaling([1.0, 2.0], [2.0, 3.0], weights=[1.0], sigma_floor=0),
         "weights has length"),
        (lambda: fits.scaling([1.0, 2.0, 3.0], [2.0, 3.0], weights=None), "different lengths"),
        (lambda: fits.scaling([0.0, 2.0, 3.0], [1.0, 2.0, 3.0], weights=None), "positive"),
        (lambda: fits.scaling([2.0, 2.0, 2.0], [1.0, 2.0, 3.0], weights=None),
         "x values are equal"),
        (lambda: fits.scaling([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], weights=[1, 0, 1],
                              sigma_floor=0), "positive"),
    ],
)
def test_bad_input_is_refused_with_a_message(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_power_law_of_a_very_heavy_tail_stays_above_one():
    sizes = np.round(7 * np.logspace(0, 15, 200))
    fit = fits.power_law(sizes)
    assert 1 < fit.value < 1.2 and np.isfinite(fit.stderr)
    with pytest.raises(ValueError, match="below 2"):
        fits.power_law(sizes * 1e3)


# ------------------------------------------------------------------------------ bootstrap
def test_bootstrap_matches_the_analytic_stderr_for_independent_bridges():
    rng = np.random.default_rng(30)
    configurations = [sample_exponential(0.5, 2, 100, rng) for _ in range(200)]
    result = fits.bootstrap(fits.exponential, configurations, n_boot=400, seed=1)
    assert 1 / 1.25 < result.stderr / result.estimate.stderr < 1.25
    assert set(result.param_stderr) == {"alpha", "p", "log_norm"}
    assert "bootstrap over 200 configurations, 400 replicates" in str(result)


def test_bootstrap_sees_correlations_within_configurations_that_the_analytic_stderr_misses():
    """Each configuration has its own α (spread 0.1): the analytic stderr is far too small,
    the bootstrap tracks the true scatter of the pooled estimate over repeated experiments."""
    def experiment(rng):
        return [sample_exponential(0.5 + 0.1 * rng.standard_normal(), 2, 100, rng)
                for _ in range(40)]

    truth = np.std([fits.exponential(np.concatenate(experiment(np.random.default_rng(k)))).value
                    for k in range(200)], ddof=1)
    result = fits.bootstrap(fits.exponential, experiment(np.random.default_rng(999)),
                            n_boot=300, seed=2)
    assert result.estimate.stderr < truth / 2
    assert 1 / 1.5 < result.stderr / truth < 1.5


def test_bootstrap_is_seeded_and_takes_keyword_arguments():
    rng = np.random.default_rng(31)
    configurations = [sample_exponential(0.5, 2, 50, rng) for _ in range(20)]
    first = fits.bootstrap(fits.exponential, configurations, n_boot=50, seed=7, n_max=8)
    again = fits.bootstrap(fits.exponential, configurations, n_boot=50,
                           seed=np.random.default_rng(7), n_max=8)
    assert np.array_equal(first.replicates, again.replicates)
    assert first.estimate.n_max == 8
    other = fits.bootstrap(fits.exponential, configurations, n_boot=50, seed=8, n_max=8)
    assert not np.array_equal(first.replicates, other.replicates)


def test_bootstrap_of_tables_through_stats():
    rng = np.random.default_rng(32)
    tables = []
    for _ in range(30):
        size = rng.integers(2, 9, 60)
        tables.append({"size": size, "kind": np.array(["linear"] * 60),
                       "end_to_end": (size - 1) ** 0.6 * np.exp(0.2 * rng.standard_normal(60))})

    def nu(configurations):
        moments = br.stats.mean_square(configurations, "end_to_end")
        return fits.scaling(moments.links, moments.rms, weights=None)

    result = fits.bootstrap(nu, tables, n_boot=100, seed=3)
    assert abs(result.estimate.value - 0.6) < 4 * result.stderr
    assert result.n_failed == 0


def test_bootstrap_counts_failed_replicates_and_refuses_when_most_fail():
    marker = [np.zeros(3)] * 9 + [np.ones(3)]

    def needs_the_marker(pooled):
        if pooled.max() < 1:
            raise ValueError("marker configuration not drawn")
        return float(pooled.mean())

    result = fits.bootstrap(needs_the_marker, marker, n_boot=200, seed=0)
    # a replicate misses the marker with probability 0.9^10 = 0.35
    assert 0.2 < result.n_failed / 200 < 0.5
    assert len(result.replicates) == 200 - result.n_failed
    assert f"{result.n_failed} failed" in str(result)

    everything = np.concatenate([np.arange(3.0) + 10 * k for k in range(10)])

    def needs_every_configuration(pooled):
        if not np.array_equal(np.sort(pooled), everything):
            raise ValueError("a configuration is missing")
        return float(pooled.mean())

    distinct = [np.arange(3.0) + 10 * k for k in range(10)]
    with pytest.raises(ValueError, match="replicates failed"):
        fits.bootstrap(needs_every_configuration, distinct, n_boot=50, seed=0)


def test_bootstrap_interval():
    rng = np.random.default_rng(33)
    configurations = [sample_exponential(0.5, 2, 100, rng) for _ in range(100)]
    result = fits.bootstrap(fits.exponential, configurations, n_boot=400, seed=4)
    low, high = result.interval()
    assert low < result.estimate.value < high
    assert (high - low) / 2 == pytest.approx(result.stderr, rel=0.2)  # Gaussian here
    assert np.mean((result.replicates >= low) & (result.replicates <= high)) == pytest.approx(
        0.6827, abs=0.01)
    with pytest.raises(ValueError, match="level"):
        result.interval(1.0)


def test_bootstrap_bad_input():
    with pytest.raises(ValueError, match="at least 2"):
        fits.bootstrap(fits.exponential, [np.array([2, 3])])
    with pytest.raises(ValueError, match="n_boot"):
        fits.bootstrap(fits.exponential, [np.array([2, 3])] * 3, n_boot=1)


# --------------------------------------------------------------------------- many seeds
@pytest.mark.parametrize("case", ["alpha", "alpha_truncated", "tau", "nu"])
def test_many_seeds_pull_distribution(case):
    """1000 seeds: pulls (estimate - truth) / stderr have mean ~0 and std ~1 (within 10 %)."""
    x = np.arange(1.0, 10.0)
    cases = {
        "alpha": (0.46, fits.exponential, lambda rng: sample_exponential(0.46, 2, 1000, rng)),
        "alpha_truncated": (0.46, lambda s: fits.exponential(s, n_max=10),
                            lambda rng: sample_exponential(0.46, 2, 1000, rng, n_max=10)),
        "tau": (2.6, fits.power_law, lambda rng: sample_power_law(2.6, 7, 500, rng)),
        "nu": (0.6, lambda y: fits.scaling(x, y, weights=np.full(9, 0.05**-2),
                                              sigma_floor=0),
               lambda rng: x**0.6 * np.exp(0.05 * rng.standard_normal(9))),
    }
    truth, fit, sampler = cases[case]
    results = [fit(sampler(np.random.default_rng(seed))) for seed in range(1000)]
    pulls = np.array([(r.value - truth) / r.stderr for r in results])
    assert abs(pulls.mean()) < 0.1
    assert 0.9 < pulls.std() < 1.1
