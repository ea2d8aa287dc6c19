"""The ``bridges`` command line.

    bridges --version
    bridges info FILE [--tol TOL] [--margin M] [--frame K] [--radius R] [--floor Z]
    bridges analyse FILE --tol TOL [--rule R] [-o bridges.csv] [--frame K] [--radius R]
        [--floor Z]
    bridges render PACKING --scene SCENE.toml -o SCAN.tif [--frame K] [--radius R] [--floor Z]
    bridges segment SCAN --voxel-size V -o CENTRES.csv [--radius R] [--origin X Y Z]
        [--mask cylinder] [--grains dark] [--memory 8G] [--workers W]
    bridges simulate [--n N] (--phi PHI | --amplitude A) --cycles C [--seed S] -o OUT.npz
    bridges ensemble (--phi PHI... | --amplitude A...) --runs R --configs K --every E
        [--n N] [--tol T...] [--workers W | --scheduler ADDRESS] -o DIR
    bridges report FILE... --tol T [--rule R] [--voxel-size V] [--frame K|all] [--radius R]
        [--floor Z] -o REPORT.html
    bridges warm [FAMILY...]

A packing FILE is an .npz, a .csv or a LAMMPS / LIGGGHTS text dump (.dump, .lammpstrj, either
optionally .gz, or any file whose first line is ITEM: TIMESTEP); --frame, --radius and --floor
apply to dumps only. Run ``bridges warm`` once after installing: it compiles the numba kernels
that the first command would otherwise compile (tens of seconds, once per machine; see
:mod:`bridges.warm`).
"""

from __future__ import annotations

import argparse
import os
import sys
import zipfile
from pathlib import Path

import numpy as np

import bridges
from bridges import _lammps, warm
from bridges import _validate as check
from bridges._format import value_with_error
from bridges._io import check_outputs, output_lock

DEFAULT_INFO_TOL = 0.01
# The names of bridges._supports.RULES and bridges._descriptors.AXES, spelt out so that
# building the parser does not load the numba kernels those modules import (checked equal
# by tests/test_first_run.py).
RULE_NAMES = ("lowest-centroid", "lowest-separation")
AXIS_NAMES = ("chain", "member-triangles", "pca")
# Scans that bridges.read_volume reads without --dtype/--shape (a directory of slices too).
SELF_DESCRIBING_SCANS = (".tif", ".tiff", ".npy")
PACKING_HELP = ("packing file: .npz, .csv (x, y, z, r) or a LAMMPS / LIGGGHTS dump (.dump, "
                ".lammpstrj, optionally .gz)")
DUMP_OPTIONS = ("frame", "radius", "floor")


def _read_by(path) -> list[Path]:
    """What reading the packing or scan ``path`` reads: it, a slice directory's files (see
    :func:`bridges._io.check_outputs`) and a scan's geometry sidecar."""
    return [Path(path), bridges.imaging.geometry_path(path)]


def _dump_options(args: argparse.Namespace) -> dict:
    """The dump options given on the command line (absent ones are the reader's defaults)."""
    return {name: getattr(args, name) for name in DUMP_OPTIONS if hasattr(args, name)}


def _flags(options) -> str:
    return ", ".join(f"--{name}" for name in options)


def _read_packing(path, args: argparse.Namespace):
    """One packing from a file, and for a dump the frame it is (else None)."""
    options = _dump_options(args)
    if not _lammps.is_dump(path):
        if options:
            raise ValueError(f"{_flags(options)}: for LAMMPS dumps only, and {path} is not one "
                             f"(.dump, .lammpstrj, optionally .gz, or a file starting with "
                             f"ITEM: TIMESTEP)")
        return bridges.load(path), None
    if options.get("frame") == _lammps.FRAME_ALL:
        raise ValueError(f"--frame all gives one packing per frame, and `bridges {args.verb}` "
                         f"takes one: give a frame index (default -1, the last), or use "
                         f"`bridges report`, which takes every frame as a configuration")
    from bridges._packing import _dump_frames

    ((packing, frame),) = _dump_frames(path, **options)
    units = f"; LAMMPS units {frame.units}" if frame.units else ""
    return packing, f"{frame.describe()} of a LAMMPS dump; lengths in the file's unit{units}"


