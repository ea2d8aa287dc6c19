"""Marker-based watershed segmentation of a tomogram into spheres: the orchestrator.

The pipeline follows the paper's description (Cao et al. 2013, after Fu et al. and
Tsukahara et al.): noise removal, binarisation, distance transform (``bwdist``), markers,
watershed with ridge lines. Then each grain gets a sub-voxel centre and radius from a
least-squares fit of a blurred-sphere edge model to its grey levels, which the watershed
labels alone cannot give, and a flag when the volume's faces cut it.

The stages live in their own modules, each taking and returning plain arrays so that a
block-wise driver can run them block by block: :mod:`bridges.imaging._grey` (noise removal,
grey levels, normalisation), :mod:`bridges.imaging._markers` (distance map, markers,
watershed labels, first spheres) and :mod:`bridges.imaging._edge_fit` (the edge fit). This
module validates the input, runs the stages in turn and assembles the result.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np

from bridges import _validate as check
from bridges._contacts import contact_network
from bridges._engine import DEFAULT_ENGINE, check_engine
from bridges._geometry import far_from_zero
from bridges._packing import Packing
from bridges.imaging import _blocks
from bridges.imaging._edge_fit import cut_by_faces
from bridges.imaging._field_of_view import field_of_view
from bridges.imaging._grey import BACKGROUND, DENOISE, GRAINS
from bridges.imaging._markers import MARKERS
from bridges.imaging._pipeline import Options, run_stages

__all__ = ["Segmentation", "segment", "segment_grains"]

_REFINE = ("fit", "centroid")
_CUT_RADIUS = ("prior", "fit")
# Below this fraction of grains whose edge fit converged the phase segmented is not balls:
# all of them on the tests' scans, under half where the pore space is segmented as grains
# (Finney's packing at 10 voxels per diameter, contrast inverted).
_MIN_FITTED = 0.75
# Voxel edges (dz, dy, dx) within this relative difference are one cubic voxel's.
_CUBIC = 1e-6


@dataclass(frozen=True)
class Segmentation:
    """Grains found in a tomogram by :func:`segment_grains`.

    Attributes
    ----------
    packing : Packing
        Centres and radii of all grains found (in the caller's length units, ``box=None``,
        ``floor=None``), including those cut by the volume's faces.
    cut : ndarray of bool, shape (N,)
        The fitted sphere reaches beyond a face of the volume or out of the field of view
        (``mask``): its centre and radius come from the visible part only (less reliable),
        and it may have neighbours that were not seen.
    fitted : ndarray of bool, shape (N,)
        The last pass of the edge fit converged (``refine='fit'``); where False the grain
        keeps its last accepted estimate (its grey-weighted centroid and volume radius if no
        pass converged).
    label_ids : ndarray of int, shape (N,)
        Watershed label of each grain in ``labels``.
    labels : ndarray of int32, shape (nz, ny, nx)
        Watershed labels; 0 is void and ridge lines. Block-wise, grain i is labelled
        ``label_ids[i] = i + 1`` and labels too small to be grains are 0.
    voxel_size : float
    origin : ndarray, shape (3,)
        Position (x, y, z) of the centre of voxel (0, 0, 0).
    blur : float
        Edge width (standard deviation of the Gaussian edge, in voxels) used by the fit.
    radius_estimate : float
        Expected radius, in voxels, that set the marker and filter scales.
    """

    packing: Packing
    cut: np.ndarray
    fitted: np.ndarray
    label_ids: np.ndarray
    labels: np.ndarray
    voxel_size: float
    origin: np.ndarray
    blur: float
    radius_estimate: float

    @property
    def centres(self) -> np.ndarray:
        return self.packing.centres

    @property
    def radii(self) -> np.ndarray:
        return self.packing.radii

    def __len__(self) -> int:
        return len(self.packing)

    def contact_offset(self, window: float = 0.15) -> float:
        """Systematic offset of the relative gap (d - r_i - r_j) / (r_i + r_j) of touching
        grains: the densest value among pairs closer than ``window``.

        Touching grains should give 0; a bias of the radii (e.g. ``refine='centroid'``, whose
        label volumes miss the ridge lines and the partial voxels) shifts the whole contact
        peak, and this measures by how much, from the scan alone.
        """
        gaps = contact_network(self.packing, tol=window).gaps
        gaps = gaps[gaps > -window]
        if len(gaps) < 3:
            return 0.0
        counts, edges = np.histogram(gaps, bins=np.arange(-window, window + 1e-12, 0.0025))
        peak = 0.5 * (edges[np.argmax(counts)] + edges[np.argmax(counts) + 1])
        return float(np.median(gaps[np.abs(gaps - peak) < 0.005]))

    def contacts(self, *, tol: float, calibrate: bool = False) -> np.ndarray:
        """Contacts by the centre-distance rule of :func:`bridges.contacts` on the spheres.

        The rule is gap < tol (r_i + r_j). The edge fit removes the blur bias of the radii,
        so by default the rule is applied as it is. With ``calibrate=True`` the radii are
        first scaled by 1 + :meth:`contact_offset`, which puts the contact peak of the
        relative gaps at 0 whatever the radius bias.
        """
        packing = self.packing
        if calibrate:
            packing = Packing(packing.centres, packing.radii * (1.0 + self.contact_offset()),
                              max_overlap=None)
        return contact_network(packing, tol=tol).pairs

    def label_adjacency(self) -> np.ndarray:
        """Grain pairs (i < j) whose watershed regions touch across a ridge line.

        This is contact by label adjacency, the common shortcut: every pair whose binarised
        images merge (gaps up to about the blur width) counts, so it over-counts contacts.
        """
        from scipy import ndimage

        labels = self.labels
        big = np.iinfo(np.int32).max
        lowest = ndimage.minimum_filter(np.where(labels > 0, labels, big), size=3)
        highest = ndimage.maximum_filter(labels, size=3)
        touching = (lowest < highest) & (lowest < big)
        pairs = np.unique(np.column_stack([lowest[touching], highest[touching]]), axis=0)
        index = np.full(int(labels.max()) + 1, -1)
        index[self.label_ids] = np.arange(len(self.label_ids))
        pairs = index[pairs]
        pairs = pairs[np.all(pairs >= 0, axis=1)]
        pairs.sort(axis=1)
        return np.unique(pairs, axis=0).reshape(-1, 2)


def _check_array(volume):
    """The volume as an array (a memory map stays one), its type and shape checked."""
    array = volume if isinstance(volume, np.ndarray) else np.asanyarray(volume)
    if array.dtype.kind not in "iuf":
        raise ValueError(f"volume must hold real numbers (integer or float), got dtype "
                         f"{array.dtype}")
    if array.ndim != 3:
        raise ValueError(f"volume must be 3-D (z, y, x), got {array.ndim}-D shape {array.shape}")
    if min(array.shape) < 3:
        raise ValueError(f"volume must be at least 3 voxels along each axis, got {array.shape}")
    return array


def _check_volume(volume) -> np.ndarray:
    """The whole volume as float32, checked finite and not constant."""
    array = np.ascontiguousarray(_check_array(volume), dtype=np.float32)
    if not np.all(np.isfinite(array)):
        raise ValueError("volume contains NaN or infinite values")
    if array.max() == array.min():
        raise ValueError("volume is constant: there is nothing to segment")
    return array


# The lengths, in the caller's unit, whose squares stay normal float64 numbers.
_LENGTH_RANGE = (1e-150, 1e150)


def _voxel_edge(voxel_size) -> float:
    """The edge of a cubic voxel: ``voxel_size``, or the edge of three equal ones (dz, dy,
    dx); anisotropic voxels are refused."""
    try:
        edges = np.asarray(voxel_size, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"voxel_size must be a number or three (dz, dy, dx), got "
                         f"{voxel_size!r}") from None
    if edges.shape not in ((), (3,)):
        raise ValueError(f"voxel_size must be a number or three (dz, dy, dx), got "
                         f"{voxel_size!r}")
    if not (np.all(np.isfinite(edges)) and np.all(edges > 0)):
        raise ValueError(f"voxel_size must be positive and finite, got {voxel_size!r}")
    if edges.shape == (3,) and np.ptp(edges) > _CUBIC * edges.max():
        dz, dy, dx = (float(e) for e in edges)
        raise ValueError(f"voxel_size (dz, dy, dx) = ({dz:g}, {dy:g}, {dx:g}) is anisotropic: "
                         f"the segmentation needs cubic voxels (its distance map, markers and "
                         f"edge-fit spheres are round in voxels); resample the scan to cubic "
                         f"voxels first, e.g. scipy.ndimage.zoom(volume, ({dz / dx:g}, "
                         f"{dy / dx:g}, 1), order=1) with voxel_size={dx:g}")
    return float(edges.max())


def _check_common(volume, voxel_size, radius, origin, denoise, background, markers,
                  marker_depth, min_distance, whole=True, grains="bright"):
    """The checks :func:`segment_grains` and ``segmentation_stages`` share: the float volume
    (``whole``; else the array, read block by block later), the voxel size and the origin as
    numbers."""
    image = _check_volume(volume) if whole else _check_array(volume)
    h = _voxel_edge(voxel_size)
    origin = np.asarray(origin, dtype=float)
    if origin.shape != (3,) or not np.all(np.isfinite(origin)):
        raise ValueError(f"origin must be three finite numbers (x, y, z), got {origin!r}")
    check.choice(denoise, DENOISE, "denoise")
    check.choice(background, BACKGROUND, "background")
    check.choice(markers, MARKERS, "markers")
    check.choice(grains, GRAINS, "grains")
    # (a NaN marker depth once made the h-maxima never end)
    for name, value in (("radius", radius), ("marker_depth", marker_depth),
                        ("min_distance", min_distance)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    # squared lengths (contacts, fits) must neither overflow nor underflow; a far origin is
    # kept apart (Packing.origin), so only the scan's own extent enters them
    extent = h * max(image.shape)
    if not (_LENGTH_RANGE[0] < h and extent < _LENGTH_RANGE[1]):
        raise ValueError(f"voxel_size {h:g} makes the scan {extent:g} across: squared lengths "
                         f"that large or small overflow or vanish; give the voxel size in a "
                         f"unit near the grains' size")
    if radius is not None and radius / h > max(image.shape):
        raise ValueError(f"radius {radius:g} is {radius / h:g} voxels, more than the scan's "
                         f"{max(image.shape)} voxels across: no such grain can be in it")
    return image, h, origin


def segment_grains(volume, voxel_size: float = 1.0, radius: float | None = None, *,
                   origin=(0.0, 0.0, 0.0), mask=None, grains: str = "bright",
                   denoise: str = "reconstruction",
                   background: str = "quadratic", markers: str = "h-maxima",
                   marker_depth: float | None = None, min_distance: float | None = None,
                   refine: str = "fit", blur: float | None = None,
                   sweeps: int = 10, cut_radius: str = "prior",
                   engine: str = DEFAULT_ENGINE, memory_limit=None, executor=None,
                   progress: bool = True, _block_shape=None,
                   _keep_labels: bool = True) -> Segmentation:
    """Find spherical grains in a tomogram: marker-based watershed, then sub-voxel spheres.

    Steps: (1) noise removal for binarisation (``denoise``); (2) grain and void grey levels as
    smooth fields (``background``), which takes out slow drift and cupping, and the image
    normalised to void 0, grain 1; (3) binarisation at 1/2; (4) Euclidean distance transform;
    (5) markers from its maxima, with depth or spacing scaled to the expected radius;
    (6) watershed of the negated distance map inside the grain phase, with ridge lines;
    (7) per label, the grey-weighted centroid and the radius of a ball of the label's
    integrated grey level; (8) with ``refine='fit'``, a robust least-squares fit of a
    blurred-ball edge model (centre, radius, edge width, local contrast and offset with their
    linear trends) to the unfiltered grey levels of each grain and the void around it,
    neighbours' edges included, swept over all grains in turn; (9) grains the watershed
    missed (mostly caps cut by a face, merged into a neighbour's basin) are added where the
    image is bright but no fitted sphere explains it, and the fit is swept again.

    Before step (1) the scan is oriented (``grains``) and its outliers are clipped: the
    grey levels beyond three times the range its 3^3 median spans, beyond that range
    (zingers, stripes, unnormalised edges: voxels, lines and planes a voxel thick), so that
    no single voxel sets the levels; a scan with no contrast but its outliers is refused.

    Parameters
    ----------
    volume : array_like, shape (nz, ny, nx)
        Grey levels (integer or float). Voxel (k, j, i) is centred on
        ``origin + (i, j, k) * voxel_size``.
    voxel_size : float or sequence of 3 float
        Edge of a voxel in the caller's length units. Voxels must be cubic: three edges
        (dz, dy, dx) are taken when they are equal (to 1e-6), and anisotropic voxels are
        refused with a ValueError (resample the scan to cubic voxels first).
    radius : float or None
        Expected grain radius, in length units. None: estimated from the distance map
        (median height of its peaks) of the window that sets the edge width (see ``blur``).
    origin : sequence of 3 float
        Position (x, y, z) of the centre of voxel (0, 0, 0). One so far from zero that
        float64 there would lose the grains' sub-voxel positions (steps above 1e-9 of the
        scan's extent) becomes the packing's ``origin``, and its centres are relative to it.
    mask : None, ndarray of bool or 'cylinder'
        The field of view: the voxels that are evidence of grain or void (None: all). A
        boolean array of the volume's shape, True inside; or 'cylinder', the
        reconstruction's cylindrical field of view about the z axis, found from the scan
        (its columns along z vary across grains and void inside, and are constant or noise
        outside; the disc they make, shrunk by a voxel). Voxels outside are never grain or
        void: no grey level, edge fit or grain comes from them, and a grain reaching out of
        the field of view is cut (``.cut``), as a grain reaching past a face is. With an
        array and ``memory_limit`` too small for the whole volume, the array is read block by
        block like the volume.
    grains : {'bright', 'dark'}
        Whether the grains are brighter than the void (the default) or darker (some scanners
        and phase-contrast setups). A phase segmented as grains whose regions the edge fit
        mostly cannot fit as balls (the pore space, segmented with the wrong ``grains``)
        gives a UserWarning that names the other choice (``refine='fit'`` only).
    denoise : {'median', 'gaussian', 'opening', 'reconstruction', 'none'}
        Filter for the binarisation: 3^3 median; Gaussian of one voxel; grey opening then
        closing with a unit ball (the paper's "erosion and dilation"); or opening and closing
        by reconstruction (the paper's erosion/dilation plus "reconstruction", the MATLAB
        marker-controlled watershed recipe; the default, and the slowest). The paper does
        not say which structuring element; the median is the fast choice that keeps edges.
    background : {'quadratic', 'linear', 'none'}
        Degree of the polynomial fields fitted to the void and grain grey levels ('none':
        one global level each, as a global threshold assumes).
    markers : {'h-maxima', 'peaks'}
        'h-maxima': regional maxima of the distance map deeper than ``marker_depth`` (default
        0.2 * radius, at least one voxel); 'peaks': ``skimage.feature.peak_local_max`` with
        ``min_distance`` (default 0.6 * radius voxels).
    marker_depth, min_distance : float or None
        In voxels; see ``markers``.
    refine : {'fit', 'centroid'}
        Sub-voxel centres and radii from the edge fit, or stop at step (7).
    blur : float or None
        Edge width (Gaussian standard deviation, voxels) of the fit's edge model: the
        point-spread function and the voxel's own averaging together. None: estimated first,
        by rough passes (on every second voxel of each grain's shell) over the grains of a
        window of about 150 grains about the scan's centre (the whole scan when it is
        smaller, or no more than 64 voxels across) that fit it per grain, its median then
        used, whole-volume and block-wise alike; the grains are then fitted from their first
        spheres with it, as when it is given.
    sweeps : int
        Passes, at most, of the edge fit over all grains with the edge width fixed, after a
        first rough one (every second voxel of each shell, to a centre step of 1e-2 voxel):
        the one that precedes step (9), rough too, then up to ``sweeps - 1`` fine ones (every
        voxel, to 1e-4), with one more after step (9) when grains were added. In a fine pass
        a grain is fitted again only if it or a neighbour has moved by more than 1e-4 voxel
        since its last fine fit, and the passes end with the first that fits none: the
        spheres are where the fit ends (to about 1e-4 voxel), not where a count of passes
        left them, so that a scan's grains are the same whichever part of it is segmented
        (block-wise, see Notes). The default lets the fine passes settle (five or six on a
        13 voxels-per-diameter scan of 1700 grains).
    cut_radius : {'prior', 'fit'}
        Radius of grains cut by the faces: fitted with a normal prior about the median radius
        of the whole grains, of spread 10 % of it (the default; it steadies the caps' centres
        and so their neighbours'), or fitted like the others.
    engine : {'numba', 'python'}
        Implementation of the edge fit (:mod:`bridges.imaging._fit_kernels`), the distance
        map, reconstructions and watershed (:mod:`bridges.imaging._morphology_kernels`): the
        compiled kernels (the default) or the same kernels run uncompiled, as plain Python
        (:mod:`bridges._engine`): much slower, for debugging them. Both give the same
        spheres to rounding.
    memory_limit : int, str or None
        Memory the segmentation may use, in bytes or as text ("8GB", "512MiB", "8G"; K, M, G,
        T are powers of 1000, KiB, MiB, GiB, TiB of 1024). None: half the machine's memory.
        A volume whose segmentation needs more (about
        ``bridges.imaging._blocks.BYTES_PER_VOXEL`` bytes a voxel, and about 400 MiB for each
        process's interpreter and libraries) is segmented block-wise, see Notes; a limit too
        small for one grain and its fit window raises ValueError.
    executor : concurrent.futures.Executor or None
        Where the blocks run, e.g. a ``ProcessPoolExecutor`` or a dask client's
        ``get_executor()``; None: a process pool over every core when there is more than one
        block. The result does not depend on it. The limit is shared by the pool's
        ``max_workers`` blocks at a time (other executors count as one: a dask worker has
        memory of its own).
    progress : bool
        Show a progress bar over the blocks (block-wise only).

    Returns
    -------
    Segmentation
        ``.packing`` is the Packing of the grains; ``.cut`` flags grains cut by the faces.

    Raises
    ------
    ValueError
        Not a 3-D volume of real numbers; empty, constant (but for outliers) or non-finite;
        anisotropic voxels; a voxel size that makes the scan's squared lengths overflow or
        vanish (a scan beyond 1e150 or a voxel below 1e-150 in the caller's unit), a radius
        wider than the scan; a mask of another shape, an empty one, or no cylinder found; bad
        options.
    TypeError
        ``engine`` is not a string, ``executor`` not an Executor, ``mask`` neither an array
        nor a string.

    Warns
    -----
    UserWarning
        The grains found look like the pore space (see ``grains``).

    See Also
    --------
    segment : the same, returning the Packing only.

    Notes
    -----
    Block-wise, the volume (an array, or a memory map from :func:`read_volume`) is cut into
    blocks whose cores tile it, each with an overlap of a grain, its neighbours and its fit
    window on every side (:func:`bridges.imaging._blocks.overlap`); no step holds the whole
    volume. Each block is segmented on its own and each grain kept by the block whose core
    holds its centre: grains on block faces, edges and corners are found once, in the order
    of the blocks. What is estimated from the scan is estimated once for the whole scan,
    before the blocks, and the whole-volume segmentation takes the same numbers
    (:func:`bridges.imaging._blocks.scan_constants`): the grey levels (fitted to the scan's
    copy binned by 2 when it has more than 2.5e5 voxels, read slab by slab), and the expected
    radius and the edge width (from the stages run on the central window that ``blur``
    describes). So is what every grain's fit depends on: the edge fit's passes repeat until
    they settle (``sweeps``), so that its spheres do not hang on the path it took. The memory
    limit then changes no grain away from the scan's faces by more than 1e-3 voxel (tests:
    11 Mvox, 6500 grains; the largest differences, a few 1e-4, at the blocks' seams) unless
    it cannot hold the binned copy or the window, whose levels are then fitted on a copy
    binned more coarsely, or whose window is smaller.

    Examples
    --------
    Two touching grains of radius 1, rendered at ten voxels per diameter with a blur of one
    voxel, are found at their centres to a fraction of a voxel:

    >>> import bridges as br
    >>> from bridges.imaging import Blur, Scene
    >>> truth = br.Packing([[1.0, 1.0, 1.0], [3.0, 1.0, 1.0]], 1.0)
    >>> scene = Scene(voxel_size=0.2, effects=[Blur(1.0)])
    >>> origin, _ = scene.grid(truth.centres, truth.radii)
    >>> result = segment_grains(br.render(truth, scene), voxel_size=0.2, origin=origin)
    >>> print(np.round(result.centres, 2))
    [[1. 1. 1.]
     [3. 1. 1.]]
    >>> print(np.round(result.radii, 2), bool(result.cut.any()), bool(result.fitted.all()))
    [1. 1.] False True
    """
    array, h, origin = _check_common(volume, voxel_size, radius, origin, denoise, background,
                                     markers, marker_depth, min_distance, whole=False,
                                     grains=grains)
    check.choice(refine, _REFINE, "refine")
    check.choice(cut_radius, _CUT_RADIUS, "cut_radius")
    if isinstance(sweeps, bool) or not isinstance(sweeps, int) or sweeps < 1:
        raise ValueError(f"sweeps must be a positive int, got {sweeps!r}")
    if blur is not None and not (math.isfinite(blur) and blur > 0):
        raise ValueError(f"blur must be positive and finite, got {blur!r}")
    options = Options(denoise=denoise, background=background, markers=markers,
                      marker_depth=marker_depth, min_distance=min_distance, refine=refine,
                      blur=blur, sweeps=sweeps, cut_radius=cut_radius,
                      engine=check_engine(engine), grains=grains)
    r_voxels = None if radius is None else radius / h
    limit = _blocks.memory_bytes(memory_limit)
    region = field_of_view(mask, array, _blocks._reopened)
    if _block_shape is None and _blocks.fits_whole(array.shape, limit):
        image = _check_volume(array)
        # The constants the blocks would take (on a scan that is its own central window,
        # estimated by the stages on it, the same numbers).
        constants = _blocks.scan_constants(image, options, r_voxels, limit, region, whole=True)
        stages = run_stages(image, replace(options, blur=constants.blur), constants.radius,
                            constants.levels, inside=None if region is None else region.inside())
    else:
        stages = _blocks.segment_blocks(array, options, r_voxels, limit, executor, progress,
                                        _block_shape, _keep_labels, region)
    if refine == "fit" and len(stages.fitted) and stages.fitted.mean() < _MIN_FITTED:
        other = GRAINS[1 - GRAINS.index(grains)]
        warnings.warn(f"the {grains} phase segmented as grains may be the pore space: only "
                      f"{stages.fitted.mean():.0%} of its {len(stages.fitted)} regions fit as "
                      f"balls (all of them, nearly, in a scan of grains); if the grains are "
                      f"{other}er than the void, give grains='{other}'", UserWarning,
                      stacklevel=2)
    centres, radii = stages.centres, stages.radii
    # a scan gives what it gives: spheres of an over-split grain may overlap deeply, and
    # bridges.overlaps() reports them rather than the constructor refusing the result
    # a far origin is kept apart, so that float64 keeps the grains' sub-voxel positions
    extent = h * max(array.shape)
    far = far_from_zero(float(np.abs(origin).max()) + extent, extent)
    packing = Packing(centres * h + (0.0 if far else origin), radii * h, max_overlap=None,
                      origin=origin if far else None)
    return Segmentation(packing=packing,
                        cut=cut_by_faces(centres, radii, array.shape) | stages.masked,
                        fitted=stages.fitted,
                        label_ids=stages.label_ids, labels=stages.labels, voxel_size=h,
                        origin=origin, blur=stages.blur, radius_estimate=stages.radius)


def segment(volume, voxel_size: float = 1.0, radius: float | None = None, *,
            engine: str = DEFAULT_ENGINE, **options) -> Packing:
    """Grain centres and radii of a tomogram, as a Packing (see :func:`segment_grains`).

    Takes the same arguments as :func:`segment_grains` and returns its ``.packing``; use
    :func:`segment_grains` for the labels, the cut-by-face flags and label adjacency.
    ``engine`` ({'numba', 'python'}) selects the edge fit's kernel or its plain-NumPy
    reference, as in :func:`segment_grains`.

    Examples
    --------
    >>> import bridges as br
    >>> from bridges.imaging import Scene, Blur
    >>> truth = br.Packing([[0.0, 0.0, 0.0], [2.0, 0.2, 0.0]], 1.0)
    >>> vol = br.render(truth, Scene(voxel_size=0.1, effects=[Blur(1.0)]))
    >>> found = br.segment(vol, voxel_size=0.1, origin=(-1.3, -1.3, -1.3))
    >>> len(found)
    2
    """
    # The Packing needs no labels: block-wise, the scan's label image is never assembled.
    return segment_grains(volume, voxel_size, radius, engine=engine, _keep_labels=False,
                          **options).packing
