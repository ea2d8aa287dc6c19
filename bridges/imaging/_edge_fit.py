"""Edge-fit stage of the segmentation: sub-voxel spheres from a robust fit of the grey levels.

:class:`EdgeFit` refines the first spheres of the watershed labels of a scan (or of one block
of it, whose faces then cut grains like the scan's own). Lengths in voxels; centres (x, y, z).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bridges.imaging import _occupancy
from bridges.imaging._fit_kernels import CENTRE as _CENTRE
from bridges.imaging._fit_kernels import CONTRAST as _CONTRAST
from bridges.imaging._fit_kernels import RADIUS as _RADIUS
from bridges.imaging._fit_kernels import SIGMA as _SIGMA

__all__ = ["EdgeFit", "cut_by_faces", "cut_by_mask"]

# --- the fitted region and the neighbours' tails
# The shell fitted around each sphere: 3 edge widths each side of the surface hold all but
# 0.3 % of the edge's grey-level change, and 1.5 voxels more keep some void and grain plateau
# in it to pin the offset and contrast even for a sharp edge.
_SHELL_SIGMAS = 3.0
_SHELL_MARGIN = 1.5
# Width (voxels) over which the weight of the shell's voxels falls to 0 at its two faces.
_SHELL_TAPER = 1.0
# Fewer shell voxels than this (a grain nearly outside the volume) leave 13 parameters
# poorly determined: the grain keeps its previous estimate.
_MIN_SHELL_VOXELS = 50
# A blurred ball differs from 0 by less than 1e-9 beyond 6 edge widths from its surface.
_TAIL_SIGMAS = 6
# Neighbours that matter to a grain's fit: their blurred ball (3 edge widths beyond their
# surface) meets its shell (3 edge widths and 1.5 voxels beyond its surface), so centres
# closer than twice the largest radius, 6 edge widths and the margin, rounded up to 2 voxels.
_REACH_MARGIN = 2

# --- one grain's fit (the kernels' fit_sphere: reweighted Gauss-Newton, Levenberg damping)
# The centre step (voxels) below which a step is a fit's last, taken without evaluating the
# loss at its end: in the passes that place the neighbours and set the edge width, whose
# grains are fitted again, a rough one; in the final passes a fine one. What the fine one
# buys (a 200^3 experiment scan, block-wise against whole, grains not cut by the faces):
# 1e-2 in every pass agrees to 2.6e-3 voxel, 1e-3 to 1.5e-3, 1e-4 to 1e-3, for 82 % and 91 %
# of 1e-4's time on the 120^3 bench scan; accuracy against the truth is the same.
_CONVERGED_STEP = 1e-4
_ROUGH_STEP = 1e-2
# The rough passes fit every second voxel of the shell (a checkerboard, weights doubled):
# they place the neighbours and set the edge width, and their grains are fitted again.
_ROUGH_STRIDE = 2
# A later pass refits a grain only if it or a neighbour has moved (centre or radius) by more
# than this (voxels) since its last fine fit: the others' fits would end where they are. The
# fine passes repeat until one refits no grain (at most a count of them): with 1e-3 and a
# fixed count of two, one pass more still moved grains by up to 2.4e-3 voxel (a 4.7 Mvox
# scan of 1700 grains), so that the spheres hung on the path of the fit (on the blocks, the
# rounding of their coordinates) by as much; with 1e-4, until settled, it moves them by
# less than 1e-4.
_SETTLED_MOVE = 1e-4
# Scale of the fit's robust loss, as a fraction of the grain/void contrast.
_ROBUST_SCALE = 0.3
# A converged fit is not trusted if the centre moved more than 3/4 of the radius off its
# watershed region's centroid, or its contrast fell below a fifth of the global one: it
# locked onto a neighbour or onto the void.
_MAX_SHIFT = 0.75
_MIN_CONTRAST_RATIO = 0.2

# --- the passes over all grains
# Passes at most of the edge-width estimate, and the relative change of the median edge width
# at which it counts as settled.
_BLUR_PASSES = 3
_BLUR_SETTLED = 0.05
# Spread of the prior on cut grains' radii, as a fraction of the median radius; the prior needs
# at least this many whole fitted grains for a median.
_CUT_RADIUS_SPREAD = 0.1
_MIN_PRIOR_GRAINS = 3
# Unexplained grey level above this (half the contrast) is a grain that no fitted sphere
# explains, kept if its region holds this fraction of a grain's volume.
_RESIDUAL_LEVEL = 0.5
_MIN_RESIDUAL_FRACTION = 0.05
# An added grain is kept if its fitted radius is at least this fraction of the typical one
# (a cap's radius, fitted with the prior or not, is its whole sphere's).
_MIN_ADDED_RADIUS = 0.5


def cut_by_faces(centres: np.ndarray, radii: np.ndarray, shape) -> np.ndarray:
    """Spheres (voxel units) reaching past the outer faces of the volume's voxels."""
    upper = np.array(shape[::-1], dtype=float) - 0.5
    return np.any((centres - radii[:, None] < -0.5) | (centres + radii[:, None] > upper), axis=1)