def _info(args: argparse.Namespace) -> int:
    check.tol(args.tol)
    check.non_negative(args.margin, "--margin")
    packing, frame = _read_packing(args.file, args)
    n = len(packing)
    print(f"file           {args.file}")
    if frame is not None:
        print(f"dump           {frame}")
    print(f"grains         {n}  (fixed: {int(packing.fixed.sum())})")
    if n:
        radii = packing.radii
        print(f"radius         mean {radii.mean():.6g}, min {radii.min():.6g}, "
              f"max {radii.max():.6g}")
    print(f"box            {'none (not periodic)' if packing.box is None else packing.box}")
    print(f"floor          {'none' if packing.floor is None else packing.floor}")
    if any(packing.origin):
        print(f"origin         {packing.origin} (the centres are relative to it)")
    if n == 0:
        return 0
    try:
        region = packing.analysis_region(args.margin)
        fraction = f"{packing.packing_fraction(region=region):.4f}"
    except ValueError as error:
        region, fraction = None, f"n/a ({error})"
    print(f"phi            {fraction}  (bulk region, margin {args.margin} mean diameters)")
    coordination = bridges.contact_network(packing, tol=args.tol).coordination()
    print(f"coordination   mean {coordination.mean():.3f} at tol {args.tol} "
          f"(gap < tol * (r_i + r_j)); grains with < 3 contacts: "
          f"{int(np.sum(coordination < 3))}")
    if region is not None:
        lo, hi = region
        inner = np.all((packing.centres > lo) & (packing.centres < hi), axis=1)
        if inner.any():
            print(f"               mean {coordination[inner].mean():.3f} over the "
                  f"{int(inner.sum())} grains inside the bulk region")
    overlaps = bridges.overlaps(packing)
    print(f"overlaps       {len(overlaps.pairs)} pairs, {len(overlaps.floor_grains)} into the "
          f"floor; deepest {overlaps.max_depth:.3g}")
    return 0


def _analyse(args: argparse.Namespace) -> int:
    check.tol(args.tol)
    if args.output is not None:
        check_outputs([args.output], _read_by(args.file))
    packing, frame = _read_packing(args.file, args)
    bridge_set = bridges.find_bridges(packing, tol=args.tol, rule=args.rule, axis=args.axis)
    print(f"file           {args.file}")
    if frame is not None:
        print(f"dump           {frame}")
    print(f"contact rule   gap < {args.tol} * (r_i + r_j); triplet rule {args.rule}; "
          f"axis {args.axis}")
    for name, value in bridge_set.summary().items():
        shown = f"{value:.4f}" if isinstance(value, float) else str(value)
        print(f"{name:<28} {shown}")
    sizes = bridge_set.sizes
    if len(sizes):
        counts = np.bincount(sizes)
        linear = np.bincount(sizes[bridge_set.linear], minlength=len(counts))
        shown = ", ".join(f"{n}: {counts[n]} ({linear[n]} linear)"
                          for n in range(2, min(len(counts), 13)) if counts[n])
        print(f"{'bridges by size':<28} {shown}{' ...' if len(counts) > 13 else ''}")
    if args.output:
        bridge_set.table().to_csv(args.output)
        print(f"table          {len(bridge_set)} rows -> {args.output}")
    return 0


def _render(args: argparse.Namespace) -> int:
    check_outputs([args.output, bridges.imaging.geometry_path(args.output)],
                  [*_read_by(args.packing), args.scene])
    packing, _ = _read_packing(args.packing, args)
    scene = bridges.Scene.from_toml(args.scene)
    origin, _ = scene.grid(packing.centres, packing.radii)
    if Path(args.output).suffix.lower() == ".npy":  # slab by slab, never held whole
        volume = bridges.imaging.render_to(args.output, packing, scene)
        sidecar = bridges.imaging.geometry_path(args.output)
    else:
        volume = bridges.render(packing, scene)
        sidecar = bridges.imaging.write_scan(args.output, volume, scene.voxel_size, origin)
    print(f"wrote {args.output}: {len(packing)} grains, volume (z, y, x) {volume.shape}, "
          f"voxel {scene.voxel_size:g}, origin (x, y, z) {tuple(float(v) for v in origin)} "
          f"(in {sidecar.name})")
    return 0


