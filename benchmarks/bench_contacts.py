"""Contacts: bridges.contacts (k-d tree + exact gap test) against the naive O(N^2) pairwise test.

Each size runs in a fresh process so that its peak memory is its own. The naive reference is
chunked numpy over all pairs (the obvious loop, vectorised); it runs where it finishes in a
sensible time, and its time is extrapolated as N^2 beyond that, marked as such.

    python benchmarks/bench_contacts.py            # all sizes
    python benchmarks/bench_contacts.py --one N    # one size, machine-readable (internal)
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys

import numpy as np

import bridges as br

if __package__ in (None, ""):
    from common import best_time, header
else:
    from .common import best_time, header

SIZES = (10**3, 10**4, 10**5, 10**6)
NAIVE_MAX = 10**4
TOL = 0.01


def lattice_packing(n: int, seed: int = 0) -> br.Packing:
    """About n grains: jittered, slightly polydisperse simple cubic, periodic laterally."""
    side = round(n ** (1 / 3))
    rng = np.random.default_rng(seed)
    axis = np.arange(side, dtype=float) + 0.5
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    centres = grid + rng.normal(0.0, 0.01, grid.shape)
    radii = 0.5 * (1.0 - 0.02 * rng.random(len(grid)))
    return br.Packing(centres, radii, box=(float(side), float(side)), floor=0.0)


def naive_contacts(packing: br.Packing, tol: float, chunk: int = 512) -> np.ndarray:
    """Every pair tested: minimum image, exact gap, rows of ``chunk`` grains at a time."""
    centres, radii, box = packing.centres, packing.radii, packing.box
    found = []
    for start in range(0, len(radii), chunk):
        rows = slice(start, start + chunk)
        delta = centres[rows, None, :] - centres[None, :, :]
        for axis, length in enumerate(box or ()):
            delta[..., axis] -= length * np.round(delta[..., axis] / length)
        distance = np.sqrt(np.einsum("ijk,ijk->ij", delta, delta))
        sum_radii = radii[rows, None] + radii[None, :]
        i, j = np.nonzero(distance - sum_radii < tol * sum_radii)
        i += start
        keep = i < j
        found.append(np.column_stack([i[keep], j[keep]]))
    pairs = np.concatenate(found)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure_one(n: int) -> dict:
    packing = lattice_packing(n)
    br.contacts(lattice_packing(1000), tol=TOL)  # warm-up: imports, first-call costs
    rss_before = peak_rss_mib()
    repeats = 5 if n <= 10**5 else 2
    seconds = best_time(lambda: br.contacts(packing, tol=TOL), repeats)
    pairs = br.contacts(packing, tol=TOL)
    result = {
        "n": len(packing),
        "contacts": len(pairs),
        "kdtree_s": seconds,
        "peak_rss_mib": peak_rss_mib(),
        "extra_rss_mib": peak_rss_mib() - rss_before,
    }
    if n <= NAIVE_MAX:
        result["naive_s"] = best_time(lambda: naive_contacts(packing, TOL), 1 if n > 10**3 else 3)
        result["agree"] = bool(np.array_equal(naive_contacts(packing, TOL), pairs))
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure_one(args.one)))
        return
    print(header(f"contacts: bridges.contacts vs naive O(N^2), tol={TOL}"))
    print("packing: jittered simple cubic (sigma 0.01 d), radii 0.49-0.5 d, periodic in x, y")
    print(f"{'N':>9} {'contacts':>9} {'kdtree [s]':>11} {'naive [s]':>14} {'speed-up':>9} "
          f"{'agree':>6} {'peak RSS':>9} {'extra RSS':>10} {'B/grain':>8}")
    naive_rate = None
    for n in SIZES:
        output = subprocess.run([sys.executable, __file__, "--one", str(n)],
                                capture_output=True, text=True, check=True).stdout
        row = json.loads(output.strip().splitlines()[-1])
        if "naive_s" in row:
            naive_rate = row["naive_s"] / row["n"] ** 2
            naive = f"{row['naive_s']:.4f}"
            agree = "yes" if row["agree"] else "NO"
        else:
            naive = f"~{naive_rate * row['n'] ** 2:.0f} (est.)"
            agree = "-"
        per_grain = row["extra_rss_mib"] * 2**20 / row["n"]
        speedup = float(naive.strip("~ (est.)")) / row["kdtree_s"]
        print(f"{row['n']:>9} {row['contacts']:>9} {row['kdtree_s']:>11.4f} {naive:>14} "
              f"{speedup:>8.0f}x {agree:>6} {row['peak_rss_mib']:>7.0f}Mi "
              f"{row['extra_rss_mib']:>8.0f}Mi {per_grain:>8.0f}")
    print("naive: timed where N <= 1e4, else extrapolated as N^2 from the largest timed size.")
    print("extra RSS: growth of the process's peak resident memory during contacts().")


if __name__ == "__main__":
    main()
