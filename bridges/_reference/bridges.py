"""Plain-Python reference of the bridge kernels in ``bridges._bridge_kernels``.

Written for clarity, not speed: one grain, one triplet, one bridge at a time, with
``numpy.linalg.solve`` where the kernel uses Cramer's rule and dictionaries where it uses
stamps. The tests check the kernels against it on small packings and ``make bench`` times it
as the straightforward implementation of the same rules. Same arguments and results as the
kernels.
"""

from __future__ import annotations

from collections import deque
from itertools import combinations

import numpy as np

from bridges._bridge_kernels import (
    AXIS_CHAIN,
    AXIS_PCA,
    EXTENSION_MAIN_AXIS,
    FLOOR,
    NO_SUPPORT,
    RULE_LOWEST_CENTROID,
    TIE,
)


def _image(delta, lx, ly):
    delta = np.array(delta, dtype=float)
    if lx > 0:
        delta[0] -= lx * np.round(delta[0] / lx)
        delta[1] -= ly * np.round(delta[1] / ly)
    return delta


def stabilising_triplets(centres, radii, lx, ly, indptr, neighbours, grounded, rule,
                         eps_det, eps_lam, scale):
    quantum = TIE * scale
    tie_tol = quantum if rule == RULE_LOWEST_CENTROID else quantum * scale
    n = len(centres)
    triplets = np.full((n, 3), NO_SUPPORT, dtype=np.int64)
    min_multiplier = np.full(n, np.nan)
    n_stabilising = np.zeros(n, dtype=np.int64)
    for i in range(n):
        if grounded[i]:
            triplets[i] = FLOOR
            continue
        candidates = []
        for triple in combinations(neighbours[indptr[i]:indptr[i + 1]], 3):
            deltas = [_image(centres[i] - centres[j], lx, ly) for j in triple]
            with np.errstate(invalid="ignore", divide="ignore"):  # coincident centres: NaN
                normals = np.array([d / np.linalg.norm(d) for d in deltas]).T
            # "not >=" so that a NaN (a normal of coincident centres) fails the test
            if not abs(np.linalg.det(normals)) >= eps_det:
                continue
            multipliers = np.linalg.solve(normals, [0.0, 0.0, 1.0])
            if not multipliers.min() >= -eps_lam:
                continue
            if rule == RULE_LOWEST_CENTROID:
                score = np.mean([-d[2] for d in deltas])  # heights relative to the grain
            else:
                score = np.mean([(np.linalg.norm(d) - radii[i] - radii[j]) ** 2
                                 for d, j in zip(deltas, triple, strict=True)])
            # the supports' positions relative to the grain, on the grid of the tie
            # tolerance, in lexicographic order
            geometry = sorted(tuple(np.round(-d / quantum)) for d in deltas)
            candidates.append((score, multipliers.min(), geometry,
                               sorted(int(j) for j in triple)))
        n_stabilising[i] = len(candidates)
        if not candidates:
            continue
        best = _choice(candidates, tie_tol, eps_lam)
        triplets[i] = best[3]
        min_multiplier[i] = best[1]
    return triplets, min_multiplier, n_stabilising


def _choice(candidates, tie_tol, eps_lam):
    """Lowest score; within ``tie_tol`` of it, the largest smallest multiplier; within
    ``eps_lam`` of that, the first geometry."""
    lowest = min(score for score, *_ in candidates)
    near = [c for c in candidates if c[0] <= lowest + tie_tol]
    largest = max(low for _, low, *_ in near)
    return min((c for c in near if c[1] >= largest - eps_lam), key=lambda c: c[2])


def _nearer_first(p0, p1, reference):
    d0, d1 = np.linalg.norm(p0 - reference), np.linalg.norm(p1 - reference)
    if abs(d0 - d1) > 1e-9 * (d0 + d1):
        return d0 < d1
    u, v = p1 - p0, reference - p0
    return u[0] * v[1] - u[1] * v[0] > 0.0


