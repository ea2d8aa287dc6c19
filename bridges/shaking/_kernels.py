"""Numba kernels of the shaking simulation (private: inputs are validated by simulate.py).

Every kernel takes plain C-contiguous arrays of fixed dtype: positions (N, 3) float64 (changed
in place), radii (N,) float64, mobile (N,) bool, a random state (1,) uint64 (changed in place)
and a stats (N_STATS,) float64 output. :mod:`bridges._reference.shaking` implements the same
operations in plain NumPy without cell lists; the tests check one against the other.

Random numbers come from SplitMix64 on the state array, so a kernel and its reference draw
the same stream, and a run depends only on the seed the wrapper derives from the user's.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# SplitMix64 (Steele, Lea & Flood 2014): small, fast, and trivially mirrored in Python.
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_S11, _S27, _S30, _S31 = np.uint64(11), np.uint64(27), np.uint64(30), np.uint64(31)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53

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
# Verlet skin of the MC phase beyond the longest trial move, in largest diameters: a wider
# one means fewer row rebuilds but longer rows. Any value gives the same result; with rows
# rebuilt grain by grain, 0.25, 0.35 and 0.5 cost the same within noise (MC phase at the
# calibrated settings of phi 0.58-0.62, N = 1630).
MC_SKIN = 0.5

# Layout of the stats array filled by shake_cycle (STUCK: unstable grains that could not
# move at their last visit; LEFT: grains still to settle when max_sweeps ran out).
STAT_MC_ACCEPTED, STAT_SWEEPS, STAT_VISITS, STAT_MOVES, STAT_STUCK, STAT_LEFT, STAT_OVERFLOW = (
    range(7)
)
N_STATS = 7

VISIT_STABLE, VISIT_MOVED, VISIT_STUCK = 0, 1, 2


@njit(cache=True)
def next_u64(state):
    s = state[0] + _GOLDEN
    state[0] = s
    z = (s ^ (s >> _S30)) * _MIX1
    z = (z ^ (z >> _S27)) * _MIX2
    return z ^ (z >> _S31)


@njit(cache=True)
def uniform(state):
    """Uniform double in [0, 1) from the top 53 bits."""
    # Through int64, which holds 53 bits exactly: a cheaper conversion than from uint64.
    return float(np.int64(next_u64(state) >> _S11)) * _TO_UNIT


@njit(cache=True)
def shuffle(items, m, state):
    """Fisher-Yates shuffle of items[:m] in place."""
    for k in range(m - 1, 0, -1):
        j = int(uniform(state) * (k + 1))
        items[k], items[j] = items[j], items[k]


@njit(cache=True)
def periodic(dx, length):
    """Minimum image of a difference of two coordinates wrapped into [0, length)."""
    if dx > 0.5 * length:
        return dx - length
    if dx < -0.5 * length:
        return dx + length
    return dx


@njit(cache=True)
def wrap(x, length):
    if x < 0.0:
        x += length
    elif x >= length:
        x -= length
    return x


# ------------------------------------------------------------------------------- cell grid
@njit(cache=True)
def grid_shape(lx, ly, ztop, cell):
    nx = max(1, int(lx / cell))
    ny = max(1, int(ly / cell))
    nz = max(1, int(ztop / cell) + 1)
    return nx, ny, nz, lx / nx, ly / ny, cell


@njit(cache=True)
def cell_of_point(x, y, z, nx, ny, nz, hx, hy, hz):
    ix = min(int(x / hx), nx - 1)
    iy = min(int(y / hy), ny - 1)
    iz = min(max(int(z / hz), 0), nz - 1)
    return (iz * ny + iy) * nx + ix


@njit(cache=True, inline="always")
def cell_insert(i, c, members, count, cell_of, slot_of):
    k = count[c]
    if k == members.shape[1]:
        return False
    members[c, k] = i
    count[c] = k + 1
    cell_of[i] = c
    slot_of[i] = k
    return True


@njit(cache=True, inline="always")
def cell_remove(i, members, count, cell_of, slot_of):
    c = cell_of[i]
    last = count[c] - 1
    k = slot_of[i]
    moved = members[c, last]
    members[c, k] = moved
    slot_of[moved] = k
    count[c] = last


@njit(cache=True)
def periodic_range(x, w, h, n):
    """Cells (before wrapping) of a periodic axis overlapping [x - w, x + w], none twice."""
    i0, i1 = int(np.floor((x - w) / h)), int(np.floor((x + w) / h))
    if i1 - i0 + 1 >= n:
        return 0, n - 1
    return i0, i1


@njit(cache=True)
def unwrap_cell(a, n):
    # a lies within one period of [0, n): cheaper than an integer modulo in the inner loop.
    if a < 0:
        return a + n
    if a >= n:
        return a - n
    return a


@njit(cache=True)
def cell_ranges(x, y, w, z_lo, z_hi, nx, ny, nz, hx, hy, hz):
    """Cell index ranges (x, y before wrapping) overlapping [x - w, x + w] x [y - w, y + w]
    x [z_lo, z_hi]."""
    ix0, ix1 = periodic_range(x, w, hx, nx)
    iy0, iy1 = periodic_range(y, w, hy, ny)
    # Grains above the grid sit in its top layer of cells.
    iz0 = min(max(int(np.floor(z_lo / hz)), 0), nz - 1)
    iz1 = min(max(int(np.floor(z_hi / hz)), 0), nz - 1)
    return ix0, ix1, iy0, iy1, iz0, iz1


@njit(cache=True, inline="always")
def gather(x, y, w, z_lo, z_hi, nx, ny, nz, hx, hy, hz, members, count, out, skip, absent):
    """Grains in the cells overlapping [x - w, x + w] x [y - w, y + w] x [z_lo, z_hi], but
    grain ``skip`` (the one looking) and those flagged ``absent``."""
    ix0, ix1, iy0, iy1, iz0, iz1 = cell_ranges(x, y, w, z_lo, z_hi, nx, ny, nz, hx, hy, hz)
    k = 0
    for iz in range(iz0, iz1 + 1):
        for a in range(iy0, iy1 + 1):
            iy = unwrap_cell(a, ny)
            for b in range(ix0, ix1 + 1):
                c = (iz * ny + iy) * nx + unwrap_cell(b, nx)
                for s in range(count[c]):
                    j = members[c, s]
                    if j != skip and not absent[j]:
                        out[k] = j
                        k += 1
    return k


@njit(cache=True)
def offset(pos, j, x, y, z, lx, ly):
    """Minimum-image vector from the point (x, y, z) to grain j."""
    return periodic(pos[j, 0] - x, lx), periodic(pos[j, 1] - y, ly), pos[j, 2] - z


@njit(cache=True)
def squared_distance(pos, j, x, y, z, lx, ly):
    """Squared minimum-image distance from grain j to the point (x, y, z)."""
    cx, cy, cz = offset(pos, j, x, y, z, lx, ly)
    return cx * cx + cy * cy + cz * cz


@njit(cache=True)
def build_row(i, pos, radii, absent, lx, ly, rmax, skin, nx, ny, nz, hx, hy, hz, members,
              count, buf, rows, row_count, anchor, gaps):
    """Verlet row of grain i: the grains within r_i + r_j + skin; False on overflow.

    The row is sorted nearest first (by d^2 - (r_i + r_j)^2), so that a rejected trial move
    meets the grain it overlaps early (an overlap test is an "any", whatever the order).
    ``anchor`` keeps the position it was built at; ``gaps`` (row width,) is scratch.
    """
    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
    anchor[i, 0], anchor[i, 1], anchor[i, 2] = x, y, z
    w = radii[i] + rmax + skin
    m_all = gather(x, y, w, z - w, z + w, nx, ny, nz, hx, hy, hz, members, count, buf, i,
                   absent)
    k = 0
    for s in range(m_all):
        j = buf[s]
        rsum = radii[i] + radii[j]
        d2 = squared_distance(pos, j, x, y, z, lx, ly)
        if d2 < (rsum + skin) * (rsum + skin):
            gap = d2 - rsum * rsum  # in the order of the gaps for equal radii
            if k == rows.shape[1]:
                return False
            # insertion into the sorted row
            t = k
            while t > 0 and gaps[t - 1] > gap:
                gaps[t] = gaps[t - 1]
                rows[i, t] = rows[i, t - 1]
                t -= 1
            gaps[t] = gap
            rows[i, t] = j
            k += 1
    row_count[i] = k
    return True


@njit(cache=True)
def build_rows(pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny, nz, hx, hy, hz,
               members, count, buf, rows, row_count, anchor, gaps):
    """:func:`build_row` for every mobile grain (fixed ones get empty rows)."""
    for i in range(len(radii)):
        row_count[i] = 0
        if mobile[i] and not build_row(i, pos, radii, absent, lx, ly, rmax, skin, nx, ny, nz,
                                       hx, hy, hz, members, count, buf, rows, row_count,
                                       anchor, gaps):
            return False
    return True


@njit(cache=True)
def rebuild_row(i, pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny, nz, hx, hy, hz,
                members, count, buf, rows, row_count, anchor, gaps):
    """New row of grain i (:func:`build_row`), and i added to the rows of its members that
    lack it; False when a row is full (the caller then rebuilds them all)."""
    if not build_row(i, pos, radii, absent, lx, ly, rmax, skin, nx, ny, nz, hx, hy, hz,
                     members, count, buf, rows, row_count, anchor, gaps):
        return False
    for t in range(row_count[i]):
        j = rows[i, t]
        if not mobile[j]:
            continue
        listed = False
        for u in range(row_count[j]):
            if rows[j, u] == i:
                listed = True
                break
        if not listed:
            if row_count[j] == rows.shape[1]:
                return False
            rows[j, row_count[j]] = i
            row_count[j] += 1
    return True


@njit(cache=True, inline="always")
def is_free_in_row(i, x, y, z, pos, radii, lx, ly, row, k):
    """Whether grain i placed at (x, y, z) overlaps none of the grains row[:k]."""
    ri = radii[i]
    for s in range(k):
        j = row[s]
        rsum = ri + radii[j]
        if squared_distance(pos, j, x, y, z, lx, ly) < rsum * rsum:
            return False
    return True


# --------------------------------------------------------------------------------- geometry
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
            # (n_b x n_c) and friends give Cramer's rule for N lambda = z.
            for c in range(b + 1, k):
                bcx = normals[b, 1] * normals[c, 2] - normals[b, 2] * normals[c, 1]
                bcy = normals[b, 2] * normals[c, 0] - normals[b, 0] * normals[c, 2]
                bcz = normals[b, 0] * normals[c, 1] - normals[b, 1] * normals[c, 0]
                det = normals[a, 0] * bcx + normals[a, 1] * bcy + normals[a, 2] * bcz
                if abs(det) < DET_TOL:
                    continue
                la = bcz / det
                lb = (normals[c, 0] * normals[a, 1] - normals[c, 1] * normals[a, 0]) / det
                lc = (normals[a, 0] * normals[b, 1] - normals[a, 1] * normals[b, 0]) / det
                if la >= -LAMBDA_TOL and lb >= -LAMBDA_TOL and lc >= -LAMBDA_TOL:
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

# --------------------------------------------------------------------------- one grain move
@njit(cache=True, inline="always")
def neighbours(i, x, y, z, pos, radii, absent, lx, ly, eps, travel, w, z_lo, z_hi,
               nx, ny, nz, hx, hy, hz, members, count, buf, rel, reach, contact, slot,
               normals):
    """Grains that grain i at (x, y, z) could hit within ``travel``, and its contacts.

    Looks in the cells overlapping [x - w, x + w] x [y - w, y + w] x [z_lo, z_hi], which the
    caller makes wide enough; grains flagged ``absent`` are ignored. Fills rel/reach (m
    candidates: vector to them, sum of radii) and contact/slot/normals (k contacts: index,
    row in rel, unit normal from them to i); returns (m, k).
    """
    ri = radii[i]
    m_all = gather(x, y, w, z_lo, z_hi, nx, ny, nz, hx, hy, hz, members, count, buf, i,
                   absent)
    m = 0
    k = 0
    for s in range(m_all):
        j = buf[s]
        cx, cy, cz = offset(pos, j, x, y, z, lx, ly)
        rsum = ri + radii[j]
        d2 = cx * cx + cy * cy + cz * cz
        near = rsum * (1.0 + eps)
        if d2 >= (rsum + travel) * (rsum + travel) and d2 >= near * near:
            continue
        if d2 < near * near and k < MAX_CONTACTS:
            d = np.sqrt(d2)
            normals[k, 0] = -cx / d
            normals[k, 1] = -cy / d
            normals[k, 2] = -cz / d
            contact[k] = j
            slot[k] = m
            k += 1
        rel[m, 0] = cx
        rel[m, 1] = cy
        rel[m, 2] = cz
        reach[m] = rsum
        m += 1
    return m, k


@njit(cache=True)
def event_move(i, x, y, z, pos, radii, absent, lx, ly, rmax, fall_step, roll_step, eps, m, k,
               ux, uy, uz, nx, ny, nz, hx, hy, hz, members, count, buf, rel, reach, contact,
               slot, normals, g, active, frame):
    """Offset of grain i to its next contact event (:func:`event_offset`), its contact count
    and whether it is held after all; (0, 0, 0) when that move is degenerate. ``m``, ``k``,
    ``u`` and the arrays hold what :func:`visit` found within 2 roll_step (fall_step below a
    grain in free fall); a roll that gets that far without an event looks again, as far as
    fall_step."""
    ri = radii[i]
    cap = fall_step if k == 0 else 2.0 * roll_step
    ox, oy, oz, capped = event_offset(active, slot, normals, rel, reach, m, ux, uy, uz, cap,
                                      z, ri, frame)
    if capped and cap < fall_step:
        w = ri + rmax + 2.0 * eps * rmax + fall_step
        m, k = neighbours(i, x, y, z, pos, radii, absent, lx, ly, eps, fall_step, w, z - w,
                          z + w, nx, ny, nz, hx, hy, hz, members, count, buf, rel, reach,
                          contact, slot, normals)
        # The same contacts as before, maybe met in another order: the same verdict but
        # for a marginal grain.
        if cone_residual(normals, k, g, active):
            return 0.0, 0.0, 0.0, k, True
        norm = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
        if norm <= RESIDUAL_TOL:
            return 0.0, 0.0, 0.0, k, True
        ox, oy, oz, capped = event_offset(active, slot, normals, rel, reach, m, -g[0] / norm,
                                          -g[1] / norm, -g[2] / norm, fall_step, z, ri, frame)
    return ox, oy, oz, k, False


@njit(cache=True, inline="always")
def visit_start(i, pos, radii, absent, lx, ly, rmax, fall_step, roll_step, eps, nx, ny, nz,
                hx, hy, hz, members, count, buf, rel, reach, contact, slot, normals, g, active):
    """Grain i's radius and place, its neighbours and contacts, and its cone test, as both
    visits start: ``(ri, x, y, z, m, k, residual)``, m candidates and k contacts gathered,
    and the norm of the residual g: 0 when the floor or the contacts hold the grain, which
    is held too when it is <= RESIDUAL_TOL."""
    ri = radii[i]
    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
    if z - ri <= eps * 2.0 * ri:
        return ri, x, y, z, 0, 0, 0.0
    # A rolling grain moves at most 2 roll_step (step and drop): look that far first.
    touch = ri + rmax + 2.0 * eps * rmax
    w = touch + 2.0 * roll_step
    m, k = neighbours(i, x, y, z, pos, radii, absent, lx, ly, eps, 2.0 * roll_step, w, z - w,
                      z + w, nx, ny, nz, hx, hy, hz, members, count, buf, rel, reach,
                      contact, slot, normals)
    if k == 0:
        # Free fall, straight down: only grains below can be in the way.
        m, k = neighbours(i, x, y, z, pos, radii, absent, lx, ly, eps, fall_step, touch,
                          z - touch - fall_step, z, nx, ny, nz, hx, hy, hz, members, count,
                          buf, rel, reach, contact, slot, normals)
    if cone_residual(normals, k, g, active):
        return ri, x, y, z, m, k, 0.0
    return ri, x, y, z, m, k, np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])


@njit(cache=True, inline="always")
def make_move(i, x, y, z, ox, oy, oz, ri, k, pos, mobile, lx, ly, dirty, nx, ny, nz, hx, hy,
              hz, members, count, cell_of, slot_of, contact):
    """Move grain i by (ox, oy, oz), as both visits end; its k contacts are woken."""
    # A landing on the floor rounds to either side of it: land exactly on it.
    new_x, new_y, new_z = wrap(x + ox, lx), wrap(y + oy, ly), max(z + oz, ri)
    if new_x == x and new_y == y and new_z == z:  # blocked, or a step below rounding
        return VISIT_STUCK
    pos[i, 0], pos[i, 1], pos[i, 2] = new_x, new_y, new_z
    # Settling only goes down, into cells emptied by the dilation: no overflow.
    move_to_cell(i, pos, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of)
    for s in range(k):
        j = contact[s]
        if mobile[j]:
            dirty[j] = True
    return VISIT_MOVED


@njit(cache=True, inline="always")
def visit(i, pos, radii, mobile, absent, lx, ly, rmax, fall_step, roll_step, eps, dirty,
          nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of,
          buf, rel, reach, contact, slot, normals, g, active):
    """Test grain i for stability; if unstable, one drop-and-roll step (see simulate.py)."""
    ri, x, y, z, m, k, norm = visit_start(
        i, pos, radii, absent, lx, ly, rmax, fall_step, roll_step, eps, nx, ny, nz, hx, hy, hz,
        members, count, buf, rel, reach, contact, slot, normals, g, active)
    if norm <= RESIDUAL_TOL:
        return VISIT_STABLE
    ux, uy, uz = -g[0] / norm, -g[1] / norm, -g[2] / norm
    step = fall_step if k == 0 else roll_step
    t = first_hit(rel, reach, m, 0.0, 0.0, 0.0, ux, uy, uz, step, z, ri)
    ox, oy, oz = t * ux, t * uy, t * uz
    if k > 0:
        # Rolling along a tangent leaves the supports by O(step^2): drop back onto them.
        drop = first_hit(rel, reach, m, ox, oy, oz, 0.0, 0.0, -1.0, roll_step, z + oz, ri)
        oz -= drop
    return make_move(i, x, y, z, ox, oy, oz, ri, k, pos, mobile, lx, ly, dirty, nx, ny, nz, hx,
                     hy, hz, members, count, cell_of, slot_of, contact)


@njit(cache=True)
def visit_events(i, pos, radii, mobile, absent, lx, ly, rmax, fall_step, roll_step, eps,
                 dirty, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of,
                 buf, rel, reach, contact, slot, normals, g, active, frame):
    """:func:`visit` with an exact move to the next contact event (``settle_moves="events"``);
    a degenerate event move (:data:`EVENT_TOL`) is replaced by the step of :func:`visit`.

    A function of its own rather than a flag of visit: a flag, or one more array argument,
    slowed every visit of "steps" settling by 15-25 % (numba). What the two share is in
    inlined helpers (:func:`visit_start`, :func:`make_move`), which cost nothing.
    """
    ri, x, y, z, m, k, norm = visit_start(
        i, pos, radii, absent, lx, ly, rmax, fall_step, roll_step, eps, nx, ny, nz, hx, hy, hz,
        members, count, buf, rel, reach, contact, slot, normals, g, active)
    if norm <= RESIDUAL_TOL:
        return VISIT_STABLE
    ox, oy, oz, k, held = event_move(i, x, y, z, pos, radii, absent, lx, ly, rmax, fall_step,
                                     roll_step, eps, m, k, -g[0] / norm, -g[1] / norm,
                                     -g[2] / norm, nx, ny, nz, hx, hy, hz, members, count, buf,
                                     rel, reach, contact, slot, normals, g, active, frame)
    if held:
        return VISIT_STABLE
    if ox * ox + oy * oy + oz * oz < EVENT_TOL * EVENT_TOL:
        return visit(i, pos, radii, mobile, absent, lx, ly, rmax, fall_step, roll_step, eps,
                     dirty, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of, buf,
                     rel, reach, contact, slot, normals, g, active)
    return make_move(i, x, y, z, ox, oy, oz, ri, k, pos, mobile, lx, ly, dirty, nx, ny, nz, hx,
                     hy, hz, members, count, cell_of, slot_of, contact)


@njit(cache=True, inline="always")
def move_to_cell(i, pos, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of):
    c = cell_of_point(pos[i, 0], pos[i, 1], pos[i, 2], nx, ny, nz, hx, hy, hz)
    if c == cell_of[i]:
        return True
    cell_remove(i, members, count, cell_of, slot_of)
    return cell_insert(i, c, members, count, cell_of, slot_of)


@njit(cache=True)
def lift(i, pos, radii, absent, lx, ly, rmax, nx, ny, nz, hx, hy, hz, members, count,
         cell_of, slot_of, buf):
    """Raise grain i vertically until it overlaps no present grain; False on cell overflow."""
    ri = radii[i]
    while True:
        x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
        w = ri + rmax
        m_all = gather(x, y, w, z - w, z + w, nx, ny, nz, hx, hy, hz, members, count, buf, i,
                       absent)
        z_free = z
        for s in range(m_all):
            j = buf[s]
            cx, cy, cz = offset(pos, j, x, y, z, lx, ly)
            rsum = ri + radii[j]
            # Rounding leaves touching grains overlapping by ~1e-16: not an overlap here.
            if cx * cx + cy * cy + cz * cz < rsum * rsum * (1.0 - 1e-12):
                z_clear = pos[j, 2] + np.sqrt(rsum * rsum - (cx * cx + cy * cy))
                z_free = max(z_free, z_clear)
        if z_free == z:
            return True
        pos[i, 2] = z_free
        if not move_to_cell(i, pos, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of):
            return False


@njit(cache=True)
def arrive(next_wait, waiting, wait_heights, layer, absent, pos, radii, lx, ly, rmax, nx, ny,
           nz, hx, hy, hz, members, count, cell_of, slot_of, buf):
    """Layered settling: the next layer of waiting grains arrives, each lifted clear of the
    grains present; the new position in ``waiting``, or -1 on cell overflow."""
    first = next_wait
    top = wait_heights[first] + layer
    while next_wait < len(waiting) and wait_heights[next_wait] < top:
        absent[waiting[next_wait]] = False
        next_wait += 1
    for s in range(first, next_wait):
        if not lift(waiting[s], pos, radii, absent, lx, ly, rmax, nx, ny, nz, hx, hy, hz,
                    members, count, cell_of, slot_of, buf):
            return -1
    return next_wait


@njit(cache=True)
def dilate(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, fall_step, roll_step,
           eps, cell_capacity):
    """The start of a cycle: the dilation by (1 + amplitude) and the cell grid of the cycle.

    Returns ``(ok, rmax, ceiling, n_mobile, nx, ny, nz, hx, hy, hz, members, count, cell_of,
    slot_of, buf, absent)``: ok is False on cell overflow; ``ceiling`` is the height no MC
    move may pass, ``buf`` scratch for :func:`gather` wide enough for any move of the cycle
    and ``absent`` all False (no grain is waiting).
    """
    n = len(radii)
    rmax = 0.0
    zmax = 0.0
    n_mobile = 0
    for i in range(n):
        rmax = max(rmax, radii[i])
        if mobile[i]:
            pos[i, 2] *= 1.0 + amplitude
            n_mobile += 1
        zmax = max(zmax, pos[i, 2])
    # No grain may rise above the grid: the MC phase cannot lift one further than this.
    ceiling = zmax + mc_sweeps * mc_step + 2.0 * rmax
    cell = 2.0 * rmax * (1.0 + eps)
    nx, ny, nz, hx, hy, hz = grid_shape(lx, ly, ceiling + rmax, cell)
    # Enough room for every grain in the cells a settling step can reach.
    reach_max = 2.0 * rmax * (1.0 + eps) + max(fall_step, 2.0 * roll_step, mc_step * 2.0)
    per_axis = int(2.0 * reach_max / cell) + 2
    buf = np.empty(per_axis * per_axis * per_axis * cell_capacity, np.int32)
    # Sequential and layered settling: grains still waiting for their turn are not there yet
    # (none is absent in the dilation and the MC phase).
    absent = np.zeros(n, np.bool_)
    members = np.empty((nx * ny * nz, cell_capacity), np.int32)
    count = np.zeros(nx * ny * nz, np.int32)
    cell_of = np.empty(n, np.int32)
    slot_of = np.empty(n, np.int32)
    for i in range(n):
        c = cell_of_point(pos[i, 0], pos[i, 1], pos[i, 2], nx, ny, nz, hx, hy, hz)
        if not cell_insert(i, c, members, count, cell_of, slot_of):
            return (False, rmax, ceiling, n_mobile, nx, ny, nz, hx, hy, hz, members, count,
                    cell_of, slot_of, buf, absent)
    # The dilation scales heights from the floor: it parts mobile grains from each other and
    # from fixed grains below their centres, but pushes a mobile grain lying lower than a
    # fixed grain's centre (a small grain between large base grains) into it. Such a grain
    # is lifted clear. Equal grains on the base never lie that low: nothing moves.
    fixed_top = -np.inf
    for i in range(n):
        if not mobile[i]:
            fixed_top = max(fixed_top, pos[i, 2] + radii[i])
    for i in range(n):
        if mobile[i] and pos[i, 2] - radii[i] < fixed_top and not lift(
                i, pos, radii, absent, lx, ly, rmax, nx, ny, nz, hx, hy, hz, members, count,
                cell_of, slot_of, buf):
            return (False, rmax, ceiling, n_mobile, nx, ny, nz, hx, hy, hz, members, count,
                    cell_of, slot_of, buf, absent)
    return (True, rmax, ceiling, n_mobile, nx, ny, nz, hx, hy, hz, members, count, cell_of,
            slot_of, buf, absent)


@njit(cache=True)
def verlet_skin(mc_step, mc_bias, rmax):
    """(skin, rebuild distance) of the MC phase's Verlet rows (see :func:`shake_cycle`)."""
    trial_length = mc_step * np.sqrt(2.0 + (1.0 + mc_bias) ** 2)
    skin = trial_length + MC_SKIN * 2.0 * rmax
    return skin, (skin - trial_length) / 3.0


