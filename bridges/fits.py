"""Fits of the paper's laws: α, τ, ν, Eq. 1, with error bars.

Every fit returns a :class:`Fit`. Its ``stderr`` is the analytic one (Fisher information for
the maximum-likelihood fits, the least-squares covariance otherwise), which treats bridges as
independent draws. Bridges of one configuration are not independent, so the reference error
bar is :func:`bootstrap` over configurations; the figures and the comparison with the paper
quote the bootstrap stderr, with the analytic one beside it as a check.

- :func:`exponential`: α of P(n) ∝ e^{-αn} (linear bridges), maximum likelihood of the
  truncated discrete law by default, ``method="lsq"`` for the paper's least squares on ln P.
- :func:`power_law`: τ of P(n) ∝ n^{-τ} (all bridges, n >= 7), discrete maximum likelihood
  (Clauset, Shalizi & Newman 2009) by default, ``method="lsq"`` on a log-binned histogram.
- :func:`scaling`: ν of y ∝ x^ν by weighted least squares in log-log.
- :func:`theta2`: Eq. 1, <Θ²>(s), evaluated stably for every a·s >= 0; :func:`fit_theta2`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy import optimize, special

from bridges._hurwitz import log_moments

__all__ = [
    "Bootstrap",
    "Fit",
    "bootstrap",
    "exponential",
    "fit_theta2",
    "power_law",
    "scaling",
    "theta2",
]


def _format_pm(value: float, stderr: float) -> str:
    """``value ± stderr`` with the stderr to two significant digits."""
    if not np.isfinite(stderr) or stderr <= 0:
        return f"{value:.6g} ± {stderr:.2g}"
    digits = max(0, 1 - math.floor(math.log10(stderr)))
    return f"{value:.{digits}f} ± {stderr:.{digits}f}"


def _format_bound(bound: float) -> str:
    if math.isinf(bound):
        return "∞"
    return f"{bound:g}"


@dataclass(frozen=True, eq=False)
class Fit:
    """The result of a fit.

    Attributes
    ----------
    name : str
        Symbol of the fitted quantity, e.g. ``"α"``.
    value, stderr : float
        The estimate and its analytic standard error.
    params : Mapping[str, float]
        Every parameter of the fitted law (read-only), e.g. ``alpha`` and ``log_norm`` (the
        fitted ln P(n) is ``log_norm - alpha * n``).
    param_names : tuple of str
        The fitted parameters, in the order of the rows of ``covariance``.
    covariance : ndarray, shape (p, p)
        Covariance of the fitted parameters (read-only).
    method : str
        ``"mle"``, ``"lsq"`` or ``"wls"``.
    n_used : int
        Number of data points (bridges for size fits, points for curve fits) used.
    n_min, n_max : float
        The range of the independent variable used; ``n_max`` is ``inf`` for an unbounded law.
    variable, unit : str
        Name of the independent variable and of what ``n_used`` counts (for display).
    """

    name: str
    value: float
    stderr: float
    params: Mapping[str, float]
    param_names: tuple[str, ...]
    covariance: np.ndarray
    method: str
    n_used: int
    n_min: float
    n_max: float
    variable: str = "n"
    unit: str = "bridges"

    def __post_init__(self) -> None:
        covariance = np.array(self.covariance, dtype=np.float64, copy=True)
        covariance.setflags(write=False)
        object.__setattr__(self, "covariance", covariance)
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))

    @property
    def param_stderr(self) -> dict[str, float]:
        """Standard error of each fitted parameter (square roots of the covariance diagonal)."""
        return {name: float(np.sqrt(max(self.covariance[k, k], 0.0)))
                for k, name in enumerate(self.param_names)}

    def __str__(self) -> str:
        return (f"{self.name} = {_format_pm(self.value, self.stderr)} ({self.method}, "
                f"{self.variable}={_format_bound(self.n_min)}..{_format_bound(self.n_max)}, "
                f"{self.n_used} {self.unit})")

    def __repr__(self) -> str:
        return f"Fit({self})"


# ------------------------------------------------------------------------------ validation
def _real_array(values, what: str) -> np.ndarray:
    """A finite, non-empty 1-D float64 array, or ValueError naming the problem."""
    try:
        array = np.asarray(values)
    except ValueError as error:  # ragged input
        raise ValueError(f"{what} must be a 1-D array of numbers ({error})") from None
    if array.dtype.kind not in "biuf":
        raise ValueError(f"{what} must contain real numbers, got dtype {array.dtype}")
    array = np.asarray(array, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"{what} must be 1-D, got shape {array.shape}")
    if array.size == 0:
        raise ValueError(f"{what} is empty")
    bad = ~np.isfinite(array)
    if bad.any():
        raise ValueError(f"{what} contains NaN or inf (first at index {int(np.argmax(bad))})")
    return array


def _sizes(sizes, n_min: int, n_max: int | None) -> tuple[np.ndarray, int, int | None]:
    """Validated integer sizes inside [n_min, n_max], and the validated bounds."""
    if isinstance(n_min, bool) or not float(n_min).is_integer() or n_min < 1:
        raise ValueError(f"n_min must be a positive integer, got {n_min!r}")
    n_min = int(n_min)
    if n_max is not None:
        if isinstance(n_max, bool) or not float(n_max).is_integer() or n_max <= n_min:
            raise ValueError(f"n_max must be an integer above n_min={n_min}, got {n_max!r}")
        n_max = int(n_max)
    array = _real_array(sizes, "sizes")
    if np.any(array < 0):
        raise ValueError(f"sizes must be non-negative, got {array.min():g}")
    if np.any(array != np.round(array)):
        raise ValueError("sizes must be whole numbers")
    if np.any(array >= 2.0**53):
        raise ValueError(f"sizes must be below 2^53, got {array.max():g}")
    keep = array >= n_min
    if n_max is not None:
        keep &= array <= n_max
    used = array[keep].astype(np.int64)
    if used.size == 0:
        upper = "" if n_max is None else f"..{n_max}"
        raise ValueError(f"no sizes in the fit range n={n_min}{upper} "
                         f"(sizes span {array.min():g}..{array.max():g})")
    return used, n_min, n_max


def _line(x: np.ndarray, y: np.ndarray, weights: np.ndarray | None):
    """Weighted straight line y = intercept + slope x: (slope, intercept, covariance, chi2).

    Without weights the covariance is scaled by the residual variance (needs >= 3 points);
    with weights (inverse variances of y) it is the absolute (X^T W X)^-1 (>= 2 points).
    chi2 is the weighted residual sum of squares.
    """
    needed = 3 if weights is None else 2
    if len(x) < needed:
        raise ValueError(f"a straight-line fit needs at least {needed} points here, "
                         f"got {len(x)}")
    if np.ptp(x) == 0:
        raise ValueError("all x values are equal: the slope is undetermined")
    w = np.ones_like(x) if weights is None else weights
    design = np.column_stack([x, np.ones_like(x)])
    normal = design.T @ (design * w[:, None])
    coefficients = np.linalg.solve(normal, design.T @ (w * y))
    residuals = y - design @ coefficients
    chi2 = float(np.sum(w * residuals**2))
    covariance = np.linalg.inv(normal)
    if weights is None:
        covariance = covariance * chi2 / (len(x) - 2)
    return float(coefficients[0]), float(coefficients[1]), covariance, chi2


def _method(method: str, allowed: tuple[str, ...]) -> str:
    if method not in allowed:
        raise ValueError(f"method must be one of {allowed}, got {method!r}")
    return method


# ----------------------------------------------------------------------------- exponential
def _truncated_geometric(alpha: float, span: int) -> tuple[float, float]:
    """Mean and variance of k in P(k) ∝ e^{-αk}, k = 0..span."""
    k = np.arange(span + 1, dtype=np.float64)
    exponent = -alpha * k
    weights = np.exp(exponent - exponent.max())
    weights /= weights.sum()
    mean = float(weights @ k)
    return mean, float(weights @ (k - mean) ** 2)


def exponential(sizes, n_min: int = 2, n_max: int | None = None, method: str = "mle") -> Fit:
    """Fit α of the discrete exponential law P(n) ∝ e^{-αn} on n_min <= n <= n_max.

    Parameters
    ----------
    sizes : array_like of int
        Bridge sizes (e.g. of linear bridges). Sizes outside [n_min, n_max] are ignored.
    n_min, n_max : int
        Fit range; ``n_max=None`` is no upper bound.
    method : {"mle", "lsq"}
        ``"mle"`` (default): maximum likelihood of the law truncated to the range, which is
        normalised over it. For ``n_max=None`` it is closed form: with k̄ the mean of
        n - n_min, α = ln(1 + 1/k̄) and stderr = (N k̄ (1 + k̄))^{-1/2} (Fisher information);
        with ``n_max`` the likelihood equation is solved numerically and stderr =
        (N Var_α(n))^{-1/2}. ``"lsq"``: the paper's style, ordinary least squares of
        ln P(n) against n over the non-empty sizes of the range (up to the largest observed
        size when ``n_max`` is None), P normalised over the range; stderr from the residuals.
        Dropping empty sizes and taking logarithms of small counts bias it (see the tests).

    Returns
    -------
    Fit
        ``value`` = α; ``params``: ``alpha``, ``p`` (= e^{-α}, the extension probability),
        ``log_norm`` (the fitted ln P(n) is ``log_norm - alpha * n`` over the range).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> sizes = 1 + rng.geometric(1 - np.exp(-0.5), size=20000)  # P(n) ∝ e^{-n/2}, n >= 2
    >>> print(exponential(sizes))
    α = 0.5018 ± 0.0036 (mle, n=2..∞, 20000 bridges)
    """
    _method(method, ("mle", "lsq"))
    used, n_min, n_max = _sizes(sizes, n_min, n_max)
    count = len(used)
    if method == "lsq":
        top = n_max if n_max is not None else int(used.max())
        counts = np.bincount(used - n_min, minlength=top - n_min + 1)
        n = np.arange(n_min, top + 1, dtype=np.float64)
        filled = counts > 0
        slope, intercept, covariance, _ = _line(
            n[filled], np.log(counts[filled] / count), None)
        alpha = -slope
        return Fit("α", alpha, float(np.sqrt(covariance[0, 0])),
                   {"alpha": alpha, "p": math.exp(-alpha), "log_norm": intercept},
                   ("alpha", "log_norm"), covariance * np.array([[1, -1], [-1, 1]]),
                   "lsq", count, n_min, top)

    mean_k = float(np.mean(used - n_min))
    if mean_k == 0:
        raise ValueError(f"every size equals n_min={n_min}: α is unbounded (no decay seen)")
    if n_max is None:
        alpha = math.log1p(1.0 / mean_k)
        variance = mean_k * (1.0 + mean_k)
        log_norm = alpha * n_min - math.log1p(mean_k)  # ln(1 - e^-α) + α n_min
    else:
        span = n_max - n_min
        if span > 10**6:
            raise ValueError(f"n_max - n_min = {span} is over 10^6 sizes: use n_max=None "
                             "(the untruncated law) instead")
        if mean_k == span:
            raise ValueError(f"every size equals n_max={n_max}: α is unbounded (growth)")

        def excess(alpha: float) -> float:
            return _truncated_geometric(alpha, span)[0] - mean_k

        low, high = -1.0, 1.0
        while excess(low) < 0:
            low *= 2
        while excess(high) > 0:
            high *= 2
        alpha = optimize.brentq(excess, low, high, xtol=1e-14, rtol=1e-14)
        variance = _truncated_geometric(alpha, span)[1]
        log_norm = alpha * n_min - float(special.logsumexp(-alpha * np.arange(span + 1)))
    stderr = 1.0 / math.sqrt(count * variance)
    return Fit("α", alpha, stderr, {"alpha": alpha, "p": math.exp(-alpha), "log_norm": log_norm},
               ("alpha",), [[stderr**2]], "mle", count, n_min,
               math.inf if n_max is None else n_max)


# ------------------------------------------------------------------------------ power law
def _log_bins(n_min: int, top: int, ratio: float) -> np.ndarray:
    """Integer bin edges n_min = e_0 < e_1 < ... with e_{k+1} ≈ ratio e_k; last edge > top."""
    edges = [n_min]
    while edges[-1] <= top:
        edges.append(max(edges[-1] + 1, round(edges[-1] * ratio)))
    return np.array(edges, dtype=np.int64)


def power_law(sizes, n_min: int = 7, method: str = "mle", bin_ratio: float = 2.0) -> Fit:
    """Fit τ of the discrete power law P(n) ∝ n^{-τ} on n >= n_min.

    Parameters
    ----------
    sizes : array_like of int
        Bridge sizes (all bridges in the paper); sizes below n_min are ignored.
    n_min : int
        Lower end of the fit range (the paper fits n >= 7).
    method : {"mle", "lsq"}
        ``"mle"`` (default): discrete maximum likelihood (Clauset, Shalizi & Newman 2009,
        Eq. 3.5), P(n) = n^{-τ}/ζ(τ, n_min), solved from the likelihood equation
        mean(ln n) = -ζ'(τ, n_min)/ζ(τ, n_min); stderr from the observed Fisher information,
        (N Var_τ(ln n))^{-1/2}. ``"lsq"``: ordinary least squares of ln(density) against
        ln(n) on a log-binned histogram (integer bin edges growing by ``bin_ratio``; density =
        count / (N × integers in the bin); n = geometric mean of the bin's first and last
        integer), non-empty bins only; stderr from the residuals.
    bin_ratio : float
        Growth factor of the log bins (``lsq`` only).

    Returns
    -------
    Fit
        ``value`` = τ; ``params``: ``tau``, ``log_norm`` (fitted ln P(n) = log_norm - τ ln n).

    Examples
    --------
    >>> rng = np.random.default_rng(2)
    >>> sizes = np.floor(7 * rng.random(5000) ** (-1 / 1.5))  # ≈ P(n) ∝ n^-2.5 tail
    >>> fit = power_law(sizes)
    >>> fit.method, fit.n_used
    ('mle', 5000)
    """
    _method(method, ("mle", "lsq"))
    used, n_min, _ = _sizes(sizes, n_min, None)
    count = len(used)
    if method == "lsq":
        if not bin_ratio > 1:
            raise ValueError(f"bin_ratio must be > 1, got {bin_ratio!r}")
        top = int(used.max())
        edges = _log_bins(n_min, top, bin_ratio)
        counts = np.histogram(used, bins=edges)[0]
        widths = np.diff(edges)
        centres = np.sqrt(edges[:-1] * (edges[1:] - 1.0))
        filled = counts > 0
        slope, intercept, covariance, _ = _line(
            np.log(centres[filled]), np.log(counts[filled] / (count * widths[filled])), None)
        tau = -slope
        return Fit("τ", tau, float(np.sqrt(covariance[0, 0])),
                   {"tau": tau, "log_norm": intercept}, ("tau", "log_norm"),
                   covariance * np.array([[1, -1], [-1, 1]]), "lsq", count, n_min, top)

    mean_log = float(np.mean(np.log(used)))
    if mean_log == math.log(n_min):
        raise ValueError(f"every size equals n_min={n_min}: τ is unbounded (no tail seen)")

    def excess(tau: float) -> float:
        return log_moments(tau, n_min)[1] - mean_log

    # E_τ[ln n] ≈ ln n_min + 1/(τ - 1) near τ = 1, above the log of any size below 2^53:
    # the root always lies above ``low``.
    low = 1.0 + 1e-9
    high = 2.0
    while excess(high) > 0:
        high = 1.0 + 2.0 * (high - 1.0)
        if high > 1e4:
            raise ValueError("τ is unbounded: the sizes barely exceed n_min")
    tau = optimize.brentq(excess, low, high, xtol=1e-13, rtol=1e-14)
    log_zeta, _, variance = log_moments(tau, n_min)
    stderr = 1.0 / math.sqrt(count * variance)
    return Fit("τ", tau, stderr, {"tau": tau, "log_norm": -log_zeta}, ("tau",), [[stderr**2]],
               "mle", count, n_min, math.inf)


# -------------------------------------------------------------------------------- scaling
def scaling(x, y, weights=None, name: str = "ν") -> Fit:
    """Exponent of y ∝ x^ν by (weighted) least squares of ln y against ln x.

    Parameters
    ----------
    x, y : array_like
        Positive, finite, same length (e.g. x = n - 1 and y = R_n).
    weights : array_like, optional
        Inverse variances of ln y (for y with standard error σ_y: (y / σ_y)²). They are taken
        as absolute: the covariance is (XᵀWX)⁻¹, and ``params["chi2"]`` against
        ``params["dof"]`` says whether the scatter agrees with them. Without weights:
        ordinary least squares, covariance scaled by the residual variance (at least 3
        points).
    name : str
        Symbol shown for the exponent.

    Returns
    -------
    Fit
        ``value`` = exponent; ``params``: ``exponent``, ``log_prefactor`` (ln y = log_prefactor
        + exponent ln x), ``chi2`` (weighted residual sum of squares) and ``dof``.

    Examples
    --------
    >>> x = np.arange(1.0, 10.0)
    >>> print(scaling(x, 2 * x**0.6 * (1 + 0.01 * np.cos(x))))
    ν = 0.5997 ± 0.0038 (lsq, x=1..9, 9 points)
    """
    x = _real_array(x, "x")
    y = _real_array(y, "y")
    if len(x) != len(y):
        raise ValueError(f"x and y have different lengths ({len(x)} and {len(y)})")
    if np.any(x <= 0) or np.any(y <= 0):
        raise ValueError("x and y must be positive for a log-log fit")
    w = None
    if weights is not None:
        w = _real_array(weights, "weights")
        if len(w) != len(x):
            raise ValueError(f"weights has length {len(w)} but x has {len(x)}")
        if np.any(w <= 0):
            raise ValueError("weights must be positive")
    slope, intercept, covariance, chi2 = _line(np.log(x), np.log(y), w)
    dof = len(x) - 2
    return Fit(name, slope, float(np.sqrt(covariance[0, 0])),
               {"exponent": slope, "log_prefactor": intercept,
                "chi2": chi2, "dof": dof},
               ("exponent", "log_prefactor"), covariance, "lsq" if w is None else "wls",
               len(x), float(x.min()), float(x.max()), variable="x", unit="points")


# ---------------------------------------------------------------------------------- Eq. 1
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
    w = np.ones_like(y)
    if weights is not None:
        w = _real_array(weights, "weights")
        if len(w) != len(y):
            raise ValueError(f"weights has length {len(w)} but s has {len(s)}")
        if np.any(w <= 0):
            raise ValueError("weights must be positive")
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


# ------------------------------------------------------------------------------ bootstrap
@dataclass(frozen=True, eq=False)
class Bootstrap:
    """Bootstrap over configurations of a fit.

    Attributes
    ----------
    estimate : Fit or float
        The fit on all configurations.
    stderr : float
        Standard deviation of the fitted value over the replicates (the reference error bar).
    param_stderr : Mapping[str, float]
        The same for every entry of ``estimate.params`` (empty for a plain float estimate).
    replicates : ndarray
        The fitted value of each successful replicate (read-only).
    n_boot, n_failed, n_configurations : int
        Replicates drawn, replicates whose fit raised ValueError (left out; e.g. a resample
        with no size in the fit range), configurations resampled.
    """

    estimate: Fit | float
    stderr: float
    param_stderr: Mapping[str, float]
    replicates: np.ndarray
    n_boot: int
    n_failed: int
    n_configurations: int

    def interval(self, level: float = 0.6827) -> tuple[float, float]:
        """Central percentile interval of the replicates holding ``level`` of them.

        Robust where the replicates are not Gaussian (e.g. a bimodal Eq. 1 fit, see
        :func:`fit_theta2`), where ``stderr`` is inflated by the minority mode.
        """
        if not 0 < level < 1:
            raise ValueError(f"level must be in (0, 1), got {level!r}")
        low, high = np.quantile(self.replicates, [(1 - level) / 2, (1 + level) / 2])
        return float(low), float(high)

    def __str__(self) -> str:
        value = self.estimate.value if isinstance(self.estimate, Fit) else self.estimate
        name = self.estimate.name if isinstance(self.estimate, Fit) else "value"
        failed = f", {self.n_failed} failed" if self.n_failed else ""
        return (f"{name} = {_format_pm(value, self.stderr)} (bootstrap over "
                f"{self.n_configurations} configurations, {self.n_boot} replicates{failed})")


def _pool(configurations: Sequence, picks: np.ndarray, arrays: bool):
    chosen = [configurations[k] for k in picks]
    return np.concatenate(chosen) if arrays else chosen


def bootstrap(fit: Callable[..., Fit | float], configurations: Sequence, n_boot: int = 1000,
              seed: int | np.random.Generator | None = None, **kwargs) -> Bootstrap:
    """Bootstrap a fit over configurations: resample configurations with replacement.

    Parameters
    ----------
    fit : callable
        ``fit(data, **kwargs)`` returning a :class:`Fit` or a float, e.g. ``exponential``.
    configurations : sequence
        One entry per configuration (independent packing). If every entry is a 1-D array
        (e.g. its bridge sizes) the fit receives the concatenation of the resampled entries;
        otherwise (e.g. bridge tables) it receives the list of resampled entries, which every
        function of :mod:`bridges.stats` accepts.
    n_boot : int
        Number of replicates.
    seed : int or numpy.random.Generator
        Randomness of the resampling.
    **kwargs
        Passed on to ``fit``.

    Returns
    -------
    Bootstrap

    Examples
    --------
    >>> rng = np.random.default_rng(3)
    >>> per_configuration = [1 + rng.geometric(0.4, size=200) for _ in range(50)]
    >>> result = bootstrap(exponential, per_configuration, n_boot=200, seed=4)
    >>> result.n_configurations, result.n_failed
    (50, 0)
    """
    if len(configurations) < 2:
        raise ValueError(f"bootstrap over configurations needs at least 2, "
                         f"got {len(configurations)}")
    if isinstance(n_boot, bool) or int(n_boot) != n_boot or n_boot < 2:
        raise ValueError(f"n_boot must be an integer >= 2, got {n_boot!r}")
    arrays = all(isinstance(c, np.ndarray | list | tuple) and np.ndim(c) == 1
                 and np.asarray(c).dtype.names is None for c in configurations)
    if arrays:
        configurations = [np.asarray(c) for c in configurations]
    everything = np.arange(len(configurations))
    estimate = fit(_pool(configurations, everything, arrays), **kwargs)
    names = list(estimate.params) if isinstance(estimate, Fit) else []
    rng = np.random.default_rng(seed)
    values, params, failed = [], [], 0
    for _ in range(int(n_boot)):
        picks = rng.integers(0, len(configurations), len(configurations))
        try:
            replicate = fit(_pool(configurations, picks, arrays), **kwargs)
        except ValueError:
            failed += 1
            continue
        if isinstance(replicate, Fit):
            values.append(replicate.value)
            params.append([replicate.params[name] for name in names])
        else:
            values.append(float(replicate))
    if len(values) < max(2, n_boot // 2):
        raise ValueError(f"{failed} of {n_boot} bootstrap replicates failed: too few "
                         f"configurations for this fit")
    values = np.array(values)
    values.setflags(write=False)
    spread = np.std(np.array(params), axis=0, ddof=1) if names else []
    return Bootstrap(estimate, float(np.std(values, ddof=1)),
                     MappingProxyType(dict(zip(names, map(float, spread), strict=True))),
                     values, int(n_boot), failed, len(configurations))
