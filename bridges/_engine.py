"""The engine switch: numba kernels or their plain-Python references.

Every function backed by a numba kernel takes a keyword-only ``engine`` argument, in the manner
of trackpy's ``engine=``: ``"numba"`` (the default) runs the compiled kernel, ``"python"`` the
plain-Python reference of :mod:`bridges._reference` with the same arguments and results. The
reference is slow and meant for checking (tests, benchmarks, debugging a kernel), which is why
the switch is documented but not advertised in the examples.
"""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

ENGINES = ("numba", "python")
DEFAULT_ENGINE = "numba"

# Kernel modules whose cache was checked in this process, and whether the notice was shown:
# a fresh install spends tens of seconds compiling, which deserves one line, once.
_checked: set[str] = set()
_announced = False


def check_engine(engine) -> str:
    """``engine`` itself if it names an engine; TypeError or ValueError otherwise."""
    if not isinstance(engine, str):
        raise TypeError(f"engine must be a string, one of {ENGINES}, got {type(engine).__name__}")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    return engine


def _will_compile(dispatcher) -> bool:
    """Whether calling a ``@njit(cache=True)`` dispatcher compiles: nothing compiled in this
    process and no valid entry in its on-disk cache (a stale entry, after the source
    changed, does not count). Read from numba's cache index, a private API: if that changes,
    the answer is False and the notice is merely skipped. A kernel helper inlined into its
    callers (``inline="always"``) has no entry of its own: its callers' entries count."""
    try:
        if dispatcher.targetoptions.get("inline") == "always":
            return False
        return not dispatcher.signatures and not dispatcher._cache._cache_file._load_index()
    except (AttributeError, OSError, EOFError, ValueError):
        return False


def announce_compilation(kernels: ModuleType) -> None:
    """Print one line to stderr, once per process, when ``kernels`` are about to compile."""
    global _announced
    if _announced or kernels.__name__ in _checked:
        return
    _checked.add(kernels.__name__)
    if any(_will_compile(d) for d in _dispatchers(kernels)):
        _announced = True
        print("bridges: compiling numba kernels for this machine on first use (tens of "
              "seconds, once; cached for later runs; `bridges warm` compiles them all ahead)",
              file=sys.stderr, flush=True)


def skip_notice() -> None:
    """Announce no compilation in this process: for a caller that reports it itself."""
    global _announced
    _announced = True


def _dispatchers(module: ModuleType) -> list:
    """The ``@njit(cache=True)`` dispatchers among the names of ``module``."""
    return [obj for obj in vars(module).values()
            if hasattr(obj, "py_func") and hasattr(obj, "_cache")]


def key_caches_to_sources(modules: Sequence[ModuleType]) -> None:
    """Key the on-disk caches of the kernels of ``modules`` to the sources of them all.

    numba keys a kernel's cache to the file that defines it, yet compiles into it the
    kernels it calls, whichever module defines them: an edit to one module of kernels that
    call one another across modules would leave its callers' caches stale, and they would
    go on running the old code. Every dispatcher of ``modules`` gets one stamp instead, a
    hash of all their sources, so that an edit to any of them recompiles them all. numba's
    cache internals are a private API: if they change, the caches keep numba's own keys.
    """
    digest = hashlib.sha256()
    for module in modules:
        digest.update(Path(module.__file__).read_bytes())
    stamp = digest.digest()
    for module in modules:
        for dispatcher in _dispatchers(module):
            cache_file = getattr(dispatcher._cache, "_cache_file", None)
            if cache_file is None or not hasattr(cache_file, "_source_stamp"):
                return
            cache_file._source_stamp = stamp


def implementation(engine, kernels: ModuleType, reference: ModuleType) -> ModuleType:
    """The module that runs ``engine``: ``kernels`` for numba, ``reference`` for python.

    Choosing the kernels announces their compilation when it is about to happen
    (:func:`announce_compilation`)."""
    if check_engine(engine) == "numba":
        announce_compilation(kernels)
        return kernels
    return reference
