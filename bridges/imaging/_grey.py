"""Grey-level stage of the segmentation: noise removal, and the void and grain levels.

The levels are smooth polynomial fields in (z, y, x) fitted to the cores of each phase, which
takes slow drift and cupping out of the image before binarisation. They are held as
:class:`GreyLevels`, polynomials in the whole scan's coordinates: fitted once (on the scan, or
on a binned copy of a scan too large to hold), they normalise any block of it.

Before the fit the scan is oriented (grains bright) and its outliers (zingers, stripes,
unnormalised edges) are clipped to the range its voxels span once isolated voxels and thin
lines are set aside (:func:`plausible_range`), so that one voxel cannot set a level; voxels
outside the field of view (``inside`` False) take a void-like value and are never grain or
void evidence. :meth:`GreyLevels.prepare` does the same to any block of the scan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bridges._engine import DEFAULT_ENGINE, implementation
from bridges.imaging import _morphology_kernels
from bridges.imaging._field_of_view import MaskArray
from bridges.imaging._markers import distance_to_void

__all__ = ["BACKGROUND", "DENOISE", "GRAINS", "MIN_BINNED", "GreyLevels", "binned",
           "binned_axes", "denoise", "grey_levels", "level_binning", "normalise",
           "plausible_range", "scan_levels"]

DENOISE = ("median", "gaussian", "opening", "reconstruction", "none")
# The degree of the polynomial level fields is the index of the name.
BACKGROUND = ("none", "linear", "quadratic")
# Which phase is the grains: brighter or darker than the void.
GRAINS = ("bright", "dark")
# Grey levels farther than this many times the plausible range beyond it are outliers; no
# voxel of a scan with noise up to half its contrast comes near (its plausible range is the
# contrast and more, its noise tails a fraction of it beyond).
_OUTLIER_SPANS = 3.0
# Residuals of the level fields' fit beyond this many robust spreads are outliers: Gaussian
# noise leaves none (1e-15 of the voxels), a stripe through a phase's core all of its voxels.
_TRIM_SPREADS = 8.0


def denoise(volume: np.ndarray, method: str, engine: str = DEFAULT_ENGINE) -> np.ndarray:
    """The image binarisation sees (the edge fit uses the unfiltered grey levels).

    ``engine`` runs the reconstructions of ``method='reconstruction'`` with the numba kernel
    of :mod:`bridges.imaging._morphology_kernels`, compiled or not (the same image).
    """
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
        # Reconstruction by erosion is that by dilation of the negated images.
        reconstruct = implementation(engine, _morphology_kernels).reconstruct_dilation
        image = np.ascontiguousarray(volume, dtype=np.float32)
        eroded = ndimage.grey_erosion(image, footprint=ball)
        opened = reconstruct(eroded, image, _morphology_kernels.SCAN_PAIRS_OPENING)
        dilated = ndimage.grey_dilation(opened, footprint=ball)
        return -reconstruct(-dilated, -opened, _morphology_kernels.SCAN_PAIRS_CLOSING)
    return volume


def _terms(z, y, x, degree: int) -> list:
    """Monomials of (z, y, x) up to ``degree`` (at most 2), constant first."""
    terms = [np.ones_like(z * y * x)]
    if degree >= 1:
        terms += [z, y, x]
    if degree >= 2:
        terms += [z * z, y * y, x * x, z * y, z * x, y * x]
    return terms


def _axes(scan_shape, positions):
    """Coordinates in [-1, 1] of the whole scan (voxel 0 at -1, the last at 1) of the voxel
    ``positions`` (fractional for binned voxels) along (z, y, x), float32, shaped to broadcast.
    """
    # i * step - 1, as numpy.linspace(-1, 1, n) computes it: a block's coordinates are the
    # very numbers of the whole scan's.
    return [(np.asarray(p, dtype=np.float64) * (2.0 / (n - 1)) - 1.0).astype(np.float32)
            .reshape([-1 if a == axis else 1 for a in range(3)])
            for axis, (n, p) in enumerate(zip(scan_shape, positions, strict=True))]


def binned_axes(scan_shape, shape, binning: int = 1):
    """Coordinates (of :func:`_axes`) of the voxels of a copy of the scan of ``scan_shape``
    binned by ``binning`` along each axis, of ``shape``: binned voxel i covers voxels
    binning * i to binning * (i + 1) - 1."""
    return _axes(scan_shape, [binning * np.arange(n) + (binning - 1) / 2 for n in shape])


def _design(axes, degree: int) -> np.ndarray:
    """Least-squares design matrix of the polynomial on a grid, one row a voxel."""
    z, y, x = axes
    return np.stack([np.broadcast_to(t, (z.size, y.size, x.size)).ravel()
                     for t in _terms(z, y, x, degree)], axis=1).astype(np.float64)


def _evaluate(coefficients, axes, degree: int) -> np.ndarray:
    """The polynomial on a grid, float32."""
    z, y, x = axes
    value = np.zeros((z.size, y.size, x.size), dtype=np.float32)
    for c, term in zip(coefficients, _terms(z, y, x, degree), strict=True):
        value += np.float32(c) * term
    return value


@dataclass(frozen=True)
class GreyLevels:
    """Void and grain grey-level fields of a scan, as polynomials in its coordinates.

    Attributes
    ----------
    void, solid : ndarray
        Coefficients of the void and grain polynomials (monomials of :func:`_terms`) in the
        whole scan's coordinates, [-1, 1] along each axis.
    degree : int
        Degree of the polynomials (0, 1 or 2).
    typical : float
        Typical grain - void contrast; away from the grains, where the polynomials
        extrapolate, the contrast is kept within a factor of 1.5 of it.
    shape : tuple of int
        Shape (nz, ny, nx) of the whole scan.
    plausible : tuple of float
        The scan's grey levels once oriented (grains bright), outliers set aside
        (:func:`plausible_range`).
    dark : bool
        The grains are darker than the void: the scan is negated before anything else.
    """

    void: np.ndarray
    solid: np.ndarray
    degree: int
    typical: float
    shape: tuple
    plausible: tuple = (-np.inf, np.inf)
    dark: bool = False

    def prepare(self, image: np.ndarray, inside: np.ndarray | None = None) -> np.ndarray:
        """A block of the scan (float32) as the stages read it: oriented so that the grains
        are bright, outliers clipped to ``_OUTLIER_SPANS`` plausible ranges beyond it, and the
        voxels outside the field of view (``inside`` False) set to the lowest plausible
        level. ``image`` itself is never modified; it is returned as it is when nothing
        changes."""
        return _prepared(image, self.dark, self.plausible, inside)

    def fields(self, corner=(0, 0, 0), shape=None):
        """The void level and grain - void contrast (float32) on the box of ``shape`` voxels
        (default: the whole scan) whose first voxel is ``corner`` (z, y, x) of the scan."""
        shape = self.shape if shape is None else shape
        return self.fields_at(_axes(self.shape, [c + np.arange(n)
                                                 for c, n in zip(corner, shape, strict=True)]))

    def fields_at(self, axes):
        """The void level and contrast on the grid of coordinate ``axes`` (of :func:`_axes`)."""
        void = _evaluate(self.void, axes, self.degree)
        solid = _evaluate(self.solid, axes, self.degree)
        solid = void + np.clip(solid - void, np.float32(self.typical / 1.5),
                               np.float32(self.typical * 1.5))
        return void, solid - void


# Samples, at most, of the least-squares fit of the level fields; voxels across, at least,
# of the binned copy of a scan they are fitted on; and the binning at most of that copy when
# memory does not ask for more: by 2 a grain 5 voxels across still has a core of its own.
_LEVEL_SAMPLES = 2.5e5
MIN_BINNED = 16
_MAX_LEVEL_BINNING = 2


def level_binning(shape) -> int:
    """The binning of the copy of a scan of ``shape`` whose grey levels stand for the scan's:
    2 for a scan of more than ``_LEVEL_SAMPLES`` voxels (the fit takes every second voxel of
    it anyway) at least ``2 * MIN_BINNED`` across, else 1."""
    factor = math.ceil((math.prod(shape) / _LEVEL_SAMPLES) ** (1 / 3))
    return max(1, min(factor, _MAX_LEVEL_BINNING, min(shape) // MIN_BINNED))


def _clip_bounds(plausible) -> tuple:
    """The grey levels (float32) beyond which a voxel is an outlier, clipped to them:
    ``_OUTLIER_SPANS`` plausible ranges beyond the ``plausible`` one."""
    low, high = plausible
    margin = _OUTLIER_SPANS * (high - low)
    return np.float32(low - margin), np.float32(high + margin)


def _prepared(image, dark: bool, plausible, inside) -> np.ndarray:
    """:meth:`GreyLevels.prepare` with its parameters given."""
    if dark:
        image = np.negative(image)
    low, high = _clip_bounds(plausible)
    if image.min() < low or image.max() > high:
        image = np.clip(image, low, high)
    if inside is not None and not inside.all():
        image = np.where(inside, image, np.float32(plausible[0]))
    return image


# Scans with fewer voxels than twice this on a side are read whole by plausible_range.
_SAMPLE_EDGE = 24


def _median5_along(image: np.ndarray, axis: int) -> np.ndarray:
    """Median of each voxel and its two neighbours either side along ``axis`` (edges
    repeated), by the seven compare-exchanges of a median-of-5 network."""
    padded = np.pad(image, [(2, 2) if a == axis else (0, 0) for a in range(image.ndim)],
                    mode="edge")
    n = image.shape[axis]
    p = [padded[(slice(None),) * axis + (slice(k, k + n),)] for k in range(5)]

    def exchange(i, j):
        p[i], p[j] = np.minimum(p[i], p[j]), np.maximum(p[i], p[j])

    for i, j in ((0, 1), (3, 4), (0, 3), (1, 4), (1, 2), (2, 3), (1, 2)):
        exchange(i, j)
    return p[2]


def plausible_range(image: np.ndarray, inside: np.ndarray | None = None) -> tuple:
    """The range of the scan's grey levels once isolated outliers are set aside: the least
    and greatest value of its median over five voxels along each axis in turn (inside the
    field of view), which no single voxel, line or plane up to two voxels thick can set,
    while any grain or pore three voxels across does. A scan at least
    ``2 * _SAMPLE_EDGE`` voxels on every side is read at every second voxel (outliers up to
    four voxels thick stay below the median's reach, grains and pores six across within
    it), so that the range costs a few per cent of a segmentation; a 3^3 median filter
    costs twice a whole segmentation.

    Raises ValueError when that range is empty: the scan holds no contrast but its outliers.
    """
    if min(image.shape) >= 2 * _SAMPLE_EDGE:
        image = image[::2, ::2, ::2]
        inside = None if inside is None else inside[::2, ::2, ::2]
    median = np.asarray(image, dtype=np.float32)
    for axis in range(median.ndim):
        if median.shape[axis] > 1:
            median = _median5_along(median, axis)
    values = median if inside is None else median[inside]
    if values.size == 0:
        raise ValueError("the mask holds no voxel of the scan: nothing to segment")
    low, high = float(values.min()), float(values.max())
    if not high > low:
        raise ValueError(f"volume has no contrast apart from isolated outlier voxels (its "
                         f"grey levels, single voxels and thin lines set aside, are all "
                         f"{low:g}): nothing to segment")
    return low, high


def binned(volume, factor: int, reopen=None) -> np.ndarray:
    """Mean of ``factor``^3 cells of the volume (the remainder at the far faces dropped),
    float32, read ``factor`` slices at a time (from ``reopen(volume)``, when given)."""
    nz, ny, nx = (n // factor for n in volume.shape)
    out = np.empty((nz, ny, nx), dtype=np.float32)
    for k in range(nz):
        source = volume if reopen is None else reopen(volume)
        slab = np.asarray(source[k * factor:(k + 1) * factor, :ny * factor, :nx * factor],
                          dtype=np.float32)
        out[k] = slab.reshape(factor, ny, factor, nx, factor).mean(axis=(0, 2, 4))
    return out


def scan_levels(image: np.ndarray, method: str, background: str, factor: int,
                engine: str = DEFAULT_ENGINE, reopen=None, *, grains: str = "bright",
                region=None) -> GreyLevels:
    """The grey levels of a scan (an array or memory map), fitted on its copy binned by
    ``factor`` (:func:`binned`; the scan itself when 1): the levels are smooth fields, and
    binning averages the noise down and makes the cores' distance maps cheap.

    ``grains`` says which phase is the grains (:data:`GRAINS`); ``region`` is the scan's
    field of view (a :class:`bridges.imaging._field_of_view.Region`, None: every voxel),
    binned with the copy. The copy is prepared as
    :meth:`GreyLevels.prepare` prepares a block, its plausible range measured on it first.
    """
    copy = binned(image, factor, reopen) if factor > 1 else np.ascontiguousarray(
        image, dtype=np.float32)
    if not np.all(np.isfinite(copy)):
        raise ValueError("volume contains NaN or infinite values")
    inside = None if region is None else region.binned(factor)
    if inside is not None and not inside.any():
        raise ValueError(f"the mask holds no voxel of the scan binned by {factor} to set its "
                         f"grey levels")
    dark = grains == "dark"
    plausible = plausible_range(np.negative(copy) if dark else copy, inside)
    copy = _prepared(copy, dark, plausible, inside)
    return grey_levels(denoise(copy, method, engine), copy, BACKGROUND.index(background),
                       scan_shape=image.shape, binning=factor, engine=engine,
                       plausible=plausible, dark=dark, inside=inside)


def _trimmed_fit(design: np.ndarray, values: np.ndarray, trim: bool) -> np.ndarray:
    """Least-squares coefficients of ``values`` on ``design``; with ``trim`` (the scan had
    outliers to clip), refitted without the values farther from the first fit than
    ``_TRIM_SPREADS`` robust spreads (1.4826 median absolute residuals): outliers the
    clipping left (a stripe through a core) set no level. A scan without outliers is fitted
    by plain least squares, as before outliers were handled: on a scan with cupping and
    drift the residuals' tails pass 8 spreads, and trimming them would move its levels."""
    coefficients = np.linalg.lstsq(design, values, rcond=None)[0]
    if not trim:
        return coefficients
    residual = values - design @ coefficients
    spread = 1.4826 * np.median(np.abs(residual))
    kept = np.abs(residual) <= _TRIM_SPREADS * spread
    if spread > 0 and not kept.all() and kept.sum() >= design.shape[1]:
        coefficients = np.linalg.lstsq(design[kept], values[kept], rcond=None)[0]
    return coefficients