def _upward_normal(p0, p1, p2, area_weighted):
    u, v = p1 - p0, p2 - p0
    normal = np.cross(u, v)
    length = np.linalg.norm(normal)
    if length <= 1e-12 * np.linalg.norm(u) * np.linalg.norm(v) or length == 0:
        return None
    if normal[2] < 0:
        normal = -normal
    return normal / 2 if area_weighted else normal / length


def _angle(vector):
    length = np.linalg.norm(vector)
    return np.nan if length == 0 else float(np.arccos(np.clip(vector[2] / length, -1, 1)))


class _Unwrapped:
    """One bridge's grains at unwrapped positions: each placed once, at its minimum image
    from the grain it was reached from; ``wraps`` turns True when a grain is reached again
    at another image (the bridge closes on itself around the box)."""

    def __init__(self, centres, lx, ly, root):
        self.centres, self.lx, self.ly = centres, lx, ly
        self.position = {root: np.array(centres[root], dtype=float)}
        self.wraps = False

    def beside(self, grain, anchor):
        """Where ``grain`` sits at its minimum image from the placed ``anchor``."""
        return self.position[anchor] + _image(self.centres[grain] - self.centres[anchor],
                                              self.lx, self.ly)

    def place(self, grain, anchor):
        """Place ``grain`` beside ``anchor`` unless it is placed already, and then note
        whether it sits at another image; True when placed now."""
        if grain not in self.position:
            self.position[grain] = self.beside(grain, anchor)
            return True
        if self.lx > 0:
            step = self.beside(grain, anchor) - self.position[grain]
            self.wraps |= bool(abs(step[0]) > self.lx / 2 or abs(step[1]) > self.ly / 2)
        return False


def _unwrap_members(members, neighbours, unwrapped):
    """Place the members by breadth-first search over mutual edges, from the first."""
    queue = deque([members[0]])
    while queue:
        current = queue.popleft()
        for other in neighbours[current]:
            if unwrapped.place(other, current):
                queue.append(other)


def _path_order(members, neighbours):
    """The members of a linear bridge along its path, from the end with the smaller index."""
    ends = [m for m in members if len(neighbours[m]) <= 1]
    order = [ends[0]]
    while len(order) < len(members):
        order.append(next(o for o in neighbours[order[-1]]
                          if len(order) < 2 or o != order[-2]))
    return order


def _base_chain(k, order, linear, triplets, label, unwrapped):
    """Every member's base supports in member order, placed from the member, a support
    repeated by the next member once; the two of a linear bridge's member side by side."""
    chain = []
    for q, member in enumerate(order):
        chosen = []
        for support in triplets[member]:
            support = int(support)
            if support >= 0 and label[support] != k:
                unwrapped.place(support, member)
                chosen.append(support)
        if len(chosen) == 2 and linear:
            neighbour = order[1] if q == 0 else order[q - 1]
            # images relative to the member: the same whoever placed the grains first
            near = [unwrapped.beside(g, member) for g in (*chosen, neighbour)]
            if _nearer_first(*near) == (q == 0):
                chosen.reverse()
        for support in chosen:
            if not chain or chain[-1] != support:
                chain.append(support)
    return chain


def _spans_box(grains, unwrapped):
    """Whether a bridge of ``grains`` spans the periodic box: one reached at two images, or
    all of them wider than half the box in x or y."""
    if unwrapped.lx <= 0 or unwrapped.wraps:
        return unwrapped.wraps
    every = np.array([unwrapped.position[g] for g in grains])
    width = every.max(axis=0) - every.min(axis=0)
    return bool(width[0] > unwrapped.lx / 2 or width[1] > unwrapped.ly / 2)


def _triangles(order, chain, linear, axis, triplets, unwrapped):
    """The triangles whose normals make up the main axis: three consecutive grains of a
    linear bridge's base chain (axis chain), or each member's three supports; each
    triangle's vertices at their minimum images relative to one grain (its first base
    particle, or the member it holds), whoever placed them first."""
    if axis == AXIS_CHAIN and linear:
        return [[unwrapped.beside(int(v), chain[t]) for v in chain[t:t + 3]]
                for t in range(len(chain) - 2)]
    return [[unwrapped.beside(int(v), m) for v in triplets[m]] for m in order]


