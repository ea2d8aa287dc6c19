"""LAMMPS and LIGGGHTS text dumps (``dump atom``, ``dump custom``) to plain packing fields.

Like :mod:`bridges._packing_io`, this module knows the file format and nothing of
:class:`bridges.Packing`: :func:`read` turns frames of a dump into dicts of the Packing's
arguments (``centres``, ``radii``, ``box``, ``floor``, ``fixed``) that the Packing then
validates, with where each frame comes from beside them.

A frame is a header of ``ITEM:`` sections (``TIMESTEP``, ``NUMBER OF ATOMS``, ``BOX BOUNDS``,
optionally ``UNITS`` and ``TIME``) and ``ITEM: ATOMS <columns>`` followed by one row per atom.
The file is read once, front to back (a gzipped dump cannot be sought in), frame by frame: the
rows of a frame are read in pieces of many lines and converted by :func:`numpy.loadtxt` on the
columns needed only, so the cost is a few C-level passes over the text and the memory is that
of one frame's text (two while the next frame is read) plus its arrays; a frame that is not
asked for is counted and checked, never converted.

Conventions (the docstring of :func:`bridges.read_lammps_dump` is the user's version):

- coordinates: the first complete set among ``x y z``, ``xu yu zu``, ``xs ys zs`` and
  ``xsu ysu zsu``; scaled ones are mapped through the box;
- box: x and y both periodic (``pp``) give ``box = (Lx, Ly)`` and coordinates shifted by
  ``(xlo, ylo)`` (the Packing wraps them into ``[0, Lx) x [0, Ly)``); any other lateral
  boundary gives no box and coordinates as in the file (one periodic axis of two: a warning,
  since a Packing is periodic in both or in neither); a periodic z is wrapped into
  ``[zlo, zhi)`` and is not periodic in the Packing;
- floor ``"auto"``: the box's ``zlo`` when z is not periodic and its lower bound is fixed
  (``f``) or shrink-wrapped with a minimum (``m``), else none (a lower bound that is
  shrink-wrapped, ``s``, follows the lowest atom and is no wall: a warning says so);
- radii: the ``radius`` column, else half the ``diameter`` column, unless ``radius=`` is given
  (a number, or a mapping of atom type to radius), which then wins;
- grains in increasing ``id`` (in file order without an ``id`` column); duplicated ids are
  refused.
"""

from __future__ import annotations

import collections
import gzip
import io
import itertools
import numbers
import os
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bridges import _validate as check

SUFFIXES = (".dump", ".lammpstrj")
"""Suffixes of a dump (each also with ``.gz``); any file whose first line is an ``ITEM:`` line
is recognised as one as well."""
_PACKING_SUFFIXES = (".npz", ".csv")
_GZIP_MAGIC = b"\x1f\x8b"
# Coordinate columns in order of preference: wrapped, unwrapped, scaled, scaled unwrapped.
COORDINATES = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))
_SCALED = ("xs", "xsu")
_FLAG = re.compile(r"^[pfsm]{2}$")
_TILTS = ("xy", "xz", "yz")
# numpy.loadtxt's message for a value that is no number
_NOT_A_NUMBER = re.compile(r"could not convert string '(.*)' to \w+ at row (\d+), column (\d+)")
FRAME_ALL = "all"


@dataclass(frozen=True)
class Frame:
    """One frame of a dump, as packing fields and where it comes from.

    Attributes
    ----------
    fields : dict
        The Packing's arguments ``centres``, ``radii``, ``box``, ``floor``, ``fixed``.
    index : int
        Position of the frame in the file, from 0.
    timestep : int or None
        Its ``ITEM: TIMESTEP``.
    units : str or None
        The file's ``ITEM: UNITS`` (LAMMPS ``dump_modify units yes``), e.g. ``"si"``.
    line : int
        Line of the file where the frame starts, from 1.
    """

    fields: dict = field(repr=False)
    index: int
    timestep: int | None
    units: str | None
    line: int

    def describe(self) -> str:
        """``frame 3 (timestep 3000)``: the frame as messages and reports name it."""
        step = "" if self.timestep is None else f" (timestep {self.timestep})"
        return f"frame {self.index}{step}"


@dataclass
class _Raw:
    """A frame as read: header items and the atom rows' bytes, not yet converted."""

    index: int
    line: int
    items: dict
    columns: list
    pieces: list
    first_row: int
    n: int
    timestep: int | None

    def where(self) -> str:
        step = "" if self.timestep is None else f" (timestep {self.timestep})"
        return f"frame {self.index}{step}"


