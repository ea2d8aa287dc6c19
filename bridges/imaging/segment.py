"""Marker-based watershed segmentation of a tomogram into spheres.

The pipeline follows the paper's description (Cao et al. 2013, after Fu et al. and
Tsukahara et al.): noise removal, binarisation, distance transform (``bwdist``), markers,
watershed with ridge lines. Then each grain gets a sub-voxel centre and radius from a
least-squares fit of a blurred-sphere edge model to its grey levels, which the watershed
labels alone cannot give, and a flag when the volume's faces cut it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree
from skimage import filters, morphology, segmentation
from skimage.feature import peak_local_max

from bridges._contacts import contact_network
from bridges.imaging import _fit_kernels, _occupancy
from bridges._packing import Packing

__all__ = ["Segmentation", "segment", "segment_grains"]

_DENOISE = ("median", "gaussian", "opening", "reconstruction", "none")
_BACKGROUND = ("none", "linear", "quadratic")
_MARKERS = ("h-maxima", "peaks")
_REFINE = ("fit", "centroid")
# Labels smaller than this fraction of the expected grain volume are noise, not grains.
_MIN_VOLUME_FRACTION = 0.1
# Unexplained bright regions smaller than this fraction of a grain are not added as grains.
_MIN_RESIDUAL_FRACTION = 0.05
# Gauss-Newton per grain: iterations, and the centre step (voxels) that counts as converged.
_MAX_ITERATIONS = 12
_CONVERGED_STEP = 1e-4
# Scale of the fit's robust loss, as a fraction of the grain/void contrast.
_ROBUST_SCALE = 0.3
# Passes at most of the edge-width estimate.
_BLUR_PASSES = 3
# Spread of the prior on cut grains' radii, as a fraction of the median radius.
_CUT_RADIUS_SPREAD = 0.1


@dataclass(frozen=True)
class Segmentation:
    """Grains found in a tomogram by :func:`segment_grains`.

    Attributes
    ----------
    packing : Packing
        Centres and radii of all grains found (in the caller's length units, ``box=None``,
        ``floor=None``), including those cut by the volume's faces.
    cut : ndarray of bool, shape (N,)
        The fitted sphere reaches beyond a face of the volume: its centre and radius come
        from the visible part only (less reliable), and it may have neighbours outside.
    fitted : ndarray of bool, shape (N,)
        The last pass of the edge fit converged (``refine='fit'``); where False the grain
        keeps its last accepted estimate (its grey-weighted centroid and volume radius if no
        pass converged).
    label_ids : ndarray of int, shape (N,)
        Watershed label of each grain in ``labels``.
    labels : ndarray of int32, shape (nz, ny, nx)
        Watershed labels; 0 is void and ridge lines.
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

    def contacts(self, tol: float, calibrate: bool = False) -> np.ndarray:
        """Contacts by the centre-distance rule of :func:`bridges.contacts` on the spheres.

        The rule is gap < tol (r_i + r_j). The edge fit removes the blur bias of the radii,
        so by default the rule is applied as it is. With ``calibrate=True`` the radii are
        first scaled by 1 + :meth:`contact_offset`, which puts the contact peak of the
        relative gaps at 0 whatever the radius bias.
        """
        packing = self.packing
        if calibrate:
            packing = Packing(packing.centres, packing.radii * (1.0 + self.contact_offset()))
        return contact_network(packing, tol=tol).pairs

    def label_adjacency(self) -> np.ndarray:
        """Grain pairs (i < j) whose watershed regions touch across a ridge line.

        This is contact by label adjacency, the common shortcut: every pair whose binarised
        images merge (gaps up to about the blur width) counts, so it over-counts contacts.
        """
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


def _norm(rows: np.ndarray) -> np.ndarray:
    """Euclidean norm of each row of an (M, 3) array."""
    return np.sqrt(np.einsum("ij,ij->i", rows, rows))


def _check_volume(volume) -> np.ndarray:
    array = np.asanyarray(volume)
    if array.dtype.kind not in "iuf":
        raise ValueError(f"volume must hold real numbers (integer or float), got dtype "
                         f"{array.dtype}")
    if array.ndim != 3:
        raise ValueError(f"volume must be 3-D (z, y, x), got {array.ndim}-D shape {array.shape}")
    if min(array.shape) < 3:
        raise ValueError(f"volume must be at least 3 voxels along each axis, got {array.shape}")
    array = np.ascontiguousarray(array, dtype=np.float32)
    if not np.all(np.isfinite(array)):
        raise ValueError("volume contains NaN or infinite values")
    if array.max() == array.min():
        raise ValueError("volume is constant: there is nothing to segment")
    return array


