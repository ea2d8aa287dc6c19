"""Shaking: cycles per second of the numba kernels, their N-scaling, and the NumPy reference.

One cycle = dilation, 20 MC sweeps, collective drop-and-roll settling (default settings,
amplitude 0.03, near the middle of the calibrated range). The lateral box grows as sqrt(N)
so that the bed keeps its height (about 14 d), as a wider cell of the paper's setup would.
Each size starts from a deposit shaken for a few cycles; the time is the mean over the
timed cycles (settling work varies from cycle to cycle, so a best-of would flatter it).
The pure NumPy reference (brute-force neighbours, scipy nnls) runs the same cycle on a
small bed beside the kernel.

    python benchmarks/bench_shaking.py          # default sizes, a few minutes
    python benchmarks/bench_shaking.py --quick  # 500 and 1630 only
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from bridges._reference import shaking as reference
from bridges.shaking import ShakeSettings, deposit, shake
from bridges.shaking import _kernels as kernels
from bridges.shaking._simulate import _kernel_state, _Run

if __package__ in (None, ""):
    from common import header
else:
    from .common import header

AMPLITUDE = 0.03
SIZES = (500, 1630, 5000, 15000, 50000)
PAPER_N = 1630
COMPACTION = {"mc_sweeps": 400, "mc_step": 0.02, "mc_bias": 0.5}


def timed_cycles(n: int, warm: int, timed: int, amplitude: float = AMPLITUDE,
                 mc: dict | None = None) -> dict:
    side = 10.0 * np.sqrt(n / PAPER_N)
    settings = replace(ShakeSettings(box=(side, side)), **(mc or {}))
    start = shake(deposit(n, 1, settings), amplitude, warm, seed=2, settings=settings)
    engine = _Run(start, settings)
    seconds, visits, sweeps = 0.0, 0.0, 0.0
    for cycle in range(timed):
        state = _kernel_state(3, 0, cycle)
        begin = time.perf_counter()
        engine.cycle(amplitude, state)
        seconds += time.perf_counter() - begin
        visits += engine.stats[kernels.STAT_VISITS]
        sweeps += engine.stats[kernels.STAT_SWEEPS]
    return {"n": n, "box": side, "ms": 1e3 * seconds / timed,
            "visits_per_grain": visits / timed / n, "sweeps": sweeps / timed}


def reference_against_kernel(n: int = 40) -> tuple[float, float]:
    settings = ShakeSettings(box=(4.0, 4.0))
    bed = shake(deposit(n, 1, settings), AMPLITUDE, 3, seed=2, settings=settings)
    radii, mobile = np.ascontiguousarray(bed.radii), ~bed.fixed
    s = settings
    args = (4.0, 4.0, AMPLITUDE, s.mc_sweeps, s.mc_step, s.mc_bias, s.fall_step, s.roll_step,
            s.contact_eps, False, False, s.max_settle_sweeps)
    pos = np.ascontiguousarray(bed.centres).copy()
    begin = time.perf_counter()
    reference.shake_cycle(pos, radii, mobile, *args, 0, np.array([5], dtype=np.uint64),
                          np.zeros(kernels.N_STATS))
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
    args = parser.parse_args()
    sizes = SIZES[:2] if args.quick else SIZES
    print(header("shaking: one hybrid MC cycle (dilation A = 0.03, 20 MC sweeps, collective "
                 "drop-and-roll), one core"))
    timed_cycles(200, 1, 1)  # compile / load the numba cache
    rows = [timed_cycles(n, warm=10, timed=20 if n <= 15000 else 5) for n in sizes]
    print(f"{'N':>7} {'box':>6} {'ms/cycle':>9} {'cycles/s':>9} {'us/grain':>9} "
          f"{'visits/grain':>13} {'sweeps':>7}")
    for row in rows:
        print(f"{row['n']:>7} {row['box']:>6.1f} {row['ms']:>9.2f} {1e3 / row['ms']:>9.1f} "
              f"{1e3 * row['ms'] / row['n']:>9.2f} {row['visits_per_grain']:>13.1f} "
              f"{row['sweeps']:>7.1f}")
    n = np.array([row["n"] for row in rows], dtype=float)
    ms = np.array([row["ms"] for row in rows])
    exponent = np.polyfit(np.log(n), np.log(ms), 1)[0]
    print(f"scaling: time per cycle ~ N^{exponent:.2f} (least squares in log-log, "
          f"N = {int(n[0])} ... {int(n[-1])})")
    python_s, kernel_s = reference_against_kernel()
    print(f"NumPy reference vs numba kernel, same cycle, N = 40 (+ base), box 4 x 4: "
          f"{python_s * 1e3:.0f} ms vs {kernel_s * 1e3:.3f} ms ({python_s / kernel_s:.0f}x)")
    paper = next(row for row in rows if row["n"] == PAPER_N)
    dense = timed_cycles(PAPER_N, warm=10, timed=10, amplitude=0.02, mc=COMPACTION)
    print(f"N = 1630, calibration's compaction branch (A = 0.02, {COMPACTION}): "
          f"{dense['ms']:.1f} ms/cycle, {1e3 / dense['ms']:.1f} cycles/s")
    # phi = 0.58 and 0.59 come from the default MC phase, 0.60 and 0.62 from the compaction
    # branch (bridges/data/shaking_calibration.csv).
    per_cycle_ms = 2 * paper["ms"] + 2 * dense["ms"]
    for label, cycles in (("100 runs x 1e5 cycles", 100 * 10**5),
                          ("100 runs x 2000 cycles", 100 * 2000)):
        hours = cycles * per_cycle_ms / 3.6e6
        print(f"paper-scale ensemble at N = 1630, 4 amplitudes (2 default, 2 compaction), "
              f"{label} each: {hours:.0f} core-hours ({hours / 24:.1f} core-days)")


if __name__ == "__main__":
    main()
