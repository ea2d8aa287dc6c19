"""The per-grain edge fit's numba kernels: its shell of voxels, its neighbours' blurred balls
and its normal equations.

Their NumPy references are the functions of the same names in
:mod:`bridges._reference.imaging`.

Private module. Inputs are plain C-contiguous float64 arrays, validated by the caller:
``points`` (M, 3) voxel positions (x, y, z), ``values`` (M,) grey levels, ``others`` (M,)
the neighbours' summed blurred occupancy, ``local`` (M, 3) positions relative to the grain
in units of its starting radius, ``weights`` (M,) the points' weights in the loss,
``params`` (13,) = centre (3), radius, edge width, contrast a, offset b, offset trend g (3),
contrast trend q (3), and the robust scale.

The model is u = b + g.s + a (1 + q.s) (f + others), f the blurred ball of
``_occupancy.ball_profile`` with the tabulated normal distribution and density
(``_occupancy.tabulated_normal``, within 2e-10 of erf and exp); the loss is the weighted Cauchy loss
sum w log(1 + (residual / scale)^2). It returns that loss and the reweighted Gauss-Newton
normal matrix J^T W J and gradient J^T W r, W = w / (1 + (r / scale)^2).

:func:`fit_sphere` minimises that loss for one grain by reweighted Gauss-Newton with
Levenberg damping, in one call.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from bridges.imaging import _occupancy

N_PARAMS = 13
# Beyond this many edge widths from its surface a blurred ball is 0 or 1 (_occupancy).
_TAIL_SIGMAS = 6
# The tabulated standard normal (distribution, density) of _occupancy.
_NODES, _CDF, _PDF = _occupancy.NORMAL_NODES, _occupancy.NORMAL_CDF, _occupancy.NORMAL_PDF
_SPAN, _STEP, _PER_STEP = _occupancy.NORMAL_SPAN, _occupancy.NORMAL_STEP, \
    1.0 / _occupancy.NORMAL_STEP
# Points per chunk of the normal equations' sums.
_CHUNK = 64
# Parameters in the order of the normal equations.
CENTRE, RADIUS, SIGMA, CONTRAST = slice(0, 3), 3, 4, 5

# --- one grain's fit: reweighted Gauss-Newton with Levenberg damping
# Gauss-Newton iterations at most.
MAX_ITERATIONS = 12
# Levenberg damping of the normal matrix's diagonal: starting value, the factor by which a
# rejected step raises it and an accepted one lowers it, its floor (plain Gauss-Newton near
# the minimum) and the ceiling at which no step lowers the cost and the fit stops.
DAMPING_START = 1e-3
DAMPING_FACTOR = 10.0
DAMPING_FLOOR = 1e-6
DAMPING_CEILING = 1e6
# A trial step is refused, not evaluated, if it leaves the plausible region: a radius within
# (0, 3) times the reach (the starting radius, or the prior's); an edge width above 0.05
# voxel (the voxel's own averaging alone gives 0.29, so a narrower edge is a diverging step,
# and the profile's derivatives grow as 1 / width) and below the reach; a centre within two
# reaches of its start.
MAX_RADIUS_RATIO = 3.0
MIN_SIGMA = 0.05
MAX_TRIAL_SHIFT = 2.0


@numba.njit(cache=True, fastmath=False, inline="always")
def _normal(t):
    """The standard normal distribution and density at ``t``: the cubic Hermite
    interpolation of ``_occupancy``'s tables (its ``tabulated_normal``)."""
    if t <= -_SPAN:
        return 0.0, 0.0
    if t >= _SPAN:
        return 1.0, 0.0
    x = (t + _SPAN) * _PER_STEP
    k = int(x)
    s = x - k
    s2 = s * s
    s3 = s2 * s
    h00, h10, h01, h11 = 2.0 * s3 - 3.0 * s2 + 1.0, s3 - 2.0 * s2 + s, 3.0 * s2 - 2.0 * s3, \
        s3 - s2
    p0, p1 = _PDF[k], _PDF[k + 1]
    cdf = h00 * _CDF[k] + h10 * _STEP * p0 + h01 * _CDF[k + 1] + h11 * _STEP * p1
    pdf = (h00 * p0 - h10 * _STEP * _NODES[k] * p0 + h01 * p1
           - h11 * _STEP * _NODES[k + 1] * p1)
    return cdf, pdf


