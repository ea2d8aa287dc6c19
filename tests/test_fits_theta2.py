"""Eq. 1 (theta2) against a 50-digit reference, its limits, dtypes, the OU process it
describes, and the fit of its parameters.

Tolerances. float64 input: 1e-12 relative to the exact value of the same float64 inputs
(measured: at most 1.2e-15). float32 input: the reference is the exact value of the
float32-rounded inputs (the inputs the function actually receives). The float64 arithmetic
inside meets 1e-12 there too (checked on the float64 image of the float32 inputs); the
float32 output can only be as good as its own rounding, so it must lie within one float32
ulp of the exact value (|error| <= spacing(result): 6e-8 to 1.2e-7 relative for normal
floats, more where σ0 = 0 makes the result subnormal, below 1.2e-38).
"""

import mpmath
import numpy as np
import pytest
from scipy import optimize

from bridges import fits

mpmath.mp.dps = 50

PARAMETERS = [  # (sigma0, sigma_eq): above, below, equal, and each zero
    (0.5, 0.3), (0.2, 0.7), (0.4, 0.4), (0.0, 0.3), (0.5, 0.0),
]


def exact(s, a, sigma0, sigma_eq):
    """Eq. 1 as printed, correct to 50 digits, for the exact binary values of the inputs.

    The printed formula cancels about 3 |log10(a s)| digits at small a·s (2 in each fraction,
    1 more between them when σ0 = 0), so the working
    precision grows with that: the result, not the arithmetic, has 50 digits.
    """
    x_float = float(a) * float(s)
    extra = 0 if x_float == 0 else max(0, int(-3 * np.log10(x_float)))
    with mpmath.workdps(60 + extra):
        s, a, sigma0, sigma_eq = (mpmath.mpf(float(v)) for v in (s, a, sigma0, sigma_eq))
        x = a * s
        if x == 0:
            return sigma0**2
        return (2 * sigma_eq**2 * (x - 1 + mpmath.exp(-x)) / x**2
                + (sigma0**2 - sigma_eq**2) * (1 - mpmath.exp(-x)) ** 2 / x**2)


def relative_errors(result, s, a, sigma0, sigma_eq):
    """|result - exact| / exact; where the exact value is 0 (σ0 = 0 at s = 0) the result must
    be exactly 0 too."""
    reference = np.array([float(exact(si, a, sigma0, sigma_eq)) for si in s])
    result = result.astype(np.float64)
    zero = reference == 0
    assert np.all(result[zero] == 0)
    errors = np.zeros_like(reference)
    errors[~zero] = np.abs(result[~zero] - reference[~zero]) / reference[~zero]
    return errors, reference


@pytest.mark.parametrize(("sigma0", "sigma_eq"), PARAMETERS)
@pytest.mark.parametrize("a", [1.0, 0.37, 2.5e3])
def test_float64_matches_50_digit_reference_from_1e_300_to_1e6(a, sigma0, sigma_eq):
    s = np.concatenate([[0.0], np.logspace(-300, 6, 307) / a, np.linspace(0.01, 3, 60) / a])
    result = fits.theta2(s, a, sigma0, sigma_eq)
    assert result.dtype == np.float64
    errors, _ = relative_errors(result, s, a, sigma0, sigma_eq)
    assert errors.max() < 1e-12


@pytest.mark.parametrize(("sigma0", "sigma_eq"), PARAMETERS)
def test_float32_matches_reference_of_the_rounded_inputs(sigma0, sigma_eq):
    # a·s from ~1e-45 (float32 cannot hold 1e-300: it rounds to 0, covered by s = 0) to 1e6
    s = np.concatenate([[0.0, 1e-300], np.logspace(-38, 6, 200),
                        np.linspace(0.01, 3, 40)]).astype(np.float32)
    a = np.float32(0.37)
    sigma0_32, sigma_eq32 = np.float32(sigma0), np.float32(sigma_eq)
    result = fits.theta2(s, a, sigma0_32, sigma_eq32)
    assert result.dtype == np.float32
    _, reference = relative_errors(result, s, a, sigma0_32, sigma_eq32)
    assert np.all(np.abs(result.astype(np.float64) - reference)
                  <= np.spacing(np.abs(result)).astype(np.float64))
    inner, _ = relative_errors(fits.theta2(s.astype(np.float64), np.float64(a),
                                           np.float64(sigma0_32), np.float64(sigma_eq32)),
                               s, a, sigma0_32, sigma_eq32)
    assert inner.max() < 1e-12


