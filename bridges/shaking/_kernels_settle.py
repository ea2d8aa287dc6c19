"""The drop-and-roll settling of the shaking kernels: one grain's visit and the settling phase.

A visit tests a grain for stability (the cone test of :mod:`bridges.shaking._kernels_descent`)
and, if it is unstable, moves it once: a collision-limited step (:func:`visit`) or an exact
move to its next contact event (:func:`visit_events`). The settling phase (:func:`settle`)
visits the unstable grains collectively, sequentially or in layers until none is left to
move; :func:`settle_slabs` is the collective settling of the domain-decomposed cycle.

The phases take the cell list and grid as bundles (:mod:`bridges.shaking._kernels_cells`) and
a visit's scratch as the bundle ``scratch = (buf, rel, reach, contact, slot, normals, g,
active, frame)`` (:func:`new_scratch`), and open them into plain arrays before their loops:
the visits and their inlined helpers take plain arrays, which the compiler keeps free of
reference counting where a bundle passed to an inlined helper is counted at each call.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from bridges.shaking._kernels_cells import gather, lift, move_to_cell, offset, wrap
from bridges.shaking._kernels_descent import (
    EVENT_TOL,
    LAMBDA_TOL,
    MAX_CONTACTS,
    RESIDUAL_TOL,
    cone_residual,
    event_offset,
    first_hit,
    smallest_multiplier,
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
# Rows of recorded supports (:func:`record_rest`), marked as bridges.supports marks its
# triplets: a grain on the floor (or fixed), a grain that no triplet of contacts holds.
FLOOR, NO_SUPPORT = -2, -1
# Holding triplets whose smallest multipliers lie this close to the largest are equally
# good: the smallest grain ids decide, so that the record does not depend on the order in
# which the cells list the contacts.
REST_TIE = 1e-12


@njit(cache=True)
def new_scratch(buf):
    """A visit's scratch around the gather buffer ``buf``: room for as many candidates as it
    holds, and for MAX_CONTACTS contacts."""
    return (buf, np.empty((len(buf), 3)), np.empty(len(buf)), np.empty(MAX_CONTACTS, np.int64),
            np.empty(MAX_CONTACTS, np.int64), np.empty((MAX_CONTACTS, 3)), np.empty(3),
            np.empty(2, np.int64), np.empty((3, 3)))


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


@njit(cache=True)
def record_rest(i, pos, radii, absent, lx, ly, rmax, fall_step, roll_step, eps, nx, ny, nz, hx,
                hy, hz, members, count, buf, rel, reach, contact, slot, normals, g, active,
                supports):
    """The supports of grain i, which a visit has just found stable, into ``supports[i]``.

    A FLOOR row on the floor; else, among the triplets of its contacts whose cone holds the
    vertical, the one whose smallest multiplier is largest (within :data:`REST_TIE`, the
    smallest grain ids), as sorted grain ids; a NO_SUPPORT row when no triplet holds it (a
    grain held up to rounding by one or two contacts). The contacts are those the visit
    found, gathered again: a record costs about one visit more.
    """
    k = visit_start(i, pos, radii, absent, lx, ly, rmax, fall_step, roll_step, eps, nx, ny, nz,
                    hx, hy, hz, members, count, buf, rel, reach, contact, slot, normals, g,
                    active)[5]
    if k == 0:  # a stable grain without contacts lies on the floor
        supports[i, 0], supports[i, 1], supports[i, 2] = FLOOR, FLOOR, FLOOR
        return
    best = -np.inf
    for a in range(k):
        for b in range(a + 1, k):
            for c in range(b + 1, k):
                best = max(best, smallest_multiplier(normals, a, b, c))
    chosen = (NO_SUPPORT, NO_SUPPORT, NO_SUPPORT)
    if best >= -LAMBDA_TOL:
        good_enough = max(best - REST_TIE, -LAMBDA_TOL)
        for a in range(k):
            for b in range(a + 1, k):
                for c in range(b + 1, k):
                    if smallest_multiplier(normals, a, b, c) < good_enough:
                        continue
                    p, q, r = contact[a], contact[b], contact[c]
                    low, high = min(p, q, r), max(p, q, r)
                    ids = (low, p + q + r - low - high, high)
                    if chosen[0] == NO_SUPPORT or ids < chosen:
                        chosen = ids
    supports[i, 0], supports[i, 1], supports[i, 2] = chosen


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


# ---------------------------------------------------------------------------- the phase
@njit(cache=True)
def settle(pos, radii, mobile, absent, lx, ly, rmax, fall_step, roll_step, eps, sequential,
           layer, events, max_sweeps, grid, cells, scratch, order, supports, state):
    """The settling phase of a cycle, until no present grain is left to move (or
    ``max_sweeps`` sweeps), with ``order`` (n_mobile,) as scratch: ``(ok, sweeps, visits,
    moves, stuck, left)``, ok False on cell overflow, ``stuck`` the unstable grains that
    could not move at their last visit and ``left`` those still to settle. A ``supports``
    array (N, 3) gets the supports of every grain found stable (:func:`record_rest`), over
    those of its earlier visits; an empty one (0, 3) records nothing.

    Settling moves are collision-limited steps, or with ``events`` exact moves to the next
    contact event (:func:`visit_events`). The schedule is collective, ``sequential``, or with
    ``layer > 0`` (and not sequential) layered: the grains, sorted by height, arrive in
    horizontal layers ``layer`` thick from the bottom, each layer once the grains present
    are at rest, and the present grains settle collectively.
    """
    nx, ny, nz, hx, hy, hz = grid
    members, count, cell_of, slot_of = cells
    buf, rel, reach, contact, slot, normals, g, active, frame = scratch
    n = len(radii)
    n_mobile = len(order)
    record = len(supports) > 0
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
                return False, sweeps, visits, moves, 0, 0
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
                    return False, sweeps, visits, moves, 0, 0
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
                if record and outcome == VISIT_STABLE:
                    record_rest(i, pos, radii, absent, lx, ly, rmax, fall_step, roll_step, eps,
                                nx, ny, nz, hx, hy, hz, members, count, buf, rel, reach,
                                contact, slot, normals, g, active, supports)
                stuck[i] = outcome == VISIT_STUCK
                if outcome != VISIT_MOVED:
                    break
                moves += 1
                dirty[i] = True
                if not sequential or visits >= max_sweeps * n:
                    break
    return True, sweeps, visits, moves, stuck.sum(), dirty.sum()


# -------------------------------------------------------------------- domain decomposition
@njit(cache=True)
def settle_slab(d, sweep, pos, radii, mobile, absent, dirty, stuck, lx, ly, rmax, fall_step,
                roll_step, eps, events, grid, cells, slabs, scratch, supports):
    """One settling visit of every unstable grain of slab d not yet visited in this sweep,
    in random order (the slab's stream); ``scratch`` that of every slab
    (:func:`bridges.shaking._kernels_slabs.new_slab_scratch`), ``supports`` as in
    :func:`settle`."""
    nx, ny, nz, hx, hy, hz = grid
    members, count, cell_of, slot_of = cells
    slab_of_column, streams, orders, stamp, slab_counters = slabs
    order, stream, counters = orders[d], streams[d], slab_counters[d]
    bufs, rels, reaches, contacts, slots, all_normals, gs, actives, frames = scratch
    buf, rel, reach, contact, slot = bufs[d], rels[d], reaches[d], contacts[d], slots[d]
    normals, g, active, frame = all_normals[d], gs[d], actives[d], frames[d]
    record = len(supports) > 0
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
        if record and outcome == VISIT_STABLE:
            record_rest(i, pos, radii, absent, lx, ly, rmax, fall_step, roll_step, eps, nx, ny,
                        nz, hx, hy, hz, members, count, buf, rel, reach, contact, slot, normals,
                        g, active, supports)
        stuck[i] = outcome == VISIT_STUCK
        if outcome == VISIT_MOVED:
            counters[SLAB_MOVES] += 1
            dirty[i] = True


@njit(cache=True, parallel=PRANGE_ONLY)
def settle_slabs(first_sweep, pos, radii, mobile, absent, lx, ly, rmax, fall_step, roll_step,
                 eps, events, max_sweeps, grid, cells, slabs, scratch, supports):
    """The collective settling of the domain-decomposed cycle: sweeps (numbered from
    ``first_sweep``) of two colour phases, :func:`settle_slab` in every slab of a colour at
    once, until no grain is left to move (or ``max_sweeps`` sweeps): ``(sweeps, stuck,
    left)`` as :func:`settle` counts them, ``supports`` recorded as there."""
    counters = slabs[4]
    n_slabs = len(counters)
    half = n_slabs // 2
    dirty = mobile.copy()
    stuck = np.zeros(len(radii), np.bool_)
    sweeps = 0
    while sweeps < max_sweeps:
        sweep = first_sweep + sweeps
        listed = 0
        for colour in range(2):
            for t in prange(half):
                settle_slab(2 * t + colour, sweep, pos, radii, mobile, absent, dirty, stuck,
                            lx, ly, rmax, fall_step, roll_step, eps, events, grid, cells,
                            slabs, scratch, supports)
            for d in range(colour, n_slabs, 2):
                listed += counters[d, SLAB_LISTED]
        if listed == 0:
            break
        sweeps += 1
    return sweeps, stuck.sum(), dirty.sum()