def _choice(value, allowed, name):
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def _denoise(volume: np.ndarray, method: str) -> np.ndarray:
    """The image binarisation sees (the edge fit uses the unfiltered grey levels)."""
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


def _levels(smooth: np.ndarray, raw: np.ndarray, degree: int):
    """Smooth void and grain grey-level fields (z, y, x), by least squares on phase cores.

    Grain and void are classified (Otsu on the first pass, then the normalised image at 1/2).
    Only their cores enter the fit: grain voxels at least half the typical grain radius from
    the void, void voxels at least two voxels from the grains (one where the pores are
    thinner), so that edge voxels and interstices closed by the blur do not bias the levels.
    A polynomial of ``degree`` in (z, y, x) is fitted to the raw grey levels of each core on
    a strided subsample; degree 0 is one global level per phase.
    """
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


def _estimate_radius(distance: np.ndarray) -> float:
    """Typical grain radius (voxels): the median height of the distance-map peaks."""
    top = float(distance.max())
    peaks = (distance == ndimage.maximum_filter(distance, size=5)) & (distance >= 0.5 * top)
    return float(np.median(distance[peaks]))


def _markers(distance, binary, method, radius, depth, min_distance):
    if method == "h-maxima":
        maxima = morphology.h_maxima(distance, depth)
        markers, _ = ndimage.label(maxima & binary, structure=np.ones((3, 3, 3)))
        return markers
    points = peak_local_max(distance, min_distance=max(1, round(min_distance)),
                            threshold_abs=0.3 * radius, labels=binary.astype(np.int32),
                            exclude_border=False)
    markers = np.zeros(distance.shape, dtype=np.int32)
    markers[tuple(points.T)] = np.arange(1, len(points) + 1)
    return markers


