"""Headline numbers of the reports: written by each figure notebook, gathered by ``results``.

Every figure notebook records the numbers it reproduces (α, τ, ν, φ, ...) with
:func:`record`, one CSV per notebook and scale (:func:`results_dir`): the quick scale's under
``build/results/``, rebuilt by every ``make figures``; the paper scale's committed under
``paper/data/headlines/``, beside the data they come from, so that the table shows them
without hours of shaking. The ``results`` notebook reads both with :func:`gather` (the paper
scale's first; a scale not built in this checkout keeps its rows of the committed table) and
sets them beside the paper's values
(``paper/reference_values.toml``, read only there, with :func:`read_reference`, and by the
fidelity report for the reference band of its α(Z) figure):
:func:`compare` pairs them and :func:`write_comparison` writes the table. A number is keyed
by the system it is of and the quantity: ``system`` uses the names of the reference file
(``"simulation.0.62"``, ``"experiment.mono"``, ...), so that a row finds its paper value, and
may carry a suffix after a colon for a variant the paper does not have
(``"experiment.mono:truth"`` for the true packing of a segmented scan).

:func:`verdicts` turns the table into one verdict per quantity and family of systems
(simulation, experiment): reproduced within ``z`` standard errors, or not, by how much, and
which reconstructed choices move the quantity most (the knob effects of the fidelity study,
:func:`read_effects`). The paper's values stay outcomes: nothing here feeds back into a run.
"""

from __future__ import annotations

import csv
import io
import math
import os
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from bridges import _validate as check
from bridges import paths
from bridges._format import value_with_error
from bridges._io import atomic_write

__all__ = ["Comparison", "Headline", "KnobEffect", "Reference", "Verdict", "compare",
           "deviation", "gather", "read_effects", "read_reference", "record", "results_dir",
           "verdicts", "write_comparison"]


@dataclass(frozen=True)
class Headline:
    """One reproduced number.

    Attributes
    ----------
    system : str
        What it is of, e.g. ``"simulation.0.62"`` or ``"experiment.mono:truth"``.
    quantity : str
        e.g. ``"alpha"``, ``"tau"``, ``"nu"``, ``"phi"``.
    value, stderr : float
        The number and its error bar (NaN when there is none).
    method : str
        How it was obtained, e.g. ``"MLE n = 2..10, bootstrap over 32 configurations"``.
    source : str
        The notebook (or command) that computed it.
    scale : str
        ``"quick"`` or ``"paper"``: the parameter scale of the run.
    """

    system: str
    quantity: str
    value: float
    stderr: float
    method: str
    source: str
    scale: str

    def __post_init__(self):
        for name in ("system", "quantity", "method", "source", "scale"):
            if not isinstance(getattr(self, name), str):
                raise TypeError(f"{name} must be a string, got {getattr(self, name)!r}")
        for name in ("value", "stderr"):
            number = getattr(self, name)
            if not check._is_real(number):
                raise TypeError(f"{name} must be a real number, got {number!r}")
            object.__setattr__(self, name, float(number))
        if not self.system or not self.quantity:
            raise ValueError("system and quantity must not be empty")


_FIELDS = tuple(item.name for item in fields(Headline))


SCALES = ("paper", "quick")
"""The parameter scales, in the order the table shows their rows."""


def results_dir(scale: str = "quick") -> Path:
    """Where the headline CSVs of a scale go: ``paper/data/headlines`` for the paper scale
    (committed), ``build/results`` for the quick scale and any other (built by every run)."""
    if not isinstance(scale, str) or not scale:
        raise ValueError(f"scale must be a non-empty string, got {scale!r}")
    return paths.ROOT / "paper" / "data" / "headlines" if scale == "paper" else (
        paths.BUILD / "results")


