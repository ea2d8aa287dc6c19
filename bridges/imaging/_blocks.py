"""Block-wise segmentation: a scan larger than the memory limit, segmented block by block.

The blocks' cores tile the scan; each block adds an overlap on every side wide enough for a
grain and its fit window (:func:`overlap`), so that a grain whose centre lies in a core is
segmented whole, with its neighbours, by that block. Each block keeps the grains whose centre
lies in its core: a grain is found once wherever the block faces cut it.

What must be one value for the whole scan is set before the blocks run, by
:func:`scan_constants`, as the whole-volume segmentation sets it: the grey levels (fitted to
a binned copy of the scan) and, unless given, the expected radius and the edge width, found
by the stages on a window of about 150 grains about the scan's centre (:func:`central_window`).
They set the overlaps' width, and every block is segmented with them.
Blocks are read from the volume (an array or a memory map) one at a time, as they are handed
to the executor.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import mmap
import os
import re
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree
from tqdm import tqdm  # the text bar: tqdm.auto warns in notebooks without ipywidgets

from bridges._executors import SerialExecutor
from bridges._executors import executor as local_executor
from bridges.imaging._edge_fit import _SHELL_MARGIN, _SHELL_SIGMAS, _TAIL_SIGMAS
from bridges.imaging._grey import (
    MIN_BINNED,
    GreyLevels,
    binned,
    binned_axes,
    denoise,
    level_binning,
    scan_levels,
)
from bridges.imaging._markers import estimate_radius, seen_distance_map
from bridges.imaging._pipeline import START_BLUR, Options, Stages, run_stages

__all__ = ["BLOCK_BYTES_PER_VOXEL", "BYTES_PER_VOXEL", "ScanConstants", "block_share",
           "central_window", "fits_whole", "memory_bytes", "overlap", "scan_constants",
           "segment_blocks"]

# Peak memory of the whole-volume segmentation per voxel (tracemalloc peak of segment_grains,
# measured by benchmarks/bench_blocks.py, rounded up), and of one block's stages per block
# voxel (peak resident memory of a worker less the process's own, 67 bytes on the 720^3 run
# of benchmarks/bench_blocks.py, rounded up: a block has no grey-level fit of its own).
BYTES_PER_VOXEL = 100
BLOCK_BYTES_PER_VOXEL = 80
# Resident memory of a process before it holds a block: the interpreter, numpy, scipy,
# scikit-image and the compiled kernels (peak RSS less the arrays, benchmarks/bench_blocks.py).
_PROCESS_BYTES = 400 * 2**20
# The overlap holds a grain whose centre is in the core, the neighbours touching it and half
# of theirs: 2.5 radii (of the fitted spheres). A block's faces perturb the fits of the grains
# they cut, which perturb their neighbours', decaying about fourfold a radius: on a 4.7 Mvox
# scan of 1700 grains cut into 12-20 blocks, the kept grains differ from the whole-volume
# ones by at most 6.9e-4 voxel with two radii, 3.7e-4 with 2.5 (for 28 % more voxels).
_OVERLAP_RADII = 2.5
# Blocks along an axis, at most, that the plan considers.
_MAX_CUTS = 64
# Edge, in grain radii, of the window about the scan's centre whose grains set the expected
# radius and the edge width (about 150 grains), and at least, in voxels (a scan of 64^3 or
# less is its own window: all its grains cost little, and they are few); the margin on the
# edge width for the overlaps.
_WINDOW_RADII = 10
_MIN_WINDOW = 64
_BLUR_MARGIN = 1.25
# Without a limit: half the machine's memory.
_DEFAULT_SHARE = 0.5
_UNITS = {"": 1, "B": 1, "K": 1e3, "KB": 1e3, "M": 1e6, "MB": 1e6, "G": 1e9, "GB": 1e9,
          "T": 1e12, "TB": 1e12, "KIB": 2**10, "MIB": 2**20, "GIB": 2**30, "TIB": 2**40}


def memory_bytes(limit) -> int:
    """The memory limit in bytes: an int, text such as "8GB", "512MiB", "8G", or None."""
    if limit is None:
        return int(_DEFAULT_SHARE * os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    if isinstance(limit, str):
        match = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][0-9]+)?)\s*([A-Za-z]*)\s*", limit)
        if not match or match.group(2).upper() not in _UNITS:
            raise ValueError(f"memory_limit must be bytes or text such as '8GB' or '512MiB', "
                             f"got {limit!r}")
        value = float(match.group(1)) * _UNITS[match.group(2).upper()]
    elif isinstance(limit, int | float | np.integer | np.floating) and not isinstance(limit, bool):
        value = float(limit)
    else:
        raise TypeError(f"memory_limit must be an int, a string or None, "
                        f"got {type(limit).__name__}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"memory_limit must be positive, got {limit!r}")
    return int(value)


def block_share(limit: int, workers: int, in_process: bool = False) -> int:
    """Bytes for the arrays of each of ``workers`` concurrent blocks within ``limit``.

    Each process (this one, and every worker unless the blocks run ``in_process``) holds its
    interpreter and libraries besides its arrays (``_PROCESS_BYTES``); the blocks share the
    rest.
    """
    processes = 1 if in_process else workers + 1
    share = (limit - processes * _PROCESS_BYTES) // workers
    if share <= 0:
        raise ValueError(f"memory_limit of {limit} bytes cannot hold one grain and its fit "
                         f"window: {processes} process(es) need about "
                         f"{processes * _PROCESS_BYTES} bytes before any block")
    return share


def fits_whole(shape, limit: int) -> bool:
    """The whole-volume segmentation of ``shape`` fits ``limit`` bytes (in this process)."""
    return math.prod(shape) * BYTES_PER_VOXEL + _PROCESS_BYTES <= limit


def overlap(radius: float, blur: float) -> int:
    """Voxels each block adds on every side of its core: a grain, its neighbours and its fit
    window.

    A grain whose centre is in the core reaches ``radius`` past it, and the neighbours that
    touch it twice that, theirs half as far again; its fit reads a shell of 3 edge widths
    and 1.5 voxels beyond its surface, into which its neighbours' blurred tails reach (6 edge
    widths beyond their surfaces): 2.5 radii, the shell and the tails, and a voxel for
    rounding.
    """
    return math.ceil(_OVERLAP_RADII * radius + (_SHELL_SIGMAS + _TAIL_SIGMAS) * blur
                     + _SHELL_MARGIN + 1)


@dataclass(frozen=True)
class Block:
    """One block: its core [core_start, core_stop) and its extent [start, stop), (z, y, x)."""

    core_start: tuple
    core_stop: tuple
    start: tuple
    stop: tuple

    def read(self, volume) -> np.ndarray:
        """The block's voxels, float32 (a memory map reads only these).

        A file's memory map is opened afresh for the block and closed after it, so that the
        pages read do not stay resident in this process for the rest of the scan.
        """
        window = tuple(slice(a, b) for a, b in zip(self.start, self.stop, strict=True))
        return np.ascontiguousarray(_reopened(volume)[window], dtype=np.float32)


def _reopened(volume):
    """A file's memory map opened afresh (closed when dropped, so that the pages read through
    it do not stay resident in this process); any other array as it is."""
    if isinstance(volume, np.memmap) and isinstance(volume.base, mmap.mmap):
        return np.memmap(volume.filename, dtype=volume.dtype, mode="r", offset=volume.offset,
                         shape=volume.shape, order="F" if np.isfortran(volume) else "C")
    return volume


def plan(shape, core) -> list[Block]:
    """Blocks whose cores of at most ``core`` voxels (z, y, x) tile ``shape``; extents unset."""
    edges = [np.linspace(0, n, math.ceil(n / c) + 1).round().astype(int)
             for n, c in zip(shape, core, strict=True)]
    blocks = []
    for k in range(len(edges[0]) - 1):
        for j in range(len(edges[1]) - 1):
            for i in range(len(edges[2]) - 1):
                lo = (int(edges[0][k]), int(edges[1][j]), int(edges[2][i]))
                hi = (int(edges[0][k + 1]), int(edges[1][j + 1]), int(edges[2][i + 1]))
                blocks.append(Block(lo, hi, lo, hi))
    return blocks


def with_overlap(blocks: list[Block], width: int, shape) -> list[Block]:
    """The blocks with ``width`` voxels added on every side, within the scan."""
    return [Block(b.core_start, b.core_stop,
                  tuple(max(0, a - width) for a in b.core_start),
                  tuple(min(n, a + width) for a, n in zip(b.core_stop, shape, strict=True)))
            for b in blocks]


def _extent(n: int, core: int, width: int) -> int:
    """Largest extent (core and overlaps, within the scan) of the blocks along an axis of
    ``n`` voxels cut into cores of at most ``core``."""
    edges = np.linspace(0, n, math.ceil(n / core) + 1).round().astype(int)
    return int(np.max(np.minimum(edges[1:] + width, n) - np.maximum(edges[:-1] - width, 0)))


def _axis_cuts(n: int, width: int):
    """The distinct core sizes along an axis of ``n`` voxels, with the largest extent and the
    summed extents (cores and overlaps, within the scan) of the blocks each makes."""
    cores = sorted({math.ceil(n / count) for count in range(1, min(n, _MAX_CUTS) + 1)})
    rows = []
    for core in cores:
        edges = np.linspace(0, n, math.ceil(n / core) + 1).round().astype(int)
        extents = np.minimum(edges[1:] + width, n) - np.maximum(edges[:-1] - width, 0)
        rows.append((core, int(extents.max()), int(extents.sum())))
    return rows


def core_shape(limit: int, width: int, shape) -> tuple:
    """Core sizes (z, y, x) whose blocks (cores and overlaps, within the scan of ``shape``)
    each fit ``limit`` bytes with the fewest voxels in all (overlaps are work done twice);
    ValueError if not even the smallest cores fit."""
    cuts = [_axis_cuts(n, width) for n in shape]
    best, fewest = None, math.inf
    for z, y, x in itertools.product(*cuts):
        if z[1] * y[1] * x[1] * BLOCK_BYTES_PER_VOXEL <= limit and z[2] * y[2] * x[2] < fewest:
            best, fewest = (z[0], y[0], x[0]), z[2] * y[2] * x[2]
    if best is None:
        need = math.prod(min(n, 2 * width + 1) for n in shape) * BLOCK_BYTES_PER_VOXEL
        raise ValueError(f"memory_limit of {limit} bytes cannot hold one grain and its fit "
                         f"window (a block of {2 * width + 1} voxels across at least, about "
                         f"{need / 2**20:.0f} MiB); give at least {need} bytes")
    return best


@dataclass(frozen=True)
class ScanConstants:
    """What every part of a scan is segmented with, estimated once from the scan alone.

    Attributes
    ----------
    levels : GreyLevels or None
        The void and grain grey-level fields; None: fitted by the stages on the whole scan
        (the same fields).
    radius : float or None
        The expected radius (voxels) that sets the markers' and labels' scales; None: to be
        estimated by the stages on the array they segment, then the whole central window.
    blur : float or None
        The edge width (voxels) of every edge fit; None as ``radius``.
    grain_radius : float or None
        The median radius (voxels) of the central window's fitted spheres (``radius`` when
        given with the edge width): it sizes the blocks' overlaps (:func:`overlap`), which
        the expected radius, from the distance map's peaks, underestimates by a voxel or so.
    """

    levels: GreyLevels | None
    radius: float | None
    blur: float | None
    grain_radius: float | None = None


def central_window(shape, radius: float, limit: int) -> Block:
    """The window about the centre of a scan of ``shape`` whose grains stand for the scan's:
    ``_WINDOW_RADII`` radii across and at least ``_MIN_WINDOW`` voxels (a scan that small is
    its own window), within the scan, and at most what ``limit`` holds whole."""
    edge = min(max(math.ceil(_WINDOW_RADII * radius), _MIN_WINDOW),
               math.floor((limit / BYTES_PER_VOXEL) ** (1 / 3)))
    start = tuple(max(0, (n - edge) // 2) for n in shape)
    return Block(start, start, start, tuple(min(n, a + edge) for a, n in
                                            zip(start, shape, strict=True)))


def scan_constants(volume, options: Options, radius: float | None, limit: int, region=None,
                   whole: bool = False) -> ScanConstants:
    """The grey levels, expected radius and edge width of the whole scan, whatever ``limit``.

    The levels are fitted as the whole-volume segmentation fits them, on the copy binned by
    :func:`bridges.imaging._grey.level_binning`, or (the one way ``limit`` changes them) on a
    copy binned more coarsely when that does not fit ``limit``. The expected radius (unless
    given) and the edge width (unless ``options.blur`` gives it) are those the stages find on
    the central window (:func:`central_window`, sized by the radius measured on the binned
    copy). With ``whole`` (for the segmentation of the whole volume, which fits its levels
    itself) the levels are left None, and so are the radius and edge width when the window
    is the whole scan: the stages estimate them on it, as the window's would. ``region`` is
    the scan's field of view (:mod:`bridges.imaging._field_of_view`; None: all of it).
    """
    given = ScanConstants(None, radius, options.blur)
    # (a scan no wider than the window's least edge is its own window whatever the radius)
    if whole and (max(volume.shape) <= _MIN_WINDOW
                  or (radius is not None and options.blur is not None)):
        return given
    memory = max(1, math.ceil((math.prod(volume.shape) * BYTES_PER_VOXEL / limit) ** (1 / 3)))
    if min(volume.shape) < MIN_BINNED * memory:
        raise ValueError(f"memory_limit of {limit} bytes is too small to set the grey levels: "
                         f"the scan binned to fit it would be {min(volume.shape) // memory} "
                         f"voxels across (at least {MIN_BINNED} needed)")
    factor = max(memory, level_binning(volume.shape))
    levels = scan_levels(volume, options.denoise, options.background, factor, options.engine,
                         _reopened, grains=options.grains, region=region)
    if radius is not None and options.blur is not None:
        return replace(given, levels=levels, grain_radius=radius)
    rough = _copy_radius(volume, options, levels, factor, region) if radius is None else radius
    window = central_window(volume.shape, rough, limit)
    if whole and window.stop == tuple(volume.shape):
        return given
    image = window.read(volume)
    if not np.all(np.isfinite(image)):
        raise ValueError("volume contains NaN or infinite values")
    inside = None if region is None else region.inside(window.start, image.shape)
    stages = run_stages(image, options, radius, levels, window.start, constants_only=True,
                        inside=inside)
    # (a window of void has no radius of its own: the binned copy's stands)
    expected = rough if stages.radius is None else stages.radius
    grain = float(np.median(stages.radii[stages.fitted])) if stages.fitted.any() else expected
    return ScanConstants(None if whole else levels, expected, stages.blur, grain)


def _copy_radius(volume, options: Options, levels, factor: int, region) -> float:
    """The expected radius (voxels) measured on the scan's copy binned by ``factor`` and
    scaled back: it sizes the central window."""
    image = binned(volume, factor, _reopened) if factor > 1 else np.ascontiguousarray(
        volume, dtype=np.float32)
    if not np.all(np.isfinite(image)):
        raise ValueError("volume contains NaN or infinite values")
    inside = None if region is None else region.binned(factor)
    image = levels.prepare(image, inside)
    void, contrast = levels.fields_at(binned_axes(volume.shape, image.shape, factor))
    binary = (denoise(image, options.denoise, options.engine) - void) / contrast > 0.5
    if inside is not None:
        binary &= inside
    if not binary.any():
        raise ValueError("no grain voxels after binarisation")
    return factor * estimate_radius(seen_distance_map(binary, inside))


@dataclass(frozen=True)
class BlockResult:
    """The grains of one block: those its core owns, and (for the labels) every grain it
    labelled with the core's labels; centres (x, y, z) in scan voxels."""

    owned: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    fitted: np.ndarray
    masked: np.ndarray
    label_ids: np.ndarray
    blur: float
    core_labels: np.ndarray | None


