"""Poured packings from a real DEM engine, the witness of the α(Z) study: LAMMPS runs of
``scripts/lammps/pour.in`` committed under ``paper/data/dem/``.

    python scripts/dem_pours.py [--mu 0.1 0.3 0.5] [--seeds 1 2 3] [--taps 4] [--lmp lmp]

For each friction μ and seed, one pour of 1630 unit spheres onto a flat frictional floor in a
10 × 10 periodic box, relaxed until the kinetic energy per grain is below 1e-7 m g d (the
deck's defaults; every setting is in the deck). The pour at the first seed of ``--tap-mu``
(default 0.5) goes on with ``--taps`` taps of the floor, each tapped state written too.
LAMMPS runs serially, one pour at a time, in a temporary directory; each final frame is
gzipped into ``paper/data/dem/`` (atomically, so that a kill leaves no partial dump). A pour
whose dumps all exist is skipped: a rerun resumes with what is missing and then only rewrites
the manifest ``pours.csv`` (one row per state: the LAMMPS run's steps, final kinetic energy,
wall-clock, and the bulk φ read back with the package's reader) and ``README.md``.

A state that did not come to rest within the deck's ``max_steps`` is an error: nothing of its
pour is written, the other pours go on, and the script ends with status 1 naming it. At rest
means a translational kinetic energy per grain below the deck's ``ke_max`` (rotation is
reported, not tested: see the deck).
"""

from __future__ import annotations

import argparse
import csv
import gzip
import io
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import bridges as br
from bridges import paths, recipe
from bridges._io import atomic_write

DECK = paths.ROOT / "scripts" / "lammps" / "pour.in"
OUT = paths.ROOT / "paper" / "data" / "dem"
MUS = (0.1, 0.3, 0.5)
SEEDS = (1, 2, 3)
TAP_MU = 0.5
TAPS = 4
COLUMNS = ("file", "state", "mu", "seed", "tap", "grains", "steps", "ke_per_grain",
           "spin_per_grain", "settled", "job_wall_s", "phi")
_STATE_LINE = re.compile(r"^bridges-dem: (\S+) step (\d+) ke_per_grain (\S+) "
                         r"spin_per_grain (\S+) settled (\d)$", re.MULTILINE)
_VARIABLE = re.compile(r"^variable\s+(\w+)\s+index\s+(\S+)", re.MULTILINE)


def stem(mu: float, seed: int) -> str:
    return f"mu{mu:g}_seed{seed}"


def outputs(mu: float, seed: int, taps: int) -> dict[str, Path]:
    """State name (``pour``, ``tap1`` ...) -> the committed dump it goes to."""
    found = {"pour": OUT / f"pour_{stem(mu, seed)}.dump.gz"}
    for k in range(1, taps + 1):
        found[f"tap{k}"] = OUT / f"tap_{stem(mu, seed)}_{k}.dump.gz"
    return found


def lammps_version(log: str) -> str:
    first = log.splitlines()[0] if log else ""
    return first.strip() or "unknown"


