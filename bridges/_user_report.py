"""The report on a user's packings: the paper's figures and fits on files a user brings.

One self-contained HTML page (figures embedded as PNG) with an interactive 3D view of the
largest and a typical bridge, P_lin(n) and α, P(n) of all bridges and τ, R_n and ν, p(b|n),
p(Θ|n) and <Θ²>(n) with the Eq. 1 fit, on the bridges of every configuration pooled: each
file is one, and each frame of a LAMMPS dump read with ``frame="all"``. Error bars are a
bootstrap over the configurations when there are at least two, else the fits' analytic
standard errors, and the page says which. A fit that cannot be made (too few bridges, too few
sizes) is reported in words, the rest of the page stands.

Lengths: b and R are drawn in mean grain diameters d of their own configuration (the table of
the page gives d in the file's length unit), so that files in different units, or of other
grain sizes, pool and compare with the paper; the exponents do not depend on the unit. The 3D
view shows the grains in the file's own length unit.
"""

from __future__ import annotations

import base64
import html
import io
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from bridges import _lammps, fits, plot, recipe, stats
from bridges import _validate as check
from bridges._clusters import BridgeSet, find_bridges
from bridges._io import atomic_write
from bridges._packing import Packing, _dump_frames, load
from bridges._supports import RULES
from bridges._table import BridgeTable
from bridges._version import __version__
from bridges._viewer import bridge_viewer
from bridges.imaging import read_geometry, read_volume, segment
from bridges.views import typical_bridge

PACKING_SUFFIXES = (".csv", ".npz")
SCAN_SUFFIXES = (".tif", ".tiff", ".npy")
MIN_PER_SIZE = 3
"""Fewest bridges of a size for its p(b|n), p(Θ|n), R_n and <Θ²> to be drawn."""
MAX_SIZES_SHOWN = 6
MAX_BRIDGES_IN_3D = 60
"""Bridges the 3D view holds: the largest, the typical ones, then the others by size."""


@dataclass(frozen=True)
class UserReport:
    """What :func:`packing_report` wrote.

    Attributes
    ----------
    path : Path
        The HTML file.
    files : int
        Files analysed.
    bridges : int
        Bridges found in all of them.
    fits : dict
        Each fitted quantity ("alpha", "tau", "nu", "a") to its line of the report: the value
        and error bar, or why it could not be fitted.
    configurations : int
        Packings analysed: one per file, or per frame of a dump read with ``frame="all"``.
    """

    path: Path
    files: int
    bridges: int
    fits: dict = field(default_factory=dict)
    configurations: int = 0


def _read(path: Path, voxel_size: float | None,
          dump_options: dict) -> list[tuple[Packing, str]]:
    """A packing file as it is (a dump: the frames asked for), a scan through
    :func:`bridges.segment`; each packing with how it was read."""
    suffix = path.suffix.lower()
    if suffix in PACKING_SUFFIXES:
        return [(load(path), "packing file")]
    if _lammps.is_dump(path):
        frames = _dump_frames(path, **dump_options)
        if dump_options.get("frame") == _lammps.FRAME_ALL:
            # a pour's dump starts from an empty box: such frames are no configuration
            frames = [(packing, frame) for packing, frame in frames if len(packing)]
            if not frames:
                raise ValueError(f"{path}: no frame holds any atom")
        return [(packing, f"LAMMPS dump, {frame.describe()}"
                 + (f", units {frame.units}" if frame.units else ""))
                for packing, frame in frames]
    if not (path.is_dir() or suffix in SCAN_SUFFIXES):
        raise ValueError(f"{path}: not a packing (.csv, .npz, a LAMMPS dump) or a scan "
                         f"(.tif, .tiff, .npy, a directory of TIFF slices)")
    stored = read_geometry(path) or {}
    size = voxel_size if voxel_size is not None else stored.get("voxel_size")
    if size is None:
        raise ValueError(f"{path}: a scan needs --voxel-size (no geometry file beside it)")
    origin = stored.get("origin", (0.0, 0.0, 0.0))
    packing = segment(read_volume(path), size, origin=origin)
    return [(packing, f"scan segmented at voxel size {size:g}")]


