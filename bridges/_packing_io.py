"""Packing files: ``.npz`` and ``.csv`` to and from plain fields.

This module knows the file formats and nothing of :class:`bridges.Packing`: it reads a file
into a dict of plain fields (``centres``, ``radii``, ``box``, ``floor``, ``fixed``) that the
Packing then validates, and writes such fields out. User files are data, never code: archives
are read with ``allow_pickle=False``, and every write is atomic.
"""

from __future__ import annotations

import collections
import decimal
import io
import os
import zipfile
from pathlib import Path

import numpy as np

from bridges import _validate as check
from bridges._geometry import far_from_zero
from bridges._io import atomic_write

SUFFIXES = (".npz", ".csv")
_NPZ_FORMAT = "bridges-packing-1"
_NPZ_KEYS = ("format", "centres", "radii", "box", "floor", "fixed", "origin")
_CSV_META_PREFIX = "# bridges:"
_META_KEYS = ("box", "floor", "origin")
# Digits of the exact decimal arithmetic that subtracts the origin: enough for the whole
# float64 range (exponents to 308) and 17 significant digits besides.
_DECIMAL_DIGITS = 400


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"unsupported file type {path.suffix!r} for {path}: use .npz or .csv")
    return suffix


def _extra_arrays(extra: dict | None, suffix: str) -> dict:
    """Validated extra arrays for :func:`write`."""
    if not extra:
        return {}
    if suffix != ".npz":
        raise ValueError("extra arrays can only be saved to .npz")
    arrays = {}
    for name, value in extra.items():
        if not isinstance(name, str) or name in _NPZ_KEYS:
            raise ValueError(f"extra array name {name!r} is not a free string key")
        array = np.asarray(value)
        if array.dtype.hasobject:
            raise ValueError(f"extra array {name!r} holds Python objects (would need pickle)")
        arrays[name] = array
    return arrays


def write(path: str | os.PathLike, centres: np.ndarray, radii: np.ndarray, box, floor,
          fixed: np.ndarray, extra: dict | None = None, origin=(0.0, 0.0, 0.0)) -> None:
    """Write validated packing fields to ``.npz`` (lossless) or ``.csv``, atomically.

    The CSV holds columns ``x, y, z, r`` (and ``fixed`` when any grain is fixed) with 17
    significant digits, so float64 values survive a round trip; box, floor and a non-zero
    origin go in a ``# bridges:`` comment line. ``extra`` arrays go only into an ``.npz``.
    """
    # only a non-zero origin is written: files of packings near zero stay as they were
    shifted = {"origin": np.array(origin, dtype=float)} if any(origin) else {}
    path = Path(path)
    suffix = _suffix(path)
    extra_arrays = _extra_arrays(extra, suffix)
    if suffix == ".npz":
        with atomic_write(path, "wb") as handle:
            np.savez(
                handle,
                **extra_arrays,
                **shifted,
                format=np.array(_NPZ_FORMAT),
                centres=centres,
                radii=radii,
                box=np.array(box if box is not None else [], dtype=float),
                floor=np.array([] if floor is None else [floor], dtype=float),
                fixed=fixed,
            )
        return
    text = io.StringIO()
    box_text = "none" if box is None else f"{box[0]!r},{box[1]!r}"
    floor_text = "none" if floor is None else repr(floor)
    origin_text = f" origin={','.join(repr(float(v)) for v in origin)}" if shifted else ""
    text.write(f"{_CSV_META_PREFIX} box={box_text} floor={floor_text}{origin_text}\n")
    columns = [centres, radii[:, None]]
    header = "x,y,z,r"
    if fixed.any():
        columns.append(fixed[:, None].astype(float))
        header += ",fixed"
    text.write(header + "\n")
    if len(radii):
        np.savetxt(text, np.hstack(columns), delimiter=",", fmt="%.17g")
    with atomic_write(path, "w") as handle:
        handle.write(text.getvalue())


def read(path: str | os.PathLike) -> dict:
    """The fields of a packing file, unvalidated: a dict of the Packing's arguments.

    Raises
    ------
    ValueError
        For an unknown suffix, missing fields or columns, or unparsable numbers; the message
        names the file.
    FileNotFoundError
        If the file does not exist.
    """
    path = Path(path)
    suffix = _suffix(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    try:
        return _read_npz(path) if suffix == ".npz" else _read_csv(path)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def _npy_data_bytes(member) -> int | None:
    """Bytes of data the ``.npy`` header at the start of ``member`` declares (None for an
    array of objects, which ``allow_pickle=False`` refuses anyway)."""
    version = np.lib.format.read_magic(member)
    read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                   else np.lib.format.read_array_header_2_0)
    shape, _, dtype = read_header(member)
    return None if dtype.hasobject else int(np.prod(shape, dtype=object)) * dtype.itemsize


