"""Shaking: ms per cycle of the numba kernels, the baseline's and today's, side by side.

One cycle = dilation, MC phase, collective drop-and-roll settling. "old" is the kernel module
of commit BASELINE (before the work on the cycle's cost), read from git into
build/cache/bench_shaking and run through today's engine; "new" is today's kernel with the
default settling (``settle_moves="steps"``), and at the paper's N "events" the exact moves to
the next contact event (``ShakeSettings(settle_moves="events")``). All start from the same
state with the same random streams, their cycles interleaved so that they see the same
machine load; "same" says whether old and new gave bit-identical positions after every timed
cycle. Each size starts from a deposit shaken for a few cycles; the time is the mean CPU time
(of this process, so that the other users of a shared machine count less) over the timed
cycles, with the spread (min-max). The lateral box grows as sqrt(N) so that the bed keeps
its height (about 14 d). The pure NumPy reference (brute-force neighbours, scipy nnls) runs
the same cycle on a small bed beside the kernel.

Threads: at N = 15 000 and 50 000, today's serial kernel beside the
domain-decomposed chain (``ShakeSettings(domains="auto")``, another Markov chain) with 1 and
with 2 numba threads, from the same state, cycles interleaved; wall time here (threads), so
the other users of the machine count: the load average is printed. "same" says whether the
1- and 2-thread runs stayed bit-identical after every timed cycle.

    python benchmarks/bench_shaking.py          # every size and phi, several minutes
    python benchmarks/bench_shaking.py --quick  # 500 and 1630, phi 0.58 and 0.62 only
    python benchmarks/bench_shaking.py --threads  # the thread comparison only
    python benchmarks/bench_shaking.py --variants  # settling variants, every phi

Variants: at the calibrated settings of each phi, the default cycle beside
longer settling steps, exact event moves, layered and sequential settling and no MC phase, with
the settling visits per grain and sweeps per cycle that set a cycle's cost.
"""

from __future__ import annotations

import argparse
import importlib.util
import inspect
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import ClassVar

import numba
import numpy as np

import bridges as br
from bridges._io import atomic_write
from bridges._reference import shaking as reference
from bridges.shaking import ShakeSettings, deposit, shake
from bridges.shaking import _kernels as kernels
from bridges.shaking._simulate import _kernel_state, _Run, _slabs

if __package__ in (None, ""):
    from common import header
else:
    from .common import header

AMPLITUDE = 0.03
SIZES = (500, 1630, 5000, 15000, 50000)
PAPER_N = 1630
THREAD_SIZES = (15000, 50000)
PHIS = (0.58, 0.59, 0.60, 0.62)
# Target ms per cycle (N = 1630, one core): default MC branch, compaction.
TARGET_MS = {0.58: 10.0, 0.59: 10.0, 0.60: 17.0, 0.62: 17.0}
# The paper-scale ensemble (params/paper/accuracy_cost.yaml): per phi, 100 runs of 2000
# cycles of equilibration, then 2 configurations 500 cycles apart (the first at 2000).
ENSEMBLE_RUNS, ENSEMBLE_CYCLES = 100, 2000 + (2 - 1) * 500
# main before the work on the cost of a cycle
BASELINE = "37fb599"
ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / "build" / "cache" / "bench_shaking"


