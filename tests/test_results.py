import dataclasses
import math

import pytest

from bridges.paper import results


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


def test_a_scale_not_built_keeps_its_rows_of_the_committed_table(tmp_path, monkeypatch):
    monkeypatch.setattr(results.paths, "BUILD", tmp_path / "build")
    monkeypatch.setattr(results.paths, "ROOT", tmp_path)
    quick = results.Headline("simulation.0.62", "alpha", 0.61, 0.007, "MLE", "fig3", "quick")
    paper = results.Headline("simulation.0.62", "alpha", 0.55, 0.004, "MLE", "fig3", "paper")
    results.record("fig3", [quick])
    results.record("fig3", [paper])
    table = tmp_path / "results.csv"
    rows = results.compare([], results.gather())
    results.write_comparison(rows, tmp_path / "results.md", table)
    # a build of the paper scale alone (no quick CSV here) keeps the quick row of the table
    (tmp_path / "build" / "results" / "fig3.csv").unlink()
    assert results.gather(kept=table) == [paper, quick]
    assert results.gather() == [paper]
    # a scale built here takes its own rows, never the table's
    results.record("fig3", [dataclasses.replace(quick, value=0.7)])
    assert [h.value for h in results.gather(kept=table)] == [0.55, 0.7]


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


# ------------------------------------------------------------------------------ verdicts
VERDICT_REFERENCE = """
[simulation."0.62"]
alpha = { value = 0.46, stderr = 0.01 }
nu = { value = 0.60, stderr = 0.01 }
[simulation."0.58"]
alpha = { value = 0.49, stderr = 0.02 }
nu = { value = 0.60, stderr = 0.01 }
[experiment.mono]
phi = { value = 0.623 }
[qualitative]
theta_peak_degrees = { value = 20 }
"""


def _verdicts(tmp_path, headlines, effects=(), explain=None):
    path = tmp_path / "reference.toml"
    path.write_text(VERDICT_REFERENCE)
    rows = results.compare(results.read_reference(path), headlines)
    found = results.verdicts(rows, effects, explain=explain)
    return {(v.family, v.quantity): v for v in found}


def test_verdict_reproduced_when_every_value_is_within_two_sigma(tmp_path):
    found = _verdicts(tmp_path, [_headline("simulation.0.62", "nu", 0.62, 0.01),
                                 _headline("simulation.0.58", "nu", 0.585, 0.01)])
    verdict = found["simulation", "nu"]
    assert verdict.reproduced is True
    assert verdict.deviations == pytest.approx((2 / math.sqrt(2), -1.5 / math.sqrt(2)))
    assert verdict.text.startswith("reproduced within 2σ (2 values")


def test_verdict_names_the_largest_effects_and_which_move_towards_the_paper(tmp_path):
    effects = [results.KnobEffect("alpha", "contact tol", "0.01", +0.13, 0.02),
               results.KnobEffect("alpha", "linear rule", "loops only", -0.20, 0.02),
               results.KnobEffect("alpha", "MC sweeps", "0", -0.01, 0.02),
               results.KnobEffect("alpha", "burn-in", "x2", -0.05, 0.04),
               results.KnobEffect("tau", "contact tol", "0.01", +1.0, 0.1),
               results.KnobEffect("alpha", "polydispersity", "17%", math.nan, 0.02)]
    found = _verdicts(tmp_path, [_headline("simulation.0.62", "alpha", 0.61, 0.01),
                                 _headline("simulation.0.58", "alpha", 0.50, 0.02),
                                 _headline("experiment.mono:truth", "alpha", 0.5, 0.01)],
                      effects)
    verdict = found["simulation", "alpha"]
    assert verdict.reproduced is False          # +10.6σ at 0.62, +0.4σ at 0.58
    assert "not reproduced: +0.4 to +10.6σ over 2 values" in verdict.text
    assert "paper 0.46 to 0.49" in verdict.text
    # the three largest |Δ| in order; only a significant change against the excess counts
    # as moving towards the paper; NaN effects and other quantities are left out
    assert verdict.text.endswith(
        "the choices that move it most: linear rule loops only (-0.2 ± 0.02, towards the "
        "paper), contact tol 0.01 (+0.13 ± 0.02), burn-in x2 (-0.05 ± 0.04)")
    assert ("experiment", "alpha") not in found  # variants are not verdicts


def test_verdict_ends_with_the_explanation_of_quantities_with_paper_values(tmp_path):
    asked = []

    def explain(quantity, paper_values):
        asked.append((quantity, sorted(paper_values)))
        return "" if quantity == "nu" else f"why {quantity}"

    found = _verdicts(tmp_path, [_headline("simulation.0.62", "alpha", 0.61, 0.01),
                                 _headline("simulation.0.58", "alpha", 0.50, 0.02),
                                 _headline("simulation.0.62", "nu", 0.62, 0.01),
                                 _headline("simulation.0.59", "fraction_in_bridges", 0.8, 0.01)],
                      explain=explain)
    assert found["simulation", "alpha"].text.endswith("; why alpha")
    assert found["simulation", "nu"].text.startswith("reproduced")
    assert not found["simulation", "nu"].text.endswith(";")      # an empty clause adds nothing
    # asked with the paper's values of the quantity; never for one without paper values
    assert asked == [("alpha", [0.46, 0.49]), ("nu", [0.6, 0.6])]


