"""Stabilising triplets: which three contacts hold each grain up.

A triplet of contacts ``(j, k, l)`` stabilises grain ``i`` against gravity when the vertical
lies in the cone of the three contact normals ``n_m = (x_i - x_m) / |x_i - x_m|``:

    z = l_j n_j + l_k n_k + l_l n_l  with every multiplier  l_m >= -eps_lam.

This is the same as the downward vertical ray from the centre of ``i`` piercing the triangle of
the three contact points. Contacts are *not* required to lie below the centre of ``i``: a
mutual stabilisation needs one of the two grains to lean on a contact above its equator, so
such a rule would forbid bridges (algorithms.md, pitfall 1). Triplets whose normals are
(nearly) coplanar, ``|det[n_j n_k n_l]| < eps_det``, have no unique multipliers and are skipped.

Among the stabilising triplets of a grain one is chosen by a rule:

``"lowest-centroid"`` (default, the EPL's criterion)
    the lowest mean height of the three supporting centres; for equal spheres this ranks
    triplets exactly as the centroid of the three contact points would;
``"lowest-separation"`` (LSQS, Jenkins et al. 2011)
    the lowest mean squared gap ``(|x_i - x_m| - r_i - r_m)**2`` of the three contacts.

Ties are broken by the geometry alone, so that renumbering the grains never changes a
choice. Among the triplets whose score is within ``1e-12`` of the mean radius (its square for
LSQS) of the lowest, the one with the largest smallest multiplier is taken; among those
within ``eps_lam`` of that, the one whose supports, as positions relative to the grain
(equal within ``1e-12`` of the mean radius) sorted lexicographically by (x, y, z), come
first: the supports furthest towards -x, then -y, then -z. Exact ties happen only in
symmetric arrangements (lattices, grains resting on a base of one height); in a simple
cubic lattice, where every grain has four equal marginal triplets, this gives every grain
the same choice of direction and so no bridges, where a choice by index would make bridges
of the numbering. Each step compares every candidate, so the order in which the contacts
are listed does not matter either.

Grains touching the floor and fixed base grains are grounded: their row is ``FLOOR``. Grains
with no stabilising triplet (rattlers, or contacts missed in measured data) get
``NO_SUPPORT`` and are counted in :class:`Supports`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridges import _bridge_kernels as kernels
from bridges import _validate as check
from bridges._contacts import ContactNetwork, contact_network
from bridges._engine import DEFAULT_ENGINE, implementation
from bridges._packing import Packing, check_packing

__all__ = ["FLOOR", "NO_SUPPORT", "RULES", "Supports", "support_details", "supports"]

FLOOR = kernels.FLOOR
NO_SUPPORT = kernels.NO_SUPPORT
RULES = {
    "lowest-centroid": kernels.RULE_LOWEST_CENTROID,
    "lowest-separation": kernels.RULE_LOWEST_SEPARATION,
}
DEFAULT_EPS_DET = 1e-9
DEFAULT_EPS_LAM = 1e-9
# A multiplier within this of zero puts the centre's projection on an edge of the triangle.
MARGINAL_MULTIPLIER = 1e-6


@dataclass(frozen=True, eq=False)
class Supports(check.FrozenArrays):
    """Stabilising triplets of every grain, with the diagnostics of their choice.

    Attributes
    ----------
    triplets : ndarray of int64, shape (N, 3)
        Sorted support ids; ``FLOOR`` rows for grounded grains, ``NO_SUPPORT`` rows for
        grains with no stabilising triplet.
    min_multiplier : ndarray of float, shape (N,)
        Smallest cone multiplier of the chosen triplet (NaN where there is none); values near
        zero are marginal supports.
    n_stabilising : ndarray of int64, shape (N,)
        Number of stabilising triplets a grain has; the rule chooses only where it is > 1.
    grounded : ndarray of bool, shape (N,)
        Fixed grains and grains touching the floor.
    rule : str
    """

    triplets: np.ndarray
    min_multiplier: np.ndarray
    n_stabilising: np.ndarray
    grounded: np.ndarray
    rule: str

    @property
    def unsupported(self) -> np.ndarray:
        """Indices of the grains with no stabilising triplet."""
        return np.flatnonzero(self.triplets[:, 0] == NO_SUPPORT)

    @property
    def n_marginal(self) -> int:
        """Grains whose chosen triplet has a multiplier within 1e-6 of zero."""
        return int(np.sum(np.abs(np.nan_to_num(self.min_multiplier, nan=1.0))
                          < MARGINAL_MULTIPLIER))

    @property
    def n_chosen(self) -> int:
        """Grains with more than one stabilising triplet, where the rule decides."""
        return int(np.sum(self.n_stabilising > 1))


def _network(packing: Packing, contacts, tol: float) -> ContactNetwork:
    """The contact network at ``tol``: searched, filtered from a given network, or built from
    given pairs."""
    if contacts is None:
        return contact_network(packing, tol=tol)
    if isinstance(contacts, ContactNetwork):
        return contacts.at(packing, tol=tol)
    pairs = np.asarray(contacts)
    if pairs.size == 0:
        pairs = np.empty((0, 2), dtype=np.int64)
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.dtype.kind not in "iu":
        raise ValueError(f"contacts must be a ContactNetwork or an (M, 2) integer array, got "
                         f"{pairs.dtype} {pairs.shape}")
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= len(packing)):
        raise ValueError(f"contacts hold grain indices outside 0..{len(packing) - 1}")
    if np.any(pairs[:, 0] == pairs[:, 1]):
        raise ValueError("contacts pair a grain with itself")
    pairs = np.sort(pairs.astype(np.int64), axis=1)
    keys = np.sort(pairs[:, 0] * len(packing) + pairs[:, 1])
    if np.any(keys[1:] == keys[:-1]):
        raise ValueError("contacts list a pair more than once")
    # Given pairs are taken as they are, whatever their gaps.
    return ContactNetwork(packing, tol, pairs, np.full(len(pairs), np.nan))


def support_details(packing: Packing, contacts=None, *, tol: float,
                    rule: str = "lowest-centroid", eps_det: float = DEFAULT_EPS_DET,
                    eps_lam: float = DEFAULT_EPS_LAM, engine: str = DEFAULT_ENGINE) -> Supports:
    """Stabilising triplets with their diagnostics; see :func:`supports`."""
    packing = check_packing(packing)
    tol = check.tol(tol)
    check.choice(rule, RULES, "rule")
    eps_det = check.non_negative(eps_det, "eps_det")
    eps_lam = check.non_negative(eps_lam, "eps_lam")
    run = implementation(engine, kernels)
    network = _network(packing, contacts, tol)
    n = len(packing)
    grounded = packing.fixed | network.touches_floor
    scale = float(packing.radii.mean()) if n else 1.0
    lx, ly = packing.box if packing.box is not None else (0.0, 0.0)
    triplets, min_multiplier, n_stabilising = run.stabilising_triplets(
        np.ascontiguousarray(packing.centres), np.ascontiguousarray(packing.radii),
        float(lx), float(ly), np.ascontiguousarray(network.indptr),
        np.ascontiguousarray(network.neighbours), grounded, RULES[rule],
        eps_det, eps_lam, scale)
    return Supports(triplets, min_multiplier, n_stabilising, grounded, rule)


def supports(packing: Packing, contacts=None, *, tol: float, rule: str = "lowest-centroid",
             eps_det: float = DEFAULT_EPS_DET, eps_lam: float = DEFAULT_EPS_LAM,
             engine: str = DEFAULT_ENGINE) -> np.ndarray:
    """Each grain's stabilising triplet.

    Parameters
    ----------
    packing : Packing
    contacts : ContactNetwork or ndarray of int, shape (M, 2), optional
        By default the network is searched (:func:`bridges.contact_network`). A network built
        at a tolerance ``>= tol`` is filtered to ``tol`` (build it once for a sweep); pairs are
        used as they are, with floor contacts still decided at ``tol``.
    tol : float
        Relative contact gap tolerance, also used for floor contacts (see
        :func:`bridges.contacts` and :func:`bridges.touches_floor`). Required: it sets the
        coordination number and with it every bridge statistic.
    rule : {"lowest-centroid", "lowest-separation"}
        How to choose among several stabilising triplets. Ties (scores within 1e-12 of the
        mean radius, or its square) go to the larger smallest multiplier, then to the
        supports lying furthest towards -x, -y, -z: a rule of the geometry, never of the
        numbering (module docstring).
    eps_det : float
        Triplets with ``|det|`` of their unit normals below this are degenerate and skipped.
    eps_lam : float
        A triplet stabilises when every cone multiplier is ``>= -eps_lam``: a centre exactly
        above an edge of the triangle (multiplier 0) is held, and round-off cannot flip it.
    engine : {"numba", "python"}
        The compiled kernel (default) or the same kernel uncompiled (:mod:`bridges._engine`).

    Returns
    -------
    ndarray of int64, shape (N, 3)
        Sorted support indices per grain; ``FLOOR`` rows for grounded grains (touching the
        floor, or fixed), ``NO_SUPPORT`` rows for grains with no stabilising triplet.

    Examples
    --------
    A grain resting in the hollow of three fixed grains:

    >>> import numpy as np, bridges as br
    >>> base = [[0, 0, 0], [1, 0, 0], [0.5, np.sqrt(3) / 2, 0]]
    >>> top = [0.5, np.sqrt(3) / 6, np.sqrt(2 / 3)]
    >>> p = br.Packing(base + [top], 0.5, fixed=[True, True, True, False])
    >>> br.supports(p, tol=1e-6)[3]
    array([0, 1, 2])
    """
    return support_details(packing, contacts, tol=tol, rule=rule, eps_det=eps_det,
                           eps_lam=eps_lam, engine=engine).triplets
