"""The hybrid Monte Carlo shaking simulation (algorithms.md §1): see :mod:`.simulate`."""

from bridges.shaking.simulate import (
    ShakeSettings,
    deposit,
    load_state,
    save_state,
    shake,
    shake_iter,
    simulate,
)

__all__ = ["ShakeSettings", "deposit", "load_state", "save_state", "shake", "shake_iter",
           "simulate"]
