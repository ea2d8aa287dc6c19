"""``reports/index.html``: every executed report, a thumbnail of its main figure and its
headline numbers."""

from __future__ import annotations

import base64
import html
import io
import json
import os
from pathlib import Path

from bridges import paths
from bridges._io import atomic_write
from bridges.paper import results

THUMBNAIL_WIDTH = 320
"""Width in pixels of the index's thumbnails."""


def _notebook(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: not a readable notebook ({error})") from None


def _title(notebook: dict, fallback: str) -> str:
    """The first Markdown heading of the notebook."""
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") == "markdown":
            for line in "".join(cell.get("source", "")).splitlines():
                if line.startswith("#"):
                    return line.lstrip("#").strip()
    return fallback


def main_figure(notebook: dict) -> bytes | None:
    """The PNG of the first image a notebook's cells output (the figure it draws first),
    or None when it outputs none.

    Parameters
    ----------
    notebook : dict
        An executed notebook, as read from its ``.ipynb`` JSON.

    Returns
    -------
    bytes or None
    """
    if not isinstance(notebook, dict):
        raise TypeError(f"notebook must be the dict of an .ipynb file, got "
                        f"{type(notebook).__name__}")
    for cell in notebook.get("cells", []):
        for output in cell.get("outputs", []):
            data = output.get("data", {}).get("image/png")
            if data:
                return base64.b64decode("".join(data) if isinstance(data, list) else data)
    return None


def _thumbnail(png: bytes) -> bytes:
    # Pillow comes with matplotlib
    from PIL import Image

    image = Image.open(io.BytesIO(png))
    height = max(1, round(image.height * THUMBNAIL_WIDTH / image.width))
    small = image.convert("RGB").resize((THUMBNAIL_WIDTH, height), Image.Resampling.LANCZOS)
    buffer = io.BytesIO()
    small.save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def _headline_list(headlines: list[results.Headline]) -> str:
    if not headlines:
        return "<p class='none'>records no headline numbers</p>"
    items = [f"<li><b>{html.escape(h.quantity)}</b> ({html.escape(h.system)}) = "
             f"{html.escape(results._number(h.value, h.stderr))} <span class='method'>"
             f"{html.escape(h.method)}</span></li>" for h in headlines]
    return "<ul>" + "".join(items) + "</ul>"


def write_index(reports: str | os.PathLike | None = None,
                headlines: str | os.PathLike | None = None,
                output: str | os.PathLike | None = None,
                results_table: str | os.PathLike | None = None) -> Path:
    """Write the index of the reports: for each, its title, a thumbnail of its main figure
    and its headline numbers; self-contained (thumbnails embedded), written atomically.

    A report is an ``.html`` file in ``reports`` with its executed ``.ipynb`` beside it; the
    thumbnail is the first image its cells output (:func:`main_figure`), its headline
    numbers those its notebook recorded (:func:`bridges.paper.results.record`).

    Parameters
    ----------
    reports : path-like, optional
        Directory of the reports; default ``reports/`` of the project.
    headlines : path-like, optional
        Directory of the headline CSVs; by default every scale's
        (:func:`bridges.paper.results.results_dir`).
    output : path-like, optional
        Default ``<reports>/index.html``.
    results_table : path-like, optional
        The results table to link to; default ``paper/results.md`` of the project (not
        linked when it does not exist).

    Returns
    -------
    Path
        The index written.

    Raises
    ------
    ValueError
        A report's notebook is unreadable or a headline CSV malformed.
    FileNotFoundError
        ``reports`` is not a directory.
    """
    reports = Path(reports) if reports is not None else paths.REPORTS
    if not reports.is_dir():
        raise FileNotFoundError(f"no reports directory {reports}")
    output = Path(output) if output is not None else reports / "index.html"
    table = Path(results_table) if results_table is not None else (
        paths.ROOT / "paper" / "results.md")
    recorded = results.gather(headlines) if headlines is None or Path(headlines).is_dir() else []
    entries = []
    for page in sorted(reports.glob("*.html")):
        executed = page.with_suffix(".ipynb")
        if page.resolve() == output.resolve() or not executed.is_file():
            continue
        notebook = _notebook(executed)
        png = main_figure(notebook)
        image = ("<span class='none'>no figure</span>" if png is None else
                 f"<img alt='main figure of {page.stem}' src='data:image/png;base64,"
                 f"{base64.b64encode(_thumbnail(png)).decode('ascii')}'>")
        title = html.escape(_title(notebook, page.stem))
        own = [h for h in recorded if h.source == page.stem]
        link = os.path.relpath(page, output.parent)
        entries.append(f"<section><a class='thumb' href='{html.escape(link)}'>{image}</a><div>"
                       f"<h2><a href='{html.escape(link)}'>{title}</a></h2>"
                       f"<p class='file'>{html.escape(page.name)}</p>"
                       f"{_headline_list(own)}</div></section>")
    table_link = ""
    if table.is_file():
        table_link = (f"<p>All reproduced numbers beside the paper's: <a href='"
                      f"{html.escape(os.path.relpath(table, output.parent))}'>"
                      f"{html.escape(table.name)}</a>.</p>")
    page_text = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>bridges: reports</title>
<style>
body {{ font-family: sans-serif; max-width: 70em; margin: 2em auto; color: #222; }}
section {{ display: flex; gap: 1.5em; border-top: 1px solid #ccc; padding: 1em 0; }}
section img {{ width: {THUMBNAIL_WIDTH}px; border: 1px solid #ddd; }}
.thumb {{ flex: none; width: {THUMBNAIL_WIDTH}px; }}
h2 {{ font-size: 1.15em; margin: 0 0 0.3em 0; }}
.file, .method, .none {{ color: #666; font-size: 0.9em; }}
</style></head><body>
<h1>bridges: the reports</h1>
<p>Generated by <code>make figures</code> (<code>bridges.paper.write_index</code>); each
report is an executed notebook of <code>notebooks/</code>. {len(entries)} reports.</p>
{table_link}
{"".join(entries)}
</body></html>
"""
    with atomic_write(output, "w") as handle:
        handle.write(page_text)
    return output