@numba.njit(cache=True, fastmath=False)
def _chunk_rows(points, values, others, local, weights, params, scale, start, stop, rows,
                weighted, residuals):
    """The Jacobian rows (columns of ``rows``), the same weighted, and the weighted residuals
    of points ``start:stop``; returns their loss."""
    cost = 0.0
    cx, cy, cz, radius, sigma, a, b = params[0], params[1], params[2], params[3], params[4], \
        params[5], params[6]
    # Divisions are the slowest arithmetic here: by the width and the scale once, by the
    # distance once a point.
    per_sigma = 1.0 / sigma
    per_scale = 1.0 / scale
    for m in range(start, stop):
        k = m - start
        dx, dy, dz = points[m, 0] - cx, points[m, 1] - cy, points[m, 2] - cz
        r = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-9)
        per_r = 1.0 / r
        t = (radius - r) * per_sigma
        u = (radius + r) * per_sigma
        cdf_t, phi_t = _normal(t)
        cdf_u, phi_u = _normal(u)
        f = cdf_t + cdf_u - 1.0 + sigma * per_r * (phi_u - phi_t)
        d_rho = ((phi_u - phi_t) * per_sigma - sigma * per_r * per_r * (phi_u - phi_t)
                 - (u * phi_u + t * phi_t) * per_r)
        d_radius = (phi_t + phi_u) * per_sigma + (t * phi_t - u * phi_u) * per_r
        d_sigma = (-(t * phi_t + u * phi_u) * per_sigma
                   + ((1.0 + u * u) * phi_u - (1.0 + t * t) * phi_t) * per_r)
        sx, sy, sz = local[m, 0], local[m, 1], local[m, 2]
        trend = 1.0 + sx * params[10] + sy * params[11] + sz * params[12]
        gain = a * trend
        total = f + others[m]
        radial = -gain * d_rho * per_r
        rows[0, k], rows[1, k], rows[2, k] = radial * dx, radial * dy, radial * dz
        rows[3, k] = gain * d_radius
        rows[4, k] = gain * d_sigma
        rows[5, k] = trend * total
        rows[6, k] = 1.0
        rows[7, k], rows[8, k], rows[9, k] = sx, sy, sz
        rows[10, k], rows[11, k], rows[12, k] = a * total * sx, a * total * sy, a * total * sz
        residual = (b + sx * params[7] + sy * params[8] + sz * params[9] + gain * total
                    - values[m])
        ratio = residual * per_scale
        ratio2 = ratio * ratio
        weight = weights[m] / (1.0 + ratio2)
        cost += weights[m] * math.log1p(ratio2)
        residuals[k] = weight * residual
        for p in range(N_PARAMS):
            weighted[p, k] = weight * rows[p, k]
    return cost


@numba.njit(cache=True, fastmath=True)
def _accumulate(rows, weighted, residuals, n, normal, gradient):
    """Add a chunk's J^T W J (upper triangle) and J^T W r: sums over contiguous points, which
    the compiler vectorises (hence fastmath: the order of the additions within a chunk)."""
    for p in range(N_PARAMS):
        total = 0.0
        for k in range(n):
            total += rows[p, k] * residuals[k]
        gradient[p] += total
        for q in range(p, N_PARAMS):
            total = 0.0
            for k in range(n):
                total += weighted[p, k] * rows[q, k]
            normal[p, q] += total


@numba.njit(cache=True, fastmath=False)
def normal_equations(points, values, others, local, weights, params, scale):
    """Loss, J^T W J (13, 13) and J^T W r (13,) at ``params``, one pass over the points in
    chunks of ``_CHUNK``."""
    normal = np.zeros((N_PARAMS, N_PARAMS))
    gradient = np.zeros(N_PARAMS)
    rows = np.empty((N_PARAMS, _CHUNK))
    weighted = np.empty((N_PARAMS, _CHUNK))
    residuals = np.empty(_CHUNK)
    cost = 0.0
    for start in range(0, points.shape[0], _CHUNK):
        stop = min(points.shape[0], start + _CHUNK)
        cost += _chunk_rows(points, values, others, local, weights, params, scale, start, stop,
                            rows, weighted, residuals)
        _accumulate(rows, weighted, residuals, stop - start, normal, gradient)
    for p in range(N_PARAMS):
        for q in range(p):
            normal[p, q] = normal[q, p]
    return cost, normal, gradient


