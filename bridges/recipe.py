"""The paper's recipe for its headline numbers, in one place.

Every entry point that prints φ, Z, the fraction of grains in bridges, α, τ or ν (the
ensemble's summary, ``bridges ensemble``, ``bridges report``, the figure reports, the
fidelity study and the results table) takes them from here, so that they cannot disagree:

- **φ**: the solid fraction of the bulk slab, :data:`PHI_MARGIN` diameters from the floor,
  the free surface and (for measured packings) the side faces
  (:meth:`bridges.Packing.packing_fraction`); NaN for a bed too shallow for one.
- **Z, fraction in bridges**: means over configurations with their standard error.
- **α**: maximum likelihood of the truncated exponential law of linear-bridge sizes over
  n = :data:`ALPHA_N_MIN` .. :data:`ALPHA_N_MAX` (algorithms.md §2; :func:`bridges.fits.alpha`).
- **τ**: maximum likelihood of the discrete power law of all bridge sizes n >=
  :data:`TAU_N_MIN` (:func:`bridges.fits.tau`).
- **ν**: unweighted least squares of ln R_n on ln(n - 1) over the sizes of linear bridges
  seen at least :data:`bridges.fits.NU_MIN_COUNT` times (:func:`bridges.fits.nu`).
- **Error bars**: the bootstrap over configurations when there are two or more (the
  reference: bridges of one packing are not independent), the fit's analytic error
  otherwise; a bootstrap without spread or split between modes says so (:class:`Estimate`)
  instead of giving a number.

Other ranges and readings stay one call away in :mod:`bridges.fits`
(``fits.exponential(sizes, n_min=2, n_max=None)`` ...); what is printed here always names
its range.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bridges import fits, stats
from bridges._format import value_with_error

__all__ = [
    "ALPHA_N_MAX",
    "ALPHA_N_MIN",
    "N_BOOT",
    "PHI_MARGIN",
    "QUANTITIES",
    "TAU_N_MIN",
    "Estimate",
    "alpha",
    "bulk_packing_fraction",
    "estimate",
    "estimate_fit",
    "format_value",
    "headlines",
    "mean_estimate",
    "nu",
    "tau",
]

ALPHA_N_MIN, ALPHA_N_MAX = 2, 10
"""Fit range of α: the paper's linear bridges of n = 2..10 (its Fig. 3 stops there)."""
TAU_N_MIN = 7
"""Lower cut of the τ fit, the paper's n >= 7."""
PHI_MARGIN = 3.0
"""Margin (diameters) of the bulk slab in which φ is measured, as in the calibration."""
N_BOOT = 1000
"""Bootstrap replicates of the headline numbers."""

QUANTITIES = ("phi", "z", "fraction", "alpha", "tau", "nu")
"""The headline quantities, in the order they are printed."""

SYMBOLS = {"phi": "φ", "z": "Z", "fraction": "fraction in bridges", "alpha": "α",
           "tau": "τ", "nu": "ν"}
FIT_NAMES = {"alpha": f"MLE n = {ALPHA_N_MIN}..{ALPHA_N_MAX} (linear)",
             "tau": f"MLE n >= {TAU_N_MIN} (all)",
             "nu": f"unweighted LSQ of ln R_n on ln(n-1), linear, sizes seen >= "
                   f"{fits.NU_MIN_COUNT} times"}
# A bootstrap whose standard deviation exceeds the half-width of its central 68 % interval
# by this factor is not one bump: a minority of replicates sits in another mode (Eq. 1's
# plateau against its slope, a τ fit on a handful of large bridges), and a standard error
# would change with the rounding of which mode a replicate falls in.
_MODES_RATIO = 1.5


def format_value(value: float, stderr: float = math.nan, digits: int = 2) -> str:
    """``value ± stderr`` as every report prints it (see :func:`bridges._format`)."""
    return value_with_error(value, stderr, digits)


def bulk_packing_fraction(packing) -> float:
    """φ of the bulk slab (margin :data:`PHI_MARGIN`); NaN for a bed too shallow for one."""
    try:
        return packing.packing_fraction(margin=PHI_MARGIN)
    except ValueError:
        return math.nan


