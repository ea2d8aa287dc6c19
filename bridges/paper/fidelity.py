"""Which reconstructed choice moves α, τ, ν, the fraction in bridges, Z and the linear share
of the reproduction: change one choice at a time from the default reconstruction and measure.

.. code-block:: python

    import bridges as br
    result = br.paper.fidelity.study(0.59, br.paper.fidelity.KNOBS, n=500, runs=3, configs=3,
                               every=20, equilibrate=60)
    result.rows            # one dict per knob: each quantity, its change and error bars
    result.to_csv("fidelity.csv"); result.effects_csv("effects.csv")
    br.plot.tornado([e for e in result.effects() if e["quantity"] == "alpha"], ...)

**Knobs.** A :class:`Knob` changes one :class:`Measurement` choice (contact tolerance,
triplet rule, where the triplets come from: chosen among the final contacts or recorded by
the settling, linear/complex criterion, fit method and range) or one :class:`Simulation`
choice (settling steps and contact epsilon, settling scheme, MC phase, the protocol: the
calibration's other MC branch at the same φ, burn-in, system size, box aspect, base
roughness, polydispersity). :data:`KNOBS` lists
every one the study varies; ``knob.key`` names each one.

**Configurations.** The default and each simulation knob are ensembles of
:func:`bridges.ensemble.run` (cached, resumable); measurement knobs re-analyse the default's
configurations from one :class:`bridges.ContactNetwork` per configuration at the largest
tolerance, filtered to each knob's (:meth:`ContactNetwork.filter`). The ``supports`` knob
takes the triplets the settling recorded (:func:`bridges.bridges_from_triplets`): with it,
the default is shaken with ``record_supports`` (the same states, the last cycle before each
configuration recorded).

**Error bars.** Every quantity has a bootstrap error over configurations. A measurement knob
shares the default's configurations, so its change is bootstrapped *paired* (the same
resample for both); a simulation knob's configurations are independent of the default's, so
the error of its change is the two errors in quadrature.

**Committed studies.** :meth:`FidelityStudy.write` keeps a study as files meant to be
committed (the knob table in CSV and Markdown, the effects, and ``fidelity_study.json``
with everything :func:`read_study` needs to give the study back), so that a report reads a
study that took hours instead of running it again (:func:`committed_study`).

**The report.** The fidelity report asks for its knobs by key (:func:`chosen_knobs`), says
how long they take (:func:`expected_time`) and what made a committed study
(:func:`provenance`), and prints a study with :func:`default_text`, :func:`burn_in_lines`,
:func:`largest_effects` and :func:`beside_sources`; its tornado plots are
:func:`bridges.plot.tornado_panels`.

Default system size and box: the box is ``10 * sqrt(n / 1630)`` diameters square, so that a
smaller or larger system keeps the paper's bed height (1630 grains in 10 × 10).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from bridges import _validate as check
from bridges import ensemble, fits, recipe, stats
from bridges._clusters import bridges_from_triplets, find_bridges
from bridges._contacts import contact_network
from bridges._io import atomic_write
from bridges.paper.results import Headline
from bridges.shaking import (
    ShakeSettings,
    Stationarity,
    burn_in_for_phi,
    calibration_table,
    settings_for_phi,
)

__all__ = [
    "HEADLINE_NAMES",
    "KNOBS",
    "QUANTITIES",
    "SUPPORTS",
    "TABLE_QUANTITIES",
    "FidelityStudy",
    "Knob",
    "Measurement",
    "Simulation",
    "beside_sources",
    "box_for",
    "burn_in_lines",
    "chosen_knobs",
    "committed_study",
    "default_text",
    "expected_time",
    "kept_study",
    "knob",
    "knob_ensemble",
    "largest_effects",
    "markdown_table",
    "measure",
    "protocol_text",
    "provenance",
    "read_rows",
    "read_study",
    "study",
]

# name -> (label, unit-free description) of the quantities of the study
QUANTITIES = {
    "alpha": "α",
    "tau": "τ",
    "nu": "ν",
    "fraction": "fraction in bridges",
    "z": "Z",
    "linear_share": "linear share at n = 10",
    "phi": "φ",
}
# Names of the quantities in the results table (bridges.paper.results), where they differ (as the
# figure notebooks record them: fig3 records "linear_share_n10").
HEADLINE_NAMES = {"fraction": "fraction_in_bridges", "linear_share": "linear_share_n10"}
# The size at which the share of linear bridges is read: the paper's "linear bridges
# predominate up to n ≈ 10".
SHARE_SIZE = 10
# Where the triplets of the bridges come from (Measurement.supports).
SUPPORTS = ("geometric", "recorded")
# The paper's system: 1630 grains in a 10 x 10 box (algorithms.md §1.1).
_PAPER_N, _PAPER_SIDE = 1630, 10.0


def box_for(n: int) -> tuple[float, float]:
    """Square box of ``10 sqrt(n / 1630)`` diameters: the paper's bed height for ``n``."""
    side = _PAPER_SIDE * math.sqrt(check.count(n, "n", 1) / _PAPER_N)
    return (side, side)