def _in_diameters(table: BridgeTable, diameter: float) -> BridgeTable:
    """``table`` with b and R in units of ``diameter``."""
    columns = {name: table[name] for name in table.columns}
    for name in ("base_extension", "end_to_end"):
        columns[name] = table[name] / diameter
    return BridgeTable(columns)


def _view_section(paths: Sequence[Path], packings: Sequence[Packing],
                  found: Sequence[BridgeSet], unit: str) -> str:
    """The interactive 3D view of the largest bridge of all files and of typical bridges of
    the same file, with the other bridges of that file by size."""
    holder = max(range(len(found)),
                 key=lambda k: (int(found[k].sizes.max()) if len(found[k]) else 0, -k))
    bridges, packing = found[holder], packings[holder]
    largest = bridges[int(np.argmax(bridges.sizes))]
    shown, lines = [largest], [f"It opens on the largest bridge of all files: {largest.kind}, "
                               f"n = {largest.size}, in {paths[holder]}."]

    def same(a, b) -> bool:  # a grain belongs to one bridge at most
        return a.members[0] in b.members

    for kind in ("linear", "complex"):
        typical, _ = _attempt(lambda kind=kind: typical_bridge(bridges, kind))
        if typical is None:
            lines.append(f"That file has no {kind} bridge of 4 grains or more to show as "
                         f"typical.")
        elif same(typical, largest):
            lines.append(f"The largest is also the file's typical {kind} bridge.")
        else:
            shown.append(typical)
            lines.append(f"Entry {len(shown)} of the list is a typical {kind} bridge "
                         f"(n = {typical.size}).")
    lines.append("Typical: of the bridges of a kind with 4 grains or more, the first of the "
                 "median size (bridges.views.typical_bridge). The other bridges of the file "
                 "follow, largest first. Members, base particles and the backbone are "
                 "coloured as in the paper's Fig. 1; drag to rotate, wheel to zoom.")
    others = sorted((b for b in bridges if not any(same(b, s) for s in shown)),
                    key=lambda b: -b.size)
    view = bridge_viewer(packing, [*shown, *others], max_bridges=MAX_BRIDGES_IN_3D,
                         unit=unit, order="given")
    body = "".join(f"<p>{html.escape(line)}</p>" for line in lines)
    return f"<section><h2>The bridges in 3D</h2>{body}{view.html}</section>"


def _png(figure: Figure) -> str:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _axes() -> tuple[Figure, object]:
    # a bare Figure (no pyplot): nothing is shown or kept open, and any backend works
    figure = Figure(figsize=(6, 4.2), constrained_layout=True)
    return figure, figure.add_subplot()


def _how(configurations: int, files: int, n_boot: int) -> str:
    if configurations >= 2 and files == configurations:
        return (f"Error bars of the fitted values: bootstrap over the {files} files "
                f"({n_boot} replicates, each file an independent configuration)")
    if configurations >= 2:
        return (f"Error bars of the fitted values: bootstrap over the {configurations} "
                f"configurations of {files} file(s) ({n_boot} replicates, each frame of a dump "
                f"an independent configuration: frames closer in time than the packing's "
                f"correlation time make these error bars too small)")
    return ("Error bars of the fitted values: the fits' analytic standard errors (one file: "
            "no bootstrap over files is possible; they treat bridges as independent)")


@dataclass(frozen=True)
class _Fitting:
    """How the report's fits get their error bars (:func:`bridges.recipe.estimate_fit`)."""

    n_boot: int
    seed: object
    unit: str  # what a configuration is: "files", or "configurations" (frames of dumps)

    def headline(self, quantity: str, tables: list) -> recipe.Estimate:
        return recipe.estimate(quantity, tables, n_boot=self.n_boot, seed=self.seed,
                               unit=self.unit)

    def other(self, quantity: str, fit, tables: list, method: str) -> recipe.Estimate:
        return recipe.estimate_fit(fit, tables, quantity=quantity, method=method,
                                   n_boot=self.n_boot, seed=self.seed, unit=self.unit)


