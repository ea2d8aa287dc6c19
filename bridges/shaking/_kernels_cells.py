"""Cells and rows of the shaking kernels: the cell list of a cycle and the MC phase's Verlet
rows.

A cycle's cell list is a :data:`Cells` bundle: the fields of its :data:`Grid` (the periodic
box, the largest radius, which sets the cell size and every search width, the ceiling no grain
rises above, the grid's shape and cell sides) and the lists themselves: ``members`` (cells,
capacity) int32 and ``count`` (cells,) int32, with ``cell_of`` and ``slot_of`` (N,) int32 where
each grain is listed. The Verlet rows are a :data:`Verlet` bundle of the same kind.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

# Verlet skin of the MC phase beyond the longest trial move, in largest diameters: a wider
# one means fewer row rebuilds but longer rows. Any value gives the same result; with rows
# rebuilt grain by grain, 0.25, 0.35 and 0.5 cost the same within noise (MC phase at the
# calibrated settings of phi 0.58-0.62, N = 1630).
MC_SKIN = 0.5

# The grid of a cycle's cell list, its scalars (:func:`grid_of`): a hot helper that needs no
# list takes this alone, since every array of a bundle passed to an inlined helper costs
# reference counting at each call (the MC phase ran a third slower with Cells in its place).
Grid = namedtuple("Grid", ["lx", "ly", "rmax", "ceiling", "nx", "ny", "nz", "hx", "hy", "hz"])
Cells = namedtuple("Cells", [*Grid._fields, "members", "count", "cell_of", "slot_of"])
# The rows of the MC phase: ``members`` (N, width) int32 and ``count`` (N,) int32 of each
# grain's row, ``anchor`` (N, 3) where it was built; the skin and the rebuild distance.
Verlet = namedtuple("Verlet", ["skin", "limit", "members", "count", "anchor"])


@njit(cache=True, no_cpython_wrapper=True)
def periodic(dx, length):
    """Minimum image of a difference of two coordinates wrapped into [0, length)."""
    if dx > 0.5 * length:
        return dx - length
    if dx < -0.5 * length:
        return dx + length
    return dx


@njit(cache=True, no_cpython_wrapper=True)
def wrap(x, length):
    if x < 0.0:
        x += length
    elif x >= length:
        x -= length
    return x


# ------------------------------------------------------------------------------- cell grid
@njit(cache=True, no_cpython_wrapper=True)
def grid_shape(lx, ly, ztop, cell):
    nx = max(1, int(lx / cell))
    ny = max(1, int(ly / cell))
    nz = max(1, int(ztop / cell) + 1)
    return nx, ny, nz, lx / nx, ly / ny, cell


@njit(cache=True, no_cpython_wrapper=True)
def empty_cells(lx, ly, rmax, ceiling, eps, n, cell_capacity):
    """The empty cell list of a cycle for n grains: cubes of side 2 rmax (1 + eps) up to
    ``ceiling + rmax``, each with room for ``cell_capacity`` grains."""
    cell = 2.0 * rmax * (1.0 + eps)
    nx, ny, nz, hx, hy, hz = grid_shape(lx, ly, ceiling + rmax, cell)
    return Cells(lx, ly, rmax, ceiling, nx, ny, nz, hx, hy, hz,
                 np.empty((nx * ny * nz, cell_capacity), np.int32),
                 np.zeros(nx * ny * nz, np.int32), np.empty(n, np.int32), np.empty(n, np.int32))


@njit(cache=True, no_cpython_wrapper=True)
def grid_of(cells):
    """The :data:`Grid` of ``cells``."""
    return Grid(cells.lx, cells.ly, cells.rmax, cells.ceiling, cells.nx, cells.ny, cells.nz,
                cells.hx, cells.hy, cells.hz)


@njit(cache=True, no_cpython_wrapper=True)
def cell_of_point(x, y, z, grid):
    ix = min(int(x / grid.hx), grid.nx - 1)
    iy = min(int(y / grid.hy), grid.ny - 1)
    iz = min(max(int(z / grid.hz), 0), grid.nz - 1)
    return (iz * grid.ny + iy) * grid.nx + ix


@njit(cache=True, inline="always")
def cell_insert(i, c, cells):
    """List grain i in cell c; False when the cell is full."""
    k = cells.count[c]
    if k == cells.members.shape[1]:
        return False
    cells.members[c, k] = i
    cells.count[c] = k + 1
    cells.cell_of[i] = c
    cells.slot_of[i] = k
    return True


@njit(cache=True, inline="always")
def cell_remove(i, cells):
    c = cells.cell_of[i]
    last = cells.count[c] - 1
    k = cells.slot_of[i]
    moved = cells.members[c, last]
    cells.members[c, k] = moved
    cells.slot_of[moved] = k
    cells.count[c] = last


@njit(cache=True, no_cpython_wrapper=True)
def fill_cells(pos, cells):
    """List every grain in the cell of its centre; False on overflow."""
    for i in range(len(cells.cell_of)):
        c = cell_of_point(pos[i, 0], pos[i, 1], pos[i, 2], grid_of(cells))
        if not cell_insert(i, c, cells):
            return False
    return True


@njit(cache=True, inline="always")
def move_to_cell(i, pos, cells):
    """List grain i in the cell of its centre now; False on overflow."""
    c = cell_of_point(pos[i, 0], pos[i, 1], pos[i, 2], grid_of(cells))
    if c == cells.cell_of[i]:
        return True
    cell_remove(i, cells)
    return cell_insert(i, c, cells)


@njit(cache=True, no_cpython_wrapper=True)
def periodic_range(x, w, h, n):
    """Cells (before wrapping) of a periodic axis overlapping [x - w, x + w], none twice."""
    i0, i1 = int(np.floor((x - w) / h)), int(np.floor((x + w) / h))
    if i1 - i0 + 1 >= n:
        return 0, n - 1
    return i0, i1


@njit(cache=True, no_cpython_wrapper=True)
def unwrap_cell(a, n):
    # a lies within one period of [0, n): cheaper than an integer modulo in the inner loop.
    if a < 0:
        return a + n
    if a >= n:
        return a - n
    return a


@njit(cache=True, no_cpython_wrapper=True)
def cell_ranges(x, y, w, z_lo, z_hi, grid):
    """Cell index ranges (x, y before wrapping) overlapping [x - w, x + w] x [y - w, y + w]
    x [z_lo, z_hi]."""
    ix0, ix1 = periodic_range(x, w, grid.hx, grid.nx)
    iy0, iy1 = periodic_range(y, w, grid.hy, grid.ny)
    # Grains above the grid sit in its top layer of cells.
    iz0 = min(max(int(np.floor(z_lo / grid.hz)), 0), grid.nz - 1)
    iz1 = min(max(int(np.floor(z_hi / grid.hz)), 0), grid.nz - 1)
    return ix0, ix1, iy0, iy1, iz0, iz1


@njit(cache=True, inline="always")
def gather(x, y, w, z_lo, z_hi, grid, members, count, out, skip, absent):
    """Grains in the cells (of ``grid``, lists ``members`` and ``count``) overlapping
    [x - w, x + w] x [y - w, y + w] x [z_lo, z_hi], but grain ``skip`` (the one looking) and
    those flagged ``absent``, into ``out``; how many."""
    ix0, ix1, iy0, iy1, iz0, iz1 = cell_ranges(x, y, w, z_lo, z_hi, grid)
    nx, ny = grid.nx, grid.ny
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


@njit(cache=True, no_cpython_wrapper=True)
def offset(pos, j, x, y, z, lx, ly):
    """Minimum-image vector from the point (x, y, z) to grain j."""
    return periodic(pos[j, 0] - x, lx), periodic(pos[j, 1] - y, ly), pos[j, 2] - z


@njit(cache=True, no_cpython_wrapper=True)
def squared_distance(pos, j, x, y, z, lx, ly):
    """Squared minimum-image distance from grain j to the point (x, y, z)."""
    cx, cy, cz = offset(pos, j, x, y, z, lx, ly)
    return cx * cx + cy * cy + cz * cz


# ------------------------------------------------------------------------------ Verlet rows
@njit(cache=True, no_cpython_wrapper=True)
def verlet_skin(mc_step, mc_bias, rmax):
    """(skin, rebuild distance) of the MC phase's Verlet rows (see :func:`new_verlet`)."""
    trial_length = mc_step * np.sqrt(2.0 + (1.0 + mc_bias) ** 2)
    skin = trial_length + MC_SKIN * 2.0 * rmax
    return skin, (skin - trial_length) / 3.0