@njit(cache=True)
def row_width(radii, rmax, skin):
    """Room in a Verlet row: a packing bound on the grains within r_i + r_j + skin."""
    rmin = radii.min()
    return int(0.7405 * ((2.0 * rmax + skin + rmin) / rmin) ** 3) + 2


# ------------------------------------------------------------------------------ the cycle
@njit(cache=True)
def shake_cycle(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, mc_bias,
                fall_step, roll_step, eps, sequential, layer, events, max_sweeps,
                cell_capacity, state, stats):
    """One cycle: dilation by (1 + amplitude), mc_sweeps MC sweeps, then settling.

    Settling moves are collision-limited steps, or with ``events`` exact moves to the next
    contact event (:func:`event_offset`). The schedule is collective, ``sequential``, or with
    ``layer > 0`` (and not sequential) layered: the grains, sorted by height, arrive in
    horizontal layers ``layer`` thick from the bottom, each layer once the grains present
    are at rest, and the present grains settle collectively.
    """
    n = len(radii)
    for s in range(len(stats)):
        stats[s] = 0.0
    (ok, rmax, ceiling, n_mobile, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of,
     buf, absent) = dilate(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step,
                           fall_step, roll_step, eps, cell_capacity)
    if not ok:
        stats[STAT_OVERFLOW] = 1.0
        return
    order = np.empty(n_mobile, np.int64)

    # Random MC phase, overlaps tested against Verlet rows, each rebuilt when its grain has
    # moved `limit` from where it was built (and the grain then added to the rows of its new
    # neighbours). A grain j missing from the row of i was at least r_i + r_j + skin from i
    # when the later of their two rows was built (a new row joins the rows of its members);
    # since then one has moved at most `limit` and the other at most 2 `limit` (`limit` from
    # its anchor, which was within `limit` of where it was then), so with 3 `limit` +
    # `trial_length` = skin no trial move of i (at most `trial_length` long) overlaps j.
    # Rows only ever hold more grains than needed: the same result as any other skin.
    skin, limit = verlet_skin(mc_step, mc_bias, rmax)
    width = row_width(radii, rmax, skin)
    rows = np.empty((n if mc_sweeps > 0 else 0, width), np.int32)
    row_count = np.zeros(n, np.int32)
    anchor = np.empty((n, 3))
    gaps = np.empty(width)
    if mc_sweeps > 0 and not build_rows(pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny,
                                        nz, hx, hy, hz, members, count, buf, rows, row_count,
                                        anchor, gaps):
        stats[STAT_OVERFLOW] = 1.0
        return
    accepted = 0
    for _ in range(mc_sweeps):
        m = 0
        for i in range(n):
            if mobile[i]:
                order[m] = i
                m += 1
        shuffle(order, m, state)
        for s in range(m):
            i = order[s]
            tx = pos[i, 0] + mc_step * (2.0 * uniform(state) - 1.0)
            ty = pos[i, 1] + mc_step * (2.0 * uniform(state) - 1.0)
            tz = pos[i, 2] + mc_step * (2.0 * uniform(state) - 1.0 - mc_bias)
            ri = radii[i]
            if tz < ri or tz > ceiling:
                continue
            tx = wrap(tx, lx)
            ty = wrap(ty, ly)
            if not is_free_in_row(i, tx, ty, tz, pos, radii, lx, ly, rows[i], row_count[i]):
                continue
            accepted += 1
            pos[i, 0], pos[i, 1], pos[i, 2] = tx, ty, tz
            if not move_to_cell(i, pos, nx, ny, nz, hx, hy, hz, members, count, cell_of,
                                slot_of):
                stats[STAT_OVERFLOW] = 1.0
                return
            dx = periodic(tx - anchor[i, 0], lx)
            dy = periodic(ty - anchor[i, 1], ly)
            dz = tz - anchor[i, 2]
            if dx * dx + dy * dy + dz * dz > limit * limit and not (
                    rebuild_row(i, pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny, nz,
                                hx, hy, hz, members, count, buf, rows, row_count, anchor, gaps)
                    or build_rows(pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny, nz,
                                  hx, hy, hz, members, count, buf, rows, row_count, anchor,
                                  gaps)):
                stats[STAT_OVERFLOW] = 1.0
                return
    stats[STAT_MC_ACCEPTED] = accepted

    # Drop-and-roll settling.
    rel = np.empty((len(buf), 3))
    reach = np.empty(len(buf))
    contact = np.empty(MAX_CONTACTS, np.int64)
    slot = np.empty(MAX_CONTACTS, np.int64)
    normals = np.empty((MAX_CONTACTS, 3))
    g = np.empty(3)
    active = np.empty(2, np.int64)
    frame = np.empty((3, 3))
    dirty = mobile.copy()
    stuck = np.zeros(n, np.bool_)
    layered = layer > 0.0 and not sequential
    # Layered settling: every grain waits, lowest first, at the height it had.
    waiting = np.empty(n_mobile if layered else 0, np.int64)
    wait_heights = np.empty(len(waiting))
    if layered:
        for i in range(n):
            absent[i] = mobile[i]
        waiting[:] = np.flatnonzero(mobile)
        heights = np.empty(n_mobile)
        for s in range(n_mobile):
            heights[s] = pos[waiting[s], 2]
        rank = np.argsort(heights, kind="mergesort")
        waiting[:] = waiting[rank]
        wait_heights[:] = heights[rank]
    next_wait = 0
    sweeps = 0
    visits = 0
    moves = 0
    while True:
        m = 0
        for i in range(n):
            if dirty[i] and not absent[i]:
                order[m] = i
                m += 1
        if m == 0 and next_wait < len(waiting):
            next_wait = arrive(next_wait, waiting, wait_heights, layer, absent, pos, radii, lx,
                               ly, rmax, nx, ny, nz, hx, hy, hz, members, count, cell_of,
                               slot_of, buf)
            if next_wait < 0:
                stats[STAT_OVERFLOW] = 1.0
                return
            continue
        if m == 0 or sweeps == max_sweeps:
            break
        sweeps += 1
        if sequential:
            # Lowest first, each grain to rest before the next one moves.
            heights = np.empty(m)
            for s in range(m):
                heights[s] = pos[order[s], 2]
            rank = np.argsort(heights, kind="mergesort")
            queue = order[:m][rank]
            for s in range(m):
                absent[queue[s]] = True
        else:
            shuffle(order, m, state)
            queue = order[:m]
        for s in range(m):
            i = queue[s]
            if sequential:
                # Its turn: it arrives where it is, or just above the grains already there.
                absent[i] = False
                if not lift(i, pos, radii, absent, lx, ly, rmax, nx, ny, nz, hx, hy, hz,
                            members, count, cell_of, slot_of, buf):
                    stats[STAT_OVERFLOW] = 1.0
                    return
            while True:
                dirty[i] = False
                visits += 1
                if events:
                    outcome = visit_events(i, pos, radii, mobile, absent, lx, ly, rmax,
                                           fall_step, roll_step, eps, dirty, nx, ny, nz, hx,
                                           hy, hz, members, count, cell_of, slot_of, buf, rel,
                                           reach, contact, slot, normals, g, active, frame)
                else:
                    outcome = visit(i, pos, radii, mobile, absent, lx, ly, rmax, fall_step,
                                    roll_step, eps, dirty, nx, ny, nz, hx, hy, hz, members,
                                    count, cell_of, slot_of, buf, rel, reach, contact, slot,
                                    normals, g, active)
                stuck[i] = outcome == VISIT_STUCK
                if outcome != VISIT_MOVED:
                    break
                moves += 1
                dirty[i] = True
                if not sequential or visits >= max_sweeps * n:
                    break
    stats[STAT_SWEEPS] = sweeps
    stats[STAT_VISITS] = visits
    stats[STAT_MOVES] = moves
    stats[STAT_STUCK] = stuck.sum()
    stats[STAT_LEFT] = dirty.sum()