def _segment_mask(text: str | None, shape):
    """The ``--mask`` of ``bridges segment``: None, 'cylinder' or a boolean .npy file's array."""
    if text is None or text == "cylinder":
        return text
    if Path(text).suffix.lower() != ".npy":
        raise ValueError(f"--mask must be 'cylinder' or a boolean .npy file, got {text}")
    mask = np.load(text, allow_pickle=False)
    if mask.dtype != bool or mask.shape != tuple(shape):
        raise ValueError(f"--mask {text}: a boolean array of the scan's shape {tuple(shape)} "
                         f"needed, got {mask.dtype} of shape {mask.shape}")
    return mask


def _segment(args: argparse.Namespace) -> int:
    check.tol(args.tol)
    masks = [] if args.mask in (None, "cylinder") else [args.mask]
    check_outputs([args.output], [*_read_by(args.scan), *masks])
    raw_options = [flag for flag, value in (("--dtype", args.dtype), ("--shape", args.shape),
                                            ("--offset", args.offset)) if value]
    scan = Path(args.scan)
    if raw_options and (scan.is_dir() or scan.suffix.lower() in SELF_DESCRIBING_SCANS):
        # such a scan states its own type and shape: the options would be silently ignored
        raise ValueError(f"{', '.join(raw_options)} describe a raw file, but {args.scan} "
                         f"states its own voxel type and shape: drop them")
    volume = bridges.read_volume(args.scan, dtype=args.dtype, shape=args.shape,
                                 offset=args.offset)
    mask = _segment_mask(args.mask, volume.shape)
    # the command line wins over the geometry stored beside the scan
    stored = bridges.imaging.read_geometry(args.scan) or {}
    voxel_size = args.voxel_size if args.voxel_size is not None else stored.get("voxel_size")
    origin = args.origin if args.origin is not None else stored.get("origin", (0.0, 0.0, 0.0))
    if voxel_size is None:
        raise ValueError(f"{args.scan}: give --voxel-size (no "
                         f"{bridges.imaging.geometry_path(args.scan).name} beside the scan)")
    from bridges import ensemble

    # A scan larger than --memory is segmented block-wise, the blocks on --workers processes.
    with ensemble.executor(workers=args.workers) as pool:
        result = bridges.segment_grains(volume, voxel_size, args.radius, origin=origin,
                                        mask=mask, grains=args.grains,
                                        denoise=args.denoise, markers=args.markers,
                                        refine=args.refine, memory_limit=args.memory,
                                        executor=pool, progress=not args.quiet)
    result.packing.save(args.output)
    n_contacts = len(result.contacts(tol=args.tol))
    edges = "the volume's faces" if mask is None else "the volume's faces or the mask"
    print(f"wrote {args.output}: {len(result)} grains ({int(result.cut.sum())} cut by "
          f"{edges}), edge width {result.blur:.3g} voxels")
    print(f"contacts       {n_contacts} at tol {args.tol} (fitted spheres); "
          f"{len(result.label_adjacency())} by label adjacency")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from bridges.shaking import ShakeSettings

    check.seed(args.seed)
    check.count(args.cycles, "--cycles", maximum=check.MAX_CYCLES)
    check.count(args.n, "--n", minimum=1, maximum=check.MAX_GRAINS)
    check.count(args.every, "--every", minimum=1)

    _check_target(args)
    if Path(args.output).suffix.lower() != ".npz":
        raise ValueError(f"the output must be an .npz file, got {args.output}")
    check_outputs([args.output], [])  # it reads only the state it resumes from, -o itself
    base = ShakeSettings(box=tuple(args.box), settling=args.settling)
    if args.phi is not None:
        amplitude, settings = bridges.settings_for_phi(args.phi, base)
    else:
        amplitude, settings = args.amplitude, base
    output = Path(args.output)
    # the run resumes from -o and saves to it: a second run on the same file would lose one
    with output_lock(output):
        return _shake_to(output, args, amplitude, settings)


