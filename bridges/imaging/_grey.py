"""Grey-level stage of the segmentation: noise removal, and the void and grain levels.

The levels are smooth polynomial fields in (z, y, x) fitted to the cores of each phase, which
takes slow drift and cupping out of the image before binarisation. Fitted once on a whole
scan, they can normalise any block of it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BACKGROUND", "DENOISE", "denoise", "grey_levels", "normalise"]

DENOISE = ("median", "gaussian", "opening", "reconstruction", "none")
# The degree of the polynomial level fields is the index of the name.
BACKGROUND = ("none", "linear", "quadratic")


def denoise(volume: np.ndarray, method: str) -> np.ndarray:
    """The image binarisation sees (the edge fit uses the unfiltered grey levels)."""
    from scipy import ndimage
    from skimage import morphology

    ball = morphology.ball(1)
    if method == "median":
        return ndimage.median_filter(volume, size=3)
    if method == "gaussian":
        return ndimage.gaussian_filter(volume, 1.0)
    if method == "opening":
        return ndimage.grey_closing(ndimage.grey_opening(volume, footprint=ball), footprint=ball)
    if method == "reconstruction":
        # Opening then closing by reconstruction (erosion/dilation followed by a geodesic
        # reconstruction): removes specks smaller than the ball while keeping the grain
        # outlines, as in the paper's (MATLAB) recipe.
        eroded = ndimage.grey_erosion(volume, footprint=ball)
        opened = morphology.reconstruction(eroded, volume, method="dilation")
        dilated = ndimage.grey_dilation(opened, footprint=ball)
        return morphology.reconstruction(dilated, opened, method="erosion").astype(np.float32)
    return volume


def _terms(z, y, x, degree: int) -> list:
    """Monomials of (z, y, x) up to ``degree`` (at most 2), constant first."""
    terms = [np.ones_like(z * y * x)]
    if degree >= 1:
        terms += [z, y, x]
    if degree >= 2:
        terms += [z * z, y * y, x * x, z * y, z * x, y * x]
    return terms


def _axes(shape, stride: int = 1):
    """Coordinates in [-1, 1] along (z, y, x), shaped to broadcast, every ``stride``-th."""
    return [np.linspace(-1.0, 1.0, n, dtype=np.float32)[::stride].reshape(
        [-1 if a == axis else 1 for a in range(3)]) for axis, n in enumerate(shape)]


def _design(shape, degree: int, stride: int) -> np.ndarray:
    """Least-squares design matrix of the polynomial on a strided grid, one row a voxel."""
    z, y, x = _axes(shape, stride)
    return np.stack([np.broadcast_to(t, (z.size, y.size, x.size)).ravel()
                     for t in _terms(z, y, x, degree)], axis=1).astype(np.float64)


def _evaluate(coefficients, shape, degree: int) -> np.ndarray:
    """The polynomial on the full grid, float32."""
    z, y, x = _axes(shape)
    value = np.zeros(shape, dtype=np.float32)
    for c, term in zip(coefficients, _terms(z, y, x, degree), strict=True):
        value += np.float32(c) * term
    return value


def grey_levels(smooth: np.ndarray, raw: np.ndarray, degree: int):
    """Smooth void and grain grey-level fields (z, y, x), by least squares on phase cores.

    Grain and void are classified (Otsu on the first pass, then the normalised image at 1/2).
    Only their cores enter the fit: grain voxels at least half the typical grain radius from
    the void, void voxels at least two voxels from the grains (one where the pores are
    thinner), so that edge voxels and interstices closed by the blur do not bias the levels.
    A polynomial of ``degree`` in (z, y, x) is fitted to the raw grey levels of each core on
    a strided subsample; degree 0 is one global level per phase.
    """
    from scipy import ndimage
    from skimage import filters

    stride = max(1, math.ceil((smooth.size / 2.5e5) ** (1 / 3)))  # <= 250 000 samples
    design = _design(smooth.shape, degree, stride)
    grain = smooth > filters.threshold_otsu(smooth)
    fields = None
    for _ in range(2):
        if grain.all() or not grain.any():
            raise ValueError("volume has no contrast between grain and void")
        depth_in = ndimage.distance_transform_edt(grain)
        depth_out = ndimage.distance_transform_edt(~grain)
        cores = (depth_out >= min(2.0, max(1.0, 0.5 * depth_out.max())),
                 depth_in >= max(1.5, 0.5 * np.percentile(depth_in[grain], 99)))
        fields = []
        for core in cores:
            pick = core[::stride, ::stride, ::stride].ravel()
            if pick.sum() < 4 * design.shape[1]:
                raise ValueError("volume has too few grain or void voxels to set grey levels")
            values = raw[::stride, ::stride, ::stride].ravel()[pick]
            coefficients, *_ = np.linalg.lstsq(design[pick], values, rcond=None)
            fields.append(_evaluate(coefficients, smooth.shape, degree))
        void, solid = fields
        typical = float(np.median((solid - void)[cores[1]]))
        if not typical > 0:
            raise ValueError("grains are not brighter than the void")
        # Far from any grain the polynomial extrapolates; keep the contrast within a factor
        # of 1.5 of its typical value there so that no void region flips to grain.
        solid = void + np.clip(solid - void, typical / 1.5, typical * 1.5)
        grain = (smooth - void) / (solid - void) > 0.5
    return void, solid


def normalise(image: np.ndarray, method: str, background: str):
    """The grey-level stage: void and contrast fields, normalised image and binary grains.

    ``method`` names the filter of :func:`denoise` (binarisation only), ``background`` the
    degree of the level fields. Returns ``(void, contrast, normalised, binary)``: the void
    level and grain - void contrast fields, the unfiltered image scaled to void 0 and grain 1,
    and the filtered image's grain phase (normalised above 1/2).
    """
    smooth = denoise(image, method)
    void, solid = grey_levels(smooth, image, BACKGROUND.index(background))
    contrast = solid - void
    normalised = (image - void) / contrast
    binary = (smooth - void) / contrast > 0.5
    if not binary.any():
        raise ValueError("no grain voxels after binarisation")
    return void, contrast, normalised, binary