@njit(cache=True, no_cpython_wrapper=True)
def row_width(radii, rmax, skin):
    """Room in a Verlet row: a packing bound on the grains within r_i + r_j + skin."""
    rmin = radii.min()
    return int(0.7405 * ((2.0 * rmax + skin + rmin) / rmin) ** 3) + 2


@njit(cache=True, no_cpython_wrapper=True)
def new_verlet(radii, rmax, mc):
    """Empty Verlet rows for the MC phase of ``mc`` (none without MC sweeps).

    Overlaps are tested against the rows, each rebuilt when its grain has moved ``limit``
    from where it was built (and the grain then added to the rows of its new neighbours). A
    grain j missing from the row of i was at least r_i + r_j + skin from i when the later of
    their two rows was built (a new row joins the rows of its members); since then one has
    moved at most ``limit`` and the other at most 2 ``limit`` (``limit`` from its anchor,
    which was within ``limit`` of where it was then), so with 3 ``limit`` + ``trial_length``
    = skin no trial move of i (at most ``trial_length`` long) overlaps j. Rows only ever
    hold more grains than needed: the same result as any other skin.
    """
    n = len(radii)
    skin, limit = verlet_skin(mc.mc_step, mc.mc_bias, rmax)
    width = row_width(radii, rmax, skin)
    return Verlet(skin, limit, np.empty((n if mc.mc_sweeps > 0 else 0, width), np.int32),
                  np.zeros(n, np.int32), np.empty((n, 3)))