def _shake_to(output: Path, args: argparse.Namespace, amplitude: float, settings) -> int:
    """The body of ``simulate``: resume from (or deposit) and shake, saving to ``output``."""
    from bridges.shaking import deposit, load_state, save_state, shake_iter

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


def _ensemble(args: argparse.Namespace) -> int:
    import json

    from bridges import ensemble
    from bridges._io import atomic_write

    _check_target(args)
    # the summary's bootstrap comes last: its count is checked before the runs
    check.count(args.boot, "--boot", minimum=2, maximum=check.MAX_REPLICATES)
    output = Path(args.output)
    cache = args.cache if args.cache is not None else ensemble.default_cache()
    # the files already in -o are read (the manifest) and rewritten: none may lead into the
    # cache
    if output.is_dir():
        check_outputs([entry for entry in output.iterdir() if not entry.is_dir()], [cache])
    # what makes two ensembles the same: a directory holds the outputs of one of them only
    manifest = {"bridges ensemble": 1, "phi": args.phi, "amplitude": args.amplitude,
                "runs": args.runs, "configs": args.configs, "every": args.every,
                "equilibrate": args.equilibrate, "n": args.n, "box": list(args.box),
                "settling": args.settling, "seed": args.seed, "tol": args.tol,
                "rule": args.rule, "axis": args.axis}
    manifest_path = output / "ensemble.json"
    if manifest_path.is_file():
        stored = json.loads(manifest_path.read_text(encoding="utf-8"))
        differing = sorted(key for key in manifest.keys() | stored.keys()
                           if manifest.get(key) != stored.get(key))
        if differing:
            raise ValueError(f"{output} holds another ensemble (different "
                             f"{', '.join(differing)}): choose another -o or remove it")
    elif output.is_dir() and any(output.iterdir()):
        raise ValueError(f"{output} is not empty and holds no ensemble.json: choose another -o")
    parameters = {"amplitude" if args.phi is None else "phi": args.amplitude or args.phi,
                  "runs": args.runs, "configs": args.configs, "every": args.every,
                  "equilibrate": args.equilibrate, "n": args.n, "seed": args.seed,
                  "settings": bridges.ShakeSettings(box=tuple(args.box),
                                                    settling=args.settling)}
    # every parameter is checked (phi within the calibration...) before any output is
    # written or any worker started
    ensemble.validate(**parameters)
    for tol in args.tol:
        if not np.isfinite(tol) or tol < 0:
            raise ValueError(f"--tol must be finite and >= 0, got {tol}")
    # the workers (or the scheduler) first: a bad count or an unreachable scheduler leaves
    # no output behind
    with ensemble.executor(workers=args.workers, scheduler=args.scheduler) as pool:
        output.mkdir(parents=True, exist_ok=True)
        # a second ensemble writing the same -o meanwhile would replace this one's files
        with output_lock(output):
            with atomic_write(manifest_path, "w") as handle:
                json.dump(manifest, handle, indent=1)
            runs = ensemble.run(**parameters, executor=pool, cache=cache,
                                progress=not args.quiet)
            analysed = [ensemble.analyse(runs, tol=tol, rule=args.rule, axis=args.axis,
                                         executor=pool, cache=cache, progress=not args.quiet)
                        for tol in args.tol]
            _summarise_ensemble(args, output, runs, analysed)
    return 0