def _sizes(tables: list, name: str) -> np.ndarray:
    """Sizes of linear bridges with at least MIN_PER_SIZE of them (finite ``name``)."""
    sizes, counts = np.unique(stats.column(tables, "size", "linear"), return_counts=True)
    return sizes[counts >= MIN_PER_SIZE][:MAX_SIZES_SHOWN].astype(np.int64)


def _moments(tables, name: str) -> stats.SizeMoments:
    moments = stats.mean_square(tables, name, min_count=MIN_PER_SIZE)
    keep = (moments.links > 0) & (moments.mean_square_err > 0)
    if keep.sum() < 3:
        raise ValueError(f"{int(keep.sum())} sizes with at least {MIN_PER_SIZE} linear "
                         f"bridges and a spread: at least 3 are needed")
    return stats.SizeMoments(*(getattr(moments, k)[keep] for k in
                               ("n", "count", "mean_square", "mean_square_err", "rms",
                                "rms_err")))


def _fit_eq1(tables):
    t = _moments(tables, "theta")
    return fits.fit_theta2(t.links, t.mean_square, weights=t.mean_square_err ** -2.0)


def _attempt(compute: Callable):
    try:
        return compute(), None
    except ValueError as error:
        return None, str(error)


def _section(title: str, figure: Figure | None, lines: Sequence[str]) -> str:
    body = "".join(f"<p>{html.escape(line)}</p>" for line in lines)
    image = "" if figure is None else (
        f"<img alt='{html.escape(title)}' src='data:image/png;base64,{_png(figure)}'>")
    return f"<section><h2>{html.escape(title)}</h2>{body}{image}</section>"


def _fit_line(found: recipe.Estimate):
    """The report's line of a fitted value, and the error its legend quotes."""
    if not math.isfinite(found.value):
        return f"{found.symbol}: cannot be fitted here ({found.note}).", None
    error = found.stderr if math.isfinite(found.stderr) else found.interval
    return f"{found}; {found.fit.n_used} {found.fit.unit}.", error