_BUFFER = 1 << 20
_BATCH = 1 << 16  # lines joined into one piece of a frame's rows


def _open(path: Path):
    """The file as a binary stream, decompressed when it is gzipped (by magic bytes)."""
    with open(path, "rb") as handle:
        magic = handle.read(2)
    if magic == _GZIP_MAGIC:
        # GzipFile's own line iteration is a Python call per line; a C buffer over it is not
        return io.BufferedReader(gzip.GzipFile(path, "rb"), _BUFFER)
    return open(path, "rb", buffering=_BUFFER)


def is_dump(path: str | os.PathLike) -> bool:
    """Whether ``path`` is to be read as a dump: by its suffix (``.dump``, ``.lammpstrj``,
    each optionally ``.gz``), else, for a file that is neither ``.npz`` nor ``.csv``, by its
    first line being an ``ITEM:`` line (``ITEM: TIMESTEP``, or ``ITEM: UNITS`` and
    ``ITEM: TIME`` that some dumps write first)."""
    path = Path(path)
    name = path.name.lower()
    if name.endswith(".gz"):
        name = name[:-3]
    if name.endswith(SUFFIXES):
        return True
    if path.suffix.lower() in _PACKING_SUFFIXES or not path.is_file():
        return False
    try:
        with _open(path) as handle:
            first = handle.readline(200)
    except (OSError, EOFError):  # unreadable, or a corrupt gzip stream: not recognisably a dump
        return False
    return first.lstrip().startswith(b"ITEM:")


def _text(line: bytes) -> str:
    return line.decode("utf-8", errors="replace").strip()


def _int(raw_items: dict, name: str, where: str) -> int | None:
    values = raw_items.get(name)
    if values is None:
        return None
    try:
        (value,) = values
        return int(value)
    except ValueError:
        raise ValueError(f"{where}: ITEM: {name} should be followed by one integer, got "
                         f"{' / '.join(values)!r}") from None


def _frames(handle):
    """The frames of an open dump, one :class:`_Raw` at a time; structural errors (a
    truncated frame, a count that disagrees with the rows) raise ValueError."""
    line_no = 0

    def next_line() -> bytes:
        nonlocal line_no
        line_no += 1
        return handle.readline()

    pending = next_line()
    for index in itertools.count():
        while pending and not pending.strip():
            pending = next_line()
        if not pending:
            return
        start, items, current = line_no, {}, None
        while True:
            if not pending:
                raise ValueError(f"frame {index} (from line {start}) is truncated: the file "
                                 f"ends in its header, before ITEM: ATOMS")
            text = _text(pending)
            if text.startswith("ITEM:"):
                current = text[5:].strip()
                if current.split()[:1] == ["ATOMS"]:
                    break
                items[current] = []
            elif current is None:
                raise ValueError(f"line {line_no}: expected an ITEM: line (ITEM: TIMESTEP), "
                                 f"found {text[:60]!r}: not a LAMMPS text dump")
            elif text:
                items[current].append(text)
            pending = next_line()
        where = f"frame {index} (line {start})"
        timestep = _int(items, "TIMESTEP", where)
        if timestep is not None:
            where = f"frame {index} (timestep {timestep})"
        n = _int(items, "NUMBER OF ATOMS", where)
        if n is None:
            raise ValueError(f"{where}: no ITEM: NUMBER OF ATOMS in its header")
        if n < 0:
            raise ValueError(f"{where}: NUMBER OF ATOMS is negative ({n})")
        columns = current.split()[1:]
        first_row = line_no + 1
        pieces, got = _rows(handle, n)
        line_no += got
        before = 0
        for piece in pieces:
            found = piece.find(b"ITEM:")
            if found >= 0:
                before += piece.count(b"\n", 0, found)
                raise ValueError(f"{where} has {before} atom rows, NUMBER OF ATOMS says {n} "
                                 f"(line {first_row + before} starts the next section)")
            before += piece.count(b"\n")
        if got < n:
            raise ValueError(f"{where} is truncated: NUMBER OF ATOMS is {n}, the file ends "
                             f"after {got} atom rows")
        pending = next_line()
        if pending.strip() and not pending.lstrip().startswith(b"ITEM:"):
            extra = 1
            while True:  # count the surplus rows for the message (an error path only)
                pending = next_line()
                if not pending.strip() or pending.lstrip().startswith(b"ITEM:"):
                    break
                extra += 1
            raise ValueError(f"{where} has {n + extra} atom rows, NUMBER OF ATOMS says {n}")
        yield _Raw(index, start, items, columns, pieces, first_row, n, timestep)


