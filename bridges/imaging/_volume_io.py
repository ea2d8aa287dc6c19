"""Reading scans (TIFF stacks, raw volumes, .npy) memory-mapped, and writing them atomically."""

from __future__ import annotations

import io
import json
import os
import re
from pathlib import Path

import numpy as np
import tifffile

from bridges._io import atomic_write, atomic_writes

__all__ = ["geometry_path", "read_geometry", "read_volume", "write_geometry", "write_scan",
           "write_volume"]

_TIFF = (".tif", ".tiff")


def read_volume(path: str | os.PathLike, *, dtype=None, shape=None, offset: int = 0
                ) -> np.ndarray:
    """A 3-D scan (z, y, x) from a file, memory-mapped where the format allows.

    Parameters
    ----------
    path : str or path-like
        ``.tif``/``.tiff``: a multi-page TIFF (one page per z slice), memory-mapped when it is
        uncompressed and contiguous, read whole otherwise. A directory: its ``*.tif``/
        ``*.tiff`` files, one 2-D slice each, stacked in the order of the numbers in their
        names (``s2`` before ``s10``, ``s-1`` before ``s0``; dot-files are skipped).
        ``.npy``: memory-mapped. Any other file is raw binary and needs ``dtype`` and
        ``shape``.
    dtype : numpy dtype or str, optional
        Raw files: the voxel type, with its byte order (e.g. ``'<u2'``, ``'float32'``).
    shape : tuple of 3 int, optional
        Raw files: (nz, ny, nx), the last index varying fastest.
    offset : int
        Raw files: bytes of header to skip.

    Returns
    -------
    ndarray or numpy.memmap, shape (nz, ny, nx)
        Read-only where memory-mapped.

    Raises
    ------
    ValueError
        Not a 3-D volume, missing or inconsistent ``dtype``/``shape`` for a raw file, or a
        file size that does not match them.
    FileNotFoundError
        No such file or directory.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such file or directory: {path}")
    if path.is_dir():
        # dot-files (macOS's ._slice_000.tif resource forks, editors' backups) are not slices
        files = _in_numeric_order([p for p in path.iterdir()
                                   if p.suffix.lower() in _TIFF and not p.name.startswith(".")])
        if not files:
            raise ValueError(f"{path}: directory holds no .tif/.tiff slices")
        volume = tifffile.TiffSequence(files).asarray()
    elif path.suffix.lower() in _TIFF:
        try:
            volume = tifffile.memmap(path, mode="r")
        except ValueError:  # compressed or tiled: not memory-mappable
            volume = tifffile.imread(path)
    elif path.suffix.lower() == ".npy":
        volume = _read_npy(path)
    else:
        volume = _read_raw(path, dtype, shape, offset)
    if volume.ndim != 3:
        raise ValueError(f"{path}: expected a 3-D volume (z, y, x), got shape {volume.shape}")
    return volume


def _in_numeric_order(files: list[Path]) -> list[Path]:
    """Slice files in the order of the numbers in their names: ``s2`` before ``s10``.

    A ``-`` before a number is its sign when the directory also holds the same name without
    it (``s-1.tif, s0.tif, s1.tif``: slices below and above a zero); when every name has it
    (``scan-0001.tif``) it separates, and the numbers are read unsigned.
    """
    signed = re.compile(r"(-?\d+)")
    dashed = {signed.sub("#", f.name) for f in files if re.search(r"-\d", f.name)}
    plain = {signed.sub("#", f.name) for f in files if not re.search(r"-\d", f.name)}
    number = signed if dashed & plain else re.compile(r"(\d+)")

    def key(file: Path) -> list:
        parts = number.split(file.name)
        # text at even positions, numbers at odd ones: the keys compare part by part
        return [int(part) if k % 2 else part for k, part in enumerate(parts)]

    return sorted(files, key=key)


def _read_npy(path: Path) -> np.memmap:
    """Memory-map an ``.npy`` volume after checking its header against the file's size, so
    that a header claiming a huge shape is refused before anything is mapped."""
    try:
        with open(path, "rb") as handle:
            version = np.lib.format.read_magic(handle)
            read_header = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                           else np.lib.format.read_array_header_2_0)
            shape, _, dtype = read_header(handle)
            data_start = handle.tell()
    except (ValueError, OSError, EOFError) as error:
        raise ValueError(f"{path}: not a readable .npy file ({error})") from None
    _check_numeric(path, dtype)
    needed = data_start + int(np.prod(shape, dtype=np.float64)) * dtype.itemsize
    size = path.stat().st_size
    if needed > size:
        raise ValueError(f"{path}: its header claims shape {shape} of {dtype} "
                         f"({needed} bytes) but the file holds {size}")
    return np.load(path, mmap_mode="r", allow_pickle=False)


def _check_numeric(path: Path, dtype: np.dtype) -> None:
    if dtype.kind not in "biuf" or dtype.hasobject:
        raise ValueError(f"{path}: voxels of type {dtype} are not grey levels (need integers "
                         f"or floats)")


def _read_raw(path: Path, dtype, shape, offset: int) -> np.memmap:
    if dtype is None or shape is None:
        raise ValueError(f"{path}: a raw volume needs dtype and shape (nz, ny, nx)")
    try:
        dtype = np.dtype(dtype)
    except TypeError:
        raise ValueError(f"not a numpy dtype: {dtype!r}") from None
    _check_numeric(path, dtype)
    shape = tuple(int(n) for n in shape)
    if len(shape) != 3 or min(shape) < 1:
        raise ValueError(f"shape must be three positive ints (nz, ny, nx), got {shape}")
    if isinstance(offset, bool) or int(offset) != offset or offset < 0:
        raise ValueError(f"offset must be a non-negative int, got {offset!r}")
    expected = int(offset) + int(np.prod(shape)) * dtype.itemsize
    size = path.stat().st_size
    if size != expected:
        raise ValueError(f"{path}: {size} bytes, but offset {offset} + shape {shape} of "
                         f"{dtype} needs {expected}")
    return np.memmap(path, dtype=dtype, mode="r", offset=int(offset), shape=shape)


def _volume_bytes(path: Path, volume) -> bytes:
    """The file content of a 3-D volume for ``path``'s format (checked)."""
    volume = np.asarray(volume)
    if volume.ndim != 3:
        raise ValueError(f"expected a 3-D volume (z, y, x), got shape {volume.shape}")
    suffix = path.suffix.lower()
    if suffix not in (*_TIFF, ".npy"):
        raise ValueError(f"{path}: volume files are .tif, .tiff or .npy")
    buffer = io.BytesIO()
    if suffix == ".npy":
        np.save(buffer, volume, allow_pickle=False)
    else:
        tifffile.imwrite(buffer, volume, photometric="minisblack")
    return buffer.getvalue()


