"""Compile the numba kernels ahead of their first use: ``bridges warm``.

The kernels are compiled for the machine they run on, the first time a command needs them,
and cached on disk for every later run. On a fresh install that first command waits for the
compilation (one line on stderr says so), tens of seconds where the same command otherwise
takes one. ``bridges warm`` (or ``python -m bridges.warm``) compiles every kernel once, ahead,
so that no later command waits: run it once after ``pip install``; ``make`` runs it when it
sets up ``.venv``. It compiles by running each family of kernels on a small input through the
public functions, so the cache holds exactly the argument types the commands pass.

The cache lives where numba keeps it: in ``NUMBA_CACHE_DIR`` when that is set (the Makefile
sets it to ``.numba_cache``), beside the package's sources otherwise (or in the user's cache
directory when those are read-only). Warming again costs only the loading (about a second):
numba recompiles a kernel only when its source changed.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable

# What each family of kernels serves, for the help and the progress lines.
FAMILIES = {
    "bridges": "bridge finding (analyse, report, ensemble)",
    "shaking": "the shaking simulation (simulate, ensemble)",
    "imaging": "tomogram segmentation (segment)",
}


def _bridge_kernels() -> None:
    import bridges

    bridges.find_bridges(bridges.datasets.finney(), tol=0.01)


def _shaking_kernels() -> None:
    from bridges.shaking import ShakeSettings, deposit, shake

    # a box wide enough for two slabs, so that the domain-decomposed cycle compiles too
    serial = ShakeSettings(box=(14.0, 3.0), mc_sweeps=1)
    packing = deposit(12, 0, serial)
    for settings in (serial, ShakeSettings(box=(14.0, 3.0), mc_sweeps=1, domains=2)):
        shake(packing, 0.03, 1, 0, settings)


def _imaging_kernels() -> None:
    import bridges
    from bridges.imaging import Blur, GaussianNoise, Scene

    # Finney's packing at 6 voxels per diameter: a scan of 24^3 voxels with a few whole grains
    voxel = 2.0 / 6
    scene = Scene(voxel_size=voxel, shape=(24, 24, 24), origin=(-11.5 * voxel,) * 3,
                  effects=(Blur(1.0), GaussianNoise(0.05, seed=1)))
    volume = bridges.render(bridges.datasets.finney(), scene)
    bridges.segment_grains(volume, voxel, origin=scene.origin, progress=False)


COMPILE: dict[str, Callable[[], None]] = {
    "bridges": _bridge_kernels,
    "shaking": _shaking_kernels,
    "imaging": _imaging_kernels,
}


def compile_kernels(families=tuple(FAMILIES), *, log=sys.stderr) -> dict[str, float]:
    """Compile (or load from the cache) the numba kernels of ``families``.

    Parameters
    ----------
    families : sequence of str
        Names among ``"bridges"``, ``"shaking"``, ``"imaging"`` (default: all).
    log : file-like or None
        Where one line per family goes (None: nowhere).

    Returns
    -------
    dict
        Seconds each family took: its compilation the first time, loading afterwards.
    """
    from bridges import _engine

    unknown = sorted(set(families) - set(FAMILIES))
    if unknown:
        raise ValueError(f"unknown kernel families {unknown}: choose among {list(FAMILIES)}")
    # these lines say what compiles: the first-use notice would repeat them
    _engine.skip_notice()
    seconds = {}
    for family in families:
        if log is not None:
            print(f"bridges: warming the kernels of {FAMILIES[family]} ...", end=" ",
                  file=log, flush=True)
        start = time.perf_counter()
        COMPILE[family]()
        seconds[family] = time.perf_counter() - start
        if log is not None:
            print(f"{seconds[family]:.1f} s", file=log, flush=True)
    return seconds


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``bridges warm`` (and ``python -m bridges.warm``)."""
    parser.add_argument("families", nargs="*", metavar="FAMILY",
                        help=f"kernel families to compile, among {', '.join(FAMILIES)} "
                             f"(default: all)")


def main(argv=None) -> int:
    """``python -m bridges.warm [FAMILY...]``."""
    parser = argparse.ArgumentParser(prog="python -m bridges.warm",
                                     description=__doc__.split("\n", 1)[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    compile_kernels(args.families or tuple(FAMILIES))
    return 0


if __name__ == "__main__":
    sys.exit(main())
