"""Start-up: ``import bridges`` (lazy) beside importing every public name (what
``import bridges`` did before), and the wall time of ``bridges --version`` and
``bridges info``. Each figure is the best of 5 fresh interpreters; numba kernels are
already cached (the first run's compilation is announced on stderr, not timed here).

    python benchmarks/bench_import.py
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    from common import header
else:
    from .common import header

ROOT = Path(__file__).resolve().parent.parent
FINNEY = ROOT / "bridges" / "data" / "finney176.csv"
HEAVY = ("skimage", "scipy.optimize", "scipy.ndimage", "numba")


def _seconds(code: str) -> tuple[float, str]:
    """Best in-process time of ``code`` over 5 interpreters, and the heavy modules loaded."""
    probe = (f"import sys, time\nstart = time.perf_counter()\n{code}\n"
             "elapsed = time.perf_counter() - start\n"
             f"print(elapsed, ','.join(m for m in {HEAVY!r} if m in sys.modules) or '-')")
    runs = [subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                           check=True).stdout.split() for _ in range(5)]
    return min(float(r[0]) for r in runs), runs[0][1]


def _wall(arguments: list[str]) -> float:
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "bridges.cli", *arguments], check=True,
                       capture_output=True)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    print(header("import time"))
    lazy, lazy_heavy = _seconds("import bridges")
    eager, eager_heavy = _seconds("import bridges\nfor name in bridges.__all__:\n"
                                  "    getattr(bridges, name)")
    print(f"{'':<34} {'seconds':>8}  heavy modules loaded")
    print(f"{'import bridges (lazy, now)':<34} {lazy:>8.3f}  {lazy_heavy}")
    print(f"{'every public name (as before)':<34} {eager:>8.3f}  {eager_heavy}")
    print(f"{'bridges --version (wall)':<34} {_wall(['--version']):>8.3f}")
    print(f"{'bridges info finney176.csv (wall)':<34} {_wall(['info', str(FINNEY)]):>8.3f}")


if __name__ == "__main__":
    main()