def grey_levels(smooth: np.ndarray, raw: np.ndarray, degree: int, *, scan_shape=None,
                binning: int = 1, engine: str = DEFAULT_ENGINE, plausible=(-np.inf, np.inf),
                dark: bool = False, inside: np.ndarray | None = None) -> GreyLevels:
    """Smooth void and grain grey-level fields (z, y, x), by least squares on phase cores.

    Grain and void are classified (Otsu on the first pass, then the normalised image at 1/2).
    Only their cores enter the fit: grain voxels at least half the typical grain radius from
    the void, void voxels at least two voxels from the grains (one where the pores are
    thinner), so that edge voxels and interstices closed by the blur do not bias the levels.
    A polynomial of ``degree`` in (z, y, x) is fitted to the raw grey levels of each core on
    a strided subsample; degree 0 is one global level per phase.

    ``smooth`` and ``raw`` are the scan, or a copy of the scan of ``scan_shape`` binned by
    ``binning`` voxels along each axis (see :func:`binned_axes`); the levels are in the
    scan's coordinates either way. ``engine`` runs the cores' distance maps. ``plausible``
    and ``dark`` are stored in the result (see :class:`GreyLevels`); voxels of ``raw`` at
    or beyond its clipping bounds (outliers) set neither Otsu's threshold nor a level.
    Voxels outside ``inside`` (the field of view, None: all) are neither grain nor void:
    they belong to no core, and the cores' depths are measured as if they continued either
    phase.
    """
    from skimage import filters

    scan_shape = smooth.shape if scan_shape is None else tuple(scan_shape)
    stride = max(1, math.ceil((smooth.size / _LEVEL_SAMPLES) ** (1 / 3)))
    here = binned_axes(scan_shape, smooth.shape, binning)
    design = _design([axis[::stride, ::stride, ::stride] for axis in here], degree)
    seen = np.ones(smooth.shape, dtype=bool) if inside is None else inside
    low, high = _clip_bounds(plausible)
    evidence = seen & (raw > low) & (raw < high)
    clipped = bool((seen & ~evidence).any())
    grain = smooth > filters.threshold_otsu(smooth if evidence.all() else smooth[evidence])
    levels = None
    for _ in range(2):
        grain &= seen
        if not grain.any() or grain.sum() == seen.sum():
            raise ValueError("volume has no contrast between grain and void")
        unseen = None if inside is None else ~inside
        depth_in = distance_to_void(grain if unseen is None else grain | unseen, engine)
        depth_out = distance_to_void(~grain, engine)
        void_seen = ~grain & seen
        cores = (evidence & void_seen
                 & (depth_out >= min(2.0, max(1.0, 0.5 * depth_out[void_seen].max()))),
                 evidence & grain
                 & (depth_in >= max(1.5, 0.5 * np.percentile(depth_in[grain], 99))))
        coefficients = []
        for core in cores:
            pick = core[::stride, ::stride, ::stride].ravel()
            if pick.sum() < 4 * design.shape[1]:
                raise ValueError(f"volume has too few grain or void voxels to set grey levels "
                                 f"({int(pick.sum())} in a phase's core, at least "
                                 f"{4 * design.shape[1]} needed for background levels of "
                                 f"degree {degree})")
            values = raw[::stride, ::stride, ::stride].ravel()[pick]
            coefficients.append(_trimmed_fit(design[pick], values, clipped))
        unclipped = _evaluate(coefficients[1], here, degree) - _evaluate(coefficients[0], here,
                                                                         degree)
        typical = float(np.median(unclipped[cores[1]]))
        del unclipped
        if not typical > 0:
            raise ValueError(f"grains are not {'darker' if dark else 'brighter'} than the "
                             f"void; give grains='{'bright' if dark else 'dark'}' if they are "
                             f"{'brighter' if dark else 'darker'}")
        levels = GreyLevels(*coefficients, degree=degree, typical=typical, shape=scan_shape,
                            plausible=plausible, dark=dark)
        void, contrast = levels.fields_at(here)
        grain = (smooth - void) / contrast > 0.5
    return levels


