"""The drop-and-roll settling of the shaking kernels: one grain's visit and the settling phase.

A visit tests a grain for stability and, if unstable, moves it once: a collision-limited
step (:func:`visit`) or an exact move to its next contact event (:func:`visit_events`). The
settling phase (:func:`settle`) visits the unstable grains collectively, sequentially or in
layers until none is left to move; :func:`settle_slab` is one slab's part of a colour phase
of the domain-decomposed cycle. A visit's arrays are a :data:`Scratch` bundle, the settling
parameters a :data:`bridges.shaking._kernels.Settling` bundle, the cell list a
:data:`~bridges.shaking._kernels_cells.Cells` bundle.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from bridges.shaking._kernels_cells import gather, grid_of, move_to_cell, offset, wrap
from bridges.shaking._kernels_descent import (
    EVENT_TOL,
    MAX_CONTACTS,
    RESIDUAL_TOL,
    cone_residual,
    event_offset,
    first_hit,
)
from bridges.shaking._kernels_random import shuffle
from bridges.shaking._kernels_slabs import (
    PRANGE_ONLY,
    SLAB_LISTED,
    SLAB_MOVES,
    SLAB_VISITS,
    list_slab,
)

VISIT_STABLE, VISIT_MOVED, VISIT_STUCK = 0, 1, 2

# A settling visit's scratch: ``buf`` for :func:`gather`; rel/reach of the candidates and
# contact/slot/normals of the contacts (:func:`neighbours`); the cone test's residual g (3,)
# and supports ``active`` (2,); the ``frame`` (3, 3) of an event move's circle. A visit opens
# it (and the cells) at once into plain arrays for the inlined helpers it calls: a bundle
# passed to an inlined helper costs the reference counting of every array it holds at each
# call, which the compiler cannot drop as it does for plain arrays (a tenth of the settling).
Scratch = namedtuple("Scratch", ["buf", "rel", "reach", "contact", "slot", "normals", "g",
                                 "active", "frame"])


@njit(cache=True, no_cpython_wrapper=True)
def new_scratch(buf):
    """A visit's scratch around ``buf``, room for as many candidates as it holds."""
    return Scratch(buf, np.empty((len(buf), 3)), np.empty(len(buf)),
                   np.empty(MAX_CONTACTS, np.int64), np.empty(MAX_CONTACTS, np.int64),
                   np.empty((MAX_CONTACTS, 3)), np.empty(3), np.empty(2, np.int64),
                   np.empty((3, 3)))


# --------------------------------------------------------------------------- one grain move
@njit(cache=True, inline="always")
def neighbours(i, pos, radii, absent, eps, travel, window, grid, members, count, buf, rel,
               reach, contact, slot, normals):
    """Grains that grain i could hit within ``travel``, and its contacts.

    Looks in the cells (of ``grid``, lists ``members`` and ``count``) overlapping [x - w, x +
    w] x [y - w, y + w] x [z_lo, z_hi] about its centre (x, y, z), ``window = (w, z_lo,
    z_hi)``, which the caller makes wide enough; grains flagged ``absent`` are ignored.
    Fills rel/reach (m candidates: vector to them, sum of radii) and contact/slot/normals (k
    contacts: index, row in rel, unit normal from them to i) of a visit's :data:`Scratch`;
    returns (m, k).
    """
    ri = radii[i]
    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
    w, z_lo, z_hi = window
    m_all = gather(x, y, w, z_lo, z_hi, grid, members, count, buf, i, absent)
    m = 0
    k = 0
    for s in range(m_all):
        j = buf[s]
        cx, cy, cz = offset(pos, j, x, y, z, grid.lx, grid.ly)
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


@njit(cache=True, no_cpython_wrapper=True)
def event_move(i, m, k, u, pos, radii, absent, settling, cells, scratch):
    """Offset of grain i to its next contact event (:func:`event_offset`), its contact count
    and whether it is held after all; (0, 0, 0) when that move is degenerate. ``m``, ``k``,
    the descent ``u`` and ``scratch`` hold what :func:`visit_start` found within 2 roll_step
    (fall_step below a grain in free fall); a roll that gets that far without an event looks
    again, as far as fall_step."""
    fall_step, eps, rmax = settling.fall_step, settling.eps, cells.rmax
    ri, z = radii[i], pos[i, 2]
    cap = fall_step if k == 0 else 2.0 * settling.roll_step
    ox, oy, oz, capped = event_offset(scratch, m, u, cap, z, ri)
    if capped and cap < fall_step:
        w = ri + rmax + 2.0 * eps * rmax + fall_step
        m, k = neighbours(i, pos, radii, absent, eps, fall_step, (w, z - w, z + w),
                          grid_of(cells), cells.members, cells.count, scratch.buf, scratch.rel,
                          scratch.reach, scratch.contact, scratch.slot, scratch.normals)
        # The same contacts as before, maybe met in another order: the same verdict but
        # for a marginal grain.
        g = scratch.g
        if cone_residual(scratch.normals, k, g, scratch.active):
            return 0.0, 0.0, 0.0, k, True
        norm = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
        if norm <= RESIDUAL_TOL:
            return 0.0, 0.0, 0.0, k, True
        ox, oy, oz, capped = event_offset(scratch, m, (-g[0] / norm, -g[1] / norm,
                                                       -g[2] / norm), fall_step, z, ri)
    return ox, oy, oz, k, False