def _summarise_ensemble(args: argparse.Namespace, output: Path, runs, analysed) -> None:
    """Write the pooled tables and summaries of ``ensemble`` into ``output``, and print them."""
    from bridges._io import atomic_write

    label = runs.conditions[0].label
    print(f"ensemble       {len(runs.conditions)} {label} x {args.runs} runs x {args.configs} "
          f"configurations, {args.n} grains, every {args.every} cycles after "
          f"{runs.equilibrate}; segments: {runs.computed} computed, {runs.cached} cached")
    for tables in analysed:
        written = tables.to_csv(output)
        rows = tables.summary(n_boot=args.boot, seed=args.seed)
        summary_path = output / f"summary_tol{tables.tol!r}_{tables.rule}.csv"
        keys = [key for key in rows[0] if not key.endswith("_note")]
        with atomic_write(summary_path, "w") as handle:
            handle.write(",".join(keys) + "\n")
            handle.writelines(",".join(str(row[key]) for key in keys) + "\n" for row in rows)
        print(f"tol {tables.tol:g}, {tables.rule}: tables {tables.computed} computed, "
              f"{tables.cached} cached -> {len(written)} CSV files and {summary_path.name}")
        print(f"{label:>9} {'configs':>7} {'bridges':>7} {'phi (bulk)':>17} {'Z':>15} "
              f"{'in bridges':>15} {'alpha n=2..10':>15} {'tau n>=7':>13} {'nu':>13}")
        for row in rows:
            print(f"{row['value']:>9g} {row['configurations']:>7} {row['bridges']:>7} "
                  f"{value_with_error(row['phi'], row['phi_err']):>17} "
                  f"{value_with_error(row['z'], row['z_err']):>15} "
                  f"{value_with_error(row['fraction'], row['fraction_err']):>15} "
                  f"{value_with_error(row['alpha'], row['alpha_err']):>15} "
                  f"{value_with_error(row['tau'], row['tau_err']):>13} "
                  f"{value_with_error(row['nu'], row['nu_err']):>13}")
            for key in (k for k in row if k.endswith("_note")):
                print(f"{'':>9} {key[:-5]}: {row[key]}")
    print(f"errors: standard error of the mean over configurations (phi, Z, fraction), "
          f"bootstrap over configurations ({args.boot} replicates) for alpha, tau, nu "
          f"(bridges.recipe)")


def _report(args: argparse.Namespace) -> int:
    from bridges.reports import packing_report

    check_outputs([args.output], [path for file in args.files for path in _read_by(file)])
    options = _dump_options(args)
    if options and not any(_lammps.is_dump(path) for path in args.files):
        raise ValueError(f"{_flags(options)}: for LAMMPS dumps only, and no FILE is one")
    report = packing_report(args.files, args.output, tol=args.tol, rule=args.rule,
                            voxel_size=args.voxel_size, n_boot=args.boot, seed=args.seed,
                            dump_options=options)
    frames = ("" if report.configurations == report.files
              else f" ({report.configurations} configurations)")
    print(f"wrote {report.path}: {report.files} file(s){frames}, {report.bridges} bridges at "
          f"tol {args.tol:g} ({args.rule})")
    if report.bridges == 0:
        print("no bridges found: the report says so, nothing to fit")
    for line in report.fits.values():
        print(f"  {line}")
    return 0


def _warm(args: argparse.Namespace) -> int:
    warm.compile_kernels(args.families or tuple(warm.FAMILIES))
    return 0


def _shaking_arguments(parser: argparse.ArgumentParser, *, seed_help: str,
                       several: bool) -> None:
    """The options of the shaking simulation that ``simulate`` and ``ensemble`` share;
    ``several``: ``--phi``/``--amplitude`` take one value or several (one per condition)."""
    nargs, plural = ("+", "s") if several else (None, "")
    parser.add_argument("--phi", type=float, nargs=nargs,
                        help=f"target steady-state packing fraction{plural} (amplitude and MC "
                             "settings from the calibration table)")
    parser.add_argument("--amplitude", type=float, nargs=nargs,
                        help=f"dilation amplitude{plural} A")
    parser.add_argument("--n", type=int, default=1630,
                        help=f"mobile grains (default 1630, at most {check.MAX_GRAINS})")
    parser.add_argument("--seed", type=int, default=0, help=seed_help)
    parser.add_argument("--box", type=float, nargs=2, default=(10.0, 10.0),
                        metavar=("LX", "LY"), help="lateral periodic box in diameters "
                        "(default 10 10)")
    parser.add_argument("--settling", choices=("collective", "sequential"),
                        default="collective")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def _check_target(args: argparse.Namespace) -> None:
    if (args.phi is None) == (args.amplitude is None):
        raise ValueError("give exactly one of --phi and --amplitude")