def run_job(lmp: str, mu: float, seed: int, taps: int) -> tuple[list[dict], str]:
    """One LAMMPS run (a pour and its taps): its dumps gzipped into OUT, and its rows."""
    targets = outputs(mu, seed, taps)
    with tempfile.TemporaryDirectory(prefix="bridges-dem-") as work:
        work = Path(work)
        command = [lmp, "-in", str(DECK), "-log", "log.lammps", "-screen", "none",
                   "-var", "mu", f"{mu:g}", "-var", "seed", str(seed),
                   "-var", "dump", "pour.dump", "-var", "taps", str(taps),
                   "-var", "tapstem", "tap"]
        start = time.perf_counter()
        done = subprocess.run(command, cwd=work, capture_output=True, text=True)
        wall = time.perf_counter() - start
        log = (work / "log.lammps").read_text() if (work / "log.lammps").exists() else ""
        if done.returncode != 0:
            errors = [line for line in log.splitlines() if line.startswith("ERROR")]
            raise RuntimeError(f"lmp failed for mu {mu:g} seed {seed} (status "
                               f"{done.returncode}): {errors or done.stderr[-500:]}")
        states = {m[1]: m for m in _STATE_LINE.finditer(log)}
        if set(states) != set(targets):
            raise RuntimeError(f"mu {mu:g} seed {seed}: the log names states "
                               f"{sorted(states)}, expected {sorted(targets)}")
        unsettled = [name for name, m in states.items() if m[5] != "1"]
        if unsettled:
            raise RuntimeError(f"mu {mu:g} seed {seed}: {unsettled} not at rest within the "
                               f"deck's max_steps (kinetic energy per grain "
                               f"{[states[n][3] for n in unsettled]})")
        rows = []
        for name, target in targets.items():
            dump = work / ("pour.dump" if name == "pour" else f"{name}.dump")
            with atomic_write(target) as handle:
                handle.write(gzip.compress(dump.read_bytes(), mtime=0))
            rows.append({"file": target.name, "state": "pour" if name == "pour" else "tap",
                         "mu": mu, "seed": seed, "tap": 0 if name == "pour" else int(name[3:]),
                         "steps": int(states[name][2]),
                         "ke_per_grain": float(states[name][3]),
                         "spin_per_grain": float(states[name][4]), "settled": 1,
                         "job_wall_s": round(wall, 1)})
        return rows, lammps_version(log)


def measured(row: dict) -> dict:
    """The row with the grains and bulk φ of its dump, read back by the package's reader."""
    packing = br.read_lammps_dump(OUT / row["file"])
    return {**row, "grains": len(packing), "phi": recipe.bulk_packing_fraction(packing)}


def read_manifest() -> tuple[dict[str, dict], str]:
    path = OUT / "pours.csv"
    if not path.exists():
        return {}, ""
    text = path.read_text()
    version = ""
    for line in text.splitlines():
        if line.startswith("# LAMMPS"):
            version = line[2:].strip()
    reader = csv.DictReader(line for line in text.splitlines() if not line.startswith("#"))
    return {row["file"]: row for row in reader}, version


