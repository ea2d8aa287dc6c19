"""The slabs of the domain-decomposed cycle: their layout across x and their bundles.

The cycle (:func:`bridges.shaking._kernels.shake_cycle_domains`) cuts the cell columns across
x into an even number of slabs and runs each phase in two colour phases, the even slabs and
then the odd ones, the slabs of a colour at once (numba prange). What the slabs keep is the
bundle ``slabs = (slab_of_column, streams, orders, stamp, counters)`` (:func:`new_slabs`)
and the settling scratch of each, the visit's scratch with a leading slab axis
(:func:`new_slab_scratch`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bridges.shaking._kernels_cells import grid_shape, verlet_skin
from bridges.shaking._kernels_descent import MAX_CONTACTS
from bridges.shaking._kernels_random import next_u64

# Only prange: no other array expression of the domain cycle may run in parallel (a float
# reduction split between threads would round differently with their number).
PRANGE_ONLY = {"comprehension": False, "reduction": False, "inplace_binop": False,
               "setitem": False, "numpy": False, "stencil": False, "fusion": False,
               "prange": True}
# Columns of the per-slab counters.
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
def new_slabs(n_slabs, n, nx, state):
    """The slabs' bundle ``(slab_of_column, streams, orders, stamp, counters)`` for n grains
    on nx cell columns: the slab of each column, a random stream per slab drawn from
    ``state``, a slab's grains in visiting order, the sweep in which each grain was last
    visited (-1: none) and the per-slab counters (SLAB_*)."""
    slab_of_column = np.empty(nx, np.int64)
    for ix in range(nx):
        slab_of_column[ix] = ix * n_slabs // nx
    # Each slab's stream and counters in rows of their own, padded to SLAB_PAD words: slabs
    # that share a cache line slow each other down (a random stream is written at every
    # draw), by 3x in the MC phase before the padding.
    streams = np.empty((n_slabs, SLAB_PAD), np.uint64)
    for d in range(n_slabs):
        streams[d, 0] = next_u64(state)
    orders = np.empty((n_slabs, n), np.int64)
    stamp = np.empty(n, np.int64)
    for i in range(n):
        stamp[i] = -1
    counters = np.zeros((n_slabs, SLAB_PAD), np.int64)
    return slab_of_column, streams, orders, stamp, counters


@njit(cache=True)
def new_slab_scratch(n_slabs, width):
    """The settling scratch of every slab (that of :func:`bridges.shaking._kernels_settle.
    new_scratch` with a leading slab axis, gather buffers ``width`` long), its small rows
    padded to SLAB_PAD words as the streams are."""
    return (np.empty((n_slabs, width), np.int32), np.empty((n_slabs, width, 3)),
            np.empty((n_slabs, width)), np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD), np.int64),
            np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD), np.int64),
            np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD, 3)), np.empty((n_slabs, SLAB_PAD)),
            np.empty((n_slabs, SLAB_PAD), np.int64), np.empty((n_slabs, SLAB_PAD, 3)))
