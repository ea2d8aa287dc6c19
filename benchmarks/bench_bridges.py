"""Bridge identification: the chain contacts -> supports -> bridges -> descriptors.

``bridges.find_bridges`` (cKDTree contacts, numba cone-test and descriptor kernels, scipy
connected components) beside the straightforward plain-Python implementation of the same
rules (``bridges._reference.bridges``: itertools triplets, numpy.linalg.solve, a BFS per
bridge), on jittered fcc packings (``bridges.datasets.jittered_fcc``, jitter 0.06 d, contact
tolerance 0.02) of about 1630 grains (the paper's simulation) and 18 000 (its experiment).
Times are the best of several runs after JIT warm-up; the reference runs once.

    python benchmarks/bench_bridges.py
"""

from __future__ import annotations

import time
from unittest import mock

import bridges as br
from bridges import _bridge_kernels
from bridges._clusters import bridges_from_supports
from bridges._reference import bridges as reference

if __package__ in (None, ""):
    from common import best_time, header
else:
    from .common import best_time, header

TOL = 0.02
CASES = (("paper simulation", (9, 9, 5)), ("paper experiment", (21, 21, 10)))


def plain_python_chain(packing):
    """``find_bridges`` with the reference's functions in the kernels' place."""
    with mock.patch.object(_bridge_kernels, "stabilising_triplets",
                           reference.stabilising_triplets), \
            mock.patch.object(_bridge_kernels, "bridge_descriptors",
                              reference.bridge_descriptors):
        return br.find_bridges(packing, tol=TOL)


def main():
    print(header("bridge identification: find_bridges vs plain Python, same rules"))
    print(f"{'case':<18} {'N':>6} {'bridges':>8} {'contacts':>9} {'supports':>9} "
          f"{'bridges+desc':>12} {'total':>9} {'plain Python':>13} {'speed-up':>9} {'same':>5}")
    warm = br.datasets.jittered_fcc((3, 3, 3), 0.06, 0)
    br.find_bridges(warm, tol=TOL)
    for name, cells in CASES:
        packing = br.datasets.jittered_fcc(cells, 0.06, 1)
        repeats = 20 if len(packing) < 5000 else 5
        pairs = br.contacts(packing, tol=TOL)
        details = br.support_details(packing, pairs, tol=TOL)
        t_contacts = best_time(lambda p=packing: br.contacts(p, tol=TOL), repeats)
        t_supports = best_time(lambda p=packing, c=pairs: br.support_details(p, c, tol=TOL),
                               repeats)
        t_bridges = best_time(lambda p=packing, d=details: bridges_from_supports(p, d), repeats)
        t_total = best_time(lambda p=packing: br.find_bridges(p, tol=TOL), repeats)
        fast = br.find_bridges(packing, tol=TOL)
        start = time.perf_counter()
        slow = plain_python_chain(packing)
        t_plain = time.perf_counter() - start
        same = (fast.table()["members"].tolist() == slow.table()["members"].tolist()
                and fast.table()["base"].tolist() == slow.table()["base"].tolist())
        print(f"{name:<18} {len(packing):>6} {len(fast):>8} {t_contacts * 1e3:>7.2f}ms "
              f"{t_supports * 1e3:>7.2f}ms {t_bridges * 1e3:>10.2f}ms {t_total * 1e3:>7.2f}ms "
              f"{t_plain:>12.2f}s {t_plain / t_total:>8.0f}x {'yes' if same else 'NO':>5}")


if __name__ == "__main__":
    main()
