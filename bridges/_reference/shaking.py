"""Pure NumPy reference of :mod:`bridges.shaking._kernels`, for the tests (small N only).

Same cycle, same random stream (SplitMix64 in Python integers), but written independently of
the kernels' machinery: every neighbour search is brute force over all grains, and the cone
projection of a grain's contact normals is scipy's non-negative least squares instead of the
kernels' enumeration of contact subsets. Too slow for anything but a few dozen grains.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.optimize import nnls

from bridges.shaking import _kernels as k
from bridges.shaking import _kernels_descent as descent
from bridges.shaking import _kernels_settle as settle
from bridges.shaking._kernels_random import GOLDEN, MIX1, MIX2, TO_UNIT

_MASK = (1 << 64) - 1
# nnls residuals of stable grains are rounding noise; an unstable grain's is far larger
# except in marginal configurations, which the two implementations may then decide apart.
_RESIDUAL_TOL = descent.RESIDUAL_TOL


class SplitMix64:
    """The kernels' generator on a Python integer."""

    def __init__(self, state: int):
        self.state = int(state) & _MASK

    def next_u64(self) -> int:
        self.state = (self.state + int(GOLDEN)) & _MASK
        z = self.state
        z = ((z ^ (z >> 30)) * int(MIX1)) & _MASK
        z = ((z ^ (z >> 27)) * int(MIX2)) & _MASK
        return z ^ (z >> 31)

    def uniform(self) -> float:
        return float(self.next_u64() >> 11) * TO_UNIT

    def shuffle(self, items: list) -> None:
        for top in range(len(items) - 1, 0, -1):
            j = int(self.uniform() * (top + 1))
            items[top], items[j] = items[j], items[top]


def _offsets(pos: np.ndarray, point, lx: float, ly: float) -> np.ndarray:
    """Minimum-image vectors from ``point`` to every grain, as the kernels compute them."""
    rel = pos - np.asarray(point)
    for axis, length in ((0, lx), (1, ly)):
        column = rel[:, axis]
        column[column > 0.5 * length] -= length
        column[column < -0.5 * length] += length
    return rel


def _square_norm(rel: np.ndarray) -> np.ndarray:
    # Written out (not einsum or a BLAS product) to round exactly as the kernels do.
    return rel[:, 0] * rel[:, 0] + rel[:, 1] * rel[:, 1] + rel[:, 2] * rel[:, 2]


def _wrap(x: float, length: float) -> float:
    if x < 0.0:
        return x + length
    if x >= length:
        return x - length
    return x


def _first_hit(rel, reach, offset, u, smax, z, r) -> float:
    t_min = smax
    if u[2] < 0.0:
        t_min = min(t_min, max((z - r) / -u[2], 0.0))
    c = rel - offset
    b = c[:, 0] * u[0] + c[:, 1] * u[1] + c[:, 2] * u[2]
    q = _square_norm(c) - reach * reach
    disc = b * b - q
    hit = (b > descent.APPROACH_TOL) & (disc >= 0.0)
    if hit.any():
        t = np.maximum(b[hit] - np.sqrt(disc[hit]), 0.0)
        t_min = min(t_min, float(t.min()))
    return t_min


def cone_residual(normals: np.ndarray) -> tuple[np.ndarray, bool, np.ndarray]:
    """z minus its projection onto the cone of the normals (rows), whether it is ~0, and
    the rows with a positive weight in the projection (the supports of the descent)."""
    z_hat = np.array([0.0, 0.0, 1.0])
    if len(normals) == 0:
        return z_hat, False, np.zeros(0, dtype=int)
    weights, _ = nnls(normals.T, z_hat)
    g = z_hat - normals.T @ weights
    return g, bool(np.linalg.norm(g) <= _RESIDUAL_TOL), np.flatnonzero(weights > 0.0)


def _crossing(p, q, s, theta_max):
    """First angle in [0, theta_max] at which p + q cos t + s sin t decreases through 0
    (elementwise; theta_max where it does not; 0 where it is negative at every angle, or not
    positive and decreasing at t = 0)."""
    p, q, s = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (p, q, s)))
    amp = np.hypot(q, s)
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.mod(np.arctan2(s, q) + np.arccos(np.clip(-p / amp, -1.0, 1.0)), 2.0 * np.pi)
    falling = (p <= -amp) | ((p + q <= 0.0) & (s < 0.0))
    theta = np.where(p >= amp, theta_max, np.where(falling, 0.0, root))
    return np.minimum(theta, theta_max)


