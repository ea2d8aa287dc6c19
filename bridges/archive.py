"""Ensembles kept as data: the sampled configurations of :func:`bridges.ensemble.run`,
written to a directory that can be committed, shared and read back without shaking anything.

The ensemble's cache (``build/cache/ensemble``) is a working copy: it is keyed by the
source of the code, lost with the machine and holds every checkpoint. An archive is the
record: one folder per condition, one compressed ``.npz`` per run (its configurations in
float64, so that they can be re-analysed at any tolerance or rule), a ``condition.json``
with every setting, and a ``README.md`` written from them. Runs are added as they finish,
so that a long ensemble is committed piece by piece and resumed on another machine with
``runs=`` set to the runs the archive does not hold yet (:func:`missing_runs`). The runs of
an ensemble shaken with ``record_supports`` keep their recorded supports too, and are read
back as :class:`bridges.shaking.SettledPacking`.

Examples
--------
>>> import tempfile, bridges as br
>>> runs = br.ensemble.run(amplitude=0.05, runs=2, configs=2, every=2, n=40,
...                        settings=br.ShakeSettings(box=(4.0, 4.0)),
...                        executor=br.ensemble.SerialExecutor(), cache=None)
>>> directory = tempfile.mkdtemp()
>>> _ = br.archive.write(runs, directory)
>>> again = br.archive.read(directory, amplitude=0.05)
>>> [(c.run, c.index, c.cycle) for c in again]
[(0, 0, 2), (0, 1, 4), (1, 0, 2), (1, 1, 4)]
>>> bool((again.configurations[3].packing().centres
...       == runs.configurations[3].packing().centres).all())
True
"""

from __future__ import annotations

import functools
import json
import os
import re
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from bridges import ensemble, recipe
from bridges._executors import resolve
from bridges._io import atomic_write
from bridges._packing import Packing
from bridges.shaking import SettledPacking, ShakeSettings

__all__ = ["grow", "missing_runs", "read", "write"]

_FORMAT = 1
_RUN_FILE = re.compile(r"run(\d{3,})\.npz")
# the fields of condition.json that every run of a folder must share
_ENSEMBLE_FIELDS = ("n", "configs", "every", "equilibrate", "seed", "polydispersity")
_SHARED = ("format", "label", "value", "amplitude", "settings", *_ENSEMBLE_FIELDS)


def folder_name(label: str, value: float) -> str:
    """The folder of one condition, e.g. ``phi_0.58`` or ``amplitude_0.05``."""
    return f"{label}_{value:g}"


def _record(condition: ensemble.Condition, **shaking) -> dict:
    """The facts two runs of one folder must share: the condition and the ensemble's
    ``n``, ``configs``, ``every``, ``equilibrate``, ``seed`` and ``polydispersity``."""
    return {"format": _FORMAT, "label": condition.label, "value": condition.value,
            "amplitude": condition.amplitude, "settings": asdict(condition.settings),
            **{k: shaking[k] for k in _ENSEMBLE_FIELDS}}


def _condition_record(runs: ensemble.Ensemble, condition: ensemble.Condition) -> dict:
    return _record(condition, **{k: getattr(runs, k) for k in _ENSEMBLE_FIELDS})


def _refuse_other_parameters(folder: Path, record: dict) -> None:
    meta_path = folder / "condition.json"
    if not meta_path.is_file():
        return
    stored = json.loads(meta_path.read_text())
    if not _same(stored, record):
        differ = [k for k in _SHARED if json.dumps(stored.get(k), sort_keys=True)
                  != json.dumps(record[k], sort_keys=True)]
        raise ValueError(f"{folder} holds runs of other parameters than these ({', '.join(differ)}"
                         f" differ: compare its condition.json); write to another directory, "
                         f"or move the folder away to regenerate it")


def _same(stored: dict, record: dict) -> bool:
    # JSON turns tuples into lists: compare both as JSON
    return all(json.dumps(stored.get(k), sort_keys=True) == json.dumps(record[k], sort_keys=True)
               for k in _SHARED)


