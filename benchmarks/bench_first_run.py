"""First run: wall time of a command on a fresh install (numba cache emptied) and warm, the
baseline's package and today's side by side, and today's after ``bridges warm``.

Each measurement is a fresh ``python -m bridges.cli`` with ``NUMBA_CACHE_DIR`` pointing at a
new empty directory (cold), then the same command again on the cache it left (warm); the
figure is the best of ``--repeats``, with the load average beside it (compilation is CPU
bound, so a busy machine slows it in proportion). The baseline is the package of commit
BASELINE (before the first run was worked on), read from git into build/cache/.

    python benchmarks/bench_first_run.py [--repeats 2] [--full-warm]

``--full-warm`` also times ``bridges warm`` of every kernel family into an empty cache
(minutes: what ``make`` spends once when it sets up .venv).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if __package__ in (None, ""):
    from common import header, source_tree
else:
    from .common import header, source_tree

ROOT = Path(__file__).resolve().parent.parent
FINNEY = ROOT / "bridges" / "data" / "finney176.csv"
# main before the first run was worked on
BASELINE = "4e913cd"
CACHE = ROOT / "build" / "cache" / "bench_first_run"
COMMANDS = {
    "analyse finney176.csv --tol 0.01": ["analyse", str(FINNEY), "--tol", "0.01"],
    "info finney176.csv": ["info", str(FINNEY)],
}
FIRST_COMMAND = "analyse finney176.csv --tol 0.01"
NOTICE = "compiling numba kernels"
WIDTH = 70


def _run(tree: Path, arguments: list[str], cache: str) -> tuple[float, bool]:
    """Wall seconds of ``bridges ARGUMENTS`` from the package in ``tree`` on numba cache
    ``cache``, and whether it announced a compilation."""
    environment = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": cache,
                   "BRIDGES_ROOT": str(tree)}
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "bridges.cli", *arguments], cwd=tree,
                          env=environment, capture_output=True, text=True, check=True)
    return time.perf_counter() - start, NOTICE in done.stderr


def measure(tree: Path, arguments: list[str], repeats: int, warm_first: bool = False
            ) -> dict[str, float | bool | str]:
    """Best cold and warm wall times of a command over ``repeats`` emptied caches; with
    ``warm_first``, ``bridges warm bridges`` runs on each emptied cache before the command."""
    cold, warm, compiled, loads = float("inf"), float("inf"), False, []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="numba_cache_") as cache:
            if warm_first:
                _run(tree, ["warm", "bridges"], cache)
            loads.append(os.getloadavg()[0])
            seconds, announced = _run(tree, arguments, cache)
            cold, compiled = min(cold, seconds), compiled or announced
            warm = min(warm, _run(tree, arguments, cache)[0])
    return {"cold": cold, "warm": warm, "compiled": compiled,
            "load": f"{min(loads):.1f}-{max(loads):.1f}"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeats", type=int, default=2,
                        help="emptied caches per figure, the best kept (default 2)")
    parser.add_argument("--full-warm", action="store_true",
                        help="also time `bridges warm` of every family into an empty cache")
    args = parser.parse_args()
    print(header(f"first run: cold (empty numba cache) and warm wall time of a command, "
                 f"package of {BASELINE} ('old') and today's, best of {args.repeats}"))
    old = source_tree(BASELINE, ROOT, CACHE)
    if old is None:
        print(f"(no git checkout with commit {BASELINE}: today's package only)")
    rows = [(f"old   {name}", old, arguments, False) for name, arguments in COMMANDS.items()
            if old is not None]
    rows += [(f"today {name}", ROOT, arguments, False) for name, arguments in COMMANDS.items()]
    # info compiles nothing: only the command that compiles is timed after warming
    rows.append((f"today {FIRST_COMMAND}, after `bridges warm bridges`", ROOT,
                 COMMANDS[FIRST_COMMAND], True))
    print(f"{'command':<{WIDTH}} {'cold s':>7} {'warm s':>7}  compiled  load (1 min)")
    for label, tree, arguments, warm_first in rows:
        figures = measure(tree, arguments, args.repeats, warm_first)
        print(f"{label:<{WIDTH}} {figures['cold']:>7.2f} {figures['warm']:>7.2f}  "
              f"{'yes' if figures['compiled'] else 'no':<8}  {figures['load']}", flush=True)
    if args.full_warm:
        with tempfile.TemporaryDirectory(prefix="numba_cache_") as cache:
            load = os.getloadavg()[0]
            seconds, _ = _run(ROOT, ["warm"], cache)
            again, _ = _run(ROOT, ["warm"], cache)
        print(f"{'today bridges warm (every family), empty cache / again':<{WIDTH}} "
              f"{seconds:>7.1f} {again:>7.1f}  {'':<8}  {load:.1f}")


if __name__ == "__main__":
    main()
