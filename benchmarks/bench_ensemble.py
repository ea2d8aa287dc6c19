"""Ensembles: tasks per second on 1 and 2 local workers and a dask LocalCluster of 2, memory
per worker, a quick ensemble at N = 1630, and the projected paper-scale time.

Throughput is measured on an ensemble of small segments (N = 400, 5 cycles each: 12 tasks),
after a warm-up ensemble on the same executor, so that worker start-up and numba loading are
left out (they are in the quick ensemble's time). The quick ensemble is the paper's four φ,
2 runs each, 2 configurations 3 cycles apart at N = 1630, analysed at tol = 1e-3, on a
process pool of 2, with a fresh cache: the measured time includes start-up.

The projection of the paper's ensemble (4 φ × 100 runs, 2000 cycles of equilibration, then
2 configurations 500 cycles apart: 200 configurations per φ, 10^6 cycles in all) multiplies
the cycle time measured at each φ at N = 1630 (from a fresh deposit, so the early cycles)
by the cycles run, adds the starts and the analyses, and divides by the workers (at full
efficiency, and at the efficiency measured with 2 local workers, which a busy machine
lowers); a run's segments are sequential, so the time can be no shorter than one run.

    python benchmarks/bench_ensemble.py
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import resource
import tempfile
import time

import bridges as br

if __package__ in (None, ""):
    from common import header
else:
    from .common import header

PAPER_PHI = (0.58, 0.59, 0.60, 0.62)
PAPER_RUNS, PAPER_CONFIGS, PAPER_EVERY, PAPER_EQUILIBRATE, PAPER_N = 100, 2, 500, 2000, 1630
THROUGHPUT = {"amplitude": 0.05, "runs": 6, "configs": 1, "every": 5, "equilibrate": 10,
              "n": 400, "settings": br.ShakeSettings(box=(5.0, 5.0))}
THROUGHPUT_TASKS = 6 * 2


def peak_rss_mib(_task: int | None = None) -> tuple[int, float]:
    """(pid, peak resident memory of this process in MiB); the argument is for pool.map."""
    return os.getpid(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def throughput(executor: cf.Executor) -> float:
    """Segments per second on ``executor``, after a warm-up ensemble with another seed."""
    br.ensemble.run(**THROUGHPUT, seed=1, executor=executor, cache=None)
    start = time.perf_counter()
    runs = br.ensemble.run(**THROUGHPUT, seed=2, executor=executor, cache=None)
    seconds = time.perf_counter() - start
    assert runs.computed == THROUGHPUT_TASKS
    return THROUGHPUT_TASKS / seconds


def pool_memory(pool: cf.Executor, workers: int) -> float:
    peaks: dict[int, float] = {}
    # several calls per worker, so that every worker answers at least once
    for pid, mib in pool.map(peak_rss_mib, range(8 * workers)):
        peaks[pid] = max(peaks.get(pid, 0.0), mib)
    return max(peaks.values())


def cycle_times() -> dict[float, tuple[float, float, float]]:
    """Per paper φ at N = 1630: (start s, s per cycle, analysis s)."""
    times = {}
    for phi in PAPER_PHI:
        amplitude, settings = br.settings_for_phi(phi)
        begin = time.perf_counter()
        packing = br.simulate(n=PAPER_N, amplitude=amplitude, cycles=1, seed=1,
                              settings=settings)
        start = time.perf_counter() - begin
        begin = time.perf_counter()
        packing = br.shake(packing, amplitude, 4, 1, settings=settings, start_cycle=1)
        per_cycle = (time.perf_counter() - begin) / 4
        begin = time.perf_counter()
        br.find_bridges(packing, tol=1e-3)
        times[phi] = (start, per_cycle, time.perf_counter() - begin)
    return times


def hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def main() -> None:
    print(header("ensemble: tasks per second, memory per worker, quick and paper-scale "
                 "ensembles"))
    rates, memory = {}, {}
    rates["serial (in this process)"] = throughput(br.ensemble.SerialExecutor())
    for workers in (1, 2):
        with cf.ProcessPoolExecutor(workers) as pool:
            rates[f"process pool, {workers} worker{'s' * (workers > 1)}"] = throughput(pool)
            memory[f"process pool, {workers}"] = pool_memory(pool, workers)
    try:
        import distributed
    except ImportError:
        distributed = None
    if distributed is not None:
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster, \
                distributed.Client(cluster) as client:
            rates["dask LocalCluster, 2 workers"] = throughput(client.get_executor())
            memory["dask LocalCluster, 2"] = max(v[1] for v in
                                                 client.run(peak_rss_mib).values())
    print(f"throughput: segments of 5 cycles at N = 400 (box 5 x 5), {THROUGHPUT_TASKS} per "
          f"ensemble, after a warm-up ensemble")
    for name, rate in rates.items():
        print(f"  {name:<30} {rate:6.2f} tasks/s")
    print("peak memory per worker (RSS, after the throughput ensembles): " + ", ".join(
        f"{name} {mib:.0f} MiB" for name, mib in memory.items()))

    with tempfile.TemporaryDirectory() as cache, br.ensemble.executor(workers=2) as pool:
        begin = time.perf_counter()
        runs = br.ensemble.run(phi=list(PAPER_PHI), runs=2, configs=2, every=3, n=PAPER_N,
                               executor=pool, cache=cache)
        tables = br.ensemble.analyse(runs, tol=1e-3, executor=pool, cache=cache)
        quick = time.perf_counter() - begin
    print(f"quick ensemble: 4 phi x 2 runs x 2 configurations 3 cycles apart, N = {PAPER_N}, "
          f"2 workers, fresh cache: {runs.computed} segments and {tables.computed} tables "
          f"in {quick:.1f} s (start-up included)")

    times = cycle_times()
    print(f"per phi at N = {PAPER_N} (start = deposit + 1 cycle; cycles 2-5; analysis at "
          f"tol 1e-3): " + "; ".join(f"phi {phi}: start {s:.2f} s, {1e3 * c:.0f} ms/cycle, "
                                     f"analysis {1e3 * a:.0f} ms"
                                     for phi, (s, c, a) in times.items()))
    cycles = PAPER_EQUILIBRATE + (PAPER_CONFIGS - 1) * PAPER_EVERY
    one_run = {phi: s + cycles * c + PAPER_CONFIGS * a for phi, (s, c, a) in times.items()}
    total = PAPER_RUNS * sum(one_run.values())
    efficiency = rates["process pool, 2 workers"] / (2 * rates["process pool, 1 worker"])
    longest = max(one_run.values())
    print(f"paper-scale ensemble: 4 phi x {PAPER_RUNS} runs, {PAPER_EQUILIBRATE} cycles of "
          f"equilibration then {PAPER_CONFIGS} configurations {PAPER_EVERY} cycles apart "
          f"({len(PAPER_PHI) * PAPER_RUNS * cycles:.0f} cycles): {hours(total)} of one core; "
          f"measured efficiency of 2 local workers {efficiency:.2f}")
    # the efficiency measured here depends on what else the machine runs; both are shown
    for cores in (os.cpu_count() or 1, 64):
        ideal = max(total / cores, longest)
        measured = max(total / (cores * min(efficiency, 1.0)), longest)
        print(f"  projected on {cores:>2} cores: {hours(ideal)} at full efficiency, "
              f"{hours(measured)} at the measured one (a run alone takes {hours(longest)})")


if __name__ == "__main__":
    main()