@njit(cache=True, no_cpython_wrapper=True)
def build_row(i, pos, radii, absent, cells, verlet, buf, gaps):
    """Verlet row of grain i: the grains within r_i + r_j + skin; False on overflow.

    The row is sorted nearest first (by d^2 - (r_i + r_j)^2), so that a rejected trial move
    meets the grain it overlaps early (an overlap test is an "any", whatever the order).
    The anchor keeps the position it was built at; ``buf`` is scratch for :func:`gather`,
    ``gaps`` (row width,) scratch of the sort.
    """
    rows, anchor, skin = verlet.members, verlet.anchor, verlet.skin
    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
    anchor[i, 0], anchor[i, 1], anchor[i, 2] = x, y, z
    w = radii[i] + cells.rmax + skin
    m_all = gather(x, y, w, z - w, z + w, grid_of(cells), cells.members, cells.count, buf, i,
                   absent)
    k = 0
    for s in range(m_all):
        j = buf[s]
        rsum = radii[i] + radii[j]
        d2 = squared_distance(pos, j, x, y, z, cells.lx, cells.ly)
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
    verlet.count[i] = k
    return True


@njit(cache=True, no_cpython_wrapper=True)
def build_rows(pos, radii, mobile, absent, cells, verlet, buf, gaps):
    """:func:`build_row` for every mobile grain (fixed ones get empty rows)."""
    for i in range(len(radii)):
        verlet.count[i] = 0
        if mobile[i] and not build_row(i, pos, radii, absent, cells, verlet, buf, gaps):
            return False
    return True


@njit(cache=True, no_cpython_wrapper=True)
def rebuild_row(i, pos, radii, mobile, absent, cells, verlet, buf, gaps):
    """New row of grain i (:func:`build_row`), and i added to the rows of its members that
    lack it; False when a row is full (the caller then rebuilds them all)."""
    if not build_row(i, pos, radii, absent, cells, verlet, buf, gaps):
        return False
    rows, row_count = verlet.members, verlet.count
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
def moved_beyond_row(i, pos, grid, anchor, limit):
    """Whether grain i has gone farther than ``limit`` from its row's ``anchor``."""
    dx = periodic(pos[i, 0] - anchor[i, 0], grid.lx)
    dy = periodic(pos[i, 1] - anchor[i, 1], grid.ly)
    dz = pos[i, 2] - anchor[i, 2]
    return dx * dx + dy * dy + dz * dz > limit * limit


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
