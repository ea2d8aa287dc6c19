"""Numba kernels of the shaking simulation (private: inputs are validated by simulate.py).

A cycle is :func:`shake_cycle` (serial) or :func:`shake_cycle_domains` (on slabs, over the
numba threads): the dilation (:func:`dilate`), the MC phase
(:mod:`~bridges.shaking._kernels_mc`) and the settling
(:mod:`~bridges.shaking._kernels_settle`), on the cycle's cell list
(:mod:`~bridges.shaking._kernels_cells`), with the cone test and descent paths of
:mod:`~bridges.shaking._kernels_descent`, the slabs of :mod:`~bridges.shaking._kernels_slabs`
and random numbers from :mod:`~bridges.shaking._kernels_random`. :func:`random_base` lays the
base of a new packing.

Every kernel takes plain C-contiguous arrays of fixed dtype: positions (N, 3) float64 (changed
in place), radii (N,) float64, mobile (N,) bool, a random state (1,) uint64 (changed in place)
and a stats (N_STATS,) float64 output; and the parameters in a few bundles: the box ``(lx,
ly)``, :data:`MCMoves` and :data:`Settling`. :mod:`bridges._reference.shaking` implements the
same operations in plain NumPy without cell lists; the tests check one against the other.

Kernels that only other kernels call have no CPython wrapper (``no_cpython_wrapper``): nothing
calls them from Python, and a wrapper that unboxes bundles of arrays costs compile time.
"""

from __future__ import annotations

import sys
from collections import namedtuple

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
from bridges.shaking._kernels_cells import empty_cells, fill_cells, new_verlet, periodic
from bridges.shaking._kernels_mc import mc_phase, mc_phase_slabs
from bridges.shaking._kernels_random import uniform
from bridges.shaking._kernels_settle import lift, new_scratch, settle, settle_slabs
from bridges.shaking._kernels_slabs import (
    SLAB_ACCEPTED,
    SLAB_MOVES,
    SLAB_VISITS,
    new_slabs,
)

# The MC phase: sweeps per cycle, trial step and downward bias (ShakeSettings).
MCMoves = namedtuple("MCMoves", ["mc_sweeps", "mc_step", "mc_bias"])
# The settling: longest steps of a free and of a touching grain, relative contact gap,
# schedule (``sequential``; or ``layer > 0``, not sequential: layered; or collective), exact
# event moves (``events``) and the bound on settling sweeps. The domain-decomposed cycle
# settles collectively.
Settling = namedtuple("Settling", ["fall_step", "roll_step", "eps", "sequential", "layer",
                                   "events", "max_sweeps"])

# Layout of the stats array filled by shake_cycle (STUCK: unstable grains that could not
# move at their last visit; LEFT: grains still to settle when max_sweeps ran out).
STAT_MC_ACCEPTED, STAT_SWEEPS, STAT_VISITS, STAT_MOVES, STAT_STUCK, STAT_LEFT, STAT_OVERFLOW = (
    range(7)
)
N_STATS = 7


