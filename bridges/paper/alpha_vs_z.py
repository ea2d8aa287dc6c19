"""α against the mean contact number Z, across generators of packings.

The contact tolerance sets Z, and Z moves α more than any simulation choice does (the
fidelity study), so the question is whether α is a function of Z alone, whatever made the
packing. Each *series* is one generator with one setting (the Monte Carlo shaking at its
default or at one of its knobs, the committed paper-scale archive at one φ, the LAMMPS pours
of ``paper/data/dem/`` at one friction, their tapped states), measured at every tolerance of
:data:`TOLERANCES`; each row is one series at one tolerance, its packings pooled.

Per packing and tolerance (:func:`measure`, one contact search at the largest tolerance,
filtered to each):

- ``z``: mean coordination of the mobile grains, a floor contact counting as one (as the
  fidelity study and the ensemble's summary count it);
- ``fraction_in_bridges``: :attr:`bridges.BridgeSet.fraction_in_bridges`;
- ``branch_share``: share of bridge members with three mutual partners (backbone degree 3,
  the branch nodes that make a bridge complex; :func:`branch_share`);
- ``unsupported``: share of mobile grains with no stabilising triplet (a tolerance below
  the generator's contact precision leaves grains without support);
- the bridge sizes and linear flags, from which the series' α (MLE over linear n = 2..10)
  and τ (MLE over all n >= 7) are fitted by :mod:`bridges.recipe`.

Error bars: α and τ by :func:`bridges.recipe.estimate` (bootstrap over the series' packings;
the fit's analytic error for one packing), the means by their standard error over packings.
A series of three packings gives a crude bootstrap: its ``packings`` column says how many.

The paper's α appears nowhere here: the notebook reads it from
``paper/reference_values.toml`` after every number is computed, and hands it to the figure
(:func:`bridges.plot.against_z_panels`, a reference band) and to the committed note
(:func:`write_note`, located on each series' α(Z)) for the reader.

Measurements are cached per packing (``build/cache/alpha_vs_z``) under a digest of the
packing's key (the ensemble state's own key, or the dump's bytes), the tolerances and the
source of the analysis, so that a rebuild of the report re-analyses nothing.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path

import numpy as np

from bridges import _validate as check
from bridges import archive as archives
from bridges import paths, recipe
from bridges._cache import Store, digest, source_digest, versions
from bridges._clusters import find_bridges
from bridges._contacts import contact_network
from bridges._io import atomic_write
from bridges._packing import Packing, read_lammps_dump
from bridges.paper import experiment, fidelity

__all__ = [
    "COLUMNS",
    "GENERATORS",
    "SUPPORTED",
    "TOLERANCES",
    "Measured",
    "archive_phis",
    "branch_share",
    "build",
    "collapse",
    "collapse_lines",
    "crossing",
    "dem_packings",
    "markdown_table",
    "measure",
    "measure_all",
    "provenance",
    "reach",
    "read_csv",
    "series",
    "summary_lines",
    "write_csv",
    "write_markdown",
    "write_note",
]

TOLERANCES = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 2e-2, 5e-2)
"""Relative contact gap tolerances of every series: from below the shaking's settling
precision (1e-3) to a gap of 5 % of a diameter."""

COLUMNS = ("generator", "knob", "tol", "packings", "phi", "phi_err", "z", "z_err",
           "fraction_in_bridges", "fraction_in_bridges_err", "branch_share",
           "branch_share_err", "unsupported", "alpha", "alpha_err", "tau", "tau_err",
           "note")
"""Columns of ``paper/alpha_vs_z.csv``; ``note`` says why a fit or its error is missing."""

_TEXT = ("generator", "knob", "note")
_MEANS = ("phi", "z", "fraction_in_bridges", "branch_share", "unsupported")
_CACHE_KIND = "alpha_vs_z"


@dataclass(frozen=True, eq=False)
class Measured:
    """One packing at one tolerance.

    Attributes
    ----------
    sizes : ndarray of int
        Bridge sizes.
    linear : ndarray of bool
        Per bridge: linear (its backbone a simple path).
    z, fraction_in_bridges, branch_share, unsupported, phi : float
        As in the module docstring; φ of the bulk slab
        (:func:`bridges.recipe.bulk_packing_fraction`).
    """

    sizes: np.ndarray
    linear: np.ndarray
    z: float
    fraction_in_bridges: float
    branch_share: float
    unsupported: float
    phi: float

    def table(self) -> dict:
        """The sizes and kinds as a table :mod:`bridges.recipe` fits."""
        return {"size": self.sizes, "kind": np.where(self.linear, "linear", "complex")}


def branch_share(bridge_set) -> float:
    """Share of bridge members with three mutual partners (backbone degree 3).

    A grain has three supports, so three mutual partners is the most it can have; such a
    member is a branch node of its bridge's backbone.

    Parameters
    ----------
    bridge_set : bridges.BridgeSet

    Returns
    -------
    float
        NaN when the packing has no bridge.
    """
    members = bridge_set.label >= 0
    if not members.any():
        return math.nan
    degree = np.bincount(bridge_set.mutual_edges.reshape(-1), minlength=len(members))
    return float(np.mean(degree[members] == 3))


def _tolerances(tolerances) -> tuple[float, ...]:
    found = tuple(sorted({check.tol(t) for t in tolerances}))
    if not found:
        raise ValueError("tolerances must hold at least one tolerance")
    return found


def measure(packing: Packing, *, tolerances: Sequence[float] = TOLERANCES
            ) -> dict[float, Measured]:
    """One packing at every tolerance (lowest centroid, linear = simple path).

    Parameters
    ----------
    packing : Packing
    tolerances : sequence of float
        Relative contact gap tolerances; one contact search at the largest, filtered to each.

    Returns
    -------
    dict
        Tolerance -> :class:`Measured`, in increasing tolerance.
    """
    if not isinstance(packing, Packing):
        raise TypeError(f"packing must be a bridges.Packing, got {type(packing).__name__}")
    tolerances = _tolerances(tolerances)
    network = contact_network(packing, tol=tolerances[-1])
    mobile = ~packing.fixed
    if not mobile.any():
        raise ValueError("the packing has no mobile grain")
    phi = recipe.bulk_packing_fraction(packing)
    found = {}
    for tol in tolerances:
        filtered = network.filter(tol=tol)
        bs = find_bridges(packing, tol=tol, contacts=filtered)
        found[tol] = Measured(bs.sizes, bs.linear, float(filtered.coordination()[mobile].mean()),
                              bs.fraction_in_bridges, branch_share(bs),
                              bs.n_unsupported / bs.n_mobile, phi)
    return found


def _source() -> str:
    return source_digest([measure, find_bridges, contact_network, Packing])


def _cache_key(packing_key: str, tolerances: tuple[float, ...], code: str) -> str:
    return digest({"what": _CACHE_KIND, **versions(), "source": code,
                   "packing": packing_key, "tolerances": list(tolerances)})


def _save(path: Path, measured: dict[float, Measured]) -> None:
    arrays = {}
    for k, (tol, m) in enumerate(measured.items()):
        arrays[f"sizes_{k}"] = m.sizes
        arrays[f"linear_{k}"] = m.linear
        arrays[f"scalars_{k}"] = np.array([tol, m.z, m.fraction_in_bridges, m.branch_share,
                                           m.unsupported, m.phi])
    with atomic_write(path, "wb") as handle:
        np.savez(handle, **arrays)


def _load(path: Path, count: int) -> dict[float, Measured]:
    with np.load(path, allow_pickle=False) as data:
        found = {}
        for k in range(count):
            tol, *scalars = data[f"scalars_{k}"].tolist()
            found[tol] = Measured(data[f"sizes_{k}"], data[f"linear_{k}"], *scalars)
    return found


def measure_all(items: Sequence, *, tolerances: Sequence[float] = TOLERANCES,
                cache: str | os.PathLike | bool | None = True) -> list[dict[float, Measured]]:
    """:func:`measure` of many packings, each cached under its key.

    Parameters
    ----------
    items : sequence
        :class:`bridges.ensemble.Configuration` objects (keyed by their state's ``key``) or
        ``(key, packing)`` pairs (a packing, or a callable returning one, read only when its
        measurement is not cached).
    tolerances : sequence of float
    cache : path-like, True or None
        The cache directory (True: ``bridges.paths.CACHE``; None or False: no cache).

    Returns
    -------
    list of dict
        One :func:`measure` result per item, in order.
    """
    tolerances = _tolerances(tolerances)
    directory = paths.CACHE if cache is True else (Path(cache) if cache else None)
    store = Store(directory)
    store.prepare(_CACHE_KIND)
    code = _source() if directory is not None else ""
    out = []
    for item in items:
        if hasattr(item, "key") and hasattr(item, "packing"):
            key, source = item.key, item.packing
        else:
            key, source = item
        path = store.path(_CACHE_KIND, _cache_key(str(key), tolerances, code))
        if path is not None and store.has(_CACHE_KIND, path.stem):
            out.append(_load(path, len(tolerances)))
            continue
        found = measure(source() if callable(source) else source, tolerances=tolerances)
        if path is not None:
            _save(path, found)
        out.append(found)
    return out


def series(generator: str, knob: str, measured: Sequence[dict], *, n_boot: int = 200,
           seed: int = 0, unit: str = "packings") -> list[dict]:
    """The rows of one series: per tolerance, its packings pooled.

    Parameters
    ----------
    generator, knob : str
        What made the packings and with which setting (the CSV's first two columns).
    measured : sequence of dict
        :func:`measure` (or :func:`measure_all`) results of the series' packings, all at the
        same tolerances.
    n_boot, seed : int
        Bootstrap of α and τ (:func:`bridges.recipe.estimate`).
    unit : str
        What a packing is, for the error's description.

    Returns
    -------
    list of dict
        One row per tolerance with the keys of :data:`COLUMNS`.
    """
    measured = list(measured)
    if not measured:
        raise ValueError(f"series {generator!r} {knob!r} has no packing")
    tolerances = list(measured[0])
    if any(list(m) != tolerances for m in measured):
        raise ValueError(f"series {generator!r} {knob!r}: packings measured at different "
                         f"tolerances")
    rows = []
    for tol in tolerances:
        at = [m[tol] for m in measured]
        row = {"generator": generator, "knob": knob, "tol": tol, "packings": len(at)}
        for name in _MEANS:
            mean = recipe.mean_estimate(name, [getattr(m, name) for m in at], unit=unit)
            row[name], row[f"{name}_err"] = mean.value, mean.stderr
        notes = []
        for quantity in ("alpha", "tau"):
            found = recipe.estimate(quantity, [m.table() for m in at], n_boot=n_boot,
                                    seed=seed, unit=unit)
            row[quantity], row[f"{quantity}_err"] = found.value, found.stderr
            if found.note:
                notes.append(f"{quantity}: {found.note}")
        row["note"] = "; ".join(notes)
        rows.append({k: row[k] for k in COLUMNS})
    return rows


def crossing(rows: Sequence[dict], value: float, *, quantity: str = "alpha"
             ) -> float | None:
    """Z at which a series' ``quantity`` passes ``value``, by linear interpolation in Z
    between its tolerances (the first crossing in increasing Z); None if it never does.

    Parameters
    ----------
    rows : sequence of dict
        The rows of one series (any order; rows whose quantity is NaN are skipped).
    value : float
    quantity : str
        A column of :data:`COLUMNS`, e.g. ``"alpha"`` or ``"tau"``.

    Returns
    -------
    float or None
    """
    check.choice(quantity, COLUMNS, "quantity")
    points = sorted((r["z"], r[quantity]) for r in rows
                    if math.isfinite(r["z"]) and math.isfinite(r[quantity]))
    for (z0, y0), (z1, y1) in pairwise(points):
        if (y0 - value) * (y1 - value) <= 0 and y0 != y1:
            return z0 + (value - y0) * (z1 - z0) / (y1 - y0)
    return None


def write_csv(rows: Sequence[dict], path: str | os.PathLike, comment: str = "") -> Path:
    """The rows as CSV (atomic), ``comment`` lines first, each after ``#``."""
    buffer = io.StringIO()
    buffer.writelines(f"# {line}\n" for line in comment.splitlines())
    writer = csv.DictWriter(buffer, COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (row[k] if k in _TEXT or k == "packings" else f"{row[k]:.6g}")
                         for k in COLUMNS})
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "w") as handle:
        handle.write(buffer.getvalue())
    return path


