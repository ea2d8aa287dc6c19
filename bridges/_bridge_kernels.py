"""Numba kernels of bridge identification: stabilising triplets and bridge descriptors.

Plain C-contiguous arrays in and out, no user-facing errors: ``bridges.supports`` and
``bridges.find_bridges`` validate their input and call these. ``bridges._reference.bridges``
holds a plain-Python implementation of the same rules that the tests compare against.

Conventions shared with the reference:
- ``lx, ly``: lateral box lengths; ``lx <= 0`` means not periodic.
- contacts as CSR: the neighbours of grain ``i`` are ``neighbours[indptr[i]:indptr[i+1]]``.
- a support row is three grain indices, or ``FLOOR`` three times, or ``NO_SUPPORT`` three times.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

FLOOR = -2
NO_SUPPORT = -1

RULE_LOWEST_CENTROID = 0
RULE_LOWEST_SEPARATION = 1

AXIS_CHAIN = 0
AXIS_MEMBER_TRIANGLES = 1
AXIS_PCA = 2

EXTENSION_VERTICAL = 0
EXTENSION_MAIN_AXIS = 1

# Two triplet scores, or two support positions, are equal within this fraction of the grains'
# length scale (its square for squared gaps): far below any measured difference, far above
# the round-off of coordinates near the packing.
TIE = 1e-12

# Coordinates unwrapped across the periodic boundary, bridge by bridge: ``position`` (N, 3)
# of the grains that bridge k placed (``stamp`` k), from the ``centres`` (N, 3) in a box
# ``lx`` by ``ly`` (``lx <= 0``: not periodic).
Unwrapping = namedtuple("Unwrapping", ["centres", "lx", "ly", "position", "stamp"])


# The kernels spell out their 3-vector arithmetic component by component: numba compiles a
# whole-array expression or row assignment (``position[i] = a + b``) through its broadcasting
# machinery, which made up most of the first run's compilation time; the arithmetic, and so
# every result, is the same. Division follows numpy's error model, as the whole-array
# expressions did: a zero distance (grains at one point) gives inf or NaN, which the cone test
# refuses, instead of raising ZeroDivisionError.


@njit(cache=True, error_model="numpy")
def _displacement(centres, grain, anchor, lx, ly):
    """Minimum image of ``centres[grain] - centres[anchor]``, a new (3,) array."""
    out = np.empty(3)
    for c in range(3):
        out[c] = centres[grain, c] - centres[anchor, c]
    if lx > 0.0:
        out[0] -= lx * np.round(out[0] / lx)
        out[1] -= ly * np.round(out[1] / ly)
    return out


@njit(cache=True, error_model="numpy")
def _beside(grain, anchor, unwrapping):
    """The image of ``grain`` nearest the placed ``anchor``, a new (3,) array."""
    u = unwrapping
    step = _displacement(u.centres, grain, anchor, u.lx, u.ly)
    for c in range(3):
        step[c] += u.position[anchor, c]
    return step


@njit(cache=True, error_model="numpy")
def _place(grain, anchor, k, unwrapping):
    """Unwrap ``grain`` next to the placed ``anchor`` unless bridge ``k`` placed it already;
    True when it was placed now."""
    if unwrapping.stamp[grain] == k:
        return False
    unwrapping.stamp[grain] = k
    placed = _beside(grain, anchor, unwrapping)
    for c in range(3):
        unwrapping.position[grain, c] = placed[c]
    return True


@njit(cache=True, error_model="numpy")
def _wraps(grain, anchor, unwrapping):
    """Whether the placed ``grain`` sits at another periodic image than the minimum image
    from the placed ``anchor`` says: the bridge then closes on itself around the box."""
    u = unwrapping
    if u.lx <= 0.0:
        return False
    step = _displacement(u.centres, grain, anchor, u.lx, u.ly)
    return (abs(u.position[anchor, 0] + step[0] - u.position[grain, 0]) > 0.5 * u.lx
            or abs(u.position[anchor, 1] + step[1] - u.position[grain, 1]) > 0.5 * u.ly)


@njit(cache=True, error_model="numpy")
def _triple(a, b, c):
    """a . (b x c)."""
    return (a[0] * (b[1] * c[2] - b[2] * c[1])
            + a[1] * (b[2] * c[0] - b[0] * c[2])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))


@njit(cache=True, error_model="numpy")
def _row_less(rows, p, q):
    """Whether ``rows[p]`` comes before ``rows[q]`` lexicographically (x, then y, then z)."""
    for c in range(3):
        if rows[p, c] != rows[q, c]:
            return rows[p, c] < rows[q, c]
    return False


@njit(cache=True, error_model="numpy")
def _sorted3(rows, a, b, c):
    """The row indices a, b, c in the lexicographic order of their rows."""
    if _row_less(rows, b, a):
        a, b = b, a
    if _row_less(rows, c, b):
        b, c = c, b
    if _row_less(rows, b, a):
        a, b = b, a
    return a, b, c


@njit(cache=True, error_model="numpy")
def _geometry_less(rows, first, second):
    """Whether the triplet ``first`` (three row indices) comes before ``second`` in the
    geometric tie-break: each triplet's support positions relative to the grain, sorted,
    compared lexicographically."""
    p = _sorted3(rows, first[0], first[1], first[2])
    q = _sorted3(rows, second[0], second[1], second[2])
    for t in range(3):
        if _row_less(rows, p[t], q[t]):
            return True
        if _row_less(rows, q[t], p[t]):
            return False
    return False


@njit(cache=True, error_model="numpy")
def stabilising_triplets(centres, radii, lx, ly, indptr, neighbours, grounded, rule,
                         eps_det, eps_lam, scale):
    """Each grain's stabilising triplet by the cone test and the chosen ranking rule.

    The triplet chosen has the lowest score; among those within ``TIE`` of it (relative to
    ``scale``, the grains' length, or its square for squared gaps), the largest smallest
    multiplier; among those within ``eps_lam`` of that, the first in the geometric order of
    :func:`_geometry_less`, on support positions rounded to ``TIE * scale``. Each step looks
    at every candidate, so the choice does not depend on the order in which the contacts are
    listed.

    Returns ``(triplets (N, 3) int64, min_multiplier (N,) float64, n_stabilising (N,) int64)``;
    ``min_multiplier`` is the smallest cone multiplier of the chosen triplet (NaN when none)
    and ``n_stabilising`` the number of triplets that pass the cone test.
    """
    n = centres.shape[0]
    triplets = np.full((n, 3), NO_SUPPORT, dtype=np.int64)
    min_multiplier = np.full(n, np.nan)
    n_stabilising = np.zeros(n, dtype=np.int64)
    quantum = TIE * scale
    tie_tol = quantum if rule == RULE_LOWEST_CENTROID else quantum * scale
    for i in range(n):
        if grounded[i]:
            triplets[i, :] = FLOOR
            continue
        start = indptr[i]
        m = indptr[i + 1] - start
        if m < 3:
            continue
        normals = np.empty((m, 3))
        # support positions relative to the grain, on a grid of the tie tolerance so that
        # round-off cannot order positions that are equal: the geometry that breaks ties
        offsets = np.empty((m, 3))
        score = np.empty(m)
        for a in range(m):
            j = neighbours[start + a]
            delta = _displacement(centres, i, j, lx, ly)
            distance = np.sqrt(delta[0] ** 2 + delta[1] ** 2 + delta[2] ** 2)
            for dim in range(3):
                normals[a, dim] = delta[dim] / distance
                offsets[a, dim] = np.round(-delta[dim] / quantum)
            if rule == RULE_LOWEST_CENTROID:
                # heights relative to the grain: the same ranking as absolute heights, with
                # no digits lost to the magnitude of the coordinates
                score[a] = -delta[2]
            else:
                gap = distance - radii[i] - radii[j]
                score[a] = gap * gap
        n_triplets = m * (m - 1) * (m - 2) // 6
        members = np.empty((n_triplets, 3), dtype=np.int64)
        scores = np.empty(n_triplets)
        lows = np.empty(n_triplets)
        count = 0
        for a in range(m - 2):
            for b in range(a + 1, m - 1):
                for c in range(b + 1, m):
                    det = _triple(normals[a], normals[b], normals[c])
                    # "not >=" so that a NaN (a normal of coincident centres) fails too
                    if not abs(det) >= eps_det:
                        continue
                    # Cramer's rule for z = la n_a + lb n_b + lc n_c: only z-components of
                    # the cross products enter, since the right-hand side is z.
                    la = (normals[b, 0] * normals[c, 1] - normals[b, 1] * normals[c, 0]) / det
                    lb = (normals[c, 0] * normals[a, 1] - normals[c, 1] * normals[a, 0]) / det
                    lc = (normals[a, 0] * normals[b, 1] - normals[a, 1] * normals[b, 0]) / det
                    if not (la >= -eps_lam and lb >= -eps_lam and lc >= -eps_lam):
                        continue
                    members[count, 0] = a
                    members[count, 1] = b
                    members[count, 2] = c
                    scores[count] = (score[a] + score[b] + score[c]) / 3.0
                    lows[count] = min(la, min(lb, lc))
                    count += 1
        n_stabilising[i] = count
        if count == 0:
            continue
        best_score = scores[:count].min()
        best_low = -np.inf
        for t in range(count):
            if scores[t] <= best_score + tie_tol:
                best_low = max(best_low, lows[t])
        best = -1
        for t in range(count):
            if (scores[t] <= best_score + tie_tol and lows[t] >= best_low - eps_lam
                    and (best < 0 or _geometry_less(offsets, members[t], members[best]))):
                best = t
        ja = neighbours[start + members[best, 0]]
        jb = neighbours[start + members[best, 1]]
        jc = neighbours[start + members[best, 2]]
        if ja > jb:
            ja, jb = jb, ja
        if jb > jc:
            jb, jc = jc, jb
        if ja > jb:
            ja, jb = jb, ja
        triplets[i, 0] = ja
        triplets[i, 1] = jb
        triplets[i, 2] = jc
        min_multiplier[i] = lows[best]
    return triplets, min_multiplier, n_stabilising


@njit(cache=True, error_model="numpy")
def _length(v):
    """Euclidean length of a (3,) vector, summed in the order ``np.sum`` sums."""
    total = 0.0
    for c in range(3):
        total += v[c] ** 2
    return np.sqrt(total)


@njit(cache=True, error_model="numpy")
def _distance(p, q):
    """Euclidean distance between two (3,) points, summed in the order ``np.sum`` sums."""
    total = 0.0
    for c in range(3):
        total += (p[c] - q[c]) ** 2
    return np.sqrt(total)


@njit(cache=True, error_model="numpy")
def _nearer_first(p0, p1, reference):
    """Whether p0 is nearer ``reference`` than p1.

    Equal distances (within 1e-9 relative, e.g. a symmetric pair) are ordered by handedness
    seen from above, so that the order survives translation, rotation and relabelling.
    """
    d0 = _distance(p0, reference)
    d1 = _distance(p1, reference)
    if abs(d0 - d1) > 1e-9 * (d0 + d1):
        return d0 < d1
    return ((p1[0] - p0[0]) * (reference[1] - p0[1])
            - (p1[1] - p0[1]) * (reference[0] - p0[0])) > 0.0


@njit(cache=True, error_model="numpy")
def _upward_normal(p0, p1, p2, area_weighted):
    """Upward normal of the triangle p0 p1 p2 (unit, or of length = area); zeros if flat."""
    u = np.empty(3)
    v = np.empty(3)
    for c in range(3):
        u[c] = p1[c] - p0[c]
        v[c] = p2[c] - p0[c]
    normal = np.empty(3)
    normal[0] = u[1] * v[2] - u[2] * v[1]
    normal[1] = u[2] * v[0] - u[0] * v[2]
    normal[2] = u[0] * v[1] - u[1] * v[0]
    length = np.sqrt(normal[0] ** 2 + normal[1] ** 2 + normal[2] ** 2)
    scale = np.sqrt((u[0] ** 2 + u[1] ** 2 + u[2] ** 2) * (v[0] ** 2 + v[1] ** 2 + v[2] ** 2))
    # A triangle of (numerically) collinear points has no normal.
    if scale == 0.0 or length <= 1e-12 * scale:
        return np.zeros(3)
    sign = -1.0 if normal[2] < 0.0 else 1.0
    for c in range(3):
        normal[c] = (sign * normal[c]) / 2.0 if area_weighted else (sign * normal[c]) / length
    return normal


@njit(cache=True, error_model="numpy")
def _local_normal(anchor, a, b, c, unwrapping, area_weighted):
    """Upward normal of the triangle a, b, c, its vertices taken at their minimum images
    relative to ``anchor``: the same whichever member first placed a grain, so that a
    triangle never takes a vertex from another periodic image (numbering-independent)."""
    return _upward_normal(_beside(a, anchor, unwrapping), _beside(b, anchor, unwrapping),
                          _beside(c, anchor, unwrapping), area_weighted)


@njit(cache=True, error_model="numpy")
def _angle_to_vertical(vector):
    length = np.sqrt(vector[0] ** 2 + vector[1] ** 2 + vector[2] ** 2)
    if length == 0.0:
        return np.nan
    return np.arccos(min(1.0, max(-1.0, vector[2] / length)))


@njit(cache=True, error_model="numpy")
def _extent(position, members, base, axis):
    """Width along ``axis`` of the unwrapped members and base particles."""
    low = np.inf
    high = -np.inf
    for group in (members, base):
        for grain in group:
            low = min(low, position[grain, axis])
            high = max(high, position[grain, axis])
    return high - low


# ------------------------------------------------------------- the phases of a bridge's descriptors
@njit(cache=True, error_model="numpy")
def _unwrap_members(k, members, adj_indptr, adj, unwrapping, queue):
    """Unwrap the ``members`` of bridge k by breadth-first search over mutual edges, from the
    first; whether an edge closes the bridge on itself around the box. ``queue`` is scratch
    as long as ``members``."""
    root = members[0]
    for c in range(3):
        unwrapping.position[root, c] = unwrapping.centres[root, c]
    unwrapping.stamp[root] = k
    queue[0] = root
    head = 0
    tail = 1
    wraps = False
    while head < tail:
        current = queue[head]
        head += 1
        for e in range(adj_indptr[current], adj_indptr[current + 1]):
            other = adj[e]
            if _place(other, current, k, unwrapping):
                queue[tail] = other
                tail += 1
            elif _wraps(other, current, unwrapping):
                wraps = True
    return wraps


@njit(cache=True, error_model="numpy")
def _path_order(members, adj_indptr, adj, ordered):
    """The members of a linear bridge along its path, from the end with the smaller index,
    into ``ordered``."""
    first = -1
    for member in members:
        if adj_indptr[member + 1] - adj_indptr[member] <= 1:
            first = member
            break
    previous = -1
    current = first
    for q in range(len(members)):
        ordered[q] = current
        following = -1
        for e in range(adj_indptr[current], adj_indptr[current + 1]):
            if adj[e] != previous:
                following = adj[e]
                break
        previous = current
        current = following


@njit(cache=True, error_model="numpy")
def _base_chain(k, ordered, linear, triplets, label, unwrapping):
    """The base chain of bridge k (members ``ordered``), its base particles unwrapped from
    the member that first rests on them: ``(chain, wraps)``, wraps True when one is reached
    at two images.

    The chain lists every member's base supports in member order, a support repeated by the
    next member once, so that reversing the path reverses the chain exactly.
    """
    size = len(ordered)
    chain = np.empty(3 * size, dtype=np.int64)
    n_chain = 0
    wraps = False
    for q in range(size):
        member = ordered[q]
        chosen = np.empty(3, dtype=np.int64)
        n_chosen = 0
        for t in range(3):
            support = triplets[member, t]
            if support >= 0 and label[support] != k:
                if (not _place(support, member, k, unwrapping)
                        and _wraps(support, member, unwrapping)):
                    wraps = True
                chosen[n_chosen] = support
                n_chosen += 1
        if n_chosen == 2 and linear:
            # The support nearer the neighbouring member sits on that side: second for
            # the first member, first for every later one.
            neighbour = ordered[1] if q == 0 else ordered[q - 1]
            # images relative to the member: the same whoever placed the grains first
            if _nearer_first(_beside(chosen[0], member, unwrapping),
                             _beside(chosen[1], member, unwrapping),
                             _beside(neighbour, member, unwrapping)) == (q == 0):
                chosen[0], chosen[1] = chosen[1], chosen[0]
        for t in range(n_chosen):
            if n_chain == 0 or chain[n_chain - 1] != chosen[t]:
                chain[n_chain] = chosen[t]
                n_chain += 1
    return chain[:n_chain], wraps


@njit(cache=True, error_model="numpy")
def _distinct(k, chain, listed, out):
    """The grains of ``chain`` without repeats, in chain order, into ``out``: how many.
    ``listed`` marks with k the grains bridge k listed."""
    n = 0
    for t in range(len(chain)):
        if listed[chain[t]] != k:
            listed[chain[t]] = k
            out[n] = chain[t]
            n += 1
    return n


@njit(cache=True, error_model="numpy")
def _add_link(normal, main_axis, link_angles, n_links):
    """Add a triangle's ``normal`` to ``main_axis`` and its tilt to ``link_angles``, unless
    the triangle is flat (zero normal); the links counted now."""
    if normal[2] != 0.0 or normal[0] != 0.0 or normal[1] != 0.0:
        for c in range(3):
            main_axis[c] += normal[c]
        link_angles[n_links] = _angle_to_vertical(normal)
        n_links += 1
    return n_links


@njit(cache=True, error_model="numpy")
def _chain_axis(chain, unwrapping, area_weighted, link_angles):
    """Main axis of a linear bridge: the sum of the upward normals of the triangles of three
    consecutive grains of its base ``chain``; ``(main_axis, n_links)``, the tilt of each
    normal summed in ``link_angles``."""
    main_axis = np.zeros(3)
    n_links = 0
    for t in range(len(chain) - 2):
        normal = _local_normal(chain[t], chain[t], chain[t + 1], chain[t + 2], unwrapping,
                               area_weighted)
        n_links = _add_link(normal, main_axis, link_angles, n_links)
    return main_axis, n_links


@njit(cache=True, error_model="numpy")
def _member_axis(ordered, triplets, unwrapping, area_weighted, link_angles):
    """Main axis from one triangle per member, of its three supports (members or base):
    ``(main_axis, n_links)`` as :func:`_chain_axis`."""
    main_axis = np.zeros(3)
    n_links = 0
    for member in ordered:
        normal = _local_normal(member, triplets[member, 0], triplets[member, 1],
                               triplets[member, 2], unwrapping, area_weighted)
        n_links = _add_link(normal, main_axis, link_angles, n_links)
    return main_axis, n_links


@njit(cache=True, error_model="numpy")
def _pca_axis(base, position):
    """Main axis as the base particles' direction of least spread, turned up (zeros for
    fewer than three)."""
    main_axis = np.zeros(3)
    n_base = len(base)
    if n_base >= 3:
        points = np.empty((n_base, 3))
        for c in range(3):
            mean = 0.0
            for t in range(n_base):
                points[t, c] = position[base[t], c]
                mean += points[t, c]
            mean /= n_base
            for t in range(n_base):
                points[t, c] -= mean
        _, vectors = np.linalg.eigh(points.T @ points)
        sign = -1.0 if vectors[2, 0] < 0.0 else 1.0
        for c in range(3):
            main_axis[c] = sign * vectors[c, 0]
    return main_axis


@njit(cache=True, error_model="numpy")
def _base_extension(base, position, main_axis, extension):
    """Radius of gyration of the (non-empty) ``base`` about an axis through its centroid:
    vertical, or along ``main_axis`` (NaN when that is zero)."""
    n_base = len(base)
    centroid = np.zeros(3)
    for t in range(n_base):
        for c in range(3):
            centroid[c] += position[base[t], c]
    for c in range(3):
        centroid[c] /= n_base
    direction = np.zeros(3)
    direction[2] = 1.0
    if extension == EXTENSION_MAIN_AXIS:
        length = _length(main_axis)
        if length == 0.0:
            direction[2] = np.nan
        else:
            for c in range(3):
                direction[c] = main_axis[c] / length
    total = 0.0
    d = np.empty(3)
    for t in range(n_base):
        for c in range(3):
            d[c] = position[base[t], c] - centroid[c]
        along = d[0] * direction[0] + d[1] * direction[1] + d[2] * direction[2]
        total += d[0] ** 2 + d[1] ** 2 + d[2] ** 2 - along * along
    return np.sqrt(max(total / n_base, 0.0))


@njit(cache=True, error_model="numpy")
def bridge_descriptors(centres, lx, ly, triplets, label, bridge_indptr, bridge_members,
                       adj_indptr, adj, linear, axis, area_weighted, extension):
    """Descriptors of every bridge, on coordinates unwrapped across the periodic boundary.

    ``bridge_members[bridge_indptr[k]:bridge_indptr[k+1]]`` are the members of bridge ``k``
    (sorted), ``label[i]`` the bridge of grain ``i`` (-1 if none), ``adj`` the CSR of mutual
    stabilisation edges, ``linear[k]`` whether the backbone of bridge ``k`` is a simple path.

    Returns ``(ordered_members, base_indptr, base, base_extension, theta, end_to_end,
    link_indptr, link_angles, spans_box)``: members in path order for linear bridges (from
    the end with the smaller index), sorted otherwise; base particles in chain order;
    per-triangle tilt angles of the normals that make up the main axis; whether the bridge
    spans the box (unwrapped members and base wider than half the box in x or y, or a member
    or base particle reached at two different images).

    Bridge by bridge, in phases: the members unwrapped (:func:`_unwrap_members`) and put in
    order (:func:`_path_order`), the base chain (:func:`_base_chain`) and the base, the
    chain without repeats (:func:`_distinct`); the main axis and its links
    (:func:`_chain_axis`, :func:`_member_axis` or :func:`_pca_axis`), the base extension
    (:func:`_base_extension`).
    """
    n_bridges = bridge_indptr.shape[0] - 1
    n = centres.shape[0]
    unwrapping = Unwrapping(centres, lx, ly, np.empty((n, 3)), np.full(n, -1, dtype=np.int64))
    position = unwrapping.position
    listed = np.full(n, -1, dtype=np.int64)
    ordered = np.empty_like(bridge_members)
    base_indptr = np.zeros(n_bridges + 1, dtype=np.int64)
    base = np.empty(3 * bridge_members.shape[0], dtype=np.int64)
    link_indptr = np.zeros(n_bridges + 1, dtype=np.int64)
    link_angles = np.empty(3 * bridge_members.shape[0])
    base_extension = np.full(n_bridges, np.nan)
    theta = np.full(n_bridges, np.nan)
    end_to_end = np.full(n_bridges, np.nan)
    spans_box = np.zeros(n_bridges, dtype=np.bool_)
    queue = np.empty(bridge_members.shape[0], dtype=np.int64)
    n_base_total = 0
    n_links_total = 0
    for k in range(n_bridges):
        start, end = bridge_indptr[k], bridge_indptr[k + 1]
        members = ordered[start:end]
        wraps = _unwrap_members(k, bridge_members[start:end], adj_indptr, adj, unwrapping,
                                queue)
        if linear[k]:
            _path_order(bridge_members[start:end], adj_indptr, adj, members)
            end_to_end[k] = _distance(position[members[0]], position[members[end - start - 1]])
        else:
            for q in range(end - start):
                members[q] = bridge_members[start + q]
        chain, base_wraps = _base_chain(k, members, linear[k], triplets, label, unwrapping)
        n_base = _distinct(k, chain, listed, base[n_base_total:])
        bridge_base = base[n_base_total:n_base_total + n_base]
        n_base_total += n_base
        base_indptr[k + 1] = n_base_total
        spans_box[k] = wraps or base_wraps or (
            lx > 0.0 and (_extent(position, members, bridge_base, 0) > 0.5 * lx
                          or _extent(position, members, bridge_base, 1) > 0.5 * ly))
        links = link_angles[n_links_total:]
        if axis == AXIS_CHAIN and linear[k]:
            main_axis, n_links = _chain_axis(chain, unwrapping, area_weighted, links)
        elif axis == AXIS_PCA:
            main_axis, n_links = _pca_axis(bridge_base, position), 0
        else:
            main_axis, n_links = _member_axis(members, triplets, unwrapping, area_weighted,
                                              links)
        n_links_total += n_links
        link_indptr[k + 1] = n_links_total
        if n_links > 0 or axis == AXIS_PCA:
            theta[k] = _angle_to_vertical(main_axis)
        if n_base > 0:
            base_extension[k] = _base_extension(bridge_base, position, main_axis, extension)
    return (ordered, base_indptr, base[:n_base_total].copy(), base_extension, theta,
            end_to_end, link_indptr, link_angles[:n_links_total].copy(), spans_box)
