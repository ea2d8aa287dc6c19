"""Real measured packings shipped with the package, for tests and examples."""

from __future__ import annotations

from bridges.packing import Packing, load
from bridges.paths import DATA

__all__ = ["finney"]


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
