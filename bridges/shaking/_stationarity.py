"""Burn-in by a stationarity test on the packing fraction.

A shaken bed compacts from its first deposit towards a steady state. Configurations count as
steady-state samples only after φ has stopped drifting. The test compares successive windows
(in the manner of Geweke's diagnostic): the series after a candidate burn-in ``b`` is
stationary when the mean of its first fifth agrees with the mean of its last half within
``z`` standard errors, **and** a straight line through it changes by less than ``z`` of its
error over the span. The burn-in is the first candidate (a cycle of the series) from which
the rest passes, with at least ``min_points`` points left.

The noise scale comes from the last half only, the part most likely steady: a transient at
the start of a window would otherwise inflate its own error bar and pass itself. With
several independent runs (rows of ``phi``) the error of a window mean is the spread of the
runs' window means over sqrt(runs), honest about correlations in time; with one run it is
the spread of the last half's values over sqrt(points), which ignores the autocorrelation,
so it understates the error and makes the test stricter (a later burn-in), never laxer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bridges import _validate as check

__all__ = ["Stationarity", "stationarity"]


@dataclass(frozen=True, eq=False)
class Stationarity:
    """Result of :func:`stationarity`.

    Attributes
    ----------
    cycles : ndarray
        Cycle of each point of the series.
    phi : ndarray
        φ at each cycle, averaged over runs.
    burn_in : int or None
        First cycle from which the series is stationary; None when no candidate passes (the
        runs were too short to reach the steady state).
    steady_phi, steady_phi_err : float
        Mean φ from ``burn_in`` on and its standard error (NaN when ``burn_in`` is None).
    drift, drift_err : float
        The fitted change of φ over the stationary part (NaN when ``burn_in`` is None).
    """

    cycles: np.ndarray
    phi: np.ndarray
    burn_in: int | None
    steady_phi: float
    steady_phi_err: float
    drift: float
    drift_err: float

    def reached_before(self, cycle: int) -> bool:
        """Whether the steady state was reached by ``cycle`` (e.g. the first kept one)."""
        return self.burn_in is not None and self.burn_in <= cycle


def _test(cycles: np.ndarray, values: np.ndarray) -> tuple[bool, float, float, float]:
    """(first fifth agrees with last half, drift, drift_err, noise) of one tail."""
    runs, points = values.shape
    n_first, n_last = max(2, points // 5), points // 2
    first, last = values[:, :n_first], values[:, points - n_last:]
    mean = values.mean(axis=0)
    if runs > 1:
        e_first = first.mean(axis=1).std(ddof=1) / math.sqrt(runs)
        e_last = last.mean(axis=1).std(ddof=1) / math.sqrt(runs)
        # noise of one point of the run-mean series
        noise = float(last.std(axis=0, ddof=1).mean()) / math.sqrt(runs)
    else:
        noise = float(last.std(ddof=1))
        e_first, e_last = noise / math.sqrt(n_first), noise / math.sqrt(n_last)
    shift = abs(float(first.mean() - last.mean()))
    x = cycles - cycles.mean()
    slope = float(x @ (mean - mean.mean()) / (x @ x))
    span = float(cycles[-1] - cycles[0])
    drift, drift_err = slope * span, noise / math.sqrt(float(x @ x)) * span
    return shift, math.hypot(e_first, e_last), drift, drift_err


def stationarity(cycles, phi, *, z: float = 2.0, min_points: int = 8) -> Stationarity:
    """The burn-in of a φ series: the first cycle from which it is stationary.

    Parameters
    ----------
    cycles : array_like of int, shape (T,)
        Increasing cycles at which φ was measured.
    phi : array_like, shape (T,) or (runs, T)
        φ of one run, or of independent runs at the same cycles.
    z : float
        Allowed deviation in standard errors (both tests).
    min_points : int
        Fewest points after the burn-in (at least 4).

    Returns
    -------
    Stationarity

    Examples
    --------
    >>> cycles = np.arange(0, 400, 5)
    >>> rng = np.random.default_rng(0)
    >>> phi = 0.59 - 0.03 * np.exp(-cycles / 40) + 0.0005 * rng.standard_normal(len(cycles))
    >>> result = stationarity(cycles, phi)
    >>> 100 <= result.burn_in <= 250, round(result.steady_phi, 3)
    (True, 0.59)
    """
    cycles = np.asarray(cycles)
    values = np.atleast_2d(np.asarray(phi, dtype=float))
    if cycles.ndim != 1 or cycles.dtype.kind not in "iu":
        raise ValueError("cycles must be a 1-D integer array")
    if values.ndim != 2 or values.shape[1] != len(cycles):
        raise ValueError(f"phi must have shape (T,) or (runs, T) with T = {len(cycles)}, got "
                         f"{np.shape(phi)}")
    if not np.all(np.isfinite(values)):
        raise ValueError("phi must be finite")
    if np.any(np.diff(cycles) <= 0):
        raise ValueError("cycles must be increasing")
    z = check.real(z, "z")
    if z <= 0:
        raise ValueError(f"z must be positive, got {z}")
    min_points = check.count(min_points, "min_points", 4)
    nan = math.nan
    for start in range(len(cycles) - min_points + 1):
        tail, tail_cycles = values[:, start:], cycles[start:]
        shift, shift_err, drift, drift_err = _test(tail_cycles, tail)
        if shift <= z * shift_err and abs(drift) <= z * drift_err:
            steady = tail.mean(axis=1)
            err = (float(steady.std(ddof=1) / math.sqrt(len(steady))) if len(steady) > 1
                   else float(tail.std(ddof=1) / math.sqrt(tail.size)))
            return Stationarity(cycles, values.mean(axis=0), int(cycles[start]),
                                float(tail.mean()), err, drift, drift_err)
    return Stationarity(cycles, values.mean(axis=0), None, nan, nan, nan, nan)
