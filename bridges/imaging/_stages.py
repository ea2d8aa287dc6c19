"""The intermediate images of the watershed segmentation, for figures and for inspection.

:func:`segmentation_stages` runs steps (1)-(6) of :func:`bridges.segment_grains` with its
stage functions (``_grey``, ``_markers``) and defaults, and returns every image on the way
instead of only the grains. It is a view of that pipeline, not a second implementation: the
tests check that its labels are those ``segment_grains`` starts its refinement from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridges.imaging._grey import denoise as _denoise
from bridges.imaging._grey import scan_levels
from bridges.imaging._markers import (
    _MARKER_DEPTH,
    _MARKER_SPACING,
    distance_map,
    place_markers,
    watershed_labels,
)
from bridges.imaging._segment import _check_common

__all__ = ["SegmentationStages", "segmentation_stages"]


@dataclass(frozen=True)
class SegmentationStages:
    """Images of the segmentation steps, each (nz, ny, nx) like the scan.

    Attributes
    ----------
    raw : ndarray of float32
        The scan as given.
    denoised : ndarray of float32
        After noise removal (the image binarisation sees), of the scan oriented (grains
        bright) and its outliers clipped, as :func:`bridges.segment_grains` prepares it.
    normalised : ndarray of float32
        ``denoised`` with the fitted void and grain grey-level fields mapped to 0 and 1.
    binary : ndarray of bool
        Grain phase: ``normalised > 1/2``.
    distance : ndarray of float32
        Euclidean distance to the void (``bwdist``), in voxels.
    markers : ndarray of int32
        Watershed markers (0 where none).
    labels : ndarray of int32
        Watershed labels; 0 is void and ridge lines.
    ridges : ndarray of bool
        Watershed ridge lines: grain voxels that belong to no label.
    marker_centres : ndarray, shape (K, 3)
        Centroid (x, y, z) of each marker, in the caller's length units.
    voxel_size : float
    origin : ndarray, shape (3,)
        Position (x, y, z) of the centre of voxel (0, 0, 0).
    radius_estimate : float
        Grain radius, in voxels, that set the marker scale.
    """

    raw: np.ndarray
    denoised: np.ndarray
    normalised: np.ndarray
    binary: np.ndarray
    distance: np.ndarray
    markers: np.ndarray
    labels: np.ndarray
    ridges: np.ndarray
    marker_centres: np.ndarray
    voxel_size: float
    origin: np.ndarray
    radius_estimate: float


def segmentation_stages(volume, voxel_size: float = 1.0, radius: float | None = None, *,
                        origin=(0.0, 0.0, 0.0), denoise: str = "reconstruction",
                        background: str = "quadratic", markers: str = "h-maxima",
                        marker_depth: float | None = None,
                        min_distance: float | None = None,
                        grains: str = "bright") -> SegmentationStages:
    """The images of the watershed segmentation of a scan, step by step.

    Parameters
    ----------
    volume, voxel_size, radius, origin, denoise, background, markers, marker_depth,
    min_distance, grains
        As in :func:`bridges.segment_grains` (same meanings and defaults).

    Returns
    -------
    SegmentationStages

    Raises
    ------
    ValueError
        As :func:`bridges.segment_grains` for a bad volume or bad options.

    Examples
    --------
    >>> import bridges as br
    >>> from bridges.imaging import Scene, Blur
    >>> from bridges.imaging import segmentation_stages
    >>> truth = br.Packing([[0.0, 0.0, 0.0], [2.0, 0.2, 0.0]], 1.0)
    >>> scene = Scene(voxel_size=0.1, effects=[Blur(1.0)])
    >>> stages = segmentation_stages(br.render(truth, scene), 0.1)
    >>> int(stages.labels.max()), stages.binary.dtype.name
    (2, 'bool')
    """
    from scipy import ndimage

    image, h, origin = _check_common(volume, voxel_size, radius, origin, denoise, background,
                                     markers, marker_depth, min_distance, grains=grains)

    # The grey-level stage of segment_grains (bridges.imaging._grey.normalise), keeping the
    # filtered image that binarisation sees.
    levels = scan_levels(image, denoise, background, 1, grains=grains)
    smooth = _denoise(levels.prepare(image), denoise)
    void, contrast = levels.fields()
    normalised = ((smooth - void) / contrast).astype(np.float32)
    binary = normalised > 0.5
    if not binary.any():
        raise ValueError("no grain voxels after binarisation")
    # The labels are segment_grains' own; the distance map and the markers behind them are
    # redrawn with the same defaults for display.
    labels, r_voxels = watershed_labels(binary, markers, None if radius is None else radius / h,
                                        marker_depth, min_distance)
    distance = distance_map(binary)
    depth = max(1.0, _MARKER_DEPTH * r_voxels) if marker_depth is None else float(marker_depth)
    spacing = _MARKER_SPACING * r_voxels if min_distance is None else float(min_distance)
    seeds = place_markers(distance, binary, markers, r_voxels, depth, spacing).astype(np.int32)
    ids = np.arange(1, int(seeds.max()) + 1)
    zyx = np.array(ndimage.center_of_mass(np.ones_like(seeds), seeds, ids)).reshape(-1, 3)
    return SegmentationStages(
        raw=image, denoised=smooth.astype(np.float32), normalised=normalised, binary=binary,
        distance=distance, markers=seeds, labels=labels, ridges=binary & (labels == 0),
        marker_centres=origin + zyx[:, ::-1] * h, voxel_size=h, origin=origin,
        radius_estimate=r_voxels)