@dataclass(frozen=True)
class Measurement:
    """The measurement choices (defaults: the package's reading of the paper).

    Attributes
    ----------
    tol : float
        Relative contact gap tolerance.
    rule : str
        Stabilising-triplet rule of :func:`bridges.find_bridges`.
    linear_rule : str
        Linear/complex criterion of :func:`bridges.find_bridges`.
    alpha_method : {"mle", "lsq"}
    alpha_n_max : int or None
        α is fitted on n = 2..alpha_n_max (None: every non-empty size).
    tau_method : {"mle", "lsq"}
        ``"lsq"`` is least squares on the log-binned P(n).
    nu_n_max : int or None
        Largest size of the ν fit (:func:`bridges.fits.nu`).
    supports : {"geometric", "recorded"}
        Where each grain's triplet comes from: chosen by ``rule`` among the contacts of the
        final positions at ``tol`` (:func:`bridges.find_bridges`), or the one the settling
        recorded as the grain came to rest (:attr:`bridges.shaking.SettledPacking.supports`,
        :func:`bridges.bridges_from_triplets`; ``rule`` unused, Z still at ``tol``).
    """

    tol: float = 1e-3
    rule: str = "lowest-centroid"
    linear_rule: str = "path"
    alpha_method: str = "mle"
    alpha_n_max: int | None = recipe.ALPHA_N_MAX
    tau_method: str = "mle"
    nu_n_max: int | None = None
    supports: str = "geometric"

    def __post_init__(self):
        check.choice(self.supports, SUPPORTS, "supports")

    @property
    def analysis(self) -> tuple[float, str, str, str]:
        """What needs its own bridge finding: (tol, rule, linear_rule, supports)."""
        return (self.tol, self.rule, self.linear_rule, self.supports)


@dataclass(frozen=True)
class Simulation:
    """The simulation choices, as changes to the default ensemble.

    Attributes
    ----------
    settings : tuple of (str, value)
        :class:`bridges.ShakeSettings` fields to change (after the calibration's MC phase).
    branch : int or None
        Calibration branch (:func:`bridges.settings_for_phi`); None the first reaching φ.
    n : int or None
        Mobile grains (None: the study's), in a box of :func:`box_for`.
    box_scale : float
        Box side relative to :func:`box_for` (the bed gets taller as ``box_scale**-2``).
    equilibrate_scale : float
        Burn-in relative to the study's.
    polydispersity : float
        Relative width of the diameters (:class:`bridges.ensemble.GaussianDiameters`).
    """

    settings: tuple = ()
    branch: int | None = None
    n: int | None = None
    box_scale: float = 1.0
    equilibrate_scale: float = 1.0
    polydispersity: float = 0.0


@dataclass(frozen=True)
class Knob:
    """One change from the default: ``group`` ("measurement" or "simulation"), ``name`` (the
    choice) and ``value`` (its new value, as text), with the resulting choices."""

    group: str
    name: str
    value: str
    measurement: Measurement = field(default_factory=Measurement)
    simulation: Simulation = field(default_factory=Simulation)

    @property
    def key(self) -> str:
        return f"{self.name}={self.value}"


def knob(name: str, value: str, **changes) -> Knob:
    """A knob from keyword changes of :class:`Measurement` or :class:`Simulation` fields."""
    measured = {k: v for k, v in changes.items() if k in Measurement.__dataclass_fields__}
    simulated = {k: v for k, v in changes.items() if k in Simulation.__dataclass_fields__}
    unknown = set(changes) - set(measured) - set(simulated)
    if unknown:
        raise ValueError(f"unknown choices {sorted(unknown)}")
    if bool(measured) == bool(simulated):
        raise ValueError("a knob changes measurement or simulation choices, not both/none")
    group = "measurement" if measured else "simulation"
    return Knob(group, name, value, Measurement(**measured), Simulation(**simulated))


KNOBS = (
    *(knob("contact tol", f"{t:g}", tol=t) for t in (1e-4, 3e-4, 3e-3, 1e-2, 2e-2)),
    knob("triplet rule", "lowest-separation", rule="lowest-separation"),
    knob("supports", "recorded by the settling", supports="recorded"),
    knob("linear rule", "n+2 distinct base", linear_rule="base"),
    knob("linear rule", "loops only", linear_rule="loops"),
    knob("alpha fit", "LSQ n=2..10", alpha_method="lsq"),
    knob("alpha fit", "LSQ every bin", alpha_method="lsq", alpha_n_max=None),
    knob("alpha fit", "MLE n>=2", alpha_n_max=None),
    knob("tau fit", "LSQ log bins", tau_method="lsq"),
    knob("nu range", "n<=6", nu_n_max=6),
    knob("nu range", "n<=10", nu_n_max=10),
    knob("settling steps", "roll 0.01", settings=(("roll_step", 0.01),)),
    knob("settling steps", "fall 0.05", settings=(("fall_step", 0.05),)),
    knob("settling eps", "1e-4", settings=(("contact_eps", 1e-4),)),
    knob("settling scheme", "sequential", settings=(("settling", "sequential"),)),
    knob("settling scheme", "layered 2 d", settings=(("settling", "layered"),
                                                     ("settling_layer", 2.0))),
    knob("MC sweeps", "0", settings=(("mc_sweeps", 0),)),
    knob("MC step", "x2", settings=(("mc_step", "x2"),)),
    knob("MC bias", "0", settings=(("mc_bias", 0.0),)),
    knob("protocol", "weak MC phase", branch=1),
    knob("burn-in", "x2", equilibrate_scale=2.0),
    knob("system size", "N=1630", n=1630),
    knob("system size", "N=5000", n=5000),
    knob("box aspect", "side x0.75", box_scale=0.75),
    knob("base roughness", "base d=0.5", settings=(("base_diameter", 0.5),)),
    knob("base roughness", "base d=2", settings=(("base_diameter", 2.0),)),
    knob("polydispersity", "7.5%", polydispersity=0.075),
    knob("polydispersity", "17%", polydispersity=0.17),
)


