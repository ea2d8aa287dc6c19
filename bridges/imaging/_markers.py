"""Markers and labels stage of the segmentation: distance map, markers, watershed, first spheres.

Input is the binary grain phase (and, for the first spheres, the normalised image) of a scan or
of one block of it; lengths in voxels, centres (x, y, z).
"""

from __future__ import annotations

import numpy as np

from bridges._engine import DEFAULT_ENGINE, implementation
from bridges.imaging import _morphology_kernels

__all__ = ["MARKERS", "distance_map", "distance_to_void", "estimate_radius", "h_maxima",
           "label_spheres", "place_markers", "seen_distance_map", "watershed_labels"]

MARKERS = ("h-maxima", "peaks")
# Labels smaller than this fraction of the expected grain volume are noise, not grains.
_MIN_VOLUME_FRACTION = 0.1
# Default marker depth (h-maxima) and spacing (peaks), as fractions of the expected radius:
# deep and wide enough that a grain's plateau gives one marker, below the dip between two
# touching grains' maxima.
_MARKER_DEPTH = 0.2
_MARKER_SPACING = 0.6
# Peaks lower than this fraction of the radius are necks between grains, not grain centres.
_PEAK_HEIGHT = 0.3


def distance_to_void(binary: np.ndarray, engine: str = DEFAULT_ENGINE) -> np.ndarray:
    """Euclidean distance (voxels, float64) of each voxel to the nearest False voxel of
    ``binary``: the values of ``scipy.ndimage.distance_transform_edt``, from the engine's
    kernel (:func:`bridges.imaging._morphology_kernels.distance_to_void`)."""
    binary = np.ascontiguousarray(binary, dtype=bool)
    if binary.all():
        # Without a False voxel the distance is undefined; the kernel needs one, scipy
        # answers with values of its own.
        from scipy import ndimage

        return ndimage.distance_transform_edt(binary)
    return implementation(engine, _morphology_kernels).distance_to_void(binary)


def distance_map(binary: np.ndarray, engine: str = DEFAULT_ENGINE) -> np.ndarray:
    """Euclidean distance (voxels, float32) of each grain voxel to the void
    (:func:`distance_to_void`)."""
    return distance_to_void(binary, engine).astype(np.float32)


def seen_distance_map(binary: np.ndarray, inside: np.ndarray | None,
                      engine: str = DEFAULT_ENGINE) -> np.ndarray:
    """:func:`distance_map` of the grain phase ``binary`` within a field of view (``inside``;
    None: all of it), whose outside is no void evidence: as a face of the volume, it does
    not end a grain, and its own distances are 0."""
    if inside is None:
        return distance_map(binary, engine)
    distance = distance_map(binary | ~inside, engine)
    distance[~inside] = 0.0
    return distance


def estimate_radius(distance: np.ndarray) -> float:
    """Typical grain radius (voxels): the median height of the distance-map peaks."""
    from scipy import ndimage

    top = float(distance.max())
    peaks = (distance == ndimage.maximum_filter(distance, size=5)) & (distance >= 0.5 * top)
    return float(np.median(distance[peaks]))


def h_maxima(image: np.ndarray, depth: float, engine: str = DEFAULT_ENGINE) -> np.ndarray:
    """The regional maxima of ``image`` (float32) at least ``depth`` high, as a bool mask.

    scikit-image's ``morphology.h_maxima`` with its 26-neighbourhood, the same voxels, but
    its reconstruction by dilation (which sorts every voxel) is the engine's
    ``reconstruct_dilation`` (:mod:`bridges.imaging._morphology_kernels`).
    """
    image = np.ascontiguousarray(image, dtype=np.float32)
    if depth > np.ptp(image):
        return np.zeros(image.shape, dtype=bool)
    # As scikit-image does, the seed lies below image - depth by twice the float resolution
    # of each value, so that rounding cannot leave a seed voxel above it.
    seed = image - np.float32(depth) - 2 * np.finfo(np.float32).resolution * np.abs(image)
    reconstruct = implementation(engine, _morphology_kernels).reconstruct_dilation
    return (image - reconstruct(seed, image, _morphology_kernels.SCAN_PAIRS_MAXIMA)
            >= np.float32(depth))