def _rows(handle, n: int) -> tuple[list[bytes], int]:
    """The next ``n`` lines as a few large pieces of bytes (fewer lines at the end of the
    file), and how many lines: never a bytes object per line held at once, nor a copy of the
    whole."""
    pieces, got = [], 0
    while got < n:
        batch = list(itertools.islice(handle, min(n - got, _BATCH)))
        if not batch:
            break
        got += len(batch)
        pieces.append(b"".join(batch))
    return pieces, got


def _box(raw: _Raw, where: str) -> tuple[np.ndarray, list[str]]:
    """Lower and upper bounds (3, 2) and the boundary flags of each axis."""
    keys = [key for key in raw.items if key.split()[:2] == ["BOX", "BOUNDS"]]
    if not keys:
        raise ValueError(f"{where}: no ITEM: BOX BOUNDS in its header")
    tokens = keys[0].split()[2:]
    triclinic = tokens[:3] == list(_TILTS)
    flags = tokens[3:] if triclinic else tokens
    if not flags:  # dumps of old LAMMPS versions name no flags
        flags = ["ff", "ff", "ff"]
    if len(flags) != 3 or not all(_FLAG.match(flag) for flag in flags):
        raise ValueError(f"{where}: cannot read the boundary flags of ITEM: {keys[0]} "
                         f"(expected three of pp, ff, fs, fm, ss, sm...)")
    lines = raw.items[keys[0]]
    try:
        bounds = np.array([[float(v) for v in line.split()] for line in lines])
    except ValueError:
        bounds = np.empty((0, 0))
    width = 3 if triclinic else 2
    if bounds.shape != (3, width) or not np.all(np.isfinite(bounds)):
        raise ValueError(f"{where}: ITEM: BOX BOUNDS should be followed by 3 lines of "
                         f"{width} numbers, got {' / '.join(lines)!r}")
    if triclinic and np.any(bounds[:, 2] != 0.0):
        tilts = ", ".join(f"{name} = {value:g}" for name, value in
                          zip(_TILTS, bounds[:, 2], strict=True))
        raise ValueError(f"{where}: a triclinic box ({tilts}) is not supported: bridges "
                         f"needs an orthogonal box (LAMMPS: change_box all triclinic -> "
                         f"ortho, or dump a box without tilt)")
    bounds = bounds[:, :2]
    if np.any(bounds[:, 1] <= bounds[:, 0]):
        raise ValueError(f"{where}: ITEM: BOX BOUNDS has an empty axis: "
                         f"{' / '.join(lines)!r}")
    return bounds, flags


def _column_index(raw: _Raw, where: str) -> dict[str, int]:
    if not raw.columns:
        raise ValueError(f"{where}: ITEM: ATOMS names no columns (a dump of a LAMMPS "
                         f"version before 2009?): bridges needs the column names")
    index = {}
    for k, name in enumerate(raw.columns):
        index.setdefault(name, k)  # LIGGGHTS decks often dump a column twice: the first
    return index


def _radius_option(radius):
    """``radius=`` checked: None, a positive number, or a mapping of type to radius."""
    if radius is None:
        return None
    if isinstance(radius, Mapping):
        if not radius:
            raise ValueError("radius= is an empty mapping: give a radius for every atom type")
        checked = {}
        for key, value in radius.items():
            checked[check.count(key, "an atom type of radius=")] = check.positive(
                value, f"radius[{key!r}]")
        return checked
    return check.positive(radius, "radius")


def _floor_option(floor):
    if floor is None or floor == "auto":
        return floor
    if isinstance(floor, str):
        raise ValueError(f"floor must be 'auto', a number or None, got {floor!r}")
    return check.real(floor, "floor")


def _frame_option(frame):
    if frame == FRAME_ALL:
        return frame
    if isinstance(frame, bool | np.bool_) or not isinstance(frame, numbers.Integral):
        raise TypeError(f"frame must be an integer (negative counts from the end) or 'all', "
                        f"got {type(frame).__name__} {frame!r}")
    return int(frame)


