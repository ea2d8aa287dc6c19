"""Bridges: clusters of mutually stabilising grains.

Grains ``i`` and ``j`` stabilise each other when each is in the other's stabilising triplet
(:func:`bridges.supports`). A bridge is a connected component, of size two or more, of the
graph of these mutual-stabilisation edges (found with scipy's iterative connected components,
so there is no recursion limit). Its *backbone* is that graph restricted to its members (the
reading of algorithms.md §2; contacts among members that are not mutual are not backbone).
A bridge is ``"linear"`` when its backbone is a simple path (``n - 1`` edges, no node of
degree > 2) and ``"complex"`` otherwise (a branch or a loop): the paper's "complex bridges
have backbones with loops and/or branches". Its *base* is the set of grains that support a
member without being members themselves; grounded grains (the floor, fixed base grains) are
never members, but a fixed grain can be a base particle.

The linear/complex criterion is a reading, so :func:`find_bridges` offers the others as
``linear_rule``: ``"path"`` (the default, above); ``"base"``, linear when the
bridge has ``n + 2`` distinct base particles (what a path with distinct supports has, and
also a tree with distinct supports: a member of backbone degree 3 has no base support of
its own); ``"loops"``, linear when the backbone has no loop (a tree: branches allowed). The
rule only labels bridges: the descriptors (members' order, Θ, R) follow the backbone's
shape, so a "linear" bridge that is not a simple path has R = NaN and Θ from its member
triangles.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bridges import _descriptors
from bridges import _validate as check
from bridges._descriptors import DescriptorOptions
from bridges._engine import DEFAULT_ENGINE
from bridges._packing import Packing, check_packing
from bridges._supports import (
    DEFAULT_EPS_DET,
    DEFAULT_EPS_LAM,
    FLOOR,
    NO_SUPPORT,
    Supports,
    support_details,
)
from bridges._table import BridgeTable

__all__ = ["LINEAR_RULES", "Bridge", "BridgeSet", "bridges_from_triplets", "find_bridges",
           "mutual_pairs"]

LINEAR_RULES = ("path", "base", "loops")


def mutual_pairs(triplets: np.ndarray) -> np.ndarray:
    """Mutual-stabilisation edges: pairs ``i < j`` with ``j`` in T(i) and ``i`` in T(j).

    Parameters
    ----------
    triplets : ndarray of int, shape (N, 3)
        As returned by :func:`bridges.supports` (negative entries are not grains).

    Returns
    -------
    ndarray of int64, shape (E, 2), sorted by rows.
    """
    triplets = np.asarray(triplets)
    if triplets.ndim != 2 or triplets.shape[1] != 3 or triplets.dtype.kind not in "iu":
        raise ValueError(f"triplets must be an (N, 3) integer array, got {triplets.dtype} "
                         f"{triplets.shape}")
    n = len(triplets)
    if triplets.size and triplets.max() >= n:
        raise ValueError(f"triplets hold grain indices outside 0..{n - 1}")
    grain = np.repeat(np.arange(n, dtype=np.int64), 3)
    support = triplets.reshape(-1).astype(np.int64)
    real = support >= 0
    grain, support = grain[real], support[real]
    mutual = (grain < support) & np.any(triplets[support] == grain[:, None], axis=1)
    pairs = np.column_stack([grain[mutual], support[mutual]])
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


@dataclass(frozen=True, eq=False)
class Bridge:
    """One bridge and its descriptors (see :mod:`bridges._descriptors` for the definitions).

    Attributes
    ----------
    members : ndarray of int64
        Member grains; in path order (from the end with the smaller index) when the backbone
        is a simple path, sorted otherwise.
    base : ndarray of int64
        Base particles, in chain order when the backbone is a simple path.
    backbone : ndarray of int64, shape (size - 1 or more, 2)
        Mutual-stabilisation edges among the members.
    kind : {"linear", "complex"}
        By the ``linear_rule`` of :func:`find_bridges` (default: the backbone is a path).
    base_extension, theta, end_to_end : float
        b, Θ (radians) and R; NaN where undefined (R of a complex bridge).
    link_angles : ndarray of float
        Tilt from the vertical of each normal summed into the main axis, in order.
    """

    members: np.ndarray
    base: np.ndarray
    backbone: np.ndarray
    kind: str
    base_extension: float
    theta: float
    end_to_end: float
    link_angles: np.ndarray

    @property
    def size(self) -> int:
        """Number of members n."""
        return len(self.members)

    @property
    def n_base(self) -> int:
        return len(self.base)


@dataclass(frozen=True, eq=False, repr=False)
class BridgeSet:
    """The bridges of one packing, with the supports they were found from.

    Iterating gives :class:`Bridge` objects in order of their smallest member; ``table()``
    gives one row per bridge in the same order. Build it with :func:`find_bridges`;
    ``linear_rule`` is the criterion its ``kind`` labels follow. The private fields are the
    CSR layout of members and backbones and the descriptor arrays, read-only.
    """

    packing: Packing
    supports: Supports
    mutual_edges: np.ndarray
    label: np.ndarray
    _indptr: np.ndarray
    _linear: np.ndarray
    _backbone_indptr: np.ndarray
    _backbone: np.ndarray
    _d: dict
    options: DescriptorOptions
    tol: float
    linear_rule: str = "path"

    def __post_init__(self):
        for array in (self.mutual_edges, self.label, *self._d.values()):
            check.readonly(array)

    def __len__(self) -> int:
        return len(self._indptr) - 1

    def __getitem__(self, k: int) -> Bridge:
        if not -len(self) <= k < len(self):
            raise IndexError(f"bridge index {k} out of range for {len(self)} bridges")
        k %= len(self)
        d = self._d
        return Bridge(
            members=d["ordered_members"][self._indptr[k]:self._indptr[k + 1]],
            base=d["base"][d["base_indptr"][k]:d["base_indptr"][k + 1]],
            backbone=self._backbone[self._backbone_indptr[k]:self._backbone_indptr[k + 1]],
            kind="linear" if self._linear[k] else "complex",
            base_extension=float(d["base_extension"][k]),
            theta=float(d["theta"][k]),
            end_to_end=float(d["end_to_end"][k]),
            link_angles=d["link_angles"][d["link_indptr"][k]:d["link_indptr"][k + 1]],
        )

    def __iter__(self) -> Iterator[Bridge]:
        for k in range(len(self)):
            yield self[k]

    def __repr__(self) -> str:
        return (f"BridgeSet({len(self)} bridges: {self.n_linear} linear, {self.n_complex} "
                f"complex; {self.fraction_in_bridges:.1%} of mobile grains in bridges)")

    @property
    def sizes(self) -> np.ndarray:
        return np.diff(self._indptr)

    @property
    def linear(self) -> np.ndarray:
        """Boolean per bridge: linear by ``linear_rule`` (default: a simple path)."""
        return self._linear.copy()

    @property
    def n_linear(self) -> int:
        return int(self._linear.sum())

    @property
    def n_complex(self) -> int:
        return len(self) - self.n_linear

    @property
    def n_mobile(self) -> int:
        """Grains that are not fixed (the denominator of the fraction in bridges)."""
        return int(np.sum(~self.packing.fixed))

    @property
    def n_in_bridges(self) -> int:
        return int(self._indptr[-1])

    @property
    def fraction_in_bridges(self) -> float:
        """Fraction of mobile grains that are bridge members (0 for a packing of none)."""
        return self.n_in_bridges / self.n_mobile if self.n_mobile else 0.0

    @property
    def spans_box(self) -> np.ndarray:
        """Boolean per bridge: wider than half the periodic box, or wrapping around it
        (:mod:`bridges._descriptors`); its b, Θ and R depend on the unwrapping."""
        return self._d["spans_box"].copy()

    @property
    def n_unsupported(self) -> int:
        """Grains with no stabilising triplet (excluded from bridges)."""
        return len(self.supports.unsupported)

    def inside(self, region) -> np.ndarray:
        """Boolean per bridge: every member's centre lies inside a region.

        Bridges cut by the walls, the base or the free surface of a measured sample are biased
        (algorithms.md §4); keep the interior ones with, e.g.,
        ``bs.table().select(bs.inside(packing.analysis_region(margin=2)))``.

        Parameters
        ----------
        region : (lo, hi)
            Corners of an axis-aligned box, each of shape (3,), as returned by
            :meth:`bridges.Packing.analysis_region`.
        """
        lo, hi = (np.asarray(corner, dtype=float) for corner in region)
        if lo.shape != (3,) or hi.shape != (3,):
            raise ValueError("region must be a pair (lo, hi) of 3-vectors")
        members = self._d["ordered_members"]
        centres = self.packing.centres[members]
        inside = np.all((centres >= lo) & (centres <= hi), axis=1)
        # a bridge is inside when none of its members is outside
        outside = np.add.reduceat(~inside, self._indptr[:-1]) if len(self) else np.zeros(0)
        return outside == 0

    def summary(self) -> dict:
        """Counts of the bridge analysis as plain numbers."""
        sizes = self.sizes
        return {
            "grains": len(self.packing),
            "mobile grains": self.n_mobile,
            "grounded grains": int(self.supports.grounded.sum()),
            "unsupported grains": self.n_unsupported,
            "marginal supports": self.supports.n_marginal,
            "grains where the rule chose": self.supports.n_chosen,
            "mutual edges": len(self.mutual_edges),
            "bridges": len(self),
            "linear bridges": self.n_linear,
            "complex bridges": self.n_complex,
            "grains in bridges": self.n_in_bridges,
            "fraction in bridges": self.fraction_in_bridges,
            "largest bridge": int(sizes.max()) if len(sizes) else 0,
            "bridges spanning the box": int(self._d["spans_box"].sum()),
        }

    def table(self) -> BridgeTable:
        """One row per bridge, columns of :data:`bridges._table.COLUMNS`."""
        d = self._d
        members = [d["ordered_members"][a:b] for a, b in pairwise(self._indptr)]
        base = [d["base"][a:b] for a, b in pairwise(d["base_indptr"])]
        return BridgeTable({
            "size": self.sizes,
            "kind": np.where(self._linear, "linear", "complex"),
            "base_extension": d["base_extension"],
            "theta": d["theta"],
            "end_to_end": d["end_to_end"],
            "n_base": np.diff(d["base_indptr"]),
            "members": members,
            "base": base,
            "spans_box": d["spans_box"],
        })


def _group(n: int, pairs: np.ndarray, key: np.ndarray):
    """CSR of rows of ``pairs`` grouped by ``key`` in 0..n-1 (stable within a group)."""
    order = np.argsort(key, kind="stable")
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(key, minlength=n), out=indptr[1:])
    return indptr, pairs[order]


def bridges_from_supports(packing: Packing, details: Supports,
                          options: DescriptorOptions | None = None,
                          tol: float = float("nan"),
                          engine: str = DEFAULT_ENGINE,
                          linear_rule: str = "path") -> BridgeSet:
    """Bridges of a packing given its supports; the second half of :func:`find_bridges`."""
    options = DescriptorOptions() if options is None else options
    check.choice(linear_rule, LINEAR_RULES, "linear_rule")
    n = len(packing)
    edges = mutual_pairs(details.triplets)
    if len(edges):
        graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
        _, component = connected_components(graph, directed=False)
    else:
        component = np.arange(n)
    component_size = np.bincount(component, minlength=n)
    in_bridge = component_size[component] >= 2
    # bridges numbered by their smallest member: components met in index order
    first_members = np.flatnonzero(in_bridge)
    seen, first_index = np.unique(component[first_members], return_index=True)
    order = np.argsort(first_members[first_index])
    number = np.full(n, -1, dtype=np.int64)
    number[seen[order]] = np.arange(len(seen))
    label = np.where(in_bridge, number[component], -1)
    n_bridges = len(seen)

    member_indptr, members = _group(n_bridges, first_members, label[first_members])
    backbone_indptr, backbone = _group(n_bridges, edges, label[edges[:, 0]])
    n_edges = np.diff(backbone_indptr)
    degree = np.bincount(edges.reshape(-1), minlength=n)
    max_degree = np.zeros(n_bridges, dtype=np.int64)
    np.maximum.at(max_degree, label[first_members], degree[first_members])
    size = np.diff(member_indptr)
    tree = n_edges == size - 1  # connected, so n - 1 edges is loop-free
    path = tree & (max_degree <= 2)

    both = np.concatenate([edges, edges[:, ::-1]])
    adj_indptr, adjacency = _group(n, both[:, 1], both[:, 0])
    # the descriptors follow the backbone's shape whatever the label
    described = _descriptors.compute(
        packing.centres, packing.box, details.triplets, label, member_indptr, members,
        adj_indptr, adjacency, path, options, engine)
    if linear_rule == "path":
        linear = path
    elif linear_rule == "loops":
        linear = tree
    else:
        linear = np.diff(described["base_indptr"]) == size + 2
    return BridgeSet(packing, details, edges, label, member_indptr, linear, backbone_indptr,
                     backbone, described, options, tol, linear_rule)


def find_bridges(packing: Packing, *, tol: float, rule: str = "lowest-centroid",
                 contacts=None, axis: str = "chain", weighting: str = "unit",
                 extension_axis: str = "vertical", linear_rule: str = "path",
                 eps_det: float = DEFAULT_EPS_DET, eps_lam: float = DEFAULT_EPS_LAM,
                 engine: str = DEFAULT_ENGINE) -> BridgeSet:
    """Find the bridges of a packing and measure them.

    Parameters
    ----------
    packing : Packing
    tol : float
        Relative contact gap tolerance (see :func:`bridges.contacts`); required.
    rule : {"lowest-centroid", "lowest-separation"}
        Choice of the stabilising triplet (see :mod:`bridges._supports`). Equal triplets
        are told apart by the geometry (the larger smallest multiplier, then the supports
        furthest towards -x, -y, -z), never by the grains' numbers: renumbering the grains
        renumbers the bridges and changes nothing else.
    contacts : ContactNetwork or ndarray of int, shape (M, 2), optional
        A contact network to filter to ``tol`` (build it once for a tolerance sweep), or pairs
        to use as they are; see :func:`bridges.supports`.
    axis, weighting, extension_axis : str
        Readings of the main axis and of the base extension (:mod:`bridges._descriptors`).
    linear_rule : {"path", "base", "loops"}
        The linear/complex criterion (module docstring): ``"path"`` (default) a simple path
        of mutual edges; ``"base"`` ``n + 2`` distinct base particles; ``"loops"`` no loop
        in the backbone (branches allowed).
    eps_det, eps_lam : float
        Tolerances of the cone test (see :func:`bridges.supports`).
    engine : {"numba", "python"}
        The compiled kernels (default) or the same kernels uncompiled (:mod:`bridges._engine`).

    Returns
    -------
    BridgeSet

    Examples
    --------
    Two grains side by side, each resting on the other and on two fixed grains:

    >>> import numpy as np, bridges as br
    >>> h = np.sqrt(0.5)
    >>> centres = [[0, 0, h], [1, 0, h], [-0.5, -0.5, 0], [-0.5, 0.5, 0],
    ...            [1.5, -0.5, 0], [1.5, 0.5, 0]]
    >>> p = br.Packing(centres, 0.5, fixed=[False, False, True, True, True, True])
    >>> bs = br.find_bridges(p, tol=1e-6)
    >>> [(b.size, b.kind, b.base.tolist()) for b in bs]
    [(2, 'linear', [2, 3, 4, 5])]
    """
    check.choice(linear_rule, LINEAR_RULES, "linear_rule")  # before the expensive part
    options = DescriptorOptions(axis=axis, weighting=weighting, extension_axis=extension_axis)
    details = support_details(packing, contacts, tol=tol, rule=rule, eps_det=eps_det,
                              eps_lam=eps_lam, engine=engine)
    return bridges_from_supports(packing, details, options, tol=float(tol), engine=engine,
                                 linear_rule=linear_rule)


def bridges_from_triplets(packing: Packing, triplets, *, axis: str = "chain",
                          weighting: str = "unit", extension_axis: str = "vertical",
                          linear_rule: str = "path", engine: str = DEFAULT_ENGINE) -> BridgeSet:
    """The bridges of a packing whose grains' supports are given rather than chosen.

    :func:`find_bridges` chooses each grain's triplet among those its contacts offer; this
    takes the triplets as they are (for instance the supports the shaking's settling found,
    :attr:`bridges.shaking.SettledPacking.supports`) and does the rest the same way:
    mutual stabilisation, clusters, descriptors.

    Parameters
    ----------
    packing : Packing
    triplets : array_like of int, shape (N, 3)
        Per grain three distinct support ids other than its own, or a row of ``FLOOR``
        (grounded: on the floor or fixed) or of ``NO_SUPPORT`` (no support known).
    axis, weighting, extension_axis, linear_rule, engine
        As in :func:`find_bridges`.

    Returns
    -------
    BridgeSet
        Its ``supports`` carry the triplets (sorted per row) with ``rule`` ``"given"``, no
        multipliers (NaN) and ``n_stabilising`` 1 per supported grain.

    Examples
    --------
    The two grains of :func:`find_bridges`' example, with the supports found there:

    >>> import numpy as np, bridges as br
    >>> h = np.sqrt(0.5)
    >>> centres = [[0, 0, h], [1, 0, h], [-0.5, -0.5, 0], [-0.5, 0.5, 0],
    ...            [1.5, -0.5, 0], [1.5, 0.5, 0]]
    >>> p = br.Packing(centres, 0.5, fixed=[False, False, True, True, True, True])
    >>> floor = [br.FLOOR] * 3
    >>> bs = br.bridges_from_triplets(p, [[1, 2, 3], [0, 4, 5]] + [floor] * 4)
    >>> [(b.size, b.kind) for b in bs]
    [(2, 'linear')]
    """
    packing = check_packing(packing)
    triplets = np.sort(np.asarray(triplets), axis=-1)
    n = len(packing)
    if triplets.shape != (n, 3) or triplets.dtype.kind not in "iu":
        raise ValueError(f"triplets must be an ({n}, 3) integer array, got {triplets.dtype} "
                         f"{triplets.shape}")
    triplets = triplets.astype(np.int64)
    marked = np.isin(triplets, (FLOOR, NO_SUPPORT))
    whole = marked.all(axis=1) & (triplets[:, :1] == triplets).all(axis=1)
    grains = ~marked.any(axis=1)
    own = (triplets == np.arange(n)[:, None]).any(axis=1)
    repeated = (triplets[:, 1:] == triplets[:, :-1]).any(axis=1)
    bad = ~(whole | grains) | (grains & ((triplets >= n).any(axis=1) | (triplets < 0).any(axis=1)
                                         | own | repeated))
    if bad.any():
        raise ValueError(f"triplets row {int(np.flatnonzero(bad)[0])} is neither three distinct "
                         f"supports of other grains nor a FLOOR or NO_SUPPORT row")
    options = DescriptorOptions(axis=axis, weighting=weighting, extension_axis=extension_axis)
    details = Supports(triplets, np.full(n, np.nan), grains.astype(np.int64),
                       triplets[:, 0] == FLOOR, "given")
    return bridges_from_supports(packing, details, options, engine=engine,
                                 linear_rule=linear_rule)
