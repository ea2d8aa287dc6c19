"""Amplitude -> steady-state packing fraction, from the table that scripts/calibrate.py wrote.

The table (``bridges/data/shaking_calibration.csv``) lists, per row, an amplitude and the MC
phase settings it was run with, and the measured steady-state bulk packing fraction, its
standard error and the order parameters. Its ``#`` header records the scale it was made at.
"""

from __future__ import annotations

import os
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from bridges.shaking._simulate import ShakeSettings

__all__ = ["amplitude_for_phi", "calibration_table", "settings_for_phi"]

TABLE = Path(__file__).resolve().parent.parent / "data" / "shaking_calibration.csv"
_MC_COLUMNS = ("mc_sweeps", "mc_step", "mc_bias")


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

    Rows of the table sharing the same MC settings form one branch; the first branch (in
    table order) whose packing fractions bracket ``phi`` is used, and ``log(amplitude)`` is
    interpolated linearly in phi between its two bracketing rows.

    Parameters
    ----------
    phi : float
    settings : ShakeSettings, optional
        Settings to start from; the branch's ``mc_sweeps``, ``mc_step`` and ``mc_bias``
        replace its own. The table was made with the defaults of every other setting.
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
        If no branch of the table reaches ``phi`` (the message gives the range covered).
    """
    phi = float(phi)
    table = calibration_table(path)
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
        rows = np.all(keys == keys[start], axis=1)
        order = np.argsort(table["phi"][rows])
        phis = table["phi"][rows][order]
        amplitudes = table["amplitude"][rows][order]
        if len(phis) >= 2 and phis[0] <= phi <= phis[-1]:
            amplitude = float(np.exp(np.interp(phi, phis, np.log(amplitudes))))
            sweeps, step, bias = keys[start]
            chosen = replace(settings or ShakeSettings(), mc_sweeps=int(sweeps),
                             mc_step=float(step), mc_bias=float(bias))
            return amplitude, chosen
    if branch is not None:
        raise ValueError(f"phi = {phi} is outside branch {branch} of the calibration")
    raise ValueError(f"phi = {phi} is outside the calibrated range "
                     f"[{table['phi'].min():.4f}, {table['phi'].max():.4f}]")


def amplitude_for_phi(phi: float, path: str | os.PathLike | None = None) -> float:
    """Amplitude giving steady-state bulk packing fraction ``phi``; see :func:`settings_for_phi`.

    Use the settings :func:`settings_for_phi` returns with it: at the lowest amplitudes the
    table's rows use a stronger MC phase than the default.
    """
    return settings_for_phi(phi, path=path)[0]
