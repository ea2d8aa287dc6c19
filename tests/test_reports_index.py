import base64
import io
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from bridges import paper
from bridges.paper import results
from bridges.paper._index import THUMBNAIL_WIDTH


def _png(colour: str) -> str:
    figure, ax = plt.subplots(figsize=(4, 3))
    ax.set_facecolor(colour)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    plt.close(figure)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _report(directory, name, title, images):
    cells = [{"cell_type": "markdown", "source": [f"# {title}\n", "text"], "metadata": {}},
             {"cell_type": "code", "source": "print(1)", "metadata": {}, "outputs": [
                 {"output_type": "stream", "name": "stdout", "text": "1\n"}]}]
    cells += [{"cell_type": "code", "source": "", "metadata": {}, "outputs": [
        {"output_type": "display_data", "data": {"image/png": image}, "metadata": {}}]}
        for image in images]
    (directory / f"{name}.ipynb").write_text(json.dumps({"cells": cells}))
    (directory / f"{name}.html").write_text("<html></html>")


def test_index_lists_reports_with_thumbnail_and_headlines(tmp_path):
    pages, csvs = tmp_path / "reports", tmp_path / "results"
    pages.mkdir()
    first = _png("red")
    _report(pages, "fig3_sizes", "Figure 3: sizes", [first, _png("blue")])
    _report(pages, "notes", "Notes without figures", [])
    (pages / "stray.html").write_text("no notebook beside it: not a report")
    results.record("fig3_sizes", [results.Headline("simulation.0.62", "alpha", 0.47, 0.01,
                                                   "MLE n = 2..inf", "fig3_sizes", "quick")],
                   csvs)
    table = tmp_path / "results.md"
    table.write_text("# table")
    index = paper.write_index(pages, csvs, results_table=table)
    text = index.read_text()
    assert index == pages / "index.html"
    assert "Figure 3: sizes" in text and "Notes without figures" in text
    assert "stray" not in text
    assert text.count("data:image/png;base64,") == 1
    assert "0.470 ± 0.010" in text and "records no headline numbers" in text
    assert "href='fig3_sizes.html'" in text and "href='../results.md'" in text
    # the thumbnail is the first figure, scaled to the thumbnail width
    from PIL import Image

    encoded = text.split("data:image/png;base64,")[1].split("'")[0]
    thumbnail = Image.open(io.BytesIO(base64.b64decode(encoded)))
    assert thumbnail.width == THUMBNAIL_WIDTH
    assert thumbnail.convert("RGB").getpixel((160, 120))[0] > 200   # red, not blue
    # a second call rewrites the same page (the index is itself not a report)
    assert paper.write_index(pages, csvs, results_table=table).read_text() == text


def test_main_figure_and_bad_input(tmp_path):
    assert paper.main_figure({"cells": []}) is None
    with pytest.raises(TypeError, match="notebook"):
        paper.main_figure("x.ipynb")
    with pytest.raises(FileNotFoundError):
        paper.write_index(tmp_path / "missing")
    (tmp_path / "bad.ipynb").write_text("{")
    (tmp_path / "bad.html").write_text("")
    with pytest.raises(ValueError, match="notebook"):
        paper.write_index(tmp_path, tmp_path / "none")
    assert not (tmp_path / "index.html").exists()
