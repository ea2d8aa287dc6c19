"""Contact network of a packing: grain-grain contacts and floor contacts.

Two grains touch when their relative gap is below a tolerance,

    |x_i - x_j| - (r_i + r_j) < tol * (r_i + r_j),

with the minimum image in x and y where the packing is periodic. A grain touches the floor
when ``z_i - r_i - floor <= tol * 2 r_i``. The relative form keeps one tolerance meaningful
for polydisperse packings (``tol * (r_i + r_j)`` is a fraction of the mean pair diameter).

:class:`ContactNetwork` holds the result, in the manner of freud's ``NeighborList``: pairs,
distances and gaps, CSR rows of both directions, coordination numbers, floor contacts, and
``filter(tol)`` for any smaller tolerance. Build it once at the largest tolerance a study needs
and filter it, and the neighbour search runs once for a whole tolerance sweep.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from bridges import _validate as check
from bridges._geometry import minimum_image
from bridges._packing import Packing, check_packing

__all__ = ["ContactNetwork", "Overlaps", "contact_network", "contacts", "overlaps",
           "pair_distances", "touches_floor"]

# The k-d tree prunes with its own rounding; widening its search radius by this relative
# amount keeps every pair the exact gap test would accept.
_SEARCH_SLACK = 1e-9
# Significant digits of the contact gap ``tol * (r_i + r_j)`` that the coordinates must carry:
# with fewer, rounding the positions to float64 moves gaps across the threshold by more than
# a thousandth of it, and the contacts, and with them the bridges, are the rounding's.
CONTACT_DIGITS = 3


def check_resolution(packing: Packing, tol: float) -> None:
    """Refuse a tolerance that the packing's coordinates lost to their distance from zero.

    The smallest contact gap that decides a contact, ``|tol| * 2 r_min`` (a diameter at
    ``tol = 0``), must span ``10**CONTACT_DIGITS`` steps of float64 at the largest coordinate
    the packing was given (:attr:`Packing.resolution`), unless their distance from zero
    costs fewer than ``CONTACT_DIGITS`` digits against the step near the packing's own size:
    then the tolerance is finer than any coordinates of such a packing resolve (it means
    exact touching), and the distance is not what lost it.

    Raises
    ------
    ValueError
        Naming the step and the digits lost.
    """
    if not len(packing):
        return
    gap = (abs(tol) or 1.0) * 2.0 * float(packing.radii.min())
    # a gap that underflows keeps -inf digits, a size or step that overflows loses inf
    with np.errstate(all="ignore"):
        size = float(np.ptp(packing.centres, axis=0).max() + 2.0 * packing.radii.max())
        kept = float(np.log10(gap / packing.resolution))
        lost = float(np.log10(packing.resolution / np.spacing(size)))
    if kept < CONTACT_DIGITS and lost >= CONTACT_DIGITS:
        raise ValueError(
            f"coordinates this far from zero (float64 steps by {packing.resolution:.3g} "
            f"there) resolve a contact gap of {gap:.3g} (tol={tol:g}) to {max(kept, 0):.1f} "
            f"significant digits, not {CONTACT_DIGITS}: {lost:.1f} digits are lost to their "
            f"distance from zero; give the coordinates relative to a point of the packing "
            f"(bridges.load does so for a text file), or a larger tol")


@dataclass(frozen=True, eq=False)
class ContactNetwork(check.FrozenArrays):
    """The contacts of one packing at a relative gap tolerance (see :func:`contact_network`).

    Attributes
    ----------
    packing : Packing
        The packing the contacts are of.
    tol : float
        The tolerance: pairs with ``d - (r_i + r_j) < tol * (r_i + r_j)``, floor contacts
        with ``z_i - r_i - floor <= tol * 2 r_i``.
    pairs : ndarray of int64, shape (M, 2)
        Contact pairs ``i < j``, sorted lexicographically.
    distances : ndarray of float, shape (M,)
        Centre distances of the pairs (minimum image where periodic).
    """

    packing: Packing
    tol: float
    pairs: np.ndarray
    distances: np.ndarray

    def __len__(self) -> int:
        return len(self.pairs)

    def __repr__(self) -> str:
        return (f"ContactNetwork({len(self)} contacts among {len(self.packing)} grains, "
                f"tol={self.tol:g})")

    @cached_property
    def sum_radii(self) -> np.ndarray:
        """``r_i + r_j`` of each pair, (M,)."""
        radii = self.packing.radii
        return check.readonly(radii[self.pairs[:, 0]] + radii[self.pairs[:, 1]])

    @cached_property
    def gaps(self) -> np.ndarray:
        """Relative gaps ``(d - (r_i + r_j)) / (r_i + r_j)`` of the pairs, (M,); < ``tol``."""
        return check.readonly((self.distances - self.sum_radii) / self.sum_radii)

    @cached_property
    def touches_floor(self) -> np.ndarray:
        """Grains touching the floor at ``tol``, (N,) bool; see :func:`touches_floor`."""
        return check.readonly(touches_floor(self.packing, tol=self.tol))

    @cached_property
    def _rows(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.packing)
        heads = np.concatenate([self.pairs[:, 0], self.pairs[:, 1]])
        tails = np.concatenate([self.pairs[:, 1], self.pairs[:, 0]])
        order = np.argsort(heads * n + tails)  # one integer key sorts faster than lexsort
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(heads, minlength=n), out=indptr[1:])
        neighbours = np.ascontiguousarray(tails[order], dtype=np.int64)
        return check.readonly(indptr), check.readonly(neighbours)

    @property
    def indptr(self) -> np.ndarray:
        """CSR row pointers, (N + 1,): the neighbours of ``i`` are
        ``neighbours[indptr[i]:indptr[i + 1]]``."""
        return self._rows[0]

    @property
    def neighbours(self) -> np.ndarray:
        """CSR neighbour lists of both directions of every pair, sorted within a row."""
        return self._rows[1]

    def coordination(self, include_floor: bool = True) -> np.ndarray:
        """Number of contacts of each grain, (N,) int.

        Parameters
        ----------
        include_floor : bool, optional
            Count a floor contact as one contact (default).
        """
        counts = np.diff(self.indptr)
        if include_floor:
            counts = counts + self.touches_floor
        return counts

    def filter(self, *, tol: float) -> ContactNetwork:
        """The contacts at a tolerance no larger than this network's, without a new search.

        The same pairs as ``contact_network(packing, tol=tol)``: the exact gap test is
        evaluated again on this network's pairs with the same arithmetic.

        Raises
        ------
        ValueError
            If ``tol`` exceeds the network's own (pairs beyond it were never searched).
        """
        tol = check.tol(tol)
        check_resolution(self.packing, tol)
        if tol > self.tol:
            raise ValueError(f"cannot filter a network built at tol={self.tol:g} to the larger "
                             f"tol={tol:g}: build it at the largest tolerance needed")
        keep = self.distances - self.sum_radii < tol * self.sum_radii
        return ContactNetwork(self.packing, tol, self.pairs[keep], self.distances[keep])

    def at(self, packing: Packing, *, tol: float) -> ContactNetwork:
        """This network filtered to ``tol``, checked to be of ``packing``."""
        if packing is not self.packing and packing != self.packing:
            raise ValueError("the contact network is of another packing")
        return self if tol == self.tol else self.filter(tol=tol)


@dataclass(frozen=True)
class Overlaps(check.FrozenArrays):
    """Overlapping grains of a packing (see :func:`overlaps`).

    ``len(overlaps)`` counts overlaps of both kinds, so ``bool(overlaps)`` says whether there
    are any.

    Attributes
    ----------
    pairs : ndarray of int, shape (K, 2)
        Overlapping grain pairs ``i < j``, sorted.
    depth : ndarray of float, shape (K,)
        Overlap depth ``r_i + r_j - |x_i - x_j|`` (minimum image), in length units.
    floor_grains : ndarray of int, shape (F,)
        Grains reaching below the floor (empty when the packing has no floor).
    floor_depth : ndarray of float, shape (F,)
        How far each of those reaches below the floor, ``floor - (z_i - r_i)``.
    """

    pairs: np.ndarray
    depth: np.ndarray
    floor_grains: np.ndarray
    floor_depth: np.ndarray

    def __len__(self) -> int:
        return len(self.depth) + len(self.floor_depth)

    @property
    def max_depth(self) -> float:
        """Largest overlap depth of any kind, 0.0 when there is none."""
        depths = np.concatenate([self.depth, self.floor_depth])
        return float(depths.max()) if len(depths) else 0.0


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
    check_packing(packing)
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


def contact_network(packing: Packing, *, tol: float) -> ContactNetwork:
    """The contact network of a packing at relative gap tolerance ``tol``.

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
    ContactNetwork

    Raises
    ------
    TypeError
        If ``packing`` is not a Packing or ``tol`` not a real number.
    ValueError
        If ``tol`` is not finite or ``<= -1``, if a periodic box is shorter than twice the
        largest contact distance (the minimum image would then miss contacts), or if the
        coordinates lie so far from zero that float64 cannot resolve the contact gap to
        :data:`CONTACT_DIGITS` digits (:func:`check_resolution`).

    Notes
    -----
    A k-d tree (:class:`scipy.spatial.cKDTree`, periodic in x and y through ``boxsize``)
    proposes every pair closer than ``(1 + tol) * 2 r_max`` and the exact gap test keeps
    the contacts, so time and memory are linear in N for packings of comparable radii. A few
    very large grains among small ones make the search radius, and the candidate count, large.

    Examples
    --------
    Build once at the largest tolerance of a sweep, then filter:

    >>> import bridges as br
    >>> network = br.contact_network(br.datasets.finney(), tol=0.02)
    >>> [round(float(network.filter(tol=t).coordination().mean()), 2) for t in (0.005, 0.02)]
    [4.22, 5.03]
    """
    check_packing(packing)
    tol = check.tol(tol)
    check_resolution(packing, tol)
    if len(packing) < 2:
        return ContactNetwork(packing, tol, np.empty((0, 2), dtype=np.int64), np.empty(0))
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
    return ContactNetwork(packing, tol, pairs[order], distances[order])


def contacts(packing: Packing, *, tol: float) -> np.ndarray:
    """Grain-grain contact pairs at relative gap tolerance ``tol``.

    The pairs of :func:`contact_network` (see it for ``tol`` and the method).

    Returns
    -------
    ndarray of int64, shape (M, 2)
        Contact pairs with ``i < j``, sorted lexicographically.

    Examples
    --------
    Three grains in a row, the last one 1 % of a diameter away from the middle one:

    >>> import bridges as br
    >>> p = br.Packing([[0, 0, 0], [1, 0, 0], [2.01, 0, 0]], 0.5)
    >>> br.contacts(p, tol=1e-3).tolist()
    [[0, 1]]
    >>> br.contacts(p, tol=0.02).tolist()
    [[0, 1], [1, 2]]
    """
    return contact_network(packing, tol=tol).pairs


def touches_floor(packing: Packing, *, tol: float) -> np.ndarray:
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
    check_packing(packing)
    tol = check.tol(tol)
    check_resolution(packing, tol)
    if packing.floor is None:
        return np.zeros(len(packing), dtype=bool)
    gap = packing.centres[:, 2] - packing.radii - packing.floor
    return gap <= tol * 2.0 * packing.radii


def overlaps(packing: Packing) -> Overlaps:
    """Overlapping pairs and grains reaching below the floor.

    Returns
    -------
    Overlaps
        Pairs with ``|x_i - x_j| < r_i + r_j`` (minimum image where periodic), their
        depths, and grains with ``z_i - r_i < floor``.
    """
    network = contact_network(packing, tol=0.0)
    depth = network.sum_radii - network.distances
    bottoms = packing.centres[:, 2] - packing.radii
    if packing.floor is None:
        floor_grains = np.empty(0, dtype=np.int64)
    else:
        floor_grains = np.flatnonzero(bottoms < packing.floor)
    floor_depth = (packing.floor or 0.0) - bottoms[floor_grains]
    return Overlaps(network.pairs, depth, floor_grains, floor_depth)
