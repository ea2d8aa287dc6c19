"""Poured packings from a real DEM engine, the witness of the α(Z) study: LAMMPS runs of
``scripts/lammps/pour.in`` committed under ``paper/data/dem/``.

    python scripts/dem_pours.py [--mu 0.1 0.3 0.5] [--seeds 1 2 3] [--taps 4] [--lmp lmp]
    python scripts/dem_pours.py --stand-in [--lmp lmp]

For each friction μ and seed, one pour of 1630 unit spheres onto a flat frictional floor in a
10 × 10 periodic box, relaxed until the kinetic energy per grain is below 1e-7 m g d (the
deck's defaults; every setting is in the deck). The pour at the first seed of ``--tap-mu``
(default 0.5) goes on with ``--taps`` taps of the floor, each tapped state written too.

``--grains N`` pours N grains instead, in a box widened to keep the bed as high as the
deck's (:func:`box_width`). ``--stand-in`` makes the DEM stand-in for the paper's
monodisperse beads (:data:`bridges.paper.experiment.POURS` ``"mono-dem"``): one untapped
pour of as many grains as their scan, at the first seed, at the friction whose committed
pours of the deck's grain count come nearest their packing fraction (:func:`stand_in_mu`).
The deck pours equal spheres only, so the stand-in is monodisperse where the beads have a
spread of diameters.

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
import math
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import bridges as br
from bridges import paths, recipe
from bridges._io import atomic_write
from bridges.paper.experiment import POURS

DECK = paths.ROOT / "scripts" / "lammps" / "pour.in"
OUT = paths.ROOT / "paper" / "data" / "dem"
MUS = (0.1, 0.3, 0.5)
SEEDS = (1, 2, 3)
TAP_MU = 0.5
TAPS = 4
STAND_IN = POURS["mono-dem"]
COLUMNS = ("file", "state", "mu", "seed", "tap", "grains", "box", "steps", "ke_per_grain",
           "spin_per_grain", "settled", "job_wall_s", "phi")
_STATE_LINE = re.compile(r"^bridges-dem: (\S+) step (\d+) ke_per_grain (\S+) "
                         r"spin_per_grain (\S+) settled (\d)$", re.MULTILINE)
_VARIABLE = re.compile(r"^variable\s+(\w+)\s+index\s+(\S+)", re.MULTILINE)


def deck_defaults() -> dict[str, str]:
    """The deck's variables and their default values, as written in it."""
    return dict(_VARIABLE.findall(DECK.read_text()))


def default_grains() -> int:
    return int(deck_defaults()["natoms"])


def box_width(grains: int) -> float:
    """Lateral box (diameters) of a pour of ``grains``: the deck's box widened or narrowed so
    that the grains per unit floor area, hence the bed height and the solid fraction of the
    initial column (of the deck's height), stay the deck's."""
    defaults = deck_defaults()
    return float(defaults["L"]) * math.sqrt(grains / int(defaults["natoms"]))


def stem(mu: float, seed: int, grains: int) -> str:
    """``mu0.1_seed1``, with ``n<grains>_`` in front for a grain count not the deck's."""
    size = "" if grains == default_grains() else f"n{grains}_"
    return f"{size}mu{mu:g}_seed{seed}"


def outputs(mu: float, seed: int, taps: int, grains: int) -> dict[str, Path]:
    """State name (``pour``, ``tap1`` ...) -> the committed dump it goes to."""
    found = {"pour": OUT / f"pour_{stem(mu, seed, grains)}.dump.gz"}
    for k in range(1, taps + 1):
        found[f"tap{k}"] = OUT / f"tap_{stem(mu, seed, grains)}_{k}.dump.gz"
    return found


def stand_in_mu(rows: dict[str, dict], target_phi: float) -> float:
    """The friction of the stand-in pour: of the committed untapped pours of the deck's grain
    count, the μ whose mean bulk φ over its seeds is nearest ``target_phi``.

    Raises
    ------
    ValueError
        If the manifest holds no such pour (make them first: the script without options).
    """
    by_mu: dict[float, list[float]] = {}
    for row in rows.values():
        if row["state"] == "pour" and int(row["grains"]) == default_grains():
            by_mu.setdefault(float(row["mu"]), []).append(float(row["phi"]))
    if not by_mu:
        raise ValueError(f"no untapped pours of {default_grains()} grains in "
                         f"{OUT / 'pours.csv'} to choose the stand-in's friction from")
    return min(by_mu, key=lambda mu: abs(np.mean(by_mu[mu]) - target_phi))


def lammps_version(log: str) -> str:
    first = log.splitlines()[0] if log else ""
    return first.strip() or "unknown"


