"""How far apart must configurations of a shaking run be to count as independent?

    python scripts/decorrelation.py [--runs 2] [--equilibrate 600] [--sampled 1500] [--every 5]

At the paper's scale (N = 1630 grains, box 10 x 10, the calibrated settings of each φ), runs
from fresh deposits are shaken for ``--equilibrate`` cycles and then ``--sampled`` more; every
``--every`` cycles from the first, the bulk φ, the mean contact number Z of mobile grains
(tol 1e-3, the floor counting as one contact), the fraction of grains in bridges and the
number of linear bridges are measured. The series of the sampled part give the integrated
autocorrelation time of each quantity (:func:`bridges.shaking.autocorrelation_time`), in
cycles, and from it the effective number of independent configurations of the paper's
protocol (100 runs x 2 configurations 500 cycles apart) and of the same protocol with another
spacing.

Outputs (under ``paper/``): ``decorrelation_series.csv``, the raw series, written after every
run so that an interrupted call resumes with the runs it lacks (and a call with every run
present shakes nothing and only remakes the table); ``decorrelation.csv``, the table; and
``decorrelation.md``, the table with what it means.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import bridges as br
from bridges import paths, recipe
from bridges._io import atomic_write

N_GRAINS = 1630
BOX = 10.0
TOL = 1e-3
PHIS = (0.58, 0.59, 0.60, 0.62)
# the runs' own seeds, apart from those of the ensemble and the archive
SEED = 500
QUANTITIES = {"phi": "φ (bulk)", "z": "Z (mobile grains)",
              "fraction_in_bridges": "fraction in bridges", "n_linear": "linear bridges"}
SERIES_COLUMNS = ("phi_target", "run", "seed", "amplitude", "cycle", *QUANTITIES, "run_cpu_s")


@dataclass(frozen=True)
class Protocol:
    """What the script was asked to shake (checked against the series it resumes)."""

    equilibrate: int
    sampled: int
    every: int

    @property
    def cycles(self) -> int:
        return self.equilibrate + self.sampled


def _run_seed(phi: float, run: int) -> int:
    key = (round(phi * 10_000), run)
    return int(np.random.SeedSequence(SEED, spawn_key=key).generate_state(1, np.uint64)[0])


def measure(packing) -> dict:
    """The four quantities of one configuration, as the ensemble's analysis reads them."""
    network = br.contact_network(packing, tol=TOL)
    bridge_set = br.find_bridges(packing, tol=TOL, contacts=network)
    mobile = ~packing.fixed
    return {"phi": recipe.bulk_packing_fraction(packing),
            "z": float(network.coordination()[mobile].mean()),
            "fraction_in_bridges": bridge_set.fraction_in_bridges,
            "n_linear": bridge_set.n_linear}


def shake_run(phi: float, run: int, protocol: Protocol) -> list[dict]:
    """One run from a fresh deposit, measured every ``protocol.every`` cycles."""
    amplitude, settings = br.settings_for_phi(phi, br.ShakeSettings(box=(BOX, BOX)))
    seed = _run_seed(phi, run)
    rows = []

    def record(cycle, packing):
        rows.append({"phi_target": phi, "run": run, "seed": seed, "amplitude": amplitude,
                     "cycle": cycle, **measure(packing)})

    start = time.process_time()
    br.simulate(n=N_GRAINS, amplitude=amplitude, cycles=protocol.cycles, seed=seed,
                settings=settings, every=protocol.every, callback=record)
    cpu = time.process_time() - start
    for row in rows:
        row["run_cpu_s"] = round(cpu, 1)
    return rows