def test_verdict_without_error_bars_or_paper_values_is_not_a_test(tmp_path):
    found = _verdicts(tmp_path, [
        _headline("experiment.mono", "phi", 0.618, math.nan),
        _headline("experiment.mono", "theta_peak_degrees", 22.5, math.nan),
        _headline("experiment.poly", "theta_peak_degrees", 17.5, math.nan),
        _headline("simulation.0.59", "fraction_in_bridges", 0.80, 0.01)])
    # the paper's phi has no error bar and neither has ours: the deviation is undefined
    assert found["experiment", "phi"].reproduced is None
    assert found["experiment", "phi"].text == ("not tested (no error bar): ours 0.618, "
                                               "paper 0.623")
    # a qualitative statement of the paper is set beside every system's value
    assert found["experiment", "theta_peak_degrees"].text == (
        "not tested (no error bar): ours 17.5 to 22.5, paper 20")
    assert found["simulation", "fraction_in_bridges"].text == "no paper value: ours 0.8"


def test_verdicts_are_a_section_of_the_results_page(tmp_path):
    path = tmp_path / "reference.toml"
    path.write_text(VERDICT_REFERENCE)
    rows = results.compare(results.read_reference(path),
                           [_headline("simulation.0.62", "nu", 0.62, 0.01)])
    markdown, _ = results.write_comparison(rows, tmp_path / "r.md", tmp_path / "r.csv",
                                           verdicts=results.verdicts(rows))
    text = markdown.read_text()
    assert "## Verdict per quantity" in text
    assert "- **simulation nu**: reproduced within 2σ (1 value, +1.4σ)." in text
    assert text.index("## Verdict") < text.index("| system | quantity |")
    with pytest.raises(TypeError, match="KnobEffect"):
        results.verdicts(rows, [1])


def test_knob_effects_are_read_from_the_fidelity_csv(tmp_path):
    path = tmp_path / "effects.csv"
    path.write_text("quantity,knob,value,group,delta,delta_err,sigmas\n"
                    "alpha,contact tol,0.01,measurement,0.13,0.02,6.5\n")
    (effect,) = results.read_effects(path)
    assert effect == results.KnobEffect("alpha", "contact tol", "0.01", 0.13, 0.02)


@pytest.mark.parametrize(("text", "match"), [
    ("quantity,delta\nalpha,0.1\n", "need"),
    ("quantity,knob,value,delta,delta_err\nalpha,a,b,x,0.1\n", "unreadable")])
def test_bad_knob_effects_are_refused(tmp_path, text, match):
    path = tmp_path / "effects.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        results.read_effects(path)


def test_each_scale_has_its_directory_and_the_paper_scale_comes_first(tmp_path, monkeypatch):
    monkeypatch.setattr(results.paths, "BUILD", tmp_path / "build")
    monkeypatch.setattr(results.paths, "ROOT", tmp_path)
    quick = _headline("simulation.0.58", "alpha", 0.66, 0.02, "fig3")
    paper = dataclasses.replace(quick, value=0.64, stderr=0.01, scale="paper")
    assert results.record("fig3", [quick]) == tmp_path / "build" / "results" / "fig3.csv"
    assert results.record("fig3", [paper]) == (
        tmp_path / "paper" / "data" / "headlines" / "fig3.csv")
    assert [h.scale for h in results.gather()] == ["paper", "quick"]
    with pytest.raises(ValueError, match="one scale"):
        results.record("fig3", [quick, paper])
    # a side run of another scale (the fidelity study's largest run) goes with the quick ones
    assert results.results_dir("largest") == results.results_dir("quick")
    # an empty record of the paper scale empties the paper file, not the quick one
    results.record("fig3", [], scale="paper")
    assert [h.scale for h in results.gather()] == ["quick"]


def test_verdicts_are_read_from_the_paper_scale_rows(tmp_path):
    path = tmp_path / "ref.toml"
    path.write_text('[simulation."0.58"]\nalpha = { value = 0.49, stderr = 0.02 }\n',
                    encoding="utf-8")
    quick = _headline("simulation.0.58", "alpha", 0.49, 0.02, "fig3")
    paper = dataclasses.replace(quick, value=0.66, stderr=0.01, scale="paper")
    rows = results.compare(results.read_reference(path), [paper, quick])
    (verdict,) = results.verdicts(rows)
    assert not verdict.reproduced and "at the paper scale" in verdict.text
    (quick_only,) = results.verdicts(results.compare(results.read_reference(path), [quick]))
    assert quick_only.reproduced and "paper scale" not in quick_only.text