def run_job(lmp: str, mu: float, seed: int, taps: int, grains: int) -> tuple[list[dict], str]:
    """One LAMMPS run (a pour and its taps): its dumps gzipped into OUT, and its rows."""
    targets = outputs(mu, seed, taps, grains)
    with tempfile.TemporaryDirectory(prefix="bridges-dem-") as work:
        work = Path(work)
        command = [lmp, "-in", str(DECK), "-log", "log.lammps", "-screen", "none",
                   "-var", "mu", f"{mu:g}", "-var", "seed", str(seed),
                   "-var", "natoms", str(grains), "-var", "L", f"{box_width(grains):.10g}",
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
    """The row with the grains, lateral box and bulk φ of its dump, read back by the
    package's reader."""
    packing = br.read_lammps_dump(OUT / row["file"])
    return {**row, "grains": len(packing), "box": f"{packing.box[0]:.6g}",
            "phi": recipe.bulk_packing_fraction(packing)}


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


def row_order(row: dict) -> tuple:
    """Manifest order: by grains, then μ, seed and tap."""
    return int(row["grains"]), float(row["mu"]), int(row["seed"]), int(row["tap"])


def write_manifest(rows: list[dict], version: str) -> None:
    buffer = io.StringIO()
    buffer.write(f"# {version}\n# made by scripts/dem_pours.py with scripts/lammps/pour.in\n")
    writer = csv.DictWriter(buffer, COLUMNS, lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    writer.writerows(sorted(rows, key=row_order))
    with atomic_write(OUT / "pours.csv", "w") as handle:
        handle.write(buffer.getvalue())


def write_readme(rows: list[dict], version: str) -> None:
    defaults = deck_defaults()
    settings = "\n".join(f"| `{name}` | {value} |" for name, value in defaults.items())
    witnesses = [r for r in rows if int(r["grains"]) == default_grains()]
    box = " × ".join(f"{float(defaults[name]):g}" for name in ("L", "L", "height"))
    spread = f"{100 * STAND_IN.beads.diameter_sd:.1f} %"
    table = ["| file | grains | box (d) | μ | seed | state | steps | "
             "translational KE per grain (m g d) | rotational KE per grain (m g d) | "
             "wall-clock of the LAMMPS run (s) | φ (bulk) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=row_order):
        state = "pour" if int(r["tap"]) == 0 else f"tap {r['tap']}"
        table.append(f"| `{r['file']}` | {r['grains']} | {float(r['box']):.4g} | "
                     f"{float(r['mu']):g} | {r['seed']} | {state} | "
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
- Deck: `scripts/lammps/pour.in` (its header says every step of the protocol). By default
  {defaults["natoms"]} unit spheres (d = 1, density 1) placed at random in a {box} periodic
  column, their overlaps pushed apart by a soft repulsion, then poured under g = 1 onto a
  flat frictional floor (`fix wall/gran` at z = 0) and relaxed until the translational
  kinetic energy per grain is below 1e-7 m g d (`fix halt`, checked every 1000 steps). A pour
  of another grain count (`--grains`) has a box widened to keep as many grains per floor
  area, hence the same bed height and the same solid fraction of the initial column (its
  file names start `pour_n<grains>_`). Rotation is left out of
  the test: the Hookean law has no torsional resistance, so a grain may keep spinning in
  place (a first try with rotation in the test held at 6.4e-6 m g d per grain, nearly all
  of it spin, for over 10^6 steps while the translational energy per grain was 1e-8); its
  energy per grain is in the table.
- Contact law: `pair_style gran/hooke/history` with the chute benchmark's constants, kn 2e5,
  kt 2/7 kn, γn 50, γt γn/2 (tangential damping on), time step 1e-4; the floor the same; the
  friction μ per pour.
- Seeds: {", ".join(sorted({str(r["seed"]) for r in witnesses}, key=int))} per μ, the seed of
  `create_atoms random` (a serial run is deterministic given it).
- Stand-in (`--stand-in`): one untapped pour of {STAND_IN.beads.count} grains, as many as the
  scan of the paper's {STAND_IN.beads.name} beads (`bridges.paper.experiment.BEADS`), at the
  friction whose pours of {defaults["natoms"]} grains have the mean bulk φ nearest theirs
  ({STAND_IN.beads.phi:g}); their diameters spread by {spread} but the deck pours equal
  spheres, so it is monodisperse. `bridges.paper.experiment` renders, segments and analyses
  it beside the shaken beads (`{STAND_IN.system}`).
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
    parser.add_argument("--grains", type=int, default=default_grains(),
                        help="grains per pour (the box widens to keep the bed height)")
    parser.add_argument("--stand-in", action="store_true",
                        help=f"the one pour of {STAND_IN.beads.count} grains standing in "
                             f"for the paper's {STAND_IN.beads.name} beads, at the friction "
                             f"of the committed pours nearest their phi "
                             f"{STAND_IN.beads.phi:g}")
    parser.add_argument("--lmp", default="lmp", help="the LAMMPS executable")
    args = parser.parse_args(argv)
    if (args.taps < 0 or args.grains < 1 or any(m < 0 for m in args.mu)
            or any(s < 1 for s in args.seeds)):
        parser.error("taps >= 0, grains >= 1, mu >= 0 and seeds >= 1 (LAMMPS' random seeds "
                     "are positive)")
    OUT.mkdir(parents=True, exist_ok=True)
    rows, version = read_manifest()
    rows = {name: row if row.get("box") else measured(row) for name, row in rows.items()}
    if args.stand_in:
        try:
            mu = stand_in_mu(rows, STAND_IN.beads.phi)
        except ValueError as error:
            parser.error(str(error))
        print(f"stand-in: {STAND_IN.beads.count} grains at mu {mu:g}, the friction whose "
              f"pours of {default_grains()} grains come nearest phi {STAND_IN.beads.phi:g}",
              flush=True)
        jobs = [(mu, args.seeds[0], 0, STAND_IN.beads.count)]
    else:
        jobs = [(mu, seed, args.taps if mu == args.tap_mu and seed == args.seeds[0] else 0,
                 args.grains) for mu in args.mu for seed in args.seeds]
    todo = [job for job in jobs if not all(p.exists() and p.name in rows
                                           for p in outputs(*job).values())]
    if todo and shutil.which(args.lmp) is None:
        print(f"LAMMPS ({args.lmp}) is not installed; {len(todo)} pours to make",
              file=sys.stderr)
        return 2
    failed = []
    for k, (mu, seed, taps, grains) in enumerate(todo, 1):
        print(f"[{k}/{len(todo)}] {grains} grains, box {box_width(grains):.4g}, mu {mu:g} "
              f"seed {seed}" + (f", {taps} taps" if taps else ""), flush=True)
        try:
            made, version = run_job(args.lmp, mu, seed, taps, grains)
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