class _EdgeFit:
    """Least-squares fit of u = b + g.s + a (1 + q.s) (f_i + sum_j f_j) around each grain.

    f is the blurred ball (centre, radius, edge width), s the position relative to the grain
    in units of its radius; the local offset b and contrast a with their linear trends g, q
    absorb what the global grey-level fields leave of drift and cupping.

    Grains are swept in turn (Gauss-Seidel): each fit holds its neighbours' current spheres
    fixed, so that their blurred tails near contacts are part of the model, not a bias.
    Lengths in voxels; centres (x, y, z).
    """

    def __init__(self, image, void, contrast, labels, label_ids, centres, radii, sigma,
                 cut_radius, normal_equations=_fit_kernels.normal_equations):
        self.image, self.labels, self.label_ids = image, labels, label_ids
        self.cut_radius = cut_radius
        self.normal_equations = normal_equations
        self.void, self.contrast = void, contrast
        self.centres, self.radii = centres.copy(), radii.copy()
        self.sigma = np.full(len(radii), sigma)
        self.fitted = np.zeros(len(radii), dtype=bool)
        self.shape = image.shape

    def sweep(self, fix_sigma: bool) -> None:
        # A cap seen through a face pins its radius poorly: optionally pull it towards the
        # median radius of the whole grains.
        self.cut = _cut(self.centres, self.radii, self.shape)
        inner = self.fitted & ~self.cut
        self.prior = float(np.median(self.radii[inner])) \
            if self.cut_radius == "prior" and inner.sum() >= 3 else None
        tree = cKDTree(self.centres)
        reach = 2 * self.radii.max() + 6 * self.sigma.max() + 2
        for i in range(len(self.radii)):
            neighbours = [j for j in tree.query_ball_point(self.centres[i], reach) if j != i]
            self.fitted[i] = self._fit_one(i, np.array(neighbours, dtype=int), fix_sigma)

    def run(self, normalised: np.ndarray, estimate_blur: bool, sweeps: int) -> float:
        """The whole refinement; returns the edge width used."""
        if estimate_blur:
            # The edge width is fitted per grain once the neighbours are roughly in place,
            # then fixed at its median: one point-spread function for the whole scan. The fit
            # region's width follows the edge width, so this repeats until the median settles.
            self.sweep(fix_sigma=True)
            for _ in range(_BLUR_PASSES):
                before = float(np.median(self.sigma))
                self.sweep(fix_sigma=False)
                good = self.fitted & ~_cut(self.centres, self.radii, self.shape)
                if good.any():
                    self.sigma[:] = np.median(self.sigma[good])
                if abs(self.sigma[0] - before) < 0.05 * before:
                    break
        self.sweep(fix_sigma=True)
        found = len(self.radii)
        if self.fitted.any() and self.add_missed(normalised, np.median(self.radii[self.fitted])):
            self.sweep(fix_sigma=True)
            # Added grains whose fit failed were not grains.
            keep = self.fitted | (np.arange(len(self.radii)) < found)
            self.labels[~np.isin(self.labels, self.label_ids[keep])] = 0
            for name in ("centres", "radii", "sigma", "fitted", "label_ids"):
                setattr(self, name, getattr(self, name)[keep])
        for _ in range(sweeps - 1):
            self.sweep(fix_sigma=True)
        return float(self.sigma[0])

    def model_image(self) -> np.ndarray:
        """The fitted spheres' blurred occupancy, summed (void 0, grain 1)."""
        model = np.zeros(self.shape, dtype=np.float32)
        for centre, radius, sigma in zip(self.centres, self.radii, self.sigma, strict=True):
            box = _occupancy.voxel_box(centre, radius + 6 * sigma, self.shape)
            if box is None:
                continue
            slices, (dz, dy, dx) = box
            rho = np.sqrt(dz[:, None, None] ** 2 + dy[None, :, None] ** 2
                          + dx[None, None, :] ** 2)
            model[slices] += _occupancy.blurred_ball(rho, radius, sigma).astype(np.float32)
        return model

    def add_missed(self, normalised: np.ndarray, radius: float) -> int:
        """Add grains where the image is bright but no fitted sphere explains it.

        Typically caps of grains cut by a face, whose distance-map maximum merged into a
        neighbour's basin. Each connected region of residual above 1/2 (after an opening by a
        unit ball) larger than a twentieth of a grain becomes a grain at its centroid, with the
        typical radius, and a label of its own. Returns how many were added.
        """
        residual = normalised - self.model_image()
        candidates = ndimage.binary_opening(residual > 0.5, structure=morphology.ball(1))
        regions, count = ndimage.label(candidates)
        if count == 0:
            return 0
        index = np.arange(1, count + 1)
        sizes = ndimage.sum_labels(np.ones_like(regions), regions, index)
        index = index[sizes >= _MIN_RESIDUAL_FRACTION * 4 / 3 * np.pi * radius**3]
        if len(index) == 0:
            return 0
        zyx = np.array(ndimage.center_of_mass(candidates, regions, index)).reshape(-1, 3)
        new_ids = int(self.labels.max()) + np.arange(1, len(index) + 1)
        relabel = np.zeros(count + 1, dtype=np.int32)
        relabel[index] = new_ids
        claimed = relabel[regions]
        self.labels[claimed > 0] = claimed[claimed > 0]
        self.label_ids = np.concatenate([self.label_ids, new_ids])
        self.centres = np.vstack([self.centres, zyx[:, ::-1]])
        self.radii = np.concatenate([self.radii, np.full(len(index), radius)])
        self.sigma = np.concatenate([self.sigma, np.full(len(index), np.median(self.sigma))])
        self.fitted = np.concatenate([self.fitted, np.zeros(len(index), dtype=bool)])
        return len(index)

    def _fit_one(self, i, neighbours, fix_sigma) -> bool:
        centre, radius, sigma = self.centres[i], self.radii[i], self.sigma[i]
        shell = 3.0 * sigma + 1.5
        box = _occupancy.voxel_box(centre, radius + shell, self.shape)
        if box is None:
            return False
        # Every voxel of the shell around the sphere: the sum model holds in the void and in
        # the neighbours alike, and a selection by watershed label would depend on the noise.
        slices, (dz, dy, dx) = box
        rho = np.sqrt(dz[:, None, None] ** 2 + dy[None, :, None] ** 2 + dx[None, None, :] ** 2)
        keep = np.abs(rho - radius) < shell
        if keep.sum() < 50:
            return False
        k, j, l_ = np.nonzero(keep)
        points = np.column_stack([dx[l_], dy[j], dz[k]]) + centre
        values = self.image[slices][keep].astype(np.float64)
        others = np.zeros(len(points))
        for n in neighbours:
            others += _occupancy.blurred_ball(_norm(points - self.centres[n]), self.radii[n],
                                              self.sigma[n])

        # Local coordinates for the linear trends of offset and contrast.
        local = np.ascontiguousarray((points - centre) / radius)
        points = np.ascontiguousarray(points)

        # Start from the global grey-level fields at the grain's centre.
        at = tuple(np.clip(np.round(centre[::-1]).astype(int), 0, np.array(self.shape) - 1))
        level, gain0 = float(self.void[at]), float(self.contrast[at])
        params = np.array([*centre, radius, sigma, gain0, level, *np.zeros(6)])
        free = np.ones(len(params), dtype=bool)
        free[4] = not fix_sigma
        # Robust (Cauchy) loss, scale a fraction of the contrast: noise stays in its quadratic
        # part, while grey levels the model cannot explain (a grain the watershed missed, a
        # ring) are down-weighted instead of pulling the sphere. Solved by reweighted
        # Gauss-Newton with Levenberg damping.
        scale = _ROBUST_SCALE * abs(gain0)

        # Prior on the radius of a cut grain: normal about the median radius with a spread of
        # _CUT_RADIUS_SPREAD of it, in the loss's units (the kernel's equations omit the
        # loss's common factor 2 / scale^2).
        prior = self.prior if self.prior is not None and self.cut[i] else None
        stiffness = (scale / (_CUT_RADIUS_SPREAD * prior)) ** 2 if prior else 0.0

        def equations(p):
            cost, normal, gradient = self.normal_equations(points, values, others, local, p,
                                                           scale)
            if prior:
                cost += stiffness * (p[3] - prior) ** 2 / scale**2
                normal[3, 3] += stiffness
                gradient[3] += stiffness * (p[3] - prior)
            return cost, normal, gradient

        cost, normal, gradient = equations(params)
        damping = 1e-3
        for _ in range(_MAX_ITERATIONS):
            system = normal[np.ix_(free, free)]
            try:
                step = -np.linalg.solve(system + damping * np.diag(np.diag(system)),
                                        gradient[free])
            except np.linalg.LinAlgError:
                return False
            trial = params.copy()
            trial[free] += step
            if not (np.all(np.isfinite(trial)) and 0 < trial[3] < 3 * radius
                    and 0.05 < trial[4] < radius
                    and np.linalg.norm(trial[:3] - centre) < 2 * radius):
                damping *= 10
                continue
            trial_cost, trial_normal, trial_gradient = equations(trial)
            if trial_cost < cost:
                params, cost, normal, gradient = trial, trial_cost, trial_normal, trial_gradient
                damping = max(damping / 10, 1e-6)
                if np.max(np.abs(step[:3])) < _CONVERGED_STEP:
                    break
            else:
                damping *= 10
                if damping > 1e6:
                    break
        # A fit that wandered off its watershed region is not trusted.
        if np.linalg.norm(params[:3] - centre) > 0.75 * radius or params[5] <= 0.2 * gain0:
            return False
        self.centres[i], self.radii[i], self.sigma[i] = params[:3], params[3], params[4]
        return True