# -------------------------------------------------------------------- domain decomposition
# Only prange: no other array expression of the domain cycle may run in parallel (a float
# reduction split between threads would round differently with their number).
_PRANGE_ONLY = {"comprehension": False, "reduction": False, "inplace_binop": False,
                "setitem": False, "numpy": False, "stencil": False, "fusion": False,
                "prange": True}
# Columns of the per-slab counters of shake_cycle_domains.
SLAB_ACCEPTED, SLAB_VISITS, SLAB_MOVES, SLAB_LISTED, SLAB_OVERFLOW, SLAB_REBUILD = range(6)
# Words (8 bytes) per row of a slab's small arrays: two cache lines of 64 bytes.
SLAB_PAD = 16


@njit(cache=True)
def slab_layout(lx, rmax, eps, mc_step, mc_bias, fall_step, roll_step):
    """Cell columns across x of a cycle's grid, and the fewest a slab may have.

    In one colour phase a grain moves at most ``travel`` (one MC trial or one settling
    visit) and reads the cells within ``reach`` of where it is (a settling visit's
    neighbours, or a new Verlet row, which joins the rows of its members); ``footprint``
    columns on either side of its slab hold all a slab's grains can read or write. Two
    slabs of a colour, one slab of the other colour apart, are then disjoint in all they
    touch when that slab is at least ``2 footprint`` columns wide.
    """
    cell = 2.0 * rmax * (1.0 + eps)
    nx, _, _, hx, _, _ = grid_shape(lx, lx, 0.0, cell)
    travel = max(mc_step, fall_step, 2.0 * roll_step)
    reach = max(cell + max(fall_step, 2.0 * roll_step),
                2.0 * rmax + verlet_skin(mc_step, mc_bias, rmax)[0])
    footprint = int(np.ceil(travel / hx)) + int(np.ceil(reach / hx))
    return nx, 2 * footprint


