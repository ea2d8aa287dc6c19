"""Partial-volume fraction of voxels cut by one sphere, and the blurred-ball edge profile.

Private module, vectorised NumPy: inputs are validated by the public callers. Lengths are in
voxels; voxel (k, j, i) is the unit cube centred on (i, j, k).
"""

from __future__ import annotations

import math

import numpy as np

from bridges._geometry import sphere_box_volume

# A voxel whose centre lies farther than this from the surface is wholly inside or outside.
HALF_DIAGONAL = math.sqrt(3.0) / 2.0
_SQRT2 = math.sqrt(2.0)
_SQRT2PI = math.sqrt(2.0 * math.pi)

# The standard normal distribution and density tabulated for the edge fit's kernels, which
# interpolate them (cubic Hermite, each with its derivative) at a fifth of the cost of erf and
# exp: nodes every 1/64 over [-9, 9] (beyond, 0 or 1 and 0 to 1e-18); both within 2e-10 of
# the functions (tests), far below any grey level's noise.
NORMAL_STEP = 1.0 / 64
NORMAL_SPAN = 9.0
NORMAL_NODES = np.linspace(-NORMAL_SPAN, NORMAL_SPAN, round(2 * NORMAL_SPAN / NORMAL_STEP) + 1)
NORMAL_CDF = np.array([0.5 * math.erfc(-t / _SQRT2) for t in NORMAL_NODES])
NORMAL_PDF = np.exp(-0.5 * NORMAL_NODES**2) / _SQRT2PI


def voxel_box(centre: np.ndarray, radius: float, shape: tuple[int, int, int]):
    """Slices (z, y, x) of the voxels that can meet the sphere, and the voxel grid inside them.

    ``centre`` is (x, y, z) in voxel coordinates. Returns None when the sphere misses the volume.
    """
    lo = np.maximum(np.floor(centre - radius - HALF_DIAGONAL).astype(int), 0)
    hi = np.minimum(np.ceil(centre + radius + HALF_DIAGONAL).astype(int) + 1,
                    np.array(shape[::-1]))
    if np.any(hi <= lo):
        return None
    slices = tuple(slice(int(lo[a]), int(hi[a])) for a in (2, 1, 0))
    grid = tuple(np.arange(lo[a], hi[a], dtype=np.float64) - centre[a] for a in (2, 1, 0))
    return slices, grid


def _distance(grid) -> np.ndarray:
    dz, dy, dx = grid
    return np.sqrt(dz[:, None, None] ** 2 + dy[None, :, None] ** 2 + dx[None, None, :] ** 2)


def analytic_fraction(grid, radius: float) -> np.ndarray:
    """clip(r' - d + 1/2, 0, 1): the slab cut by the tangent plane at the voxel's distance d.

    Summed over all space, clip(r - d + 1/2, 0, 1) gives 4 pi (r^3/3 + r/12), too much by a
    factor 1 + 1/(4 r^2); the radius r' solving r'^3 + r'/4 = r^3 restores the grain volume.
    """
    effective = radius
    for _ in range(3):  # Newton from r: converged to rounding for r >= 1/2
        effective -= (effective**3 + effective / 4 - radius**3) / (3 * effective**2 + 0.25)
    return np.clip(effective - _distance(grid) + 0.5, 0.0, 1.0)


def _boundary_offsets(grid, radius: float):
    """Distance array, and the (M, 3) offsets (x, y, z) of voxels the surface may cross."""
    distance = _distance(grid)
    boundary = np.abs(distance - radius) < HALF_DIAGONAL
    dz, dy, dx = grid
    k, j, i = np.nonzero(boundary)
    offsets = np.column_stack([dx[i], dy[j], dz[k]])
    return distance, boundary, offsets