def _roll_along_circle(centre, rho, e1, e2, theta_max, rel, reach, supports, z, r) -> float:
    """How far (angle) the grain's centre can go along centre + rho (cos t e1 + sin t e2)
    before it meets a grain other than its supports, or the floor."""
    theta = float(_crossing(z + centre[2] - r, rho * e1[2], rho * e2[2], theta_max))
    others = np.setdiff1d(np.arange(len(rel)), supports)
    d = centre - rel[others]
    p = _square_norm(d) + rho * rho - reach[others] ** 2
    q = 2.0 * rho * (d @ e1)
    s = 2.0 * rho * (d @ e2)
    hits = _crossing(p, q, s, theta)
    approaching = -s > 2.0 * rho * reach[others] * descent.APPROACH_TOL
    if np.any(approaching & (p + q <= 0.0)):
        return 0.0
    ahead = approaching | (hits * rho >= descent.EVENT_TOL)
    return float(min(theta, hits[ahead].min())) if ahead.any() else theta


def _groove(ca, cb, na, nb, u):
    """Circle (centre, radius, axes) of a grain rolling on two supports at ca and cb
    (vectors from the grain), and the angles at which the multiplier of a, that of b and
    dz/dt reach 0 (the support lost, the circle's lowest point), at most pi."""
    axis = (cb - ca) / np.linalg.norm(cb - ca)
    centre = ca - (ca @ axis) * axis
    rho = np.linalg.norm(centre)
    e1 = -centre / rho
    e2 = np.cross(axis, e1)
    if e2 @ u < 0.0:
        e2 = -e2
    cab = na @ nb
    da, db = np.linalg.norm(ca), np.linalg.norm(cb)
    # The multipliers along the circle, up to positive factors, and -dz/dt, each as
    # p + q cos t + s sin t.
    ha, hb = (centre[2] - ca[2]) / da, (centre[2] - cb[2]) / db
    wa, wb = 1.0 / da - cab / db, 1.0 / db - cab / da
    limits = _crossing([ha - cab * hb, hb - cab * ha, 0.0],
                       [rho * e1[2] * wa, rho * e1[2] * wb, -e2[2]],
                       [rho * e2[2] * wa, rho * e2[2] * wb, e1[2]], np.pi)
    return centre, rho, e1, e2, limits


def _event_offset(rel, reach, touching, normals, supports, u, cap, z, r) -> np.ndarray:
    """Reference of ``_kernels_descent.event_offset``; ``supports`` index ``normals`` and the rows
    ``touching`` of ``rel``."""
    supports = list(supports)
    if len(supports) == 2:
        a, b = supports
        centre, rho, e1, e2, limits = _groove(rel[touching[a]], rel[touching[b]], normals[a],
                                              normals[b], u)
        lost = limits[:2] * rho < descent.EVENT_TOL
        if lost.any():
            supports = [b] if lost[0] else [a]
        else:
            theta = _roll_along_circle(centre, rho, e1, e2, min(cap / rho, limits.min()), rel,
                                       reach, touching[[a, b]], z, r)
            return centre + rho * (np.cos(theta) * e1 + np.sin(theta) * e2)
    if len(supports) == 1:
        centre = rel[touching[supports[0]]]
        rho = np.sqrt(_square_norm(centre[None])[0])
        e1 = normals[supports[0]]
        e2 = u - (u @ e1) * e1
        e2 /= np.linalg.norm(e2)
        limit = float(_crossing(0.0, e1[2], e2[2], np.pi))
        if limit * rho >= descent.EVENT_TOL:
            theta = _roll_along_circle(centre, rho, e1, e2, min(cap / rho, limit), rel, reach,
                                       touching[supports], z, r)
            return centre + rho * (np.cos(theta) * e1 + np.sin(theta) * e2)
    return _first_hit(rel, reach, np.zeros(3), u, cap, z, r) * u