@njit(cache=True)
def list_slab(d, slab_of_column, wanted, stamp, sweep, nx, cell_of, order):
    """Grains of slab d (by their cells now) that are ``wanted`` and not yet visited in this
    sweep, in index order, into ``order``; returns how many."""
    m = 0
    for j in range(len(cell_of)):
        if wanted[j] and stamp[j] != sweep and slab_of_column[cell_of[j] % nx] == d:
            order[m] = j
            m += 1
    return m


@njit(cache=True)
def mc_slab(d, sweep, slab_of_column, pos, radii, mobile, absent, stamp, lx, ly, rmax,
            ceiling, mc_step, mc_bias, skin, limit, nx, ny, nz, hx, hy, hz, members, count, cell_of,
            slot_of, rows, row_count, anchor, order, stream, buf, gaps, counters):
    """One MC trial of every mobile grain of slab d not yet tried in this sweep, in random
    order (the slab's stream), tested on the Verlet rows as in :func:`shake_cycle`.

    When a row is full the slab tests its remaining trials on the cells (the same verdict)
    and flags SLAB_REBUILD: every row is then built anew after the phase.
    """
    m = list_slab(d, slab_of_column, mobile, stamp, sweep, nx, cell_of, order)
    shuffle(order, m, stream)
    rows_valid = True
    for s in range(m):
        i = order[s]
        stamp[i] = sweep
        tx = pos[i, 0] + mc_step * (2.0 * uniform(stream) - 1.0)
        ty = pos[i, 1] + mc_step * (2.0 * uniform(stream) - 1.0)
        tz = pos[i, 2] + mc_step * (2.0 * uniform(stream) - 1.0 - mc_bias)
        if tz < radii[i] or tz > ceiling:
            continue
        tx = wrap(tx, lx)
        ty = wrap(ty, ly)
        if rows_valid:
            free = is_free_in_row(i, tx, ty, tz, pos, radii, lx, ly, rows[i], row_count[i])
        else:
            w = radii[i] + rmax
            m_all = gather(tx, ty, w, tz - w, tz + w, nx, ny, nz, hx, hy, hz, members, count,
                           buf, i, absent)
            free = is_free_in_row(i, tx, ty, tz, pos, radii, lx, ly, buf, m_all)
        if not free:
            continue
        counters[SLAB_ACCEPTED] += 1
        pos[i, 0], pos[i, 1], pos[i, 2] = tx, ty, tz
        if not move_to_cell(i, pos, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of):
            counters[SLAB_OVERFLOW] = 1
            return
        if not rows_valid:
            continue
        dx = periodic(tx - anchor[i, 0], lx)
        dy = periodic(ty - anchor[i, 1], ly)
        dz = tz - anchor[i, 2]
        if dx * dx + dy * dy + dz * dz > limit * limit and not rebuild_row(
                i, pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny, nz, hx, hy, hz,
                members, count, buf, rows, row_count, anchor, gaps):
            rows_valid = False
            counters[SLAB_REBUILD] = 1