def segment_block(image, block: Block, levels, radius: float, options: Options,
                  keep_labels: bool, inside=None) -> BlockResult:
    """Segment one block (its voxels ``image``, its field of view ``inside``, None: all of
    it) and mark the grains its core owns."""
    if not np.all(np.isfinite(image)):
        raise ValueError("volume contains NaN or infinite values")
    stages: Stages = run_stages(image, options, radius, levels, block.start, inside=inside)
    centres = stages.centres + np.array(block.start[::-1], dtype=float)
    # The voxel holding the centre (clipped to the scan: a cut grain's centre may lie outside).
    voxel = np.floor(centres[:, ::-1] + 0.5).astype(int)
    voxel = np.clip(voxel, 0, np.array(levels.shape) - 1)
    owned = np.all((voxel >= block.core_start) & (voxel < block.core_stop), axis=1)
    core_labels = None
    if keep_labels:
        window = tuple(slice(a - s, b - s) for a, b, s in zip(block.core_start, block.core_stop,
                                                              block.start, strict=True))
        core_labels = stages.labels[window].copy()
    return BlockResult(owned=owned, centres=centres, radii=stages.radii, fitted=stages.fitted,
                       masked=stages.masked, label_ids=stages.label_ids, blur=stages.blur,
                       core_labels=core_labels)


