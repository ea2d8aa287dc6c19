"""The field of view of a scan: the voxels that hold evidence of grain or void.

A reconstructed tomogram is a cylinder about the rotation (z) axis; outside it the volume is
constant (zero padding) or noise. :func:`field_of_view` turns the ``mask`` argument of
:func:`bridges.segment_grains` into a :class:`Region`, which gives the field of view of any
block of the scan without holding the scan's whole mask (a cylinder is a formula).
:func:`find_cylinder` measures the cylinder from the scan itself, read slab by slab.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Cylinder", "MaskArray", "Region", "field_of_view", "find_cylinder"]

# The cylinder found is shrunk by this many voxels: reconstructions are least reliable at the
# edge of their field of view, and the columns found there are part inside, part out.
_CYLINDER_MARGIN = 1.0
# A field of view is a cylinder when the columns it holds are this much of the disc it
# fits, and a part of the scan when that disc leaves at least this fraction of the columns
# outside; the columns outside must vary along z at most this fraction as much as those
# inside.
_DISC_AGREEMENT = 0.97
_MIN_OUTSIDE = 0.02
_MAX_OUTSIDE_VARIATION = 0.5
# z slices read at a time to measure the columns.
_SLAB = 16


class Region:
    """The field of view of a scan of ``shape`` (z, y, x); see :meth:`inside`."""

    shape: tuple

    def inside(self, corner=(0, 0, 0), shape=None) -> np.ndarray:
        """The field of view (bool) on the box of ``shape`` voxels (default: the whole scan)
        whose first voxel is ``corner`` (z, y, x) of the scan."""
        raise NotImplementedError

    def binned(self, factor: int) -> np.ndarray:
        """The field of view of the scan's copy binned by ``factor``
        (:func:`bridges.imaging._grey.binned`): the binned voxels whose voxels are all in it."""
        return _all_in_cells(self.inside(), factor)


def _all_in_cells(inside: np.ndarray, factor: int) -> np.ndarray:
    """Cells of ``factor`` voxels along each axis of ``inside`` (the remainder at the far
    faces dropped) whose voxels are all True."""
    if factor == 1:
        return inside
    cut = [n // factor for n in inside.shape]
    cells = inside[tuple(slice(0, n * factor) for n in cut)]
    shape = [v for n in cut for v in (n, factor)]
    return cells.reshape(shape).all(axis=tuple(range(1, 2 * inside.ndim, 2)))


@dataclass(frozen=True)
class Cylinder(Region):
    """The voxels whose centre lies within ``radius`` voxels of the axis parallel to z
    through (``x``, ``y``) (voxel coordinates), in a scan of ``shape``."""

    x: float
    y: float
    radius: float
    shape: tuple

    def inside(self, corner=(0, 0, 0), shape=None) -> np.ndarray:
        shape = self.shape if shape is None else tuple(shape)
        return np.broadcast_to(self._disc(corner[1:], shape[1:]), shape).copy()

    def binned(self, factor: int) -> np.ndarray:
        # The disc binned, along z as many binned slices as the copy has.
        disc = _all_in_cells(self._disc((0, 0), self.shape[1:]), factor)
        return np.broadcast_to(disc, (self.shape[0] // factor, *disc.shape)).copy()

    def _disc(self, corner, shape) -> np.ndarray:
        """The cylinder's section on the (y, x) box of ``shape`` from ``corner``."""
        y = np.arange(corner[0], corner[0] + shape[0], dtype=float)[:, None] - self.y
        x = np.arange(corner[1], corner[1] + shape[1], dtype=float)[None, :] - self.x
        return x * x + y * y <= self.radius * self.radius


@dataclass(frozen=True, eq=False)
class MaskArray(Region):
    """A field of view given voxel by voxel (``mask``, bool, the scan's shape)."""

    mask: np.ndarray

    @property
    def shape(self) -> tuple:
        return self.mask.shape

    def inside(self, corner=(0, 0, 0), shape=None) -> np.ndarray:
        shape = self.shape if shape is None else tuple(shape)
        window = tuple(slice(a, a + n) for a, n in zip(corner, shape, strict=True))
        return np.array(self.mask[window], dtype=bool)