def write(runs: ensemble.Ensemble, directory: str | os.PathLike, *,
          provenance: dict | None = None) -> list[Path]:
    """Add the runs of an ensemble to an archive (existing runs are left as they are).

    Parameters
    ----------
    runs : bridges.ensemble.Ensemble
        From :func:`bridges.ensemble.run` (with or without a cache).
    directory : path-like
        The archive; a folder per condition is made in it.
    provenance : dict, optional
        JSON-serialisable facts kept in each folder's ``condition.json`` under
        ``provenance`` (for example the commit and command that made the runs); the last
        write's are kept.

    Returns
    -------
    list of Path
        The run files written by this call.

    Raises
    ------
    ValueError
        If a folder already holds runs of other parameters (another seed, n, settings...):
        an archive never mixes ensembles.
    """
    if not isinstance(runs, ensemble.Ensemble):
        raise TypeError(f"runs must be the Ensemble of bridges.ensemble.run, "
                        f"got {type(runs).__name__}")
    root = Path(directory)
    written = []
    for condition in runs.conditions:
        folder = root / folder_name(condition.label, condition.value)
        record = _condition_record(runs, condition)
        _refuse_other_parameters(folder, record)
        meta_path = folder / "condition.json"
        folder.mkdir(parents=True, exist_ok=True)
        by_run: dict[int, list[ensemble.Configuration]] = {}
        for configuration in runs:
            if configuration.condition == condition:
                by_run.setdefault(configuration.run, []).append(configuration)
        for run, configurations in sorted(by_run.items()):
            path = folder / f"run{run:03d}.npz"
            if path.is_file():
                continue
            packings = [c.packing() for c in configurations]
            first = packings[0]
            # only an ensemble that recorded them has supports: other run files stay as they were
            recorded = ({"supports": np.stack([p.supports for p in packings])}
                        if runs.record_supports else {})
            with atomic_write(path, "wb") as handle:
                np.savez_compressed(
                    handle, format=np.array(_FORMAT),
                    centres=np.stack([p.centres for p in packings]),
                    radii=first.radii, fixed=first.fixed,
                    box=np.array(first.box if first.box is not None else [], dtype=float),
                    floor=np.array([] if first.floor is None else [first.floor], dtype=float),
                    cycles=np.array([c.cycle for c in configurations], dtype=np.int64),
                    seed=np.array(configurations[0].seed, dtype=np.uint64),
                    keys=np.array([c.key for c in configurations]),
                    packing_fraction=np.array([recipe.bulk_packing_fraction(p) for p in packings]),
                    **recorded)
            written.append(path)
        runs_held = sorted(int(m.group(1)) for f in folder.iterdir()
                           if (m := _RUN_FILE.fullmatch(f.name)))
        record["runs"] = runs_held
        if provenance is not None:
            record["provenance"] = provenance
        elif meta_path.is_file():
            record["provenance"] = json.loads(meta_path.read_text()).get("provenance")
        with atomic_write(meta_path, "w") as handle:
            json.dump(record, handle, indent=1)
            handle.write("\n")
        _write_readme(folder, record)
    return written


def _write_readme(folder: Path, record: dict) -> None:
    phi, recorded = [], []
    for run in record["runs"]:
        with np.load(folder / f"run{run:03d}.npz", allow_pickle=False) as archive:
            phi.append(archive["packing_fraction"])
            if "supports" in archive.files:
                recorded.append(run)
    phi = np.array(phi)  # (runs, configs)
    cycles = [record["equilibrate"] + k * record["every"] for k in range(record["configs"])]
    held = len(record["runs"])
    lines = [f"# {record['label']} = {record['value']:g}: {held} run{'s' if held != 1 else ''}",
             "",
             "Written by `bridges.archive.write`; do not edit by hand. Each `runNNN.npz` holds",
             "the run's sampled configurations (`centres` of shape (configs, N, 3), float64;",
             "`radii`, `fixed` base grains, `box`, `floor`, the `cycles` they were sampled at,",
             "the run's `seed` and `packing_fraction` of each configuration, bulk slab, margin",
             f"{recipe.PHI_MARGIN:g} d). Read them with `bridges.archive.read(directory, "
             f"{record['label']}={record['value']:g})`.",
             "",
             f"- grains: {record['n']} mobile, polydispersity {record['polydispersity']:g}",
             f"- amplitude: {record['amplitude']:.6g}",
             f"- cycles: {record['equilibrate']} of equilibration from a fresh deposit, then "
             f"{record['configs']} configurations {record['every']} cycles apart "
             f"(at cycles {', '.join(map(str, cycles))})",
             f"- seeds: run r is seeded by SeedSequence({record['seed']}, spawn_key=(digest "
             f"of '{record['label']}={record['value']!r}', r)); each file holds its seed",
             f"- runs held: {_ranges(record['runs'])}"]
    if recorded:
        lines.append(f"- runs with the supports the settling recorded (`supports`, (configs, N, "
                     f"3) int64, bridges.shaking.SettledPacking): {_ranges(recorded)}")
    if phi.size and np.isfinite(phi).all():
        errors = (phi.std(axis=0, ddof=1) / np.sqrt(len(phi)) if len(phi) > 1
                  else np.full(phi.shape[1], np.nan))
        per_config = ", ".join(recipe.format_value(m, e, digits=1)
                               for m, e in zip(phi.mean(axis=0), errors, strict=True))
        lines.append(f"- measured φ per sampled cycle (mean ± s.e. over runs): {per_config}")
    lines.append(f"- settings: `{json.dumps(record['settings'], sort_keys=True)}`")
    for key, value in (record.get("provenance") or {}).items():
        lines.append(f"- {key}: {value}")
    with atomic_write(folder / "README.md", "w") as handle:
        handle.write("\n".join(lines) + "\n")