def write_volume(path: str | os.PathLike, volume) -> None:
    """Write a 3-D volume atomically: ``.tif``/``.tiff`` (one page per z slice) or ``.npy``.

    Raises
    ------
    ValueError
        Not a 3-D array, or an unsupported suffix.
    """
    content = _volume_bytes(Path(path), volume)
    with atomic_write(path) as handle:
        handle.write(content)


def geometry_path(path: str | os.PathLike) -> Path:
    """The sidecar file that holds a scan's voxel size and origin: ``<scan>.geometry.json``."""
    path = Path(path)
    return path.with_name(path.name + ".geometry.json")


def _geometry_text(voxel_size: float, origin) -> str:
    voxel_size = float(voxel_size)
    origin = [float(v) for v in np.ravel(origin)]
    if not np.isfinite(voxel_size) or voxel_size <= 0:
        raise ValueError(f"voxel_size must be positive and finite, got {voxel_size}")
    if len(origin) != 3 or not np.all(np.isfinite(origin)):
        raise ValueError(f"origin must be three finite numbers (x, y, z), got {origin}")
    return json.dumps({"voxel_size": voxel_size, "origin": origin}) + "\n"


def write_geometry(path: str | os.PathLike, voxel_size: float, origin) -> Path:
    """Write the voxel size and the origin (x, y, z of voxel (0, 0, 0)) beside a scan.

    TIFF and raw files do not carry where their voxels sit; ``bridges render`` writes this
    sidecar so that ``bridges segment`` puts the grains back where they were. Atomic.

    Returns
    -------
    Path
        The sidecar written.
    """
    text = _geometry_text(voxel_size, origin)
    target = geometry_path(path)
    with atomic_write(target, "w") as handle:
        handle.write(text)
    return target


def write_scan(path: str | os.PathLike, volume, voxel_size: float, origin) -> Path:
    """Write a volume and its geometry sidecar together: both appear, or neither does.

    Returns
    -------
    Path
        The sidecar written beside ``path``.
    """
    content = _volume_bytes(Path(path), volume)
    text = _geometry_text(voxel_size, origin).encode()
    sidecar = geometry_path(path)
    with atomic_writes([path, sidecar]) as (scan_handle, sidecar_handle):
        scan_handle.write(content)
        sidecar_handle.write(text)
    return sidecar


def read_geometry(path: str | os.PathLike) -> dict | None:
    """The voxel size and origin stored beside a scan, or None if there is no sidecar.

    A sidecar without an ``origin`` takes (0, 0, 0), the default of :func:`bridges.segment`.

    Raises
    ------
    ValueError
        A sidecar that is not the JSON object ``{"voxel_size": h, "origin": [x, y, z]}``.
    """
    target = geometry_path(path)
    if not target.exists():
        return None
    try:
        data = json.loads(target.read_text(encoding="utf-8"))
        voxel_size = float(data["voxel_size"])
        origin = tuple(float(v) for v in data.get("origin", (0.0, 0.0, 0.0)))
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{target}: not a scan geometry file ({error})") from None
    if not np.isfinite(voxel_size) or voxel_size <= 0 or len(origin) != 3 \
            or not np.all(np.isfinite(origin)):
        raise ValueError(f"{target}: voxel_size must be positive and origin three finite "
                         f"numbers, got {data}")
    return {"voxel_size": voxel_size, "origin": origin}