def alpha(tables) -> fits.Fit:
    """α of the recipe (n = 2..10, linear bridges, MLE) of a table or list of tables."""
    return fits.alpha(tables, n_min=ALPHA_N_MIN, n_max=ALPHA_N_MAX)


def tau(tables) -> fits.Fit:
    """τ of the recipe (n >= 7, all bridges, MLE) of a table or list of tables."""
    return fits.tau(tables, n_min=TAU_N_MIN)


def nu(tables) -> fits.Fit:
    """ν of the recipe (:func:`bridges.fits.nu` with its defaults)."""
    return fits.nu(tables)


@dataclass(frozen=True)
class Estimate:
    """One headline number: its value, error bar and how both were obtained.

    Attributes
    ----------
    quantity : str
        One of :data:`QUANTITIES`.
    value : float
        NaN when the data cannot give it (``note`` says why).
    stderr : float
        NaN when there is no error bar to give (``note`` says why).
    method : str
        The fit and its range, e.g. ``"MLE n = 2..10 (linear)"``, or ``"mean"``.
    error : str
        How ``stderr`` was obtained, e.g. ``"bootstrap over 12 configurations"``.
    note : str
        Why the value or its error is missing, or what is wrong with the bootstrap.
    interval : tuple of float or None
        The bootstrap's central 68 % interval, when there is one.
    fit : bridges.fits.Fit or None
        The fit on every configuration (for α, τ and ν).
    """

    quantity: str
    value: float
    stderr: float
    method: str
    error: str
    note: str = ""
    interval: tuple[float, float] | None = None
    fit: fits.Fit | None = None

    @property
    def symbol(self) -> str:
        return SYMBOLS.get(self.quantity, self.quantity)

    def text(self) -> str:
        """The value with its error bar, or with what stands in for it."""
        if not math.isfinite(self.value):
            return f"n/a ({self.note})" if self.note else "n/a"
        shown = format_value(self.value, self.stderr)
        if math.isfinite(self.stderr) or not self.note:
            return shown
        return f"{shown} ({self.note})"

    def __str__(self) -> str:
        details = "; ".join(part for part in (self.method, self.error) if part)
        return f"{self.symbol} = {self.text()}" + (f" ({details})" if details else "")


def _singular(unit: str) -> str:
    return unit[:-1] if unit.endswith("s") else unit


def estimate(quantity: str, configurations: Sequence, *, n_boot: int = N_BOOT,
             seed: int = 0, unit: str = "configurations") -> Estimate:
    """α, τ or ν of the recipe with its error bar.

    Parameters
    ----------
    quantity : {"alpha", "tau", "nu"}
    configurations : sequence
        Bridge tables (or anything :mod:`bridges.stats` takes), one per independent
        configuration; a single table counts as one.
    n_boot, seed
        Bootstrap replicates and seed, used when there are two or more configurations.
    unit : str
        What a configuration is, for the error's description (``"files"``, ``"blocks"``).

    Returns
    -------
    Estimate
        NaN value with the reason in ``note`` when the data cannot support the fit.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> tables = [{"size": 2 + rng.geometric(0.4, 300) - 1, "kind": ["linear"] * 300}
    ...           for _ in range(5)]
    >>> print(estimate("alpha", tables, n_boot=200))
    α = 0.502 ± 0.021 (MLE n = 2..10 (linear); bootstrap over 5 configurations)
    """
    if quantity not in FIT_NAMES:
        raise ValueError(f"quantity must be one of {sorted(FIT_NAMES)}, got {quantity!r}")
    configurations = stats._configurations(configurations)
    if quantity == "nu":
        return estimate_fit(nu, configurations, quantity=quantity, method=FIT_NAMES[quantity],
                            n_boot=n_boot, seed=seed, unit=unit)
    # the bootstrap resamples each configuration's sizes: much faster than lists of tables,
    # and the same fit as fits.alpha / fits.tau of the tables
    if quantity == "alpha":
        def size_fit(sizes):
            return fits.exponential(sizes, ALPHA_N_MIN, ALPHA_N_MAX)
        kind = "linear"
    else:
        def size_fit(sizes):
            return fits.power_law(sizes, TAU_N_MIN)
        kind = "all"
    return estimate_fit(size_fit, stats.by_configuration(configurations, "size", kind),
                        quantity=quantity, method=FIT_NAMES[quantity], n_boot=n_boot,
                        seed=seed, unit=unit)