@njit(cache=True)
def build_slab_rows(d, slab_of_column, pos, radii, mobile, absent, stamp, lx, ly, rmax, skin,
                    nx, ny, nz, hx, hy, hz, members, count, cell_of, rows, row_count, anchor,
                    order, buf, gaps, counters):
    """Verlet rows of the mobile grains of slab d, built anew (SLAB_OVERFLOW when full)."""
    m = list_slab(d, slab_of_column, mobile, stamp, -2, nx, cell_of, order)
    for s in range(m):
        if not build_row(order[s], pos, radii, absent, lx, ly, rmax, skin, nx, ny, nz, hx, hy,
                         hz, members, count, buf, rows, row_count, anchor, gaps):
            counters[SLAB_OVERFLOW] = 1
            return


@njit(cache=True)
def settle_slab(d, sweep, slab_of_column, pos, radii, mobile, absent, dirty, stuck, stamp,
                lx, ly, rmax, fall_step, roll_step, eps, events, nx, ny, nz, hx, hy, hz, members,
                count, cell_of, slot_of, order, stream, buf, rel, reach, contact, slot,
                normals, g, active, frame, counters):
    """One settling visit of every unstable grain of slab d not yet visited in this sweep,
    in random order (the slab's stream)."""
    m = list_slab(d, slab_of_column, dirty, stamp, sweep, nx, cell_of, order)
    counters[SLAB_LISTED] = m
    shuffle(order, m, stream)
    for s in range(m):
        i = order[s]
        stamp[i] = sweep
        dirty[i] = False
        counters[SLAB_VISITS] += 1
        if events:
            outcome = visit_events(i, pos, radii, mobile, absent, lx, ly, rmax, fall_step,
                                   roll_step, eps, dirty, nx, ny, nz, hx, hy, hz, members,
                                   count, cell_of, slot_of, buf, rel, reach, contact, slot,
                                   normals, g, active, frame)
        else:
            outcome = visit(i, pos, radii, mobile, absent, lx, ly, rmax, fall_step, roll_step,
                            eps, dirty, nx, ny, nz, hx, hy, hz, members, count, cell_of,
                            slot_of, buf, rel, reach, contact, slot, normals, g, active)
        stuck[i] = outcome == VISIT_STUCK
        if outcome == VISIT_MOVED:
            counters[SLAB_MOVES] += 1
            dirty[i] = True


