"""The bridge table: one row per bridge, plain columns, CSV in and out.

Columns (design.md): ``size`` (int), ``kind`` (``"linear"`` or ``"complex"``),
``base_extension``, ``theta`` (radians), ``end_to_end`` (floats, NaN where undefined),
``n_base`` (int), ``members`` and ``base`` (tuples of grain indices; space-separated in CSV),
``spans_box`` (bool: the bridge is wider than half the periodic box, or wraps around it; see
:mod:`bridges._descriptors`). A table can be built from a :class:`~bridges.BridgeSet` or read
back from its CSV, so that a user can enter the pipeline with their own bridge table.

``spans_box`` is the one optional column: a table given without it (a CSV written before the
column existed, or a hand-made table of measured bridges, where nothing is periodic) is read
as spanning nothing, ``False`` on every row. Recompute the table with
:func:`bridges.find_bridges` to flag the spanning bridges of a periodic packing.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

import numpy as np

from bridges import _validate as check
from bridges._io import atomic_write

__all__ = ["COLUMNS", "KINDS", "BridgeTable", "read_table"]

COLUMNS = ("size", "kind", "base_extension", "theta", "end_to_end", "n_base", "members", "base",
           "spans_box")
_INTEGER = ("size", "n_base")
_FLOAT = ("base_extension", "theta", "end_to_end")
_IDS = ("members", "base")
_BOOL = ("spans_box",)
# Columns a table may lack, and the value every row then takes (see the module docstring).
_OPTIONAL = {"spans_box": False}
KINDS = ("linear", "complex")


class BridgeTable:
    """Columns of per-bridge values, all of one length.

    Parameters
    ----------
    columns : mapping of str to array-like
        Every name of ``COLUMNS`` (``spans_box`` may be left out: all False);
        ``members`` and ``base`` are sequences of index sequences.

    Examples
    --------
    >>> t = BridgeTable({"size": [2], "kind": ["linear"], "base_extension": [0.9],
    ...                  "theta": [0.3], "end_to_end": [1.0], "n_base": [4],
    ...                  "members": [(3, 7)], "base": [(0, 1, 2, 4)]})
    >>> len(t), t["size"], t["members"][0]
    (1, array([2]), (3, 7))
    """

    def __init__(self, columns):
        missing = [name for name in COLUMNS if name not in columns]
        if missing and set(missing) <= set(_OPTIONAL):
            rows = len(columns["size"])
            columns = {**columns, **{name: np.full(rows, _OPTIONAL[name]) for name in missing}}
            missing = []
        if missing:
            raise ValueError(f"bridge table lacks the columns {missing}")
        lengths = {name: len(columns[name]) for name in COLUMNS}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"bridge table columns differ in length: {lengths}")
        data = {}
        for name in _INTEGER:
            data[name] = np.asarray(columns[name], dtype=np.int64).reshape(-1)
        for name in _FLOAT:
            data[name] = np.asarray(columns[name], dtype=np.float64).reshape(-1)
        for name in _BOOL:
            flags = np.asarray(columns[name]).reshape(-1)
            if flags.dtype != np.bool_:
                raise ValueError(f"column {name!r} must be boolean, got {flags.dtype}")
            data[name] = flags
        kinds = np.asarray(columns["kind"], dtype=object).reshape(-1)
        bad = [k for k in kinds if k not in KINDS]
        if bad:
            raise ValueError(f"kind must be 'linear' or 'complex', got {bad[0]!r}")
        data["kind"] = kinds.astype(str)
        for name in _IDS:
            ids = np.empty(lengths[name], dtype=object)
            ids[:] = [tuple(int(i) for i in row) for row in columns[name]]
            data[name] = ids
        if np.any(data["size"] < 2):
            raise ValueError("bridge sizes must be >= 2")
        for name, count in (("members", "size"), ("base", "n_base")):
            for row, (ids, n) in enumerate(zip(data[name], data[count], strict=True)):
                if len(ids) != n:
                    raise ValueError(f"row {row}: {count} is {n} but {name} lists {len(ids)} "
                                     f"grains {ids}")
        for array in data.values():
            check.readonly(array)
        self._data = data

    @property
    def columns(self) -> tuple[str, ...]:
        return COLUMNS

    def __len__(self) -> int:
        return len(self._data["size"])

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._data:
            raise KeyError(f"no column {name!r}; columns are {COLUMNS}")
        return self._data[name]

    def __repr__(self) -> str:
        linear = int(np.sum(self._data["kind"] == "linear"))
        return f"BridgeTable({len(self)} bridges, {linear} linear)"

    def select(self, mask) -> BridgeTable:
        """The rows where a boolean mask is true, e.g. ``t.select(t["kind"] == "linear")``."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (len(self),):
            raise ValueError(f"mask must have shape ({len(self)},), got {mask.shape}")
        return BridgeTable({name: self._data[name][mask] for name in COLUMNS})

    def to_pandas(self):
        """The table as a :class:`pandas.DataFrame`, one row per bridge in table order.

        Columns, in the order of ``COLUMNS``: ``size`` and ``n_base`` int64,
        ``base_extension``, ``theta`` (radians) and ``end_to_end`` float64 (NaN where
        undefined), ``kind`` pandas' string dtype, ``spans_box`` bool, and ``members`` and
        ``base`` as Python lists of grain indices (object columns): ``len`` works on them,
        and ``DataFrame.explode("members")`` gives one row per member grain. (The CSV's
        space-separated form is what :meth:`to_csv` writes; the CSV stays the interchange
        format.) The index is a RangeIndex named ``bridge``. Lengths are in the packing's
        unit. The frame is a copy: changing it leaves the table as it is.

        Requires pandas (``pip install 'bridges[pandas]'``).

        Raises
        ------
        ImportError
            If pandas is not installed.

        Examples
        --------
        >>> import bridges as br
        >>> table = br.find_bridges(br.datasets.finney(), tol=0.02).table()
        >>> frame = table.to_pandas()
        >>> len(frame) == len(table), frame["kind"].unique().tolist()
        (True, ['linear'])
        >>> members = frame.explode("members")  # one row per member grain
        >>> members.groupby("bridge").size().equals(frame["size"])
        True
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("BridgeTable.to_pandas needs pandas: pip install "
                              "'bridges[pandas]' (or pip install 'pandas>=2')") from None
        data = {}
        for name in COLUMNS:
            values = self._data[name]
            if name in _IDS:
                data[name] = pd.Series([list(ids) for ids in values], dtype=object)
            elif name == "kind":
                data[name] = pd.Series(values, dtype="string")
            else:
                data[name] = pd.Series(values.copy())
        return pd.DataFrame(data, index=pd.RangeIndex(len(self), name="bridge"))

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write the table as CSV (atomic); floats round-trip exactly."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(COLUMNS)
        for row in range(len(self)):
            values = []
            for name in COLUMNS:
                value = self._data[name][row]
                if name in _FLOAT:
                    values.append(repr(float(value)))
                elif name in _IDS:
                    values.append(" ".join(map(str, value)))
                else:
                    values.append(str(value))
            writer.writerow(values)
        with atomic_write(path, "w") as handle:
            handle.write(buffer.getvalue())


def _flag(text: str) -> bool:
    """A boolean CSV cell: ``True``/``False`` as written by :meth:`BridgeTable.to_csv`."""
    if text not in ("True", "False"):
        raise ValueError(f"expected True or False, got {text!r}")
    return text == "True"


def read_table(path: str | os.PathLike) -> BridgeTable:
    """Read a bridge table written by :meth:`BridgeTable.to_csv` (or by hand, same columns).

    A file without the ``spans_box`` column (written before it existed) reads as spanning
    nothing (see the module docstring).

    Raises
    ------
    ValueError
        If a column is missing or a value does not parse.
    """
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        if reader.fieldnames is None:
            raise ValueError(f"{path}: empty file, expected a header with {COLUMNS}")
        missing = [name for name in COLUMNS if name not in reader.fieldnames]
        if missing and not set(missing) <= set(_OPTIONAL):
            raise ValueError(f"{path}: missing columns {missing}")
        columns = {name: [] for name in COLUMNS if name not in missing}
        for line, row in enumerate(reader, start=2):
            try:
                for name in _INTEGER:
                    columns[name].append(int(row[name]))
                for name in _FLOAT:
                    columns[name].append(float(row[name]))
                for name in _IDS:
                    columns[name].append(tuple(int(i) for i in row[name].split()))
                for name in _BOOL:
                    if name in columns:
                        columns[name].append(_flag(row[name]))
            except (TypeError, ValueError) as error:
                raise ValueError(f"{path}, line {line}: {error}") from None
            columns["kind"].append(row["kind"])
    for name in _BOOL:
        if name in columns:  # typed, so that a table of no rows still reads as boolean
            columns[name] = np.array(columns[name], dtype=bool)
    try:
        return BridgeTable(columns)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
