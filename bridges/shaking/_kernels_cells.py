"""Cells and rows of the shaking kernels: the cell grid of a cycle and the MC phase's Verlet rows.

The grid covers the box (periodic in x and y) up to the cycle's ceiling in cells at least one
contact diameter wide. Its cell list is the bundle ``cells = (members, count, cell_of,
slot_of)``: the grains of each cell (``members`` (cells, capacity) int32, ``count`` of each),
and each grain's cell and slot there; its shape is the bundle ``grid = (nx, ny, nz, hx, hy,
hz)``, cells per axis and their sides. The bundles travel between the phases; the helpers
here, called in the phases' inner loops, take their parts as plain arrays and numbers, which
the compiler keeps free of reference counting (a bundle of arrays passed into an inlined
helper is counted at each call).

A Verlet row of grain i lists the grains within r_i + r_j + skin, nearest first
(:func:`build_row`); the MC phase (:mod:`bridges.shaking._kernels_mc`) tests its trial moves
on them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Verlet skin of the MC phase beyond the longest trial move, in largest diameters: a wider
# one means fewer row rebuilds but longer rows. Any value gives the same result; with rows
# rebuilt grain by grain, 0.25, 0.35 and 0.5 cost the same within noise (MC phase at the
# calibrated settings of phi 0.58-0.62, N = 1630).
MC_SKIN = 0.5


# ------------------------------------------------------------------------------- cell grid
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


@njit(cache=True, inline="always")
def move_to_cell(i, pos, nx, ny, nz, hx, hy, hz, members, count, cell_of, slot_of):
    c = cell_of_point(pos[i, 0], pos[i, 1], pos[i, 2], nx, ny, nz, hx, hy, hz)
    if c == cell_of[i]:
        return True
    cell_remove(i, members, count, cell_of, slot_of)
    return cell_insert(i, c, members, count, cell_of, slot_of)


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


# ----------------------------------------------------------------------------- Verlet rows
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