def test_the_naive_formula_would_fail_where_theta2_does_not():
    """Why the care: at a·s = 1e-6 the printed formula loses ~10 digits, and 0/0 at 0."""
    x = 1e-6
    naive = (2 * 0.09 * (x - 1 + np.exp(-x)) / x**2 + (0.25 - 0.09) * (1 - np.exp(-x)) ** 2 / x**2)
    reference = float(exact(x, 1.0, 0.5, 0.3))
    assert abs(naive - reference) / reference > 1e-6
    assert abs(fits.theta2(x, 1.0, 0.5, 0.3) - reference) / reference < 1e-15


def test_limits():
    assert fits.theta2(0.0, 0.4, 0.5, 0.3) == 0.25  # exactly sigma0^2
    assert fits.theta2(5.0, 0.0, 0.5, 0.3) == 0.25  # no relaxation: the first link's angle
    large = np.array([1e8, 1e30, 1e300])
    result = fits.theta2(large, 1.0, 0.5, 0.3)
    assert np.allclose(result * large / (2 * 0.09), 1.0, rtol=1e-7)
    assert np.all(result > 0)


def test_broadcasting_and_dtypes():
    s = np.arange(4.0)
    a = np.array([[0.1], [1.0], [10.0]])
    assert fits.theta2(s, a, 0.5, 0.3).shape == (3, 4)
    assert fits.theta2(s, a, 0.5, np.array([0.1, 0.2, 0.3, 0.4])).shape == (3, 4)
    f32 = s.astype(np.float32)
    assert fits.theta2(f32, 0.4, 0.5, 0.3).dtype == np.float32  # Python scalars are weak
    assert fits.theta2(f32, np.float32(0.4), 0.5, 0.3).dtype == np.float32
    assert fits.theta2(f32, np.float64(0.4), 0.5, 0.3).dtype == np.float64
    assert fits.theta2([0, 1, 2], 1, 1, 1).dtype == np.float64  # integers give float64
    assert fits.theta2(s.astype(np.float16), 0.4, 0.5, 0.3).dtype == np.float16
    assert isinstance(fits.theta2(1.0, 0.4, 0.5, 0.3), np.ndarray)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((-1.0, 0.4, 0.5, 0.3), "s must be non-negative"),
        ((1.0, -0.4, 0.5, 0.3), "a must be non-negative"),
        ((1.0, 0.4, np.nan, 0.3), "sigma0 contains NaN"),
        ((np.inf, 0.4, 0.5, 0.3), "s contains NaN or inf"),
        ((1.0, 0.4, 0.5, 1j), "sigma_eq must be real"),
        ((np.ones(2, dtype=np.longdouble), 0.4, 0.5, 0.3), "float64 only"),
        ((["a"], 0.4, 0.5, 0.3), "real numbers"),
    ],
)
def test_theta2_bad_input(args, message):
    if np.dtype(np.longdouble).itemsize <= 8 and message == "float64 only":
        pytest.skip("longdouble is float64 on this platform")
    with pytest.raises(ValueError, match=message):
        fits.theta2(*args)


def test_eq1_is_the_second_moment_of_the_running_mean_of_an_ou_angle():
    """algorithms.md §3/§6: Θ(s) = (1/s) ∫_0^s θ(u) du of an OU θ (rate a, stationary
    variance σ_eq², initial variance σ0²) has <Θ²> = Eq. 1. Exact OU steps, trapezoid mean."""
    a, sigma0, sigma_eq = 0.4, 0.5, 0.3
    rng = np.random.default_rng(6)
    paths, dt, steps = 20_000, 0.02, 500
    decay = np.exp(-a * dt)
    theta = sigma0 * rng.standard_normal(paths)
    integral = np.zeros(paths)
    checks = {100: None, 250: None, 500: None}
    for step in range(1, steps + 1):
        new = theta * decay + sigma_eq * np.sqrt(1 - decay**2) * rng.standard_normal(paths)
        integral += 0.5 * dt * (theta + new)
        theta = new
        if step in checks:
            checks[step] = (integral / (step * dt)) ** 2
    for step, squares in checks.items():
        expected = fits.theta2(step * dt, a, sigma0, sigma_eq)
        standard_error = squares.std() / np.sqrt(paths)
        assert abs(squares.mean() - expected) < 4 * standard_error