def write_manifest(rows: list[dict], version: str) -> None:
    buffer = io.StringIO()
    buffer.write(f"# {version}\n# made by scripts/dem_pours.py with scripts/lammps/pour.in\n")
    writer = csv.DictWriter(buffer, COLUMNS, lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    writer.writerows(sorted(rows, key=lambda r: (float(r["mu"]), int(r["seed"]),
                                                 int(r["tap"]))))
    with atomic_write(OUT / "pours.csv", "w") as handle:
        handle.write(buffer.getvalue())


def write_readme(rows: list[dict], version: str) -> None:
    deck = DECK.read_text()
    settings = "\n".join(f"| `{name}` | {value} |" for name, value in _VARIABLE.findall(deck))
    table = ["| file | μ | seed | state | steps | translational KE per grain (m g d) | "
             "rotational KE per grain (m g d) | wall-clock of the LAMMPS run (s) | φ (bulk) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (float(r["mu"]), int(r["seed"]), int(r["tap"]))):
        state = "pour" if int(r["tap"]) == 0 else f"tap {r['tap']}"
        table.append(f"| `{r['file']}` | {float(r['mu']):g} | {r['seed']} | {state} | "
                     f"{r['steps']} | {float(r['ke_per_grain']):.2e} | "
                     f"{float(r['spin_per_grain']):.2e} | {r['job_wall_s']} | "
                     f"{recipe.format_value(float(r['phi']))} |")
    text = f"""# DEM packings: LAMMPS pours

Generated by `python scripts/dem_pours.py` (do not edit): poured packings from a real DEM
engine, the witness beside the Monte Carlo shaking. Nothing that rebuilds the figures runs
LAMMPS: the notebooks read these dumps with the package's reader,
`bridges.read_lammps_dump` (last frame, box periodic in x and y, floor at the box's lower z,
the wall at z = 0).

- Engine: {version} (Debian's `lammps` package), serial, one pour at a time.
- Deck: `scripts/lammps/pour.in` (its header says every step of the protocol). 1630 unit
  spheres (d = 1, density 1) placed at random in a 10 × 10 × 58 periodic column, their
  overlaps pushed apart by a soft repulsion, then poured under g = 1 onto a flat frictional
  floor (`fix wall/gran` at z = 0) and relaxed until the translational kinetic energy per
  grain is below 1e-7 m g d (`fix halt`, checked every 1000 steps). Rotation is left out of
  the test: the Hookean law has no torsional resistance, so a grain may keep spinning in
  place (a first try with rotation in the test held at 6.4e-6 m g d per grain, nearly all
  of it spin, for over 10^6 steps while the translational energy per grain was 1e-8); its
  energy per grain is in the table.
- Contact law: `pair_style gran/hooke/history` with the chute benchmark's constants, kn 2e5,
  kt 2/7 kn, γn 50, γt γn/2 (tangential damping on), time step 1e-4; the floor the same; the
  friction μ per pour.
- Seeds: {", ".join(sorted({str(r["seed"]) for r in rows}, key=int))} per μ, the seed of
  `create_atoms random` (a serial run is deterministic given it).
- Taps (μ {TAP_MU:g}, the first seed): the floor rises and comes back in one smooth cycle
  z = a (1 − cos 2πt/T), T = 7.4 √(d/g) and peak acceleration 2.82 g (the paper's tap of one
  30 Hz cycle at 2.82 g for 200 µm beads), then the relaxation again; each tapped state is
  a file. Tapped states of one pour follow each other, so they are not independent.
- φ: the bulk slab {recipe.PHI_MARGIN:g} d from the floor and from the free surface
  (`bridges.recipe.bulk_packing_fraction`).
- Steps: the time steps of the LAMMPS run up to that state (a tapped state counts the pour
  and the taps before it); wall-clock: of the whole LAMMPS run that made the file (a pour
  with its taps counts once), on a 2-core machine shared with other long jobs (load 6 to
  11), so several times slower than on a quiet one.
- Each dump is the final frame only (`write_dump`, columns `id type x y z radius vx vy vz`,
  10 significant digits), gzipped.

| deck variable | default |
|---|---|
{settings}

{chr(10).join(table)}

`pours.csv` holds the same rows.
"""
    with atomic_write(OUT / "README.md", "w") as handle:
        handle.write(text)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mu", type=float, nargs="+", default=list(MUS))
    parser.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    parser.add_argument("--taps", type=int, default=TAPS, help="taps of the tapped pour")
    parser.add_argument("--tap-mu", type=float, default=TAP_MU)
    parser.add_argument("--lmp", default="lmp", help="the LAMMPS executable")
    args = parser.parse_args(argv)
    if args.taps < 0 or any(m < 0 for m in args.mu) or any(s < 1 for s in args.seeds):
        parser.error("taps >= 0, mu >= 0 and seeds >= 1 (LAMMPS' random seeds are positive)")
    OUT.mkdir(parents=True, exist_ok=True)
    rows, version = read_manifest()
    jobs = [(mu, seed, args.taps if mu == args.tap_mu and seed == args.seeds[0] else 0)
            for mu in args.mu for seed in args.seeds]
    todo = [job for job in jobs if not all(p.exists() and p.name in rows
                                           for p in outputs(*job).values())]
    if todo and shutil.which(args.lmp) is None:
        print(f"LAMMPS ({args.lmp}) is not installed; {len(todo)} pours to make",
              file=sys.stderr)
        return 2
    failed = []
    for k, (mu, seed, taps) in enumerate(todo, 1):
        print(f"[{k}/{len(todo)}] mu {mu:g} seed {seed}" + (f", {taps} taps" if taps else ""),
              flush=True)
        try:
            made, version = run_job(args.lmp, mu, seed, taps)
        except RuntimeError as error:  # reported; the other pours go on
            print(f"    failed: {error}", flush=True)
            failed.append(str(error))
            continue
        for row in made:
            rows[row["file"]] = measured(row)
            print(f"    {row['file']}: {row['steps']} steps, {row['job_wall_s']} s, "
                  f"phi {rows[row['file']]['phi']:.4f}", flush=True)
        write_manifest(list(rows.values()), version)
    if rows:
        write_manifest(list(rows.values()), version)
        write_readme(list(rows.values()), version)
    for error in failed:
        print(f"failed: {error}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