@njit(cache=True, inline="always")
def visit_start(i, pos, radii, absent, settling, grid, members, count, buf, rel, reach,
                contact, slot, normals, g, active):
    """Grain i's neighbours and contacts (:func:`neighbours`), and its cone test, as both
    visits start: ``(m, k, residual)``, m candidates and k contacts gathered, and the norm of
    the residual g: 0 when the floor or the contacts hold the grain, which is held too when
    it is <= RESIDUAL_TOL."""
    roll_step, eps, rmax = settling.roll_step, settling.eps, grid.rmax
    ri, z = radii[i], pos[i, 2]
    if z - ri <= eps * 2.0 * ri:
        return 0, 0, 0.0
    # A rolling grain moves at most 2 roll_step (step and drop): look that far first.
    touch = ri + rmax + 2.0 * eps * rmax
    w = touch + 2.0 * roll_step
    m, k = neighbours(i, pos, radii, absent, eps, 2.0 * roll_step, (w, z - w, z + w), grid,
                      members, count, buf, rel, reach, contact, slot, normals)
    if k == 0:
        # Free fall, straight down: only grains below can be in the way.
        m, k = neighbours(i, pos, radii, absent, eps, settling.fall_step,
                          (touch, z - touch - settling.fall_step, z), grid, members, count, buf,
                          rel, reach, contact, slot, normals)
    if cone_residual(normals, k, g, active):
        return m, k, 0.0
    return m, k, np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])


@njit(cache=True, inline="always")
def make_move(i, move, k, pos, radii, mobile, dirty, cells, contact):
    """Move grain i by ``move`` (x, y, z), as both visits end; its k contacts are woken."""
    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
    ox, oy, oz = move
    # A landing on the floor rounds to either side of it: land exactly on it.
    new_x, new_y, new_z = wrap(x + ox, cells.lx), wrap(y + oy, cells.ly), max(z + oz, radii[i])
    if new_x == x and new_y == y and new_z == z:  # blocked, or a step below rounding
        return VISIT_STUCK
    pos[i, 0], pos[i, 1], pos[i, 2] = new_x, new_y, new_z
    # Settling only goes down, into cells emptied by the dilation: no overflow.
    move_to_cell(i, pos, cells)
    for s in range(k):
        j = contact[s]
        if mobile[j]:
            dirty[j] = True
    return VISIT_MOVED


@njit(cache=True, inline="always")
def visit(i, pos, radii, mobile, absent, dirty, settling, cells, scratch):
    """Test grain i for stability; if unstable, one drop-and-roll step (see simulate.py)."""
    buf, rel, reach, contact, slot, normals, g, active, _ = scratch
    m, k, norm = visit_start(i, pos, radii, absent, settling, grid_of(cells), cells.members,
                             cells.count, buf, rel, reach, contact, slot, normals, g, active)
    if norm <= RESIDUAL_TOL:
        return VISIT_STABLE
    ri, z = radii[i], pos[i, 2]
    ux, uy, uz = -g[0] / norm, -g[1] / norm, -g[2] / norm
    step = settling.fall_step if k == 0 else settling.roll_step
    t = first_hit(rel, reach, m, (0.0, 0.0, 0.0), (ux, uy, uz), step, z, ri)
    ox, oy, oz = t * ux, t * uy, t * uz
    if k > 0:
        # Rolling along a tangent leaves the supports by O(step^2): drop back onto them.
        drop = first_hit(rel, reach, m, (ox, oy, oz), (0.0, 0.0, -1.0), settling.roll_step,
                         z + oz, ri)
        oz -= drop
    return make_move(i, (ox, oy, oz), k, pos, radii, mobile, dirty, cells, contact)