@njit(cache=True, parallel=_PRANGE_ONLY)
def shake_cycle_domains(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, mc_bias,
                        fall_step, roll_step, eps, events, max_sweeps, n_slabs, cell_capacity,
                        state, stats):
    """One cycle of the domain-decomposed chain on ``n_slabs`` (even) slabs of cell columns
    across x, at least :func:`slab_layout`'s fewest columns wide.

    The dilation is that of :func:`shake_cycle`; then every MC sweep and every collective
    settling sweep runs in two colour phases, the even slabs and then the odd ones. In a
    phase each slab of the colour takes the grains now in its cells (in index order), shuffles
    them with a stream of its own (drawn from ``state``, one per slab, at the start of the
    cycle) and visits each once: one MC trial, tested on the Verlet rows of
    :func:`shake_cycle`, or one settling visit of :func:`visit` (:func:`visit_events` with
    ``events``). A grain visited in the first phase
    of a sweep is not visited again in the second. Slabs of a colour touch disjoint grains
    and cells, so they run in parallel (numba prange) and the result does not depend on the
    number of threads.
    """
    n = len(radii)
    for s in range(len(stats)):
        stats[s] = 0.0
    (ok, rmax, ceiling, _, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of, buf,
     absent) = dilate(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, fall_step,
                      roll_step, eps, cell_capacity)
    if not ok:
        stats[STAT_OVERFLOW] = 1.0
        return
    slab_of_column = np.empty(nx, np.int64)
    for ix in range(nx):
        slab_of_column[ix] = ix * n_slabs // nx
    # Each slab's scratch, stream and counters in rows of their own, the small ones padded
    # to SLAB_PAD words: slabs that share a cache line slow each other down (a random
    # stream is written at every draw), by 3x in the MC phase before the padding.
    streams = np.empty((n_slabs, SLAB_PAD), np.uint64)
    for d in range(n_slabs):
        streams[d, 0] = next_u64(state)
    orders = np.empty((n_slabs, n), np.int64)
    bufs = np.empty((n_slabs, len(buf)), np.int32)
    rels = np.empty((n_slabs, len(buf), 3))
    reaches = np.empty((n_slabs, len(buf)))
    contacts = np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD), np.int64)
    slots = np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD), np.int64)
    normals = np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD, 3))
    gs = np.empty((n_slabs, SLAB_PAD))
    actives = np.empty((n_slabs, SLAB_PAD), np.int64)
    frames = np.empty((n_slabs, SLAB_PAD, 3))
    counters = np.zeros((n_slabs, SLAB_PAD), np.int64)
    stamp = np.empty(n, np.int64)
    for i in range(n):
        stamp[i] = -1
    half = n_slabs // 2
    # The MC phase's Verlet rows, those of :func:`shake_cycle`. A row may still name a grain
    # that has gone far since it was built (rows only grow between rebuilds); if that grain
    # is moving in another slab as it is read, it is beyond reach whichever of its positions
    # is read, so the verdict of every trial is that of the serial test.
    skin, limit = verlet_skin(mc_step, mc_bias, rmax)
    width = row_width(radii, rmax, skin)
    rows = np.empty((n if mc_sweeps > 0 else 0, width), np.int32)
    row_count = np.zeros(n, np.int32)
    anchor = np.empty((n, 3))
    gaps = np.empty((n_slabs, width + SLAB_PAD))
    rebuild = mc_sweeps > 0
    for sweep in range(mc_sweeps):
        for colour in range(2):
            if rebuild:  # positions do not change while rows are built: every slab at once
                for d in prange(n_slabs):
                    build_slab_rows(d, slab_of_column, pos, radii, mobile, absent, stamp, lx,
                                    ly, rmax, skin, nx, ny, nz, hx, hy, hz, members, count,
                                    cell_of, rows, row_count, anchor, orders[d], bufs[d],
                                    gaps[d], counters[d])
                rebuild = False
            for t in prange(half):
                d = 2 * t + colour
                mc_slab(d, sweep, slab_of_column, pos, radii, mobile, absent, stamp, lx, ly,
                        rmax, ceiling, mc_step, mc_bias, skin, limit, nx, ny, nz, hx, hy, hz,
                        members, count, cell_of, slot_of, rows, row_count, anchor, orders[d],
                        streams[d], bufs[d], gaps[d], counters[d])
            for d in range(n_slabs):
                if counters[d, SLAB_OVERFLOW]:
                    stats[STAT_OVERFLOW] = 1.0
                    return
                if counters[d, SLAB_REBUILD]:
                    counters[d, SLAB_REBUILD] = 0
                    rebuild = True

    dirty = mobile.copy()
    stuck = np.zeros(n, np.bool_)
    sweeps = 0
    while sweeps < max_sweeps:
        sweep = mc_sweeps + sweeps
        listed = 0
        for colour in range(2):
            for t in prange(half):
                d = 2 * t + colour
                settle_slab(d, sweep, slab_of_column, pos, radii, mobile, absent, dirty, stuck,
                            stamp, lx, ly, rmax, fall_step, roll_step, eps, events, nx, ny,
                            nz, hx, hy, hz, members, count, cell_of, slot_of, orders[d],
                            streams[d], bufs[d], rels[d], reaches[d], contacts[d], slots[d],
                            normals[d], gs[d], actives[d], frames[d], counters[d])
            for d in range(colour, n_slabs, 2):
                listed += counters[d, SLAB_LISTED]
        if listed == 0:
            break
        sweeps += 1
    accepted = visits = moves = 0
    for d in range(n_slabs):
        accepted += counters[d, SLAB_ACCEPTED]
        visits += counters[d, SLAB_VISITS]
        moves += counters[d, SLAB_MOVES]
    stats[STAT_MC_ACCEPTED] = accepted
    stats[STAT_SWEEPS] = sweeps
    stats[STAT_VISITS] = visits
    stats[STAT_MOVES] = moves
    stats[STAT_STUCK] = stuck.sum()
    stats[STAT_LEFT] = dirty.sum()