def baseline_kernels():
    """The kernel module of commit BASELINE, or None where git or the commit is missing."""
    try:
        source = subprocess.run(["git", "show", f"{BASELINE}:bridges/shaking/_kernels.py"],
                                cwd=ROOT, capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    path = CACHE / f"kernels_{BASELINE}.py"
    if not path.exists() or path.read_text(encoding="utf-8") != source:
        CACHE.mkdir(parents=True, exist_ok=True)
        with atomic_write(path, "w") as handle:
            handle.write(source)
    spec = importlib.util.spec_from_file_location(f"kernels_{BASELINE}", path)
    module = importlib.util.module_from_spec(spec)
    # numba's cache finds a kernel's module again by its name
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return _Baseline(module)


class _Baseline:
    """The baseline's kernel module behind today's engine: ``shake_cycle`` takes today's
    arguments and passes on those the baseline has. A parameter added since must be at the
    value that gives the baseline's behaviour (NEUTRAL), or the comparison would be unfair."""

    # layered settling (0: collective or sequential, as before); no supports recorded
    NEUTRAL: ClassVar[dict] = {"layer": 0.0, "supports": np.empty((0, 3), np.int64)}

    def __init__(self, module):
        self.module = module
        self.names = list(inspect.signature(kernels.shake_cycle.py_func).parameters)
        kept = inspect.signature(module.shake_cycle.py_func).parameters
        self.keep = [name in kept for name in self.names]
        unknown = set(self.names) - set(kept) - set(self.NEUTRAL)
        if unknown or set(kept) - set(self.names):
            raise RuntimeError(f"the baseline's shake_cycle cannot run beside today's: "
                               f"parameters {sorted(unknown or set(kept) - set(self.names))}")

    def shake_cycle(self, *args):
        for name, value, keep in zip(self.names, args, self.keep, strict=True):
            if not keep and not np.array_equal(value, self.NEUTRAL[name]):
                raise ValueError(f"the baseline has no {name!r}: it runs only at "
                                 f"{name}={self.NEUTRAL[name]!r}, got {value!r}")
        kept = (value for value, keep in zip(args, self.keep, strict=True) if keep)
        self.module.shake_cycle(*kept)


def side_by_side(engines: dict, n: int, warm: int, timed: int, amplitude: float = AMPLITUDE,
                 settings: ShakeSettings | None = None, clock=time.process_time,
                 same: tuple[str, str] | None = ("old", "new")) -> dict:
    """Per engine (label -> (kernel module, ShakeSettings changes, numba threads)): mean and
    spread of ms per cycle by ``clock``, visits per grain; and under "same", whether the two
    engines ``same`` names stayed bit-identical (None when one is missing, or no pair)."""
    side = 10.0 * np.sqrt(n / PAPER_N)
    base = replace(settings or ShakeSettings(), box=(side, side))
    start = shake(deposit(n, 1, base), amplitude, warm, seed=2, settings=base)
    runs, threads = {}, {}
    for label, (module, changes, count) in engines.items():
        runs[label] = _Run(start, replace(base, **changes))
        runs[label].run = module
        threads[label] = count
    times = {label: [] for label in runs}
    visits = dict.fromkeys(runs, 0.0)
    sweeps = dict.fromkeys(runs, 0.0)
    identical = None if same is None else (all(label in runs for label in same) or None)
    default_threads = numba.get_num_threads()
    try:
        for cycle in range(timed):
            for label, run in runs.items():
                numba.set_num_threads(threads[label])
                state = _kernel_state(3, 0, cycle)
                begin = clock()
                run.cycle(amplitude, state)
                times[label].append(1e3 * (clock() - begin))
                visits[label] += run.stats[kernels.STAT_VISITS] / timed / n
                sweeps[label] += run.stats[kernels.STAT_SWEEPS] / timed
            if identical is not None:
                identical &= bool(np.array_equal(runs[same[0]].pos, runs[same[1]].pos))
    finally:
        numba.set_num_threads(default_threads)
    row = {label: {"ms": float(np.mean(times[label])), "min": float(np.min(times[label])),
                   "max": float(np.max(times[label])), "visits": visits[label],
                   "sweeps": sweeps[label]}
           for label in runs}
    row["same"] = identical
    return row


def _print_rows(labels: list[str], rows: list[tuple[str, dict]], targets=None,
                ratios: tuple[tuple[str, str], ...] = (("old", "new"),)) -> None:
    """One line per row; ``ratios`` (a, b): the speed-up ms(a) / ms(b) where both ran."""
    ratios = tuple((a, b) for a, b in ratios if a in labels and b in labels)
    cells = " ".join(f"{label + ' ms (min-max)':>24} {'visits/grain':>12}" for label in labels)
    speedup = "".join(f" {a + '/' + b:>{max(7, len(a + b) + 1)}}" for a, b in ratios)
    target = "  target" if targets else ""
    print(f"{'':>12} {cells}{speedup}{target}  same")
    for key, row in rows:
        line = " ".join(f"{row[m]['ms']:>9.1f} ({row[m]['min']:>6.1f}-{row[m]['max']:>6.1f})"
                        f" {row[m]['visits']:>12.1f}" for m in labels)
        for a, b in ratios:
            line += f" {row[a]['ms'] / row[b]['ms']:>{max(6, len(a + b))}.2f}x"
        if targets:
            line += f"  {targets[key]:>6.0f}"
        same = {None: "-", True: "yes", False: "NO"}[row["same"]]
        print(f"{key:>12} {line}  {same}")


def threads_side_by_side(sizes) -> None:
    """Serial kernel, domain chain on 1 and on 2 threads; wall time, load printed."""
    auto = {"domains": "auto"}
    engines = {"serial": (kernels, {}, 1), "1 thread": (kernels, auto, 1),
               "2 threads": (kernels, auto, 2)}
    if numba.config.NUMBA_NUM_THREADS < 2:
        print("threads: numba has a single thread here (NUMBA_NUM_THREADS): no comparison")
        return
    side_by_side(engines, 3000, 1, 1, clock=time.perf_counter)  # compile / load the cache
    for label, phi in (("A = 0.03, default MC phase", None), ("compaction branch", 0.62)):
        amplitude, settings = AMPLITUDE, None
        if phi is not None:
            amplitude, settings = br.settings_for_phi(phi)
            label = f"{label} (settings of phi {phi:.2f}: {settings.mc_sweeps} sweeps)"
        print(f"threads, {label}: wall ms per cycle; the domain chain (domains='auto', another "
              f"Markov chain) on 1 and 2 threads beside the serial kernel; load average "
              f"{os.getloadavg()[0]:.2f} (1 min) before")
        rows = []
        for n in sizes:
            slabs = _slabs(replace(settings or ShakeSettings(), **auto),
                           10.0 * np.sqrt(n / PAPER_N), 0.5)
            rows.append((f"N {n} ({slabs})", side_by_side(
                engines, n, warm=3 if n <= 15000 else 2, timed=5 if n <= 15000 else 3,
                amplitude=amplitude, settings=settings, clock=time.perf_counter,
                same=("1 thread", "2 threads"))))
        _print_rows(list(engines), rows, ratios=(("1 thread", "2 threads"),
                                                 ("serial", "2 threads")))
        print(f"(N (slabs); same: 1 and 2 threads bit-identical; load average after "
              f"{os.getloadavg()[0]:.2f})")


# Settling variants beside the default at the calibrated settings (why a cycle costs what it
# costs): longer settling steps, exact moves to the next contact event, partly and wholly
# sequential settling, and the cycle without its MC phase.
VARIANTS = (("default", {}), ("roll_step x2", {"roll_step": 0.1}),
            ("roll_step x4", {"roll_step": 0.2}), ("events", {"settle_moves": "events"}),
            ("layered 2 d", {"settling": "layered"}), ("sequential", {"settling": "sequential"}),
            ("no MC sweeps", {"mc_sweeps": 0}))


def visits_by_variant(phis) -> None:
    """CPU ms per cycle, settling visits per grain and settling sweeps per cycle at N = 1630
    for each of VARIANTS, from the same steady state (another chain for all but the default:
    each runs its own cycles)."""
    print(f"N = {PAPER_N}: what a cycle's cost depends on. CPU ms per cycle, settling visits "
          f"per grain, settling sweeps per cycle; 10 cycles after 20 at the default settings")
    print(f"{'':>14}" + "".join(f" {phi:>24.2f}" for phi in phis))
    rows = {}
    for phi in phis:
        amplitude, settings = br.settings_for_phi(phi)
        engines = {label: (kernels, changes, 1) for label, changes in VARIANTS}
        rows[phi] = side_by_side(engines, PAPER_N, warm=20, timed=10, amplitude=amplitude,
                                 settings=settings, same=None)
    for label, _ in VARIANTS:
        print(f"{label:>14}" + "".join(
            f" {rows[phi][label]['ms']:>8.1f} {rows[phi][label]['visits']:>6.1f} "
            f"{rows[phi][label]['sweeps']:>8.0f}" for phi in phis))
    print("(columns per phi: ms, visits per grain, sweeps. A visit is a grain's stability test "
          "and, if unstable, one move; collective settling moves every unstable grain once a "
          "sweep)")


def reference_against_kernel(n: int = 40) -> tuple[float, float]:
    settings = ShakeSettings(box=(4.0, 4.0))
    bed = shake(deposit(n, 1, settings), AMPLITUDE, 3, seed=2, settings=settings)
    radii, mobile = np.ascontiguousarray(bed.radii), ~bed.fixed
    s = settings
    args = (4.0, 4.0, AMPLITUDE, s.mc_sweeps, s.mc_step, s.mc_bias, s.fall_step, s.roll_step,
            s.contact_eps, False, 0.0, False, s.max_settle_sweeps)
    pos = np.ascontiguousarray(bed.centres).copy()
    begin = time.perf_counter()
    reference.shake_cycle(pos, radii, mobile, *args, 0, np.empty((0, 3), np.int64),
                          np.array([5], dtype=np.uint64), np.zeros(kernels.N_STATS))
    python_seconds = time.perf_counter() - begin
    engine = _Run(bed, settings)
    repeats = 200
    begin = time.perf_counter()
    for _ in range(repeats):
        engine.pos[:] = bed.centres
        engine.cycle(AMPLITUDE, np.array([5], dtype=np.uint64))
    return python_seconds, (time.perf_counter() - begin) / repeats


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--threads", action="store_true", help="the thread comparison only")
    parser.add_argument("--variants", action="store_true",
                        help="the settling variants only, at every phi")
    args = parser.parse_args()
    if args.threads:
        print(header("shaking: serial kernel and domain chain on 1 and 2 threads"))
        threads_side_by_side(THREAD_SIZES)
        return
    if args.variants:
        print(header("shaking: the cost of a cycle by settling variant, one core"))
        visits_by_variant(PHIS)
        return
    sizes = SIZES[:2] if args.quick else SIZES
    phis = (PHIS[0], PHIS[-1]) if args.quick else PHIS
    print(header(f"shaking: one hybrid MC cycle, kernel of {BASELINE} ('old') and today's "
                 f"('new'), one core"))
    print(f"load average at start: {os.getloadavg()[0]:.2f} (1 min)")
    old = baseline_kernels()
    engines = {"new": (kernels, {"settle_moves": "steps"}, 1)}
    if old is None:
        print(f"(no git checkout with commit {BASELINE}: today's kernel only)")
    else:
        engines = {"old": (old, {"settle_moves": "steps"}, 1), **engines}
    with_events = {**engines, "events": (kernels, {"settle_moves": "events"}, 1)}
    side_by_side(with_events, 200, 1, 1)  # compile / load the numba cache
    by_phi = []
    for phi in phis:
        amplitude, settings = br.settings_for_phi(phi)
        row = side_by_side(with_events, PAPER_N, warm=20, timed=20, amplitude=amplitude,
                           settings=settings)
        by_phi.append((f"phi {phi:.2f}", row))
    print(f"N = {PAPER_N}, 20 cycles at the settings br.settings_for_phi gives (after 20 warm-up "
          f"cycles from a deposit); target ms per cycle:")
    _print_rows(list(with_events), by_phi,
                targets={f"phi {phi:.2f}": TARGET_MS[phi] for phi in phis})
    by_n = [(f"N {n}", side_by_side(engines, n, warm=10 if n <= 15000 else 3,
                                    timed=20 if n <= 5000 else (5 if n <= 15000 else 3)))
            for n in sizes]
    print(f"A = {AMPLITUDE}, default MC phase, by N:")
    _print_rows(list(engines), by_n)
    n = np.array([int(key.split()[1]) for key, _ in by_n], dtype=float)
    for label in engines:
        ms = np.array([row[label]["ms"] for _, row in by_n])
        exponent = np.polyfit(np.log(n), np.log(ms), 1)[0]
        print(f"scaling ({label}): time per cycle ~ N^{exponent:.2f} (least squares in "
              f"log-log, N = {int(n[0])} ... {int(n[-1])})")
    visits_by_variant(phis)
    threads_side_by_side(THREAD_SIZES[:1] if args.quick else THREAD_SIZES)
    python_s, kernel_s = reference_against_kernel()
    print(f"NumPy reference vs numba kernel, same cycle, N = 40 (+ base), box 4 x 4: "
          f"{python_s * 1e3:.0f} ms vs {kernel_s * 1e3:.3f} ms ({python_s / kernel_s:.0f}x)")
    for label in with_events:
        per_cycle_ms = sum(row[label]["ms"] for _, row in by_phi) * len(PHIS) / len(by_phi)
        hours = ENSEMBLE_RUNS * ENSEMBLE_CYCLES * per_cycle_ms / 3.6e6
        print(f"paper-scale ensemble (4 phi at their calibrated settings x {ENSEMBLE_RUNS} runs "
              f"x {ENSEMBLE_CYCLES} cycles, N = {PAPER_N}), {label}: {hours:.0f} core-hours, "
              f"{hours / os.cpu_count():.0f} h on the {os.cpu_count()} cores of this machine")
    print(f"load average at end: {os.getloadavg()[0]:.2f} (1 min)")


if __name__ == "__main__":
    main()
