"""The engine switch: numba kernels, compiled or run as the plain Python they are written in.

Every function backed by a numba kernel takes a keyword-only ``engine`` argument, in the manner
of trackpy's ``engine=``: ``"numba"`` (the default) runs the compiled kernel, ``"python"`` the
same kernel's own source uncompiled (:func:`uncompiled`), and with it every kernel that it
calls, whichever module defines them. Its results are those of the compiled kernel up to the
last bits of a few library functions (numba and numpy each have their own ``arccos`` or
``eigh``). It is slow, and meant for debugging a kernel (a breakpoint, a print, a traceback
with line numbers, no compilation) and for checking that what numba compiles does what the
source says, which is why the switch is documented but not advertised in the examples.

It is not the oracle of the tests. :mod:`bridges._reference` holds implementations of the same
rules written apart from the kernels (brute-force neighbours, ``numpy.linalg``, scipy and
scikit-image), which only the tests and benchmarks import: a kernel checked against its
reference is checked against code that shares none of its mistakes, and nothing a user runs
depends on the oracles (``tests/test_architecture.py`` forbids it). Were ``engine="python"``
to run the references, as it once did, the oracles would be part of the library, bound to
keep every argument and result of the kernels for the users' sake rather than to state the
rules plainly; the tests bind a kernel's name to its reference for one test instead
(``tests/engines.py``).
"""

from __future__ import annotations

import functools
import hashlib
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FunctionType, ModuleType

import numpy as np

ENGINES = ("numba", "python")
DEFAULT_ENGINE = "numba"

# Kernel modules whose cache was checked in this process, and whether the notice was shown:
# a fresh install spends tens of seconds compiling, which deserves one line, once.
_checked: set[str] = set()
_announced = False
# The uncompiled twin of each kernel module asked for (uncompiled), by module name.
_uncompiled: dict[str, ModuleType] = {}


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


def _is_dispatcher(obj) -> bool:
    """Whether ``obj`` is a numba dispatcher (an ``@njit`` kernel)."""
    return hasattr(obj, "py_func") and hasattr(obj, "_cache")


def _dispatchers(module: ModuleType) -> list:
    """The ``@njit(cache=True)`` dispatchers among the names of ``module``."""
    return [obj for obj in vars(module).values() if _is_dispatcher(obj)]


def key_caches_to_sources(modules: Sequence[ModuleType]) -> None:
    """Key the on-disk caches of the kernels of ``modules`` to the sources of them all.

    numba keys a kernel's cache to the file that defines it, yet compiles into it the
    kernels it calls, whichever module defines them: an edit to one module of kernels that
    call one another across modules would leave its callers' caches stale, and they would
    go on running the old code. Every dispatcher of ``modules`` gets one stamp instead, a
    hash of all their sources, so that an edit to any of them recompiles them all. numba's
    cache internals are a private API: if they change, the caches keep numba's own keys.

    Parameters
    ----------
    modules : sequence of module
        Modules of ``@njit(cache=True)`` kernels that call one another.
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


def _quiet(function: Callable) -> Callable:
    """``function`` run under ``numpy.errstate(all="ignore")``: compiled arithmetic neither
    warns nor raises where numpy's scalars would (the random stream's uint64 wrap-around, the
    inf of a division by zero under ``error_model="numpy"``)."""

    @functools.wraps(function)
    def run(*args, **kwargs):
        with np.errstate(all="ignore"):
            return function(*args, **kwargs)

    return run


def uncompiled(kernels: ModuleType) -> ModuleType:
    """The kernel module ``kernels`` as plain Python: every kernel it defines or imports, and
    every kernel those call, as the uncompiled function it was written as.

    Each dispatcher's ``py_func`` is bound anew to a copy of its module's namespace in which
    every dispatcher is its uncompiled twin, so the whole call tree runs uncompiled whichever
    module defines its parts; the other names (constants, bundles) are the module's own.
    Built once per module.
    """
    if kernels.__name__ in _uncompiled:
        return _uncompiled[kernels.__name__]
    namespaces: dict[str, dict] = {}
    twins: dict[int, FunctionType] = {}
    pending = _dispatchers(kernels)
    while pending:
        dispatcher = pending.pop()
        if id(dispatcher) in twins:
            continue
        function = dispatcher.py_func
        home = function.__globals__
        if home["__name__"] not in namespaces:
            namespaces[home["__name__"]] = dict(home)
            pending.extend(obj for obj in home.values() if _is_dispatcher(obj))
        twin = FunctionType(function.__code__, namespaces[home["__name__"]], function.__name__,
                            function.__defaults__, function.__closure__)
        twin.__kwdefaults__ = function.__kwdefaults__
        twin.__doc__ = function.__doc__
        twins[id(dispatcher)] = twin
    for namespace in namespaces.values():
        for name, obj in namespace.items():
            if _is_dispatcher(obj):
                namespace[name] = twins[id(obj)]
    module = ModuleType(f"{kernels.__name__} (uncompiled)", kernels.__doc__)
    for name, obj in vars(kernels).items():
        if not name.startswith("__"):
            setattr(module, name, _quiet(twins[id(obj)]) if _is_dispatcher(obj) else obj)
    _uncompiled[kernels.__name__] = module
    return module


def implementation(engine, kernels: ModuleType) -> ModuleType:
    """The module that runs ``engine``: ``kernels`` for numba, :func:`uncompiled` kernels
    for python.

    Choosing the kernels announces their compilation when it is about to happen
    (:func:`announce_compilation`)."""
    if check_engine(engine) == "numba":
        announce_compilation(kernels)
        return kernels
    return uncompiled(kernels)