def lift(i, pos, radii, absent, lx, ly) -> None:
    """Reference of ``_kernels_cells.lift``."""
    others = np.flatnonzero((np.arange(len(radii)) != i) & ~absent)
    reach = radii[i] + radii[others]
    while True:
        rel = _offsets(pos[others], pos[i], lx, ly)
        overlapping = _square_norm(rel) < reach * reach * (1.0 - 1e-12)
        if not overlapping.any():
            return
        lateral = rel[overlapping, 0] * rel[overlapping, 0] + rel[overlapping, 1] * rel[
            overlapping, 1]
        clear = pos[others[overlapping], 2] + np.sqrt(reach[overlapping] ** 2 - lateral)
        pos[i, 2] = max(pos[i, 2], float(clear.max()))


def _contacts(i, pos, radii, absent, lx, ly, eps):
    """Grain i's view of the present grains: ``(others, rel, reach, touching, normals)``,
    their indices, offsets and sums of radii, which of them it touches (gap below ``eps``
    of the sum of radii) and the unit normals from those to it."""
    others = np.flatnonzero((np.arange(len(radii)) != i) & ~absent)
    rel = _offsets(pos[others], pos[i], lx, ly)
    reach = radii[i] + radii[others]
    dist2 = _square_norm(rel)
    touching = dist2 < (reach * (1.0 + eps)) ** 2
    normals = -rel[touching] / np.sqrt(dist2[touching])[:, None]
    return others, rel, reach, touching, normals


def resting_supports(i, pos, radii, absent, lx, ly, eps) -> tuple[int, int, int]:
    """Reference of ``_kernels_settle.record_rest``: the supports of a grain found stable,
    every triplet of its contacts solved with ``numpy.linalg.solve``."""
    if pos[i, 2] - radii[i] <= eps * 2.0 * radii[i]:
        return (settle.FLOOR,) * 3
    others, _, _, touching, normals = _contacts(i, pos, radii, absent, lx, ly, eps)
    ids = others[touching]
    holding = []
    for trio in itertools.combinations(range(len(ids)), 3):
        matrix = normals[list(trio)].T
        if not abs(np.linalg.det(matrix)) >= descent.DET_TOL:
            continue
        lowest = float(np.linalg.solve(matrix, [0.0, 0.0, 1.0]).min())
        if lowest >= -descent.LAMBDA_TOL:
            holding.append((lowest, tuple(sorted(int(ids[t]) for t in trio))))
    if not holding:
        return (settle.NO_SUPPORT,) * 3
    best = max(lowest for lowest, _ in holding)
    return min(trio for lowest, trio in holding
               if lowest >= max(best - settle.REST_TIE, -descent.LAMBDA_TOL))


def visit(i, pos, radii, mobile, absent, lx, ly, fall_step, roll_step, eps, events,
          dirty) -> int:
    """Reference of ``_kernels_settle.visit``."""
    ri = radii[i]
    x = pos[i].copy()
    if x[2] - ri <= eps * 2.0 * ri:
        return settle.VISIT_STABLE
    others, rel, reach, touching, normals = _contacts(i, pos, radii, absent, lx, ly, eps)
    g, stable, supports = cone_residual(normals)
    if stable:
        return settle.VISIT_STABLE
    u = -g / np.sqrt(g @ g)
    offset = np.zeros(3)
    if events:
        offset = _event_offset(rel, reach, np.flatnonzero(touching), normals, supports, u,
                               fall_step, x[2], ri)
    if offset @ offset < descent.EVENT_TOL ** 2:
        step = roll_step if touching.any() else fall_step
        offset = _first_hit(rel, reach, np.zeros(3), u, step, x[2], ri) * u
        if touching.any():
            drop = _first_hit(rel, reach, offset, np.array([0.0, 0.0, -1.0]), roll_step,
                              x[2] + offset[2], ri)
            offset[2] -= drop
    moved = np.array([_wrap(x[0] + offset[0], lx), _wrap(x[1] + offset[1], ly),
                      max(x[2] + offset[2], ri)])
    if np.array_equal(moved, x):
        return settle.VISIT_STUCK
    pos[i] = moved
    dirty[others[touching & mobile[others]]] = True
    return settle.VISIT_MOVED


