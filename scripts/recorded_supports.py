"""Does the branching of the bridges come from the settler, or from re-choosing the triplets?

    python scripts/recorded_supports.py [--seeds 3] [--equilibrate 300] [--configs 4]
                                        [--every 50] [--phi 0.59 0.62]

At the paper's scale (N = 1630 grains, box 10 x 10, the calibrated settings of each φ), runs
from fresh deposits are shaken for ``--equilibrate`` cycles (the burn-in of the fidelity
study at this scale) and then ``--configs`` configurations ``--every`` cycles apart are
taken, recording the supports the settling found
(:func:`bridges.shake` with ``record_supports=True``). On each final state the bridges are
found twice: from the recorded supports (:func:`bridges.bridges_from_triplets`: the triplet
each grain came to rest on, as the settler's cone test found it) and geometrically
(:func:`bridges.find_bridges` at tol 1e-3, the lowest-centroid triplet among the final
contacts). Per φ and kind, pooled over the configurations (:func:`bridges.paper.alpha_vs_z.
series`): the share of bridge members with three mutual partners (branch nodes), the
fraction of grains in bridges, α (MLE over linear n = 2..10) and τ (MLE over n >= 7), with
bootstrap errors over configurations; and the share of supported grains whose recorded
triplet is the geometric one: of all, of those whose final contacts offer one stabilising
triplet (where only the contacts can differ) and of those offered several (where the rules
differ: the most stable triplet against the lowest centroid).

Output: the table on stdout and in ``paper/recorded_supports.md`` (``--out``).
"""

from __future__ import annotations

import argparse
import io
import math
import time
from pathlib import Path

import numpy as np

import bridges as br
from bridges import paths, recipe
from bridges._io import atomic_write
from bridges.paper import alpha_vs_z
from bridges.shaking import deposit, shake_iter

N_GRAINS = 1630
TOL = 1e-3


def measured(packing, bridge_set) -> alpha_vs_z.Measured:
    """The quantities of :mod:`bridges.paper.alpha_vs_z` for one bridge set of a packing."""
    mobile = ~packing.fixed
    z = float(br.contact_network(packing, tol=TOL).coordination()[mobile].mean())
    return alpha_vs_z.Measured(bridge_set.sizes, bridge_set.linear, z,
                               bridge_set.fraction_in_bridges,
                               alpha_vs_z.branch_share(bridge_set),
                               bridge_set.n_unsupported / bridge_set.n_mobile,
                               recipe.bulk_packing_fraction(packing))


def configurations(phi: float, seed: int, equilibrate: int, configs: int, every: int):
    """The recorded final states of one run at ``phi``."""
    amplitude, settings = br.settings_for_phi(phi)
    start = deposit(N_GRAINS, seed, settings)
    cycles = equilibrate + configs * every
    for cycle, packing in shake_iter(start, amplitude, cycles, seed, settings, every=every,
                                     record_supports=True):
        if cycle > equilibrate:
            yield packing


def compare(phis, seeds: int, equilibrate: int, configs: int, every: int) -> list[dict]:
    """Per φ and kind of supports, the pooled row of :func:`alpha_vs_z.series`, with the
    share of grains whose recorded triplet is the geometric one."""
    rows = []
    for phi in phis:
        found = {"recorded": [], "geometric": []}
        same = {"all": [], "one": [], "several": [], "offered_several": []}
        for seed in range(1, seeds + 1):
            begin = time.process_time()
            for packing in configurations(phi, seed, equilibrate, configs, every):
                recorded = br.bridges_from_triplets(packing, packing.supports)
                geometric = br.find_bridges(packing, tol=TOL)
                found["recorded"].append({TOL: measured(packing, recorded)})
                found["geometric"].append({TOL: measured(packing, geometric)})
                held = (~packing.fixed) & (packing.supports[:, 0] >= 0)
                agree = np.all(packing.supports == geometric.supports.triplets, axis=1)
                choices = geometric.supports.n_stabilising
                for key, where in (("all", held), ("one", held & (choices == 1)),
                                   ("several", held & (choices > 1))):
                    same[key].append(float(agree[where].mean()) if where.any() else math.nan)
                same["offered_several"].append(float(np.mean(choices[held] > 1)))
            print(f"phi {phi}: seed {seed} done ({time.process_time() - begin:.0f} s CPU)",
                  flush=True)
        for kind, series in found.items():
            row = alpha_vs_z.series("shaking", kind, series, unit="configurations")[0]
            row["phi_target"] = phi
            for key, values in same.items():
                row[f"same_{key}"] = float(np.nanmean(values)) if kind == "recorded" else math.nan
            rows.append(row)
    return rows


