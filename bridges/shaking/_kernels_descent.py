"""The cone test and the descent paths of the settling: where a grain is held, and how it moves.

A grain is held when the vertical lies in the cone of its contact normals
(:func:`cone_residual`); otherwise it descends along the residual, in a collision-limited
straight step (:func:`first_hit`) or, for ``settle_moves="events"``, along the exact path to
its next contact event (:func:`event_offset`): free fall, a roll on one support (a great
circle) or in the groove of two (a circle about the line through their centres). The
functions take a grain's candidates as offsets ``rel`` from its centre with their reach
(sum of radii), gathered by the visit (:mod:`bridges.shaking._kernels_settle`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# A multiplier at least this negative rejects a triplet; within it the centre's vertical is
# on an edge of the support triangle, which is marginally stable.
LAMBDA_TOL = 1e-12
# Determinants of contact-normal triplets below this are coplanar: no unique multipliers.
DET_TOL = 1e-12
# A grain approaching another at a rate b (per unit of a straight move) below this is
# moving tangentially or apart: rounding must not let it block a move. Along the straight
# step the two then overlap by at most b^2 / (2 (r_i + r_j)) ~ 1e-12 d. The rounding of a
# descent direction reaches ~1e-9 for a grain pinched between two nearly opposite contacts.
APPROACH_TOL = 1e-6
# A grain whose descent direction (the residual of z-hat on the cone of its normals) is this
# short is held up to rounding, as the nnls test of the same cone would say.
RESIDUAL_TOL = 1e-9
MAX_CONTACTS = 32
# An event move shorter than this (in d) is degenerate, e.g. a roll about a contact that is
# lost at its start: "events" settling then takes the collision-limited step of "steps".
EVENT_TOL = 1e-9


@njit(cache=True, inline="always")
def smallest_multiplier(normals, a, b, c):
    """The smallest multiplier of z = la n_a + lb n_b + lc n_c when the triplet holds z (all
    three at least -LAMBDA_TOL); when it does not, some value below -LAMBDA_TOL (-inf for
    coplanar normals, ``abs(det) < DET_TOL``, or normals that are not numbers).

    Each multiplier is computed only when the ones before it hold: most triplets of a grain
    fail at the first, and the divisions are the cost of the cone test.
    """
    # (n_b x n_c) and friends give Cramer's rule for N lambda = z.
    bcx = normals[b, 1] * normals[c, 2] - normals[b, 2] * normals[c, 1]
    bcy = normals[b, 2] * normals[c, 0] - normals[b, 0] * normals[c, 2]
    bcz = normals[b, 0] * normals[c, 1] - normals[b, 1] * normals[c, 0]
    det = normals[a, 0] * bcx + normals[a, 1] * bcy + normals[a, 2] * bcz
    if not abs(det) >= DET_TOL:
        return -np.inf
    la = bcz / det
    if la < -LAMBDA_TOL:
        return la
    lb = (normals[c, 0] * normals[a, 1] - normals[c, 1] * normals[a, 0]) / det
    if lb < -LAMBDA_TOL:
        return lb
    lc = (normals[a, 0] * normals[b, 1] - normals[a, 1] * normals[b, 0]) / det
    return min(la, lb, lc)


@njit(cache=True, inline="always")
def cone_residual(normals, k, g, active):
    """g = z - (projection of z onto the cone of normals[:k]); True when a triplet holds z.

    The projection onto a polyhedral cone in 3D lies in the span of at most three generators
    with non-negative weights, so the nearest of those candidates is exact. When no triplet
    holds z, ``active`` (2,) gets the contacts the projection lies on (-1 for none): the
    supports a grain falls freely from (none), rolls on (one) or rolls in the groove of (two).
    """
    active[0] = -1
    active[1] = -1
    for a in range(k):
        for b in range(a + 1, k):
            for c in range(b + 1, k):
                if smallest_multiplier(normals, a, b, c) >= -LAMBDA_TOL:
                    g[0] = 0.0
                    g[1] = 0.0
                    g[2] = 0.0
                    return True
    best = 1.0
    g[0] = 0.0
    g[1] = 0.0
    g[2] = 1.0
    for a in range(k):
        za = normals[a, 2]
        if za > 0.0:
            r2 = 1.0 - za * za
            if r2 < best:
                best = r2
                g[0] = -za * normals[a, 0]
                g[1] = -za * normals[a, 1]
                g[2] = 1.0 - za * normals[a, 2]
                active[0] = a
                active[1] = -1
        for b in range(a + 1, k):
            zb = normals[b, 2]
            cab = normals[a, 0] * normals[b, 0] + normals[a, 1] * normals[b, 1] + za * zb
            det = 1.0 - cab * cab
            if det < DET_TOL:
                continue
            la = (za - cab * zb) / det
            lb = (zb - cab * za) / det
            if la < 0.0 or lb < 0.0:
                continue
            gx = -(la * normals[a, 0] + lb * normals[b, 0])
            gy = -(la * normals[a, 1] + lb * normals[b, 1])
            gz = 1.0 - (la * za + lb * zb)
            r2 = gx * gx + gy * gy + gz * gz
            if r2 < best:
                best = r2
                g[0] = gx
                g[1] = gy
                g[2] = gz
                active[0] = a
                active[1] = b
    return False


@njit(cache=True, inline="always")
def first_hit(rel, reach, m, ox, oy, oz, ux, uy, uz, smax, z, r):
    """Largest t <= smax such that moving by t*u from offset o hits neither grain nor floor.

    rel[k] is the vector from the grain's start position to candidate k, reach[k] the sum
    of radii; the floor is the plane z = r for the grain's centre.
    """
    t_min = smax
    if uz < 0.0:
        t_floor = (z - r) / -uz
        if t_floor < t_min:
            t_min = max(t_floor, 0.0)
    for k in range(m):
        cx = rel[k, 0] - ox
        cy = rel[k, 1] - oy
        cz = rel[k, 2] - oz
        b = ux * cx + uy * cy + uz * cz
        if b <= APPROACH_TOL:
            continue
        q = cx * cx + cy * cy + cz * cz - reach[k] * reach[k]
        disc = b * b - q
        if disc < 0.0:
            continue
        t = b - np.sqrt(disc)
        if t < 0.0:
            t = 0.0
        if t < t_min:
            t_min = t
    return t_min


@njit(cache=True)
def first_crossing(p, q, s, theta_max):
    """Smallest angle t in [0, theta_max] at which p + q cos(t) + s sin(t) falls through 0.

    theta_max when it does not fall through 0 within it; 0 when it is negative everywhere,
    or not positive at t = 0 and decreasing there (a rounding away from the crossing it is
    at, which would otherwise be found one turn later).
    """
    amp = np.sqrt(q * q + s * s)
    if p >= amp:
        return theta_max
    if p <= -amp or (p + q <= 0.0 and s < 0.0):
        return 0.0
    # p + amp cos(t - t0) with t0 = atan2(s, q) decreases through 0 at t0 + acos(-p / amp).
    theta = np.arctan2(s, q) + np.arccos(-p / amp)
    if theta < 0.0:
        theta += 2.0 * np.pi
    elif theta >= 2.0 * np.pi:
        theta -= 2.0 * np.pi
    return min(theta, theta_max)


@njit(cache=True)
def circle_hit(frame, rho, theta_max, rel, reach, m, a, b, z, r):
    """Largest angle t <= theta_max that the grain can roll along its circle, hitting nothing.

    The centre moves on frame[0] + rho (cos t frame[1] + sin t frame[2]) (circle centre and
    orthonormal axes, relative to the grain's centre, which is at t = 0); rel/reach are the
    candidates as in :func:`first_hit`, except slots a and b (the supports it rolls on, at a
    constant distance); the floor is the plane z = r for the centre, whose height is z.
    """
    ox, oy, oz = frame[0, 0], frame[0, 1], frame[0, 2]
    theta = first_crossing(z + oz - r, rho * frame[1, 2], rho * frame[2, 2], theta_max)
    for c in range(m):
        if c == a or c == b:
            continue
        dx, dy, dz = ox - rel[c, 0], oy - rel[c, 1], oz - rel[c, 2]
        p = dx * dx + dy * dy + dz * dz + rho * rho - reach[c] * reach[c]
        q = 2.0 * rho * (frame[1, 0] * dx + frame[1, 1] * dy + frame[1, 2] * dz)
        s = 2.0 * rho * (frame[2, 0] * dx + frame[2, 1] * dy + frame[2, 2] * dz)
        t = first_crossing(p, q, s, theta)
        # s / (2 rho reach) is the rate at which the gap opens per unit of arc at the start.
        if -s > 2.0 * rho * reach[c] * APPROACH_TOL:
            if p + q <= 0.0:  # touching it and moving into it: blocked
                return 0.0
        elif t * rho < EVENT_TOL:
            # Leaving (or grazing) a grain it touches: the crossing found is the one it
            # is at, not one ahead.
            continue
        theta = t
    return theta


@njit(cache=True)
def groove_frame(a, b, slot, normals, rel, ux, uy, uz, frame):
    """Circle of a grain rolling in the groove of contacts a and b (frame: centre, axes).

    Returns its radius and the angles at which the multipliers of a and b in the cone test
    reach 0, and at which the circle reaches its lowest point (each at most pi).
    """
    ca, cb = slot[a], slot[b]
    ex, ey, ez = rel[cb, 0] - rel[ca, 0], rel[cb, 1] - rel[ca, 1], rel[cb, 2] - rel[ca, 2]
    length = np.sqrt(ex * ex + ey * ey + ez * ez)
    ex, ey, ez = ex / length, ey / length, ez / length
    along = -(rel[ca, 0] * ex + rel[ca, 1] * ey + rel[ca, 2] * ez)
    mx, my, mz = rel[ca, 0] + along * ex, rel[ca, 1] + along * ey, rel[ca, 2] + along * ez
    rho = np.sqrt(mx * mx + my * my + mz * mz)
    frame[0, 0], frame[0, 1], frame[0, 2] = mx, my, mz
    frame[1, 0], frame[1, 1], frame[1, 2] = -mx / rho, -my / rho, -mz / rho
    # e2 = axis x e1, turned the way the grain descends.
    fx = ey * frame[1, 2] - ez * frame[1, 1]
    fy = ez * frame[1, 0] - ex * frame[1, 2]
    fz = ex * frame[1, 1] - ey * frame[1, 0]
    if fx * ux + fy * uy + fz * uz < 0.0:
        fx, fy, fz = -fx, -fy, -fz
    frame[2, 0], frame[2, 1], frame[2, 2] = fx, fy, fz
    # On this circle n_a . n_b is constant and each multiplier is proportional to
    # n_a.z - (n_a . n_b) n_b.z, linear in (1, cos t, sin t).
    da = np.sqrt(rel[ca, 0] ** 2 + rel[ca, 1] ** 2 + rel[ca, 2] ** 2)
    db = np.sqrt(rel[cb, 0] ** 2 + rel[cb, 1] ** 2 + rel[cb, 2] ** 2)
    cab = (normals[a, 0] * normals[b, 0] + normals[a, 1] * normals[b, 1]
           + normals[a, 2] * normals[b, 2])
    ha, hb = (mz - rel[ca, 2]) / da, (mz - rel[cb, 2]) / db
    wa, wb = 1.0 / da - cab / db, 1.0 / db - cab / da
    e1z = frame[1, 2]
    lost_a = first_crossing(ha - cab * hb, rho * e1z * wa, rho * fz * wa, np.pi)
    lost_b = first_crossing(hb - cab * ha, rho * e1z * wb, rho * fz * wb, np.pi)
    # The lowest point, where dz/dt = rho (fz cos t - e1z sin t) stops being negative.
    lowest = first_crossing(0.0, -fz, e1z, np.pi)
    return rho, lost_a, lost_b, lowest


@njit(cache=True)
def meridian_frame(a, slot, normals, rel, ux, uy, uz, frame):
    """Great circle of a grain rolling on contact a, in the vertical plane of its descent u
    (frame: centre, axes); returns its radius and the angle at which the centre reaches the
    support's equator (the multiplier z.n reaches 0)."""
    ca = slot[a]
    rho = np.sqrt(rel[ca, 0] ** 2 + rel[ca, 1] ** 2 + rel[ca, 2] ** 2)
    for axis in range(3):
        frame[0, axis] = rel[ca, axis]
        frame[1, axis] = normals[a, axis]
    # u is tangent up to rounding (or, from a groove, up to a vanishing multiplier).
    dot = ux * normals[a, 0] + uy * normals[a, 1] + uz * normals[a, 2]
    fx, fy, fz = ux - dot * normals[a, 0], uy - dot * normals[a, 1], uz - dot * normals[a, 2]
    norm = np.sqrt(fx * fx + fy * fy + fz * fz)
    frame[2, 0], frame[2, 1], frame[2, 2] = fx / norm, fy / norm, fz / norm
    return rho, first_crossing(0.0, normals[a, 2], frame[2, 2], np.pi)


@njit(cache=True)
def event_offset(active, slot, normals, rel, reach, m, ux, uy, uz, cap, z, r, frame):
    """Move of a grain along its descent (unit u) to its next contact event, at most ``cap``.

    Rolling on two supports follows the circle about the line through their centres until
    one multiplier of the cone test reaches 0 or the circle's lowest point; rolling on one
    follows the great circle about it (the exact steepest descent path) until the centre
    reaches the support's equator; free fall is a straight line. Each stops at the first
    new contact (grain or floor). ``active`` and ``slot`` give the supports (contact index,
    -1 for none) and their rows in ``rel``. A support whose multiplier is 0 at the start
    (a marginal choice of the cone test) is dropped, so that the grain still moves. Returns
    the offset and whether the move is ``cap`` long (no event within it).
    """
    a, b = active[0], active[1]
    if b >= 0:
        rho, lost_a, lost_b, lowest = groove_frame(a, b, slot, normals, rel, ux, uy, uz, frame)
        if lost_a * rho < EVENT_TOL:
            a, b = b, -1
        elif lost_b * rho < EVENT_TOL:
            b = -1
        else:
            theta_max = min(cap / rho, lost_a, lost_b, lowest)
            theta = circle_hit(frame, rho, theta_max, rel, reach, m, slot[a], slot[b], z, r)
            return circle_point(frame, rho, theta, cap)
    if a >= 0:
        rho, lost = meridian_frame(a, slot, normals, rel, ux, uy, uz, frame)
        if lost * rho >= EVENT_TOL:
            theta_max = min(cap / rho, lost)
            theta = circle_hit(frame, rho, theta_max, rel, reach, m, slot[a], -1, z, r)
            return circle_point(frame, rho, theta, cap)
    t = first_hit(rel, reach, m, 0.0, 0.0, 0.0, ux, uy, uz, cap, z, r)
    return t * ux, t * uy, t * uz, t == cap


@njit(cache=True)
def circle_point(frame, rho, theta, cap):
    """Offset of the point at angle theta on the circle of ``frame``, and whether the arc to
    it is ``cap`` long (a move that ended at its longest, before any event)."""
    cos_t, sin_t = rho * np.cos(theta), rho * np.sin(theta)
    return (frame[0, 0] + cos_t * frame[1, 0] + sin_t * frame[2, 0],
            frame[0, 1] + cos_t * frame[1, 1] + sin_t * frame[2, 1],
            frame[0, 2] + cos_t * frame[1, 2] + sin_t * frame[2, 2], theta == cap / rho)
