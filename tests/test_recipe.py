"""bridges.recipe: one recipe for the headline numbers, one way to print them."""

import math

import numpy as np
import pytest

import bridges as br
from bridges import recipe


def _tables(rng, configurations=6, bridges=300, p=0.4):
    return [{"size": 1 + rng.geometric(p, bridges), "kind": ["linear"] * bridges}
            for _ in range(configurations)]


def test_alpha_is_the_fit_over_n_2_to_10_with_the_bootstrap_over_configurations():
    tables = _tables(np.random.default_rng(1))
    found = recipe.estimate("alpha", tables, n_boot=50, seed=3)
    fit = br.fits.alpha(tables)
    assert (fit.n_min, fit.n_max) == (2, 10) and found.value == fit.value
    boot = br.fits.bootstrap(br.fits.alpha, tables, n_boot=50, seed=3)
    assert found.stderr == pytest.approx(boot.stderr, rel=1e-12)
    assert "n = 2..10" in str(found) and "bootstrap over 6 configurations" in str(found)


def test_one_configuration_takes_the_analytic_error():
    (table,) = _tables(np.random.default_rng(2), configurations=1)
    found = recipe.estimate("alpha", table)
    assert found.stderr == br.fits.alpha(table).stderr
    assert "analytic" in found.error


def test_a_fit_the_data_cannot_support_is_nan_with_its_reason():
    tables = _tables(np.random.default_rng(3), bridges=20, p=0.9)  # no bridge of n >= 7
    found = recipe.estimate("tau", tables, n_boot=20)
    assert math.isnan(found.value) and found.note
    assert found.text().startswith("n/a (")


def test_a_bootstrap_without_spread_says_so_instead_of_an_error_bar():
    # every configuration the same: every resample pools the same sizes
    table = _tables(np.random.default_rng(4), configurations=1)[0]
    found = recipe.estimate("alpha", [table] * 5, n_boot=30)
    assert math.isnan(found.stderr) and "no spread" in found.note
    assert "±" not in found.text() and "no spread" in found.text()


def test_a_bootstrap_split_between_modes_says_so():
    # a resample drawing one configuration three times or more (~8 % of them) jumps to
    # another mode: the standard deviation is far beyond the central 68 % interval
    def bimodal(pooled):
        value = 10.0 + pooled.mean() if np.sum(pooled == 99) >= 3 else pooled.mean()
        return br.fits.Fit("x", value, 0.1, {"x": value}, ("x",), np.zeros((1, 1)), "test",
                           len(configurations), 1, 1)

    configurations = [np.array([99.0])] + [np.array([1.0 + k / 100]) for k in range(39)]
    found = recipe.estimate_fit(bimodal, configurations, quantity="x", method="test",
                                n_boot=400)
    assert math.isnan(found.stderr) and "splits between modes" in found.note


def test_means_carry_their_standard_error():
    found = recipe.mean_estimate("z", [4.0, 4.2, 4.4])
    assert found.value == pytest.approx(4.2) and found.stderr == pytest.approx(0.2 / 3 ** 0.5)
    assert math.isnan(recipe.mean_estimate("z", [4.0]).stderr)
    assert math.isnan(recipe.mean_estimate("phi", [math.nan]).value)


@pytest.mark.parametrize(("value", "stderr", "text"), [
    (0.64612, 0.0213, "0.646 ± 0.021"),
    (6.075325399892070, 8.9e-16, "6.075"),   # rounding noise is no error bar
    (1.2346e-7, 3.3e-9, "0.0000001235 ± 0.0000000033"),
    (18000.0, math.nan, "18000"),
    (math.nan, 0.1, "n/a"),
    (2.0, 0.0, "2"),
])
def test_one_formatter(value, stderr, text):
    assert recipe.format_value(value, stderr) == text


def test_the_bulk_packing_fraction_of_a_shallow_bed_is_nan():
    shallow = br.Packing([[1.0, 1.0, 0.5]], [0.5], box=(4.0, 4.0), floor=0.0)
    assert math.isnan(recipe.bulk_packing_fraction(shallow))
