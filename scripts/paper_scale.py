"""Shake the paper-scale simulations into the committed archive, resuming what is missing.

    python scripts/paper_scale.py [--workers 2] [--runs 100] [--phi 0.58 0.59 0.60 0.62]
    python scripts/paper_scale.py --scans mono poly


Every finished batch of runs is written to ``paper/data/simulations/`` (one folder per φ,
see :mod:`bridges.archive`) at once, so that the runs can be committed as they come and a
later call, on this machine or a fresh clone, shakes only the runs the archive lacks. The
parameters are those of the paper scale (:data:`bridges.paper.experiment.SCALES`).

``--scans`` shakes the packings of the "experiment" systems instead (18 000 and 5 000 beads,
one run each, and the 2000-bead packing of each whose scan measures the contact tolerance;
about an hour on one core), into ``paper/data/scans/``: only the shaking, which
checkpoints every 500 cycles in the cache and so resumes where a killed call stopped;
rendering and segmenting them is left to the figures' first paper-scale build.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from dataclasses import replace

import bridges as br
from bridges import archive, paths
from bridges.paper import experiment


def _commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=paths.ROOT, check=True,
                              capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "bridges"],
                               cwd=paths.ROOT, check=True, capture_output=True,
                               text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head + (" with uncommitted changes under bridges/" if dirty else "")


def main(argv=None) -> int:
    scale = experiment.scale("paper")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", type=int, default=scale.runs)
    parser.add_argument("--phi", type=float, nargs="+", default=list(scale.phis))
    parser.add_argument("--batch", type=int, default=None,
                        help="runs per φ and turn (default: the number of workers)")
    parser.add_argument("--scans", nargs="+", choices=sorted(experiment.BEADS),
                        help="shake these bead systems' scanned packings instead")
    args = parser.parse_args(argv)
    directory = experiment.simulation_archive()
    settings = br.ShakeSettings(box=(scale.box, scale.box))
    provenance = {"made by": f"python scripts/paper_scale.py (bridges {br.__version__}, "
                             f"numpy {__import__('numpy').__version__})",
                  "code": f"commit {_commit()}"}
    if args.scans:
        for beads in args.scans:
            for independent in (False, True):
                runs, directory, _ = experiment.scanned_packings(
                    beads, scale, independent=independent, progress=True,
                    provenance=provenance)
                print(f"{beads}: {len(runs)} packing(s) in {directory.parent}")
        return 0
    with br.ensemble.executor(workers=args.workers) as pool:
        done = archive.grow(directory, phi=args.phi, runs=args.runs, configs=scale.configs,
                            every=scale.every, equilibrate=scale.equilibrate, n=scale.n,
                            settings=replace(settings), seed=scale.seed, executor=pool,
                            batch=args.batch or args.workers, provenance=provenance)
    print(f"{done} runs shaken; archive: {directory}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