def normalise(image: np.ndarray, method: str, background: str, *,
              levels: GreyLevels | None = None, corner=(0, 0, 0), engine=DEFAULT_ENGINE,
              grains: str = "bright", inside: np.ndarray | None = None):
    """The grey-level stage: prepared image, void and contrast fields, normalised image and
    binary grains.

    ``method`` names the filter of :func:`denoise` (binarisation only), ``background`` the
    degree of the level fields, fitted here (:func:`scan_levels`, on a copy binned by
    :func:`level_binning`, with ``grains``) unless ``levels`` gives them (a block of a scan
    whose first voxel is ``corner``); ``engine`` as in :func:`denoise`; ``inside`` the
    field of view of ``image`` (None: all of it). Returns ``(prepared, void, contrast,
    normalised, binary)``: the image as the stages read it (:meth:`GreyLevels.prepare`),
    the void level and grain - void contrast fields, the prepared image scaled to void 0
    and grain 1 (0 outside the field of view), and the filtered image's grain phase
    (normalised above 1/2, inside the field of view; a block may hold none).
    """
    if levels is None:
        levels = scan_levels(image, method, background, level_binning(image.shape), engine,
                             grains=grains, region=None if inside is None else MaskArray(inside))
        corner = (0, 0, 0)
    image = levels.prepare(image, inside)
    smooth = denoise(image, method, engine)
    void, contrast = levels.fields(corner, image.shape)
    normalised = (image - void) / contrast
    binary = (smooth - void) / contrast > 0.5
    if inside is not None:
        normalised[~inside] = 0.0
        binary &= inside
    return image, void, contrast, normalised, binary
