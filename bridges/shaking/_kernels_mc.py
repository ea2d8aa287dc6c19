"""The random MC phase of the shaking kernels: trial moves tested on Verlet rows.

Each sweep visits the mobile grains in random order; a trial move ``mc_step * (u_x, u_y,
u_z - mc_bias)``, ``u ~ U(-1, 1)^3``, is accepted when it overlaps no grain and keeps the
grain between the floor and the ceiling of the cycle's cell list (a
:data:`~bridges.shaking._kernels_cells.Cells` bundle). Overlaps are tested against the
grains' Verlet rows (:func:`~bridges.shaking._kernels_cells.new_verlet`). The MC parameters
are a :data:`bridges.shaking._kernels.MCMoves` bundle.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from bridges.shaking._kernels_cells import (
    build_row,
    build_rows,
    gather,
    grid_of,
    is_free_in_row,
    move_to_cell,
    moved_beyond_row,
    new_verlet,
    rebuild_row,
    wrap,
)
from bridges.shaking._kernels_random import shuffle, uniform
from bridges.shaking._kernels_slabs import (
    PRANGE_ONLY,
    SLAB_ACCEPTED,
    SLAB_OVERFLOW,
    SLAB_REBUILD,
    list_slab,
)


@njit(cache=True, inline="always")
def trial_move(i, pos, radii, mc, grid, state):
    """Grain i's trial position, drawn from ``state``: ``(inside, x, y, z)``, inside False
    (and x, y not wrapped) when it would leave the space between floor and ceiling."""
    mc_step = mc.mc_step
    tx = pos[i, 0] + mc_step * (2.0 * uniform(state) - 1.0)
    ty = pos[i, 1] + mc_step * (2.0 * uniform(state) - 1.0)
    tz = pos[i, 2] + mc_step * (2.0 * uniform(state) - 1.0 - mc.mc_bias)
    if tz < radii[i] or tz > grid.ceiling:
        return False, tx, ty, tz
    return True, wrap(tx, grid.lx), wrap(ty, grid.ly), tz


@njit(cache=True, no_cpython_wrapper=True)
def mc_phase(pos, radii, mobile, absent, n_mobile, mc, cells, buf, state):
    """The MC phase of a cycle, ``mc_sweeps`` sweeps: the number of accepted moves, or -1
    on cell overflow. ``buf`` is scratch for :func:`gather`."""
    if mc.mc_sweeps == 0:
        return 0
    n = len(radii)
    grid = grid_of(cells)
    verlet = new_verlet(radii, grid.rmax, mc)
    gaps = np.empty(verlet.members.shape[1])
    if not build_rows(pos, radii, mobile, absent, cells, verlet, buf, gaps):
        return -1
    order = np.empty(n_mobile, np.int64)
    accepted = 0
    for _ in range(mc.mc_sweeps):
        m = 0
        for i in range(n):
            if mobile[i]:
                order[m] = i
                m += 1
        shuffle(order, m, state)
        for s in range(m):
            i = order[s]
            inside, tx, ty, tz = trial_move(i, pos, radii, mc, grid, state)
            if not inside or not is_free_in_row(i, tx, ty, tz, pos, radii, grid.lx, grid.ly,
                                                verlet.members[i], verlet.count[i]):
                continue
            accepted += 1
            pos[i, 0], pos[i, 1], pos[i, 2] = tx, ty, tz
            if not move_to_cell(i, pos, cells):
                return -1
            if moved_beyond_row(i, pos, grid, verlet.anchor, verlet.limit) and not (
                    rebuild_row(i, pos, radii, mobile, absent, cells, verlet, buf, gaps)
                    or build_rows(pos, radii, mobile, absent, cells, verlet, buf, gaps)):
                return -1
    return accepted


@njit(cache=True, no_cpython_wrapper=True)
def mc_slab(d, sweep, slabs, pos, radii, mobile, absent, mc, cells, verlet):
    """One MC trial of every mobile grain of slab d not yet tried in this sweep, in random
    order (the slab's stream), tested on the Verlet rows as in :func:`mc_phase`.

    When a row is full the slab tests its remaining trials on the cells (the same verdict)
    and flags SLAB_REBUILD: every row is then built anew after the phase.
    """
    order, counters, stream = slabs.orders[d], slabs.counters[d], slabs.streams[d]
    buf, gaps = slabs.bufs[d], slabs.gaps[d]
    grid = grid_of(cells)
    m = list_slab(d, sweep, slabs, mobile, cells)
    shuffle(order, m, stream)
    rows_valid = True
    for s in range(m):
        i = order[s]
        slabs.stamp[i] = sweep
        inside, tx, ty, tz = trial_move(i, pos, radii, mc, grid, stream)
        if not inside:
            continue
        if rows_valid:
            free = is_free_in_row(i, tx, ty, tz, pos, radii, grid.lx, grid.ly,
                                  verlet.members[i], verlet.count[i])
        else:
            w = radii[i] + grid.rmax
            m_all = gather(tx, ty, w, tz - w, tz + w, grid, cells.members, cells.count, buf, i,
                           absent)
            free = is_free_in_row(i, tx, ty, tz, pos, radii, grid.lx, grid.ly, buf, m_all)
        if not free:
            continue
        counters[SLAB_ACCEPTED] += 1
        pos[i, 0], pos[i, 1], pos[i, 2] = tx, ty, tz
        if not move_to_cell(i, pos, cells):
            counters[SLAB_OVERFLOW] = 1
            return
        if not rows_valid:
            continue
        if moved_beyond_row(i, pos, grid, verlet.anchor, verlet.limit) and not rebuild_row(
                i, pos, radii, mobile, absent, cells, verlet, buf, gaps):
            rows_valid = False
            counters[SLAB_REBUILD] = 1


@njit(cache=True, no_cpython_wrapper=True)
def build_slab_rows(d, slabs, pos, radii, mobile, absent, cells, verlet):
    """Verlet rows of the mobile grains of slab d, built anew (SLAB_OVERFLOW when full)."""
    m = list_slab(d, -2, slabs, mobile, cells)
    order = slabs.orders[d]
    for s in range(m):
        if not build_row(order[s], pos, radii, absent, cells, verlet, slabs.bufs[d],
                         slabs.gaps[d]):
            slabs.counters[d, SLAB_OVERFLOW] = 1
            return


@njit(cache=True, parallel=PRANGE_ONLY)
def mc_phase_slabs(slabs, pos, radii, mobile, absent, mc, cells, verlet):
    """The MC phase of the domain-decomposed cycle, ``mc_sweeps`` sweeps of two colour
    phases (:func:`mc_slab` in every slab of the colour at once); False on cell overflow.

    A row may still name a grain that has gone far since it was built (rows only grow
    between rebuilds); if that grain is moving in another slab as it is read, it is beyond
    reach whichever of its positions is read, so the verdict of every trial is that of the
    serial test.
    """
    n_slabs = len(slabs.orders)
    counters = slabs.counters
    rebuild = mc.mc_sweeps > 0
    for sweep in range(mc.mc_sweeps):
        for colour in range(2):
            if rebuild:  # positions do not change while rows are built: every slab at once
                for d in prange(n_slabs):
                    build_slab_rows(d, slabs, pos, radii, mobile, absent, cells, verlet)
                rebuild = False
            for t in prange(n_slabs // 2):
                mc_slab(2 * t + colour, sweep, slabs, pos, radii, mobile, absent, mc, cells,
                        verlet)
            for d in range(n_slabs):
                if counters[d, SLAB_OVERFLOW]:
                    return False
                if counters[d, SLAB_REBUILD]:
                    counters[d, SLAB_REBUILD] = 0
                    rebuild = True
    return True
