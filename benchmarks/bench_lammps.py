"""LAMMPS dumps: bridges.read_lammps_dump against a naive per-line parse and pandas.read_csv.

A one-frame ``dump custom`` (``id type x y z vx vy vz radius``, ids shuffled, as LAMMPS
writes ``%g`` floats) of a jittered simple-cubic packing is generated into a temporary
directory for each size, plain and gzipped. Each reader runs in a fresh process, so that its
peak memory is its own:

- ``read_lammps_dump``: the whole public path, ``bridges.read_lammps_dump(path)``, i.e.
  parsing and the Packing's validation (its deep-overlap check is a k-d tree query);
- ``parse only``: the dump reader without the Packing (``bridges._lammps.read``);
- ``naive lines``: the obvious Python loop, one ``split`` and five ``float`` per atom;
- ``pandas``: ``pandas.read_csv`` (C engine) on the atom rows, when pandas is installed.

    python benchmarks/bench_lammps.py                   # 1e4, 1e5, 1e6 atoms
    python benchmarks/bench_lammps.py --sizes 1000000   # one size
    python benchmarks/bench_lammps.py --one METHOD PATH # one reading (internal)
    python benchmarks/bench_lammps.py --write N PATH    # write one dump (internal)
"""

from __future__ import annotations

import argparse
import gzip
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    from common import best_time, header
else:
    from .common import best_time, header

SIZES = (10**4, 10**5, 10**6)
COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius")
METHODS = ("naive lines", "read_lammps_dump", "parse only", "pandas")
REPEATS = 3


def write_dump(path: Path, n: int, seed: int = 0) -> None:
    """About ``n`` grains on a jittered simple cubic lattice, periodic in x and y over a
    floor at z = 0, as one frame in LAMMPS' own number format."""
    side = round(n ** (1 / 3))
    rng = np.random.default_rng(seed)
    axis = np.arange(side, dtype=float) + 0.5
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    count = len(grid)
    centres = grid + rng.normal(0.0, 0.01, grid.shape)
    radii = 0.5 * (1.0 - 0.02 * rng.random(count))
    velocities = rng.normal(0.0, 1e-4, (count, 3))
    order = rng.permutation(count)
    table = np.column_stack([order + 1, np.ones(count), centres[order], velocities[order],
                             radii[order]])
    text = (f"ITEM: TIMESTEP\n100000\nITEM: NUMBER OF ATOMS\n{count}\n"
            f"ITEM: BOX BOUNDS pp pp fm\n0 {side}\n0 {side}\n0 {side + 1}\n"
            f"ITEM: ATOMS {' '.join(COLUMNS)}\n")
    opener = gzip.open if path.name.endswith(".gz") else open
    with opener(path, "wt") as handle:
        handle.write(text)
        np.savetxt(handle, table, fmt="%d %d %g %g %g %g %g %g %g")


def _text(path: Path):
    return gzip.open(path, "rt") if path.name.endswith(".gz") else open(path)


def _header(handle) -> tuple[int, list[str]]:
    lines = [handle.readline() for _ in range(9)]
    return int(lines[3]), lines[8].split()[2:]


def naive_read(path: Path) -> np.ndarray:
    """The obvious per-line parse: (N, 4) centres and radii in id order."""
    with _text(path) as handle:
        n, names = _header(handle)
        wanted = [names.index(name) for name in ("id", "x", "y", "z", "radius")]
        rows = []
        for _ in range(n):
            values = handle.readline().split()
            rows.append([float(values[k]) for k in wanted])
    rows.sort()
    return np.array(rows)[:, 1:]


