"""The hybrid Monte Carlo shaking simulation (algorithms.md §1).

:func:`simulate`, :func:`deposit`, :func:`shake` and :func:`shake_iter` run it (a
:class:`SettledPacking` keeps the supports the settling found, when asked for); the
calibration table (:func:`calibration_table`, :func:`settings_for_phi`,
:func:`amplitude_for_phi`, :func:`calibrated_range`) maps a target packing fraction to its
settings, and :func:`burn_in_for_phi` to the cycles its φ needs to become stationary;
:func:`bond_order` flags crystallisation; :func:`stationarity` finds the burn-in of
a φ series and :func:`autocorrelation_time` how many cycles apart its configurations are
independent (:func:`read_decorrelation` reads the measured table back). Implementations live
in private modules.
"""

from bridges.shaking._autocorrelation import (
    Autocorrelation,
    DecorrelationRow,
    autocorrelation_time,
    decorrelation_summary,
    decorrelation_table,
    independent_spacing,
    read_decorrelation,
)
from bridges.shaking._calibration import (
    amplitude_for_phi,
    burn_in_for_phi,
    calibrated_range,
    calibration_table,
    settings_for_phi,
)
from bridges.shaking._order import BondOrder, bond_order
from bridges.shaking._simulate import (
    SETTLING_MODES,
    SettledPacking,
    ShakeSettings,
    deposit,
    load_state,
    save_state,
    shake,
    shake_iter,
    simulate,
)
from bridges.shaking._stationarity import Stationarity, stationarity

__all__ = [
    "SETTLING_MODES",
    "Autocorrelation",
    "BondOrder",
    "DecorrelationRow",
    "SettledPacking",
    "ShakeSettings",
    "Stationarity",
    "amplitude_for_phi",
    "autocorrelation_time",
    "bond_order",
    "burn_in_for_phi",
    "calibrated_range",
    "calibration_table",
    "decorrelation_summary",
    "decorrelation_table",
    "deposit",
    "independent_spacing",
    "load_state",
    "read_decorrelation",
    "save_state",
    "settings_for_phi",
    "shake",
    "shake_iter",
    "simulate",
    "stationarity",
]
