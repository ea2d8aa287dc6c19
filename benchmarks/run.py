"""`make bench`: run every benchmark in turn; each prints its command and machine."""

import pathlib
import runpy
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

for script in sorted(HERE.glob("bench_*.py")):
    sys.argv = [str(script)]
    runpy.run_path(str(script), run_name="__main__")
    print()
