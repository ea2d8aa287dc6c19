"""bridges: find and measure bridges (arches of mutually stabilising grains) in 3D packings.

The public API is listed in ``__all__``; everything else is internal.
"""

from importlib.metadata import PackageNotFoundError, version

from bridges import datasets, fits, paths, stats
from bridges._io import save_figure
from bridges.contacts import contacts, contacts_with_distances, pair_distances, touches_floor
from bridges.packing import Overlaps, Packing, load

try:
    __version__ = version("bridges")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

__all__ = [
    "Overlaps",
    "Packing",
    "__version__",
    "contacts",
    "contacts_with_distances",
    "datasets",
    "fits",
    "load",
    "pair_distances",
    "paths",
    "save_figure",
    "stats",
    "touches_floor",
]