@njit(cache=True, no_cpython_wrapper=True)
def visit_events(i, pos, radii, mobile, absent, dirty, settling, cells, scratch):
    """:func:`visit` with an exact move to the next contact event (``settle_moves="events"``);
    a degenerate event move (:data:`EVENT_TOL`) is replaced by the step of :func:`visit`.

    A function of its own rather than a flag of visit: a flag, or one more array argument,
    slowed every visit of "steps" settling by 15-25 % (numba). What the two share is in
    inlined helpers (:func:`visit_start`, :func:`make_move`), which cost nothing.
    """
    buf, rel, reach, contact, slot, normals, g, active, _ = scratch
    m, k, norm = visit_start(i, pos, radii, absent, settling, grid_of(cells), cells.members,
                             cells.count, buf, rel, reach, contact, slot, normals, g, active)
    if norm <= RESIDUAL_TOL:
        return VISIT_STABLE
    ox, oy, oz, k, held = event_move(i, m, k, (-g[0] / norm, -g[1] / norm, -g[2] / norm), pos,
                                     radii, absent, settling, cells, scratch)
    if held:
        return VISIT_STABLE
    if ox * ox + oy * oy + oz * oz < EVENT_TOL * EVENT_TOL:
        return visit(i, pos, radii, mobile, absent, dirty, settling, cells, scratch)
    return make_move(i, (ox, oy, oz), k, pos, radii, mobile, dirty, cells, contact)


# ------------------------------------------------------------------------ grains arriving
@njit(cache=True, no_cpython_wrapper=True)
def lift(i, pos, radii, absent, cells, buf):
    """Raise grain i vertically until it overlaps no present grain; False on cell overflow."""
    ri = radii[i]
    while True:
        x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
        w = ri + cells.rmax
        m_all = gather(x, y, w, z - w, z + w, grid_of(cells), cells.members, cells.count, buf, i,
                       absent)
        z_free = z
        for s in range(m_all):
            j = buf[s]
            cx, cy, cz = offset(pos, j, x, y, z, cells.lx, cells.ly)
            rsum = ri + radii[j]
            # Rounding leaves touching grains overlapping by ~1e-16: not an overlap here.
            if cx * cx + cy * cy + cz * cz < rsum * rsum * (1.0 - 1e-12):
                z_clear = pos[j, 2] + np.sqrt(rsum * rsum - (cx * cx + cy * cy))
                z_free = max(z_free, z_clear)
        if z_free == z:
            return True
        pos[i, 2] = z_free
        if not move_to_cell(i, pos, cells):
            return False


@njit(cache=True, no_cpython_wrapper=True)
def waiting_line(pos, mobile, absent, n_mobile, layered):
    """Layered settling: every mobile grain waits (is ``absent``), lowest first, at the
    height it had; ``(waiting, heights)``, both empty for the other schedules."""
    waiting = np.empty(n_mobile if layered else 0, np.int64)
    wait_heights = np.empty(len(waiting))
    if layered:
        for i in range(len(mobile)):
            absent[i] = mobile[i]
        waiting[:] = np.flatnonzero(mobile)
        heights = np.empty(n_mobile)
        for s in range(n_mobile):
            heights[s] = pos[waiting[s], 2]
        rank = np.argsort(heights, kind="mergesort")
        waiting[:] = waiting[rank]
        wait_heights[:] = heights[rank]
    return waiting, wait_heights


@njit(cache=True, no_cpython_wrapper=True)
def arrive(next_wait, waiting, wait_heights, layer, pos, radii, absent, cells, buf):
    """Layered settling: the next layer of waiting grains arrives, each lifted clear of the
    grains present; the new position in ``waiting``, or -1 on cell overflow."""
    first = next_wait
    top = wait_heights[first] + layer
    while next_wait < len(waiting) and wait_heights[next_wait] < top:
        absent[waiting[next_wait]] = False
        next_wait += 1
    for s in range(first, next_wait):
        if not lift(waiting[s], pos, radii, absent, cells, buf):
            return -1
    return next_wait


@njit(cache=True, no_cpython_wrapper=True)
def lowest_first(order, m, pos, absent):
    """Sequential settling: the grains order[:m], lowest first, all made absent until their
    turn."""
    heights = np.empty(m)
    for s in range(m):
        heights[s] = pos[order[s], 2]
    rank = np.argsort(heights, kind="mergesort")
    queue = order[:m][rank]
    for s in range(m):
        absent[queue[s]] = True
    return queue