def place_markers(distance, binary, method, radius, depth, min_distance,
                  engine: str = DEFAULT_ENGINE) -> np.ndarray:
    """Labelled markers (int32, 0 elsewhere) at the maxima of the distance map."""
    from scipy import ndimage
    from skimage.feature import peak_local_max

    if method == "h-maxima":
        maxima = h_maxima(distance, depth, engine)
        markers, _ = ndimage.label(maxima & binary, structure=np.ones((3, 3, 3)))
        return markers
    points = peak_local_max(distance, min_distance=max(1, round(min_distance)),
                            threshold_abs=_PEAK_HEIGHT * radius, labels=binary.astype(np.int32),
                            exclude_border=False)
    markers = np.zeros(distance.shape, dtype=np.int32)
    markers[tuple(points.T)] = np.arange(1, len(points) + 1)
    return markers


def watershed_labels(binary: np.ndarray, method: str, radius: float | None,
                     marker_depth: float | None, min_distance: float | None,
                     engine: str = DEFAULT_ENGINE, distance: np.ndarray | None = None):
    """Watershed of the negated distance map inside ``binary``, with ridge lines.

    The flooding is Meyer's (:func:`bridges.imaging._morphology_kernels.watershed`): a voxel
    reached from two basins is a ridge voxel, as in MATLAB's ``watershed`` that the paper used.
    (scikit-image's ``watershed_line=True`` draws much the same lines, 0.3 % of the voxels
    labelled otherwise on a 29 voxels-per-diameter scan, but queues a voxel once per
    labelled neighbour: 9 times slower there.)

    ``radius`` (voxels) is the expected grain radius, None to estimate it from the distance
    map; ``marker_depth`` and ``min_distance`` (voxels) default to fractions of it; ``engine``
    runs the distance map, the h-maxima's reconstruction (:func:`h_maxima`) and the flooding;
    ``distance`` is the distance map when the caller has it (:func:`seen_distance_map`), None
    to compute it. Returns the labels (int32, 0 for void and ridges) and the radius used.
    """
    if distance is None:
        distance = distance_map(binary, engine)
    r_voxels = estimate_radius(distance) if radius is None else radius
    depth = max(1.0, _MARKER_DEPTH * r_voxels) if marker_depth is None else float(marker_depth)
    spacing = _MARKER_SPACING * r_voxels if min_distance is None else float(min_distance)
    seeds = place_markers(distance, binary, method, r_voxels, depth, spacing, engine)
    flood = implementation(engine, _morphology_kernels).watershed
    return flood(-distance, seeds.astype(np.int32), binary), r_voxels


def label_spheres(normalised: np.ndarray, labels: np.ndarray, radius: float,
                  engine: str = DEFAULT_ENGINE):
    """The grains among the labels and a first sphere for each.

    Labels below a tenth of the volume of a ball of ``radius`` are dropped. Each grain's
    centre is its grey-weighted centroid and its radius that of a ball of its integrated grey
    level (``normalised`` clipped to [0, 1]), summed in one pass (the engine's
    ``label_moments``). Returns ``(label_ids, centres, radii)``.
    """
    sums = implementation(engine, _morphology_kernels).label_moments(
        np.ascontiguousarray(normalised, dtype=np.float32), labels)
    ids = np.flatnonzero(sums[:, 0] >= _MIN_VOLUME_FRACTION * 4 / 3 * np.pi * radius**3)
    ids = ids[ids > 0]
    centres = sums[ids, 2:][:, ::-1] / sums[ids, 1:2]
    radii = np.cbrt(3 * sums[ids, 1] / (4 * np.pi))
    return ids, centres, radii
