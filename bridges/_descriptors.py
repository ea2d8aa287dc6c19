"""Geometric descriptors of bridges: base extension b, orientation Θ, end-to-end length R.

Every bridge is first unwrapped across the periodic boundary: a breadth-first search from
its smallest member over the mutual-stabilisation edges adds minimum-image displacements, and
each base particle is placed by the minimum image from the member that rests on it. A bridge
may therefore be longer than half the box.

Base particles of a linear bridge are listed in chain order: the two supports of the first end
member (the one nearer the next member second), each interior member's support in backbone
order, then the two supports of the other end (the one nearer the previous member first); two
supports at equal distance (a symmetric pair) are ordered by handedness seen from above, so
the order does not depend on labels or round-off. The triangles of the main axis are those of
consecutive entries of this chain, where a base particle shared by consecutive members
appears once; reversing the path reverses the chain, so Θ does not depend on which end comes
first. The base list of a bridge is the chain without repeats.

The readings of the paper's ambiguous definitions (algorithms.md §3) and their options:

``axis="chain"`` (default)
    main axis of a linear bridge = sum of the upward normals of the consecutive triangles of
    base particles in chain order (``n + 2`` distinct base particles give ``n`` triangles);
    complex bridges, which have no chain order, use the member triangles;
``axis="member-triangles"``
    sum of the upward normals of the triangle of each member's three supports;
``axis="pca"``
    the smallest-variance principal axis of the base particles' centres.

``weighting="unit"`` (default) sums unit normals, ``"area"`` weights them by triangle area.
Θ is the angle between the main axis and the vertical, in radians; the tilt of each summed
normal from the vertical is kept as the bridge's ``link_angles`` (the local orientations whose
running mean Eq. 1 describes).

``extension_axis="vertical"`` (default): b is the radius of gyration of the base particles
about the vertical axis through their centroid; ``"main-axis"`` uses the main axis through the
centroid instead.

R is the distance between the two end members of a linear bridge; complex bridges have none
(NaN), nor do bridges with no valid triangle a Θ.

**Bridges that span the box** (``spans_box``, a column of the bridge table). Where the box is
periodic, a bridge is flagged when its unwrapped members and base particles are wider than
half the box in x or in y, or when the unwrapping meets a member or a base particle a second
time at another periodic image than the first (the bridge closes on itself around the box: it
percolates). Minimum images are then ambiguous: another start of the breadth-first search
gives another shape, so b, Θ and R of a flagged bridge are those of the unwrapping above
(from its smallest member, members first, then each base particle from the first member that
rests on it), reproducible but not a property of the packing; for a percolating bridge no
unwrapping is right. The values are kept (not NaN), so that counts and sizes stay whole;
leave the flagged bridges out of distributions of b, Θ and R with
``bridges.stats.<function>(..., exclude_spanning=True)``. Bridges of a packing without a
periodic box are never flagged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridges import _bridge_kernels as kernels
from bridges._engine import DEFAULT_ENGINE, implementation

__all__ = ["AXES", "EXTENSION_AXES", "WEIGHTINGS", "DescriptorOptions"]

AXES = {
    "chain": kernels.AXIS_CHAIN,
    "member-triangles": kernels.AXIS_MEMBER_TRIANGLES,
    "pca": kernels.AXIS_PCA,
}
WEIGHTINGS = {"unit": False, "area": True}
EXTENSION_AXES = {
    "vertical": kernels.EXTENSION_VERTICAL,
    "main-axis": kernels.EXTENSION_MAIN_AXIS,
}


def _choose(value: str, options: dict, name: str) -> str:
    if value not in options:
        raise ValueError(f"{name} must be one of {sorted(options)}, got {value!r}")
    return value


@dataclass(frozen=True)
class DescriptorOptions:
    """How the ambiguous descriptors are read (see the module docstring).

    Parameters
    ----------
    axis : {"chain", "member-triangles", "pca"}
    weighting : {"unit", "area"}
    extension_axis : {"vertical", "main-axis"}
    """

    axis: str = "chain"
    weighting: str = "unit"
    extension_axis: str = "vertical"

    def __post_init__(self):
        _choose(self.axis, AXES, "axis")
        _choose(self.weighting, WEIGHTINGS, "weighting")
        _choose(self.extension_axis, EXTENSION_AXES, "extension_axis")


def compute(centres, box, triplets, label, bridge_indptr, bridge_members, adj_indptr, adj,
            linear, options: DescriptorOptions, engine: str = DEFAULT_ENGINE) -> dict:
    """Run the descriptor kernel of ``engine`` on validated arrays; a dict of arrays."""
    lx, ly = box if box is not None else (0.0, 0.0)
    names = ("ordered_members", "base_indptr", "base", "base_extension", "theta",
             "end_to_end", "link_indptr", "link_angles", "spans_box")
    results = implementation(engine, kernels).bridge_descriptors(
        np.ascontiguousarray(centres, dtype=np.float64), float(lx), float(ly),
        np.ascontiguousarray(triplets, dtype=np.int64),
        np.ascontiguousarray(label, dtype=np.int64),
        np.ascontiguousarray(bridge_indptr, dtype=np.int64),
        np.ascontiguousarray(bridge_members, dtype=np.int64),
        np.ascontiguousarray(adj_indptr, dtype=np.int64),
        np.ascontiguousarray(adj, dtype=np.int64),
        np.ascontiguousarray(linear, dtype=np.bool_),
        AXES[options.axis], WEIGHTINGS[options.weighting],
        EXTENSION_AXES[options.extension_axis])
    return dict(zip(names, results, strict=True))