def packing_report(files, output, *, tol: float, rule: str = "lowest-centroid",
                   voxel_size: float | None = None, n_boot: int = 500,
                   seed=0, dump_options: dict | None = None) -> UserReport:
    """Run the paper's figures and fits on a user's packings and write one HTML report.

    Parameters
    ----------
    files : sequence of path-like
        Packings (``.csv``, ``.npz``, LAMMPS / LIGGGHTS dumps, read with
        :func:`bridges.load`) or scans (TIFF stack, directory of TIFF slices, ``.npy``;
        segmented with :func:`bridges.segment`), each an independent configuration (a dump
        read with ``frame="all"``: each of its frames); their bridges are pooled.
    output : path-like
        The HTML file to write (atomically); its directory must exist.
    tol : float
        Relative contact gap tolerance (no default: it sets every bridge statistic).
    rule : {"lowest-centroid", "lowest-separation"}
        Stabilising-triplet rule.
    voxel_size : float, optional
        Voxel size of the scans; default: the geometry file beside each scan.
    n_boot : int
        Bootstrap replicates (with two files or more).
    seed : int, optional
        Seed of the bootstrap.
    dump_options : dict, optional
        ``frame``, ``radius`` and ``floor`` of :func:`bridges.read_lammps_dump`, for the
        dumps among ``files`` (the other files ignore them). With ``frame="all"``, frames
        without atoms (the start of a pour) are left out.

    Returns
    -------
    UserReport

    Raises
    ------
    TypeError, ValueError, FileNotFoundError
        Bad arguments or an unreadable file; nothing is written then.
    """
    if isinstance(files, str | os.PathLike) or not isinstance(files, Sequence):
        raise TypeError("files must be a sequence of paths")
    if not files:
        raise ValueError("give at least one file")
    tol = check.tol(tol)
    rule = check.choice(rule, RULES, "rule")
    n_boot = check.count(n_boot, "n_boot", minimum=2, maximum=check.MAX_REPLICATES)
    if voxel_size is not None:
        voxel_size = check.positive(voxel_size, "voxel_size")
    output = Path(output)
    if output.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"the report must be an .html file, got {output}")
    if not output.parent.is_dir():
        raise FileNotFoundError(f"no directory {output.parent} for the report")
    paths = [Path(f) for f in files]
    for path in paths:
        if not path.exists():
            raise FileNotFoundError(f"no such file: {path}")
    dump_options = dict(dump_options or {})
    unknown = sorted(set(dump_options) - {"frame", "radius", "floor"})
    if unknown:
        raise TypeError(f"dump_options takes frame, radius and floor, not {unknown}")
    # everything is read and analysed before anything is written
    read = [(path, packing, how) for path in paths
            for packing, how in _read(path, voxel_size, dump_options)]
    found = [find_bridges(packing, tol=tol, rule=rule) for _, packing, _ in read]
    # b and R in mean diameters of each configuration (the module docstring)
    diameters = [2.0 * float(packing.radii.mean()) if len(packing) else 1.0
                 for _, packing, _ in read]
    tables = [_in_diameters(b.table(), d) for b, d in zip(found, diameters, strict=True)]
    total = sum(len(b) for b in found)
    rows = "".join(
        f"<tr><td>{html.escape(str(path))}</td><td>{html.escape(how)}</td>"
        f"<td>{len(packing)}</td><td>{d:.4g}</td><td>{len(b)}</td>"
        f"<td>{int(b.linear.sum())}</td><td>{int((~b.linear).sum())}</td>"
        f"<td>{b.fraction_in_bridges:.3f}</td></tr>"
        for (path, packing, how), b, d in zip(read, found, diameters, strict=True))
    fitting = _Fitting(n_boot, seed, "files" if len(tables) == len(paths) else "configurations")
    sections, quoted = [], {}
    if total == 0:
        sections.append(_section("No bridges", None, [
            f"No bridges were found in {len(read)} configuration(s) at tol {tol:g} with the "
            f"{rule} rule: no grain is stabilised by a grain it stabilises. There is nothing "
            f"to fit or draw. A larger tolerance finds more contacts, hence more supports."]))
    else:
        sections.append(_view_section([path for path, _, _ in read],
                                      [packing for _, packing, _ in read], found,
                                      "the file's length unit"))
        sections.extend(_analyses(tables, fitting, tol, rule, quoted, "d"))
    page = _page(len(read), tol, rule, rows, total, _how(len(tables), len(paths), n_boot),
                 sections)
    with atomic_write(output, "w") as handle:
        handle.write(page)
    return UserReport(output, len(paths), total, quoted, configurations=len(read))