def read_csv(path: str | os.PathLike) -> list[dict]:
    """The rows of :func:`write_csv` (``#`` lines skipped): text columns as text,
    ``packings`` an int, the rest floats."""
    with open(path, encoding="utf-8", newline="") as handle:
        reader = csv.DictReader(line for line in handle if not line.startswith("#"))
        missing = set(COLUMNS) - set(reader.fieldnames or ())
        if missing:
            raise ValueError(f"{path}: missing columns {sorted(missing)}")
        return [{k: (v if k in _TEXT else int(v) if k == "packings" else float(v))
                 for k, v in row.items()} for row in reader]


def markdown_table(rows: Sequence[dict]) -> str:
    """The α(Z) table in Markdown, one line per row, values with their error bars."""
    lines = ["| generator | knob | tol | packings | φ | Z | fraction in bridges | "
             "branch share | unsupported | α | τ |", "|---" * 11 + "|"]
    for r in rows:
        cells = [recipe.format_value(r[q], r.get(f"{q}_err", math.nan))
                 for q in ("phi", "z", "fraction_in_bridges", "branch_share")]
        cells.append(f"{r['unsupported']:.3f}")
        for q in ("alpha", "tau"):
            cells.append(recipe.format_value(r[q], r[f"{q}_err"]) if math.isfinite(r[q])
                         else "n/a")
        lines.append(f"| {r['generator']} | {r['knob']} | {r['tol']:g} | {r['packings']} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------ the DEM dumps
def _file_key(path: Path) -> str:
    return "dump:" + hashlib.sha256(path.read_bytes()).hexdigest()


def dem_packings(directory: str | os.PathLike, *, grains: int | None = None
                 ) -> dict[tuple[str, float], list]:
    """The committed LAMMPS packings (``paper/data/dem/``, written by
    ``scripts/dem_pours.py``), grouped for :func:`measure_all`.

    Parameters
    ----------
    directory : path-like
        Holding ``pours.csv`` (columns ``file``, ``state``, ``mu``, ``grains``) and the dumps
        it names.
    grains : int, optional
        Only the dumps of this many grains (default: every one).

    Returns
    -------
    dict
        ``(state, mu)`` -> list of ``(key, loader)`` pairs, one per dump in the manifest's
        order: ``state`` is ``"pour"`` or ``"tap"``, ``key`` a digest of the dump's bytes,
        ``loader()`` the packing read by :func:`bridges.read_lammps_dump` (last frame, floor at
        the box's lower z).

    Raises
    ------
    FileNotFoundError
        Without a manifest, or for a dump it names that is missing.
    """
    directory = Path(directory)
    manifest = directory / "pours.csv"
    if not manifest.is_file():
        raise FileNotFoundError(f"no manifest {manifest} (made by scripts/dem_pours.py)")
    with open(manifest, encoding="utf-8", newline="") as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    groups: dict[tuple[str, float], list] = {}
    for row in rows:
        if grains is not None and int(row["grains"]) != grains:
            continue
        path = directory / row["file"]
        if not path.is_file():
            raise FileNotFoundError(f"{manifest} names {row['file']}, which is missing")
        groups.setdefault((row["state"], float(row["mu"])), []).append(
            (_file_key(path), lambda path=path: read_lammps_dump(path)))
    return groups


# ------------------------------------------------------------------------ every series
MC = "MC shaking"
ARCHIVE = "MC archive"
POURED = "LAMMPS pour"
TAPPED = "LAMMPS tapped"
GENERATORS = (MC, ARCHIVE, POURED, TAPPED)
"""The generators of the series, in the order :func:`build` lists them."""


def archive_phis(directory: str | os.PathLike) -> list[float]:
    """The target φ of every condition of a :mod:`bridges.archive` folder, increasing."""
    found = []
    for meta in sorted(Path(directory).glob("phi_*/condition.json")):
        found.append(float(json.loads(meta.read_text())["value"]))
    return sorted(found)


def build(*, phi: float, knobs: Sequence = (), n: int, runs: int, configs: int, every: int,
          equilibrate: int, archive: str | os.PathLike | None = None,
          dem: str | os.PathLike | None = None, tolerances: Sequence[float] = TOLERANCES,
          n_boot: int = 200, seed: int = 0, executor=None,
          cache: str | os.PathLike | bool | None = True, shake: bool = True) -> list[dict]:
    """Every series of the α(Z) table.

    - ``MC shaking``: the fidelity study's default ensemble at target ``phi`` and each
      simulation knob of ``knobs`` (:func:`bridges.paper.fidelity.knob_ensemble`: read from the
      ensemble cache after the study, shaken otherwise), knob ``"default"`` or the knob's key;
    - ``MC archive``: each condition of the committed paper-scale archive ``archive``
      (:func:`bridges.archive.read`), knob ``"phi=<φ>"``;
    - ``LAMMPS pour`` and ``LAMMPS tapped``: the dumps of ``dem`` (:func:`dem_packings`) of
      the paper-scale simulations' grain count, one series per friction, knob ``"mu=<μ>"``,
      pooled over seeds (pours) or taps. A larger pour there (the DEM stand-in of
      :data:`bridges.paper.experiment.POURS`) is a system of its own, not pooled with them.

    Parameters
    ----------
    phi, n, runs, configs, every, equilibrate, seed, executor
        Of the MC ensembles, as in :func:`bridges.paper.fidelity.study`.
    knobs : sequence of Knob
        Only the simulation knobs are used (a measurement knob changes the definitions, not
        the packings).
    archive, dem : path-like or None
        The committed data (None: that generator is left out).
    tolerances, n_boot, cache
        As in :func:`measure_all` and :func:`series`.
    shake : bool
        Whether the ``MC shaking`` series are made at all (False: only the committed data are
        read, for a build that shakes nothing).

    Returns
    -------
    list of dict
        The rows, series by series, each series in increasing tolerance.
    """
    tolerances = _tolerances(tolerances)
    common = {"n": n, "runs": runs, "configs": configs, "every": every,
              "equilibrate": equilibrate, "seed": seed, "executor": executor,
              "cache": True if cache is True else Path(cache) / "ensemble" if cache else None}
    rows = []
    shaken = [None, *(k for k in knobs if k.group == "simulation")] if shake else []
    for k in shaken:
        runs_k = fidelity.knob_ensemble(phi, k, **common)
        rows += series(MC, "default" if k is None else k.key,
                       measure_all(runs_k, tolerances=tolerances, cache=cache),
                       n_boot=n_boot, seed=seed, unit="configurations")
    if archive is not None:
        for value in archive_phis(archive):
            held = archives.read(archive, phi=[value])
            rows += series(ARCHIVE, f"phi={value:g}",
                           measure_all(held, tolerances=tolerances, cache=cache),
                           n_boot=n_boot, seed=seed, unit="configurations")
    if dem is not None:
        witnesses = dem_packings(dem, grains=experiment.SCALES["paper"].n)
        for (state, mu), items in sorted(witnesses.items()):
            rows += series(POURED if state == "pour" else TAPPED, f"mu={mu:g}",
                           measure_all(items, tolerances=tolerances, cache=cache),
                           n_boot=n_boot, seed=seed,
                           unit="packings" if state == "pour" else "tapped states")
    return rows


def _series_of(rows: Sequence[dict]) -> dict[tuple[str, str], list[dict]]:
    groups: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        groups.setdefault((row["generator"], row["knob"]), []).append(row)
    return groups


SUPPORTED = 0.05
"""Largest share of grains without a stabilising triplet of a row that counts as supported:
below the shaking's settling precision (tol < 1e-3) 40-70 % of its grains lose their
support, while the rattlers of a poured DEM bed stay below 4 % at every tolerance."""


def collapse(rows: Sequence[dict], *, quantity: str = "alpha", degree: int = 2,
             supported: float = SUPPORTED) -> dict:
    """How well one curve in Z holds every supported row of every series: a polynomial of
    ``degree`` in Z, least squares weighted by the rows' error bars.

    Parameters
    ----------
    rows : sequence of dict
    quantity : str
        A column of :data:`COLUMNS`.
    degree : int
    supported : float
        Rows with a larger share of unsupported grains are left out.

    Returns
    -------
    dict
        ``coefficients`` (highest power first, :func:`numpy.polyval`), ``rows``,
        ``chi2_dof``, ``rms_relative`` (root mean square of the relative residuals) and
        ``by_generator``: generator -> (rows, mean residual, mean residual in error bars).

    Raises
    ------
    ValueError
        With fewer supported rows with a finite value and error bar than ``degree + 2``.
    """
    check.choice(quantity, COLUMNS, "quantity")
    degree = check.count(degree, "degree", 0)
    held = [r for r in rows if r["unsupported"] <= supported and math.isfinite(r[quantity])
            and math.isfinite(r[f"{quantity}_err"]) and r[f"{quantity}_err"] > 0]
    if len(held) < degree + 2:
        raise ValueError(f"{len(held)} supported rows with an error bar: too few for a "
                         f"degree-{degree} curve")
    z = np.array([r["z"] for r in held])
    y = np.array([r[quantity] for r in held])
    err = np.array([r[f"{quantity}_err"] for r in held])
    coefficients = np.polyfit(z, y, degree, w=1.0 / err)
    residual = y - np.polyval(coefficients, z)
    by_generator = {}
    for generator in dict.fromkeys(r["generator"] for r in held):
        mine = np.array([r["generator"] == generator for r in held])
        by_generator[generator] = (int(mine.sum()), float(residual[mine].mean()),
                                   float((residual[mine] / err[mine]).mean()))
    return {"coefficients": coefficients, "rows": len(held),
            "chi2_dof": float(np.sum((residual / err) ** 2) / (len(held) - degree - 1)),
            "rms_relative": float(np.sqrt(np.mean((residual / y) ** 2))),
            "by_generator": by_generator}


def summary_lines(rows: Sequence[dict], *, reference_alpha: float | None = None,
                  supported: float = SUPPORTED) -> list[str]:
    """Per series, in Markdown: the smallest α among its tolerances where at most
    ``supported`` of the grains lack a stabilising triplet, with its Z, and the Z at which
    α would pass ``reference_alpha`` (:func:`crossing`), if given.

    Parameters
    ----------
    rows : sequence of dict
    reference_alpha : float, optional
        A value to locate on each series' α(Z), e.g. a published α (for the reader only).
    supported : float
        Largest share of unsupported grains of a row that counts as supported.

    Returns
    -------
    list of str
    """
    lines = []
    for (generator, knob), group in _series_of(rows).items():
        held = [r for r in group if r["unsupported"] <= supported and math.isfinite(r["alpha"])]
        if held:
            low = min(held, key=lambda r: r["alpha"])
            text = (f"- {generator}, {knob}: smallest α with grains supported "
                    f"{recipe.format_value(low['alpha'], low['alpha_err'])} at tol "
                    f"{low['tol']:g} (Z = {low['z']:.2f}, fraction in bridges "
                    f"{low['fraction_in_bridges']:.2f})")
        else:
            text = f"- {generator}, {knob}: no tolerance with grains supported and an α"
        if reference_alpha is not None:
            z = crossing(group, reference_alpha)
            text += (f"; α = {reference_alpha:g} at Z = {z:.2f}" if z is not None else
                     f"; α never {reference_alpha:g} over Z = "
                     f"{min(r['z'] for r in group):.2f}..{max(r['z'] for r in group):.2f}")
        lines.append(text)
    return lines


def reach(rows: Sequence[dict], targets: Sequence[float], *, quantity: str = "alpha",
          supported: float = SUPPORTED, source: str = "") -> str:
    """Whether any generator reaches ``targets`` with its grains supported, and where the
    common curve in Z puts its lowest value: one clause for a verdict.

    The clause reads the supported rows of every series (at most ``supported`` of the grains
    without a stabilising triplet): the smallest and largest ``quantity`` among them, with
    the series, tolerance and Z of the smallest, the range of Z they span, and, where one
    quadratic in Z (:func:`collapse`) is convex, its lowest value and the Z of it.

    Parameters
    ----------
    rows : sequence of dict
        Rows of :data:`COLUMNS` (e.g. :func:`read_csv` of ``paper/alpha_vs_z.csv``).
    targets : sequence of float
        The values to place (e.g. the paper's α at each φ; repeats count once): never an
        input of the rows.
    quantity : str
        ``"alpha"`` or ``"tau"``.
    supported : float
        As in :func:`collapse`.
    source : str
        Where the rows come from (e.g. ``"paper/alpha_vs_z.csv"``), named in the clause.

    Returns
    -------
    str
        Empty when no row is supported.
    """
    check.choice(quantity, ("alpha", "tau"), "quantity")
    targets = sorted({check.real(t, "targets") for t in targets})
    if not targets:
        raise ValueError("targets is empty: give at least one value to place")
    held = [r for r in rows if r["unsupported"] <= supported and math.isfinite(r[quantity])]
    if not held:
        return ""
    symbol = {"alpha": "α", "tau": "τ"}[quantity]
    low = min(held, key=lambda r: r[quantity])
    high = max(r[quantity] for r in held)
    z_range = (min(r["z"] for r in held), max(r["z"] for r in held))
    generators = dict.fromkeys(r["generator"] for r in held)
    span = (f"{len(_series_of(held))} series of {len(generators)} generators "
            f"({', '.join(generators)}{f'; {source}' if source else ''})")
    places = {"within": [t for t in targets if low[quantity] <= t <= high],
              "below": [t for t in targets if t < low[quantity]],
              "above": [t for t in targets if t > high]}
    verdict = "; ".join(
        f"{'the' if len(values) == len(targets) else f'{len(values)} of the'} paper's "
        f"{symbol} ({', '.join(f'{t:g}' for t in values)}) "
        + ("lies" if len(values) == 1 else "lie")
        + (" within the supported range" if where == "within" else
           f" {where} every supported row")
        for where, values in places.items() if values)
    text = (f"across {span}, {symbol} with grains supported runs from "
            f"{recipe.format_value(low[quantity], low[f'{quantity}_err'])} "
            f"({low['generator']}, {low['knob']}, tol {low['tol']:g}, Z = {low['z']:.2f}) "
            f"to {high:.3g} over Z = {z_range[0]:.2f}..{z_range[1]:.2f}; {verdict}")
    try:
        curve = collapse(rows, quantity=quantity, supported=supported)
    except ValueError:
        return text
    a, b, _ = curve["coefficients"]
    shape = (f"one quadratic in Z holds the supported rows of every generator to "
             f"χ²/dof = {curve['chi2_dof']:.1f} ({curve['rms_relative']:.1%} rms)")
    if a > 0:
        z_low = -b / (2 * a)
        shape += (f" and is lowest, {float(np.polyval(curve['coefficients'], z_low)):.3g}, "
                  f"at Z = {z_low:.2f}")
        if not z_range[0] <= z_low <= z_range[1]:
            shape += ", outside the supported range of Z (an extrapolation)"
    return f"{text}; {shape}"


def write_markdown(rows: Sequence[dict], path: str | os.PathLike, *, comment: str = "",
                   reference_alpha: float | None = None, intro: str = "") -> Path:
    """The α(Z) note (atomic): ``intro``, the table (:func:`markdown_table`) and the
    per-series lines of :func:`summary_lines`; ``comment`` first as an HTML comment."""
    curves = []
    for quantity, symbol in (("alpha", "α"), ("tau", "τ")):
        try:
            fit = collapse(rows, quantity=quantity)
        except ValueError as error:
            curves.append(f"- {symbol}: no common curve ({error})")
            continue
        offsets = "; ".join(f"{g} {k} rows, mean residual {mean:+.3f} ({sigmas:+.2f} error bars)"
                            for g, (k, mean, sigmas) in fit["by_generator"].items())
        curves.append(f"- {symbol}: a quadratic in Z through the {fit['rows']} supported rows "
                      f"(unsupported ≤ {SUPPORTED:.0%}) of every generator has χ²/dof = "
                      f"{fit['chi2_dof']:.1f} and relative residuals of "
                      f"{fit['rms_relative']:.1%} rms; by generator: {offsets}.")
    parts = [f"<!-- {comment} -->\n" if comment else "", "# α against Z across generators\n",
             intro + "\n" if intro else "", markdown_table(rows), "\n## One curve?\n",
             "\n".join(curves) + "\n", "## Per series\n",
             "\n".join(summary_lines(rows, reference_alpha=reference_alpha)) + "\n"]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "w") as handle:
        handle.write("\n".join(part for part in parts if part))
    return path