def _convert(raw: _Raw, where: str, path: Path, radius, floor, notes: set) -> dict:
    """The packing fields of one frame."""
    bounds, flags = _box(raw, where)
    index = _column_index(raw, where)
    names = next((set_ for set_ in COORDINATES if all(name in index for name in set_)), None)
    if names is None:
        raise ValueError(f"{where}: no coordinate columns: ITEM: ATOMS needs x y z, xu yu zu, "
                         f"xs ys zs or xsu ysu zsu (it names {' '.join(raw.columns)})")
    wanted = list(names)
    if "id" in index:
        wanted.append("id")
    if radius is None:
        size_column = next((name for name in ("radius", "diameter") if name in index), None)
        if size_column is None:
            raise ValueError(f"{where}: no radius or diameter column (ITEM: ATOMS names "
                             f"{' '.join(raw.columns)}): give the grains' radius, in the "
                             f"file's length unit, with radius= (--radius on the command "
                             f"line)")
        wanted.append(size_column)
    elif isinstance(radius, dict):
        if "type" not in index:
            raise ValueError(f"{where}: radius= maps atom types to radii, but ITEM: ATOMS "
                             f"has no type column (it names {' '.join(raw.columns)})")
        wanted.append("type")
    table = _table(raw, where, [index[name] for name in wanted])
    column = dict(zip(wanted, table.T, strict=True))

    centres = np.column_stack([column[name] for name in names])
    lo, length = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
    if names[0] in _SCALED:
        centres = lo + centres * length
    periodic = [flag == "pp" for flag in flags]
    if periodic[0] and periodic[1]:
        box = (float(length[0]), float(length[1]))
        centres[:, :2] -= lo[:2]
    else:
        box = None
        if periodic[0] or periodic[1]:
            notes.add(f"{path}: only {'x' if periodic[0] else 'y'} is periodic (boundary "
                      f"{' '.join(flags)}): a bridges packing is periodic in x and y or in "
                      f"neither, so this one is read as not periodic and the contacts "
                      f"across the periodic faces are lost")
    if periodic[2]:
        centres[:, 2] = lo[2] + np.mod(centres[:, 2] - lo[2], length[2])
    if floor == "auto":
        floor = None
        if not periodic[2]:
            if flags[2][0] in "fm":
                floor = float(lo[2])
            else:
                notes.add(f"{path}: the lower z bound is shrink-wrapped (boundary "
                          f"{' '.join(flags)}): it follows the lowest atom and is no wall, "
                          f"so no floor is set; give floor= (--floor) where the wall is")

    if radius is None:
        radii = column[wanted[-1]] * (0.5 if wanted[-1] == "diameter" else 1.0)
    elif isinstance(radius, dict):
        types = column["type"]
        known = np.array(sorted(radius), dtype=float)
        missing = np.setdiff1d(np.unique(types), known)
        if missing.size:
            shown = ", ".join(f"{t:g}" for t in missing[:10])
            raise ValueError(f"{where}: radius= gives no radius for the atom type"
                             f"{'s' if missing.size > 1 else ''} {shown}"
                             f"{' ...' if missing.size > 10 else ''}")
        lookup = np.array([radius[int(t)] for t in known])
        radii = lookup[np.searchsorted(known, types)]
    else:
        radii = np.full(len(centres), radius)

    if "id" in column:
        ids = column["id"]
        order = np.argsort(ids, kind="stable")
        ids = ids[order]
        repeated = np.flatnonzero(ids[1:] == ids[:-1])
        if repeated.size:
            raise ValueError(f"{where}: atom id {ids[repeated[0]]:.0f} appears more than once "
                             f"({repeated.size} repeated ids): two frames run together, or "
                             f"a corrupt dump?")
        centres, radii = centres[order], radii[order]
    return {"centres": np.ascontiguousarray(centres), "radii": np.ascontiguousarray(radii),
            "box": box, "floor": floor, "fixed": None}


