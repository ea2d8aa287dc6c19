"""Numba kernels of the shaking simulation (private: inputs are validated by simulate.py).

A cycle is :func:`shake_cycle` (serial) or :func:`shake_cycle_domains` (on slabs, over the
numba threads): the dilation (:func:`dilate`), the MC phase
(:mod:`~bridges.shaking._kernels_mc`) and the settling (:mod:`~bridges.shaking._kernels_settle`),
on the cycle's cell list (:mod:`~bridges.shaking._kernels_cells`), with the cone test and
descent paths of :mod:`~bridges.shaking._kernels_descent`, the slabs of
:mod:`~bridges.shaking._kernels_slabs` and random numbers from
:mod:`~bridges.shaking._kernels_random`. :func:`random_base` lays the base of a new packing.

The two cycles and the base take plain C-contiguous arrays of fixed dtype: positions (N, 3)
float64 (changed in place), radii (N,) float64, mobile (N,) bool, a random state (1,) uint64
(changed in place) and a stats (N_STATS,) float64 output. Between the phases the cell list,
the Verlet rows and the scratch travel as a few bundles (tuples of arrays), which each phase
opens into plain arrays before its loops. :mod:`bridges._reference.shaking` implements the
same operations in plain NumPy without cell lists; the tests check one against the other.
"""

from __future__ import annotations

import sys

import numpy as np
from numba import njit

from bridges._engine import key_caches_to_sources
from bridges.shaking import (
    _kernels_cells,
    _kernels_descent,
    _kernels_mc,
    _kernels_random,
    _kernels_settle,
    _kernels_slabs,
)
from bridges.shaking._kernels_cells import (
    cell_insert,
    cell_of_point,
    grid_shape,
    lift,
    periodic,
)
from bridges.shaking._kernels_mc import mc_phase, mc_phase_slabs
from bridges.shaking._kernels_random import uniform
from bridges.shaking._kernels_settle import new_scratch, settle, settle_slabs
from bridges.shaking._kernels_slabs import (
    SLAB_ACCEPTED,
    SLAB_MOVES,
    SLAB_VISITS,
    new_slab_scratch,
    new_slabs,
)

# Layout of the stats array filled by shake_cycle (STUCK: unstable grains that could not
# move at their last visit; LEFT: grains still to settle when max_sweeps ran out).
STAT_MC_ACCEPTED, STAT_SWEEPS, STAT_VISITS, STAT_MOVES, STAT_STUCK, STAT_LEFT, STAT_OVERFLOW = (
    range(7)
)
N_STATS = 7