def estimate_fit(fit, configurations: Sequence, *, quantity: str, method: str,
                 n_boot: int = N_BOOT, seed: int = 0,
                 unit: str = "configurations") -> Estimate:
    """Any fit with the recipe's error bar: bootstrap over two or more configurations,
    the analytic error for one, and what went wrong said instead of a number.

    Parameters
    ----------
    fit : callable
        ``fit(data)`` returning a :class:`bridges.fits.Fit`, as :func:`bridges.fits.bootstrap`
        takes it (e.g. :func:`bridges.fits.eq1`).
    configurations : sequence
        One entry per configuration: 1-D arrays (pooled by concatenation) or tables.
    quantity, method : str
        Name of the quantity and of the fit with its range, for :class:`Estimate`.
    n_boot, seed, unit
        As in :func:`estimate`.

    Returns
    -------
    Estimate
    """
    configurations = list(configurations)
    arrays = all(isinstance(c, np.ndarray) and c.ndim == 1 for c in configurations)
    try:
        whole = fit(np.concatenate(configurations) if arrays else configurations)
    except ValueError as error:
        return Estimate(quantity, math.nan, math.nan, method, "", str(error))
    if len(configurations) < 2:
        return Estimate(quantity, whole.value, whole.stderr, method,
                        f"analytic error (one {_singular(unit)}: no bootstrap)", fit=whole)
    try:
        boot = fits.bootstrap(fit, configurations, n_boot=n_boot, seed=seed)
    except ValueError as error:
        return Estimate(quantity, whole.value, math.nan, method, "",
                        f"no bootstrap: {error}", fit=whole)
    error = f"bootstrap over {len(configurations)} {unit}"
    interval = boot.interval()
    half_width = (interval[1] - interval[0]) / 2
    if not boot.stderr > 1e-9 * max(abs(whole.value), 1.0):
        return Estimate(quantity, whole.value, math.nan, method, error,
                        "the bootstrap has no spread: every resample gives the same value",
                        interval, whole)
    if boot.stderr > _MODES_RATIO * half_width:
        return Estimate(quantity, whole.value, math.nan, method, error,
                        f"the bootstrap splits between modes; 68 % interval "
                        f"{format_value(interval[0])} to {format_value(interval[1])}",
                        interval, whole)
    return Estimate(quantity, whole.value, boot.stderr, method, error, "", interval, whole)


def mean_estimate(quantity: str, values, *, unit: str = "configurations") -> Estimate:
    """The mean of per-configuration values (φ, Z, fraction) with its standard error."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return Estimate(quantity, math.nan, math.nan, "mean", "", "no finite value")
    if values.size == 1:
        return Estimate(quantity, float(values[0]), math.nan, "one value", "",
                        f"one {_singular(unit)}: no error bar")
    return Estimate(quantity, float(values.mean()),
                    float(values.std(ddof=1) / math.sqrt(values.size)), "mean",
                    f"standard error over {values.size} {unit}")


def headlines(configurations: Sequence, *, n_boot: int = N_BOOT, seed: int = 0,
              unit: str = "configurations") -> dict[str, Estimate]:
    """Every headline quantity of a list of analysed configurations.

    Parameters
    ----------
    configurations : sequence
        :class:`bridges.ensemble.AnalysedConfiguration` (which carry φ, Z and the
        fraction in bridges), or plain bridge tables (then only α, τ, ν).
    n_boot, seed, unit
        As in :func:`estimate`.

    Returns
    -------
    dict
        Quantity name -> :class:`Estimate`, in the order of :data:`QUANTITIES`.
    """
    found = {}
    attributes = {"phi": "packing_fraction", "z": "coordination",
                  "fraction": "fraction_in_bridges"}
    for quantity, attribute in attributes.items():
        if configurations and all(hasattr(c, attribute) for c in configurations):
            found[quantity] = mean_estimate(
                quantity, [getattr(c, attribute) for c in configurations], unit=unit)
    for quantity in ("alpha", "tau", "nu"):
        found[quantity] = estimate(quantity, configurations, n_boot=n_boot, seed=seed,
                                   unit=unit)
    return found