# --------------------------------------------------------------------------- fit_theta2
S = np.arange(1.0, 10.0)


@pytest.mark.parametrize(("a", "sigma0", "sigma_eq"),
                         [(0.4, 0.5, 0.3), (1.5, 0.2, 0.6), (0.05, 0.35, 0.5)])
def test_fit_theta2_recovers_exact_parameters(a, sigma0, sigma_eq):
    fit = fits.fit_theta2(S, fits.theta2(S, a, sigma0, sigma_eq))
    assert fit.params["a"] == pytest.approx(a, rel=1e-7)
    assert fit.params["sigma0"] == pytest.approx(sigma0, rel=1e-7)
    assert fit.params["sigma_eq"] == pytest.approx(sigma_eq, rel=1e-7)
    assert fit.param_names == ("a", "sigma0_sq", "sigma_eq_sq")
    assert str(fit).startswith("a = ") and "s=1..9, 9 points" in str(fit)


@pytest.mark.slow  # many seeds
def test_fit_theta2_stderr_matches_the_spread_over_seeds():
    """At 0.3 % noise the fit is in its linear regime (at ~1 % it turns bimodal in a, see
    the Notes of fit_theta2, and the linearised stderr no longer describes the scatter)."""
    truth = np.array([0.4, 0.25, 0.09])
    y = fits.theta2(S, 0.4, 0.5, 0.3)
    error = 0.003 * y

    results = [fits.fit_theta2(S, y + error * np.random.default_rng(seed).standard_normal(9),
                               weights=1 / error**2) for seed in range(150)]
    values = np.array([[r.params[k] for k in r.param_names] for r in results])
    stderr = np.array([list(r.param_stderr.values()) for r in results]).mean(axis=0)
    spread = values.std(axis=0, ddof=1)
    assert np.all((spread / stderr > 1 / 1.25) & (spread / stderr < 1.25))
    first = results[0]
    assert np.all(np.abs(values[0] - truth) < 3 * np.sqrt(np.diag(first.covariance)))


def test_fit_theta2_at_a_bound_keeps_a_finite_covariance():
    """σ0 = 0 sits on its bound; the covariance is in the variances, so it stays finite."""
    y = fits.theta2(S, 0.5, 0.0, 0.4)
    fit = fits.fit_theta2(S, y * (1 + 0.01 * np.cos(S)))
    assert fit.params["sigma0_sq"] >= 0
    assert np.all(np.isfinite(fit.covariance))


@pytest.mark.parametrize(
    ("args", "kwargs", "message"),
    [
        ((S[:3], S[:3]), {}, "at least 4 points"),
        ((S[:2], S[:2]), {"weights": [1, 1]}, "at least 3 points"),
        ((S, S[:5]), {}, "different lengths"),
        ((S, -S), {}, "non-negative"),
        ((S, S), {"weights": np.zeros(9)}, "weights must be positive"),
        ((S, np.full(9, np.nan)), {}, "NaN or inf"),
        ((S, np.full(9, 0.2)), {}, "not identifiable"),
        ((S, 0.3 / S), {}, "not identifiable"),
    ],
)
def test_fit_theta2_bad_input(args, kwargs, message):
    with pytest.raises(ValueError, match=message):
        fits.fit_theta2(*args, **kwargs)


def test_fit_theta2_finds_the_global_minimum_on_noisy_data():
    """At 1 % noise the cost has two basins of similar depth; the fit must never end in a
    worse one than a local polish started from the true parameters reaches."""
    y = fits.theta2(S, 0.4, 0.5, 0.3)
    error = 0.01 * y
    for seed in range(30):
        noisy = y + error * np.random.default_rng(seed).standard_normal(9)
        fit = fits.fit_theta2(S, noisy, weights=1 / error**2)

        def residuals(p, noisy=noisy):
            return (fits.theta2(S, p[0], np.sqrt(p[1]), np.sqrt(p[2])) - noisy) / error

        from_truth = optimize.least_squares(residuals, [0.4, 0.25, 0.09], bounds=(0, np.inf))
        assert fit.params["chi2"] <= 2 * from_truth.cost * (1 + 1e-9) + 1e-12