def record(source: str, headlines, directory: str | os.PathLike | None = None, *,
           scale: str | None = None) -> Path:
    """Write the headline numbers of one notebook, replacing its earlier ones (atomically).

    Parameters
    ----------
    source : str
        The notebook's name; the file is ``<directory>/<source>.csv``.
    headlines : iterable of Headline
        All of one scale.
    directory : path, optional
        Default :func:`results_dir` of their scale.
    scale : str, optional
        The scale, needed only to place an empty list; by default the headlines'.

    Returns
    -------
    Path
        The file written.
    """
    if not isinstance(source, str) or not source or os.sep in source:
        raise ValueError(f"source must be a plain file stem, got {source!r}")
    rows = list(headlines)
    if not all(isinstance(row, Headline) for row in rows):
        raise TypeError("headlines must be Headline objects")
    scales = {row.scale for row in rows} | ({scale} if scale is not None else set())
    if len(scales) > 1:
        raise ValueError(f"headlines of one record must be of one scale, got {sorted(scales)}")
    directory = (Path(directory) if directory is not None else
                 results_dir(scales.pop() if scales else "quick"))
    directory.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=_FIELDS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({name: (repr(value) if isinstance(value, float) else value)
                         for name, value in asdict(row).items()})
    path = directory / f"{source}.csv"
    with atomic_write(path, "w") as handle:
        handle.write(buffer.getvalue())
    return path


def _kept_rows(path: Path, scale: str) -> list[Headline]:
    """The rows of ``scale`` in a table of :func:`write_comparison` (its CSV)."""
    with open(path, encoding="utf-8", newline="") as handle:
        return [Headline(row["system"], row["quantity"], float(row["value"]),
                         float(row["stderr"]), row["method"], row["source"], row["scale"])
                for row in csv.DictReader(handle) if row["scale"] == scale and row["value"]]


def gather(directory: str | os.PathLike | None = None, *,
           kept: str | os.PathLike | None = None) -> list[Headline]:
    """Every headline of every notebook's CSV in ``directory``, sorted by system, quantity,
    scale (:data:`SCALES` order) and source.

    Parameters
    ----------
    directory : path-like, optional
        By default the :func:`results_dir` of every scale.
    kept : path-like, optional
        With the default directories: the CSV of the table as it stands
        (:func:`write_comparison`, ``paper/results.csv``), whose rows of a scale stand in
        for that scale's when its directory holds no CSV, so that a build of one scale
        keeps the other's rows as they were.

    Raises
    ------
    ValueError
        For a CSV whose columns are not those of :class:`Headline`, or unreadable numbers.
    """
    directories = ({None: Path(directory)} if directory is not None else
                   {scale: results_dir(scale) for scale in SCALES})
    headlines = []
    for scale, folder in directories.items():
        files = sorted(folder.glob("*.csv"))
        if not files and scale is not None and kept is not None and Path(kept).is_file():
            headlines += _kept_rows(Path(kept), scale)
        for path in files:
            with open(path, encoding="utf-8", newline="") as handle:
                reader = csv.DictReader(handle)
                if tuple(reader.fieldnames or ()) != _FIELDS:
                    raise ValueError(f"{path}: columns {reader.fieldnames}, expected {_FIELDS}")
                for line, row in enumerate(reader, start=2):
                    try:
                        row["value"], row["stderr"] = float(row["value"]), float(row["stderr"])
                    except ValueError:
                        raise ValueError(f"{path}:{line}: unreadable number") from None
                    headlines.append(Headline(**row))
    order = {scale: k for k, scale in enumerate(SCALES)}
    return sorted(headlines, key=lambda h: (h.system, h.quantity, order.get(h.scale, len(order)),
                                            h.source))


def deviation(value: float, stderr: float, reference: float, reference_stderr: float) -> float:
    """(value - reference) in units of the combined error; NaN when there is no error."""
    combined = math.hypot(stderr, reference_stderr)
    if not combined > 0:
        return math.nan
    return (value - reference) / combined


# ------------------------------------------------------------------ the results table
NOT_REPRODUCED = "not reproduced (no report records it)"


