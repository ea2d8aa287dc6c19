"""The engine switch: numba kernels or their plain-Python references.

Every function backed by a numba kernel takes a keyword-only ``engine`` argument, in the manner
of trackpy's ``engine=``: ``"numba"`` (the default) runs the compiled kernel, ``"python"`` the
plain-Python reference of :mod:`bridges._reference` with the same arguments and results. The
reference is slow and meant for checking (tests, benchmarks, debugging a kernel), which is why
the switch is documented but not advertised in the examples.
"""

from __future__ import annotations

from types import ModuleType

ENGINES = ("numba", "python")
DEFAULT_ENGINE = "numba"


def check_engine(engine) -> str:
    """``engine`` itself if it names an engine; TypeError or ValueError otherwise."""
    if not isinstance(engine, str):
        raise TypeError(f"engine must be a string, one of {ENGINES}, got {type(engine).__name__}")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    return engine


def implementation(engine, kernels: ModuleType, reference: ModuleType) -> ModuleType:
    """The module that runs ``engine``: ``kernels`` for numba, ``reference`` for python."""
    return kernels if check_engine(engine) == "numba" else reference