def segment_grains(volume, voxel_size: float = 1.0, radius: float | None = None, *,
                   origin=(0.0, 0.0, 0.0), denoise: str = "reconstruction",
                   background: str = "quadratic", markers: str = "h-maxima",
                   marker_depth: float | None = None, min_distance: float | None = None,
                   refine: str = "fit", blur: float | None = None,
                   sweeps: int = 2, cut_radius: str = "prior") -> Segmentation:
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

    Parameters
    ----------
    volume : array_like, shape (nz, ny, nx)
        Grey levels (integer or float), grains brighter than void. Voxel (k, j, i) is
        centred on ``origin + (i, j, k) * voxel_size``.
    voxel_size : float
        Edge of a voxel in the caller's length units.
    radius : float or None
        Expected grain radius, in length units. None: estimated from the distance map
        (median height of its peaks).
    origin : sequence of 3 float
        Position (x, y, z) of the centre of voxel (0, 0, 0).
    denoise : {'median', 'gaussian', 'opening', 'reconstruction', 'none'}
        Filter for the binarisation: 3^3 median; Gaussian of one voxel; grey opening then
        closing with a unit ball (the paper's "erosion and dilation"); or opening and closing
        by reconstruction (the paper's erosion/dilation plus "reconstruction", the MATLAB
        marker-controlled watershed recipe; slowest). The paper does not say which
        structuring element; the median is the default because it is fast and keeps edges.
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
        point-spread function and the voxel's own averaging together. None: two extra passes
        over the grains, the second fitting it per grain; its median is then used.
    sweeps : int
        Passes of the edge fit over all grains with the edge width fixed, after the one
        that precedes step (9) (and the one after it when grains were added).
    cut_radius : {'prior', 'fit'}
        Radius of grains cut by the faces: fitted with a normal prior about the median radius
        of the whole grains, of spread 10 % of it (the default; it steadies the caps' centres
        and so their neighbours'), or fitted like the others.

    Returns
    -------
    Segmentation
        ``.packing`` is the Packing of the grains; ``.cut`` flags grains cut by the faces.

    Raises
    ------
    ValueError
        Not a 3-D volume of real numbers; empty, constant or non-finite; bad options.

    See Also
    --------
    segment : the same, returning the Packing only.
    """
    image = _check_volume(volume)
    h = float(voxel_size)
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"voxel_size must be positive and finite, got {voxel_size!r}")
    origin = np.asarray(origin, dtype=float)
    if origin.shape != (3,) or not np.all(np.isfinite(origin)):
        raise ValueError(f"origin must be three finite numbers (x, y, z), got {origin!r}")
    _choice(denoise, _DENOISE, "denoise")
    _choice(background, _BACKGROUND, "background")
    _choice(markers, _MARKERS, "markers")
    _choice(refine, _REFINE, "refine")
    _choice(cut_radius, ("prior", "fit"), "cut_radius")
    if isinstance(sweeps, bool) or not isinstance(sweeps, int) or sweeps < 1:
        raise ValueError(f"sweeps must be a positive int, got {sweeps!r}")
    if radius is not None and not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be positive and finite, got {radius!r}")
    if blur is not None and not (math.isfinite(blur) and blur > 0):
        raise ValueError(f"blur must be positive and finite, got {blur!r}")

    smooth = _denoise(image, denoise)
    void, solid = _levels(smooth, image, _BACKGROUND.index(background))
    contrast = solid - void
    normalised = (image - void) / contrast
    binary = (smooth - void) / contrast > 0.5
    del smooth, solid
    if not binary.any():
        raise ValueError("no grain voxels after binarisation")
    distance = ndimage.distance_transform_edt(binary).astype(np.float32)
    r_voxels = _estimate_radius(distance) if radius is None else radius / h
    depth = max(1.0, 0.2 * r_voxels) if marker_depth is None else float(marker_depth)
    spacing = 0.6 * r_voxels if min_distance is None else float(min_distance)
    seeds = _markers(distance, binary, markers, r_voxels, depth, spacing)
    labels = segmentation.watershed(-distance, seeds, mask=binary, watershed_line=True)
    labels = labels.astype(np.int32)
    del distance, seeds

    ids = np.arange(1, int(labels.max()) + 1)
    sizes = ndimage.sum_labels(np.ones_like(labels), labels, ids)
    ids = ids[sizes >= _MIN_VOLUME_FRACTION * 4 / 3 * np.pi * r_voxels**3]
    weight = np.clip(normalised, 0.0, 1.0)
    zyx = np.array(ndimage.center_of_mass(weight, labels, ids)).reshape(-1, 3)
    centres = zyx[:, ::-1].copy()
    radii = np.cbrt(3 * ndimage.sum_labels(weight, labels, ids) / (4 * np.pi))
    fitted = np.zeros(len(ids), dtype=bool)
    sigma = 1.0 if blur is None else float(blur)
    if refine == "fit" and len(ids):
        fit = _EdgeFit(image, void, contrast, labels, ids, centres, radii, sigma, cut_radius)
        sigma = fit.run(normalised, estimate_blur=blur is None, sweeps=sweeps)
        centres, radii, fitted, ids = fit.centres, fit.radii, fit.fitted, fit.label_ids
    packing = Packing(origin + centres * h, radii * h)
    return Segmentation(packing=packing, cut=_cut(centres, radii, image.shape), fitted=fitted,
                        label_ids=ids, labels=labels, voxel_size=h, origin=origin,
                        blur=sigma, radius_estimate=r_voxels)


def _cut(centres: np.ndarray, radii: np.ndarray, shape) -> np.ndarray:
    """Spheres (voxel units) reaching past the outer faces of the volume's voxels."""
    upper = np.array(shape[::-1], dtype=float) - 0.5
    return np.any((centres - radii[:, None] < -0.5) | (centres + radii[:, None] > upper), axis=1)


def segment(volume, voxel_size: float = 1.0, radius: float | None = None, **options) -> Packing:
    """Grain centres and radii of a tomogram, as a Packing (see :func:`segment_grains`).

    Takes the same arguments as :func:`segment_grains` and returns its ``.packing``; use
    :func:`segment_grains` for the labels, the cut-by-face flags and label adjacency.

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
    return segment_grains(volume, voxel_size, radius, **options).packing
