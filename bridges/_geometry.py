"""Geometry shared by several stages: minimum image, sphere-box volumes, and when
positions are too far from zero for float64.

Private module: inputs are assumed validated by the public callers.
"""

from __future__ import annotations

import numpy as np

# Gauss-Legendre on [0, 1], per smooth piece of the slice-area integrand: 24 nodes give a
# relative volume error below 1e-10 on cut spheres (tests/test_geometry.py tiles space).
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(24)
_QUAD_POSITION = 0.5 * (_NODES + 1.0)
_QUAD_WEIGHT = 0.5 * _WEIGHTS


# Positions whose float64 step exceeds this fraction of the extent of what they describe
# (a packing, a scan) are kept relative to an origin (``Packing.origin``): nearer zero every
# contact tolerance in use is carried, and nothing changes.
RELATIVE_STEP = 1e-9


def far_from_zero(magnitude: float, extent: float) -> bool:
    """Whether float64 steps, at ``magnitude``, by more than :data:`RELATIVE_STEP` of
    ``extent``: positions so far from zero are kept relative to an origin."""
    with np.errstate(over="ignore"):  # the step at the largest floats is inf: far
        return bool(np.spacing(abs(magnitude)) > RELATIVE_STEP * extent)


def minimum_image(delta: np.ndarray, box: tuple[float, float] | None) -> np.ndarray:
    """Displacements (..., 3) mapped to their nearest periodic image in x and y, in place."""
    if box is not None:
        for axis, length in enumerate(box):
            delta[..., axis] -= length * np.round(delta[..., axis] / length)
    return delta