# ------------------------------------------------------------------------ measurement
def _analyse(packing, analyses, network):
    """Per (tol, rule, linear_rule, supports): (bridge table, Z, fraction in bridges)."""
    mobile = ~packing.fixed
    out = {}
    for tol, rule, linear_rule, supports in analyses:
        filtered = network.filter(tol=tol)
        if supports == "recorded":
            bs = bridges_from_triplets(packing, packing.supports, linear_rule=linear_rule)
        else:
            bs = find_bridges(packing, tol=tol, rule=rule, linear_rule=linear_rule,
                              contacts=filtered)
        out[(tol, rule, linear_rule, supports)] = (
            bs.table(), float(filtered.coordination()[mobile].mean()), bs.fraction_in_bridges)
    return out


def _fit(function, *args, **kwargs) -> float:
    try:
        return float(function(*args, **kwargs).value)
    except ValueError:  # the sample cannot support the fit (too few bridges in range)
        return math.nan


def measure(records, m: Measurement) -> dict[str, float]:
    """The quantities of :data:`QUANTITIES` from per-configuration records.

    Parameters
    ----------
    records : sequence of (table, Z, fraction, φ)
        One per configuration.
    m : Measurement
        The fit choices (the tables must come from its tol, rule and linear rule).

    Returns
    -------
    dict
        NaN for a fit the bridges cannot support.
    """
    tables = [r[0] for r in records]
    linear = stats.column(tables, "size", "linear")
    every = stats.column(tables, "size", "all")
    at_share = int(np.sum(every == SHARE_SIZE))
    return {
        "alpha": _fit(fits.exponential, linear, recipe.ALPHA_N_MIN, m.alpha_n_max,
                      method=m.alpha_method),
        "tau": _fit(fits.power_law, every, recipe.TAU_N_MIN, method=m.tau_method),
        "nu": _fit(fits.nu, tables, n_max=m.nu_n_max),
        "fraction": float(np.mean([r[2] for r in records])),
        "z": float(np.mean([r[1] for r in records])),
        "linear_share": (float(np.sum(linear == SHARE_SIZE)) / at_share if at_share
                         else math.nan),
        "phi": float(np.nanmean([r[3] for r in records])),
    }


def _bootstrap(records, m: Measurement, picks) -> np.ndarray:
    """Quantities of each resample (rows) in the order of :data:`QUANTITIES`."""
    return np.array([[measure([records[k] for k in p], m)[q] for q in QUANTITIES]
                     for p in picks])


def _spread(values: np.ndarray) -> np.ndarray:
    finite = np.isfinite(values)
    out = np.full(values.shape[1], math.nan)
    for j in range(values.shape[1]):
        if finite[:, j].sum() >= 2:
            out[j] = np.std(values[finite[:, j], j], ddof=1)
    return out


# ----------------------------------------------------------------------------- the table
# The quantities of the knob table (φ is a column of the CSV only).
TABLE_QUANTITIES = ("alpha", "tau", "nu", "fraction", "z", "linear_share")


def markdown_table(rows, quantities=TABLE_QUANTITIES) -> str:
    """The knob table in Markdown: the default's values, then each knob's change Δ from it,
    each with its error bar.

    Parameters
    ----------
    rows : sequence of dict
        :attr:`FidelityStudy.rows`, or :func:`read_rows` of its CSV.
    quantities : sequence of str
        Keys of :data:`QUANTITIES`.

    Returns
    -------
    str
    """
    quantities = [check.choice(q, tuple(QUANTITIES), "quantity") for q in quantities]
    lines = ["| knob (default: values; others: Δ) | configurations | "
             + " | ".join(QUANTITIES[q] for q in quantities) + " |",
             "|---" * (len(quantities) + 2) + "|"]
    failures = []
    for row in rows:
        default = row["group"] == "default"
        label = "**default**" if default else f"{row['knob']}: {row['value']}"
        prefix, sign = ("", "") if default else ("d_", "+")
        cells = [("+" if sign and row[prefix + q] >= 0 else "")
                 + recipe.format_value(row[prefix + q], row[prefix + q + "_err"])
                 for q in quantities]
        if row.get("failed"):
            cells = ["failed"] * len(quantities)
            failures.append(f"- {label}: {row['failed']}")
        lines.append(f"| {label} | {row['configurations']} | " + " | ".join(cells) + " |")
    if failures:
        lines += ["", "Failed knobs (their simulations raised; rerun to resume):", *failures]
    return "\n".join(lines) + "\n"


