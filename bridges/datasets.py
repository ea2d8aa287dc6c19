"""Packings for tests and examples: measured ones shipped with the package, and synthetic ones."""

from __future__ import annotations

import numpy as np

from bridges import _validate as check
from bridges._packing import Packing, load
from bridges.paths import DATA

__all__ = ["finney", "jittered_fcc"]


def finney() -> Packing:
    """Finney's random packing of equal ball bearings, a 176-sphere subset.

    Measured centres (J. L. Finney, Proc. R. Soc. Lond. A 319, 479, 1970), diameter 2 units,
    no periodicity and no floor; the z axis is not the direction of gravity of the original
    experiment. The coordinate error is about 0.2-0.3 % of a diameter, so contact tolerances
    below that are meaningless. Provenance: ``bridges/data/finney176.md``.

    Returns
    -------
    Packing
    """
    return load(DATA / "finney176.csv")


def jittered_fcc(cells: tuple[int, int, int], jitter: float, seed, periodic: bool = True
                 ) -> Packing:
    """An fcc lattice of unit-diameter spheres with Gaussian displacements: a synthetic packing.

    Nearest neighbours of the perfect lattice touch; the displacements break the symmetry, so
    that at a contact tolerance of a few per cent every grain keeps several contacts and a
    fraction of them form bridges. It is a cheap stand-in for a random packing in tests and
    benchmarks, not a model of one (it is crystalline and grains may overlap by ~jitter).

    Parameters
    ----------
    cells : (int, int, int)
        Unit cells along x, y, z (4 grains each).
    jitter : float
        Standard deviation of the displacement of each coordinate, in diameters.
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
    periodic : bool
        Lateral periodic box of the lattice's size, or no box.

    Returns
    -------
    Packing
        Floor at 0; the lowest layer sits on it.
    """
    if len(cells) != 3 or min(cells) < 1:
        raise ValueError(f"cells must be three positive integers, got {cells}")
    rng = check.generator(seed)
    spacing = np.sqrt(2.0)
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * spacing
    grid = np.stack(np.meshgrid(*(np.arange(c) for c in cells), indexing="ij"), -1)
    centres = (grid.reshape(-1, 1, 3) * spacing + basis).reshape(-1, 3)
    centres = centres + rng.normal(scale=jitter, size=centres.shape)
    centres[:, 2] += 0.5
    box = (cells[0] * spacing, cells[1] * spacing) if periodic else None
    return Packing(centres, 0.5, box=box, floor=0.0)
