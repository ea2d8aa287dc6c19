"""Eq. 1 of the paper, <Θ²>(s), evaluated stably (:func:`theta2`), and its fit."""

from __future__ import annotations

import math

import numpy as np

from bridges.fits._fit import Fit, _real_array, _weights

__all__ = ["fit_theta2", "theta2"]


_SERIES_BELOW = 0.5
_SERIES_TERMS = 24
# d(x) = 2 (x - 1 + e^-x)/x² - (1 - e^-x)²/x² = sum_{k>=1} (-1)^(k+1) (2^(k+2) - 4)/(k+2)! x^k
_D_COEFFICIENTS = np.array([(-1) ** (k + 1) * (2.0 ** (k + 2) - 4) / math.factorial(k + 2)
                            for k in range(1, _SERIES_TERMS + 1)])


def _eq1_terms(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """h(x) = (1 - e^-x)/x and d(x) = 2(1 - h)/x - h², both >= 0, to ~1e-15 relative.

    Eq. 1 is σ_eq² d(as) + σ0² h(as)², a sum of non-negative terms, so it keeps the relative
    accuracy of h and d. Both cancel catastrophically if written naively at small x; h uses
    expm1, and d its Taylor series below x = 0.5 (alternating, 24 terms: < 1e-20 there).
    Neither overflows: h ~ 1/x and d ~ 2/x at large x.
    """
    positive = x > 0
    h = np.divide(-np.expm1(-x), x, out=np.ones_like(x), where=positive)
    small = x < _SERIES_BELOW
    d = np.divide(2.0 * (1.0 - h), x, out=np.zeros_like(x), where=~small)
    d -= np.where(small, 0.0, h * h)
    xs = x[small]
    series = np.zeros_like(xs)
    for coefficient in _D_COEFFICIENTS[::-1]:  # Horner, then the overall factor x
        series = series * xs + coefficient
    d[small] = series * xs
    return h, d


def theta2(s, a, sigma0, sigma_eq) -> np.ndarray:
    """Eq. 1 of the paper: <Θ²>(s) for the running mean of an Ornstein-Uhlenbeck link angle.

    <Θ²>(s) = 2σ_eq² (as - 1 + e^{-as})/(as)² + (σ0² - σ_eq²)(1 - e^{-as})²/(as)².

    Evaluated as σ_eq² d(as) + σ0² h(as)² with h(x) = (1 - e^{-x})/x and d(x) = 2(1 - h)/x - h²
    (both non-negative; d by its series at small x), which is accurate to ~1e-15 relative for
    every a·s >= 0, gives σ0² at s = 0, and never overflows (→ 2σ_eq²/(as) at large a·s).

    Parameters
    ----------
    s : array_like
        Bridge length in links (s >= 0); algorithms.md takes s = n - 1.
    a : array_like
        Relaxation rate per link (a >= 0).
    sigma0, sigma_eq : array_like
        Standard deviations of the first link angle and of the stationary link angle.
    All four broadcast together; they must be finite and non-negative.

    Returns
    -------
    ndarray
        <Θ²>, of the inputs' common floating dtype (float32 stays float32, integers give
        float64). The arithmetic is float64 throughout; float32 results are the correctly
        rounded float64 value in nearly every case.

    Examples
    --------
    >>> theta2([0.0, 1e-20, 1.0, 1e6], a=1.0, sigma0=0.5, sigma_eq=0.3)
    array([2.50000000e-01, 2.50000000e-01, 1.30150524e-01, 1.79999980e-07])
    """
    arrays = []
    for value, what in ((s, "s"), (a, "a"), (sigma0, "sigma0"), (sigma_eq, "sigma_eq")):
        array = np.asarray(value)
        if array.dtype.kind not in "biuf":
            raise ValueError(f"{what} must be real numbers, got dtype {array.dtype}")
        if array.dtype.kind == "f" and array.dtype.itemsize > 8:
            raise ValueError(f"{what} is {array.dtype}: theta2 computes in float64 only")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{what} contains NaN or inf")
        if np.any(array < 0):
            raise ValueError(f"{what} must be non-negative")
        arrays.append(array)
    # Python scalars do not set the precision (float32 arrays with a=0.4 stay float32).
    strong = [array.dtype for value, array in zip((s, a, sigma0, sigma_eq), arrays, strict=True)
              if isinstance(value, np.generic) or not isinstance(value, int | float)]
    dtype = np.result_type(*strong) if strong else np.dtype(np.float64)
    if dtype.kind != "f":
        dtype = np.dtype(np.float64)
    s64, a64, sigma0_64, sigma_eq64 = np.broadcast_arrays(
        *[array.astype(np.float64) for array in arrays])
    h, d = _eq1_terms(np.ascontiguousarray(a64 * s64))
    result = sigma_eq64**2 * d + sigma0_64**2 * h**2
    return result.astype(dtype, copy=False)


def fit_theta2(s, theta2_values, weights=None) -> Fit:
    """Fit a, σ0 and σ_eq of Eq. 1 to measured <Θ²>(s) by bounded (weighted) least squares.

    Parameters
    ----------
    s : array_like
        Lengths in links (>= 0; algorithms.md: s = n - 1, the alternative s = n is the
        caller's choice).
    theta2_values : array_like
        Measured <Θ²> at each s (radians²).
    weights : array_like, optional
        Inverse variances of ``theta2_values`` (1 / stderr²), taken as absolute; without them
        the covariance is scaled by the residual variance (needs at least 4 points).

    Returns
    -------
    Fit
        ``value`` = a; ``params``: ``a``, ``sigma0``, ``sigma_eq``, ``sigma0_sq``,
        ``sigma_eq_sq``, ``chi2``, ``dof``. Eq. 1 is linear in the variances, so the fit and its
        covariance are in (a, σ0², σ_eq²) (``param_names``): that stays well defined when a
        fitted σ sits at its bound 0, where the covariance of σ itself would not be.

    Notes
    -----
    Over the paper's short range (s = 1..9) the cost can have two minima of nearly equal
    depth in a (for a, σ0, σ_eq = 0.4, 0.5, 0.3 the second is near a = 1.4 and fits the
    exact curve to 0.5 %), so at percent-level noise on <Θ²> the estimate of a is bimodal
    and its linearised stderr understates the scatter; use :func:`bootstrap` there. The
    global minimum is found by profiling the variances out on a grid of a (1e-4 to 1e3
    over the median s) before polishing.

    Examples
    --------
    >>> s = np.arange(1.0, 10.0)
    >>> fit = fit_theta2(s, theta2(s, 0.4, 0.5, 0.3))
    >>> [round(fit.params[k], 6) for k in ("a", "sigma0", "sigma_eq")]
    [0.4, 0.5, 0.3]
    """
    from scipy import optimize

    s = _real_array(s, "s")
    y = _real_array(theta2_values, "theta2_values")
    if len(s) != len(y):
        raise ValueError(f"s and theta2_values have different lengths ({len(s)} and {len(y)})")
    if np.any(s < 0) or np.any(y < 0):
        raise ValueError("s and theta2_values must be non-negative")
    needed = 4 if weights is None else 3
    if len(s) < needed:
        raise ValueError(f"fitting the 3 parameters of Eq. 1 needs at least {needed} points, "
                         f"got {len(s)}")
    w = _weights(weights, len(s), "s")
    if w is None:
        w = np.ones_like(y)
    root_w = np.sqrt(w)

    def residuals(p: np.ndarray) -> np.ndarray:
        h, d = _eq1_terms(p[0] * s)
        return root_w * (p[2] * d + p[1] * h * h - y)

    def jacobian(p: np.ndarray) -> np.ndarray:
        h, d = _eq1_terms(p[0] * s)
        # d/da by a central difference: the closed form cancels at small a·s as Eq. 1 does.
        step = 1e-6 * max(p[0], 1e-3)
        up = _eq1_terms((p[0] + step) * s)
        down = _eq1_terms(max(p[0] - step, 0.0) * s)
        width = p[0] + step - max(p[0] - step, 0.0)
        da = (p[2] * (up[1] - down[1]) + p[1] * (up[0] ** 2 - down[0] ** 2)) / width
        return root_w[:, None] * np.column_stack([da, h * h, d])

    # The cost has local minima in a, but Eq. 1 is linear in (σ0², σ_eq²): profile them out by
    # non-negative least squares on a log grid of a, then polish all three together.
    s_scale = float(np.median(s[s > 0])) if np.any(s > 0) else 1.0

    def profile(a: float) -> tuple[float, np.ndarray]:
        h, d = _eq1_terms(a * s)
        variances, norm = optimize.nnls(root_w[:, None] * np.column_stack([h * h, d]),
                                        root_w * y)
        return norm, variances

    grid = np.logspace(-4, 3, 141) / s_scale
    costs = np.array([profile(a)[0] for a in grid])
    lowest = int(np.argmin(costs))
    if lowest in (0, len(grid) - 1):
        raise ValueError("a, σ0 and σ_eq are not identifiable from these points: the best a "
                         f"is at the end of the search range ({grid[lowest]:.3g}; "
                         "a flat <Θ²> means a → 0, a 1/s decay a → ∞)")
    # Polish from the three deepest local minima of the profile: two basins can be within
    # the grid's resolution of each other.
    interior = np.arange(1, len(grid) - 1)
    minima = interior[(costs[1:-1] <= costs[:-2]) & (costs[1:-1] <= costs[2:])]
    best = None
    for k in minima[np.argsort(costs[minima])][:3]:
        start = np.concatenate([[grid[k]], profile(grid[k])[1]])
        start = np.maximum(start, 1e-9 * np.array([grid[k], *[max(float(y.max()), 1e-300)] * 2]))
        result = optimize.least_squares(residuals, start, jac=jacobian, bounds=(0, np.inf),
                                        x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15)
        if best is None or result.cost < best.cost:
            best = result
    information = best.jac.T @ best.jac
    if np.linalg.cond(information) > 1e14:
        raise ValueError("a, σ0 and σ_eq are not identifiable from these points (the fit "
                         "degenerates, e.g. a → 0 or a flat <Θ²>)")
    covariance = np.linalg.inv(information)
    chi2 = 2.0 * float(best.cost)
    dof = len(s) - 3
    if weights is None:
        covariance *= chi2 / dof
    a, sigma0_sq, sigma_eq_sq = (float(v) for v in best.x)
    params = {"a": a, "sigma0": math.sqrt(sigma0_sq), "sigma_eq": math.sqrt(sigma_eq_sq),
              "sigma0_sq": sigma0_sq, "sigma_eq_sq": sigma_eq_sq,
              "chi2": chi2, "dof": dof}
    return Fit("a", a, float(np.sqrt(covariance[0, 0])), params,
               ("a", "sigma0_sq", "sigma_eq_sq"), covariance,
               "lsq" if weights is None else "wls", len(s), float(s.min()), float(s.max()),
               variable="s", unit="points")