def _frame_argument(text: str):
    if text == _lammps.FRAME_ALL:
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a frame index or 'all', got {text!r}") from None


def _floor_argument(text: str):
    lowered = text.strip().lower()
    if lowered == "auto":
        return "auto"
    if lowered == "none":
        return None
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a height, 'none' or 'auto', got {text!r}")
    return value


def _radius_argument(text: str):
    try:
        if ":" not in text:
            value = float(text)
            if np.isfinite(value) and value > 0:
                return value
        else:
            pairs = [part.split(":") for part in text.split(",")]
            radii = {int(kind): float(radius) for kind, radius in pairs}
            if all(np.isfinite(r) and r > 0 for r in radii.values()):
                return radii
    except ValueError:
        pass
    raise argparse.ArgumentTypeError(f"expected a positive radius (0.5) or radii by atom type "
                                     f"(1:0.5,2:0.75), got {text!r}")


def _dump_arguments(parser: argparse.ArgumentParser, *, several: bool) -> None:
    """``--frame``, ``--radius`` and ``--floor``: how to read a LAMMPS / LIGGGHTS dump;
    ``several``: ``--frame all`` is allowed (every frame a configuration)."""
    group = parser.add_argument_group(
        "LAMMPS / LIGGGHTS dumps", "how to read a text dump (lengths stay in the file's "
        "unit; grains in id order); not for .npz or .csv")
    # SUPPRESS: an option not given is absent, and the reader's default applies
    group.add_argument("--frame", type=_frame_argument, default=argparse.SUPPRESS,
                       metavar="K" + ("|all" if several else ""),
                       help="frame to read: index from 0, negative from the end (default "
                            "-1, the last)" + ("; 'all': every frame, each an independent "
                                               "configuration" if several else ""))
    group.add_argument("--radius", type=_radius_argument, default=argparse.SUPPRESS,
                       metavar="R",
                       help="grain radius in the file's unit, or radii by atom type "
                            "(1:0.5,2:0.75); overrides the dump's radius or diameter column, "
                            "required without one (dump atom)")
    group.add_argument("--floor", type=_floor_argument, default=argparse.SUPPRESS,
                       metavar="Z",
                       help="floor height, or 'none' (default 'auto': the box's lower z when "
                            "z is not periodic and its lower bound is fixed, f or m)")


