"""Contact network of a packing: grain-grain contacts and floor contacts.

Two grains touch when their relative gap is below a tolerance,

    |x_i - x_j| - (r_i + r_j) < tol * (r_i + r_j),

with the minimum image in x and y where the packing is periodic. A grain touches the floor
when ``z_i - r_i - floor <= tol * 2 r_i``. The relative form keeps one tolerance meaningful
for polydisperse packings (``tol * (r_i + r_j)`` is a fraction of the mean pair diameter).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from bridges._geometry import minimum_image
from bridges.packing import Packing

__all__ = ["contacts", "contacts_with_distances", "pair_distances", "touches_floor"]

# The k-d tree prunes with its own rounding; widening its search radius by this relative
# amount keeps every pair the exact gap test would accept.
_SEARCH_SLACK = 1e-9


def _check_packing(packing) -> Packing:
    if not isinstance(packing, Packing):
        raise TypeError(f"expected a bridges.Packing, got {type(packing).__name__}")
    return packing


def _check_tol(tol) -> float:
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        raise ValueError(f"tol must be a real number, got {tol!r}") from None
    if not np.isfinite(tol) or tol <= -1.0:
        raise ValueError(f"tol must be finite and greater than -1, got {tol}")
    return tol


def pair_distances(packing: Packing, pairs: np.ndarray) -> np.ndarray:
    """Centre distances of grain pairs, with the minimum image where periodic.

    Parameters
    ----------
    packing : Packing
    pairs : ndarray of int, shape (M, 2)

    Returns
    -------
    ndarray of float, shape (M,)

    Raises
    ------
    ValueError
        If ``pairs`` is not an (M, 2) array of grain indices of this packing.
    """
    _check_packing(packing)
    pairs = np.asarray(pairs)
    if pairs.size == 0:
        pairs = pairs.reshape(0, 2)
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.dtype.kind not in "iu":
        raise ValueError(f"pairs must be an (M, 2) integer array, got {pairs.dtype} {pairs.shape}")
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= len(packing)):
        raise ValueError(f"pairs hold grain indices outside 0..{len(packing) - 1}")
    return _distances(packing, pairs)


def _distances(packing: Packing, pairs: np.ndarray) -> np.ndarray:
    delta = minimum_image(packing.centres[pairs[:, 0]] - packing.centres[pairs[:, 1]], packing.box)
    return np.sqrt(np.einsum("ij,ij->i", delta, delta))


def contacts(packing: Packing, tol: float) -> np.ndarray:
    """Grain-grain contacts at relative gap tolerance ``tol``.

    Parameters
    ----------
    packing : Packing
    tol : float
        Relative gap tolerance (> -1): ``i`` and ``j`` touch when
        ``|x_i - x_j| - (r_i + r_j) < tol * (r_i + r_j)``. It has no default on purpose: it
        sets the coordination number and with it every bridge statistic. Simulations with exact
        contacts need ~1e-6 to 1e-3; measured data need about the coordinate error or more
        (one voxel is 0.034 diameters in the paper's scans). Negative values select
        overlapping pairs only.

    Returns
    -------
    ndarray of int64, shape (M, 2)
        Contact pairs with ``i < j``, sorted lexicographically.

    Raises
    ------
    ValueError
        If ``tol`` is not finite or ``<= -1``, or if a periodic box is shorter than twice the
        largest contact distance (the minimum image would then miss contacts).

    Notes
    -----
    A k-d tree (:class:`scipy.spatial.cKDTree`, periodic in x and y through ``boxsize``)
    proposes every pair closer than ``(1 + tol) * 2 r_max`` and the exact gap test keeps
    the contacts, so time and memory are linear in N for packings of comparable radii. A few
    very large grains among small ones make the search radius, and the candidate count, large.
    Floor contacts are separate: :func:`touches_floor`.
    """
    return contacts_with_distances(packing, tol)[0]


def contacts_with_distances(packing: Packing, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`contacts` together with the centre distance of each contact pair.

    Returns
    -------
    pairs : ndarray of int64, shape (M, 2)
        As returned by :func:`contacts`.
    distances : ndarray of float, shape (M,)
        Centre distances (minimum image), as :func:`pair_distances` would give them.
    """
    _check_packing(packing)
    tol = _check_tol(tol)
    if len(packing) < 2:
        return np.empty((0, 2), dtype=np.int64), np.empty(0)
    radii = packing.radii
    reach = (1.0 + tol) * 2.0 * float(radii.max())
    if packing.box is None:
        boxsize = None
    else:
        if min(packing.box) < 2.0 * reach:
            raise ValueError(
                f"box {packing.box} is shorter than twice the largest contact distance "
                f"{reach:.6g}: a grain could touch two images of another"
            )
        boxsize = [packing.box[0], packing.box[1], 0.0]  # 0: z is not periodic
    tree = cKDTree(packing.centres, boxsize=boxsize, balanced_tree=False, compact_nodes=False)
    candidates = tree.query_pairs(reach * (1.0 + _SEARCH_SLACK), output_type="ndarray")
    candidates = candidates.astype(np.int64, copy=False)
    # query_pairs already gives i < j; only the order of the rows is left to fix.
    sum_radii = radii[candidates[:, 0]] + radii[candidates[:, 1]]
    distances = _distances(packing, candidates)
    touching = distances - sum_radii < tol * sum_radii
    pairs, distances = candidates[touching], distances[touching]
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return pairs[order], distances[order]


def touches_floor(packing: Packing, tol: float) -> np.ndarray:
    """Grains in contact with the floor: ``z_i - r_i - floor <= tol * 2 r_i``.

    Parameters
    ----------
    packing : Packing
    tol : float
        Relative gap tolerance, as in :func:`contacts`.

    Returns
    -------
    ndarray of bool, shape (N,)
        All False when the packing has no floor. Such grains are grounded: stable on their
        own, never members of a bridge.
    """
    _check_packing(packing)
    tol = _check_tol(tol)
    if packing.floor is None:
        return np.zeros(len(packing), dtype=bool)
    gap = packing.centres[:, 2] - packing.radii - packing.floor
    return gap <= tol * 2.0 * packing.radii