@numba.njit(cache=True, fastmath=False)
def neighbour_occupancy(points, centres, radii, sigmas):
    """Summed blurred balls (``_occupancy.blurred_ball``) of the spheres ``centres`` (K, 3),
    ``radii``, ``sigmas`` (K,) at ``points`` (M, 3), added in the spheres' order."""
    out = np.zeros(points.shape[0])
    for n in range(centres.shape[0]):
        radius, sigma = radii[n], sigmas[n]
        # Squared distances bound the profile's tail and plateau, so that most points need
        # no square root.
        outer = (radius + _TAIL_SIGMAS * sigma) ** 2
        inner = (radius - _TAIL_SIGMAS * sigma) ** 2 if radius > _TAIL_SIGMAS * sigma else -1.0
        for m in range(points.shape[0]):
            dx = points[m, 0] - centres[n, 0]
            dy = points[m, 1] - centres[n, 1]
            dz = points[m, 2] - centres[n, 2]
            rho2 = dx * dx + dy * dy + dz * dz
            if rho2 >= outer:
                continue
            if rho2 <= inner:
                out[m] += 1.0
                continue
            rho = max(math.sqrt(rho2), 1e-9)
            cdf_t, phi_t = _normal((radius - rho) / sigma)
            cdf_u, phi_u = _normal((radius + rho) / sigma)
            out[m] += cdf_t + cdf_u - 1.0 + sigma / rho * (phi_u - phi_t)
    return out


@numba.njit(cache=True, fastmath=False)
def add_blurred_ball(model, corner, dz, dy, dx, radius, sigma):
    """Add a sphere's blurred ball (``_occupancy.blurred_ball``, tabulated normal) to the box
    of ``model`` (float32) whose first voxel is ``corner`` (z, y, x); ``dz``, ``dy``, ``dx``
    are its voxels' offsets from the sphere's centre (``_occupancy.voxel_box``)."""
    outer = (radius + _TAIL_SIGMAS * sigma) ** 2
    inner = (radius - _TAIL_SIGMAS * sigma) ** 2 if radius > _TAIL_SIGMAS * sigma else -1.0
    for k in range(dz.shape[0]):
        for j in range(dy.shape[0]):
            for i in range(dx.shape[0]):
                rho2 = dz[k] ** 2 + dy[j] ** 2 + dx[i] ** 2
                if rho2 >= outer:
                    continue
                if rho2 <= inner:
                    value = 1.0
                else:
                    rho = max(math.sqrt(rho2), 1e-9)
                    cdf_t, phi_t = _normal((radius - rho) / sigma)
                    cdf_u, phi_u = _normal((radius + rho) / sigma)
                    value = cdf_t + cdf_u - 1.0 + sigma / rho * (phi_u - phi_t)
                model[corner[0] + k, corner[1] + j, corner[2] + i] += np.float32(value)


@numba.njit(cache=True, fastmath=False)
def shell_points(image, corner, dz, dy, dx, centre, radius, shell, stride, taper):
    """The voxels of a box of ``image`` within ``shell`` of the sphere's surface: all of them
    (``stride`` 1), or those of one colour of a checkerboard (2), the voxels whose offsets'
    integer parts sum to an even number.

    The box's first voxel is ``corner`` (z, y, x); ``dz``, ``dy``, ``dx`` are its voxels'
    offsets from ``centre`` (x, y, z) along each axis (``_occupancy.voxel_box``). Returns, in
    the box's C order, the voxels' positions (M, 3) (x, y, z), offset + centre, their grey
    levels (M,) as float64, their offsets in radii (M, 3) (x, y, z), and their weights (M,):
    ``stride`` times their depth inside the shell in units of ``taper``, at most 1.
    """
    size = dz.shape[0] * dy.shape[0] * dx.shape[0]
    points = np.empty((size, 3))
    values = np.empty(size)
    local = np.empty((size, 3))
    weights = np.empty(size)
    per_radius = 1.0 / radius
    n = 0
    for k in range(dz.shape[0]):
        for j in range(dy.shape[0]):
            for i in range(dx.shape[0]):
                if stride == 2 and (math.floor(dz[k]) + math.floor(dy[j])
                                    + math.floor(dx[i])) % 2:
                    continue
                rho = math.sqrt(dz[k] ** 2 + dy[j] ** 2 + dx[i] ** 2)
                depth = shell - abs(rho - radius)
                if depth > 0.0:
                    points[n, 0] = dx[i] + centre[0]
                    points[n, 1] = dy[j] + centre[1]
                    points[n, 2] = dz[k] + centre[2]
                    values[n] = image[corner[0] + k, corner[1] + j, corner[2] + i]
                    local[n, 0] = dx[i] * per_radius
                    local[n, 1] = dy[j] * per_radius
                    local[n, 2] = dz[k] * per_radius
                    weights[n] = stride * min(depth / taper, 1.0)
                    n += 1
    return points[:n], values[:n], local[:n], weights[:n]