def _analyses(tables: list, fitting: _Fitting, tol: float, rule: str,
              quoted: dict, length_unit: str) -> list[str]:
    sections = []
    described = {"tol": tol, "rule": rule, "configurations": len(tables)}
    for kind, key, log_x in (("linear", "alpha", False), ("all", "tau", True)):
        distribution, reason = _attempt(lambda kind=kind: stats.size_distribution(tables, kind))
        found = fitting.headline(key, tables)
        line, error = _fit_line(found)
        quoted[key] = line
        figure = None
        if distribution is not None:
            figure, ax = _axes()
            plot.size_distribution(distribution, found.fit, ax=ax, log_x=log_x, error=error)
            plot.describe(ax, **described)
        title = ("P_lin(n) of linear bridges and the exponential law (α)" if kind == "linear"
                 else f"P(n) of all bridges and the power law for n ≥ {recipe.TAU_N_MIN} (τ)")
        sections.append(_section(title, figure,
                                 [line] if distribution is not None else
                                 [line, f"No distribution to draw: {reason}."]))

    sections.append(_moment_section(
        tables, described, quoted, "end_to_end", "nu", fitting.headline("nu", tables),
        lambda ax, moments, fit, error: plot.end_to_end(moments, fit, ax=ax, error=error),
        "R_n, the rms end-to-end distance of linear bridges (ν)", []))

    for name, symbol, unit, angle in (("base_extension", "b", length_unit, False),
                                      ("theta", r"\Theta", "", True)):
        sizes = _sizes(tables, name)
        title = ("p(b|n), the base extension of linear bridges of size n" if not angle
                 else "p(Θ|n), the orientation of linear bridges of size n")
        if len(sizes) == 0:
            sections.append(_section(title, None, [
                f"Not drawn: no size has {MIN_PER_SIZE} linear bridges or more."]))
            continue
        histograms, reason = _attempt(lambda name=name, sizes=sizes: (
            stats.conditional(tables, name, sizes=sizes, bins=12),
            stats.pooled(tables, name, bins=12)))
        if histograms is None:
            sections.append(_section(title, None, [f"Not drawn: {reason}."]))
            continue
        figure, ax = _axes()
        plot.conditional(histograms[0], name=symbol, unit=unit, angle=angle, ax=ax,
                         pooled=histograms[1])
        plot.describe(ax, **described, where="upper right")
        sections.append(_section(title, figure, [
            f"Sizes with at least {MIN_PER_SIZE} linear bridges (at most {MAX_SIZES_SHOWN}); "
            f"the black line pools every size."]))

    eq1 = fitting.other("a", _fit_eq1, tables,
                        f"weighted LSQ of Eq. 1 on <Θ²>(n − 1), sizes with at least "
                        f"{MIN_PER_SIZE} linear bridges")
    sections.append(_moment_section(
        tables, described, quoted, "theta", "a", eq1,
        lambda ax, moments, fit, error: plot.theta2(moments, fit, ax=ax, error=error),
        "<Θ²>(n) of linear bridges and the fit of Eq. 1",
        ["Eq. 1 is fitted against s = n − 1; its fit can have two minima in a of similar "
         "depth, so read the bootstrap interval where there is one."]))
    return sections


def _moment_section(tables, described: dict, quoted: dict, column: str, key: str,
                    found: recipe.Estimate, panel, title: str, notes: list[str]) -> str:
    """A section of a size moment (R_n or <Θ²>) and its fit: drawn when the moments exist,
    the fit quoted, or the reason it could not be made said in words."""
    moments, reason = _attempt(lambda: _moments(tables, column))
    line, error = _fit_line(found)
    quoted[key] = line
    figure = None
    if moments is not None:
        figure, ax = _axes()
        panel(ax, moments, found.fit, error)
        plot.describe(ax, **described, where="lower right")
    elif math.isfinite(found.value):
        line = f"{line} No moments to draw: {reason}."
    return _section(title, figure, [line, *notes])


def _page(configurations: int, tol, rule, rows, total, how, sections) -> str:
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>bridges report</title>
<style>
body {{ font-family: sans-serif; max-width: 60em; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 0.2em 0.5em; }}
section {{ border-top: 1px solid #ccc; margin-top: 1.5em; }} img {{ max-width: 100%; }}
</style></head><body>
<h1>Bridges in {configurations} packing(s)</h1>
<p>bridges {html.escape(__version__)}; contacts where the gap is below {tol:g} × (r_i + r_j);
stabilising triplets by the {html.escape(rule)} rule; bridges of every configuration pooled
({total} in all). {html.escape(how)}. Error bars on the points are counting errors.</p>
<p>Lengths: the base extension b and the end-to-end distance R are in mean grain diameters d
of their own configuration (d below, in the file's length unit: for a LAMMPS dump its
<code>units</code> style), not in the files' units; Θ is an angle, the exponents α, τ, ν and
the a of Eq. 1 have no unit.</p>
<table><tr><th>file</th><th>read as</th><th>grains</th><th>mean diameter d (file's unit)</th>
<th>bridges</th><th>linear</th><th>complex</th><th>fraction of grains in bridges</th></tr>
{rows}</table>
{"".join(sections)}
</body></html>
"""
