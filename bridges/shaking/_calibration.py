"""Amplitude -> steady-state packing fraction, from the table that scripts/calibrate.py wrote.

The table (``bridges/data/shaking_calibration.csv``) lists, per row, an amplitude and the MC
phase settings it was run with, and the measured steady-state bulk packing fraction, its
standard error and the order parameters. Its ``#`` header records the scale it was made at.
Rows carry the size distribution of the grains they were run with (column ``diameter_sd``,
see :class:`bridges.ShakeSettings`; a table without the column is monodisperse), and a φ is
looked up among the rows of the distribution asked for only: polydisperse grains pack
denser at the same amplitude.
"""

from __future__ import annotations

import os
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from bridges.shaking._simulate import ShakeSettings

__all__ = ["amplitude_for_phi", "burn_in_for_phi", "calibrated_range", "calibration_table",
           "settings_for_phi"]

TABLE = Path(__file__).resolve().parent.parent / "data" / "shaking_calibration.csv"
_MC_COLUMNS = ("mc_sweeps", "mc_step", "mc_bias")
# Rows of one size distribution: diameter_sd equal to this absolute precision.
_SD_MATCH = 1e-6
# A fresh run whose steady phi (column burn_in_phi) falls short of its row's phi by more
# than this has not reached the row's steady state: its burn-in is no burn-in for that phi.
# About four times the largest first-half/second-half difference of the calibration rows.
PHI_REACHED_TOL = 0.004


@lru_cache(maxsize=4)
def _read(path: str) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    with open(path, encoding="utf-8") as handle:
        lines = handle.read().splitlines()
    header = tuple(line for line in lines if line.startswith("#"))
    rows = [line for line in lines if line and not line.startswith("#")]
    if len(rows) < 2:
        raise ValueError(f"{path}: no calibration rows")
    names = rows[0].split(",")
    data = np.array([[float(value) for value in row.split(",")] for row in rows[1:]])
    return header, {name: data[:, k] for k, name in enumerate(names)}


def _settings(settings) -> ShakeSettings:
    settings = settings if settings is not None else ShakeSettings()
    if not isinstance(settings, ShakeSettings):
        raise TypeError(f"settings must be a bridges.ShakeSettings, got "
                        f"{type(settings).__name__}")
    return settings


def _rows(table: dict, settings: ShakeSettings) -> dict[str, np.ndarray]:
    """The columns of the rows of the size distribution of ``settings``."""
    sd = table.get("diameter_sd", np.zeros_like(table["phi"]))
    rows = np.abs(sd - settings.diameter_sd) <= _SD_MATCH
    if not rows.any():
        raise ValueError(f"the calibration table has no rows for diameter_sd = "
                         f"{settings.diameter_sd:g} (it has {sorted(set(sd.tolist()))}); "
                         f"run scripts/calibrate.py --diameter-sd {settings.diameter_sd:g}")
    return {name: column[rows] for name, column in table.items() if name != "header"}


def calibrated_range(settings: ShakeSettings | None = None,
                     path: str | os.PathLike | None = None) -> tuple[float, float]:
    """Lowest and highest steady-state φ of the calibration rows of a size distribution.

    Parameters
    ----------
    settings : ShakeSettings, optional
        Its ``diameter_sd`` selects the rows (default monodisperse).
    path : path-like, optional
        Another table in the same format.

    Returns
    -------
    (float, float)

    Examples
    --------
    >>> low, high = calibrated_range()
    >>> low < 0.58 and high > 0.62
    True
    """
    table = _rows(calibration_table(path), _settings(settings))
    return float(table["phi"].min()), float(table["phi"].max())


def calibration_table(path: str | os.PathLike | None = None) -> dict[str, np.ndarray]:
    """The calibration table as columns (``amplitude``, ``mc_sweeps``, ..., ``phi``, ...).

    The ``#`` header lines (command, scale, other settings) are under the key ``"header"``.
    """
    header, columns = _read(str(path or TABLE))
    return {"header": np.array(header), **{k: v.copy() for k, v in columns.items()}}


def settings_for_phi(phi: float, settings: ShakeSettings | None = None,
                     path: str | os.PathLike | None = None,
                     branch: int | None = None) -> tuple[float, ShakeSettings]:
    """Amplitude and MC settings that give a steady-state bulk packing fraction ``phi``.

    Only the rows of the size distribution of ``settings`` (its ``diameter_sd``) are used.
    Among them, rows sharing the same MC settings form one branch; the first branch (in
    table order) whose packing fractions bracket ``phi`` is used, and ``log(amplitude)`` is
    interpolated linearly in phi between its two bracketing rows. A branch reaches up to
    the densest φ its amplitudes give: rows of lower amplitude that pack no denser (the
    branch saturated) are left out.

    The monodisperse rows are steady states of fresh deposits (each row shaken from a
    deposit of its own, as every ensemble run starts), so ``phi`` is the packing fraction an
    ensemble run reaches. Their first branch, the strong MC phase, spans the paper's φ =
    0.58-0.62 by the amplitude alone, as the paper varies its shaking amplitude alone; the
    weak MC phase is the second branch (``branch=1``).

    Parameters
    ----------
    phi : float
    settings : ShakeSettings, optional
        Settings to start from; the branch's ``mc_sweeps``, ``mc_step`` and ``mc_bias``
        replace its own. Its ``diameter_sd`` selects the rows. The table's header says
        with which other settings each distribution's rows were made.
    path : path-like, optional
        Another table in the same format.
    branch : int, optional
        Use this branch (0 for the first MC setting in table order, 1 for the next...)
        instead of the first that reaches ``phi``: where two branches overlap, the same φ
        is reached two ways (is the bridge statistics a function of φ alone?).

    Returns
    -------
    amplitude : float
    settings : ShakeSettings

    Raises
    ------
    ValueError
        If no branch of the table reaches ``phi`` (the message gives the range covered), or
        the table has no row of this size distribution.
    TypeError
        If ``settings`` is not a ShakeSettings.
    """
    amplitude, chosen, _ = _bracket(phi, settings, path, branch)
    return amplitude, chosen