def read_rows(path: str | os.PathLike) -> tuple[dict, ...]:
    """The rows of a table written by :meth:`FidelityStudy.to_csv` (``#`` lines skipped):
    ``group``, ``knob``, ``value``, ``failed`` as text, ``configurations`` an int, the rest
    floats."""
    with open(path, encoding="utf-8", newline="") as handle:
        reader = csv.DictReader(line for line in handle if not line.startswith("#"))
        text = ("group", "knob", "value", "failed")
        return tuple({k: (v if k in text else int(v) if k == "configurations" else float(v))
                      for k, v in row.items()} for row in reader)


# ----------------------------------------------------------------------------- the study
@dataclass(frozen=True, eq=False)
class FidelityStudy:
    """Result of :func:`study`: one row per knob beside the default's, with the burn-in
    check of the default ensemble and the parameters of the run.

    Attributes
    ----------
    phi : float
        Target packing fraction of the default.
    rows : tuple of dict
        The default first, then one per knob: ``group``, ``knob``, ``value``,
        ``configurations``, ``failed`` (the error of a simulation knob whose ensemble
        failed, its quantities then NaN; "" otherwise), and per quantity ``q`` of
        :data:`QUANTITIES`: ``q``, ``q_err`` (bootstrap), ``d_q``, ``d_q_err`` (change from
        the default and its error).
    burn_in : bridges.shaking.Stationarity
        The stationarity check of the default ensemble's φ (:func:`bridges.ensemble.burn_in`).
    parameters : dict
        The ensemble parameters of the default.
    """

    phi: float
    rows: tuple
    burn_in: Stationarity
    parameters: dict

    @property
    def default(self) -> dict:
        return self.rows[0]

    def _write(self, path, header, lines, comment: str = "") -> Path:
        buffer = io.StringIO()
        buffer.writelines(f"# {line}\n" for line in comment.splitlines())
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(lines)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(path, "w") as handle:
            handle.write(buffer.getvalue())
        return path

    def to_csv(self, path: str | os.PathLike, comment: str = "") -> Path:
        """Every row with every quantity, change and error bar (atomic); ``comment`` lines
        (e.g. the command that made it) first, each after ``#``."""
        names = ["group", "knob", "value", "configurations"]
        names += [f"{p}{q}{s}" for q in QUANTITIES for p, s in
                  (("", ""), ("", "_err"), ("d_", ""), ("d_", "_err"))]
        names += ["failed"]
        return self._write(path, names, [[row.get(k, "") for k in names]
                                         for row in self.rows], comment)

    def markdown(self, quantities=TABLE_QUANTITIES) -> str:
        """The knob table in Markdown (:func:`markdown_table`)."""
        return markdown_table(self.rows, quantities)

    def write_markdown(self, path: str | os.PathLike, comment: str = "") -> Path:
        """:meth:`markdown` to a file (atomic), ``comment`` first as an HTML comment."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(path, "w") as handle:
            handle.write((f"<!-- {comment} -->\n\n" if comment else "") + self.markdown())
        return path

    def effects(self) -> list[dict]:
        """Per quantity, the knobs by decreasing size of their effect |Δ| (NaN ones last):
        ``quantity``, ``knob``, ``value``, ``group``, ``delta``, ``delta_err``,
        ``sigmas`` (Δ / its error)."""
        out = []
        for q in QUANTITIES:
            rows = [r for r in self.rows[1:] if np.isfinite(r[f"d_{q}"])]
            rows.sort(key=lambda r: -abs(r[f"d_{q}"]))
            for r in rows:
                err = r[f"d_{q}_err"]
                out.append({"quantity": q, "knob": r["knob"], "value": r["value"],
                            "group": r["group"], "delta": r[f"d_{q}"], "delta_err": err,
                            "sigmas": r[f"d_{q}"] / err if err > 0 else math.nan})
        return out

    def effects_csv(self, path: str | os.PathLike, comment: str = "") -> Path:
        """:meth:`effects` as CSV (atomic): the knob effects the results page reads
        (:func:`bridges.paper.results.read_effects`), quantities named as in the results table
        (:data:`HEADLINE_NAMES`); ``comment`` lines first, as in :meth:`to_csv`."""
        effects = [{**e, "quantity": HEADLINE_NAMES.get(e["quantity"], e["quantity"])}
                   for e in self.effects()]
        names = ["quantity", "knob", "value", "group", "delta", "delta_err", "sigmas"]
        return self._write(path, names, [[e[k] for k in names] for e in effects], comment)

    def write(self, directory: str | os.PathLike, comment: str = "") -> list[Path]:
        """The study as committed files in ``directory`` (atomic): ``fidelity_table.csv``
        (:meth:`to_csv`), ``fidelity_effects.csv`` (:meth:`effects_csv`),
        ``fidelity_table.md`` (:meth:`write_markdown`), each with ``comment``, and
        ``fidelity_study.json``, which :func:`read_study` reads back.

        Returns
        -------
        list of Path
        """
        directory = Path(directory)
        b = self.burn_in
        record = {"format": _STUDY_FORMAT, "phi": self.phi, "parameters": self.parameters,
                  "comment": comment, "rows": list(self.rows),
                  "burn_in": {"cycles": np.asarray(b.cycles).tolist(),
                              "phi": np.asarray(b.phi).tolist(), "burn_in": b.burn_in,
                              "steady_phi": b.steady_phi, "steady_phi_err": b.steady_phi_err,
                              "drift": b.drift, "drift_err": b.drift_err}}
        directory.mkdir(parents=True, exist_ok=True)
        with atomic_write(directory / _STUDY_FILE, "w") as handle:
            json.dump(record, handle, indent=1)  # NaN for a failed fit, read back by json
            handle.write("\n")
        return [self.to_csv(directory / "fidelity_table.csv", comment=comment),
                self.effects_csv(directory / "fidelity_effects.csv", comment=comment),
                self.write_markdown(directory / "fidelity_table.md", comment=comment),
                directory / _STUDY_FILE]

    def headlines(self, source: str, scale: str) -> list[Headline]:
        """The default's quantities as :class:`bridges.paper.results.Headline` rows of
        ``simulation.<φ>``."""
        d, p = self.default, self.parameters
        how = (f"default reconstruction, N={p['n']}, {d['configurations']} configurations "
               f"({p['runs']} runs x {p['configs']}, burn-in {p['equilibrate']}), tol 1e-3, "
               f"lowest centroid; alpha {recipe.FIT_NAMES['alpha']}, tau "
               f"{recipe.FIT_NAMES['tau']}, nu {recipe.FIT_NAMES['nu']}; bootstrap over "
               f"configurations")
        return [Headline(f"simulation.{self.phi:g}", HEADLINE_NAMES.get(q, q), d[q],
                         d[f"{q}_err"], how, source, scale) for q in QUANTITIES]


_STUDY_FILE = "fidelity_study.json"
_STUDY_FORMAT = 1


def read_study(directory: str | os.PathLike) -> FidelityStudy:
    """The study :meth:`FidelityStudy.write` kept in ``directory``.

    Raises
    ------
    FileNotFoundError
        If ``directory`` holds no ``fidelity_study.json``.
    ValueError
        If it is of an unknown format.
    """
    path = Path(directory) / _STUDY_FILE
    record = json.loads(path.read_text(encoding="utf-8"))
    if record.get("format") != _STUDY_FORMAT:
        raise ValueError(f"{path}: unknown format {record.get('format')!r}")
    b = record["burn_in"]
    burn_in = Stationarity(np.asarray(b["cycles"]), np.asarray(b["phi"], dtype=float),
                           b["burn_in"], b["steady_phi"], b["steady_phi_err"], b["drift"],
                           b["drift_err"])
    return FidelityStudy(float(record["phi"]), tuple(record["rows"]), burn_in,
                         record["parameters"])


def committed_study(directory: str | os.PathLike, phi: float, knobs,
                    **parameters) -> FidelityStudy | None:
    """The study kept in ``directory`` if it is the one asked for, else None.

    Parameters
    ----------
    directory : path-like
    phi : float
    knobs : sequence of Knob
        Its knobs, in order.
    **parameters
        Parameters of :func:`study` it must have been run with (``n``, ``runs``,
        ``configs``, ``every``, ``equilibrate``, ``seed``, ``n_boot``).

    Returns
    -------
    FidelityStudy or None
        None when ``directory`` holds no study, or one of another φ, other knobs or other
        parameters.
    """
    try:
        found = read_study(directory)
    except FileNotFoundError:
        return None
    same = (math.isclose(found.phi, phi)
            and [f"{r['knob']}={r['value']}" for r in found.rows[1:]] == [k.key for k in knobs]
            and all(found.parameters.get(k) == v for k, v in parameters.items()))
    return found if same else None


def kept_study(directory: str | os.PathLike | None, phi: float, knobs, *, compute: bool = True,
               comment: str = "", **parameters) -> tuple[FidelityStudy | None, str]:
    """The study kept in ``directory`` when it is this one (:func:`committed_study`);
    otherwise, with ``compute``, the study run (:func:`study`) and kept there
    (:meth:`FidelityStudy.write` with ``comment``), or else None.

    Parameters
    ----------
    directory : path-like or None
        Where the study is kept (None: run it, keep nothing).
    phi : float
    knobs : sequence of Knob
    compute : bool
        Run the study when ``directory`` does not hold it.
    comment : str
        Written with a study run here.
    **parameters
        Of :func:`study` (``n``, ``runs``, ``configs``, ``every``, ``equilibrate``,
        ``n_boot``, ``seed``, ``executor``...).

    Returns
    -------
    study : FidelityStudy or None
    how : str
        Where it comes from, in one line.
    """
    knobs = tuple(knobs)
    matching = {k: v for k, v in parameters.items()
                if k in ("n", "runs", "configs", "every", "equilibrate", "seed", "n_boot")}
    matching.setdefault("seed", 0)
    if directory is not None:
        kept = committed_study(directory, phi, knobs, **matching)
        if kept is not None:
            return kept, f"the study kept in {directory} (not run again)"
    if not compute:
        return None, f"no study of these parameters kept in {directory}: left out"
    result = study(phi, knobs, **parameters)
    if directory is None:
        return result, "run here"
    result.write(directory, comment=comment)
    return result, f"run here and kept in {directory}"


def _ensemble_for(phi, s: Simulation, *, n, runs, configs, every, equilibrate, seed,
                  executor, cache, progress, record_supports=False):
    n = s.n or n
    base = ShakeSettings(box=tuple(s.box_scale * side for side in box_for(n)))
    try:
        amplitude, settings = settings_for_phi(phi, base, branch=s.branch)
    except ValueError as error:
        # a knob's branch that no fresh deposit takes to phi: a finding, reported in its row
        raise RuntimeError(f"not reachable: {error}") from error
    changes = {}
    for name, value in s.settings:
        # "x2": a multiple of the calibrated value (the MC phase differs between branches)
        changes[name] = (2.0 * getattr(settings, name) if value == "x2" else value)
    settings = replace(settings, **changes)
    return ensemble.run(amplitude=amplitude, runs=runs, configs=configs, every=every,
                        equilibrate=max(every, round(equilibrate * s.equilibrate_scale)),
                        n=n, settings=settings, seed=seed, executor=executor, cache=cache,
                        progress=progress, polydispersity=s.polydispersity,
                        record_supports=record_supports)


def knob_ensemble(phi: float, k: Knob | None = None, *, n: int, runs: int, configs: int,
                  every: int, equilibrate: int, seed: int = 0, executor=None, cache=True,
                  progress: bool = False, record_supports: bool = False) -> ensemble.Ensemble:
    """The ensemble :func:`study` shakes for the default (``k`` None) or a simulation knob
    (cached: after a study with the same parameters, it is read, not shaken).

    Parameters
    ----------
    phi : float
        Target packing fraction of the default.
    k : Knob or None
        A knob of the ``"simulation"`` group, or None for the default.
    n, runs, configs, every, equilibrate, seed, executor, cache, progress
        As in :func:`study`.
    record_supports : bool
        With the supports the settling recorded (:func:`bridges.ensemble.run`), as
        :func:`study` shakes the default for the ``supports`` knob; the states are the same.

    Returns
    -------
    bridges.ensemble.Ensemble

    Raises
    ------
    ValueError
        For a measurement knob (it re-analyses the default's ensemble).
    """
    if k is not None and (not isinstance(k, Knob) or k.group != "simulation"):
        raise ValueError(f"k must be a simulation knob or None, got {k!r}")
    return _ensemble_for(phi, Simulation() if k is None else k.simulation, n=n, runs=runs,
                         configs=configs, every=every, equilibrate=equilibrate, seed=seed,
                         executor=executor, cache=cache, progress=progress,
                         record_supports=record_supports)


def _records(runs, analyses):
    """Per configuration of an ensemble, per analysis: (table, Z, fraction, φ)."""
    largest = max(a[0] for a in analyses)
    out = {a: [] for a in analyses}
    for configuration in runs:
        packing = configuration.packing()
        try:
            phi = packing.packing_fraction(margin=3.0)
        except ValueError:  # a bed too shallow for a bulk region
            phi = math.nan
        # one neighbour search per configuration, filtered to every tolerance
        found = _analyse(packing, analyses, contact_network(packing, tol=largest))
        for a, (table, z, fraction) in found.items():
            out[a].append((table, z, fraction, phi))
    return out


def study(phi: float, knobs=KNOBS, *, n: int, runs: int, configs: int, every: int,
          equilibrate: int, n_boot: int = 200, seed: int = 0, executor=None, cache=True,
          progress: bool = False) -> FidelityStudy:
    """Change one choice at a time from the default reconstruction at target ``phi``.

    Parameters
    ----------
    phi : float
        Target packing fraction (:func:`bridges.settings_for_phi`).
    knobs : sequence of Knob
        Default :data:`KNOBS`.
    n, runs, configs, every, equilibrate, seed, executor, cache, progress
        Of the default ensemble (:func:`bridges.ensemble.run`); simulation knobs change
        them as they say.
    n_boot : int
        Bootstrap replicates over configurations.

    Returns
    -------
    FidelityStudy
    """
    knobs = tuple(knobs)
    if not all(isinstance(k, Knob) for k in knobs):
        raise TypeError("knobs must be Knob objects (bridges.paper.fidelity.knob)")
    n_boot = check.count(n_boot, "n_boot", 2)
    common = {"n": n, "runs": runs, "configs": configs, "every": every,
              "equilibrate": equilibrate, "seed": seed, "executor": executor,
              "cache": cache, "progress": progress}
    default = Measurement()
    measured = [k for k in knobs if k.group == "measurement"]
    recorded = any(k.measurement.supports == "recorded" for k in measured)
    base = _ensemble_for(phi, Simulation(), **common, record_supports=recorded)
    analyses = list(dict.fromkeys([default.analysis] + [k.measurement.analysis
                                                        for k in measured]))
    records = _records(base, analyses)
    rng = np.random.default_rng(seed)
    count = len(base)
    picks = [rng.integers(0, count, count) for _ in range(n_boot)]
    reference = _bootstrap(records[default.analysis], default, picks)
    reference_err = _spread(reference)

    def row(k_group, k_name, k_value, values, boot, paired):
        out = {"group": k_group, "knob": k_name, "value": k_value,
               "configurations": len(paired[1]), "failed": ""}
        errors = _spread(boot)
        delta_err = (_spread(boot - reference) if paired[0]
                     else np.hypot(errors, reference_err))
        for j, q in enumerate(QUANTITIES):
            out[q], out[f"{q}_err"] = values[q], float(errors[j])
            out[f"d_{q}"] = values[q] - default_values[q]
            out[f"d_{q}_err"] = float(delta_err[j])
        return out

    default_values = measure(records[default.analysis], default)
    rows = [row("default", "default", "", default_values, reference,
                (True, records[default.analysis]))]
    rows[0].update({f"d_{q}_err": 0.0 for q in QUANTITIES})
    for k in knobs:
        if k.group == "measurement":
            chosen = records[k.measurement.analysis]
            values = measure(chosen, k.measurement)
            rows.append(row(k.group, k.name, k.value, values,
                            _bootstrap(chosen, k.measurement, picks), (True, chosen)))
            continue
        try:
            runs_k = _ensemble_for(phi, k.simulation, **common)
        except RuntimeError as error:  # failed or unreachable: reported, not fatal
            rows.append({"group": k.group, "knob": k.name, "value": k.value,
                         "configurations": 0, "failed": str(error),
                         **{f"{p}{q}{e}": math.nan for q in QUANTITIES
                            for p in ("", "d_") for e in ("", "_err")}})
            continue
        chosen = _records(runs_k, [default.analysis])[default.analysis]
        own = [rng.integers(0, len(chosen), len(chosen)) for _ in range(n_boot)]
        rows.append(row(k.group, k.name, k.value, measure(chosen, default),
                        _bootstrap(chosen, default, own), (False, chosen)))
    parameters = {"n": n, "runs": runs, "configs": configs, "every": every,
                  "equilibrate": equilibrate, "seed": seed, "n_boot": n_boot}
    return FidelityStudy(float(phi), tuple(rows), ensemble.burn_in(base), parameters)


# ---------------------------------------------------------------------------- the report
def chosen_knobs(simulation_knobs) -> tuple[Knob, ...]:
    """The knobs of a report: every measurement knob of :data:`KNOBS` (they re-analyse the
    default's configurations, at no simulation cost but the ``supports`` knob's record of
    the last cycle before each) and the simulation knobs asked for.

    Parameters
    ----------
    simulation_knobs : "all" or sequence of str
        :attr:`Knob.key` of each simulation knob to shake, or ``"all"``.

    Returns
    -------
    tuple of Knob
        In the order of :data:`KNOBS`.

    Raises
    ------
    ValueError
        For a key that names no simulation knob.
    """
    if simulation_knobs == "all":
        return KNOBS
    unknown = set(simulation_knobs) - {k.key for k in KNOBS if k.group == "simulation"}
    if unknown:
        raise ValueError(f"no simulation knob {sorted(unknown)}")
    return tuple(k for k in KNOBS if k.group == "measurement" or k.key in simulation_knobs)


def expected_time(knobs, seconds_per_cycle: float, workers: int, *, n: int, runs: int,
                  configs: int, every: int, equilibrate: int) -> str:
    """How long :func:`study` takes from an empty cache, in one line: the cycles of the
    default's and every simulation knob's ensemble, each scaled by its system size, spread
    over the workers.

    Parameters
    ----------
    knobs : sequence of Knob
    seconds_per_cycle : float
        Of one core for one shaking cycle of ``n`` grains.
    workers : int
        Cores the ensembles are shaken on.
    n, runs, configs, every, equilibrate
        Of the default ensemble, as in :func:`study`.

    Returns
    -------
    str
    """
    cycles = 0
    for k in [None] + [k for k in knobs if k.group == "simulation"]:
        s = k.simulation if k else Simulation()
        size = (s.n or n) / n
        cycles += runs * (equilibrate * s.equilibrate_scale + (configs - 1) * every) * size
    return (f"{len(knobs)} knobs ({sum(k.group == 'simulation' for k in knobs)} simulation); "
            f"expected about {cycles * seconds_per_cycle / workers / 60:.0f} min from an empty "
            f"cache ({cycles:.0f} grain-scaled cycles)")


def protocol_text(phi: float, *, n: int, runs: int, configs: int, every: int,
                  equilibrate: int) -> str:
    """The default ensemble in words, for the comment of a committed file: target φ, grains,
    runs by configurations, the cycles between them and the burn-in."""
    return (f"phi {phi}, N={n}, {runs} runs x {configs} configurations, every {every}, "
            f"burn-in {equilibrate}")


def provenance(scale: str, simulation_knobs, *, phi: float, n_boot: int, **protocol) -> str:
    """What made a study, for the comment of its committed files (:func:`kept_study`).

    Parameters
    ----------
    scale : str
        The parameter scale of the report.
    simulation_knobs : "all" or sequence of str
        As asked of :func:`chosen_knobs`.
    phi : float
    n_boot : int
    **protocol
        ``n``, ``runs``, ``configs``, ``every``, ``equilibrate`` (:func:`protocol_text`).

    Returns
    -------
    str
    """
    return (f"generated by notebooks/fidelity.py (bridges.paper.fidelity.study) at scale {scale}: "
            f"{protocol_text(phi, **protocol)}, {n_boot} bootstrap resamples; knobs: "
            f"{simulation_knobs}")


def default_text(result: FidelityStudy) -> str:
    """The φ the default ensemble reached against its target, and its configurations."""
    d = result.default
    return (f"default at target φ {result.phi}: measured φ {d['phi']:.4f} ± "
            f"{d['phi_err']:.4f}, {d['configurations']} configurations")


def burn_in_lines(result: FidelityStudy | None) -> list[str]:
    """Whether the default's φ is stationary before its first kept configuration (the
    stationarity test of :attr:`FidelityStudy.burn_in`, beside the calibration's burn-in
    for its φ), then the burn-in of each monodisperse calibration row from a fresh deposit
    (:func:`bridges.shaking.calibration_table`).

    Parameters
    ----------
    result : FidelityStudy or None
        None: the calibration rows alone (a study left out).

    Returns
    -------
    list of str
    """
    lines = []
    if result is not None:
        b, kept_from = result.burn_in, result.parameters["equilibrate"]
        lines.append(f"burn-in by the stationarity test: {b.burn_in} cycles (kept from "
                     f"{kept_from}); steady φ {b.steady_phi:.4f} ± {b.steady_phi_err:.4f}; "
                     f"reached before the first kept configuration: "
                     f"{b.reached_before(kept_from)}; the calibration's burn-in at N = 1630: "
                     f"{burn_in_for_phi(result.phi)} cycles")
    table = calibration_table()
    columns = ["amplitude", "mc_sweeps", "phi", "burn_in", "burn_in_phi"]
    for row in zip(*[table[c] for c in columns], table["diameter_sd"], strict=True):
        if row[-1] == 0:
            lines.append("calibration row A={:g}, {:g} sweeps: phi {:.4f}; from a fresh deposit "
                         "stationary after {:g} cycles at phi {:.4f}".format(*row[:-1]))
    return lines


def largest_effects(result: FidelityStudy, quantities=TABLE_QUANTITIES, *,
                    top: int = 3) -> list[str]:
    """Per quantity, the ``top`` knobs that move it most (:meth:`FidelityStudy.effects`),
    each change with its error bar: one line per quantity.

    Parameters
    ----------
    result : FidelityStudy
    quantities : sequence of str
        Keys of :data:`QUANTITIES`.
    top : int

    Returns
    -------
    list of str
    """
    effects = result.effects()
    lines = []
    for q in quantities:
        first = [e for e in effects if e["quantity"] == q][:top]
        lines.append(f"{QUANTITIES[q]:<24}" + "; ".join(
            f"{e['knob']} {e['value']}: {e['delta']:+.3f} ± {e['delta_err']:.3f}"
            for e in first))
    return lines


def beside_sources(result: FidelityStudy) -> list[str]:
    """The default's numbers in the terms of the paper's sources (fraction in bridges at its
    Z, p = e^-α, ν), then Z, fraction and p at each tolerance of the ``contact tol`` knobs.

    Parameters
    ----------
    result : FidelityStudy

    Returns
    -------
    list of str
    """
    d = result.default
    lines = [f"ours: fraction in bridges {d['fraction']:.3f} ± {d['fraction_err']:.3f} at Z = "
             f"{d['z']:.2f} (tol 1e-3); p = e^-α = {np.exp(-d['alpha']):.3f}; ν = "
             f"{d['nu']:.3f} ± {d['nu_err']:.3f}"]
    lines += [f"  tol {row['value']:>6}: Z = {row['z']:.2f}, fraction {row['fraction']:.3f}, "
              f"p = e^-α = {np.exp(-row['alpha']):.3f}"
              for row in result.rows if row["knob"] == "contact tol"]
    return lines
