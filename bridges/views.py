"""What the figures draw of a bridge: a typical bridge, and its coordinates unwrapped.

Plain data in and out, no matplotlib: :mod:`bridges.plot` draws what these return.

Unwrapping follows the rule of :mod:`bridges.descriptors` (which applies it inside its
kernel and does not return the positions): a breadth-first search from the smallest member
over the backbone adds minimum-image displacements, so that a bridge longer than half the
box stays in one piece; each base particle is then placed at its image nearest to a member,
which is the image of the member it touches.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from bridges._clusters import Bridge, BridgeSet
from bridges._geometry import minimum_image
from bridges._packing import Packing
from bridges._table import KINDS

__all__ = ["BridgeCoordinates", "typical_bridge", "unwrapped"]


def typical_bridge(bridges: BridgeSet, kind: str, min_size: int = 4) -> Bridge:
    """A typical bridge of one kind: one of median size among those of size >= ``min_size``.

    The rule, so that a figure's "typical bridge" is reproducible and not hand-picked: take
    the bridges of ``kind`` with at least ``min_size`` members, their lower median size (a
    size that occurs), and of the bridges of that size the first in the set's order (by
    smallest member).

    Parameters
    ----------
    bridges : BridgeSet
        As returned by :func:`bridges.find_bridges`.
    kind : {"linear", "complex"}
    min_size : int
        Smallest size considered: the default 4 leaves out the pairs and triplets that
        dominate in number but show little of a bridge's shape.

    Returns
    -------
    Bridge

    Raises
    ------
    ValueError
        No bridge of ``kind`` has ``min_size`` members or more, or bad arguments.

    Examples
    --------
    >>> import bridges as br
    >>> from bridges.views import typical_bridge
    >>> p = br.datasets.jittered_fcc((3, 3, 3), 0.05, seed=1)
    >>> bs = br.find_bridges(p, tol=0.02)
    >>> sorted(bs.sizes.tolist()), typical_bridge(bs, "linear", min_size=3).size
    ([2, 2, 2, 2, 2, 2, 2, 3, 3, 3, 4], 3)
    """
    if not isinstance(bridges, BridgeSet):
        raise TypeError(f"bridges must be a BridgeSet, got {type(bridges).__name__}")
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    if isinstance(min_size, bool) or not isinstance(min_size, (int, np.integer)) \
            or min_size < 2:
        raise ValueError(f"min_size must be an integer >= 2, got {min_size!r}")
    sizes = bridges.sizes
    chosen = np.flatnonzero((bridges.linear == (kind == "linear")) & (sizes >= min_size))
    if len(chosen) == 0:
        raise ValueError(f"no {kind} bridge of size >= {min_size} among {len(bridges)} bridges")
    ordered = np.sort(sizes[chosen])
    median = ordered[(len(ordered) - 1) // 2]
    return bridges[int(chosen[sizes[chosen] == median][0])]


@dataclass(frozen=True)
class BridgeCoordinates:
    """Unwrapped centres of a bridge's grains (see :func:`unwrapped`).

    Attributes
    ----------
    members : ndarray, shape (n, 3)
        Centres of ``bridge.members``, in the same order.
    base : ndarray, shape (m, 3)
        Centres of ``bridge.base``, in the same order.
    backbone : ndarray of int, shape (e, 2)
        The backbone edges as row indices into ``members``.
    """

    members: np.ndarray
    base: np.ndarray
    backbone: np.ndarray


def unwrapped(packing: Packing, bridge: Bridge) -> BridgeCoordinates:
    """Centres of a bridge's members and base, unwrapped across the periodic boundary.

    Parameters
    ----------
    packing : Packing
        The packing the bridge was found in.
    bridge : Bridge

    Returns
    -------
    BridgeCoordinates

    Raises
    ------
    ValueError
        The bridge's grains are not grains of the packing, or its backbone does not connect
        its members.
    """
    if not isinstance(packing, Packing):
        raise TypeError(f"packing must be a Packing, got {type(packing).__name__}")
    if not isinstance(bridge, Bridge):
        raise TypeError(f"bridge must be a Bridge, got {type(bridge).__name__}")
    members = np.asarray(bridge.members, dtype=np.int64)
    base = np.asarray(bridge.base, dtype=np.int64)
    grains = np.concatenate([members, base])
    if len(members) == 0 or grains.min() < 0 or grains.max() >= len(packing):
        raise ValueError(f"the bridge's grains are not all grains of this packing of "
                         f"{len(packing)}")
    centres = packing.centres
    row = {int(grain): k for k, grain in enumerate(members)}
    edges = np.array([[row.get(int(a), -1), row.get(int(b), -1)] for a, b in bridge.backbone],
                     dtype=np.int64).reshape(-1, 2)
    if np.any(edges < 0):
        raise ValueError("the bridge's backbone joins grains that are not its members")
    neighbours: list[list[int]] = [[] for _ in members]
    for a, b in edges:
        neighbours[a].append(b)
        neighbours[b].append(a)

    position = np.full((len(members), 3), np.nan)
    root = int(np.argmin(members))
    position[root] = centres[members[root]]
    queue = deque([root])
    while queue:
        current = queue.popleft()
        for other in neighbours[current]:
            if np.isnan(position[other, 0]):
                step = minimum_image(centres[members[other]] - centres[members[current]],
                                     packing.box)
                position[other] = position[current] + step
                queue.append(other)
    if np.isnan(position).any():
        raise ValueError("the bridge's backbone does not connect all its members")

    # each base grain at the image nearest to any member
    offsets = minimum_image(centres[base][:, None, :] - position[None, :, :], packing.box)
    nearest = np.argmin(np.einsum("bmk,bmk->bm", offsets, offsets), axis=1) if len(base) \
        else np.zeros(0, dtype=np.int64)
    base_position = position[nearest] + offsets[np.arange(len(base)), nearest]
    return BridgeCoordinates(position, base_position.reshape(-1, 3), edges)