def read_series(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    converters = {"phi_target": float, "run": int, "seed": int, "amplitude": float,
                  "cycle": int, "phi": float, "z": float, "fraction_in_bridges": float,
                  "n_linear": int, "run_cpu_s": float}
    return [{name: converters[name](row[name]) for name in SERIES_COLUMNS} for row in rows]


def write_series(path: Path, rows: list[dict]) -> None:
    with atomic_write(path, "w") as handle:
        writer = csv.DictWriter(handle, SERIES_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({**row, "phi": f"{row['phi']:.7f}", "z": f"{row['z']:.6f}",
                             "fraction_in_bridges": f"{row['fraction_in_bridges']:.6f}",
                             "amplitude": f"{row['amplitude']:.7g}"})


def _complete(rows: list[dict], protocol: Protocol) -> bool:
    cycles = [row["cycle"] for row in rows]
    return cycles == list(range(protocol.every, protocol.cycles + 1, protocol.every))


PAPER_RUNS, PAPER_PER_RUN, PAPER_SPACING = 100, 2, 500
CLOSE_SPACING = 50
TABLE_COLUMNS = ("phi", "quantity", "tau_int_cycles", "tau_int_err", "samples", "runs",
                 "interval", "spacing", "configurations", "effective_configurations",
                 "effective_err", "error_inflation", "window_cycles", "rho_measured", "rho_model",
                 "phi_measured", "note")


def _protocol_row(result, spacing: float) -> dict:
    """Effective configurations of the paper's layout at ``spacing``, error from tau's; the
    correlation at ``spacing`` measured (NaN beyond the window, where it is noise) beside
    the AR(1) model's that they come from."""
    configurations = PAPER_RUNS * PAPER_PER_RUN
    if result is None:
        return {"spacing": spacing, "configurations": configurations,
                "effective_configurations": math.nan, "effective_err": math.nan,
                "error_inflation": math.nan, "rho_measured": math.nan, "rho_model": math.nan}
    lag = spacing / result.interval
    measured = float(result.acf[int(lag)]) if lag == int(lag) and lag <= result.window \
        else math.nan
    effective = result.effective_configurations(PAPER_RUNS, PAPER_PER_RUN, spacing)
    low, high = (result.effective_configurations(PAPER_RUNS, PAPER_PER_RUN, spacing,
                                                 tau_int=result.tau_int + sign
                                                 * result.tau_int_err)
                 for sign in (1, -1))
    return {"spacing": spacing, "configurations": configurations,
            "effective_configurations": effective, "effective_err": abs(high - low) / 2,
            "error_inflation": math.sqrt(configurations / effective),
            "rho_measured": measured, "rho_model": result.correlation(spacing)}


def table(rows: list[dict], phis, protocol: Protocol) -> list[dict]:
    """The decorrelation table: every quantity at every φ, at both spacings."""
    out = []
    for phi in phis:
        sampled = [row for row in rows if row["phi_target"] == phi
                   and row["cycle"] > protocol.equilibrate]
        runs = sorted({row["run"] for row in sampled})
        phi_measured = float(np.mean([row["phi"] for row in sampled]))
        for quantity in QUANTITIES:
            values = np.array([[row[quantity] for row in sampled if row["run"] == run]
                               for run in runs], dtype=float)
            try:
                result = br.shaking.autocorrelation_time(values, interval=protocol.every)
                note = ""
            except ValueError as error:
                result, note = None, str(error)
            common = {"phi": phi, "quantity": quantity, "samples": values.shape[1],
                      "runs": len(runs), "interval": protocol.every,
                      "tau_int_cycles": result.tau_int_time if result else math.nan,
                      "tau_int_err": result.tau_int_time_err if result else math.nan,
                      "window_cycles": result.window * protocol.every if result else math.nan,
                      "phi_measured": phi_measured, "note": note}
            for spacing in (PAPER_SPACING, CLOSE_SPACING):
                out.append({**common, **_protocol_row(result, spacing)})
    return out


def burn_in(rows: list[dict], phi: float) -> int | None:
    """First cycle from which the runs' φ is stationary (:func:`bridges.shaking.stationarity`)."""
    runs = sorted({row["run"] for row in rows if row["phi_target"] == phi})
    series = np.array([[row["phi"] for row in rows if row["phi_target"] == phi
                        and row["run"] == run] for run in runs])
    cycles = np.array([row["cycle"] for row in rows if row["phi_target"] == phi
                       and row["run"] == runs[0]])
    return br.shaking.stationarity(cycles, series).burn_in


def _steady_tau(rows: list[dict], phi: float, start: int | None, protocol: Protocol) -> str:
    """τ_int of φ over the cycles after ``start`` (its burn-in), formatted."""
    if start is None:
        return "not measured (never stationary)"
    steady = [row for row in rows if row["phi_target"] == phi and row["cycle"] > start]
    runs = sorted({row["run"] for row in steady})
    values = [[row["phi"] for row in steady if row["run"] == run] for run in runs]
    try:
        result = br.shaking.autocorrelation_time(values, interval=protocol.every)
    except ValueError as error:
        return f"not measured ({error})"
    return recipe.format_value(result.tau_int_time, result.tau_int_time_err)


def write_table(path: Path, out: list[dict]) -> None:
    def cell(value):
        return f"{value:.6g}" if isinstance(value, float) else value

    with atomic_write(path, "w") as handle:
        writer = csv.DictWriter(handle, TABLE_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for row in out:
            writer.writerow({name: cell(row[name]) for name in TABLE_COLUMNS})


def _count(number: int, noun: str) -> str:
    return f"{number} {noun}{'' if number == 1 else 's'}"


def _configurations(row: dict) -> str:
    # an error below one configuration is the AR(1) tail, not a digit worth printing
    if row["effective_err"] < 0.5:
        return f"{row['effective_configurations']:.0f}"
    return recipe.format_value(row["effective_configurations"], row["effective_err"])


def _rho(row: dict) -> str:
    measured = ("— (beyond the window)" if math.isnan(row["rho_measured"])
                else f"{row['rho_measured']:.3f}")
    return f"{measured} / {row['rho_model']:.3f}"


def report(out: list[dict], rows: list[dict], phis, protocol: Protocol, command: str,
           table_path: Path) -> str:
    """The Markdown note: the table, the command, the CPU time and what it means."""
    runs = {(row["phi_target"], row["run"]): row["run_cpu_s"] for row in rows
            if row["phi_target"] in phis}
    n_runs = len({row["run"] for row in rows if row["phi_target"] == phis[0]})
    text = io.StringIO()
    text.write("# Decorrelation of the shaking runs\n\n")
    text.write(
        f"The paper keeps two configurations per run, 500 cycles apart, \"to avoid "
        f"correlation effects\". Here {_count(n_runs, 'run')} per φ from fresh deposits (N = "
        f"{N_GRAINS}, box {BOX:g} x {BOX:g}, the calibrated settings of each φ) were shaken "
        f"for {protocol.equilibrate} cycles and then {protocol.sampled} more, measured every "
        f"{protocol.every} cycles: bulk φ, the mean contact number Z of mobile grains and "
        f"the bridges at tol {TOL:g} (lowest centroid). Over the sampled part, "
        f"`br.shaking.autocorrelation_time` (Sokal's automatic window, c = 5, runs pooled) "
        f"gives the integrated autocorrelation time τ_int of each series; the independent "
        f"configurations that the paper's layout ({PAPER_RUNS} runs x {PAPER_PER_RUN}) is "
        f"worth at a spacing s follow from the AR(1) model of the same τ_int, ρ(s) = "
        f"((τ − 1)/(τ + 1))^(s/{protocol.every}) with τ in samples; the error-bar factor is "
        f"√(configurations / effective), 1 for independent configurations.\n\n")
    text.write(f"    {command}\n\n")
    text.write(f"CPU time: {sum(runs.values()) / 60:.1f} min of one core for "
               f"{_count(len(runs), 'run')} of {protocol.cycles} cycles (shaking and measuring); "
               f"the raw series are in `decorrelation_series.csv` (a call with them present "
               f"remakes this note without shaking), the table in `{table_path.name}`.\n\n")
    text.write("| φ | measured φ | quantity | τ_int (cycles) | window (cycles) | independent "
               f"samples in the series | effective configurations, s = {PAPER_SPACING} | "
               f"s = {CLOSE_SPACING} | error bar at {CLOSE_SPACING} / at {PAPER_SPACING} | "
               f"ρ({CLOSE_SPACING}) measured / AR(1) |\n")
    text.write("|---|---|---|---|---|---|---|---|---|---|\n")
    for first, second in zip(out[::2], out[1::2], strict=True):
        tau = first["tau_int_cycles"]
        if math.isnan(tau):
            cells = ["—", "—", "—", "—", "—", "—", first["note"]]
        else:
            independent = first["runs"] * first["samples"] * protocol.every / tau
            cells = [recipe.format_value(tau, first["tau_int_err"]),
                     f"{first['window_cycles']:.0f}", f"{independent:.0f}",
                     _configurations(first), _configurations(second),
                     f"{second['error_inflation'] / first['error_inflation']:.3f}",
                     _rho(second)]
        text.write(f"| {first['phi']:g} | {first['phi_measured']:.4f} | "
                   f"{QUANTITIES[first['quantity']]} | " + " | ".join(cells) + " |\n")
    text.write("\n")
    burn_ins = {phi: burn_in(rows, phi) for phi in phis}
    text.write("Burn-in (`br.shaking.stationarity` on the runs' φ from cycle "
               f"{protocol.every}): " + ", ".join(
                   f"φ {phi:g} from cycle {cycle}" if cycle is not None
                   else f"φ {phi:g} not stationary" for phi, cycle in burn_ins.items())
               + f"; the series above start after cycle {protocol.equilibrate}.")
    drifting = [f"{phi:g}" for phi, cycle in burn_ins.items()
                if cycle is None or cycle > protocol.equilibrate]
    if drifting:
        text.write(f" At φ {', '.join(drifting)} φ was still drifting after cycle "
                   f"{protocol.equilibrate}: part of its τ_int there may be that drift, not "
                   f"fluctuation about a steady state. From the burn-in on, φ's τ_int is "
                   + ", ".join(f"{_steady_tau(rows, float(phi), burn_ins[float(phi)], protocol)}"
                               f" cycles at φ {phi}" for phi in drifting) + ".")
    text.write("\n\n")
    summary = br.shaking.decorrelation_summary(
        br.shaking.read_decorrelation(table_path), paper_spacing=PAPER_SPACING,
        close_spacing=CLOSE_SPACING)
    paper_cycles = PAPER_RUNS * (protocol.equilibrate + (PAPER_PER_RUN - 1) * PAPER_SPACING)
    close_cycles = PAPER_RUNS * (protocol.equilibrate + (PAPER_PER_RUN - 1) * CLOSE_SPACING)
    text.write(f"**What it means.** {summary} In time: per φ the paper's layout shakes "
               f"{PAPER_RUNS} x ({protocol.equilibrate} + {PAPER_SPACING}) = {paper_cycles} "
               f"cycles, at a spacing of {CLOSE_SPACING} it shakes {close_cycles} "
               f"({1 - close_cycles / paper_cycles:.0%} fewer) with the burn-in kept at "
               f"{protocol.equilibrate}.\n")
    return text.getvalue()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2, help="independent runs per φ")
    parser.add_argument("--phi", type=float, nargs="+", default=list(PHIS))
    parser.add_argument("--equilibrate", type=int, default=600)
    parser.add_argument("--sampled", type=int, default=1500,
                        help="cycles measured after the equilibration")
    parser.add_argument("--every", type=int, default=5, help="cycles between measurements")
    parser.add_argument("--out", type=Path, default=paths.ROOT / "paper")
    args = parser.parse_args(argv)
    protocol = Protocol(args.equilibrate, args.sampled, args.every)
    if protocol.every < 1 or protocol.equilibrate % protocol.every or protocol.sampled < 1:
        parser.error("--every must be positive and divide --equilibrate; --sampled positive")
    series_path = args.out / "decorrelation_series.csv"
    rows = read_series(series_path)
    for phi in args.phi:
        for run in range(args.runs):
            held = [row for row in rows if row["phi_target"] == phi and row["run"] == run]
            if held and _complete(held, protocol):
                continue
            if held:
                raise SystemExit(f"{series_path} holds run {run} of φ {phi} with other cycles "
                                 f"than this protocol: remove its rows or change the options")
            run_rows = shake_run(phi, run, protocol)
            rows = sorted(rows + run_rows, key=lambda r: (r["phi_target"], r["run"],
                                                          r["cycle"]))
            write_series(series_path, rows)
            print(f"φ {phi}, run {run}: {protocol.cycles} cycles in "
                  f"{run_rows[0]['run_cpu_s']:.0f} s CPU", flush=True)
    out = table(rows, args.phi, protocol)
    table_path = args.out / "decorrelation.csv"
    write_table(table_path, out)
    command = "python scripts/decorrelation.py " + " ".join(
        [f"--runs {args.runs}", f"--equilibrate {protocol.equilibrate}",
         f"--sampled {protocol.sampled}", f"--every {protocol.every}",
         "--phi " + " ".join(f"{phi:g}" for phi in args.phi)])
    note = report(out, rows, args.phi, protocol, command, table_path)
    with atomic_write(args.out / "decorrelation.md", "w") as handle:
        handle.write(note)
    print(note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
