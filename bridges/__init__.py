"""bridges: find and measure bridges (arches of mutually stabilising grains) in 3D packings.

The public API is listed in ``__all__``; everything else is internal.

Names are imported on first use (PEP 562): ``import bridges`` costs little, so that
``bridges --version`` and ``bridges info`` start quickly, and scikit-image, scipy.optimize
and the numba kernels load only when something needs them.
"""

import importlib

from bridges._version import __version__

# Where each public name lives; a public module maps to None.
_HOMES = {
    **dict.fromkeys(("archive", "datasets", "ensemble", "fits", "imaging", "paper", "paths",
                     "recipe", "shaking", "stats")),
    **dict.fromkeys(("Bridge", "BridgeSet", "bridges_from_triplets", "find_bridges",
                     "mutual_pairs"), "_clusters"),
    **dict.fromkeys(("bridge_agreement", "match_grains"), "_compare"),
    **dict.fromkeys(("ContactNetwork", "Overlaps", "contact_network", "contacts", "overlaps",
                     "pair_distances", "touches_floor"), "_contacts"),
    "DescriptorOptions": "_descriptors",
    "save_figure": "_io",
    **dict.fromkeys(("Packing", "load", "read_lammps_dump"), "_packing"),
    **dict.fromkeys(("FLOOR", "NO_SUPPORT", "Supports", "support_details", "supports"),
                    "_supports"),
    **dict.fromkeys(("BridgeTable", "read_table"), "_table"),
    **dict.fromkeys(("Scene", "read_volume", "render", "segment", "segment_grains"),
                    "imaging"),
    **dict.fromkeys(("ShakeSettings", "amplitude_for_phi", "settings_for_phi", "shake",
                     "simulate"), "shaking"),
}


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module 'bridges' has no attribute {name!r}")
    home = _HOMES[name]
    if home is None:
        value = importlib.import_module(f"bridges.{name}")
    else:
        value = getattr(importlib.import_module(f"bridges.{home}"), name)
    globals()[name] = value  # later look-ups bypass __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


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
    "archive",
    "bridge_agreement",
    "bridges_from_triplets",
    "contact_network",
    "contacts",
    "datasets",
    "ensemble",
    "find_bridges",
    "fits",
    "load",
    "match_grains",
    "mutual_pairs",
    "overlaps",
    "pair_distances",
    "paper",
    "paths",
    "read_lammps_dump",
    "read_table",
    "read_volume",
    "recipe",
    "render",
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