def _ranges(values: list[int]) -> str:
    """``[0, 1, 2, 5]`` -> ``"0-2, 5"``."""
    parts, start = [], None
    for k, value in enumerate(values):
        if start is None:
            start = value
        if k + 1 == len(values) or values[k + 1] != value + 1:
            parts.append(f"{start}" if start == value else f"{start}-{value}")
            start = None
    return ", ".join(parts) or "none"


def _condition_folders(directory, phi, amplitude) -> list[Path]:
    if (phi is None) == (amplitude is None):
        raise ValueError("give exactly one of phi and amplitude")
    label, values = ("phi", phi) if phi is not None else ("amplitude", amplitude)
    return [Path(directory) / folder_name(label, float(value))
            for value in np.atleast_1d(np.asarray(values, dtype=float)).tolist()]


def _run_packing(path: Path, index: int) -> Packing:
    with np.load(path, allow_pickle=False) as archive:
        box, floor = archive["box"], archive["floor"]
        geometry = {"box": None if box.size == 0 else tuple(box),
                    "floor": None if floor.size == 0 else float(floor[0]),
                    "fixed": archive["fixed"]}
        if "supports" in archive.files:
            return SettledPacking(archive["centres"][index], archive["radii"], **geometry,
                                  supports=archive["supports"][index])
        return Packing(archive["centres"][index], archive["radii"], **geometry)


def _meta(folder: Path) -> dict:
    meta_path = folder / "condition.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"no archived condition at {folder}")
    meta = json.loads(meta_path.read_text())
    if meta.get("format") != _FORMAT:
        raise ValueError(f"{meta_path}: unknown archive format {meta.get('format')!r}")
    return meta


def _read_condition(folder: Path, meta: dict, runs, missing: str
                    ) -> tuple[ensemble.Condition, list, int, bool]:
    held = meta["runs"]
    chosen = held if runs is None else [int(r) for r in runs]
    if absent := sorted(set(chosen) - set(held)):
        if missing == "raise":
            raise ValueError(f"{folder} does not hold runs {absent}")
        chosen = [r for r in chosen if r in set(held)]
    settings = ShakeSettings(**{k: tuple(v) if isinstance(v, list) else v
                                for k, v in meta["settings"].items()})
    condition = ensemble.Condition(meta["label"], meta["value"], meta["amplitude"], settings)
    configurations = []
    recorded = True
    for run in chosen:
        path = folder / f"run{run:03d}.npz"
        with np.load(path, allow_pickle=False) as archive:
            cycles, keys, seed = archive["cycles"], archive["keys"], int(archive["seed"])
            recorded &= "supports" in archive.files
        if len(cycles) != meta["configs"]:
            raise ValueError(f"{path}: holds {len(cycles)} configurations, the archive "
                             f"says {meta['configs']}")
        for index, (cycle, key) in enumerate(zip(cycles.tolist(), keys.tolist(),
                                                 strict=True)):
            configurations.append(ensemble.Configuration(
                condition, run, index, cycle, seed, str(key),
                _source=functools.partial(_run_packing, path, index)))
    return condition, configurations, len(chosen), recorded