def collapse_lines(rows: Sequence[dict], *, supported: float = SUPPORTED) -> list[str]:
    """:func:`collapse` of α and of τ in one line each: the supported rows one quadratic in
    Z goes through, its χ²/dof, relative residuals and mean residual by generator.

    Parameters
    ----------
    rows : sequence of dict
    supported : float
        As in :func:`collapse`.

    Returns
    -------
    list of str

    Raises
    ------
    ValueError
        From :func:`collapse`, with too few supported rows for a quadratic.
    """
    lines = []
    for quantity in ("alpha", "tau"):
        curve = collapse(rows, quantity=quantity, supported=supported)
        lines.append(f"{quantity}: one quadratic in Z through {curve['rows']} supported rows, "
                     f"chi2/dof {curve['chi2_dof']:.1f}, relative residuals "
                     f"{curve['rms_relative']:.1%} rms; mean residual by generator: " + ", ".join(
                         f"{g} {mean:+.3f}" for g, (_, mean, _) in curve["by_generator"].items()))
    return lines


def provenance(scale: str, *, phi: float, n_boot: int, **protocol) -> str:
    """What made the α(Z) table, for the comment of its committed files (:func:`write_note`).

    Parameters
    ----------
    scale : str
        The parameter scale of the report.
    phi : float
        Target φ of the MC shaking.
    n_boot : int
    **protocol
        ``n``, ``runs``, ``configs``, ``every``, ``equilibrate`` of the MC shaking
        (:func:`bridges.paper.fidelity.protocol_text`).

    Returns
    -------
    str
    """
    return (f"generated by notebooks/fidelity.py (bridges.paper.alpha_vs_z.build) at scale "
            f"{scale}: MC shaking {fidelity.protocol_text(phi, **protocol)}; MC archive "
            f"paper/data/simulations; LAMMPS paper/data/dem; {n_boot} bootstrap resamples")