@dataclass(frozen=True)
class Reference:
    """One number the paper quotes.

    Attributes
    ----------
    system, quantity : str
        As in :class:`Headline` (``"simulation.0.62"``, ``"alpha"``).
    value, stderr : float
        The paper's number and its "±" (NaN when it gives none).
    where : str
        Where the paper states it.
    fit : str
        The paper's fit range, when it states one ("" otherwise).
    """

    system: str
    quantity: str
    value: float
    stderr: float
    where: str
    fit: str


def read_reference(path: str | os.PathLike) -> list[Reference]:
    """The paper's numbers from a TOML file such as ``paper/reference_values.toml``.

    Every table entry with a ``value`` key is a number; its key is the quantity and the
    dotted path of the table holding it is the system (``[simulation."0.62"]`` ->
    ``"simulation.0.62"``). ``stderr``, ``where`` and ``fit`` are optional.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    list of Reference
        In the file's order.

    Raises
    ------
    ValueError
        A file that is not TOML, or an entry whose value or stderr is not a number.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not TOML ({error})") from None
    references: list[Reference] = []

    def walk(table: dict, system: tuple[str, ...]) -> None:
        for key, entry in table.items():
            if not isinstance(entry, dict):
                continue
            if "value" not in entry:
                walk(entry, (*system, key))
                continue
            numbers = [entry["value"], entry.get("stderr", math.nan)]
            if not all(check._is_real(number) for number in numbers):
                raise ValueError(f"{path}: {'.'.join((*system, key))}: value and stderr "
                                 f"must be numbers")
            references.append(Reference(".".join(system), key, float(numbers[0]),
                                        float(numbers[1]), str(entry.get("where", "")),
                                        str(entry.get("fit", ""))))

    walk(data, ())
    return references


@dataclass(frozen=True)
class Comparison:
    """One row of the results table: a paper number, a reproduced one, or both.

    ``reference`` is None for a reproduced number the paper does not quote (a variant such
    as ``"experiment.mono:truth"``, or a quantity it has no value for); ``headline`` is None
    for a paper number no report reproduced. ``deviation`` is (reproduced - paper) in units
    of the combined error, the root sum of squares of the error bars that are known (NaN when
    either number is missing or neither has an error bar).
    """

    reference: Reference | None
    headline: Headline | None
    deviation: float

    @property
    def system(self) -> str:
        return (self.headline or self.reference).system

    @property
    def quantity(self) -> str:
        return (self.headline or self.reference).quantity


def _known(stderr: float) -> float:
    return 0.0 if math.isnan(stderr) else stderr


def compare(references, headlines) -> list[Comparison]:
    """Set each paper number beside the reproduced ones of the same system and quantity.

    Parameters
    ----------
    references : iterable of Reference
        From :func:`read_reference`.
    headlines : iterable of Headline
        From :func:`gather`.

    Returns
    -------
    list of Comparison
        Per paper number, in the reference's order: one row per headline of its system and
        quantity (several when several reports record it), or one row without a headline;
        then, right after the rows of their base system, the variants (``system:variant``)
        of the same quantity; last, the headlines that match no paper number at all.
    """
    references = list(references)
    headlines = list(headlines)
    if not all(isinstance(r, Reference) for r in references):
        raise TypeError("references must be Reference objects (from read_reference)")
    if not all(isinstance(h, Headline) for h in headlines):
        raise TypeError("headlines must be Headline objects (from gather)")
    used: set[int] = set()
    rows: list[Comparison] = []
    for reference in references:
        key = (reference.system, reference.quantity)
        same = [k for k, h in enumerate(headlines) if (h.system, h.quantity) == key]
        variants = [k for k, h in enumerate(headlines)
                    if h.quantity == reference.quantity
                    and h.system.partition(":")[0] == reference.system and ":" in h.system]
        if not same:
            rows.append(Comparison(reference, None, math.nan))
        for k in same:
            h = headlines[k]
            # a missing error bar counts as none: the other alone is the combined error
            rows.append(Comparison(reference, h, deviation(
                h.value, _known(h.stderr), reference.value, _known(reference.stderr))))
        rows.extend(Comparison(None, headlines[k], math.nan) for k in variants
                    if k not in used)
        used.update(same)
        used.update(variants)
    rows.extend(Comparison(None, h, math.nan) for k, h in enumerate(headlines)
                if k not in used)
    return rows


def _number(value: float, stderr: float = math.nan, error_digits: int = 2) -> str:
    """``value ± stderr`` as every report prints it, blank for a missing value."""
    return "" if math.isnan(value) else value_with_error(value, stderr, error_digits)


_CSV_COLUMNS = ("system", "quantity", "paper_value", "paper_stderr", "paper_fit", "paper_where",
                "value", "stderr", "method", "source", "scale", "deviation")


def _csv_row(row: Comparison) -> dict:
    r, h = row.reference, row.headline
    return {"system": row.system, "quantity": row.quantity,
            "paper_value": repr(r.value) if r else "", "paper_stderr": repr(r.stderr) if r else "",
            "paper_fit": r.fit if r else "", "paper_where": r.where if r else "",
            "value": repr(h.value) if h else "", "stderr": repr(h.stderr) if h else "",
            "method": h.method if h else NOT_REPRODUCED, "source": h.source if h else "",
            "scale": h.scale if h else "", "deviation": repr(row.deviation)}


def _markdown(rows: list[Comparison], title: str, generator: str,
              verdicts: Sequence[Verdict] = (), verdict_note: str = "") -> str:
    reproduced = sum(1 for row in rows if row.reference and row.headline)
    quoted = len({(row.system, row.quantity) for row in rows if row.reference})
    scales = sorted({row.headline.scale for row in rows if row.headline})
    lines = [f"# {title}", "",
             f"<!-- Generated by {generator}; do not edit by hand: `make figures` rewrites "
             f"it. -->",
             f"*Generated by `{generator}` from `paper/reference_values.toml` and the headline "
             f"numbers the reports record (`build/results/*.csv` at the quick scale, the "
             f"committed `paper/data/headlines/*.csv` at the paper scale, whose row comes "
             f"first); do not edit by hand.*", "",
             f"{quoted} numbers quoted by the paper, {reproduced} reproduced; parameter "
             f"scale of the runs: {', '.join(scales) or 'none'}. Deviation: (reproduced − "
             f"paper) / √(σ_reproduced² + σ_paper²), a missing error bar counted as 0; blank "
             f"where either number or both error bars are missing.", ""]
    if verdicts:
        lines += ["## Verdict per quantity", ""]
        lines += [f"- **{v.family} {v.quantity}**: {v.text}." for v in verdicts]
        lines += ["", verdict_note, ""] if verdict_note else [""]
        lines += ["## The table", ""]
    lines += ["| system | quantity | paper | where | reproduced | method (fit, range, error "
             "bar) | report | scale | deviation (σ) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        r, h = row.reference, row.headline
        # the paper quotes one significant digit of its errors
        paper = (_number(r.value, r.stderr, 1) + (f" ({r.fit})" if r.fit else "")) if r else "—"
        cells = [row.system, row.quantity, paper, r.where if r else "",
                 _number(h.value, h.stderr) if h else "",
                 h.method if h else NOT_REPRODUCED, h.source if h else "",
                 h.scale if h else "",
                 "" if math.isnan(row.deviation) else f"{row.deviation:+.1f}"]
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ verdicts
@dataclass(frozen=True)
class KnobEffect:
    """The change of one quantity when one reconstructed choice is changed (fidelity study).

    Attributes
    ----------
    quantity : str
        As in :class:`Headline` (``"alpha"``, ``"fraction_in_bridges"``...).
    knob, value : str
        The choice and its new value (``"contact tol"``, ``"0.01"``).
    delta, delta_err : float
        The change from the default and its error bar.
    """

    quantity: str
    knob: str
    value: str
    delta: float
    delta_err: float

    @property
    def label(self) -> str:
        return f"{self.knob} {self.value}".strip()


def read_effects(path: str | os.PathLike) -> list[KnobEffect]:
    """The knob effects written by :meth:`bridges.paper.fidelity.FidelityStudy.effects_csv`
    (columns ``quantity``, ``knob``, ``value``, ``delta``, ``delta_err``; others ignored;
    ``#`` lines are comments).

    Raises
    ------
    ValueError
        A file without those columns or with unreadable numbers.
    """
    path = Path(path)
    with open(path, encoding="utf-8", newline="") as handle:
        reader = csv.DictReader(line for line in handle if not line.startswith("#"))
        wanted = ("quantity", "knob", "value", "delta", "delta_err")
        if not set(wanted) <= set(reader.fieldnames or ()):
            raise ValueError(f"{path}: columns {reader.fieldnames}, need {list(wanted)}")
        effects = []
        for line, row in enumerate(reader, start=2):
            try:
                numbers = float(row["delta"]), float(row["delta_err"])
            except ValueError:
                raise ValueError(f"{path}:{line}: unreadable number") from None
            effects.append(KnobEffect(row["quantity"], row["knob"], row["value"], *numbers))
    return effects


@dataclass(frozen=True)
class Verdict:
    """Whether one quantity of one family of systems is reproduced.

    Attributes
    ----------
    family : str
        ``"simulation"`` or ``"experiment"`` (the part of ``system`` before the first dot).
    quantity : str
    reproduced : bool or None
        True when every compared value is within ``z`` combined standard errors of the
        paper's, False when one is not, None when nothing could be tested (no paper value,
        or no error bar on either side).
    deviations : tuple of float
        The deviations (σ) of the compared rows.
    text : str
        The verdict in words, with the choices that move the quantity most.
    """

    family: str
    quantity: str
    reproduced: bool | None
    deviations: tuple
    text: str


def _range(values, digits: str) -> str:
    low, high = min(values), max(values)
    return f"{low:{digits}}" if low == high else f"{low:{digits}} to {high:{digits}}"


def _movers(effects: list[KnobEffect], quantity: str, sign: float, top: int) -> str:
    """The ``top`` largest effects on ``quantity``, each marked when it moves towards the
    paper (against the sign of the deviation)."""
    chosen = sorted((e for e in effects if e.quantity == quantity and math.isfinite(e.delta)),
                    key=lambda e: -abs(e.delta))[:top]
    if not chosen:
        return ""
    parts = []
    for e in chosen:
        towards = sign != 0 and e.delta * sign < 0 and abs(e.delta) > 2 * e.delta_err
        parts.append(f"{e.label} ({e.delta:+.3g} ± {e.delta_err:.2g}"
                     f"{', towards the paper' if towards else ''})")
    return "; the choices that move it most: " + ", ".join(parts)


def verdicts(rows, effects=(), *, z: float = 2.0, top: int = 3,
             explain: Callable[[str, list[float]], str] | None = None) -> list[Verdict]:
    """One verdict per (family, quantity) of the results table.

    Parameters
    ----------
    rows : iterable of Comparison
        From :func:`compare`; variants (``system:variant``) are left out.
    effects : iterable of KnobEffect
        Knob effects of the fidelity study (simulations): the ``top`` largest of each
        quantity are named in its simulation verdict.
    z : float
        Standard errors within which a value counts as reproduced.
    top : int
        How many choices to name.
    explain : callable, optional
        ``explain(quantity, paper_values)`` gives a clause that says why a value can or
        cannot be reached (e.g. :func:`bridges.paper.alpha_vs_z.reach` over the generators'
        α(Z)); it is appended to each verdict of a quantity with paper values, and an empty
        clause appends nothing.

    Returns
    -------
    list of Verdict
        In the order the quantities first appear in ``rows``.
    """
    rows = list(rows)
    if not all(isinstance(row, Comparison) for row in rows):
        raise TypeError("rows must be Comparison objects (from compare)")
    z = check.real(z, "z")
    top = check.count(top, "top", 0)
    effects = list(effects)
    if not all(isinstance(e, KnobEffect) for e in effects):
        raise TypeError("effects must be KnobEffect objects (from read_effects)")
    groups: dict[tuple[str, str], list[Comparison]] = {}
    for row in rows:
        family = row.system.partition(".")[0]
        if ":" in row.system or family not in ("simulation", "experiment"):
            continue
        groups.setdefault((family, row.quantity), []).append(row)
    # what the paper says without a system of its own ("linear bridges predominate...")
    qualitative = {row.quantity: row.reference.value for row in rows
                   if row.reference and row.system == "qualitative"}
    out = []
    for (family, quantity), group in groups.items():
        # read from the paper-scale rows where there are any (the quick scale is a stand-in)
        scaled = [row for row in group if row.headline and row.headline.scale == "paper"]
        if scaled:
            group = scaled + [row for row in group if not row.headline]
        ours = [row.headline.value for row in group if row.headline]
        paper = ([row.reference.value for row in group if row.reference]
                 or ([qualitative[quantity]] if quantity in qualitative else []))
        tested = [row for row in group if row.headline and math.isfinite(row.deviation)]
        deviations = tuple(row.deviation for row in tested)
        if not ours:
            continue
        if tested:
            worst = max(deviations, key=abs)
            reproduced = all(abs(d) <= z for d in deviations)
            where = f"{len(tested)} value{'s' if len(tested) > 1 else ''}"
            text = (f"reproduced within {z:g}σ ({where}, {_range(deviations, '+.1f')}σ)"
                    if reproduced else
                    f"not reproduced: {_range(deviations, '+.1f')}σ over {where} "
                    f"(ours {_range(ours, '.3g')}, paper {_range(paper, '.3g')})")
            sign = math.copysign(1.0, worst)
        else:
            reproduced, sign = None, 0.0
            text = (f"not tested (no error bar): ours {_range(ours, '.3g')}, paper "
                    f"{_range(paper, '.3g')}" if paper else
                    f"no paper value: ours {_range(ours, '.3g')}")
        if scaled:
            text += " at the paper scale"
        if family == "simulation":
            text += _movers(effects, quantity, 0.0 if reproduced else sign, top)
        why = explain(quantity, paper) if explain is not None and paper else ""
        if why:
            text += f"; {why}"
        out.append(Verdict(family, quantity, reproduced, deviations, text))
    return out


def write_comparison(rows, markdown: str | os.PathLike, csv_path: str | os.PathLike, *,
                     title: str = "The paper's numbers and the reproduced ones",
                     generator: str = "notebooks/results.py",
                     verdicts: Sequence[Verdict] = (),
                     verdict_note: str = "") -> tuple[Path, Path]:
    """Write the results table as Markdown and as CSV, each atomically.

    Parameters
    ----------
    rows : iterable of Comparison
        From :func:`compare`.
    markdown, csv_path : path-like
        The two files to write (their directory must exist).
    title : str
        Heading of the Markdown file.
    generator : str
        What wrote it, named in the header that says the file is generated.
    verdicts : sequence of Verdict
        From :func:`verdicts`: a section before the table, one line each.
    verdict_note : str
        A paragraph under the verdicts (e.g. where the knob effects come from).

    Returns
    -------
    (Path, Path)
        The Markdown and the CSV file.
    """
    rows = list(rows)
    if not all(isinstance(row, Comparison) for row in rows):
        raise TypeError("rows must be Comparison objects (from compare)")
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=_CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(_csv_row(row) for row in rows)
    markdown, csv_path = Path(markdown), Path(csv_path)
    with atomic_write(csv_path, "w") as handle:
        handle.write(buffer.getvalue())
    with atomic_write(markdown, "w") as handle:
        handle.write(_markdown(rows, title, generator, verdicts, verdict_note))
    return markdown, csv_path
