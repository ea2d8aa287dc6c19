"""bridges.paper.identification: the contact tolerance, triplet rule and main axis side by side."""

from types import SimpleNamespace

import numpy as np
import pytest

import bridges as br
from bridges.paper import identification


@pytest.fixture(scope="module")
def shaken():
    return [br.simulate(n=300, amplitude=0.05, cycles=3, seed=seed,
                        settings=br.ShakeSettings(box=(5.0, 5.0))) for seed in (4, 5)]


class _Ensemble(list):
    """What ensemble_at returns, as far as shaken reads it."""

    runs, every, equilibrate = 2, 30, 30


def test_shaken_packings_come_from_the_ensemble_with_a_line_saying_what_they_are(shaken,
                                                                                 monkeypatch):
    asked = {}

    def ensemble_at(phi, **kwargs):
        asked.update(kwargs, phi=phi)
        return _Ensemble(SimpleNamespace(packing=lambda p=p: p) for p in shaken)

    monkeypatch.setattr(identification, "ensemble_at", ensemble_at)
    packings, summary = identification.shaken("sequential", phi=None, amplitude=0.03, n=300,
                                              box=5.0, runs=2, configs=1, every=30)
    assert packings == shaken
    assert asked["amplitude"] == 0.03 and asked["phi"] is None and asked["n"] == 300
    assert asked["settings"].settling == "sequential" and asked["settings"].box == (5.0, 5.0)
    assert asked["runs"] == 2 and asked["every"] == 30
    bulk = np.mean([p.packing_fraction(margin=2.0) for p in shaken])
    assert summary == (f"sequential  2 configurations of 2 runs (every 30 cycles from cycle "
                       f"30), bulk phi = {bulk:.4f}")
    # a target phi is the condition, and the amplitude is then not passed on
    identification.shaken("collective", phi=0.6, amplitude=0.03, n=300, box=5.0, runs=1,
                          configs=1, every=30)
    assert asked["phi"] == 0.6 and asked["amplitude"] is None


def test_the_sweep_is_each_tolerance_and_rule_over_all_packings(shaken):
    rows = identification.tolerance_rule_sweep(shaken, [1e-3, 1e-2], n_boot=20)
    assert [(row.tol, row.rule) for row in rows] == [
        (1e-3, "lowest-centroid"), (1e-3, "lowest-separation"),
        (1e-2, "lowest-centroid"), (1e-2, "lowest-separation")]
    row = rows[3]
    sets = [br.find_bridges(p, tol=1e-2, rule="lowest-separation") for p in shaken]
    assert row.in_bridges == pytest.approx(np.mean([bs.fraction_in_bridges for bs in sets]))
    assert row.unsupported == np.mean([bs.n_unsupported for bs in sets])
    np.testing.assert_array_equal(row.linear_sizes,
                                  np.concatenate([bs.sizes[bs.linear] for bs in sets]))
    z = [br.contact_network(p, tol=1e-2).coordination()[~p.fixed].mean() for p in shaken]
    assert row.coordination == pytest.approx(np.mean(z)) == rows[2].coordination
    assert row.alpha.value == br.recipe.estimate("alpha", [bs.table() for bs in sets],
                                                 n_boot=20).value
    table = identification.sweep_table(rows).splitlines()
    assert len(table) == 1 + len(rows) and table[0].split()[:2] == ["tol", "rule"]
    assert table[4].split()[:3] == ["0.01", "lowest-separation", f"{row.coordination:.2f}"]


def test_theta_of_the_linear_bridges_for_each_main_axis(shaken):
    theta = identification.theta_by_axis(shaken, tol=1e-3)
    assert list(theta) == ["chain", "member-triangles", "pca"]
    n_linear = sum(int(bs.linear.sum()) for bs in (br.find_bridges(p, tol=1e-3)
                                                    for p in shaken))
    for values in theta.values():
        assert 0 < len(values) <= n_linear
        assert np.all((values >= 0) & (values <= 90))
    chain = np.concatenate([bs.table()["theta"][bs.linear] for bs in
                            (br.find_bridges(p, tol=1e-3) for p in shaken)])
    np.testing.assert_array_equal(theta["chain"], np.degrees(chain[np.isfinite(chain)]))