def _chord_primitive(x: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """I(x) = integral_0^x sqrt(rho^2 - t^2) dt for |x| <= rho."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(rho > 0, x / np.where(rho > 0, rho, 1.0), 0.0)
    ratio = np.clip(ratio, -1.0, 1.0)
    half_chord = np.sqrt(np.maximum(rho * rho - x * x, 0.0))
    return 0.5 * (x * half_chord + rho * rho * np.arcsin(ratio))


def _disc_quadrant_area(a: np.ndarray, b: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Area of the disc of radius rho at the origin intersected with {X <= a, Y <= b}.

    Exact: the chord length in y at abscissa x is 2 s(x) where s(x) <= b (whole chord),
    b + s(x) where -s(x) < b < s(x), and 0 where b <= -s(x); each piece integrates in closed
    form through the primitive I of s.
    """
    a = np.clip(a, -rho, rho)
    b_clipped = np.clip(b, -rho, rho)
    # |x| <= c is where the line Y = b cuts the chord.
    c = np.sqrt(np.maximum(rho * rho - b_clipped * b_clipped, 0.0))

    def integral_outer(lo, hi):  # chord fully below Y = b (b >= 0) or fully above (b < 0)
        hi = np.maximum(hi, lo)
        full = 2.0 * (_chord_primitive(hi, rho) - _chord_primitive(lo, rho))
        return np.where(b_clipped >= 0, full, 0.0)

    def integral_inner(lo, hi):  # chord cut by Y = b: length b + s(x)
        hi = np.maximum(hi, lo)
        return b_clipped * (hi - lo) + _chord_primitive(hi, rho) - _chord_primitive(lo, rho)

    area = (
        integral_outer(-rho, np.minimum(a, -c))
        + integral_inner(-c, np.clip(a, -c, c))
        + integral_outer(c, np.maximum(a, c))
    )
    return np.maximum(area, 0.0)


def disc_rectangle_area(
    cx: np.ndarray, cy: np.ndarray, rho: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Exact area of discs (centre cx, cy; radius rho) inside the rectangle [lo, hi] (x, y)."""
    x0, y0 = lo[0] - cx, lo[1] - cy
    x1, y1 = hi[0] - cx, hi[1] - cy
    area = (
        _disc_quadrant_area(x1, y1, rho)
        - _disc_quadrant_area(x0, y1, rho)
        - _disc_quadrant_area(x1, y0, rho)
        + _disc_quadrant_area(x0, y0, rho)
    )
    return np.clip(area, 0.0, np.pi * rho * rho)


def sphere_box_volume(
    centres: np.ndarray, radii: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Volume of each sphere inside the axis-aligned box [lo, hi] (infinite bounds allowed).

    Spheres wholly inside or outside are exact. Cut spheres are integrated over z of the exact
    disc-rectangle slice area, with the z range split at every height where the slice circle
    meets a rectangle edge or corner: the integrand is smooth between those heights, so
    Gauss-Legendre on each piece converges fast (relative error below ~1e-10).
    """
    centres = np.asarray(centres, dtype=float)
    radii = np.asarray(radii, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    volume = np.zeros(len(radii))
    if len(radii) == 0:
        return volume
    below = centres - radii[:, None] >= lo
    above = centres + radii[:, None] <= hi
    inside = np.all(below & above, axis=1)
    outside = np.any((centres + radii[:, None] <= lo) | (centres - radii[:, None] >= hi), axis=1)
    volume[inside] = 4.0 / 3.0 * np.pi * radii[inside] ** 3
    cut = ~inside & ~outside
    if not np.any(cut):
        return volume

    # Spheres cut only by the z bounds (every sphere of a periodic packing's region) are
    # spherical segments, in closed form: pi * [r^2 z - z^3 / 3] between the bounds.
    lateral = np.all(below[:, :2] & above[:, :2], axis=1)
    segment = cut & lateral
    if np.any(segment):
        r = radii[segment]
        z_lo = np.maximum(lo[2] - centres[segment, 2], -r)
        z_hi = np.minimum(hi[2] - centres[segment, 2], r)
        volume[segment] = np.pi * ((r * r * z_hi - z_hi**3 / 3.0) - (r * r * z_lo - z_lo**3 / 3.0))
    cut &= ~lateral
    if not np.any(cut):
        return volume

    c, r = centres[cut], radii[cut]
    # Heights (relative to the centre) where the slice radius equals the distance to an edge
    # line or to a corner: finite distances only, and only those smaller than r.
    dx = np.stack([lo[0] - c[:, 0], hi[0] - c[:, 0]], axis=1)
    dy = np.stack([lo[1] - c[:, 1], hi[1] - c[:, 1]], axis=1)
    corner = np.sqrt(dx[:, :, None] ** 2 + dy[:, None, :] ** 2).reshape(len(r), 4)
    distances = np.concatenate([np.abs(dx), np.abs(dy), corner], axis=1)
    with np.errstate(invalid="ignore"):
        heights = np.sqrt(r[:, None] ** 2 - distances**2)
    heights = np.where(np.isfinite(heights), heights, 0.0)
    z_lo = np.maximum(lo[2] - c[:, 2], -r)
    z_hi = np.minimum(hi[2] - c[:, 2], r)
    breaks = np.concatenate([z_lo[:, None], z_hi[:, None], heights, -heights], axis=1)
    breaks = np.sort(np.clip(breaks, z_lo[:, None], z_hi[:, None]), axis=1)

    start, stop = breaks[:, :-1], breaks[:, 1:]
    length = stop - start
    z = start[:, :, None] + length[:, :, None] * _QUAD_POSITION  # (m, pieces, nodes)
    rho = np.sqrt(np.maximum(r[:, None, None] ** 2 - z * z, 0.0))
    shape = z.shape
    area = disc_rectangle_area(
        np.broadcast_to(c[:, 0, None, None], shape).ravel(),
        np.broadcast_to(c[:, 1, None, None], shape).ravel(),
        rho.ravel(),
        lo,
        hi,
    ).reshape(shape)
    volume[cut] = np.sum(length * np.sum(area * _QUAD_WEIGHT, axis=2), axis=1)
    return volume
