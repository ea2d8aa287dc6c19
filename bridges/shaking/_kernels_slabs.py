"""The slabs of the domain-decomposed shaking cycle: their layout, grains and scratch.

The box is cut across x into slabs of whole cell columns (see
:func:`bridges.shaking._kernels.shake_cycle_domains`); a :data:`Slabs` bundle holds, per slab,
a row of every array its MC trials and settling visits need of their own.
"""

from __future__ import annotations

from collections import namedtuple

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

# ``of_column`` (nx,) the slab of each cell column and ``stamp`` (N,) the sweep each grain
# was last visited in; per slab d, row d of: ``orders`` its grains, ``streams`` its random
# stream, ``counters`` (SLAB_* columns), ``gaps`` the Verlet rows' scratch, and the arrays
# of a settling visit's Scratch (bufs, rels, reaches, contacts, slots, normals, gs, actives,
# frames).
Slabs = namedtuple("Slabs", ["of_column", "stamp", "orders", "streams", "counters", "gaps",
                             "bufs", "rels", "reaches", "contacts", "slots", "normals", "gs",
                             "actives", "frames"])


@njit(cache=True)
def slab_layout(lx, rmax, mc, settling):
    """Cell columns across x of a cycle's grid, and the fewest a slab may have.

    In one colour phase a grain moves at most ``travel`` (one MC trial or one settling
    visit) and reads the cells within ``reach`` of where it is (a settling visit's
    neighbours, or a new Verlet row, which joins the rows of its members); ``footprint``
    columns on either side of its slab hold all a slab's grains can read or write. Two
    slabs of a colour, one slab of the other colour apart, are then disjoint in all they
    touch when that slab is at least ``2 footprint`` columns wide.
    """
    fall_step, roll_step, mc_step = settling.fall_step, settling.roll_step, mc.mc_step
    cell = 2.0 * rmax * (1.0 + settling.eps)
    nx, _, _, hx, _, _ = grid_shape(lx, lx, 0.0, cell)
    travel = max(mc_step, fall_step, 2.0 * roll_step)
    reach = max(cell + max(fall_step, 2.0 * roll_step),
                2.0 * rmax + verlet_skin(mc_step, mc.mc_bias, rmax)[0])
    footprint = int(np.ceil(travel / hx)) + int(np.ceil(reach / hx))
    return nx, 2 * footprint


@njit(cache=True, no_cpython_wrapper=True)
def new_slabs(n_slabs, n, cells, buf_len, row_width, state):
    """The slabs of a cycle of n grains on ``cells``, their streams drawn from ``state``.

    Each slab's scratch, stream and counters are rows of their own, the small ones padded to
    SLAB_PAD words: slabs that share a cache line slow each other down (a random stream is
    written at every draw), by 3x in the MC phase before the padding.
    """
    of_column = np.empty(cells.nx, np.int64)
    for ix in range(cells.nx):
        of_column[ix] = ix * n_slabs // cells.nx
    streams = np.empty((n_slabs, SLAB_PAD), np.uint64)
    for d in range(n_slabs):
        streams[d, 0] = next_u64(state)
    stamp = np.empty(n, np.int64)
    for i in range(n):
        stamp[i] = -1
    return Slabs(of_column, stamp, np.empty((n_slabs, n), np.int64), streams,
                 np.zeros((n_slabs, SLAB_PAD), np.int64),
                 np.empty((n_slabs, row_width + SLAB_PAD)),
                 np.empty((n_slabs, buf_len), np.int32), np.empty((n_slabs, buf_len, 3)),
                 np.empty((n_slabs, buf_len)),
                 np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD), np.int64),
                 np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD), np.int64),
                 np.empty((n_slabs, MAX_CONTACTS + SLAB_PAD, 3)), np.empty((n_slabs, SLAB_PAD)),
                 np.empty((n_slabs, SLAB_PAD), np.int64), np.empty((n_slabs, SLAB_PAD, 3)))


@njit(cache=True, no_cpython_wrapper=True)
def list_slab(d, sweep, slabs, wanted, cells):
    """Grains of slab d (by their cells now) that are ``wanted`` and not yet visited in this
    sweep, in index order, into the slab's order; returns how many."""
    order, stamp, of_column, cell_of = slabs.orders[d], slabs.stamp, slabs.of_column, \
        cells.cell_of
    nx = cells.nx
    m = 0
    for j in range(len(cell_of)):
        if wanted[j] and stamp[j] != sweep and of_column[cell_of[j] % nx] == d:
            order[m] = j
            m += 1
    return m