@numba.njit(cache=True)
def _regularised(points, values, others, local, weights, params, scale, prior, stiffness):
    """:func:`normal_equations` with the radius prior's term (none when ``stiffness`` is 0):
    normal about ``prior`` with stiffness ``stiffness``, in the loss's units."""
    cost, normal, gradient = normal_equations(points, values, others, local, weights, params,
                                              scale)
    if stiffness > 0.0:
        cost += stiffness * (params[RADIUS] - prior) ** 2 / scale**2
        normal[RADIUS, RADIUS] += stiffness
        gradient[RADIUS] += stiffness * (params[RADIUS] - prior)
    return cost, normal, gradient


@numba.njit(cache=True)
def _plausible(trial, start, reach):
    """Whether a trial step stays in the plausible region (see MAX_RADIUS_RATIO)."""
    for value in trial:
        if not np.isfinite(value):
            return False
    shift = math.sqrt((trial[0] - start[0]) ** 2 + (trial[1] - start[1]) ** 2
                      + (trial[2] - start[2]) ** 2)
    return (0.0 < trial[RADIUS] < MAX_RADIUS_RATIO * reach
            and MIN_SIGMA < trial[SIGMA] < reach and shift < MAX_TRIAL_SHIFT * reach)


@numba.njit(cache=True)
def fit_sphere(points, values, others, local, weights, params, free, scale, prior, stiffness,
               reach, converged):
    """The parameters (13,) minimising the grain's loss from ``params``, and whether every
    solve succeeded (False: the damped system became singular; the parameters are then the
    last accepted ones, for the caller to discard).

    ``free`` (13,) bool: the parameters fitted, the others held; ``prior`` and ``stiffness``:
    the radius prior (:func:`_regularised`; stiffness 0 for none); ``reach``: the plausible
    region's scale; ``converged``: the centre step (voxels) below which a plausible step is
    the last, taken without evaluating the loss at its end.
    """
    index = np.flatnonzero(free)
    n = len(index)
    start = params[:3].copy()
    cost, normal, gradient = _regularised(points, values, others, local, weights, params,
                                          scale, prior, stiffness)
    damping = DAMPING_START
    system = np.empty((n, n))
    right = np.empty(n)
    for _ in range(MAX_ITERATIONS):
        for p in range(n):
            right[p] = -gradient[index[p]]
            for q in range(n):
                system[p, q] = normal[index[p], index[q]]
            system[p, p] += damping * normal[index[p], index[p]]
        try:
            step = np.linalg.solve(system, right)
        except Exception:  # a singular system (numba raises LinAlgError, uncaught by type)
            return params, False
        trial = params.copy()
        for p in range(n):
            trial[index[p]] += step[p]
        if not _plausible(trial, start, reach):
            damping *= DAMPING_FACTOR
            continue
        # A step that moves the centre less than ``converged`` ends the fit, taken without
        # evaluating the loss there (the centre is always free, and first).
        if max(abs(step[0]), abs(step[1]), abs(step[2])) < converged:
            return trial, True
        trial_cost, trial_normal, trial_gradient = _regularised(
            points, values, others, local, weights, trial, scale, prior, stiffness)
        if trial_cost < cost:
            params, cost, normal, gradient = trial, trial_cost, trial_normal, trial_gradient
            damping = max(damping / DAMPING_FACTOR, DAMPING_FLOOR)
        else:
            damping *= DAMPING_FACTOR
            if damping > DAMPING_CEILING:
                break
    return params, True
