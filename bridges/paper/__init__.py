"""The reproduction of one paper: Cao, Chakrabortty, Barker, Mehta and Wang, "Bridges in
three-dimensional granular packings: experiments and simulations" (EPL 102, 24004, 2013).

The library beside this subpackage (packing, contacts, bridges, stats, fits, shaking,
imaging, ensemble, archive, plot) is what a user points at their own data; this subpackage
is the harness that exists for the paper alone, and nothing in the library imports it:

- :mod:`bridges.paper.experiment`: the paper's systems at each parameter scale (its four
  simulated φ, its two bead systems as synthetic scans), computed once for every figure;
- :mod:`bridges.paper.fidelity`: how much each reconstructed choice moves the numbers;
- :mod:`bridges.paper.identification`: the contact tolerance, triplet rule and main axis
  of bridge identification side by side on shaken packings;
- :mod:`bridges.paper.alpha_vs_z`: α and τ against the contact number across generators
  (the MC shaking, its committed archive, LAMMPS pours);
- :mod:`bridges.paper.accuracy`: what accuracy costs in time;
- :mod:`bridges.paper.results`: the paper's values beside the reproduced ones;
- :func:`write_index`, :func:`main_figure`: the index of the executed figure reports.

Submodules are imported on first use.
"""

import importlib

_SUBMODULES = ("accuracy", "alpha_vs_z", "experiment", "fidelity", "identification",
               "results")
_INDEX = ("main_figure", "write_index")

__all__ = [*_SUBMODULES, *_INDEX]


def __getattr__(name: str):
    if name in _SUBMODULES:
        value = importlib.import_module(f"bridges.paper.{name}")
    elif name in _INDEX:
        value = getattr(importlib.import_module("bridges.paper._index"), name)
    else:
        raise AttributeError(f"module 'bridges.paper' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