def cut_by_mask(centres: np.ndarray, radii: np.ndarray, depth: np.ndarray | None) -> np.ndarray:
    """Spheres (voxel units) reaching out of a field of view, to the voxel: those whose
    centre's voxel lies less than the radius and half a voxel from the nearest voxel outside
    it (``depth``, that distance for every voxel of the volume, 0 outside; None: no field of
    view, no sphere). A centre outside the volume is taken at the nearest voxel of it."""
    if depth is None or len(radii) == 0:
        return np.zeros(len(radii), dtype=bool)
    voxel = np.clip(np.floor(centres[:, ::-1] + 0.5).astype(int), 0, np.array(depth.shape) - 1)
    return depth[voxel[:, 0], voxel[:, 1], voxel[:, 2]] < radii + 0.5


class EdgeFit:
    """Least-squares fit of u = b + g.s + a (1 + q.s) (f_i + sum_j f_j) around each grain.

    f is the blurred ball (centre, radius, edge width), s the position relative to the grain
    in units of its radius; the local offset b and contrast a with their linear trends g, q
    absorb what the global grey-level fields leave of drift and cupping.

    Grains are swept in turn (Gauss-Seidel): each fit holds its neighbours' current spheres
    fixed, so that their blurred tails near contacts are part of the model, not a bias.

    Parameters
    ----------
    image, void, contrast : ndarray, shape (nz, ny, nx)
        Unfiltered grey levels, and the void level and grain - void contrast fields.
    labels : ndarray of int32, shape (nz, ny, nx)
        Watershed labels; grains added by :meth:`add_missed` are labelled in place.
    label_ids, centres, radii : ndarray
        The grains' labels and first spheres (voxels, centres (x, y, z)).
    sigma : float
        Starting edge width (voxels).
    cut_radius : {'prior', 'fit'}
        Whether cut grains' radii have a prior about the median radius.
    kernels : module
        :mod:`bridges.imaging._fit_kernels`, compiled or not (the engine): ``shell_points``,
        ``neighbour_occupancy``, ``fit_sphere`` and ``add_blurred_ball``.
    depth : ndarray of float32, shape (nz, ny, nx), or None
        With a field of view, each voxel's distance to the nearest voxel outside it (0
        outside): voxels outside are left out of every fit, and grains reaching out of it
        are cut (:func:`cut_by_mask`) as grains reaching past a face are.
    """

    def __init__(self, image, void, contrast, labels, label_ids, centres, radii, sigma,
                 cut_radius, kernels, depth=None):
        self.image, self.labels = image, labels
        self.depth = depth
        self.cut_radius = cut_radius
        self.fit_sphere = kernels.fit_sphere
        self.add_blurred_ball = kernels.add_blurred_ball
        self.neighbour_occupancy = kernels.neighbour_occupancy
        self.shell_points = kernels.shell_points
        self.void, self.contrast = void, contrast
        self.shape = image.shape
        self.first = (label_ids.copy(), centres.copy(), radii.copy())
        self._start(sigma)

    def _start(self, sigma: float) -> None:
        """Every grain back at its first sphere, unfitted, with edge width ``sigma``."""
        self.label_ids, self.centres, self.radii = (a.copy() for a in self.first)
        self.sigma = np.full(len(self.radii), sigma)
        self.fitted = np.zeros(len(self.radii), dtype=bool)
        # When each grain was last fitted, and last moved, in fits done so far.
        self.clock = 0
        self.fitted_at = np.full(len(self.radii), -1)
        self.moved_at = np.zeros(len(self.radii), dtype=int)

    def sweep(self, fix_sigma: bool, rough: bool = False, skip_settled: bool = False) -> int:
        """One pass of the fit over every grain, each against its neighbours' current spheres;
        ``rough``: to a centre step of _ROUGH_STEP on every _ROUGH_STRIDE-th shell voxel, else
        to _CONVERGED_STEP on all; ``skip_settled``: not the grains neither they nor their
        neighbours have moved since their last fine fit. Returns how many grains it fitted."""
        # A cap seen through a face pins its radius poorly: optionally pull it towards the
        # median radius of the whole grains.
        self.cut = self._cut()
        inner = self.fitted & ~self.cut
        self.prior = float(np.median(self.radii[inner])) \
            if self.cut_radius == "prior" and inner.sum() >= _MIN_PRIOR_GRAINS else None
        tree = cKDTree(self.centres)
        reach = 2 * self.radii.max() + _TAIL_SIGMAS * self.sigma.max() + _REACH_MARGIN
        fits = 0
        for i in range(len(self.radii)):
            neighbours = np.array([j for j in tree.query_ball_point(self.centres[i], reach)
                                   if j != i], dtype=int)
            if skip_settled and self.fitted_at[i] > max(
                    self.moved_at[i], self.moved_at[neighbours].max(initial=0)):
                continue
            before = np.append(self.centres[i], self.radii[i])
            self.fitted[i] = self._fit_one(i, neighbours, fix_sigma, rough)
            self.clock += 1
            fits += 1
            # A rough fit settles nothing: its loss (half the shell, a coarse step) is not the
            # fine one's, whose optimum may lie farther than _SETTLED_MOVE from it.
            self.fitted_at[i] = -1 if rough else self.clock
            if np.abs(np.append(self.centres[i], self.radii[i]) - before).max() > _SETTLED_MOVE:
                self.moved_at[i] = self.clock
        return fits

    def estimate_blur(self) -> float:
        """The scan's edge width: fitted per grain once the neighbours are roughly in place,
        then fixed at its median (one point-spread function for the whole scan). The fit
        region's width follows the edge width, so this repeats until the median settles."""
        self.sweep(fix_sigma=True, rough=True)
        for _ in range(_BLUR_PASSES):
            before = float(np.median(self.sigma))
            self.sweep(fix_sigma=False, rough=True)
            good = self.fitted & ~self._cut()
            if good.any():
                self.sigma[:] = np.median(self.sigma[good])
            if abs(self.sigma[0] - before) < _BLUR_SETTLED * before:
                break
        return float(self.sigma[0])

    def run(self, normalised: np.ndarray, estimate_blur: bool, sweeps: int) -> float:
        """The whole refinement; returns the edge width used."""
        if estimate_blur:
            sigma = self.estimate_blur()
            # Then every grain is fitted from its first sphere with that edge width, as when
            # the edge width is given (a block of a scan, with the scan's): the spheres depend
            # on the edge width, not on the passes that found it.
            self._start(sigma)
        # Two rough passes place the grains among their neighbours' blurred tails (the second
        # still moves them by ~0.05 voxel, the next by ~0.004): the fine ones then converge.
        for _ in range(2):
            self.sweep(fix_sigma=True, rough=True)
        found = len(self.radii)
        typical = float(np.median(self.radii[self.fitted])) if self.fitted.any() else None
        if typical is not None and self.add_missed(normalised, typical):
            self.sweep(fix_sigma=True, skip_settled=True)  # the added grains and theirs
            # Added grains whose fit failed, or ended far smaller than a grain (a speck of
            # residual on a neighbour's surface), were not grains; a grain whose fit failed
            # inside a fitted one (a cap cut by a face, its label's centroid within the
            # sphere an added grain fitted to the same cap) is that grain twice.
            added = np.arange(len(self.radii)) >= found
            speck = added & (self.radii < _MIN_ADDED_RADIUS * typical)
            self._keep((self.fitted & ~speck) | (~added & ~self._inside_fitted()))
        # The fine passes, until one refits no grain: the spheres are where the fit ends, not
        # where a count of passes left them.
        for _ in range(sweeps - 1):
            if not self.sweep(fix_sigma=True, skip_settled=True):
                break
        # Two grains cannot hold each other's centre: the smaller of such a pair is a fragment
        # of the larger one (a part of its region that the watershed split off).
        self._keep(~self._inside_fitted(smaller_only=True))
        return float(self.sigma[0])

    def _cut(self) -> np.ndarray:
        """Grains cut by the volume's faces or reaching out of its field of view."""
        return (cut_by_faces(self.centres, self.radii, self.shape)
                | cut_by_mask(self.centres, self.radii, self.depth))

    def _keep(self, keep: np.ndarray) -> None:
        """Keep only the grains ``keep``; the others' labels become 0, and every grain counts
        as moved (its neighbours may be gone)."""
        if keep.all():
            return
        self.moved_at[:] = self.clock
        kept = np.zeros(int(self.labels.max()) + 1, dtype=bool)
        kept[self.label_ids[keep]] = True
        self.labels[~kept[self.labels]] = 0
        for name in ("centres", "radii", "sigma", "fitted", "label_ids", "fitted_at",
                     "moved_at"):
            setattr(self, name, getattr(self, name)[keep])

    def _inside_fitted(self, smaller_only: bool = False) -> np.ndarray:
        """Grains whose centre lies inside another grain's fitted sphere (``smaller_only``: a
        larger sphere)."""
        tree = cKDTree(self.centres)
        inside = np.zeros(len(self.radii), dtype=bool)
        for i in np.flatnonzero(self.fitted):
            for j in tree.query_ball_point(self.centres[i], self.radii[i]):
                inside[j] |= j != i and (not smaller_only or self.radii[j] < self.radii[i])
        return inside

    def model_image(self) -> np.ndarray:
        """The fitted spheres' blurred occupancy, summed (void 0, grain 1)."""
        model = np.zeros(self.shape, dtype=np.float32)
        for centre, radius, sigma in zip(self.centres, self.radii, self.sigma, strict=True):
            box = _occupancy.voxel_box(centre, radius + _TAIL_SIGMAS * sigma, self.shape)
            if box is None:
                continue
            slices, (dz, dy, dx) = box
            corner = np.array([axis.start for axis in slices])
            self.add_blurred_ball(model, corner, dz, dy, dx, radius, sigma)
        return model

    def add_missed(self, normalised: np.ndarray, radius: float) -> int:
        """Add grains where the image is bright but no fitted sphere explains it.

        Typically caps of grains cut by a face, whose distance-map maximum merged into a
        neighbour's basin. Each connected region of residual above 1/2 (after an opening by a
        unit ball) larger than a twentieth of a grain becomes a grain at its centroid, with the
        typical radius, and a label of its own. Returns how many were added.
        """
        from scipy import ndimage
        from skimage import morphology

        residual = normalised - self.model_image()  # normalised is 0 outside the field of view
        candidates = ndimage.binary_opening(residual > _RESIDUAL_LEVEL,
                                            structure=morphology.ball(1))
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
        self.fitted_at = np.concatenate([self.fitted_at, np.full(len(index), -1)])
        self.moved_at = np.concatenate([self.moved_at, np.full(len(index), self.clock)])
        return len(index)

    def _fit_one(self, i, neighbours, fix_sigma, rough) -> bool:
        """Fit grain ``i`` against its neighbours' spheres (``rough``: see :meth:`sweep`);
        False leaves it unchanged."""
        centre, radius, sigma = self.centres[i], self.radii[i], self.sigma[i]
        shell = _SHELL_SIGMAS * sigma + _SHELL_MARGIN
        box = _occupancy.voxel_box(centre, radius + shell, self.shape)
        if box is None:
            return False
        # Every voxel of the shell around the sphere: the sum model holds in the void and in
        # the neighbours alike, and a selection by watershed label would depend on the noise.
        slices, (dz, dy, dx) = box
        corner = np.array([axis.start for axis in slices])
        # Local coordinates (offsets in radii) for the linear trends of offset and contrast.
        # The shell's outermost voxel of each side enters the loss gradually (its weight), so
        # that the loss does not jump when the sphere it is cut about moves a voxel in or out
        # of it: the fit then ends where it ends whichever sphere it started from.
        stride = _ROUGH_STRIDE if rough else 1
        points, values, local, weights = self.shell_points(
            self.image, corner, dz, dy, dx, centre, radius, shell, stride, _SHELL_TAPER)
        if self.depth is not None:  # voxels outside the field of view are no evidence
            voxel = np.rint(points[:, ::-1]).astype(np.intp)
            seen = self.depth[voxel[:, 0], voxel[:, 1], voxel[:, 2]] > 0
            points, values, local, weights = (a[seen] for a in (points, values, local, weights))
        if len(values) * stride < _MIN_SHELL_VOXELS:
            return False
        others = self.neighbour_occupancy(points, np.ascontiguousarray(self.centres[neighbours]),
                                          self.radii[neighbours], self.sigma[neighbours])

        # Start from the global grey-level fields at the grain's centre.
        at = tuple(np.clip(np.round(centre[::-1]).astype(int), 0, np.array(self.shape) - 1))
        level, gain0 = float(self.void[at]), float(self.contrast[at])
        params = np.array([*centre, radius, sigma, gain0, level, *np.zeros(6)])
        free = np.ones(len(params), dtype=bool)
        free[_SIGMA] = not fix_sigma
        # Robust (Cauchy) loss, scale a fraction of the contrast: noise stays in its quadratic
        # part, while grey levels the model cannot explain (a grain the watershed missed, a
        # ring) are down-weighted instead of pulling the sphere. Solved by reweighted
        # Gauss-Newton with Levenberg damping.
        scale = _ROBUST_SCALE * abs(gain0)

        # Prior on the radius of a cut grain: normal about the median radius with a spread of
        # _CUT_RADIUS_SPREAD of it, in the loss's units (the kernel's equations omit the
        # loss's common factor 2 / scale^2).
        prior = self.prior if self.prior is not None and self.cut[i] else 0.0
        stiffness = (scale / (_CUT_RADIUS_SPREAD * prior)) ** 2 if prior else 0.0
        # How far a step may go, in radii: of the grain, or for a cap cut by a face (whose
        # first sphere, from its label, is smaller than the grain) of the prior's, so that
        # whether its fit is trusted does not hang on the sphere it started from.
        reach = max(radius, prior)
        params, solved = self.fit_sphere(points, values, others, local, weights, params, free,
                                         scale, prior, stiffness, reach,
                                         _ROUGH_STEP if rough else _CONVERGED_STEP)
        if not solved:
            return False
        # A fit that wandered off its watershed region is not trusted.
        if (np.linalg.norm(params[_CENTRE] - centre) > _MAX_SHIFT * reach
                or params[_CONTRAST] <= _MIN_CONTRAST_RATIO * gain0):
            return False
        self.centres[i], self.radii[i], self.sigma[i] = \
            params[_CENTRE], params[_RADIUS], params[_SIGMA]
        return True