def write_note(rows: Sequence[dict], directory: str | os.PathLike, *, reference,
               comment: str = "") -> list[Path]:
    """The α(Z) table as committed files in ``directory`` (atomic): ``alpha_vs_z.csv``
    (:func:`write_csv`) and ``alpha_vs_z.md`` (:func:`write_markdown`, introduced by how
    every series is measured), each with ``comment``.

    Parameters
    ----------
    rows : sequence of dict
    directory : path-like
    reference : bridges.paper.results.Reference
        A published α (its ``value``, ``stderr`` and ``where``), located on each series'
        α(Z) for the reader: nothing in the note is computed from it.
    comment : str
        E.g. :func:`provenance`.

    Returns
    -------
    list of Path
    """
    directory = Path(directory)
    intro = ("Every series measured at the same contact tolerances (lowest centroid, linear "
             "= simple path; α by MLE over linear n = 2..10, τ by MLE over all n ≥ 7, "
             "bootstrap over packings). Z: mean contacts per mobile grain, a floor "
             "contact counting as one. Branch share: bridge members with three mutual "
             "partners. Unsupported: grains without a stabilising triplet. The paper's "
             f"α = {reference.value:g} ± {reference.stderr:g} ({reference.where}) "
             "is located on each series' α(Z) in the last section, for the reader: no "
             "number here was computed from it.")
    return [write_csv(rows, directory / "alpha_vs_z.csv", comment=comment),
            write_markdown(rows, directory / "alpha_vs_z.md", comment=comment,
                           reference_alpha=reference.value, intro=intro)]
