"""bridges: find and measure bridges (arches of mutually stabilising grains) in 3D packings.

The public API is listed in ``__all__``; everything else is internal.
"""

from importlib.metadata import PackageNotFoundError, version

from bridges import datasets, paths
from bridges._io import save_figure
from bridges.contacts import contacts, contacts_with_distances, pair_distances, touches_floor
from bridges.imaging import Scene, read_volume, render, segment, segment_grains
from bridges.packing import Overlaps, Packing, load

try:
    __version__ = version("bridges")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

__all__ = [
    "Overlaps",
    "Packing",
    "Scene",
    "__version__",
    "contacts",
    "contacts_with_distances",
    "datasets",
    "load",
    "pair_distances",
    "paths",
    "read_volume",
    "render",
    "save_figure",
    "segment",
    "segment_grains",
    "touches_floor",
]