def shake_cycle(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, mc_bias,
                fall_step, roll_step, eps, sequential, layer, events, max_sweeps,
                cell_capacity, supports, state, stats):
    """Reference of ``_kernels.shake_cycle``, same arguments: changes ``pos`` and the generator
    ``state`` in place and fills ``stats``. ``cell_capacity`` is unused (no cell lists)."""
    rng = SplitMix64(int(state[0]))
    counts = _cycle(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, mc_bias,
                    fall_step, roll_step, eps, sequential, layer, events, max_sweeps, supports,
                    rng)
    state[0] = rng.state
    stats[:] = 0.0
    for key, column in (("mc_accepted", k.STAT_MC_ACCEPTED), ("sweeps", k.STAT_SWEEPS),
                        ("visits", k.STAT_VISITS), ("moves", k.STAT_MOVES),
                        ("stuck", k.STAT_STUCK), ("left", k.STAT_LEFT)):
        stats[column] = counts[key]


def _dilate(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step) -> float:
    """The dilation of a cycle on ``pos`` in place; the ceiling of its MC phase."""
    pos[mobile, 2] *= 1.0 + amplitude
    ceiling = pos[:, 2].max() + mc_sweeps * mc_step + 2.0 * radii.max()
    # a mobile grain that the dilation pushed into a fixed grain is lifted clear
    fixed_top = (pos[~mobile, 2] + radii[~mobile]).max() if not mobile.all() else -np.inf
    for i in np.flatnonzero(mobile & (pos[:, 2] - radii < fixed_top)):
        lift(i, pos, radii, np.zeros(len(radii), dtype=bool), lx, ly)
    return ceiling


def _mc_trial(i, pos, radii, lx, ly, mc_step, mc_bias, ceiling, rng: SplitMix64) -> bool:
    """One MC trial move of grain i; whether it was accepted (and made)."""
    trial = [pos[i, 0] + mc_step * (2.0 * rng.uniform() - 1.0),
             pos[i, 1] + mc_step * (2.0 * rng.uniform() - 1.0),
             pos[i, 2] + mc_step * (2.0 * rng.uniform() - 1.0 - mc_bias)]
    if trial[2] < radii[i] or trial[2] > ceiling:
        return False
    trial[0], trial[1] = _wrap(trial[0], lx), _wrap(trial[1], ly)
    others = np.arange(len(radii)) != i
    rel = _offsets(pos[others], trial, lx, ly)
    reach = radii[i] + radii[others]
    if np.all(_square_norm(rel) >= reach * reach):
        pos[i] = trial
        return True
    return False


def _cycle(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, mc_bias,
           fall_step, roll_step, eps, sequential, layer, events, max_sweeps, supports,
           rng: SplitMix64) -> dict:
    """One cycle on ``pos`` in place; the counts of the kernel's stats."""
    n = len(radii)
    ceiling = _dilate(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step)
    accepted = 0
    for _ in range(mc_sweeps):
        order = list(np.flatnonzero(mobile))
        rng.shuffle(order)
        for i in order:
            accepted += _mc_trial(i, pos, radii, lx, ly, mc_step, mc_bias, ceiling, rng)
    dirty = mobile.copy()
    absent = np.zeros(n, dtype=bool)
    stuck = np.zeros(n, dtype=bool)
    waiting, heights = [], np.zeros(0)
    if layer > 0.0 and not sequential:
        # layered: all grains wait, lowest first; a layer arrives when the present ones rest
        grains = np.flatnonzero(mobile)
        rank = np.argsort(pos[grains, 2], kind="mergesort")
        waiting, heights = list(grains[rank]), pos[grains[rank], 2].copy()
        absent[grains] = True
    next_wait = 0
    sweeps = visits = moves = 0
    while True:
        queue = list(np.flatnonzero(dirty & ~absent))
        if not queue and next_wait < len(waiting):
            arrived = [i for i, h in zip(waiting[next_wait:], heights[next_wait:], strict=True)
                       if h < heights[next_wait] + layer]
            next_wait += len(arrived)
            absent[arrived] = False
            for i in arrived:
                lift(i, pos, radii, absent, lx, ly)
            continue
        if not queue or sweeps >= max_sweeps:
            break
        sweeps += 1
        if sequential:
            queue = [queue[r] for r in np.argsort(pos[queue, 2], kind="mergesort")]
            absent[queue] = True
        else:
            rng.shuffle(queue)
        for i in queue:
            if sequential:
                absent[i] = False
                lift(i, pos, radii, absent, lx, ly)
            while True:
                dirty[i] = False
                visits += 1
                outcome = visit(i, pos, radii, mobile, absent, lx, ly, fall_step, roll_step,
                                eps, events, dirty)
                if len(supports) and outcome == settle.VISIT_STABLE:
                    supports[i] = resting_supports(i, pos, radii, absent, lx, ly, eps)
                stuck[i] = outcome == settle.VISIT_STUCK
                if outcome != settle.VISIT_MOVED:
                    break
                moves += 1
                dirty[i] = True
                if not sequential or visits >= max_sweeps * n:
                    break
    return {"mc_accepted": accepted, "sweeps": sweeps, "visits": visits, "moves": moves,
            "stuck": int(stuck.sum()), "left": int(dirty.sum())}


