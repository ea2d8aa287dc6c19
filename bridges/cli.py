"""The ``bridges`` command line.

    bridges --version
    bridges info FILE [--tol TOL] [--margin M]
    bridges simulate [--n N] (--phi PHI | --amplitude A) --cycles C [--seed S] -o OUT.npz
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import bridges

DEFAULT_INFO_TOL = 0.01


def _info(args: argparse.Namespace) -> int:
    packing = bridges.load(args.file)
    n = len(packing)
    print(f"file           {args.file}")
    print(f"grains         {n}  (fixed: {int(packing.fixed.sum())})")
    if n:
        radii = packing.radii
        print(f"radius         mean {radii.mean():.6g}, min {radii.min():.6g}, "
              f"max {radii.max():.6g}")
    print(f"box            {'none (not periodic)' if packing.box is None else packing.box}")
    print(f"floor          {'none' if packing.floor is None else packing.floor}")
    if n == 0:
        return 0
    try:
        region = packing.analysis_region(args.margin)
        fraction = f"{packing.packing_fraction(region=region):.4f}"
    except ValueError as error:
        region, fraction = None, f"n/a ({error})"
    print(f"phi            {fraction}  (bulk region, margin {args.margin} mean diameters)")
    coordination = packing.coordination(tol=args.tol)
    print(f"coordination   mean {coordination.mean():.3f} at tol {args.tol} "
          f"(gap < tol * (r_i + r_j)); grains with < 3 contacts: "
          f"{int(np.sum(coordination < 3))}")
    if region is not None:
        lo, hi = region
        inner = np.all((packing.centres > lo) & (packing.centres < hi), axis=1)
        if inner.any():
            print(f"               mean {coordination[inner].mean():.3f} over the "
                  f"{int(inner.sum())} grains inside the bulk region")
    overlaps = packing.overlaps()
    print(f"overlaps       {len(overlaps.pairs)} pairs, {len(overlaps.floor_grains)} into the "
          f"floor; deepest {overlaps.max_depth:.3g}")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from bridges.shaking import ShakeSettings, deposit, load_state, save_state, shake_iter

    if (args.phi is None) == (args.amplitude is None):
        raise ValueError("give exactly one of --phi and --amplitude")
    if Path(args.output).suffix.lower() != ".npz":
        raise ValueError(f"the output must be an .npz file, got {args.output}")
    base = ShakeSettings(box=tuple(args.box), settling=args.settling)
    if args.phi is not None:
        amplitude, settings = bridges.settings_for_phi(args.phi, base)
    else:
        amplitude, settings = args.amplitude, base
    output = Path(args.output)
    if output.exists():
        packing, state = load_state(output)
        wanted = {"seed": args.seed, "amplitude": amplitude, "settings": settings}
        mismatched = [key for key, value in wanted.items() if state[key] != value]
        if int((~packing.fixed).sum()) != args.n:
            mismatched.append("n")
        if mismatched:
            raise ValueError(f"{output} holds a run with other {', '.join(mismatched)}: "
                             f"remove it or choose another output")
        done = state["cycle"]
        print(f"resuming {output} at cycle {done}")
    else:
        packing, done = deposit(args.n, args.seed, settings), 0
    if done >= args.cycles:
        print(f"{output} already has {done} cycles")
        return 0
    final = packing
    for cycle, final in shake_iter(packing, amplitude, args.cycles - done, args.seed,
                                   settings, start_cycle=done, every=args.every,
                                   progress=not args.quiet):
        save_state(output, final, cycle=cycle, seed=args.seed, amplitude=amplitude,
                   settings=settings)
    try:
        fraction = f"{final.packing_fraction(margin=3):.4f}"
    except ValueError:  # a bed too shallow for a bulk region
        fraction = "n/a"
    print(f"wrote {output}: {args.cycles} cycles at amplitude {amplitude:.6g}, phi {fraction}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``bridges`` command."""
    parser = argparse.ArgumentParser(
        prog="bridges",
        description="Find and measure bridges in 3D granular packings.",
    )
    parser.add_argument("--version", action="version", version=f"bridges {bridges.__version__}")
    verbs = parser.add_subparsers(dest="verb", metavar="COMMAND")
    info = verbs.add_parser("info", help="summary of a packing file (.npz or .csv)")
    info.add_argument("file", help="packing file, .npz or .csv (x, y, z, r)")
    info.add_argument("--tol", type=float, default=DEFAULT_INFO_TOL,
                      help=f"relative contact gap tolerance (default {DEFAULT_INFO_TOL})")
    info.add_argument("--margin", type=float, default=3.0,
                      help="bulk region margin in mean diameters for phi (default 3)")
    info.set_defaults(run=_info)
    sim = verbs.add_parser("simulate", help="shake a packing (hybrid MC); resumes from -o")
    sim.add_argument("--n", type=int, default=1630, help="mobile grains (default 1630)")
    sim.add_argument("--phi", type=float, help="target steady-state packing fraction "
                     "(amplitude and MC settings from the calibration table)")
    sim.add_argument("--amplitude", type=float, help="dilation amplitude A")
    sim.add_argument("--cycles", type=int, required=True, help="total cycles of the run")
    sim.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    sim.add_argument("--box", type=float, nargs=2, default=(10.0, 10.0), metavar=("LX", "LY"),
                     help="lateral periodic box in diameters (default 10 10)")
    sim.add_argument("--settling", choices=("collective", "sequential"), default="collective")
    sim.add_argument("--every", type=int, default=100,
                     help="save the state every this many cycles (default 100)")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.add_argument("-o", "--output", required=True,
                     help="output .npz; if it exists, the run resumes from it")
    sim.set_defaults(run=_simulate)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``bridges`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        return 2
    try:
        return args.run(args)
    except (ValueError, FileNotFoundError) as error:
        print(f"bridges: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