def check_archive(path: str | os.PathLike, limit: int = check.MAX_ARCHIVE_BYTES, *,
                  require_zip: bool = False) -> None:
    """Refuse, before anything is inflated, an .npz archive that cannot be read as it says.

    A zip member is never inflated beyond the size its directory entry declares, so these
    declared sizes bound what reading the archive costs: their sum must be at most
    ``limit``, and each ``.npy`` member must declare, in its header, exactly the data its
    entry holds (a header of 10^15 elements in a small member is refused here, not after
    reading). A name used by two members is refused: which one is meant is ambiguous.

    Raises
    ------
    ValueError
        Naming the member and the sizes. A file that is not a zip archive passes (its reader
        names the problem) unless ``require_zip``.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            repeated = [name for name, uses in
                        collections.Counter(m.filename for m in members).items() if uses > 1]
            if repeated:
                raise ValueError(f"member {repeated[0]!r} appears more than once: which one "
                                 f"is meant is ambiguous")
            total = sum(member.file_size for member in members)
            if total > limit:
                raise ValueError(f"its members inflate to {total} bytes, above the limit of "
                                 f"{limit}: refused before inflating")
            for member in members:
                if not member.filename.endswith(".npy"):
                    continue
                with archive.open(member) as stream:
                    try:
                        data = _npy_data_bytes(stream)
                    except ValueError as error:
                        raise ValueError(f"member {member.filename!r} has no readable .npy "
                                         f"header ({error})") from None
                    held = member.file_size - stream.tell()
                if data is not None and data != held:
                    raise ValueError(f"member {member.filename!r} declares {data} bytes of "
                                     f"data but holds {held}: damaged, not read")
    except zipfile.BadZipFile as error:
        if require_zip:
            raise ValueError(f"not a readable .npz archive ({error})") from None


def _read_npz(path: Path) -> dict:
    check_archive(path)
    try:
        archive = np.load(path, allow_pickle=False)
    except Exception as error:  # zipfile, OSError, ValueError: all mean "not a valid npz"
        raise ValueError(f"not a readable .npz archive ({error})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise ValueError("holds a single array (.npy), not an .npz archive of named arrays")
    with archive:
        missing = {"centres", "radii"} - set(archive.files)
        if missing:
            raise ValueError(
                f"missing arrays {sorted(missing)} (found {sorted(archive.files)})"
            )
        try:
            fields = {name: archive[name] for name in archive.files}
        except Exception as error:  # pickle-only object arrays, a bad CRC, a truncated member
            raise ValueError(f"unreadable array ({error})") from None
    box = fields.get("box", np.array([]))
    floor = fields.get("floor", np.array([]))
    if np.size(floor) > 1:
        raise ValueError(f"floor must hold at most one value, got {np.size(floor)}")
    return {
        "centres": fields["centres"],
        "radii": fields["radii"],
        "box": None if np.size(box) == 0 else box,
        "floor": None if np.size(floor) == 0 else np.ravel(floor)[0],
        "fixed": fields.get("fixed"),
        "origin": fields.get("origin"),
    }


def _parse_meta(line: str) -> dict:
    """The values of a ``# bridges:`` line, each as its text split at commas (None for
    ``none``), checked to be numbers."""
    meta = {}
    for token in line[len(_CSV_META_PREFIX) :].split():
        key, _, value = token.partition("=")
        if key not in _META_KEYS:
            continue
        if value.lower() == "none":
            meta[key] = None
        else:
            parts = value.split(",")
            try:
                [float(part) for part in parts]
            except ValueError:
                raise ValueError(f"cannot read {key}={value!r} in the metadata line") from None
            meta[key] = parts
    return meta


def _loses_digits(tokens: list[str]) -> bool:
    """Whether float64 rounds some value by more than half a unit of its last written digit
    (a file written with 17 significant digits, as :func:`write` does, loses none)."""
    with decimal.localcontext() as context:
        context.prec = _DECIMAL_DIGITS
        for token in tokens:
            value = decimal.Decimal(token)
            unit = decimal.Decimal(1).scaleb(value.as_tuple().exponent)
            if 2 * abs(value - decimal.Decimal(float(value))) > unit:
                return True
    return False


def _relative(tokens: list[str], period: float | None) -> tuple[float, np.ndarray]:
    """A column's values relative to its smallest, subtracted exactly from their text, and
    that smallest value as the float nearest it (the origin).

    On a periodic axis the values are taken relative to the multiple of the period below the
    smallest instead, which leaves every position where it was in the box: the origin is 0.
    """
    with decimal.localcontext() as context:
        context.prec = _DECIMAL_DIGITS
        values = [decimal.Decimal(token) for token in tokens]
        lowest = min(values)
        if period is None:
            # the origin may be a float away from it (1e284 at 1e300): the positions
            # relative to each other are what must be exact
            origin, shift = float(lowest), lowest
        else:
            length = decimal.Decimal(period)
            origin, shift = 0.0, length * (lowest / length).to_integral_value(decimal.ROUND_FLOOR)
        return origin, np.array([float(value - shift) for value in values])


def _radii(column: dict, names: list) -> np.ndarray:
    """The radii of a CSV's size columns; columns that disagree are refused, not ranked."""
    sizes = {name: column[name] * (0.5 if name in ("d", "diameter") else 1.0)
             for name in ("r", "radius", "d", "diameter") if name in column}
    if not sizes:
        raise ValueError(f"a radius (r, radius) or diameter (d, diameter) column is required "
                         f"(found {names})")
    (first, radii), *others = sizes.items()
    for name, other in others:
        # beyond the rounding of a value written to 6 significant digits
        differ = ~np.isclose(other, radii, rtol=1e-5, atol=0.0)
        if differ.any():
            row = int(np.argmax(differ))
            raise ValueError(f"columns {first} and {name} disagree: grain {row} has radius "
                             f"{radii[row]:g} by {first} but {other[row]:g} by {name}")
    return radii