# ---------------------------------------------------------------------------- the phase
@njit(cache=True, no_cpython_wrapper=True)
def settle(pos, radii, mobile, absent, n_mobile, settling, cells, scratch, state):
    """The settling phase of a cycle, until no present grain is left to move (or
    ``max_sweeps`` sweeps): ``(ok, sweeps, visits, moves, stuck, left)``, ok False on cell
    overflow, ``stuck`` the unstable grains that could not move at their last visit and
    ``left`` those still to settle.

    The schedule is collective, ``sequential``, or with ``layer > 0`` (and not sequential)
    layered: the grains, sorted by height, arrive in horizontal layers ``layer`` thick from
    the bottom, each layer once the grains present are at rest, and the present grains
    settle collectively.
    """
    n = len(radii)
    sequential, max_sweeps = settling.sequential, settling.max_sweeps
    dirty = mobile.copy()
    stuck = np.zeros(n, np.bool_)
    waiting, wait_heights = waiting_line(pos, mobile, absent, n_mobile,
                                         settling.layer > 0.0 and not sequential)
    order = np.empty(n_mobile, np.int64)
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
            next_wait = arrive(next_wait, waiting, wait_heights, settling.layer, pos, radii,
                               absent, cells, scratch.buf)
            if next_wait < 0:
                return False, sweeps, visits, moves, 0, 0
            continue
        if m == 0 or sweeps == max_sweeps:
            break
        sweeps += 1
        if sequential:
            # Lowest first, each grain to rest before the next one moves.
            queue = lowest_first(order, m, pos, absent)
        else:
            shuffle(order, m, state)
            queue = order[:m]
        for s in range(m):
            i = queue[s]
            if sequential:
                # Its turn: it arrives where it is, or just above the grains already there.
                absent[i] = False
                if not lift(i, pos, radii, absent, cells, scratch.buf):
                    return False, sweeps, visits, moves, 0, 0
            while True:
                dirty[i] = False
                visits += 1
                # Not a helper choosing between the two: one more inlined level would count
                # the references to every array of the bundles once more per visit.
                if settling.events:
                    outcome = visit_events(i, pos, radii, mobile, absent, dirty, settling, cells,
                                           scratch)
                else:
                    outcome = visit(i, pos, radii, mobile, absent, dirty, settling, cells,
                                    scratch)
                stuck[i] = outcome == VISIT_STUCK
                if outcome != VISIT_MOVED:
                    break
                moves += 1
                dirty[i] = True
                if not sequential or visits >= max_sweeps * n:
                    break
    return True, sweeps, visits, moves, stuck.sum(), dirty.sum()


@njit(cache=True, no_cpython_wrapper=True)
def slab_scratch(d, slabs):
    """The visit scratch of slab d: its rows of the slabs' arrays."""
    return Scratch(slabs.bufs[d], slabs.rels[d], slabs.reaches[d], slabs.contacts[d],
                   slabs.slots[d], slabs.normals[d], slabs.gs[d], slabs.actives[d],
                   slabs.frames[d])


@njit(cache=True, no_cpython_wrapper=True)
def settle_slab(d, sweep, slabs, pos, radii, mobile, absent, dirty, stuck, settling, cells):
    """One settling visit of every unstable grain of slab d not yet visited in this sweep,
    in random order (the slab's stream)."""
    order, counters = slabs.orders[d], slabs.counters[d]
    scratch = slab_scratch(d, slabs)
    m = list_slab(d, sweep, slabs, dirty, cells)
    counters[SLAB_LISTED] = m
    shuffle(order, m, slabs.streams[d])
    for s in range(m):
        i = order[s]
        slabs.stamp[i] = sweep
        dirty[i] = False
        counters[SLAB_VISITS] += 1
        # visit or visit_events chosen here, as in settle
        if settling.events:
            outcome = visit_events(i, pos, radii, mobile, absent, dirty, settling, cells,
                                   scratch)
        else:
            outcome = visit(i, pos, radii, mobile, absent, dirty, settling, cells, scratch)
        stuck[i] = outcome == VISIT_STUCK
        if outcome == VISIT_MOVED:
            counters[SLAB_MOVES] += 1
            dirty[i] = True


@njit(cache=True, parallel=PRANGE_ONLY)
def settle_slabs(first_sweep, slabs, pos, radii, mobile, absent, settling, cells):
    """The collective settling of the domain-decomposed cycle, sweeps of two colour phases
    (:func:`settle_slab` in every slab of the colour at once, sweeps numbered from
    ``first_sweep``) until no grain is left to move (or ``max_sweeps`` sweeps):
    ``(sweeps, stuck, left)`` as :func:`settle` counts them."""
    n_slabs = len(slabs.orders)
    dirty = mobile.copy()
    stuck = np.zeros(len(radii), np.bool_)
    sweeps = 0
    while sweeps < settling.max_sweeps:
        listed = 0
        for colour in range(2):
            for t in prange(n_slabs // 2):
                settle_slab(2 * t + colour, first_sweep + sweeps, slabs, pos, radii, mobile,
                            absent, dirty, stuck, settling, cells)
            for d in range(colour, n_slabs, 2):
                listed += slabs.counters[d, SLAB_LISTED]
        if listed == 0:
            break
        sweeps += 1
    return sweeps, stuck.sum(), dirty.sum()