def pandas_read(path: Path) -> np.ndarray:
    import pandas as pd

    with _text(path) as handle:
        n, names = _header(handle)
        frame = pd.read_csv(handle, sep=" ", header=None, names=names, nrows=n,
                            usecols=["id", "x", "y", "z", "radius"], engine="c")
    return frame.sort_values("id")[["x", "y", "z", "radius"]].to_numpy()


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure_one(method: str, path: Path) -> dict:
    import bridges as br
    from bridges import _lammps

    readers = {
        "read_lammps_dump": lambda: br.read_lammps_dump(path),
        "parse only": lambda: _lammps.read(path),
        "naive lines": lambda: naive_read(path),
        "pandas": lambda: pandas_read(path),
    }
    # imports before the clock starts: the readings, not the first imports, are timed
    if method == "pandas":
        import pandas  # noqa: F401
    import bridges._packing  # scipy.spatial, for the Packing's validation
    before = peak_rss_mib()
    start = time.perf_counter()
    result = readers[method]()
    seconds = time.perf_counter() - start
    extra = peak_rss_mib() - before
    # the least disturbed of a few readings (the machine may be shared)
    seconds = min(seconds, best_time(readers[method], REPEATS - 1))
    if method == "read_lammps_dump":
        n = len(result)
    elif method == "parse only":
        n = len(result[0].fields["radii"])
    else:
        n = len(result)
    return {"seconds": seconds, "n": n, "peak_rss_mib": peak_rss_mib(), "extra_rss_mib": extra}


def _has_pandas() -> bool:
    try:
        import pandas  # noqa: F401
    except ImportError:
        return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--one", nargs=2, metavar=("METHOD", "PATH"), help=argparse.SUPPRESS)
    parser.add_argument("--write", nargs=2, metavar=("N", "PATH"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.write:
        write_dump(Path(args.write[1]), int(args.write[0]))
        return
    if args.one:
        print(json.dumps(measure_one(args.one[0], Path(args.one[1]))))
        return
    methods = [m for m in METHODS if m != "pandas" or _has_pandas()]
    print(header("LAMMPS dumps: bridges.read_lammps_dump vs a naive per-line parse and "
                 "pandas.read_csv"))
    print(f"dump: one frame, ITEM: ATOMS {' '.join(COLUMNS)}, %g floats, shuffled ids; "
          f"each reader in a fresh process, best of {REPEATS} readings"
          + ("" if _has_pandas() else
                                                 "; pandas not installed"))
    print(f"{'atoms':>8} {'file':>10} {'reader':>21} {'time [s]':>9} {'vs naive':>9} "
          f"{'peak RSS':>9} {'extra RSS':>10} {'B/atom':>7}")
    with tempfile.TemporaryDirectory() as folder:
        for n in args.sizes:
            for name in ("pour.dump", "pour.dump.gz"):
                path = Path(folder) / name
                # in a child process too: a child inherits its parent's peak RSS, which
                # writing the dump here would raise to hundreds of MiB
                subprocess.run([sys.executable, __file__, "--write", str(n), str(path)],
                               check=True)
                size = path.stat().st_size / 2**20
                naive = None
                for method in methods:
                    output = subprocess.run([sys.executable, __file__, "--one", method,
                                             str(path)], capture_output=True, text=True,
                                            check=True).stdout
                    row = json.loads(output.strip().splitlines()[-1])
                    naive = row["seconds"] if method == "naive lines" else naive
                    ratio = f"{naive / row['seconds']:.1f}x"
                    per_atom = row["extra_rss_mib"] * 2**20 / row["n"]
                    label = method + (" .gz" if name.endswith(".gz") else "")
                    print(f"{row['n']:>8} {size:>7.1f}MiB {label:>21} {row['seconds']:>9.3f} "
                          f"{ratio:>9} {row['peak_rss_mib']:>7.0f}Mi "
                          f"{row['extra_rss_mib']:>8.0f}Mi {per_atom:>7.0f}")
                path.unlink()
    print("vs naive: the naive per-line parse's time over this reader's, on the same file.")
    print("extra RSS: growth of the process's peak resident memory during the first reading "
          "(the file is never held whole).")


if __name__ == "__main__":
    main()