# ------------------------------------------------------------------------------ base layer
@njit(cache=True)
def random_base(lx, ly, diameter, attempts, state):
    """Random sequential addition of discs of the given diameter, periodic in x and y."""
    nx = max(1, int(lx / diameter))
    ny = max(1, int(ly / diameter))
    hx, hy = lx / nx, ly / ny
    capacity = int((hx + diameter) * (hy + diameter) / (0.78 * diameter * diameter)) + 4
    members = np.empty((nx * ny, capacity), np.int64)
    count = np.zeros(nx * ny, np.int64)
    xy = np.empty((int(lx * ly / (0.78 * diameter * diameter)) + 4, 2))
    n = 0
    d2 = diameter * diameter
    for _ in range(attempts):
        x = uniform(state) * lx
        y = uniform(state) * ly
        ix, iy = min(int(x / hx), nx - 1), min(int(y / hy), ny - 1)
        free = True
        for a in range(iy - 1, iy + 2):
            for b in range(ix - 1, ix + 2):
                c = (a % ny) * nx + b % nx
                for s in range(count[c]):
                    j = members[c, s]
                    dx = periodic(xy[j, 0] - x, lx)
                    dy = periodic(xy[j, 1] - y, ly)
                    if dx * dx + dy * dy < d2:
                        free = False
            if not free:
                break
        if free:
            c = iy * nx + ix
            members[c, count[c]] = n
            count[c] += 1
            xy[n, 0] = x
            xy[n, 1] = y
            n += 1
    return xy[:n].copy()
