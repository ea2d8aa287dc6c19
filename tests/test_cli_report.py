"""`bridges report`: the paper's figures and fits on a user's packings."""

import contextlib
import html
import io
import json
import re

import numpy as np
import pytest

import bridges as br
from bridges import cli

EMBEDDED_PNG = "src='data:image/png;base64,"


@pytest.fixture(scope="module")
def shaken(tmp_path_factory):
    """Two shaken packings written by `bridges simulate`."""
    directory = tmp_path_factory.mktemp("shaken")
    files = []
    for seed in (1, 2):
        path = directory / f"run{seed}.npz"
        assert cli.main(["simulate", "--n", "250", "--amplitude", "0.03", "--cycles", "3",
                         "--box", "5", "5", "--seed", str(seed), "--quiet",
                         "-o", str(path)]) == 0
        files.append(str(path))
    return files


@pytest.fixture(scope="module")
def finney_report(tmp_path_factory):
    """`bridges report finney.csv --tol 0.01`, run once for the tests that read it: (exit
    status, the page, what it printed)."""
    directory = tmp_path_factory.mktemp("finney")
    packing = directory / "finney.csv"
    br.datasets.finney().save(packing)
    output = directory / "finney.html"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        status = cli.main(["report", str(packing), "--tol", "0.01", "-o", str(output)])
    return status, output.read_text(), printed.getvalue()


def test_report_on_finney_is_complete_with_analytic_errors(finney_report):
    status, page, out = finney_report
    assert status == 0
    for title in ("P_lin(n)", "P(n) of all bridges", "R_n", "p(b|n)", "p(Θ|n)", "Eq. 1"):
        assert title in page
    assert "analytic standard errors (one file" in page
    # figures are embedded, nothing is fetched
    assert page.count(EMBEDDED_PNG) >= 4 and "http" not in page.replace("http-equiv", "")
    # Finney's 176 grains hold no bridge of 7 or more: τ is explained, not failed
    assert re.search(r"τ: cannot be fitted here \(.+\)", page)
    assert "α = " in out and "n = 2..10" in out


def test_report_on_shaken_packings_bootstraps_over_files(shaken, tmp_path):
    output = tmp_path / "shaken.html"
    assert cli.main(["report", *shaken, "--tol", "0.001", "--boot", "20",
                     "-o", str(output)]) == 0
    page = output.read_text()
    assert "bootstrap over the 2 files (20 replicates" in page
    # the recipe's α (n = 2..10) with its range and the bootstrap over the files
    assert re.search(r"α = [0-9.]+ ± [0-9.]+ \(MLE n = 2\.\.10 \(linear\); bootstrap over "
                     r"2 files\)", page)
    assert page.count(EMBEDDED_PNG) >= 5


@pytest.mark.slow  # the report of the test above again, through the library (~4 s)
def test_the_library_report_on_shaken_packings_names_its_fits(shaken, tmp_path):
    from bridges.reports import packing_report

    report = packing_report(shaken, tmp_path / "again.html", tol=1e-3, n_boot=50)
    assert report.files == 2 and report.bridges > 0 and set(report.fits) == {
        "alpha", "tau", "nu", "a"}


def test_report_on_a_packing_without_bridges_says_so(tmp_path, capsys):
    # grains far apart: no contact, no support, no bridge
    centres = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 1.0], [0.0, 3.0, 1.0]])
    path = tmp_path / "apart.npz"
    br.Packing(centres, np.full(3, 0.5), box=None, floor=None).save(path)
    output = tmp_path / "apart.html"
    assert cli.main(["report", str(path), "--tol", "0.01", "-o", str(output)]) == 0
    assert "No bridges were found" in output.read_text()
    assert EMBEDDED_PNG not in output.read_text()
    assert "no bridges found" in capsys.readouterr().out


@pytest.mark.parametrize("arguments, message", [
    (["missing.npz", "--tol", "0.01"], "no such file"),
    (["notes.txt", "--tol", "0.01"], "not a packing"),
    (["finney.npz", "--tol", "-1"], "tol"),
    (["finney.npz", "--tol", "0.01", "--boot", "1"], "n_boot"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch,
                                                            arguments, message):
    monkeypatch.chdir(tmp_path)
    br.datasets.finney().save(tmp_path / "finney.npz")
    (tmp_path / "notes.txt").write_text("x y z r\n")
    before = set(tmp_path.iterdir())
    assert cli.main(["report", *arguments, "-o", "report.html"]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and message in error
    assert set(tmp_path.iterdir()) == before


def test_report_output_must_be_html(tmp_path, capsys):
    br.datasets.finney().save(tmp_path / "finney.npz")
    assert cli.main(["report", str(tmp_path / "finney.npz"), "--tol", "0.01",
                     "-o", str(tmp_path / "report.pdf")]) == 2
    assert ".html" in capsys.readouterr().err


def _views(page: str) -> list[dict]:
    """The data of every 3D view on a report page."""
    return [json.loads(text.replace("<\\/", "</")) for text in
            re.findall(r"<script type=\"application/json\">(.*?)</script>", page, re.S)]


@pytest.mark.slow  # a report with its 3-d views of the shaken packings
def test_report_shows_the_largest_and_typical_bridges_in_3d(shaken, tmp_path):
    output = tmp_path / "shaken.html"
    assert cli.main(["report", *shaken, "--tol", "0.001", "--boot", "20",
                     "-o", str(output)]) == 0
    page = output.read_text()
    assert "The bridges in 3D" in page and page.count("<canvas") == 1
    assert "http" not in page.replace("http-equiv", "")
    (view,) = _views(page)
    found = [br.find_bridges(br.load(path), tol=0.001) for path in shaken]
    holder = max(range(2), key=lambda k: (found[k].sizes.max(), -k))
    largest = int(found[holder].sizes.max())
    assert len(view["bridges"][0]["members"]) == largest
    assert f"n = {largest}, in {shaken[holder]}" in page
    # the typical linear bridge of the same file comes next, unless it is the largest
    typical = br.views.typical_bridge(found[holder], "linear")
    if typical.size != largest:
        assert view["bridges"][1]["member_ids"] == typical.members.tolist()
    # then the others of that file, largest first: every bridge once
    ids = [tuple(sorted(b["member_ids"])) for b in view["bridges"]]
    assert len(set(ids)) == len(ids) == min(len(found[holder]), 60)


def test_report_lengths_are_mean_diameters_and_the_3d_view_the_files_unit(finney_report):
    # Finney's coordinates are in units of the ball bearings' radius: diameter 2
    status, page, _ = finney_report
    assert status == 0
    page = html.unescape(page)
    assert "are in mean grain diameters d" in page and "<td>2</td>" in page
    assert re.search(r"b = [0-9.]+ the file's length unit\"", page)  # the 3D view
    assert "The bridges in 3D" in page and len(_views(page)) == 1
