"""The segmentation's stages run in turn on one array: a whole scan, or one block of it.

:func:`run_stages` takes an array and what must be the same in every block of a scan (the grey
levels, the expected radius and, block-wise, the edge width) and returns plain arrays in the
array's own voxel coordinates; :mod:`bridges.imaging._segment` validates the input and
assembles the result, :mod:`bridges.imaging._blocks` drives the blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridges._engine import implementation
from bridges.imaging import _fit_kernels
from bridges.imaging._edge_fit import EdgeFit, cut_by_mask
from bridges.imaging._grey import GreyLevels, normalise
from bridges.imaging._markers import (
    distance_map,
    label_spheres,
    seen_distance_map,
    watershed_labels,
)

__all__ = ["Options", "Stages", "run_stages"]

# Edge width (voxels) the fit starts from when it estimates it: a PSF of about a voxel.
START_BLUR = 1.0


@dataclass(frozen=True)
class Options:
    """The options of :func:`bridges.segment_grains` that the stages read (checked there)."""

    denoise: str = "reconstruction"
    background: str = "quadratic"
    markers: str = "h-maxima"
    marker_depth: float | None = None
    min_distance: float | None = None
    refine: str = "fit"
    blur: float | None = None
    sweeps: int = 10
    cut_radius: str = "prior"
    engine: str = "numba"
    grains: str = "bright"


@dataclass(frozen=True)
class Stages:
    """What :func:`run_stages` found; lengths in voxels, centres (x, y, z) of the array."""

    labels: np.ndarray
    label_ids: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    fitted: np.ndarray
    blur: float
    radius: float
    masked: np.ndarray


def run_stages(image: np.ndarray, options: Options, radius: float | None = None,
               levels: GreyLevels | None = None, corner=(0, 0, 0),
               constants_only: bool = False, inside: np.ndarray | None = None) -> Stages:
    """Grey levels, markers and labels, first spheres and the edge fit on ``image``.

    ``radius`` (voxels) is the expected grain radius, None to estimate it here; ``levels``
    the scan's grey levels, None to fit them on ``image``; ``corner`` the first voxel (z, y, x)
    of ``image`` in the scan that ``levels`` describe. ``constants_only``: stop once the expected
    radius and the edge width are known (the edge fit's estimate when ``options.blur`` is
    None), the spheres left rough. ``inside``
    is the field of view of ``image`` (None: all of it); the result's ``masked`` flags the
    grains reaching out of it (:func:`bridges.imaging._edge_fit.cut_by_mask`).
    """
    kernels = implementation(options.engine, _fit_kernels)
    if inside is not None and inside.all():
        inside = None  # a block wholly in the field of view is segmented as without one
    image, void, contrast, normalised, binary = normalise(
        image, options.denoise, options.background, levels=levels, corner=corner,
        engine=options.engine, grains=options.grains, inside=inside)
    depth = None if inside is None else distance_map(inside, options.engine)
    if not binary.any():
        if levels is None:
            raise ValueError("no grain voxels after binarisation")
        # A block of void (above a packing, say) holds no grain.
        none = np.zeros((0, 3))
        return Stages(labels=np.zeros(image.shape, dtype=np.int32),
                      label_ids=np.zeros(0, dtype=int), centres=none, radii=none[:, 0],
                      fitted=np.zeros(0, dtype=bool),
                      blur=START_BLUR if options.blur is None else float(options.blur),
                      radius=radius, masked=np.zeros(0, dtype=bool))
    distance = seen_distance_map(binary, inside, options.engine)
    labels, r_voxels = watershed_labels(binary, options.markers, radius, options.marker_depth,
                                        options.min_distance, options.engine, distance=distance)
    del binary
    del distance
    ids, centres, radii = label_spheres(normalised, labels, r_voxels, options.engine)
    fitted = np.zeros(len(ids), dtype=bool)
    sigma = START_BLUR if options.blur is None else float(options.blur)
    if options.refine == "fit" and len(ids) and not (constants_only and options.blur is not None):
        fit = EdgeFit(image, void, contrast, labels, ids, centres, radii, sigma,
                      options.cut_radius, kernels, depth=depth)
        if constants_only:
            sigma = fit.estimate_blur()
        else:
            sigma = fit.run(normalised, estimate_blur=options.blur is None,
                            sweeps=options.sweeps)
        centres, radii, fitted, ids = fit.centres, fit.radii, fit.fitted, fit.label_ids
    masked = cut_by_mask(centres, radii, depth)
    return Stages(labels=labels, label_ids=ids, centres=centres, radii=radii, fitted=fitted,
                  blur=sigma, radius=r_voxels, masked=masked)
