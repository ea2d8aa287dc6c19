"""bridges: find and measure bridges (arches of mutually stabilising grains) in 3D packings.

The public API is listed in ``__all__``; everything else is internal.
"""

from importlib.metadata import PackageNotFoundError, version

from bridges import datasets, paths
from bridges._io import save_figure
from bridges.contacts import contacts, contacts_with_distances, pair_distances, touches_floor
from bridges.packing import Overlaps, Packing, load
from bridges.shaking import ShakeSettings, shake, simulate
from bridges.shaking.calibration import amplitude_for_phi, settings_for_phi

try:
    __version__ = version("bridges")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

__all__ = [
    "Overlaps",
    "Packing",
    "ShakeSettings",
    "__version__",
    "amplitude_for_phi",
    "contacts",
    "contacts_with_distances",
    "datasets",
    "load",
    "pair_distances",
    "paths",
    "save_figure",
    "settings_for_phi",
    "shake",
    "simulate",
    "touches_floor",
]
