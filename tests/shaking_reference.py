"""Test references for the shaking tests: stability and mutual stabilisation, in plain NumPy.

Written independently of bridges.shaking and of the library's own supports/bridges code:
``mutual_pair_members`` serves as an independent check of ``bridges.find_bridges`` on shaken
packings. Not collected by pytest (no ``test_`` prefix).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from scipy.optimize import nnls

import bridges as br

Z_HAT = np.array([0.0, 0.0, 1.0])


def contact_normals(packing: br.Packing, tol: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """For each grain: its contacts (gap < tol (r_i + r_j)) and unit normals towards it."""
    pairs = br.contacts(packing, tol=tol)
    neighbours = [[] for _ in range(len(packing))]
    for i, j in pairs:
        neighbours[i].append(j)
        neighbours[j].append(i)
    box = np.array(packing.box)
    indices, normals = [], []
    for i, others in enumerate(neighbours):
        others = np.array(others, dtype=int)
        delta = packing.centres[i] - packing.centres[others]
        delta[:, :2] -= box * np.round(delta[:, :2] / box)
        indices.append(others)
        normals.append(delta / np.linalg.norm(delta, axis=1)[:, None] if len(others) else
                       np.empty((0, 3)))
    return indices, normals


def unstable_grains(packing: br.Packing, tol: float = 1e-3, residual: float = 1e-9) -> np.ndarray:
    """Mobile grains neither touching the floor nor held: nnls of z-hat on their normals."""
    grounded = br.touches_floor(packing, tol=tol)
    _, normals = contact_normals(packing, tol)
    bad = []
    for i in np.flatnonzero(~packing.fixed & ~grounded):
        if len(normals[i]) < 3 or nnls(normals[i].T, Z_HAT)[1] > residual:
            bad.append(i)
    return np.array(bad, dtype=int)


def stabilising_triplets(packing: br.Packing, tol: float = 1e-3,
                         lam_tol: float = 1e-9) -> list[tuple[int, int, int] | None]:
    """Lowest-centroid stabilising triplet of each mobile, ungrounded grain (else None)."""
    grounded = br.touches_floor(packing, tol=tol)
    indices, normals = contact_normals(packing, tol)
    z = packing.centres[:, 2]
    triplets = []
    for i in range(len(packing)):
        best, best_height = None, np.inf
        if not packing.fixed[i] and not grounded[i]:
            for a, b, c in combinations(range(len(indices[i])), 3):
                matrix = normals[i][[a, b, c]].T
                if abs(np.linalg.det(matrix)) < 1e-12:
                    continue
                weights = np.linalg.solve(matrix, Z_HAT)
                height = z[indices[i][[a, b, c]]].mean()
                if weights.min() >= -lam_tol and height < best_height:
                    best = tuple(int(j) for j in indices[i][[a, b, c]])
                    best_height = height
        triplets.append(best)
    return triplets


def mutual_pair_members(packing: br.Packing, tol: float = 1e-3) -> np.ndarray:
    """Grains in at least one mutually stabilising pair (each in the other's triplet)."""
    triplets = stabilising_triplets(packing, tol)
    members = np.zeros(len(packing), dtype=bool)
    for i, triplet in enumerate(triplets):
        for j in triplet or ():
            if triplets[j] is not None and i in triplets[j]:
                members[i] = members[j] = True
    return members