def verdict(rows) -> str:
    """What the two kinds of supports say, per φ, from the branch shares and the agreement."""
    lines = []
    for phi in dict.fromkeys(r["phi_target"] for r in rows):
        by_kind = {r["knob"]: r for r in rows if r["phi_target"] == phi}
        recorded, geometric = by_kind["recorded"], by_kind["geometric"]
        gap = recorded["branch_share"] - geometric["branch_share"]
        sigmas = abs(gap) / math.hypot(recorded["branch_share_err"],
                                       geometric["branch_share_err"])
        lines.append(
            f"At φ {phi:.2f} the recorded supports make {'more' if gap > 0 else 'fewer'} branch "
            f"nodes than the geometric ones ({recorded['branch_share']:.3f} against "
            f"{geometric['branch_share']:.3f}, {sigmas:.0f} standard errors apart). Where the "
            f"final contacts offer one stabilising triplet the two agree for "
            f"{100 * recorded['same_one']:.1f} % of the grains; "
            f"{100 * recorded['same_offered_several']:.0f} % of the grains are offered "
            f"several, and there the recorded (most stable) triplet is the lowest-centroid one "
            f"for {100 * recorded['same_several']:.0f} % of them.")
    if all(r["same_one"] >= 0.99 for r in rows if r["knob"] == "recorded"):
        lines.append("The settler does not choose among holding triplets (its cone test only "
                     "asks whether one holds), and where there is no choice the record is the "
                     "geometric triplet: what separates the two kinds is the choice among "
                     "several, so the branch share follows the rule that chooses, not the "
                     "settling itself.")
    else:
        lines.append("The two kinds differ also where the contacts leave no choice: the "
                     "settler's contacts (gap below contact_eps when it last found a grain "
                     "stable) are not the final ones at tol 1e-3.")
    return " ".join(lines)


def table(rows, command: str) -> str:
    out = io.StringIO()
    out.write("# Bridges from the supports the settling recorded, beside the geometric ones\n\n")
    out.write(__doc__.split("\n\n", 2)[2].split("\n\nOutput")[0].strip() + "\n\n")
    out.write(f"Made by `{command}`.\n\n")
    out.write("| φ target | supports | configurations | φ bulk | Z | branch share | "
              "fraction in bridges | unsupported | α (n = 2..10) | τ (n ≥ 7) | recorded = "
              "geometric: all / one triplet / several |\n")
    out.write("|---" * 11 + "|\n")
    fmt = recipe.format_value
    for r in rows:
        same = "" if math.isnan(r["same_all"]) else " / ".join(
            f"{100 * r[f'same_{key}']:.1f} %" for key in ("all", "one", "several"))
        out.write(f"| {r['phi_target']:.2f} | {r['knob']} | {r['packings']} | "
                  f"{fmt(r['phi'], r['phi_err'], 1)} | {fmt(r['z'], r['z_err'], 1)} | "
                  f"{fmt(r['branch_share'], r['branch_share_err'], 1)} | "
                  f"{fmt(r['fraction_in_bridges'], r['fraction_in_bridges_err'], 1)} | "
                  f"{r['unsupported']:.3f} | {fmt(r['alpha'], r['alpha_err'])} | "
                  f"{fmt(r['tau'], r['tau_err'])} | {same} |\n")
    out.write("\n" + verdict(rows) + "\n")
    notes = [f"{r['phi_target']:.2f} {r['knob']}: {r['note']}" for r in rows if r["note"]]
    if notes:
        out.write("\nNotes: " + "; ".join(notes) + "\n")
    return out.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--phi", type=float, nargs="+", default=[0.59, 0.62])
    parser.add_argument("--seeds", type=int, default=3, help="runs per φ")
    parser.add_argument("--equilibrate", type=int, default=300, help="cycles before the first")
    parser.add_argument("--configs", type=int, default=4, help="configurations per run")
    parser.add_argument("--every", type=int, default=50, help="cycles between them")
    parser.add_argument("--out", type=Path, default=paths.ROOT / "paper" / "recorded_supports.md")
    args = parser.parse_args()
    command = ("python scripts/recorded_supports.py --phi "
               f"{' '.join(f'{p:g}' for p in args.phi)} --seeds {args.seeds} --equilibrate "
               f"{args.equilibrate} --configs {args.configs} --every {args.every}")
    text = table(compare(args.phi, args.seeds, args.equilibrate, args.configs, args.every),
                 command)
    print(text)
    with atomic_write(args.out, "w") as handle:
        handle.write(text)


if __name__ == "__main__":
    main()