def _verb(verbs, name: str, run, help: str, *, output: str | None = None,
          aliases: tuple[str, ...] = ()) -> argparse.ArgumentParser:
    """A subcommand that calls ``run(args)``; with ``output`` (its help), a required
    ``-o/--output``."""
    verb = verbs.add_parser(name, help=help, aliases=list(aliases))
    verb.set_defaults(run=run)
    if output is not None:
        verb.add_argument("-o", "--output", required=True, help=output)
    return verb


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``bridges`` command."""
    parser = argparse.ArgumentParser(
        prog="bridges",
        description="Find and measure bridges in 3D granular packings.",
        epilog="After installing, run `bridges warm` once: the first command otherwise "
               "compiles the numba kernels it needs (tens of seconds).",
    )
    parser.add_argument("--version", action="version", version=f"bridges {bridges.__version__}")
    verbs = parser.add_subparsers(dest="verb", metavar="COMMAND")
    info = _verb(verbs, "info", _info, "summary of a packing file (.npz, .csv or a LAMMPS dump)")
    info.add_argument("file", help=PACKING_HELP)
    info.add_argument("--tol", type=float, default=DEFAULT_INFO_TOL,
                      help=f"relative contact gap tolerance (default {DEFAULT_INFO_TOL})")
    info.add_argument("--margin", type=float, default=3.0,
                      help="bulk region margin in mean diameters for phi (default 3)")
    _dump_arguments(info, several=False)
    analyse = _verb(verbs, "analyse", _analyse,
                    "find the bridges of a packing, print counts, write a table",
                    aliases=("analyze",))
    analyse.add_argument("file", help=PACKING_HELP)
    analyse.add_argument("--tol", type=float, required=True,
                         help="relative contact gap tolerance (required: it sets Z)")
    analyse.add_argument("--rule", choices=RULE_NAMES,
                         default="lowest-centroid", help="stabilising-triplet rule")
    analyse.add_argument("--axis", choices=AXIS_NAMES, default="chain",
                         help="main-axis construction for theta")
    analyse.add_argument("-o", "--output", help="write the bridge table as CSV")
    _dump_arguments(analyse, several=False)
    render = _verb(verbs, "render", _render, "synthetic tomogram of a packing (TIFF or .npy)",
                   output="volume to write, .tif or .npy")
    render.add_argument("packing", help=PACKING_HELP)
    render.add_argument("--scene", required=True, help="scene file (TOML): grid and effects")
    _dump_arguments(render, several=False)

    segment = _verb(verbs, "segment", _segment, "grain centres and radii from a tomogram",
                    output="packing to write, .csv (x, y, z, r) or .npz")
    segment.add_argument("scan", help="TIFF stack, directory of TIFF slices, .npy or raw file")
    segment.add_argument("--voxel-size", type=float, default=None,
                         help="voxel edge length (default: from SCAN.geometry.json, which "
                              "`bridges render` writes)")
    segment.add_argument("--radius", type=float, default=None,
                         help="expected grain radius (default: estimated from the image)")
    segment.add_argument("--origin", type=float, nargs=3, default=None,
                         metavar=("X", "Y", "Z"),
                         help="position of voxel (0, 0, 0) (default: from SCAN.geometry.json, "
                              "else 0 0 0)")
    segment.add_argument("--dtype", default=None, help="raw files: voxel type, e.g. '<u2'")
    segment.add_argument("--shape", type=int, nargs=3, default=None,
                         metavar=("NZ", "NY", "NX"), help="raw files: volume shape")
    segment.add_argument("--offset", type=int, default=0, help="raw files: header bytes")
    segment.add_argument("--denoise", default="reconstruction",
                         help="median, gaussian, opening, reconstruction (default) or none")
    segment.add_argument("--markers", default="h-maxima", help="h-maxima (default) or peaks")
    segment.add_argument("--refine", default="fit", help="fit (default) or centroid")
    segment.add_argument("--mask", default=None, metavar="MASK",
                         help="field of view: 'cylinder' (the reconstruction's, about the z "
                              "axis, found from the scan) or a boolean .npy of the scan's "
                              "shape; voxels outside are no evidence (default: all voxels)")
    segment.add_argument("--grains", default="bright", choices=("bright", "dark"),
                         help="grains brighter than the void (default) or darker")
    segment.add_argument("--tol", type=float, default=0.02,
                         help="relative contact gap tolerance for the summary (default 0.02)")
    segment.add_argument("--memory", default=None, metavar="SIZE",
                         help="memory the segmentation may use, e.g. 8G or 512MiB (default: "
                              "half the machine's); a larger scan is segmented block-wise")
    segment.add_argument("--workers", type=int, default=None,
                         help="processes segmenting blocks at once, sharing --memory "
                              "(default: every core)")
    segment.add_argument("--quiet", action="store_true", help="no progress bar over the blocks")
    sim = _verb(verbs, "simulate", _simulate, "shake a packing (hybrid MC); resumes from -o",
                output="output .npz; if it exists, the run resumes from it")
    sim.add_argument("--cycles", type=int, required=True,
                     help=f"total cycles of the run (at most {check.MAX_CYCLES})")
    _shaking_arguments(sim, seed_help="random seed (default 0)", several=False)
    sim.add_argument("--every", type=int, default=100,
                     help="save the state every this many cycles (default 100)")
    ens = _verb(verbs, "ensemble", _ensemble, "many seeded runs, cached and resumable, "
                "analysed and pooled; on local cores or a dask cluster",
                output="output directory: pooled tables (CSV), summary; rerun to resume")
    ens.add_argument("--runs", type=int, required=True,
                     help=f"independent runs per condition (the states stored, conditions x "
                          f"runs x (equilibrate / every + configs), at most "
                          f"{check.MAX_CONFIGURATIONS})")
    ens.add_argument("--configs", type=int, required=True, help="configurations per run")
    ens.add_argument("--every", type=int, required=True,
                     help=f"cycles between configurations (and equilibration checkpoints); "
                          f"equilibrate + (configs - 1) x every at most {check.MAX_CYCLES}")
    ens.add_argument("--equilibrate", type=int, default=None,
                     help="cycles before the first configuration (default --every)")
    _shaking_arguments(ens, seed_help="root seed (default 0)", several=True)
    ens.add_argument("--tol", type=float, nargs="+", default=[1e-3],
                     help="relative contact gap tolerances of the analysis (default 0.001)")
    ens.add_argument("--rule", choices=RULE_NAMES, default="lowest-centroid",
                     help="stabilising-triplet rule")
    ens.add_argument("--axis", choices=AXIS_NAMES, default="chain",
                     help="main-axis construction for theta")
    where = ens.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None,
                       help="local worker processes (default: every core; 1: this process)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the workers of a dask scheduler, e.g. tcp://host:8786")
    ens.add_argument("--cache", default=None,
                     help="cache directory (default build/cache/ensemble of the project)")
    ens.add_argument("--boot", type=int, default=1000,
                     help=f"bootstrap replicates of the summary's error bars (default 1000, "
                          f"at most {check.MAX_REPLICATES})")
    rep = _verb(verbs, "report", _report, "the paper's figures and fits on your packings or "
                "scans, pooled: one self-contained HTML file", output="the report, .html")
    rep.add_argument("files", nargs="+", metavar="FILE",
                     help="packings (.csv, .npz, LAMMPS / LIGGGHTS dumps) or scans (.tif, "
                          ".npy, directory of TIFF slices; segmented), each an independent "
                          "configuration (a dump read with --frame all: each of its frames)")
    rep.add_argument("--tol", type=float, required=True,
                     help="relative contact gap tolerance (required: it sets Z)")
    rep.add_argument("--rule", choices=sorted(RULE_NAMES), default="lowest-centroid",
                     help="stabilising-triplet rule")
    rep.add_argument("--voxel-size", type=float, default=None,
                     help="voxel size of the scans (default: SCAN.geometry.json)")
    rep.add_argument("--boot", type=int, default=500,
                     help=f"bootstrap replicates over the configurations (default 500, at "
                          f"most {check.MAX_REPLICATES})")
    rep.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    _dump_arguments(rep, several=True)
    warm.add_arguments(_verb(verbs, "warm", _warm, "compile the numba kernels ahead of their "
                             "first use (once, after installing: minutes)"))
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
    except KeyboardInterrupt:
        # Outputs are written atomically and runs resume: nothing to clean up, no traceback.
        print("bridges: interrupted", file=sys.stderr)
        return 130
    except (TypeError, ValueError, OSError, EOFError, MemoryError, zipfile.BadZipFile) as error:
        print(f"bridges: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except Exception as error:  # a failure of a library underneath: still one line
        if os.environ.get("BRIDGES_DEBUG"):
            raise
        print(f"bridges: error: {type(error).__name__}: {_one_line(error)} (set BRIDGES_DEBUG=1 "
              f"for the traceback)", file=sys.stderr)
        return 2


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    if isinstance(error, OSError) and error.filename and str(error.filename) not in text:
        text = f"{error.filename}: {text}"
    return text


if __name__ == "__main__":
    sys.exit(main())
