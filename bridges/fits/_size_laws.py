"""The size laws: α of the exponential law, τ of the power law, and scaling exponents ν."""

from __future__ import annotations

import math

import numpy as np

from bridges import _validate as check
from bridges._hurwitz import log_moments
from bridges.fits._fit import Fit, _real_array, _weights
from bridges.stats import log_bin_edges

__all__ = ["exponential", "power_law", "scaling"]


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
    upper = "" if n_max is None else f"..{n_max}"
    if used.size == 0:
        raise ValueError(f"no sizes in the fit range n={n_min}{upper} "
                         f"(sizes span {array.min():g}..{array.max():g})")
    # One populated size says nothing about how P(n) falls off: the estimate would be a
    # confident number fixed by the range's bounds alone, not by the data.
    if used.min() == used.max():
        raise ValueError(f"all {used.size} sizes in the fit range n={n_min}{upper or '..∞'} "
                         f"are {used[0]}: a fit needs at least two populated sizes to see a "
                         f"decay")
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

    Raises
    ------
    ValueError
        Invalid sizes or bounds, or fewer than two distinct sizes in the range (one size
        shows no decay: α would be set by the range alone).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> sizes = 1 + rng.geometric(1 - np.exp(-0.5), size=20000)  # P(n) ∝ e^{-n/2}, n >= 2
    >>> print(exponential(sizes))
    α = 0.5018 ± 0.0036 (mle, n=2..∞, 20000 bridges)
    """
    from scipy import optimize, special

    check.choice(method, ("mle", "lsq"), "method")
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
    if n_max is None:
        alpha = math.log1p(1.0 / mean_k)
        variance = mean_k * (1.0 + mean_k)
        log_norm = alpha * n_min - math.log1p(mean_k)  # ln(1 - e^-α) + α n_min
    else:
        span = n_max - n_min
        if span > 10**6:
            raise ValueError(f"n_max - n_min = {span} is over 10^6 sizes: use n_max=None "
                             "(the untruncated law) instead")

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

    Raises
    ------
    ValueError
        Invalid sizes or bounds, or fewer than two distinct sizes at or above ``n_min`` (no
        tail is seen).

    Examples
    --------
    >>> rng = np.random.default_rng(2)
    >>> sizes = np.floor(7 * rng.random(5000) ** (-1 / 1.5))  # ≈ P(n) ∝ n^-2.5 tail
    >>> fit = power_law(sizes)
    >>> fit.method, fit.n_used
    ('mle', 5000)
    """
    from scipy import optimize

    check.choice(method, ("mle", "lsq"), "method")
    used, n_min, _ = _sizes(sizes, n_min, None)
    count = len(used)
    if method == "lsq":
        if not bin_ratio > 1:
            raise ValueError(f"bin_ratio must be > 1, got {bin_ratio!r}")
        top = int(used.max())
        edges = log_bin_edges(n_min, top, bin_ratio)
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
def scaling(x, y, *, weights, sigma_floor: float | None = None, name: str = "ν") -> Fit:
    """Exponent of y ∝ x^ν by (weighted) least squares of ln y against ln x.

    Every caller says which fit it makes: ``weights=None`` is the unweighted fit (the
    recipe of :func:`nu`), an array is a weighted fit and then needs ``sigma_floor``. A
    point whose y is nearly deterministic (R_2 of dimers is the contact distance, spread
    ~1e-5) would otherwise get a weight that pins the line through it.

    Parameters
    ----------
    x, y : array_like
        Positive, finite, same length (e.g. x = n - 1 and y = R_n).
    weights : array_like or None
        Required keyword. None: ordinary least squares, covariance scaled by the residual
        variance (at least 3 points). An array: inverse variances of ln y (for y with
        standard error σ_y: (y / σ_y)²), taken as absolute after the floor: the covariance
        is (XᵀWX)⁻¹, and ``params["chi2"]`` against ``params["dof"]`` says whether the
        scatter agrees with them.
    sigma_floor : float, optional
        Required with weights: the smallest standard error of ln y a point may claim (the
        weights are capped at ``sigma_floor**-2``). 0 keeps the weights as given, for
        weights that are known not to be degenerate.
    name : str
        Symbol shown for the exponent.

    Returns
    -------
    Fit
        ``value`` = exponent; ``params``: ``exponent``, ``log_prefactor`` (ln y = log_prefactor
        + exponent ln x), ``chi2`` (weighted residual sum of squares), ``dof`` and
        ``sigma_floor`` (NaN unweighted).

    Examples
    --------
    >>> x = np.arange(1.0, 10.0)
    >>> print(scaling(x, 2 * x**0.6 * (1 + 0.01 * np.cos(x)), weights=None))
    ν = 0.5997 ± 0.0038 (lsq, x=1..9, 9 points)
    """
    x = _real_array(x, "x")
    y = _real_array(y, "y")
    if len(x) != len(y):
        raise ValueError(f"x and y have different lengths ({len(x)} and {len(y)})")
    if np.any(x <= 0) or np.any(y <= 0):
        raise ValueError("x and y must be positive for a log-log fit")
    w = _weights(weights, len(x), "x")
    if w is None:
        if sigma_floor is not None:
            raise ValueError("sigma_floor applies to weights; weights=None is unweighted")
        floor = math.nan
    else:
        if sigma_floor is None:
            raise ValueError("a weighted fit needs sigma_floor (the smallest error of ln y a "
                             "point may claim; 0 for none): a near-exact point would pin it")
        floor = check.non_negative(sigma_floor, "sigma_floor")
        if floor > 0:
            w = np.minimum(w, floor**-2.0)
    slope, intercept, covariance, chi2 = _line(np.log(x), np.log(y), w)
    dof = len(x) - 2
    return Fit(name, slope, float(np.sqrt(covariance[0, 0])),
               {"exponent": slope, "log_prefactor": intercept,
                "chi2": chi2, "dof": dof, "sigma_floor": floor},
               ("exponent", "log_prefactor"), covariance, "lsq" if w is None else "wls",
               len(x), float(x.min()), float(x.max()), variable="x", unit="points")