def _concurrency(pool) -> int:
    """Blocks that ``pool`` holds at once (ProcessPoolExecutor's workers; others one)."""
    return int(getattr(pool, "_max_workers", 1) or 1)


@contextlib.contextmanager
def _executor(given, blocks: int) -> Iterator:
    if given is None:
        if blocks == 1:
            yield SerialExecutor()
        else:
            with local_executor(workers=min(blocks, os.cpu_count() or 1)) as pool:
                yield pool
    elif hasattr(given, "submit") and hasattr(given, "shutdown"):
        yield given
    else:
        raise TypeError(f"executor must be a concurrent.futures.Executor or None, "
                        f"got {type(given).__name__}")


def _run(pool, volume, blocks, levels, radius, options, keep_labels, progress,
         region=None) -> list:
    """Every block's result, in block order; at most the pool's workers + 1 blocks are read
    and in flight at a time, so the volume is never held whole. Each block goes with its
    part of the field of view ``region`` (None: all of the scan)."""
    results = [None] * len(blocks)
    window = 1 if isinstance(pool, SerialExecutor) else _concurrency(pool) + 1
    pending = {}
    queue = iter(enumerate(blocks))
    with tqdm(total=len(blocks), disable=not progress, unit="block",
              desc="segment") as bar:
        def fill():
            for index, block in queue:
                image = block.read(volume)
                inside = None if region is None else region.inside(block.start, image.shape)
                future = pool.submit(segment_block, image, block, levels, radius, options,
                                     keep_labels, inside)
                pending[future] = index
                if len(pending) >= window:
                    return
        fill()
        while pending:
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for future in done:
                results[pending.pop(future)] = future.result()
                bar.update()
            fill()
    return results


