"""Bond-orientational order (Steinhardt q6) to flag crystallisation in shaken packings."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridges._contacts import contact_network
from bridges._geometry import minimum_image
from bridges._packing import Packing

__all__ = ["BondOrder", "bond_order"]


@dataclass(frozen=True)
class BondOrder:
    """Steinhardt order of the grains inside a packing's analysis region.

    Attributes
    ----------
    q_global : float
        Q_l of all bonds of the region's grains together (about 0.575 for fcc at l = 6,
        near 0 for a large disordered sample).
    q_local : float
        Mean over the region's grains of their own q_l (about 0.37 in random close packing,
        0.575 in fcc).
    solid_fraction : float
        Fraction of the region's grains with at least ``min_solid_bonds`` solid-like bonds
        (normalised q_l vectors of the two grains with a dot product above ``bond_threshold``;
        ten Wolde, Ruiz-Montero & Frenkel 1996).
    n_grains : int
        Grains in the region.
    """

    q_global: float
    q_local: float
    solid_fraction: float
    n_grains: int


def bond_order(packing: Packing, ell: int = 6, cutoff: float = 1.4, margin: float = 3.0,
               bond_threshold: float = 0.7, min_solid_bonds: int = 7) -> BondOrder:
    """Steinhardt bond order q_l of a packing's bulk, and its fraction of solid-like grains.

    Parameters
    ----------
    packing : Packing
    ell : int, optional
        Degree l of the spherical harmonics. Default 6.
    cutoff : float, optional
        Neighbours are grains with centre distance below ``cutoff * (r_i + r_j)``; 1.4
        (default) is near the first minimum of g(r) of dense hard spheres.
    margin : float, optional
        Margin of the analysis region, as in :meth:`Packing.analysis_region`.
    bond_threshold, min_solid_bonds : float, int, optional
        The solid-like criterion (defaults 0.7 and 7).

    Returns
    -------
    BondOrder

    Raises
    ------
    ValueError
        For a non-positive ``ell`` or a ``cutoff`` not above 1, or if the region is empty.
    """
    from scipy.special import sph_harm_y

    if int(ell) != ell or ell < 1:
        raise ValueError(f"ell must be a positive integer, got {ell!r}")
    if not np.isfinite(cutoff) or cutoff <= 1.0:
        raise ValueError(f"cutoff must exceed 1, got {cutoff!r}")
    lo, hi = packing.analysis_region(margin)
    inside = np.all((packing.centres > lo) & (packing.centres < hi), axis=1)
    if not inside.any():
        raise ValueError("no grain inside the analysis region")
    pairs = contact_network(packing, tol=cutoff - 1.0).pairs
    bonds = np.vstack([pairs, pairs[:, ::-1]])
    delta = minimum_image(packing.centres[bonds[:, 1]] - packing.centres[bonds[:, 0]],
                          packing.box)
    length = np.linalg.norm(delta, axis=1)
    polar = np.arccos(np.clip(delta[:, 2] / length, -1.0, 1.0))
    azimuth = np.arctan2(delta[:, 1], delta[:, 0])
    orders = np.arange(-ell, ell + 1)
    harmonics = sph_harm_y(ell, orders[None, :], polar[:, None], azimuth[:, None])
    n = len(packing)
    degree = np.bincount(bonds[:, 0], minlength=n)
    qlm = np.zeros((n, len(orders)), dtype=complex)
    np.add.at(qlm, bonds[:, 0], harmonics)
    with np.errstate(invalid="ignore", divide="ignore"):
        qlm_mean = qlm / degree[:, None]
    norm = np.sqrt(np.sum(np.abs(qlm_mean) ** 2, axis=1))
    q_local = np.sqrt(4 * np.pi / (2 * ell + 1)) * norm

    region = inside & (degree > 0)
    in_region = region[bonds[:, 0]]
    total = harmonics[in_region].sum(axis=0) / max(int(in_region.sum()), 1)
    q_global = float(np.sqrt(4 * np.pi / (2 * ell + 1) * np.sum(np.abs(total) ** 2)))

    unit = np.where(norm[:, None] > 0, qlm_mean / np.where(norm > 0, norm, 1.0)[:, None], 0)
    dots = np.real(np.sum(unit[bonds[:, 0]] * np.conj(unit[bonds[:, 1]]), axis=1))
    solid_bonds = np.bincount(bonds[:, 0], weights=dots > bond_threshold, minlength=n)
    solid = solid_bonds >= min_solid_bonds
    return BondOrder(q_global=q_global, q_local=float(q_local[region].mean()),
                     solid_fraction=float(solid[inside].mean()), n_grains=int(inside.sum()))