def field_of_view(mask, volume, reopen=None) -> Region | None:
    """The field of view ``mask`` (None, a boolean array of the volume's shape, or
    'cylinder', found by :func:`find_cylinder`) of ``volume`` (an array or a memory map,
    read through ``reopen`` when given); None when the mask is None or holds every voxel.

    Raises
    ------
    ValueError
        A mask of another shape, type or text; one that holds no voxel; no cylinder found.
    TypeError
        ``mask`` is neither None, an array nor a string.
    """
    if mask is None:
        return None
    if isinstance(mask, str):
        if mask != "cylinder":
            raise ValueError(f"mask must be None, a boolean array or 'cylinder', got {mask!r}")
        return find_cylinder(volume, reopen)
    if not isinstance(mask, np.ndarray):
        raise TypeError(f"mask must be None, a boolean array or 'cylinder', "
                        f"got {type(mask).__name__}")
    if mask.dtype != bool:
        raise ValueError(f"mask must be a boolean array (True inside the field of view), got "
                         f"dtype {mask.dtype}")
    if mask.shape != volume.shape:
        raise ValueError(f"mask has shape {mask.shape}, the volume {volume.shape}: they must "
                         f"be the same")
    if not mask.any():
        raise ValueError("mask holds no voxel: nothing to segment")
    return None if mask.all() else MaskArray(mask)


def _column_variation(volume, reopen) -> np.ndarray:
    """Standard deviation along z of every (y, x) column of the volume, read ``_SLAB``
    slices at a time."""
    nz = volume.shape[0]
    total = np.zeros(volume.shape[1:])
    squares = np.zeros(volume.shape[1:])
    # Offsets from the first slice keep the sums of squares from cancelling.
    first = np.asarray((volume if reopen is None else reopen(volume))[0], dtype=np.float64)
    for k in range(0, nz, _SLAB):
        source = volume if reopen is None else reopen(volume)
        slab = np.asarray(source[k:k + _SLAB], dtype=np.float64) - first
        total += slab.sum(axis=0)
        squares += np.einsum("kji,kji->ji", slab, slab)
    mean = total / nz
    return np.sqrt(np.maximum(squares / nz - mean * mean, 0.0))


def find_cylinder(volume, reopen=None) -> Cylinder:
    """The reconstruction's cylindrical field of view about the z axis.

    Inside it the columns along z cross grains and void, outside they are constant or noise:
    the columns whose grey levels vary more along z than Otsu's threshold on that variation
    (the largest connected region of them, its holes filled) are inside, and the disc of the
    same area about their centroid, shrunk by ``_CYLINDER_MARGIN`` voxels, is the field of
    view.

    Raises
    ------
    ValueError
        The scan is too short along z to tell, or the columns found are not a disc leaving
        part of the scan outside, or those outside vary along z as much as those inside.
    """
    from scipy import ndimage
    from skimage import filters

    if volume.shape[0] < 3:
        raise ValueError(f"mask='cylinder' needs at least 3 slices along z, got "
                         f"{volume.shape[0]}")
    variation = _column_variation(volume, reopen)
    if not np.all(np.isfinite(variation)) or variation.max() == variation.min():
        raise ValueError("mask='cylinder': every column of the scan varies alike along z, so "
                         "no cylindrical field of view can be told from the outside")
    columns = variation > filters.threshold_otsu(variation)
    regions, count = ndimage.label(columns)
    sizes = ndimage.sum_labels(columns, regions, np.arange(1, count + 1))
    columns = ndimage.binary_fill_holes(regions == 1 + int(np.argmax(sizes)))
    y, x = (float(c) for c in ndimage.center_of_mass(columns))
    radius = math.sqrt(columns.sum() / math.pi)
    jj, ii = np.indices(columns.shape)
    disc = (ii - x) ** 2 + (jj - y) ** 2 <= radius * radius
    agreement = (disc & columns).sum() / (disc | columns).sum()
    outside = ~disc
    if (agreement < _DISC_AGREEMENT or outside.mean() < _MIN_OUTSIDE
            or not np.median(variation[outside]) <= _MAX_OUTSIDE_VARIATION
            * np.median(variation[disc])):
        raise ValueError(f"mask='cylinder' found no cylindrical field of view: the columns "
                         f"that vary along z are {agreement:.0%} of a disc (at least "
                         f"{_DISC_AGREEMENT:.0%} needed) leaving {outside.mean():.1%} of the "
                         f"scan outside (at least {_MIN_OUTSIDE:.0%}); give a boolean mask "
                         f"or none")
    return Cylinder(x=x, y=y, radius=radius - _CYLINDER_MARGIN, shape=tuple(volume.shape))
