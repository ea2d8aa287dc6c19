"""The paper's fits taken straight from bridge tables, in the form :func:`bootstrap` resamples.

Each function takes a bridge table or a list of them (one per configuration, as
:func:`bridges.ensemble.analyse` gives) and returns a :class:`Fit`, so that
``bootstrap(alpha, configurations)`` puts an error bar over configurations on it.
"""

from __future__ import annotations

import numpy as np

from bridges import stats
from bridges.fits._fit import Fit
from bridges.fits._size_laws import _line, exponential, power_law
from bridges.fits._theta2 import fit_theta2

__all__ = ["alpha", "eq1", "exponential_tail", "tau"]


def alpha(tables, n_min: int = 2, n_max: int | None = 10, method: str = "mle",
          kind: str = "linear") -> Fit:
    """α of P_lin(n) ∝ e^{-αn} (:func:`exponential`) of the bridges of ``kind``.

    Parameters
    ----------
    tables
        A bridge table or a list of them (configurations).
    n_min, n_max : int
        Fit range, by default the paper's n = 2..10 (algorithms.md §2).
    method : {"mle", "lsq"}
    kind : {"linear", "all"}
        Linear bridges (the paper) or every bridge (the alternative reading of P_lin).

    Returns
    -------
    Fit

    Examples
    --------
    >>> table = {"size": [2, 2, 2, 3, 3, 4], "kind": ["linear"] * 6}
    >>> round(alpha(table, n_max=None).value, 3)  # ln(1 + 1 / mean(n - 2))
    0.916
    """
    return exponential(stats.column(tables, "size", kind), n_min, n_max, method)


def tau(tables, n_min: int = 7, method: str = "mle") -> Fit:
    """τ of P(n) ∝ n^{-τ} of all bridges with n >= ``n_min`` (:func:`power_law`).

    Parameters
    ----------
    tables
        A bridge table or a list of them (configurations).
    n_min : int
        Lower cut, the paper's 7.
    method : {"mle", "lsq"}

    Returns
    -------
    Fit
    """
    return power_law(stats.column(tables, "size", "all"), n_min, method)


def eq1(tables, n_max: int = 10, s_offset: int = 1, weighted: bool = True,
        min_count: int = 2) -> Fit:
    """Eq. 1 fitted to <Θ²>(n) of linear bridges (:func:`fit_theta2`).

    Parameters
    ----------
    tables
        A bridge table or a list of them (configurations).
    n_max : int
        Largest size fitted (the paper's plots stop near 10).
    s_offset : int
        s = n - s_offset: 1 (links, the default reading, algorithms.md §3) or 0 (s = n).
    weighted : bool
        Weights 1 / stderr² of each <Θ²> (default); False for ordinary least squares.
    min_count : int
        Sizes seen fewer times are left out.

    Returns
    -------
    Fit
        ``value`` = a; ``params`` as :func:`fit_theta2`.
    """
    moments = stats.mean_square(tables, "theta", "linear", min_count)
    keep = (moments.n <= n_max) & (moments.mean_square_err > 0)
    weights = 1.0 / moments.mean_square_err[keep] ** 2 if weighted else None
    return fit_theta2(moments.n[keep] - s_offset, moments.mean_square[keep], weights)


def exponential_tail(tables, name: str = "base_extension", bins=20, x_min: float = 1.0,
                     kind: str = "linear") -> Fit:
    """Decay rate k of the pooled tail ln p(x/<x>) ≈ c − k x/<x> for x/<x> >= ``x_min``.

    The paper's Fig. 5 (b, d): log p(b) against b/<b> with an exponential tail. Ordinary
    least squares of ln density on the non-empty bins of
    :func:`bridges.stats.pooled` (``scale_by_mean=True``) whose centres are >= ``x_min``.

    Parameters
    ----------
    tables
        A bridge table or a list of them (configurations).
    name : str
        Column, by default ``"base_extension"``.
    bins : int or array_like
        Bins of x/<x>, as in :func:`bridges.stats.pooled`. Sparse far-tail bins (a count or
        two) bias the slope low, as for any least squares on logarithms of counts.
    x_min : float
        Start of the tail.
    kind : {"linear", "complex", "all"}

    Returns
    -------
    Fit
        ``value`` = k; ``params``: ``k``, ``log_norm`` (ln p = log_norm − k x/<x>).

    Raises
    ------
    ValueError
        Fewer than 3 non-empty tail bins.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> table = {"size": [2] * 5000, "kind": ["linear"] * 5000,
    ...          "base_extension": rng.exponential(1.0, 5000)}
    >>> round(exponential_tail(table, bins=np.linspace(0, 4, 17)).value, 2)
    1.04
    """
    histogram = stats.pooled(tables, name, kind, bins=bins, scale_by_mean=True)
    keep = (histogram.centres >= x_min) & (histogram.counts > 0)
    if keep.sum() < 3:
        raise ValueError(f"the tail x/<x> >= {x_min} has {int(keep.sum())} non-empty bins; "
                         "a fit needs 3")
    slope, intercept, covariance, _ = _line(histogram.centres[keep],
                                            np.log(histogram.density[keep]), None)
    return Fit("k", -slope, float(np.sqrt(covariance[0, 0])),
               {"k": -slope, "log_norm": intercept}, ("k", "log_norm"),
               covariance * np.array([[1, -1], [-1, 1]]), "lsq",
               int(histogram.counts[keep].sum()), float(x_min), float(histogram.edges[-1]),
               variable=f"{name}/<{name}>")