def shake_cycle_domains(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step, mc_bias,
                        fall_step, roll_step, eps, events, max_sweeps, n_slabs, cell_capacity,
                        supports, state, stats):
    """Reference of ``_kernels.shake_cycle_domains``, same arguments (``cell_capacity`` is
    unused): the slabs of a colour phase run one after the other, which gives what they give
    in parallel since they touch disjoint grains."""
    rng = SplitMix64(int(state[0]))
    n = len(radii)
    stats[:] = 0.0
    ceiling = _dilate(pos, radii, mobile, lx, ly, amplitude, mc_sweeps, mc_step)
    streams = [SplitMix64(rng.next_u64()) for _ in range(n_slabs)]
    state[0] = rng.state
    # the kernels' cell columns across x
    columns = max(1, int(lx / (2.0 * radii.max() * (1.0 + eps))))
    width = lx / columns

    def sweep(wanted):
        """(slab, grain) of one sweep: per colour phase and slab, the wanted grains now in
        the slab and not yet visited in this sweep, in index order, shuffled by its stream."""
        visited = np.zeros(n, dtype=bool)
        for colour in (0, 1):
            column = np.minimum((pos[:, 0] / width).astype(int), columns - 1)
            slab = column * n_slabs // columns
            grains = [np.flatnonzero(wanted & ~visited & (slab == d)) for d in range(n_slabs)]
            for d in range(colour, n_slabs, 2):
                order = list(grains[d])
                streams[d].shuffle(order)
                for i in order:
                    visited[i] = True
                    yield d, i

    for _ in range(mc_sweeps):
        for d, i in sweep(mobile):
            stats[k.STAT_MC_ACCEPTED] += _mc_trial(i, pos, radii, lx, ly, mc_step, mc_bias,
                                                   ceiling, streams[d])
    dirty = mobile.copy()
    absent = np.zeros(n, dtype=bool)
    stuck = np.zeros(n, dtype=bool)
    while stats[k.STAT_SWEEPS] < max_sweeps:
        visits = stats[k.STAT_VISITS]
        for _, i in sweep(dirty):
            dirty[i] = False
            stats[k.STAT_VISITS] += 1
            outcome = visit(i, pos, radii, mobile, absent, lx, ly, fall_step, roll_step, eps,
                            events, dirty)
            if len(supports) and outcome == settle.VISIT_STABLE:
                supports[i] = resting_supports(i, pos, radii, absent, lx, ly, eps)
            stuck[i] = outcome == settle.VISIT_STUCK
            if outcome == settle.VISIT_MOVED:
                stats[k.STAT_MOVES] += 1
                dirty[i] = True
        if stats[k.STAT_VISITS] == visits:
            break
        stats[k.STAT_SWEEPS] += 1
    stats[k.STAT_STUCK] = stuck.sum()
    stats[k.STAT_LEFT] = dirty.sum()


def random_base(lx: float, ly: float, diameter: float, attempts: int,
                state: np.ndarray) -> np.ndarray:
    """Reference of ``_kernels.random_base``: every accepted disc tested against all others."""
    rng = SplitMix64(int(state[0]))
    xy = np.empty((0, 2))
    for _ in range(attempts):
        point = np.array([rng.uniform() * lx, rng.uniform() * ly])
        delta = xy - point
        for axis, length in ((0, lx), (1, ly)):
            column = delta[:, axis]
            column[column > 0.5 * length] -= length
            column[column < -0.5 * length] += length
        if np.all(delta[:, 0] * delta[:, 0] + delta[:, 1] * delta[:, 1] >= diameter * diameter):
            xy = np.vstack([xy, point])
    state[0] = rng.state
    return xy
