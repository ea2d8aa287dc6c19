"""The ν recipe: R_n ~ (n - 1)^ν of linear bridges from bridge tables, in one place."""

from __future__ import annotations

import numpy as np

from bridges import _validate as check
from bridges import stats
from bridges.fits._fit import Fit
from bridges.fits._size_laws import scaling

__all__ = ["NU_MIN_COUNT", "NU_SIGMA_FLOOR", "nu"]

# A size enters the fit only with at least this many bridges: with an unweighted fit every
# point counts alike, and the rms of fewer than ~10 end-to-end lengths scatters by more
# than ~10 % (the per-bridge spread of R_n is ~30 %), as much as ν changes R over the range.
NU_MIN_COUNT = 10
# The smallest error of ln R_n a size may claim in the weighted variant: 1 %, the scale of
# the contact tolerance band (1e-3..1e-2) that R_2, a contact distance, is exact within.
NU_SIGMA_FLOOR = 0.01
WEIGHTINGS = ("none", "counting")


def nu(tables, *, weighting: str = "none", n_min: int = 2, n_max: int | None = None,
       min_count: int = NU_MIN_COUNT, sigma_floor: float = NU_SIGMA_FLOOR,
       kind: str = "linear") -> Fit:
    """ν of R_n ∝ (n - 1)^ν, R_n the rms end-to-end length of linear bridges of size n.

    The recipe: **unweighted** least squares of ln R_n against ln(n - 1), as the
    paper draws a straight line through its points, over every size seen at least
    ``min_count`` times. Its error bar is the bootstrap over configurations
    (:func:`bridges.fits.bootstrap` with this function): the analytic stderr of an
    unweighted fit only measures the residuals. Counting weights are a variant, not the
    default: R_2 is the contact distance (spread ~1e-5 d), so its inverse-variance weight
    would be ~1e10 and pin the line through it, whatever the larger sizes say; and the
    deviations from a power law at small n are systematic, not counting noise.

    Parameters
    ----------
    tables
        A bridge table or a sequence of them (configurations); rows with a NaN end-to-end
        length (a bridge of ``kind`` that is not a simple path, under another
        ``linear_rule`` of :func:`bridges.find_bridges`) are left out.
    weighting : {"none", "counting"}
        ``"none"`` (default): ordinary least squares. ``"counting"``: weights (R/σ_R)²
        from the spread of R_n over bridges, capped at ``sigma_floor**-2``.
    n_min : int
        Smallest size in the fit: 2 (every size, default) or 3 to drop the dimers, whose R_2
        is the contact distance itself.
    n_max : int, optional
        Largest size in the fit (the ν fit range); default every size.
    min_count : int
        Fewest bridges a size needs to enter the fit (default :data:`NU_MIN_COUNT`).
    sigma_floor : float
        Floor of the error of ln R_n for ``"counting"`` (default :data:`NU_SIGMA_FLOOR`).
    kind : {"linear", "complex", "all"}

    Returns
    -------
    Fit
        From :func:`bridges.fits.scaling` (``method`` ``"lsq"`` or ``"wls"``).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> size = rng.integers(2, 9, 3000)
    >>> table = {"size": size, "kind": np.array(["linear"] * 3000),
    ...          "end_to_end": (size - 1) ** 0.6 * np.exp(0.1 * rng.standard_normal(3000))}
    >>> fit = nu(table)
    >>> fit.method, round(fit.value, 2)
    ('lsq', 0.6)
    """
    check.choice(weighting, WEIGHTINGS, "weighting")
    configurations = stats._configurations(tables)
    kept = []
    for table in configurations:
        values = np.asarray(table["end_to_end"], dtype=float)
        finite = np.isfinite(values)
        kept.append(table if finite.all()
                    else {name: np.asarray(table[name])[finite]
                          for name in ("size", "kind", "end_to_end")})
    moments = stats.mean_square(kept, "end_to_end", kind=kind, min_count=min_count)
    keep = moments.n >= check.count(n_min, "n_min", 2)
    if n_max is not None:
        keep &= moments.n <= check.count(n_max, "n_max", 3)
    links, rms, rms_err = moments.links[keep], moments.rms[keep], moments.rms_err[keep]
    if weighting == "none":
        return scaling(links, rms, weights=None)
    if not sigma_floor > 0:
        raise ValueError(f"sigma_floor must be > 0 for counting weights, got {sigma_floor!r}")
    # a size with no spread (dimers: R is the contact distance) takes the capped weight
    weights = np.where(rms_err > 0, (rms / np.where(rms_err > 0, rms_err, 1.0)) ** 2,
                       sigma_floor ** -2.0)
    return scaling(links, rms, weights=weights, sigma_floor=sigma_floor)