def supersampled_fraction(grid, radius: float, samples: int) -> np.ndarray:
    """Fraction of samples^3 regularly spaced sub-voxel points inside the sphere."""
    distance, boundary, offsets = _boundary_offsets(grid, radius)
    fraction = (distance < radius).astype(np.float64)
    sub = (np.arange(samples) + 0.5) / samples - 0.5
    points = np.stack(np.meshgrid(sub, sub, sub, indexing="ij"), axis=-1).reshape(-1, 3)
    # Chunked so that the (M, samples^3) distance table stays small.
    inside = np.empty(len(offsets))
    chunk = max(1, 2**20 // len(points))
    for start in range(0, len(offsets), chunk):
        block = offsets[start:start + chunk, None, :] + points[None, :, :]
        inside[start:start + chunk] = np.mean(
            np.einsum("mpk,mpk->mp", block, block) < radius * radius, axis=1)
    fraction[boundary] = inside
    return fraction


def exact_fraction(grid, radius: float) -> np.ndarray:
    """Exact voxel-sphere intersection volume (bridges._geometry.sphere_box_volume)."""
    distance, boundary, offsets = _boundary_offsets(grid, radius)
    fraction = (distance < radius).astype(np.float64)
    # The voxel [v - 1/2, v + 1/2] against the sphere at c is the unit box at the origin
    # against the sphere at c - v.
    fraction[boundary] = sphere_box_volume(-offsets, np.full(len(offsets), float(radius)),
                                           np.full(3, -0.5), np.full(3, 0.5))
    return np.clip(fraction, 0.0, 1.0, out=fraction)  # quadrature rounding: 1 + 1e-15


def ball_profile(rho: np.ndarray, radius, sigma) -> np.ndarray:
    """Gaussian-blurred indicator of a ball, at distance rho from its centre.

    The probability that a 3-D normal of standard deviation sigma about a point at distance
    rho falls inside the ball of radius R: with t = (R - rho)/s and u = (R + rho)/s,
    Phi(t) + Phi(u) - 1 + (s/rho) (phi(u) - phi(t)), Phi and phi the standard normal
    distribution and density.
    """
    rho = np.maximum(rho, 1e-9)  # the centre itself: the limit is finite
    t = (radius - rho) / sigma
    u = (radius + rho) / sigma
    return _Phi(t) + _Phi(u) - 1.0 + sigma / rho * (_phi(u) - _phi(t))


def blurred_ball(rho: np.ndarray, radius, sigma, tabulated: bool = False) -> np.ndarray:
    """:func:`ball_profile` where it differs from 0 or 1 (within 6 sigma of the surface);
    ``tabulated`` as in :func:`ball_profile_derivatives`."""
    value = (rho <= radius - 6 * sigma).astype(np.float64)
    near = np.abs(rho - radius) < 6 * sigma
    if tabulated:
        value[near] = ball_profile_derivatives(rho[near], radius, sigma, tabulated=True)[0]
    else:
        value[near] = ball_profile(rho[near], radius, sigma)
    return value


def ball_profile_derivatives(rho: np.ndarray, radius, sigma, tabulated: bool = False):
    """Profile and its partial derivatives with respect to rho, R and sigma (``tabulated``:
    with the interpolated normal of :func:`tabulated_normal`, as the edge fit's kernels)."""
    rho = np.maximum(rho, 1e-9)
    t = (radius - rho) / sigma
    u = (radius + rho) / sigma
    if tabulated:
        (cdf_t, phi_t), (cdf_u, phi_u) = tabulated_normal(t), tabulated_normal(u)
    else:
        cdf_t, cdf_u, phi_t, phi_u = _Phi(t), _Phi(u), _phi(t), _phi(u)
    value = cdf_t + cdf_u - 1.0 + sigma / rho * (phi_u - phi_t)
    d_radius = (phi_t + phi_u) / sigma + (t * phi_t - u * phi_u) / rho
    d_rho = ((phi_u - phi_t) / sigma - sigma / rho**2 * (phi_u - phi_t)
             - (u * phi_u + t * phi_t) / rho)
    d_sigma = (-(t * phi_t + u * phi_u) / sigma
               + ((1.0 + u * u) * phi_u - (1.0 + t * t) * phi_t) / rho)
    return value, d_rho, d_radius, d_sigma


def tabulated_normal(t: np.ndarray):
    """The standard normal distribution and density at ``t`` by cubic Hermite interpolation
    of ``NORMAL_CDF`` and ``NORMAL_PDF`` (the density's derivative is -t times it)."""
    t = np.asarray(t, dtype=float)
    inside = np.abs(t) < NORMAL_SPAN
    x = (np.clip(t, -NORMAL_SPAN, NORMAL_SPAN) + NORMAL_SPAN) / NORMAL_STEP
    k = np.minimum(x.astype(int), len(NORMAL_NODES) - 2)
    s = x - k
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, 3 * s**2 - 2 * s**3, \
        s**3 - s**2
    p0, p1 = NORMAL_PDF[k], NORMAL_PDF[k + 1]
    cdf = (h00 * NORMAL_CDF[k] + h10 * NORMAL_STEP * p0 + h01 * NORMAL_CDF[k + 1]
           + h11 * NORMAL_STEP * p1)
    pdf = (h00 * p0 - h10 * NORMAL_STEP * NORMAL_NODES[k] * p0 + h01 * p1
           - h11 * NORMAL_STEP * NORMAL_NODES[k + 1] * p1)
    return np.where(inside, cdf, (t > 0).astype(float)), np.where(inside, pdf, 0.0)


def _phi(t):
    return np.exp(-0.5 * t * t) / _SQRT2PI


def _Phi(t):
    from scipy.special import erf

    return 0.5 * (1.0 + erf(t / _SQRT2))
