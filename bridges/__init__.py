"""bridges: find and measure bridges (arches of mutually stabilising grains) in 3D packings.

The public API is listed in ``__all__``; everything else is internal.
"""

from bridges import datasets, ensemble, experiment, fits, paths, results, stats
from bridges._clusters import Bridge, BridgeSet, find_bridges, mutual_pairs
from bridges._compare import bridge_agreement, match_grains
from bridges._contacts import (
    ContactNetwork,
    Overlaps,
    contact_network,
    contacts,
    overlaps,
    pair_distances,
    touches_floor,
)
from bridges._descriptors import DescriptorOptions
from bridges._io import save_figure
from bridges._packing import Packing, load
from bridges._supports import FLOOR, NO_SUPPORT, Supports, support_details, supports
from bridges._table import BridgeTable, read_table
from bridges._version import __version__
from bridges.imaging import Scene, read_volume, render, segment, segment_grains
from bridges.shaking import ShakeSettings, amplitude_for_phi, settings_for_phi, shake, simulate

__all__ = [
    "FLOOR",
    "NO_SUPPORT",
    "Bridge",
    "BridgeSet",
    "BridgeTable",
    "ContactNetwork",
    "DescriptorOptions",
    "Overlaps",
    "Packing",
    "Scene",
    "ShakeSettings",
    "Supports",
    "__version__",
    "amplitude_for_phi",
    "bridge_agreement",
    "contact_network",
    "contacts",
    "datasets",
    "ensemble",
    "experiment",
    "find_bridges",
    "fits",
    "load",
    "match_grains",
    "mutual_pairs",
    "overlaps",
    "pair_distances",
    "paths",
    "read_table",
    "read_volume",
    "render",
    "results",
    "save_figure",
    "segment",
    "segment_grains",
    "settings_for_phi",
    "shake",
    "simulate",
    "stats",
    "support_details",
    "supports",
    "touches_floor",
]