def _triangle_axis(triangles, area_weighted):
    """The sum of the triangles' upward normals (flat ones left out) and each one's tilt."""
    normals = [_upward_normal(*tri, area_weighted) for tri in triangles]
    normals = [nm for nm in normals if nm is not None]
    main_axis = np.sum(normals, axis=0) if normals else np.zeros(3)
    return main_axis, [_angle(nm) for nm in normals]


def _pca_axis(points):
    """The direction of least spread of the base ``points``, turned up (zeros for fewer
    than three)."""
    if len(points) < 3:
        return np.zeros(3)
    _, vectors = np.linalg.eigh((points - points.mean(0)).T @ (points - points.mean(0)))
    return vectors[:, 0] * np.sign(vectors[2, 0] or 1.0)


def _base_extension(points, main_axis, extension):
    """Radius of gyration of the base ``points`` about an axis through their centroid."""
    centred = points - points.mean(axis=0)
    if extension == EXTENSION_MAIN_AXIS:
        length = np.linalg.norm(main_axis)
        direction = main_axis / length if length else np.full(3, np.nan)
    else:
        direction = np.array([0.0, 0.0, 1.0])
    squared = np.sum(centred ** 2, axis=1) - (centred @ direction) ** 2
    return float(np.sqrt(max(squared.mean(), 0.0)))


def bridge_descriptors(centres, lx, ly, triplets, label, bridge_indptr, bridge_members,
                       adj_indptr, adj, linear, axis, area_weighted, extension):
    """Reference of :func:`bridges._bridge_kernels.bridge_descriptors`, in its phases:
    the members unwrapped and put in order, the base chain and the base, whether the bridge
    spans the box, the main axis and its links, the base extension."""
    neighbours = {i: list(adj[adj_indptr[i]:adj_indptr[i + 1]]) for i in range(len(centres))}
    ordered_all, base_all, base_indptr, links_all, link_indptr = [], [], [0], [], [0]
    base_extension, theta, end_to_end, spans_box = [], [], [], []
    for k in range(len(bridge_indptr) - 1):
        members = [int(m) for m in bridge_members[bridge_indptr[k]:bridge_indptr[k + 1]]]
        unwrapped = _Unwrapped(centres, lx, ly, members[0])
        _unwrap_members(members, neighbours, unwrapped)
        if linear[k]:
            order = _path_order(members, neighbours)
            end_to_end.append(float(np.linalg.norm(unwrapped.position[order[0]]
                                                   - unwrapped.position[order[-1]])))
        else:
            order = members
            end_to_end.append(np.nan)
        chain = _base_chain(k, order, linear[k], triplets, label, unwrapped)
        base = list(dict.fromkeys(chain))
        points = np.array([unwrapped.position[b] for b in base]).reshape(-1, 3)
        spans_box.append(_spans_box(order + base, unwrapped))
        if axis == AXIS_PCA:
            main_axis, links = _pca_axis(points), []
        else:
            main_axis, links = _triangle_axis(
                _triangles(order, chain, linear[k], axis, triplets, unwrapped), area_weighted)
        links_all.extend(links)
        link_indptr.append(len(links_all))
        theta.append(_angle(main_axis) if axis == AXIS_PCA or links else np.nan)
        base_extension.append(_base_extension(points, main_axis, extension) if base else np.nan)
        ordered_all.extend(order)
        base_all.extend(base)
        base_indptr.append(len(base_all))
    return (np.array(ordered_all, dtype=np.int64), np.array(base_indptr, dtype=np.int64),
            np.array(base_all, dtype=np.int64), np.array(base_extension),
            np.array(theta), np.array(end_to_end), np.array(link_indptr, dtype=np.int64),
            np.array(links_all, dtype=float), np.array(spans_box, dtype=bool))
