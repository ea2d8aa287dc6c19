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