def segment_blocks(volume, options: Options, radius: float | None, limit: int, executor,
                   progress: bool, block_shape=None, keep_labels: bool = True,
                   region=None) -> Stages:
    """The block-wise segmentation (see :func:`bridges.segment_grains`, Notes).

    Shared scan-wide, estimated once before the blocks by :func:`scan_constants` exactly as
    the whole-volume segmentation estimates them (the same numbers): the grey-level fields
    (fitted on the scan's binned copy), the expected radius (the markers' and labels'
    scale) and the edge width of every fit (unless given), both from the stages on the
    central window (:func:`central_window`). The median radius of the window's fitted
    spheres sizes the overlaps. What a block's edge fit still takes from its own grains,
    the median radius of the radius prior on grains cut by faces and the typical radius of
    the grains it adds where no sphere explains the image, acts on grains cut by faces:
    by its own, which it does not keep (their effect on those it keeps decays within the
    overlap), or by the scan's, which are not interior (the whole volume takes both from
    all its grains).

    ``block_shape`` (z, y, x) forces the cores' shape (tests); otherwise cubes as large as
    ``limit`` allows, shared by the executor's concurrent blocks. ``region`` is the scan's
    field of view (:mod:`bridges.imaging._field_of_view`; None: all of it).
    """
    shape = volume.shape
    # The default pool has a worker per core at most.
    workers = (os.cpu_count() or 1) if executor is None else _concurrency(executor)
    share = block_share(limit, workers, isinstance(executor, SerialExecutor))
    constants = scan_constants(volume, options, radius, share, region)
    levels, radius = constants.levels, constants.radius
    # One edge width for the scan: every block fits its grains with it.
    options = replace(options, blur=constants.blur)
    width = overlap(constants.grain_radius, _BLUR_MARGIN * max(START_BLUR, options.blur))
    core = block_shape or core_shape(share, width, shape)
    blocks = with_overlap(plan(shape, core), width, shape)
    with _executor(executor, len(blocks)) as pool:
        results = _run(pool, volume, blocks, levels, radius, options, keep_labels, progress,
                       region)
    owned = [r.owned for r in results]

    def kept(name):
        return np.concatenate([getattr(r, name)[o] for r, o in zip(results, owned, strict=True)])

    centres, radii = kept("centres"), kept("radii")
    ids = np.arange(1, len(radii) + 1)
    labels = _assemble_labels(shape, blocks, results, centres, radius) if keep_labels else None
    return Stages(labels=labels, label_ids=ids, centres=centres.reshape(-1, 3), radii=radii,
                  fitted=kept("fitted"), blur=float(options.blur), radius=float(radius),
                  masked=kept("masked"))


def _assemble_labels(shape, blocks, results, centres, radius) -> np.ndarray:
    """The scan's labels: each block's core labels renamed to the grain id (1 + index) of
    the grain they belong to, wherever it is owned (the nearest kept centre)."""
    labels = np.zeros(shape, dtype=np.int32)
    tree = cKDTree(centres) if len(centres) else None
    for block, result in zip(blocks, results, strict=True):
        rename = np.zeros(int(result.core_labels.max(initial=0)) + 1, dtype=np.int32)
        if tree is not None and len(result.label_ids):
            distance, index = tree.query(result.centres)
            same = distance < 0.5 * radius
            inside = result.label_ids < len(rename)
            rename[result.label_ids[same & inside]] = index[same & inside] + 1
        window = tuple(slice(a, b) for a, b in zip(block.core_start, block.core_stop,
                                                   strict=True))
        labels[window] = rename[result.core_labels]
    return labels