def _bracket(phi, settings, path, branch) -> tuple[float, ShakeSettings, dict]:
    """(amplitude, settings, the two bracketing rows' columns) of :func:`settings_for_phi`."""
    phi = float(phi)
    settings = _settings(settings)
    table = _rows(calibration_table(path), settings)
    keys = np.column_stack([table[name] for name in _MC_COLUMNS])
    _, first = np.unique(keys, axis=0, return_index=True)
    starts = sorted(first)
    if branch is not None:
        if isinstance(branch, bool) or not isinstance(branch, int | np.integer):
            raise TypeError(f"branch must be an integer, got {type(branch).__name__}")
        if not 0 <= branch < len(starts):
            raise ValueError(f"branch must be in 0..{len(starts) - 1}, got {branch}")
        starts = [starts[branch]]
    for start in starts:
        rows = _monotone(table, np.flatnonzero(np.all(keys == keys[start], axis=1)))
        phis = table["phi"][rows]
        amplitudes = table["amplitude"][rows]
        if len(phis) >= 2 and phis[0] <= phi <= phis[-1]:
            amplitude = float(np.exp(np.interp(phi, phis, np.log(amplitudes))))
            sweeps, step, bias = keys[start]
            chosen = replace(settings, mc_sweeps=int(sweeps),
                             mc_step=float(step), mc_bias=float(bias))
            above = min(int(np.searchsorted(phis, phi)), len(phis) - 1)
            pair = rows[[max(above - 1, 0), above]]
            return amplitude, chosen, {name: column[pair] for name, column in table.items()}
    if branch is not None:
        raise ValueError(f"phi = {phi} is outside branch {branch} of the calibration")
    raise ValueError(f"phi = {phi} is outside the calibrated range "
                     f"[{table['phi'].min():.4f}, {table['phi'].max():.4f}] of diameter_sd "
                     f"{settings.diameter_sd:g}")


def _monotone(table: dict, rows: np.ndarray) -> np.ndarray:
    """The rows of one branch along which φ rises as the amplitude falls, in rising φ.

    From a fresh deposit a branch saturates: below some amplitude a weaker shaking no longer
    packs denser within the run, and φ(amplitude) turns over. Only the rows that pack denser
    than every row of higher amplitude are kept, so that log(amplitude) is a function of φ
    and the interpolation never mixes the two sides of the turn.
    """
    rows = rows[np.argsort(-table["amplitude"][rows], kind="stable")]
    phis = table["phi"][rows]
    denser = phis > np.maximum.accumulate(np.concatenate(([-np.inf], phis[:-1])))
    return rows[denser]


def burn_in_for_phi(phi: float, settings: ShakeSettings | None = None,
                    path: str | os.PathLike | None = None,
                    branch: int | None = None) -> int | None:
    """Cycles from a fresh deposit before φ is stationary, at the calibration of ``phi``.

    The larger ``burn_in`` of the two calibration rows that bracket ``phi`` on the branch
    :func:`settings_for_phi` chooses (column ``burn_in``, measured by
    ``scripts/calibrate.py --burn-in`` with :func:`bridges.shaking.stationarity` on one run
    of ``burn_in_run`` cycles of the table's system size).

    Parameters
    ----------
    phi, settings, path, branch
        As for :func:`settings_for_phi`.

    Returns
    -------
    int or None
        None when a bracketing row has no measured burn-in (``burn_in_run`` 0 or no such
        column), was not stationary within its run, or its run settled more than
        :data:`PHI_REACHED_TOL` below the row's φ (column ``burn_in_phi``: a fresh deposit
        that does not reach the row's own state within the run): the burn-in
        is then unknown, or longer than ``burn_in_run``.

    Examples
    --------
    >>> burn_in_for_phi(0.59)
    900
    """
    _, _, rows = _bracket(phi, settings, path, branch)
    values = rows.get("burn_in", np.array([np.nan]))
    if not np.all(np.isfinite(values)):
        return None
    reached = rows.get("burn_in_phi", rows["phi"])
    if np.any(~(reached >= rows["phi"] - PHI_REACHED_TOL)):
        return None
    return int(values.max())


def amplitude_for_phi(phi: float, path: str | os.PathLike | None = None) -> float:
    """Amplitude giving steady-state bulk packing fraction ``phi``; see :func:`settings_for_phi`.

    Use the settings :func:`settings_for_phi` returns with it: at the lowest amplitudes the
    table's rows use a stronger MC phase than the default.
    """
    return settings_for_phi(phi, path=path)[0]
