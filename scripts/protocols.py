"""One shaking protocol across the four φ against the two-branch mix.

    python scripts/protocols.py [--runs 10] [--workers 1]

The paper varies its shaking amplitude alone. The calibration's first branch (the strong MC
phase) reaches φ = 0.58-0.62 from fresh deposits that way, and the paper-scale archive
(``paper/data/simulations``) is shaken with it: that is the one protocol. The mix that the
calibration used to choose switched to the weak MC phase (20 sweeps) wherever that branch
reaches φ from a fresh deposit. This script shakes the weak-phase runs at those φ with the
archive's own layout (N = 1630, 1500 cycles of equilibration, 2 configurations 500 cycles
apart; ``--runs`` fresh starts, seeded apart from the archive), reads the archive's runs at
every φ, and sets the two side by side: measured φ, Z, the fraction in bridges, α (n =
2..10 of linear bridges), τ (n >= 7 of all bridges) and ν, each with its error bar
(:mod:`bridges.recipe`), at tol 1e-3 and the lowest-centroid rule.

The weak-phase runs are kept in the build cache, so an interrupted call resumes. Outputs:
``paper/protocols.csv`` and ``paper/protocols.md``.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path

import bridges as br
from bridges import archive, paths, recipe
from bridges._io import atomic_write
from bridges.paper import experiment

TOL = 1e-3
# the weak-phase runs' seed, apart from the archive's (0) and the decorrelation runs' (500)
SEED = 700
COLUMNS = ("phi_target", "protocol", "mc_sweeps", "amplitude", "configurations", "phi",
           "phi_err", "z", "z_err", "fraction", "fraction_err", "alpha", "alpha_err", "tau",
           "tau_err", "nu", "nu_err")


def _rows(tables, protocol: str) -> list[dict]:
    """One row per condition of analysed tables: its amplitude, MC sweeps and summary."""
    return [{"phi_target": row["value"], "protocol": protocol,
             "mc_sweeps": condition.settings.mc_sweeps, "amplitude": condition.amplitude,
             **{k: row[k] for k in COLUMNS[4:]}}
            for condition, row in zip(tables.ensemble.conditions, tables.summary(), strict=True)]


def weak_phase(phis, *, runs: int, scale, executor) -> list[dict]:
    """Summary rows of the weak-MC-phase runs at the φ that branch reaches."""
    rows = []
    for phi in phis:
        try:
            amplitude, settings = br.settings_for_phi(
                phi, br.ShakeSettings(box=(scale.box, scale.box)), branch=1)
        except ValueError as error:
            print(f"phi {phi:g}: {error}", flush=True)
            continue
        shaken = br.ensemble.run(amplitude=amplitude, runs=runs, configs=scale.configs,
                                 every=scale.every, equilibrate=scale.equilibrate, n=scale.n,
                                 settings=settings, seed=SEED, executor=executor,
                                 progress=True)
        tables = br.ensemble.analyse(shaken, tol=TOL, executor=executor)
        [row] = _rows(tables, "two-branch mix (weak MC phase)")
        rows.append({**row, "phi_target": phi})
    return rows


def one_protocol(phis, *, executor) -> list[dict]:
    """Summary rows of the paper-scale archive's runs (the strong MC phase) at each φ it
    holds so far."""
    directory = experiment.simulation_archive()
    phis = [phi for phi in phis if (directory / archive.folder_name("phi", phi)).is_dir()]
    if not phis:
        return []
    read = archive.read(directory, phi=phis, missing="skip")
    tables = br.ensemble.analyse(read, tol=TOL, executor=executor)
    return _rows(tables, "one protocol (strong MC phase)")


def markdown(rows: list[dict]) -> str:
    """The comparison as a Markdown table, φ by φ."""
    head = ("| target φ | protocol | MC sweeps | amplitude | configurations | measured φ | Z | "
            "in bridges | α (n = 2..10) | τ (n ≥ 7) | ν |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for row in sorted(rows, key=lambda r: (r["phi_target"], r["protocol"])):
        cells = [f"{row['phi_target']:g}", row["protocol"], str(row["mc_sweeps"]),
                 f"{row['amplitude']:.4g}", str(row["configurations"])]
        cells += [recipe.format_value(row[name], row[f"{name}_err"])
                  for name in ("phi", "z", "fraction", "alpha", "tau", "nu")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)
    scale = experiment.scale("paper")
    with br.ensemble.executor(workers=args.workers) as pool:
        rows = weak_phase(scale.phis, runs=args.runs, scale=scale, executor=pool)
        rows += one_protocol(scale.phis, executor=pool)
    out = Path(paths.ROOT) / "paper"
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: row[k] for k in COLUMNS} for row in rows)
    with atomic_write(out / "protocols.csv", "w") as handle:
        handle.write(buffer.getvalue())
    text = (f"# One protocol against the two-branch mix\n\n{__doc__.split(chr(10) * 2, 2)[2]}\n"
            f"    python scripts/protocols.py --runs {args.runs}\n\n{markdown(rows)}\n")
    with atomic_write(out / "protocols.md", "w") as handle:
        handle.write(text)
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
