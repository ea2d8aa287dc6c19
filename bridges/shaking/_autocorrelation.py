"""Integrated autocorrelation time of a series of measurements along shaking runs.

Successive configurations of a run are correlated: a mean over ``N`` of them has the variance
of a mean over ``N / tau_int`` independent ones, with the integrated autocorrelation time

    tau_int = 1 + 2 * sum_{k >= 1} rho(k)

in units of the sampling interval (1 for uncorrelated samples; ``(1 + a) / (1 - a)`` for an
AR(1) process ``x_t = a x_{t-1} + noise``). The sum is cut at a self-consistent window
(Sokal's automatic windowing), because the estimated ``rho(k)`` at large lags is noise
whose sum does not converge.

:func:`independent_spacing` turns ``tau_int`` into the spacing from which two configurations
are as good as independent; :func:`read_decorrelation` reads back the table
``scripts/decorrelation.py`` writes from these, and :func:`decorrelation_summary` says what
that table means for the spacing of the paper's configurations.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass

import numpy as np

from bridges import _validate as check
from bridges import paths
from bridges._format import value_with_error

__all__ = ["Autocorrelation", "DecorrelationRow", "autocorrelation_time",
           "decorrelation_summary", "decorrelation_table", "independent_spacing",
           "read_decorrelation"]

# Below this many samples per run the window (a few tau_int) cannot be told from the series.
MIN_SAMPLES = 10


@dataclass(frozen=True, eq=False)
class Autocorrelation(check.FrozenArrays):
    """Result of :func:`autocorrelation_time`.

    Attributes
    ----------
    tau_int, tau_int_err : float
        Integrated autocorrelation time in sampling intervals, and its statistical error
        (Madras and Sokal: ``tau_int * sqrt(2 (2 window + 1) / (runs * samples))``).
    window : int
        The lag (in sampling intervals) at which the sum was cut.
    acf : ndarray, shape (window + 1,)
        Normalised autocorrelation at lags 0..window, pooled over runs (``acf[0] == 1``).
    runs, samples : int
        Independent runs and samples per run.
    interval : float
        Time (e.g. cycles) between samples, the unit ``tau_int`` is converted with.
    mean, mean_err : float
        Mean of all samples and its standard error, correlations within runs included
        (``sqrt(variance tau_int / (runs samples))``).
    variance : float
        Variance of the samples about their run's mean.
    """

    tau_int: float
    tau_int_err: float
    window: int
    acf: np.ndarray
    runs: int
    samples: int
    interval: float
    mean: float
    mean_err: float
    variance: float

    @property
    def tau_int_time(self) -> float:
        """``tau_int`` in units of time (``tau_int * interval``), e.g. cycles."""
        return self.tau_int * self.interval

    @property
    def tau_int_time_err(self) -> float:
        return self.tau_int_err * self.interval

    @property
    def effective_samples(self) -> float:
        """Independent samples the series is worth: ``runs * samples / tau_int``."""
        return self.runs * self.samples / self.tau_int

    def correlation(self, lag: float, tau_int: float | None = None) -> float:
        """Correlation of two samples ``lag`` apart (in units of time, like ``interval``).

        The series is modelled as the AR(1) process of the same ``tau_int`` (an exponential
        decay), so that any lag, beyond the window too, has a value: ``a ** (lag /
        interval)`` with ``a = (tau_int - 1) / (tau_int + 1)``, 0 when ``tau_int <= 1``.
        ``tau_int`` (in sampling intervals) replaces the measured one, e.g. to propagate
        its error.
        """
        lag = check.non_negative(lag, "lag")
        tau = self.tau_int if tau_int is None else check.real(tau_int, "tau_int")
        if tau <= 1.0:
            return 0.0 if lag > 0 else 1.0
        return ((tau - 1.0) / (tau + 1.0)) ** (lag / self.interval)

    def effective_configurations(self, runs: int, per_run: int, spacing: float,
                                 tau_int: float | None = None) -> float:
        """Independent configurations worth ``per_run`` configurations ``spacing`` apart
        (units of ``interval``) in each of ``runs`` independent runs.

        ``runs * per_run / (1 + 2 sum_{j=1}^{per_run - 1} (1 - j / per_run) rho(j
        spacing))``, ``rho`` from :meth:`correlation` (whose ``tau_int`` it passes on).
        """
        runs = check.count(runs, "runs", 1)
        per_run = check.count(per_run, "per_run", 1)
        spacing = check.positive(spacing, "spacing")
        inflation = 1.0 + 2.0 * sum((1.0 - j / per_run) * self.correlation(j * spacing, tau_int)
                                    for j in range(1, per_run))
        return runs * per_run / inflation


def autocorrelation_time(series, *, interval: float = 1.0, c: float = 5.0) -> Autocorrelation:
    """Integrated autocorrelation time of a series, or of independent runs of it.

    The autocovariance at lag ``k`` is the usual biased estimate (sum over the ``T - k``
    pairs, divided by ``T``) about each run's own mean, computed by FFT and averaged over
    runs; ``rho(k)`` is it over the lag-0 value. ``tau_int(M) = 1 + 2 sum_{k=1}^{M} rho(k)``
    is cut at the smallest window ``M`` with ``M >= c tau_int(M)`` (Sokal's automatic
    windowing: A. D. Sokal, "Monte Carlo methods in statistical mechanics: foundations and
    new algorithms", Cargèse lectures 1996, section 3; N. Madras and A. D. Sokal, J. Stat.
    Phys. 50, 109 (1988), whose error formula is reported). For an exponential decay
    (``rho(k) = exp(-k / tau_exp)``, ``tau_int ~ 2 tau_exp``) the tail left out is about
    ``exp(-2 c)`` of ``tau_int``; centring each run on its own mean biases ``tau_int`` low
    by a relative ``O(tau_int / samples)``, and leaves offsets between runs out of it (the
    runs are independent, so they do not correlate samples).

    Parameters
    ----------
    series : array_like, shape (samples,) or (runs, samples)
        Equally spaced measurements of one run, or of independent runs of equal length.
    interval : float, optional
        Time between samples (e.g. cycles), for :attr:`Autocorrelation.tau_int_time` and
        the spacings of :meth:`Autocorrelation.effective_configurations`; ``tau_int``
        itself is in samples.
    c : float, optional
        Window factor (Sokal recommends 4-10; emcee uses 5).

    Returns
    -------
    Autocorrelation

    Raises
    ------
    ValueError
        If the series has NaN or infinite values, fewer than 10 samples per run, no
        variance (every run constant: its autocorrelation is undefined), or is too short
        for its own correlations (no window up to half its length satisfies ``M >= c
        tau_int(M)``, or the sum at the window is not positive).

    Examples
    --------
    An AR(1) process with coefficient 0.5 has ``tau_int = (1 + 0.5) / (1 - 0.5) = 3``:

    >>> rng = np.random.default_rng(1)
    >>> noise = rng.standard_normal((4, 5000))
    >>> x = np.zeros_like(noise)
    >>> for t in range(1, x.shape[1]):
    ...     x[:, t] = 0.5 * x[:, t - 1] + noise[:, t]
    >>> result = autocorrelation_time(x, interval=5)
    >>> abs(result.tau_int - 3) < 3 * result.tau_int_err, round(result.tau_int_time / 15, 1)
    (True, 1.0)
    """
    values = np.asarray(series, dtype=float)
    if values.ndim == 1:
        values = values[np.newaxis, :]
    if values.ndim != 2 or values.shape[0] < 1:
        raise ValueError(f"series must have shape (samples,) or (runs, samples), got "
                         f"{np.shape(series)}")
    interval = check.positive(interval, "interval")
    c = check.positive(c, "c")
    runs, samples = values.shape
    bad = ~np.isfinite(values)
    if bad.any():
        run, sample = np.argwhere(bad)[0]
        raise ValueError(f"series has {int(bad.sum())} NaN or infinite values (the first in "
                         f"run {run}, sample {sample}): drop or fill them first")
    if samples < MIN_SAMPLES:
        raise ValueError(f"series too short: {samples} samples per run, at least "
                         f"{MIN_SAMPLES} are needed")
    if np.all(np.ptp(values, axis=1) == 0):
        raise ValueError("series has no variance (every run is constant): its "
                         "autocorrelation time is undefined")
    centred = values - values.mean(axis=1, keepdims=True)
    size = 1 << int(2 * samples - 1).bit_length()  # zero padding: no wrap-around products
    spectrum = np.fft.rfft(centred, n=size, axis=1)
    autocovariance = np.fft.irfft(spectrum * spectrum.conj(), n=size, axis=1)[:, :samples]
    autocovariance = autocovariance.mean(axis=0) / samples
    variance = float(autocovariance[0])
    rho = autocovariance / variance
    tau = 1.0 + 2.0 * np.cumsum(rho[1:])  # tau[M - 1] = tau_int(M)
    windows = np.arange(1, samples)
    found = np.flatnonzero((windows >= c * tau) & (windows <= samples // 2))
    if found.size == 0:
        raise ValueError(f"series too short for its correlations: no window up to "
                         f"{samples // 2} samples reaches {c:g} tau_int (tau_int at that "
                         f"window: {tau[samples // 2 - 1]:.3g} samples); measure longer runs")
    window = int(windows[found[0]])
    tau_int = float(tau[window - 1])
    if tau_int <= 0:
        # a true tau_int is positive; a sum this negative is the noise of a short series
        raise ValueError(f"series too short: its autocorrelation sums to tau_int = "
                         f"{tau_int:.3g} <= 0 at the window of {window} samples")
    total = runs * samples
    tau_err = tau_int * math.sqrt(2.0 * (2 * window + 1) / total)
    mean_err = math.sqrt(variance * tau_int / total)
    return Autocorrelation(tau_int, tau_err, window, rho[:window + 1].copy(), runs, samples,
                           interval, float(values.mean()), mean_err, variance)


# ----------------------------------------------------------------- the committed table
DECORRELATION_CSV = "decorrelation.csv"
_COLUMNS = {"phi": float, "quantity": str, "tau_int_cycles": float, "tau_int_err": float,
            "samples": int, "runs": int, "interval": float, "spacing": float,
            "configurations": int, "effective_configurations": float,
            "effective_err": float, "error_inflation": float}


@dataclass(frozen=True)
class DecorrelationRow:
    """One row of ``paper/decorrelation.csv``: a quantity at one φ and one spacing.

    Attributes
    ----------
    phi : float
        Target packing fraction of the runs.
    quantity : str
        ``phi``, ``z``, ``fraction_in_bridges`` or ``n_linear``.
    tau_int_cycles, tau_int_err : float
        Integrated autocorrelation time in cycles and its error (NaN when the series could
        not give one).
    samples, runs : int
        Samples per run and runs it was measured on.
    interval : float
        Cycles between samples.
    spacing : float
        Cycles between the configurations of a run, for the protocol of the row.
    configurations : int
        Configurations of that protocol (runs x configurations per run).
    effective_configurations, effective_err : float
        The independent configurations they are worth, and its error from ``tau_int_err``.
    error_inflation : float
        Error bar of a mean over them relative to independent configurations
        (``sqrt(configurations / effective_configurations)``).
    """

    phi: float
    quantity: str
    tau_int_cycles: float
    tau_int_err: float
    samples: int
    runs: int
    interval: float
    spacing: float
    configurations: int
    effective_configurations: float
    effective_err: float
    error_inflation: float


def read_decorrelation(path: str | os.PathLike | None = None) -> list[DecorrelationRow]:
    """The rows of the decorrelation table (default ``paper/decorrelation.csv``).

    Raises
    ------
    FileNotFoundError
        If the file is absent (``python scripts/decorrelation.py`` writes it).
    ValueError
        If it lacks a column or a value does not parse.
    """
    path = paths.ROOT / "paper" / DECORRELATION_CSV if path is None else path
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        missing = set(_COLUMNS) - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f"{path} lacks the columns {sorted(missing)}")
        rows = []
        for line, record in enumerate(reader, start=2):
            try:
                rows.append(DecorrelationRow(**{name: convert(record[name])
                                                for name, convert in _COLUMNS.items()}))
            except ValueError as error:
                raise ValueError(f"{path}, line {line}: {error}") from None
    return rows


BRIDGE_QUANTITIES = ("fraction_in_bridges", "n_linear")


def independent_spacing(tau_int: float, interval: float, tolerance: float = 0.01) -> float:
    """Spacing (units of ``interval``) beyond which two configurations of a run are worth two
    independent ones to ``tolerance`` in error bars, for the AR(1) model of ``tau_int``
    (given in the same units): ``sqrt(1 + rho) <= 1 + tolerance``."""
    tau = check.positive(tau_int, "tau_int") / check.positive(interval, "interval")
    tolerance = check.positive(tolerance, "tolerance")
    if tau <= 1.0:
        return 0.0
    allowed = (1.0 + tolerance) ** 2 - 1.0
    return interval * max(math.log(allowed) / math.log((tau - 1.0) / (tau + 1.0)), 0.0)


def decorrelation_table(rows: list[DecorrelationRow]) -> str:
    """The rows of :func:`read_decorrelation` as a plain-text table, one line a row."""
    lines = [f"{'φ':>5} {'quantity':<20} {'τ_int (cycles)':>15} {'spacing':>8} "
             f"{'independent':>12} {'error bar x':>12}"]
    for row in rows:
        independent = f"{row.effective_configurations:.0f} of {row.configurations}"
        lines.append(f"{row.phi:>5g} {row.quantity:<20} "
                     f"{value_with_error(row.tau_int_cycles, row.tau_int_err):>15} "
                     f"{row.spacing:>8g} {independent:>12} {row.error_inflation:>12.3f}")
    return "\n".join(lines)


def decorrelation_summary(rows: list[DecorrelationRow], *, paper_spacing: float = 500.0,
                          close_spacing: float = 50.0) -> str:
    """What the table says, in two sentences: for the quantity that decorrelates slowest,
    the spacing from which configurations are independent (within 1 % in error bars, see
    :func:`independent_spacing`), so whether ``paper_spacing`` was needed (judged at
    ``tau_int`` two errors above its estimate), and what
    ``close_spacing`` would cost in error bars; then the same cost for the bridge statistics
    (``fraction_in_bridges``, ``n_linear``) when another quantity is slower.
    """
    measured = [row for row in rows if math.isfinite(row.tau_int_cycles)]
    if not measured:
        return "No quantity gave an autocorrelation time: the series were too short."

    def cost(slowest):
        inflation = {row.spacing: row.error_inflation for row in measured
                     if (row.phi, row.quantity) == (slowest.phi, slowest.quantity)}
        return inflation.get(close_spacing, math.nan) / inflation.get(paper_spacing, math.nan)

    slowest = max(measured, key=lambda row: row.tau_int_cycles)
    enough = independent_spacing(slowest.tau_int_cycles, slowest.interval)
    # the verdict allows for tau_int being underestimated by two of its errors
    cautious = independent_spacing(slowest.tau_int_cycles + 2 * slowest.tau_int_err,
                                   slowest.interval)
    verdict = ("was needed" if cautious >= paper_spacing
               else f"was more than needed ({cautious:.0f} would have done)")
    text = (f"{slowest.quantity} at φ {slowest.phi:g} decorrelates slowest (tau_int = "
            f"{value_with_error(slowest.tau_int_cycles, slowest.tau_int_err)} cycles): two "
            f"configurations of a run are independent to 1 % in error bars from "
            f"{enough:.0f} cycles apart ({cautious:.0f} at tau_int + 2σ), so "
            f"{paper_spacing:g} cycles apart {verdict}, and "
            f"{close_spacing:g} cycles apart would make its error bars {cost(slowest):.3f} "
            f"times those at {paper_spacing:g} for the same configurations.")
    bridges = [row for row in measured if row.quantity in BRIDGE_QUANTITIES]
    if bridges and slowest.quantity not in BRIDGE_QUANTITIES:
        bridge = max(bridges, key=lambda row: row.tau_int_cycles)
        text += (f" The bridge statistics decorrelate within "
                 f"{value_with_error(bridge.tau_int_cycles, bridge.tau_int_err)} cycles "
                 f"({bridge.quantity} at φ "
                 f"{bridge.phi:g}): at {close_spacing:g} cycles apart their error bars "
                 f"would be {cost(bridge):.3f} times those at {paper_spacing:g}.")
    return text
