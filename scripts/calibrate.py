"""Calibrate the shaking amplitude against the steady-state packing fraction.

    python scripts/calibrate.py --fresh --workers 2 --n 1630 --cycles 2000 --burn 1000
        --every 25 --seed 1 --rows default --diameter-sd 0 --box 10 10
        [-o bridges/data/shaking_calibration.csv]
    python scripts/calibrate.py [--cycles 600] [--burn 300] [--every 20] ... (chained rows)
    python scripts/calibrate.py --burn-in 300 [--every 5] [--n 1630] [--seed 1]
        [--diameter-sd 0] [--missing]

For each row (amplitude and MC phase settings) the run shakes for ``--cycles`` cycles,
discards the first ``--burn`` and samples every ``--every`` cycles: bulk packing fraction
(margin 3 d), Steinhardt q6 (global, local, solid-like fraction) and, on the last three
samples, the fraction of mobile grains in bridges (``bridges.find_bridges`` at the settling's
contact tolerance).

With ``--fresh`` every row is shaken from a fresh deposit of its own, as every ensemble run
starts, so its phi is the steady state an ensemble run reaches; the rows share no state and
run side by side (``--workers``). phi is also measured from the deposit on, and the columns
``burn_in`` (the first cycle from which the series passes
:func:`bridges.shaking.stationarity`, NaN when it never does), ``burn_in_run`` (the cycles of
the run) and ``burn_in_phi`` (the steady phi from the burn-in on) come from the same run.
The monodisperse rows are made this way: chained rows overstate what a fresh run reaches by
up to 0.013, because a row started from a denser state of a lower amplitude does not
loosen within the run.

Without ``--fresh`` the rows run in the order given, each from the previous row's final
state (the first from a fresh deposit), so high amplitudes anneal the start of the low ones;
the burn-in must cover the transient, which the columns phi_early/phi_late (first and second
half of the samples) check, and the burn-in columns are left unmeasured (``burn_in_run``
0): ``--burn-in CYCLES`` measures them afterwards, from one more run of CYCLES cycles from a
fresh deposit per row of ``--diameter-sd`` (``burn_in_phi`` then falls below the row's phi
when a fresh deposit settles into a looser state within the run than the chained
calibration reached).

Each size distribution of the grains (``--diameter-sd``, the relative standard deviation
of the diameters, see bridges.ShakeSettings) has rows of its own: a run replaces the rows
and the header lines of its distribution and keeps those of the others, so the
monodisperse rows and the "experiment" bead distributions live in one table, each with the
scale it was made at.

The amplitude is calibrated against phi only: never against bridge statistics.
The table is written atomically with its scale and settings in '#' header lines.
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

import bridges as br
from bridges._io import atomic_write
from bridges.shaking import ShakeSettings, bond_order, deposit, shake_iter, stationarity

ROOT = Path(__file__).resolve().parent.parent

# (amplitude, mc_sweeps, mc_step, mc_bias). The strong MC phase (400 sweeps of small moves,
# algorithms.md §1.3 allows stronger MC compaction at low amplitude) comes first: from fresh
# deposits it spans the paper's phi = 0.58-0.62 by the amplitude alone, as the paper varies
# its shaking amplitude alone. The weak MC phase (20 sweeps) saturates near phi = 0.591 (A =
# 0.01 packs less densely than 0.03 within the run) and is kept as the second branch, the
# two-branch mix of scripts/protocols.py. Found by trial runs, judged on phi only.
ROWS = {
    "default": [
        (0.3, 400, 0.02, 0.5),
        (0.2, 400, 0.02, 0.5),
        (0.15, 400, 0.02, 0.5),
        (0.1, 400, 0.02, 0.5),
        (0.06, 400, 0.02, 0.5),
        (0.04, 400, 0.02, 0.5),
        (0.03, 400, 0.02, 0.5),
        (0.02, 400, 0.02, 0.5),
        (0.012, 400, 0.02, 0.5),
        (0.008, 400, 0.02, 0.5),
        (0.3, 20, 0.1, 0.3),
        (0.1, 20, 0.1, 0.3),
        (0.03, 20, 0.1, 0.3),
        (0.01, 20, 0.1, 0.3),
    ],
    # the "experiment" beads (200 +- 15 um at phi 0.623, 300 +- 50 um at phi 0.597): the
    # strong MC branch only, over amplitudes wide enough to bracket both where fresh
    # deposits reach them (the 200 um beads saturate at 0.620 near A = 0.012)
    "experiment": [
        (0.3, 400, 0.02, 0.5),
        (0.15, 400, 0.02, 0.5),
        (0.06, 400, 0.02, 0.5),
        (0.03, 400, 0.02, 0.5),
        (0.02, 400, 0.02, 0.5),
        (0.012, 400, 0.02, 0.5),
        (0.008, 400, 0.02, 0.5),
    ],
    # the 300 +- 50 um beads around their phi = 0.597
    "experiment-poly": [
        (0.15, 400, 0.02, 0.5),
        (0.06, 400, 0.02, 0.5),
        (0.03, 400, 0.02, 0.5),
    ],
    "smoke": [(0.3, 20, 0.1, 0.3), (0.03, 20, 0.1, 0.3)],
}
COLUMNS = ["amplitude", "mc_sweeps", "mc_step", "mc_bias", "diameter_sd", "phi", "phi_sem",
           "phi_early", "phi_late", "q6_global", "q6_local", "solid_fraction",
           "mutual_fraction", "samples", "burn_in", "burn_in_run", "burn_in_phi"]
TITLE = "# bridges shaking calibration: amplitude -> steady-state bulk packing fraction"
DEFINITIONS = ("# phi: bulk slab 3 d above the floor to 3 d below the surface; mutual_fraction: "
               "mobile grains in bridges (mutually stabilising; contact tol = contact_eps, "
               "lowest centroid); diameter_sd: relative standard deviation of the diameters")


def _prefix(sd: float) -> str:
    return f"# diameter_sd={sd:.6g}: "


def kept_rows(path: Path, sd: float) -> tuple[list[str], list[str]]:
    """Header lines and data lines of the other size distributions in an existing table."""
    if not path.is_file():
        return [], []
    lines = path.read_text(encoding="utf-8").splitlines()
    own = _prefix(sd)
    header = [line for line in lines if line.startswith("# diameter_sd=")
              and not line.startswith(own)]
    rows = [line for line in lines if line and not line.startswith("#")]
    if not rows:
        return header, []
    names = rows[0].split(",")
    if names != COLUMNS:
        raise SystemExit(f"{path}: columns {names}, expected {COLUMNS}")
    column = names.index("diameter_sd")
    others = [row for row in rows[1:] if abs(float(row.split(",")[column]) - sd) > 1e-6]
    return header, others


def write_table(args, base: ShakeSettings, table: list, rows_total: int) -> None:
    """(Re)write the table atomically with the rows done so far, beside the rows of the
    other size distributions."""
    settings_text = ", ".join(f"{k}={v}" for k, v in asdict(base).items()
                              if k not in ("mc_sweeps", "mc_step", "mc_bias", "diameter_sd"))
    own = _prefix(args.diameter_sd)
    start = ("each row from a fresh deposit" if args.fresh
             else "rows chained in order from one deposit")
    header, others = kept_rows(args.output, args.diameter_sd)
    header += [
        f"{own}produced by: python scripts/calibrate.py --n {args.n} --cycles {args.cycles} "
        f"--burn {args.burn} --every {args.every} --seed {args.seed} --rows {args.rows} "
        f"--diameter-sd {args.diameter_sd:.6g} --box {args.box[0]:g} {args.box[1]:g}"
        f"{' --fresh' if args.fresh else ''}",
        f"{own}scale: n={args.n} mobile grains, {args.cycles} cycles per row (first "
        f"{args.burn} discarded), sampled every {args.every}; "
        f"{start}; "
        f"{len(table)} of {rows_total} rows done",
        f"{own}other settings: {settings_text}",
    ]
    header.sort(key=lambda line: float(line.split("=")[1].split(":")[0]))
    lines = [TITLE, *header, DEFINITIONS, ",".join(COLUMNS), *others]
    lines += [",".join(f"{value:.6g}" for value in record) for record in table]
    with atomic_write(args.output, "w") as handle:
        handle.write("\n".join(lines) + "\n")


def _burn_in_of(values: dict, row: int, args) -> tuple[float, float, float]:
    """(burn-in or NaN, phi at the deposit, steady phi from the burn-in on or NaN) of one
    fresh run of a row."""
    amplitude = float(values["amplitude"])
    settings = replace(ShakeSettings(), mc_sweeps=int(float(values["mc_sweeps"])),
                       mc_step=float(values["mc_step"]), mc_bias=float(values["mc_bias"]),
                       diameter_sd=float(values.get("diameter_sd", 0.0)))
    seed = args.seed * 1000 + row
    start = deposit(args.n, seed, settings)
    cycles, phis = [0], [start.packing_fraction(margin=3)]
    for cycle, state in shake_iter(start, amplitude, args.burn_in, seed, settings,
                                   every=args.every):
        cycles.append(cycle)
        phis.append(state.packing_fraction(margin=3))
    result = stationarity(np.array(cycles), np.array(phis))
    return (np.nan if result.burn_in is None else result.burn_in), phis[0], result.steady_phi


def add_burn_in(args) -> int:
    """Add the burn-in columns to the stored table (one fresh run per row), rewriting the
    table atomically after each row so that a stopped run keeps the rows it finished.

    Only the rows of ``--diameter-sd`` are run, with ``--missing`` only those not measured
    yet (``burn_in_run`` 0 or absent); the others keep their columns."""
    lines = args.output.read_text(encoding="utf-8").splitlines()
    header = [line for line in lines if line.startswith("#")
              and not line.startswith("# burn_in")]
    old_notes = [line for line in lines if line.startswith("# burn_in")]
    rows = [line for line in lines if line and not line.startswith("#")]
    names = rows[0].split(",")
    records = [dict(zip(names, line.split(","), strict=True)) for line in rows[1:]]
    added = ("burn_in", "burn_in_run", "burn_in_phi")
    for record in records:
        record.setdefault("burn_in", "nan")
        record.setdefault("burn_in_run", "0")
        record.setdefault("burn_in_phi", "nan")
    names = [name for name in names if name not in added]
    todo = [row for row, record in enumerate(records)
            if abs(float(record.get("diameter_sd", 0.0)) - args.diameter_sd) < 1e-6
            and (not args.missing or float(record["burn_in_run"]) == 0)]
    command = (f"python scripts/calibrate.py --burn-in {args.burn_in} --every {args.every} "
               f"--n {args.n} --seed {args.seed} --diameter-sd {args.diameter_sd:g}"
               + (" --missing" if args.missing else ""))
    note = (f"# burn_in (diameter_sd={args.diameter_sd:g}, {len(todo)} rows: "
            f"{', '.join(map(str, todo))}): first cycle from which "
            f"phi is stationary (bridges.shaking.stationarity, z=2) on one run of burn_in_run "
            f"cycles from a fresh deposit, phi every {args.every} cycles, n={args.n}, seed "
            f"{args.seed}*1000+row; NaN with burn_in_run > 0: not stationary within it; "
            f"burn_in_run 0: not measured; burn_in_phi: mean phi of that run from burn_in on, "
            f"below phi when a fresh deposit does not reach the row's steady state within the "
            f"run ({command})")
    # a full run of a distribution replaces its notes; the others' notes stay
    notes = [line for line in old_notes if args.missing
             or not line.startswith(f"# burn_in (diameter_sd={args.diameter_sd:g},")] + [note]
    for done, row in enumerate(todo):
        burn_in, first, steady = _burn_in_of(records[row], row, args)
        records[row].update(burn_in=f"{burn_in:.6g}", burn_in_run=str(args.burn_in),
                            burn_in_phi=f"{steady:.6g}")
        print(f"row {row}: A={records[row]['amplitude']} sweeps={records[row]['mc_sweeps']} "
              f"burn-in {burn_in} of {args.burn_in} cycles, phi {first:.4f} -> steady "
              f"{steady:.4f} (table {float(records[row]['phi']):.4f}; {done + 1} of "
              f"{len(todo)})", flush=True)
        body = [",".join(record[name] for name in [*names, *added]) for record in records]
        text = "\n".join([*header, *notes, ",".join([*names, *added]), *body]) + "\n"
        with atomic_write(args.output, "w") as handle:
            handle.write(text)
    print(f"wrote {args.output}")
    return 0


def run_row(args, base: ShakeSettings, row: int, values: tuple, packing) -> tuple[list, object]:
    """(table record, final state) of one row, shaken from ``packing`` or, when None, from
    a fresh deposit of its own.

    A fresh row measures phi from the deposit on, so that its burn-in
    (:func:`bridges.shaking.stationarity` on the whole series) comes from the same run as
    its steady phi; a chained row starts from another row's state and leaves the burn-in
    columns unmeasured (``burn_in_run`` 0)."""
    amplitude, sweeps, step, bias = values
    settings = replace(base, mc_sweeps=sweeps, mc_step=step, mc_bias=bias)
    seed = args.seed * 1000 + row
    fresh = packing is None
    if fresh:
        packing = deposit(args.n, seed if row else args.seed, base)
    series_cycles, series_phi = [0], [packing.packing_fraction(margin=3)]
    phis, orders, mutual = [], [], []
    for cycle, state in shake_iter(packing, amplitude, args.cycles, seed, settings,
                                   every=args.every):
        packing = state
        phi = state.packing_fraction(margin=3)
        series_cycles.append(cycle)
        series_phi.append(phi)
        if cycle <= args.burn:
            continue
        phis.append(phi)
        orders.append(bond_order(state))
        if cycle > args.cycles - 3 * args.every:
            members = br.find_bridges(state, tol=settings.contact_eps).label >= 0
            mutual.append(float(members[~state.fixed].mean()))
            print(f"  row {row}, cycle {cycle}: phi {phi:.4f}, in mutual pairs "
                  f"{mutual[-1]:.4f}", flush=True)
    phis = np.array(phis)
    half = len(phis) // 2
    if fresh:
        burn = stationarity(np.array(series_cycles), np.array(series_phi))
        burn_in = (np.nan if burn.burn_in is None else burn.burn_in, args.cycles,
                   burn.steady_phi)
    else:
        burn_in = (np.nan, 0, np.nan)
    record = [amplitude, sweeps, step, bias, args.diameter_sd, phis.mean(),
              phis.std(ddof=1) / np.sqrt(len(phis)) if len(phis) > 1 else np.nan,
              phis[:half].mean() if half else np.nan, phis[half:].mean(),
              np.mean([o.q_global for o in orders]), np.mean([o.q_local for o in orders]),
              np.mean([o.solid_fraction for o in orders]), np.mean(mutual), len(phis),
              *burn_in]
    return record, packing


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1630)
    parser.add_argument("--cycles", type=int, default=600)
    parser.add_argument("--burn", type=int, default=300)
    parser.add_argument("--every", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--rows", choices=sorted(ROWS), default="default")
    parser.add_argument("--diameter-sd", type=float, default=0.0,
                        help="relative standard deviation of the grain diameters")
    parser.add_argument("--box", type=float, nargs=2, default=(10.0, 10.0))
    parser.add_argument("--fresh", action="store_true",
                        help="start every row from a fresh deposit instead of the last state")
    parser.add_argument("--workers", type=int, default=1,
                        help="with --fresh: rows shaken side by side")
    parser.add_argument("-o", "--output", type=Path,
                        default=ROOT / "bridges" / "data" / "shaking_calibration.csv")
    parser.add_argument("--burn-in", type=int, default=0, metavar="CYCLES",
                        help="only add the burn-in columns, from runs of CYCLES cycles")
    parser.add_argument("--missing", action="store_true",
                        help="with --burn-in: only the rows not measured yet")
    args = parser.parse_args(argv)
    if args.burn_in:
        return add_burn_in(args)
    if not 0 <= args.burn < args.cycles:
        parser.error("need 0 <= --burn < --cycles")

    base = ShakeSettings(box=tuple(args.box), diameter_sd=args.diameter_sd)
    rows = ROWS[args.rows]
    table = [None] * len(rows)

    def finished(row, record):
        table[row] = record
        write_table(args, base, [r for r in table if r is not None], len(rows))
        print("  ".join(f"{name}={value:.4g}" for name, value in zip(COLUMNS, record,
                                                                          strict=True)),
              flush=True)

    if args.fresh:
        # fresh rows share no state, so they run side by side
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            futures = {pool.submit(run_row, args, base, row, values, None): row
                       for row, values in enumerate(rows)}
            for future in as_completed(futures):
                finished(futures[future], future.result()[0])
    else:
        packing = deposit(args.n, args.seed, base)
        print(f"deposit: {args.n} grains", flush=True)
        for row, values in enumerate(rows):
            record, packing = run_row(args, base, row, values, packing)
            finished(row, record)

    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
