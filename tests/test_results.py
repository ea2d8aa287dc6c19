import math

import pytest

from bridges import results


def test_recorded_headlines_are_gathered_back(tmp_path):
    rows = [results.Headline("simulation.0.62", "alpha", 0.61, 0.007, "MLE n = 2..10", "fig3",
                             "quick"),
            results.Headline("experiment.mono:truth", "nu", 0.1 + 0.2, math.nan, "LSQ", "fig6",
                             "quick")]
    results.record("fig3", rows[:1], tmp_path)
    results.record("fig6", rows[1:], tmp_path)
    gathered = results.gather(tmp_path)
    # sorted by system; floats survive exactly, NaN included
    assert (gathered[0].system, gathered[0].value) == ("experiment.mono:truth", 0.1 + 0.2)
    assert math.isnan(gathered[0].stderr)
    assert gathered[1] == rows[0]
    results.record("fig3", [], tmp_path)  # a rerun replaces the notebook's rows
    assert [h.source for h in results.gather(tmp_path)] == ["fig6"]


def test_bad_headlines_are_refused(tmp_path):
    with pytest.raises(TypeError, match="value"):
        results.Headline("simulation.0.62", "alpha", "0.6", 0.1, "", "fig3", "quick")
    with pytest.raises(ValueError, match="empty"):
        results.Headline("", "alpha", 0.6, 0.1, "", "fig3", "quick")
    with pytest.raises(ValueError, match="stem"):
        results.record("../x", [], tmp_path)
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="columns"):
        results.gather(tmp_path)


def test_deviation_in_combined_error():
    assert results.deviation(0.61, 0.03, 0.49, 0.04) == pytest.approx(2.4)
    assert math.isnan(results.deviation(1.0, 0.0, 1.0, 0.0))


REFERENCE = """
[experiment.mono]
phi = { value = 0.623, where = "p. 2" }
alpha = { value = 0.45, stderr = 0.02, where = "Fig. 3(a)" }

[simulation."0.62"]
tau = { value = 2.6, stderr = 0.1, fit = "n >= 7", where = "Fig. 3(d)" }

[qualitative]
theta_peak_degrees = { value = 20, where = "p. 4" }
"""


def _headline(system, quantity, value, stderr, source="fig3"):
    return results.Headline(system, quantity, value, stderr, "MLE n = 2..inf", source, "quick")


def test_the_reference_file_is_read_with_dotted_systems(tmp_path):
    path = tmp_path / "reference.toml"
    path.write_text(REFERENCE)
    references = results.read_reference(path)
    assert [(r.system, r.quantity) for r in references] == [
        ("experiment.mono", "phi"), ("experiment.mono", "alpha"), ("simulation.0.62", "tau"),
        ("qualitative", "theta_peak_degrees")]
    assert math.isnan(references[0].stderr) and references[2].fit == "n >= 7"
    path.write_text("[a]\nb = { value = 'x' }\n")
    with pytest.raises(ValueError, match="numbers"):
        results.read_reference(path)
    path.write_text("[a\n")
    with pytest.raises(ValueError, match="TOML"):
        results.read_reference(path)


def test_the_project_reference_file_is_readable():
    from bridges import paths

    references = results.read_reference(paths.ROOT / "paper" / "reference_values.toml")
    assert {"simulation.0.62", "experiment.poly"} <= {r.system for r in references}


def test_compare_pairs_variants_and_missing_numbers(tmp_path):
    path = tmp_path / "reference.toml"
    path.write_text(REFERENCE)
    # headlines recorded by two notebooks, read back through the CSVs as the notebook does
    results.record("fig3", [_headline("experiment.mono", "alpha", 0.49, 0.03),
                            _headline("experiment.mono:truth", "alpha", 0.47, 0.03),
                            _headline("simulation.0.62", "tau", 2.4, math.nan)], tmp_path)
    results.record("fig9", [_headline("simulation.0.58", "z", 4.1, 0.1, "fig9")], tmp_path)
    rows = results.compare(results.read_reference(path), results.gather(tmp_path))
    keys = [(row.system, row.quantity, row.headline is not None, row.reference is not None)
            for row in rows]
    assert keys == [("experiment.mono", "phi", False, True),
                    ("experiment.mono", "alpha", True, True),
                    ("experiment.mono:truth", "alpha", True, False),
                    ("simulation.0.62", "tau", True, True),
                    ("qualitative", "theta_peak_degrees", False, True),
                    ("simulation.0.58", "z", True, False)]
    assert rows[1].deviation == pytest.approx((0.49 - 0.45) / math.hypot(0.03, 0.02))
    # no reproduced error bar: the paper's alone is the combined error
    assert rows[3].deviation == pytest.approx(-2.0)
    assert math.isnan(rows[0].deviation) and math.isnan(rows[2].deviation)

    markdown, table = results.write_comparison(rows, tmp_path / "results.md",
                                               tmp_path / "results.csv")
    text = markdown.read_text()
    assert "do not edit by hand" in text
    assert text.count(results.NOT_REPRODUCED) == 2
    # the paper's errors to one significant digit (as it quotes them), ours to two
    assert "| experiment.mono | alpha | 0.45 ± 0.02 | Fig. 3(a) | 0.490 ± 0.030 |" in text
    assert "| 2.4 |" in text and "| 20 |" in text
    assert "+1.1 |" in text and "-2.0 |" in text
    import csv

    with open(table, newline="") as handle:
        written = list(csv.DictReader(handle))
    assert len(written) == len(rows)
    assert float(written[1]["value"]) == 0.49 and written[0]["method"] == results.NOT_REPRODUCED


def test_compare_and_write_refuse_wrong_types(tmp_path):
    with pytest.raises(TypeError, match="Reference"):
        results.compare([1], [])
    with pytest.raises(TypeError, match="Headline"):
        results.compare([], [1])
    with pytest.raises(TypeError, match="Comparison"):
        results.write_comparison([1], tmp_path / "a.md", tmp_path / "a.csv")
    assert not list(tmp_path.iterdir())