def read(directory: str | os.PathLike, *, phi=None, amplitude=None,
         runs: Sequence[int] | None = None, missing: str = "raise") -> ensemble.Ensemble:
    """The ensemble of conditions of an archive, its packings read when asked for.

    Parameters
    ----------
    directory : path-like
        The archive (as given to :func:`write`).
    phi, amplitude : float or sequence of float
        The conditions (exactly one of the two).
    runs : sequence of int, optional
        Only these runs of each condition (default every run the archive holds).
    missing : {"raise", "skip"}
        What a run of ``runs`` that a condition does not hold does: raise, or leave it out
        (an archive still growing, read as it stands).

    Returns
    -------
    bridges.ensemble.Ensemble
        With ``cache=None`` and ``computed == 0``; :func:`bridges.ensemble.analyse` takes it
        (its table cache keys are those of the runs' own states). ``runs`` is the smallest
        count of runs read from a condition; ``record_supports`` says whether every run read
        holds recorded supports (a run that holds them gives
        :class:`bridges.shaking.SettledPacking`).

    Raises
    ------
    FileNotFoundError
        If the archive has no folder for a condition.
    ValueError
        If a run asked for is not in the archive (with ``missing="raise"``) or none is
        (with ``"skip"``), a run file is not of this archive, or the conditions differ in n,
        configurations, spacing, equilibration or seed.
    """
    if missing not in ("raise", "skip"):
        raise ValueError(f"missing must be 'raise' or 'skip', got {missing!r}")
    conditions, configurations, metas, counts = [], [], [], []
    recorded = True
    for folder in _condition_folders(directory, phi, amplitude):
        meta = _meta(folder)
        condition, found, count, held_supports = _read_condition(folder, meta, runs, missing)
        recorded &= held_supports
        if not count:
            raise ValueError(f"{folder} holds none of the runs asked for")
        conditions.append(condition)
        configurations.extend(found)
        metas.append(meta)
        counts.append(count)
    shape = ("n", "configs", "every", "equilibrate", "seed", "polydispersity")
    if any(m[k] != metas[0][k] for m in metas for k in shape):
        raise ValueError(f"the conditions were run with different {', '.join(shape)}: read "
                         f"them one at a time")
    first = metas[0]
    return ensemble.Ensemble(tuple(conditions), tuple(configurations), first["n"], min(counts),
                             first["configs"], first["every"], first["equilibrate"],
                             first["seed"], 0, len(configurations), None,
                             first["polydispersity"], record_supports=recorded)


def missing_runs(directory: str | os.PathLike, runs: int, *, phi: float | None = None,
                 amplitude: float | None = None) -> list[int]:
    """The run indices below ``runs`` that the archive does not hold for a condition."""
    [folder] = _condition_folders(directory, phi, amplitude)
    meta_path = folder / "condition.json"
    held = set(json.loads(meta_path.read_text())["runs"]) if meta_path.is_file() else set()
    return [r for r in range(int(runs)) if r not in held]


def grow(directory: str | os.PathLike, *, phi: Sequence[float], runs: int, configs: int,
         every: int, equilibrate: int, n: int, settings: ShakeSettings | None = None,
         seed: int = 0, polydispersity: float = 0.0, executor=None, cache=True,
         batch: int = 2, provenance: dict | None = None, progress: bool = False) -> int:
    """Shake the runs an archive does not hold yet, writing each batch as it finishes.

    The conditions take turns, ``batch`` runs at a time, so that an interrupted ensemble
    has about as many runs of every condition; a killed call loses only the batch in
    flight (and less with a cache: its checkpoints resume it).

    Parameters
    ----------
    directory : path-like
        The archive.
    phi : sequence of float
        Target packing fractions (as :func:`bridges.ensemble.run`).
    runs : int
        Runs wanted per condition (indices ``0 .. runs - 1``).
    configs, every, equilibrate, n, settings, seed, polydispersity, executor, cache, progress
        As in :func:`bridges.ensemble.run`.
    batch : int
        Runs per condition and turn (the number of workers is a good choice).
    provenance : dict, optional
        As in :func:`write`.

    Returns
    -------
    int
        Runs shaken by this call.
    """
    phis = [float(v) for v in np.atleast_1d(np.asarray(phi, dtype=float))]
    batch = ensemble._count(batch, "batch", 1)
    # refused before any shaking: a changed calibration would otherwise cost a whole batch
    for condition in ensemble._conditions(phis, None, settings or ShakeSettings()):
        record = _record(condition, n=n, configs=configs, every=every, equilibrate=equilibrate,
                         seed=seed, polydispersity=polydispersity)
        _refuse_other_parameters(Path(directory) / folder_name("phi", condition.value), record)
    todo = {value: missing_runs(directory, runs, phi=value) for value in phis}
    done = 0
    with resolve(executor) as pool:
        while any(todo.values()):
            for value in phis:
                chosen, todo[value] = todo[value][:batch], todo[value][batch:]
                if not chosen:
                    continue
                shaken = ensemble.run(phi=value, runs=chosen, configs=configs, every=every,
                                      equilibrate=equilibrate, n=n, settings=settings,
                                      seed=seed, executor=pool, cache=cache,
                                      progress=progress, polydispersity=polydispersity)
                write(shaken, directory, provenance=provenance)
                done += len(chosen)
    return done