@njit(cache=True, no_cpython_wrapper=True)
def dilate(pos, radii, mobile, box, amplitude, mc, settling, cell_capacity):
    """The start of a cycle: the dilation by (1 + amplitude) and the cell list of the cycle.

    Returns ``(ok, n_mobile, cells, buf, absent)``: ok is False on cell overflow; ``cells``
    reaches up to the ceiling no MC move may pass, ``buf`` is scratch for ``gather`` wide
    enough for any move of the cycle and ``absent`` all False (no grain is waiting).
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
    ceiling = zmax + mc.mc_sweeps * mc.mc_step + 2.0 * rmax
    eps = settling.eps
    cells = empty_cells(box[0], box[1], rmax, ceiling, eps, n, cell_capacity)
    # Enough room for every grain in the cells a settling step can reach.
    reach_max = 2.0 * rmax * (1.0 + eps) + max(settling.fall_step, 2.0 * settling.roll_step,
                                               mc.mc_step * 2.0)
    per_axis = int(2.0 * reach_max / cells.hz) + 2
    buf = np.empty(per_axis * per_axis * per_axis * cell_capacity, np.int32)
    # Sequential and layered settling: grains still waiting for their turn are not there yet
    # (none is absent in the dilation and the MC phase).
    absent = np.zeros(n, np.bool_)
    if not fill_cells(pos, cells):
        return False, n_mobile, cells, buf, absent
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
                i, pos, radii, absent, cells, buf):
            return False, n_mobile, cells, buf, absent
    return True, n_mobile, cells, buf, absent


@njit(cache=True)
def shake_cycle(pos, radii, mobile, box, amplitude, mc, settling, cell_capacity, state, stats):
    """One cycle: dilation by (1 + amplitude), ``mc.mc_sweeps`` MC sweeps, then settling.

    Settling moves are collision-limited steps, or with ``settling.events`` exact moves to
    the next contact event (``event_offset``), on the schedule of ``settling``
    (:func:`bridges.shaking._kernels_settle.settle`).
    """
    for s in range(len(stats)):
        stats[s] = 0.0
    ok, n_mobile, cells, buf, absent = dilate(pos, radii, mobile, box, amplitude, mc, settling,
                                              cell_capacity)
    if not ok:
        stats[STAT_OVERFLOW] = 1.0
        return
    accepted = mc_phase(pos, radii, mobile, absent, n_mobile, mc, cells, buf, state)
    if accepted < 0:
        stats[STAT_OVERFLOW] = 1.0
        return
    stats[STAT_MC_ACCEPTED] = accepted
    ok, sweeps, visits, moves, stuck, left = settle(pos, radii, mobile, absent, n_mobile,
                                                    settling, cells, new_scratch(buf), state)
    if not ok:
        stats[STAT_OVERFLOW] = 1.0
        return
    stats[STAT_SWEEPS] = sweeps
    stats[STAT_VISITS] = visits
    stats[STAT_MOVES] = moves
    stats[STAT_STUCK] = stuck
    stats[STAT_LEFT] = left


@njit(cache=True)
def shake_cycle_domains(pos, radii, mobile, box, amplitude, mc, settling, n_slabs,
                        cell_capacity, state, stats):
    """One cycle of the domain-decomposed chain on ``n_slabs`` (even) slabs of cell columns
    across x, at least ``slab_layout``'s fewest columns wide; collective settling.

    The dilation is that of :func:`shake_cycle`; then every MC sweep and every collective
    settling sweep runs in two colour phases, the even slabs and then the odd ones. In a
    phase each slab of the colour takes the grains now in its cells (in index order), shuffles
    them with a stream of its own (drawn from ``state``, one per slab, at the start of the
    cycle) and visits each once: one MC trial, tested on the Verlet rows of
    :func:`shake_cycle`, or one settling visit (``visit``, or ``visit_events`` with
    ``settling.events``). A grain visited in the first phase of a sweep is not visited again
    in the second. Slabs of a colour touch disjoint grains and cells, so they run in parallel
    (numba prange) and the result does not depend on the number of threads.
    """
    for s in range(len(stats)):
        stats[s] = 0.0
    ok, _, cells, buf, absent = dilate(pos, radii, mobile, box, amplitude, mc, settling,
                                       cell_capacity)
    if not ok:
        stats[STAT_OVERFLOW] = 1.0
        return
    # The MC phase's Verlet rows, those of shake_cycle.
    verlet = new_verlet(radii, cells.rmax, mc)
    slabs = new_slabs(n_slabs, len(radii), cells, len(buf), verlet.members.shape[1], state)
    if not mc_phase_slabs(slabs, pos, radii, mobile, absent, mc, cells, verlet):
        stats[STAT_OVERFLOW] = 1.0
        return
    sweeps, stuck, left = settle_slabs(mc.mc_sweeps, slabs, pos, radii, mobile, absent,
                                       settling, cells)
    accepted = visits = moves = 0
    for d in range(n_slabs):
        accepted += slabs.counters[d, SLAB_ACCEPTED]
        visits += slabs.counters[d, SLAB_VISITS]
        moves += slabs.counters[d, SLAB_MOVES]
    stats[STAT_MC_ACCEPTED] = accepted
    stats[STAT_SWEEPS] = sweeps
    stats[STAT_VISITS] = visits
    stats[STAT_MOVES] = moves
    stats[STAT_STUCK] = stuck
    stats[STAT_LEFT] = left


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


# Every module of the shaking kernels, this one last.
KERNEL_MODULES = (_kernels_random, _kernels_cells, _kernels_descent, _kernels_slabs, _kernels_mc,
                  _kernels_settle, sys.modules[__name__])
key_caches_to_sources(KERNEL_MODULES)