# ----------------------------------------------------------------------------- the dilation
@njit(cache=True)
def dilate(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, fall_step, roll_step,
           eps, cell_capacity):
    """The start of a cycle: the dilation by (1 + amplitude) and the cell grid of the cycle.

    Returns ``(ok, rmax, ceiling, n_mobile, grid, cells, buf, absent)``: ok is False on cell
    overflow; ``ceiling`` is the height no MC move may pass, ``grid`` and ``cells`` the
    bundles of the cell list (:mod:`bridges.shaking._kernels_cells`), ``buf`` scratch for
    its ``gather`` wide enough for any move of the cycle and ``absent`` all False (no grain
    is waiting).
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
            return (False, rmax, ceiling, n_mobile, (nx, ny, nz, hx, hy, hz),
                    (members, count, cell_of, slot_of), buf, absent)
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
            return (False, rmax, ceiling, n_mobile, (nx, ny, nz, hx, hy, hz),
                    (members, count, cell_of, slot_of), buf, absent)
    return (True, rmax, ceiling, n_mobile, (nx, ny, nz, hx, hy, hz),
            (members, count, cell_of, slot_of), buf, absent)


# ------------------------------------------------------------------------------ the cycle
@njit(cache=True)
def begin(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, fall_step, roll_step, eps,
          cell_capacity, stats):
    """The start of both cycles: ``stats`` zeroed, then :func:`dilate` (its result), with
    STAT_OVERFLOW set on cell overflow."""
    for s in range(len(stats)):
        stats[s] = 0.0
    found = dilate(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, fall_step,
                   roll_step, eps, cell_capacity)
    if not found[0]:
        stats[STAT_OVERFLOW] = 1.0
    return found


@njit(cache=True)
def settled(stats, accepted, sweeps, visits, moves, stuck, left):
    """The counts of a cycle that ended without overflow, into ``stats``."""
    stats[STAT_MC_ACCEPTED] = accepted
    stats[STAT_SWEEPS] = sweeps
    stats[STAT_VISITS] = visits
    stats[STAT_MOVES] = moves
    stats[STAT_STUCK] = stuck
    stats[STAT_LEFT] = left


@njit(cache=True)
def shake_cycle(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, mc_bias,
                fall_step, roll_step, eps, sequential, layer, events, max_sweeps,
                cell_capacity, supports, state, stats):
    """One cycle: dilation by (1 + amplitude), mc_sweeps MC sweeps
    (:func:`~bridges.shaking._kernels_mc.mc_phase`), then the settling
    (:func:`~bridges.shaking._kernels_settle.settle`: collision-limited steps, or with
    ``events`` exact moves to the next contact event; collective, ``sequential``, or with
    ``layer > 0`` and not sequential, layered). ``supports`` (N, 3) int64 gets the supports
    of the grains found stable (:func:`~bridges.shaking._kernels_settle.record_rest`); an
    empty one (0, 3) records nothing.
    """
    ok, rmax, ceiling, n_mobile, grid, cells, buf, absent = begin(
        pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, fall_step, roll_step, eps,
        cell_capacity, stats)
    if not ok:
        return
    # The grains of a sweep in their order, in both phases.
    order = np.empty(n_mobile, np.int64)
    ok, accepted = mc_phase(pos, radii, mobile, absent, lx, ly, rmax, ceiling, mc_sweeps,
                            mc_step, mc_bias, grid, cells, buf, order, state)
    if not ok:
        stats[STAT_OVERFLOW] = 1.0
        return
    stats[STAT_MC_ACCEPTED] = accepted
    ok, sweeps, visits, moves, stuck, left = settle(
        pos, radii, mobile, absent, lx, ly, rmax, fall_step, roll_step, eps, sequential, layer,
        events, max_sweeps, grid, cells, new_scratch(buf), order, supports, state)
    if not ok:
        stats[STAT_OVERFLOW] = 1.0
        return
    settled(stats, accepted, sweeps, visits, moves, stuck, left)


@njit(cache=True)
def shake_cycle_domains(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, mc_bias,
                        fall_step, roll_step, eps, events, max_sweeps, n_slabs, cell_capacity,
                        supports, state, stats):
    """One cycle of the domain-decomposed chain on ``n_slabs`` (even) slabs of cell columns
    across x, at least :func:`~bridges.shaking._kernels_slabs.slab_layout`'s fewest columns
    wide.

    The dilation is that of :func:`shake_cycle`; then every MC sweep
    (:func:`~bridges.shaking._kernels_mc.mc_phase_slabs`) and every collective settling sweep
    (:func:`~bridges.shaking._kernels_settle.settle_slabs`) runs in two colour phases, the
    even slabs and then the odd ones. In a phase each slab of the colour takes the grains now
    in its cells (in index order), shuffles them with a stream of its own (drawn from
    ``state``, one per slab, at the start of the cycle) and visits each once: one MC trial,
    tested on the Verlet rows of the serial MC phase, or one settling visit. A grain visited
    in the first phase of a sweep is not visited again in the second. Slabs of a colour touch
    disjoint grains and cells, so they run in parallel (numba prange) and the result does
    not depend on the number of threads. ``supports`` as in :func:`shake_cycle`.
    """
    ok, rmax, ceiling, _, grid, cells, buf, absent = begin(
        pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, fall_step, roll_step, eps,
        cell_capacity, stats)
    if not ok:
        return
    slabs = new_slabs(n_slabs, len(radii), grid[0], state)
    scratch = new_slab_scratch(n_slabs, len(buf))
    if not mc_phase_slabs(pos, radii, mobile, absent, lx, ly, rmax, ceiling, mc_sweeps, mc_step,
                          mc_bias, grid, cells, slabs, scratch[0]):
        stats[STAT_OVERFLOW] = 1.0
        return
    sweeps, stuck, left = settle_slabs(mc_sweeps, pos, radii, mobile, absent, lx, ly, rmax,
                                       fall_step, roll_step, eps, events, max_sweeps, grid,
                                       cells, slabs, scratch, supports)
    counters = slabs[4]
    accepted = visits = moves = 0
    for d in range(n_slabs):
        accepted += counters[d, SLAB_ACCEPTED]
        visits += counters[d, SLAB_VISITS]
        moves += counters[d, SLAB_MOVES]
    settled(stats, accepted, sweeps, visits, moves, stuck, left)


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


# Every module of the shaking kernels, this one last: an edit to any recompiles them all.
KERNEL_MODULES = (_kernels_random, _kernels_cells, _kernels_descent, _kernels_slabs, _kernels_mc,
                  _kernels_settle, sys.modules[__name__])
key_caches_to_sources(KERNEL_MODULES)
