"""The MC phase of the shaking kernels: random trial moves of every mobile grain, sweep by sweep.

A trial moves a grain by a uniform step in a cube (biased downwards by ``mc_bias``) and is
accepted when the grain then overlaps no other, tested on its Verlet row. The rows, built
with a skin beyond the longest trial, are rebuilt grain by grain once a grain has moved
``limit`` from where its row was built, and the grain is then added to the rows of its new
neighbours. A grain j missing from the row of i was at least r_i + r_j + skin from i when the
later of their two rows was built (a new row joins the rows of its members); since then one
has moved at most ``limit`` and the other at most 2 ``limit`` (``limit`` from its anchor,
which was within ``limit`` of where it was then), so with 3 ``limit`` + ``trial_length`` =
skin no trial move of i (at most ``trial_length`` long) overlaps j. Rows only ever hold more
grains than needed: the same result as any other skin.

The phases take the cell list and grid as bundles (:mod:`bridges.shaking._kernels_cells`),
the Verlet rows as ``verlet = (rows, row_count, anchor)``, and open them into plain arrays
before their loops.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from bridges.shaking._kernels_cells import (
    build_row,
    build_rows,
    gather,
    is_free_in_row,
    move_to_cell,
    periodic,
    rebuild_row,
    row_width,
    verlet_skin,
    wrap,
)
from bridges.shaking._kernels_random import shuffle, uniform
from bridges.shaking._kernels_slabs import (
    PRANGE_ONLY,
    SLAB_ACCEPTED,
    SLAB_OVERFLOW,
    SLAB_PAD,
    SLAB_REBUILD,
    list_slab,
)


@njit(cache=True)
def new_verlet(n, radii, rmax, mc_sweeps, mc_step, mc_bias):
    """Empty Verlet rows of the MC phase for n grains (none without MC sweeps): ``(verlet,
    skin, limit)``, the rows' bundle, their skin and rebuild distance."""
    skin, limit = verlet_skin(mc_step, mc_bias, rmax)
    width = row_width(radii, rmax, skin)
    verlet = (np.empty((n if mc_sweeps > 0 else 0, width), np.int32), np.zeros(n, np.int32),
              np.empty((n, 3)))
    return verlet, skin, limit


@njit(cache=True)
def mc_phase(pos, radii, mobile, absent, lx, ly, rmax, ceiling, mc_sweeps, mc_step, mc_bias,
             grid, cells, buf, order, state):
    """``mc_sweeps`` sweeps of one trial per mobile grain, in a random order each (from
    ``state``), with ``order`` (n_mobile,) as scratch: ``(ok, accepted)``, ok False on cell
    overflow."""
    nx, ny, nz, hx, hy, hz = grid
    members, count, cell_of, slot_of = cells
    n = len(radii)
    (rows, row_count, anchor), skin, limit = new_verlet(n, radii, rmax, mc_sweeps, mc_step,
                                                        mc_bias)
    gaps = np.empty(rows.shape[1])
    if mc_sweeps > 0 and not build_rows(pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny,
                                        nz, hx, hy, hz, members, count, buf, rows, row_count,
                                        anchor, gaps):
        return False, 0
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
                return False, accepted
            dx = periodic(tx - anchor[i, 0], lx)
            dy = periodic(ty - anchor[i, 1], ly)
            dz = tz - anchor[i, 2]
            if dx * dx + dy * dy + dz * dz > limit * limit and not (
                    rebuild_row(i, pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny, nz,
                                hx, hy, hz, members, count, buf, rows, row_count, anchor, gaps)
                    or build_rows(pos, radii, mobile, absent, lx, ly, rmax, skin, nx, ny, nz,
                                  hx, hy, hz, members, count, buf, rows, row_count, anchor,
                                  gaps)):
                return False, accepted
    return True, accepted


# -------------------------------------------------------------------- domain decomposition
@njit(cache=True)
def mc_slab(d, sweep, pos, radii, mobile, absent, lx, ly, rmax, ceiling, mc_step, mc_bias,
            skin, limit, grid, cells, verlet, slabs, buf, gaps):
    """One MC trial of every mobile grain of slab d not yet tried in this sweep, in random
    order (the slab's stream), tested on the Verlet rows as in :func:`mc_phase`.

    When a row is full the slab tests its remaining trials on the cells (the same verdict)
    and flags SLAB_REBUILD: every row is then built anew after the phase.
    """
    nx, ny, nz, hx, hy, hz = grid
    members, count, cell_of, slot_of = cells
    rows, row_count, anchor = verlet
    slab_of_column, streams, orders, stamp, slab_counters = slabs
    order, stream, counters = orders[d], streams[d], slab_counters[d]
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
def build_slab_rows(d, pos, radii, mobile, absent, lx, ly, rmax, skin, grid, cells, verlet,
                    slabs, buf, gaps):
    """Verlet rows of the mobile grains of slab d, built anew (SLAB_OVERFLOW when full)."""
    nx, ny, nz, hx, hy, hz = grid
    members, count, cell_of, _ = cells
    rows, row_count, anchor = verlet
    slab_of_column, _, orders, stamp, counters = slabs
    order = orders[d]
    m = list_slab(d, slab_of_column, mobile, stamp, -2, nx, cell_of, order)
    for s in range(m):
        if not build_row(order[s], pos, radii, absent, lx, ly, rmax, skin, nx, ny, nz, hx, hy,
                         hz, members, count, buf, rows, row_count, anchor, gaps):
            counters[d, SLAB_OVERFLOW] = 1
            return


@njit(cache=True, parallel=PRANGE_ONLY)
def mc_phase_slabs(pos, radii, mobile, absent, lx, ly, rmax, ceiling, mc_sweeps, mc_step,
                   mc_bias, grid, cells, slabs, bufs):
    """The MC phase of the domain-decomposed cycle: every sweep in two colour phases of
    :func:`mc_slab` in the slabs of a colour at once, on the Verlet rows of
    :func:`mc_phase`, built anew in every slab at once whenever one flagged SLAB_REBUILD;
    ``bufs`` (n_slabs, width) the slabs' gather scratch. False on cell overflow.

    A row may still name a grain that has gone far since it was built (rows only grow
    between rebuilds); if that grain is moving in another slab as it is read, it is beyond
    reach whichever of its positions is read, so the verdict of every trial is that of the
    serial test.
    """
    counters = slabs[4]
    n_slabs = len(counters)
    half = n_slabs // 2
    verlet, skin, limit = new_verlet(len(radii), radii, rmax, mc_sweeps, mc_step, mc_bias)
    gaps = np.empty((n_slabs, verlet[0].shape[1] + SLAB_PAD))
    rebuild = mc_sweeps > 0
    for sweep in range(mc_sweeps):
        for colour in range(2):
            if rebuild:  # positions do not change while rows are built: every slab at once
                for d in prange(n_slabs):
                    build_slab_rows(d, pos, radii, mobile, absent, lx, ly, rmax, skin, grid,
                                    cells, verlet, slabs, bufs[d], gaps[d])
                rebuild = False
            for t in prange(half):
                d = 2 * t + colour
                mc_slab(d, sweep, pos, radii, mobile, absent, lx, ly, rmax, ceiling, mc_step,
                        mc_bias, skin, limit, grid, cells, verlet, slabs, bufs[d], gaps[d])
            for d in range(n_slabs):
                if counters[d, SLAB_OVERFLOW]:
                    return False
                if counters[d, SLAB_REBUILD]:
                    counters[d, SLAB_REBUILD] = 0
                    rebuild = True
    return True
