"""Shaking: ms per cycle of this checkout beside another revision's, each in a process of its own.

For a change to the kernels that must not cost speed (a reshaping, a refactoring): the two
packages run the same cycles side by side on one machine, so that they see the same load.
The baseline is a git revision (default ``main``), its package exported once into
build/cache/bench_shaking_revision/<commit>, or a directory holding a package (a checkout);
this checkout is the package beside this script. Each runs in a worker process of its own
(the package first on its PYTHONPATH, the numba cache of ``NUMBA_CACHE_DIR``), which builds
the start state of every phi (a deposit of N grains shaken a few cycles at the settings
``br.settings_for_phi`` gives) and then, on request, times a repeat: ``--cycles`` cycles from
that start with the same random streams, CPU time of the worker (so that the machine's other
users count less). The repeats alternate between the two workers, in the order A B B A, so
that a drift in the load falls on both alike; the first repeat of each is a warm-up, not
counted. The table gives the min and median of the repeats per cycle and their ratio; "same"
says whether the two packages left bit-identical positions after every repeat.

    python benchmarks/bench_shaking_revision.py                       # against main
    python benchmarks/bench_shaking_revision.py --baseline ../main --repeats 15
    python benchmarks/bench_shaking_revision.py --baseline . --record-supports

With ``--record-supports`` this checkout records the supports of the settling
(``record_supports=True``) and the baseline does not: beside itself (``--baseline .``), what
the record costs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    from common import header, source_tree
else:
    from .common import header, source_tree

ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / "build" / "cache" / "bench_shaking_revision"
PAPER_N = 1630
PHIS = (0.58, 0.62)
# Cycles from a deposit before the timed ones, and the seeds of both.
WARM_CYCLES, DEPOSIT_SEED, SHAKE_SEED, TIMED_SEED = 10, 1, 2, 3


# ------------------------------------------------------------------------------ the worker
def worker(n: int, phis: list[float], cycles: int, record: bool = False) -> None:
    """Serve timing requests on stdin (one phi's index a line) with one JSON line each on
    stdout: CPU ms per cycle of ``cycles`` cycles from that phi's start (recording the
    supports with ``record``), and a digest of the positions they leave. The first line says
    where the package was imported from and the digests of the start states."""
    import bridges as br
    from bridges.shaking import deposit, shake
    from bridges.shaking._simulate import _kernel_state, _Run

    side = 10.0 * np.sqrt(n / PAPER_N)
    starts = []
    for phi in phis:
        amplitude, settings = br.settings_for_phi(phi)
        settings = replace(settings, box=(side, side))
        start = shake(deposit(n, DEPOSIT_SEED, settings), amplitude, WARM_CYCLES,
                      seed=SHAKE_SEED, settings=settings)
        starts.append((start, amplitude, settings))
    print(json.dumps({"package": str(Path(br.__file__).parent),
                      "start": [_digest(start.centres) for start, _, _ in starts]}), flush=True)
    for line in sys.stdin:
        start, amplitude, settings = starts[int(line)]
        # only a package that has the record is asked for it
        run = _Run(start, settings, record_supports=True) if record else _Run(start, settings)
        begin = time.process_time()
        for cycle in range(cycles):
            run.cycle(amplitude, _kernel_state(TIMED_SEED, 0, cycle))
        ms = 1e3 * (time.process_time() - begin) / cycles
        print(json.dumps({"ms": ms, "digest": _digest(run.pos)}), flush=True)


def _digest(pos: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(pos, dtype=np.float64).tobytes()).hexdigest()


# ------------------------------------------------------------------------------ the driver
class Worker:
    """A worker process running the package in ``tree``."""

    def __init__(self, tree: Path, n: int, phis: list[float], cycles: int,
                 record: bool = False):
        environment = {**os.environ, "PYTHONPATH": str(tree), "BRIDGES_ROOT": str(tree)}
        self.process = subprocess.Popen(
            [sys.executable, __file__, "--worker", "--n", str(n), "--cycles", str(cycles),
             "--phi", *map(str, phis), *(["--record-supports"] if record else [])],
            cwd=tree, env=environment, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            text=True)
        ready = self._read()
        self.package, self.start = ready["package"], ready["start"]

    def _read(self) -> dict:
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError(f"the worker exited with status {self.process.wait()}")
        return json.loads(line)

    def repeat(self, phi_index: int) -> dict:
        self.process.stdin.write(f"{phi_index}\n")
        self.process.stdin.flush()
        return self._read()

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait()


def baseline_tree(baseline: str) -> Path:
    """The directory of the baseline's package: ``baseline`` itself when it is one, else the
    export of that git revision."""
    if (Path(baseline) / "bridges" / "__init__.py").is_file():
        return Path(baseline).resolve()
    tree = source_tree(baseline, ROOT, CACHE)
    if tree is None:
        raise SystemExit(f"no package directory or git revision {baseline!r}")
    return tree


def side_by_side(trees: dict, n: int, phis: list[float], cycles: int, repeats: int,
                 record: bool = False) -> dict:
    """Per phi and label of ``trees``: the ms per cycle of every counted repeat; and per phi
    whether every repeat (and the start) was bit-identical between the two. With
    ``record`` the second tree records the supports."""
    workers = {label: Worker(tree, n, phis, cycles, record and k == 1)
               for k, (label, tree) in enumerate(trees.items())}
    try:
        for label, work in workers.items():
            print(f"{label}: package {work.package}")
        times = {phi: {label: [] for label in workers} for phi in phis}
        first, second = workers
        same = {phi: workers[first].start[k] == workers[second].start[k]
                for k, phi in enumerate(phis)}
        for r in range(repeats + 1):
            order = (first, second) if r % 2 == 0 else (second, first)
            for k, phi in enumerate(phis):
                results = {label: workers[label].repeat(k) for label in order}
                same[phi] &= results[first]["digest"] == results[second]["digest"]
                if r > 0:  # the first repeat warms up
                    for label, result in results.items():
                        times[phi][label].append(result["ms"])
    finally:
        for work in workers.values():
            work.close()
    return {"times": times, "same": same}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--baseline", default="main",
                        help="git revision or package directory to compare with (default main)")
    parser.add_argument("--n", type=int, default=PAPER_N, help="mobile grains")
    parser.add_argument("--phi", type=float, nargs="+", default=list(PHIS),
                        help="packing fractions whose calibrated settings are timed")
    parser.add_argument("--cycles", type=int, default=5, help="cycles per repeat")
    parser.add_argument("--repeats", type=int, default=11, help="counted repeats per package")
    parser.add_argument("--record-supports", action="store_true",
                        help="this checkout records the supports of the settling")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.n, args.phi, args.cycles, args.record_supports)
        return
    trees = {"baseline": baseline_tree(args.baseline), "this checkout": ROOT}
    recording = " recording the supports" if args.record_supports else ""
    print(header(f"shaking: CPU ms per cycle, {args.baseline} ('baseline') beside this "
                 f"checkout{recording}, one core each, interleaved"))
    print(f"load average at start: {os.getloadavg()[0]:.2f} (1 min)")
    result = side_by_side(trees, args.n, args.phi, args.cycles, args.repeats,
                          args.record_supports)
    print(f"N = {args.n}, {args.repeats} repeats of {args.cycles} cycles per package (after one "
          f"warm-up), from {WARM_CYCLES} cycles after a deposit, at the settings "
          f"br.settings_for_phi gives")
    labels = list(trees)
    print(f"{'':>9}" + "".join(f" {label + ' min':>18} {'median':>8}" for label in labels)
          + f" {'min ratio':>10} {'median ratio':>13}  same")
    for phi in args.phi:
        times = result["times"][phi]
        mins = [min(times[label]) for label in labels]
        medians = [float(np.median(times[label])) for label in labels]
        cells = "".join(f" {low:>18.1f} {mid:>8.1f}" for low, mid in zip(mins, medians,
                                                                      strict=True))
        same = "yes" if result["same"][phi] else "NO"
        print(f"phi {phi:.2f}{cells} {mins[1] / mins[0]:>10.3f} "
              f"{medians[1] / medians[0]:>13.3f}  {same}")
    print(f"(ratio: this checkout / baseline; load average at end: {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
