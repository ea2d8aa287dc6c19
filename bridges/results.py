"""Headline numbers of the reports: written by each figure notebook, gathered by ``results``.

Every figure notebook records the numbers it reproduces (α, τ, ν, φ, ...) with
:func:`record`, one CSV per notebook under ``build/results/``. The ``results`` notebook reads
them all with :func:`gather` and sets them beside the paper's values
(``paper/reference_values.toml``, read only there). A number is keyed by the system it is of
and the quantity: ``system`` uses the names of the reference file (``"simulation.0.62"``,
``"experiment.mono"``, ...), so that a row finds its paper value, and may carry a suffix after
a colon for a variant the paper does not have (``"experiment.mono:truth"`` for the true
packing of a segmented scan).
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from bridges import _validate as check
from bridges import paths
from bridges._io import atomic_write

__all__ = ["Headline", "deviation", "gather", "record", "results_dir"]


@dataclass(frozen=True)
class Headline:
    """One reproduced number.

    Attributes
    ----------
    system : str
        What it is of, e.g. ``"simulation.0.62"`` or ``"experiment.mono:truth"``.
    quantity : str
        e.g. ``"alpha"``, ``"tau"``, ``"nu"``, ``"phi"``.
    value, stderr : float
        The number and its error bar (NaN when there is none).
    method : str
        How it was obtained, e.g. ``"MLE n = 2..10, bootstrap over 32 configurations"``.
    source : str
        The notebook (or command) that computed it.
    scale : str
        ``"quick"`` or ``"paper"``: the parameter scale of the run.
    """

    system: str
    quantity: str
    value: float
    stderr: float
    method: str
    source: str
    scale: str

    def __post_init__(self):
        for name in ("system", "quantity", "method", "source", "scale"):
            if not isinstance(getattr(self, name), str):
                raise TypeError(f"{name} must be a string, got {getattr(self, name)!r}")
        for name in ("value", "stderr"):
            number = getattr(self, name)
            if not check._is_real(number):
                raise TypeError(f"{name} must be a real number, got {number!r}")
            object.__setattr__(self, name, float(number))
        if not self.system or not self.quantity:
            raise ValueError("system and quantity must not be empty")


_FIELDS = tuple(item.name for item in fields(Headline))


def results_dir() -> Path:
    """Where the notebooks' headline CSVs go: ``build/results``."""
    return paths.BUILD / "results"


def record(source: str, headlines, directory: str | os.PathLike | None = None) -> Path:
    """Write the headline numbers of one notebook, replacing its earlier ones (atomically).

    Parameters
    ----------
    source : str
        The notebook's name; the file is ``<directory>/<source>.csv``.
    headlines : iterable of Headline
    directory : path, optional
        Default :func:`results_dir`.

    Returns
    -------
    Path
        The file written.
    """
    if not isinstance(source, str) or not source or os.sep in source:
        raise ValueError(f"source must be a plain file stem, got {source!r}")
    rows = list(headlines)
    if not all(isinstance(row, Headline) for row in rows):
        raise TypeError("headlines must be Headline objects")
    directory = Path(directory) if directory is not None else results_dir()
    directory.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=_FIELDS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({name: (repr(value) if isinstance(value, float) else value)
                         for name, value in asdict(row).items()})
    path = directory / f"{source}.csv"
    with atomic_write(path, "w") as handle:
        handle.write(buffer.getvalue())
    return path


def gather(directory: str | os.PathLike | None = None) -> list[Headline]:
    """Every headline of every notebook's CSV in ``directory``, sorted by system, quantity
    and source.

    Raises
    ------
    ValueError
        For a CSV whose columns are not those of :class:`Headline`, or unreadable numbers.
    """
    directory = Path(directory) if directory is not None else results_dir()
    headlines = []
    for path in sorted(directory.glob("*.csv")):
        with open(path, encoding="utf-8", newline="") as handle:
            reader = csv.DictReader(handle)
            if tuple(reader.fieldnames or ()) != _FIELDS:
                raise ValueError(f"{path}: columns {reader.fieldnames}, expected {_FIELDS}")
            for line, row in enumerate(reader, start=2):
                try:
                    row["value"], row["stderr"] = float(row["value"]), float(row["stderr"])
                except ValueError:
                    raise ValueError(f"{path}:{line}: unreadable number") from None
                headlines.append(Headline(**row))
    return sorted(headlines, key=lambda h: (h.system, h.quantity, h.source))


def deviation(value: float, stderr: float, reference: float, reference_stderr: float) -> float:
    """(value - reference) in units of the combined error; NaN when there is no error."""
    combined = math.hypot(stderr, reference_stderr)
    if not combined > 0:
        return math.nan
    return (value - reference) / combined