def _read_csv(path: Path) -> dict:
    meta, lines = {}, []
    # utf-8-sig: a byte-order mark (spreadsheet exports) is not part of the first name
    with open(path, encoding="utf-8-sig") as handle:
        for line in handle:
            stripped = line.strip()
            if stripped.startswith(_CSV_META_PREFIX):
                meta.update(_parse_meta(stripped))
            elif stripped and not stripped.startswith("#"):
                lines.append(stripped)
    if not lines:
        raise ValueError("no header and no data")
    delimiter = "," if "," in lines[0] else None
    first = lines[0].split(delimiter)
    try:
        [float(token) for token in first]
        names = ["x", "y", "z", "r"]
    except ValueError:
        names = [token.strip().lower() for token in first]
        lines = lines[1:]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ValueError(f"the header names {repeated} more than once")
    if lines:
        try:
            table = np.loadtxt(lines, delimiter=delimiter, ndmin=2, dtype=np.float64)
        except ValueError as error:
            raise ValueError(f"cannot read the data rows ({error})") from None
    else:
        table = np.empty((0, len(names)))
    if table.shape[1] != len(names):
        raise ValueError(f"rows have {table.shape[1]} columns, header names {len(names)}")
    column = {name: table[:, k] for k, name in enumerate(names)}
    if not {"x", "y", "z"} <= column.keys():
        raise ValueError(f"columns x, y, z are required (found {names})")
    radii = _radii(column, names)
    box, floor, origin = (None if meta.get(key) is None else [float(v) for v in meta[key]]
                          for key in _META_KEYS)
    origin = np.zeros(3) if origin is None else np.array(origin)
    floor_text = None if floor is None else meta["floor"][0]
    centres = np.column_stack([column["x"], column["y"], column["z"]])
    with np.errstate(over="ignore"):  # an extent beyond the largest float is inf: not far
        extent = float(np.ptp(centres, axis=0).max() + 2 * radii.max()) if len(radii) else 0.0
    for axis, name in enumerate("xyz"):
        if not (len(radii) and far_from_zero(np.abs(centres[:, axis]).max(), extent)):
            continue
        index = names.index(name)
        tokens = [line.split(delimiter)[index].strip() for line in lines]
        with_floor = axis == 2 and floor_text is not None
        if not _loses_digits(tokens + [floor_text] * with_floor):
            continue
        shift, values = _relative(tokens + [floor_text] * with_floor,
                                  box[axis] if box is not None and axis < 2 else None)
        origin[axis] += shift
        centres[:, axis] = values[:len(tokens)]
        if with_floor:
            floor = [values[-1]]
    return {
        "centres": centres,
        "radii": radii,
        "box": box,
        "floor": None if floor is None else floor[0],
        "fixed": column.get("fixed"),
        "origin": origin,
    }