def _table(raw: _Raw, where: str, usecols: list[int]) -> np.ndarray:
    """The wanted columns of the frame's rows, (n, len(usecols)) float64."""
    if raw.n == 0:
        return np.empty((0, len(usecols)))
    try:
        # the pieces' lines, one at a time (a BytesIO of bytes shares their memory)
        lines = itertools.chain.from_iterable(io.BytesIO(piece) for piece in raw.pieces)
        table = np.loadtxt(lines, usecols=usecols, ndmin=2, dtype=np.float64,
                           comments=None)
    except ValueError as error:
        message = str(error)
        match = _NOT_A_NUMBER.search(message)
        if match:
            value, row, col = match.group(1), int(match.group(2)), int(match.group(3))
            name = raw.columns[col - 1] if 0 < col <= len(raw.columns) else f"column {col}"
            raise ValueError(f"{where}, line {raw.first_row + row}: {name} = {value!r} is not "
                             f"a number") from None
        match = re.search(r"at row (\d+) with (\d+) columns", message)
        if match:  # this message counts rows from 1, the one above from 0
            row, found = int(match.group(1)), int(match.group(2))
            raise ValueError(f"{where}, line {raw.first_row + row - 1}: {found} values, but "
                             f"ITEM: ATOMS names {len(raw.columns)} columns") from None
        raise ValueError(f"{where}: cannot read the atom rows ({message})") from None
    if len(table) != raw.n:  # blank lines among the rows
        raise ValueError(f"{where} has {len(table)} atom rows, NUMBER OF ATOMS says {raw.n}")
    # a row with more values than the header names (the header and the rows disagree): the
    # first and last rows are checked, every row would cost a pass per value
    first, last = raw.pieces[0], raw.pieces[-1]
    first_end = first.find(b"\n")
    end = len(last)
    while end and last[end - 1 : end].isspace():  # the trailing newline (never a copy)
        end -= 1
    rows = (first[: first_end if first_end >= 0 else len(first)],
            last[last.rfind(b"\n", 0, end) + 1 : end])
    for row, line in zip((0, raw.n - 1), rows, strict=True):
        count = len(line.split())
        if count != len(raw.columns):
            raise ValueError(f"{where}, line {raw.first_row + row}: {count} values, but ITEM: "
                             f"ATOMS names {len(raw.columns)} columns "
                             f"({' '.join(raw.columns)})")
    return table


def read(path: str | os.PathLike, *, frame=-1, radius=None, floor="auto") -> list[Frame]:
    """The chosen frames of a dump as packing fields (see the module docstring).

    ``frame`` is an index (negative from the end) or ``"all"``; a list of one frame, or of
    every frame, is returned. Raises ValueError naming the file and the problem;
    FileNotFoundError for a missing file.
    """
    path = Path(path)
    frame = _frame_option(frame)
    radius = _radius_option(radius)
    floor = _floor_option(floor)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    notes: set[str] = set()
    try:
        chosen = _select(path, frame, radius, floor, notes)
    except (OSError, EOFError) as error:  # a corrupt or truncated gzip stream
        raise ValueError(f"{path}: cannot be read ({type(error).__name__}: {error})") from None
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    for note in sorted(notes):
        warnings.warn(note, stacklevel=3)
    return chosen


def _select(path: Path, frame, radius, floor, notes: set) -> list[Frame]:
    units = None

    def converted(raw: _Raw) -> Frame:
        nonlocal units
        units = _units(raw, units)
        fields = _convert(raw, raw.where(), path, radius, floor, notes)
        return Frame(fields, raw.index, raw.timestep, units, raw.line)

    with _open(path) as handle:
        frames = _frames(handle)
        if frame == FRAME_ALL:
            chosen = [converted(raw) for raw in frames]
            total = len(chosen)
        elif frame >= 0:
            total = 0
            chosen = []
            for raw in frames:
                total += 1
                units = _units(raw, units)
                if raw.index == frame:
                    chosen = [converted(raw)]
                    break
        else:
            # the last -frame frames' text only: memory of |frame| frames, never the file's
            kept = collections.deque(maxlen=-frame)
            for raw in frames:
                units = _units(raw, units)
                kept.append(raw)
            total = kept[-1].index + 1 if kept else 0
            chosen = [converted(kept[0])] if len(kept) == -frame else []
    if total == 0:
        raise ValueError("holds no frame (an empty dump)")
    if not chosen:
        raise ValueError(f"has {total} frame{'s' if total != 1 else ''}, no frame {frame} "
                         f"(frames are 0..{total - 1}, or -{total}..-1 from the end)")
    return chosen


def _units(raw: _Raw, units: str | None) -> str | None:
    """The file's unit style: ``ITEM: UNITS`` is written once, before the first frame."""
    values = raw.items.get("UNITS")
    return values[0] if values else units
