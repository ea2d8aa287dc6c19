"""bridges.fits.alpha, tau, nu, eq1: the fits taken from bridge tables, as bootstrapped."""

import numpy as np
import pytest

from bridges import fits


def _table(sizes, kinds=None, **columns):
    sizes = np.asarray(sizes)
    table = {"size": sizes, "kind": kinds if kinds is not None else ["linear"] * len(sizes)}
    table.update(columns)
    return table


def test_alpha_and_tau_are_the_size_law_fits_of_the_right_bridges():
    rng = np.random.default_rng(1)
    sizes = 1 + rng.geometric(1 - np.exp(-0.5), size=3000)
    kinds = np.where(sizes > 6, "complex", "linear")
    table = _table(sizes, kinds)
    linear = sizes[kinds == "linear"]
    assert fits.alpha(table).value == fits.exponential(linear, 2, 10).value
    assert fits.alpha(table, kind="all", n_max=None).value == pytest.approx(0.5, abs=0.03)
    assert fits.alpha(table, method="lsq").method == "lsq"
    assert fits.tau(table).value == fits.power_law(sizes, 7).value
    # one table or a list of configurations give the same fit
    halves = [_table(sizes[:1500], kinds[:1500]), _table(sizes[1500:], kinds[1500:])]
    assert fits.alpha(halves).value == fits.alpha(table).value
    boot = fits.bootstrap(fits.alpha, halves, n_boot=20, seed=1)
    assert boot.stderr > 0


def test_nu_unweighted_weighted_and_without_dimers():
    rng = np.random.default_rng(2)
    sizes = np.repeat(np.arange(2, 9), 40)
    links = sizes - 1.0
    r = links**0.6 * (1 + 0.05 * rng.standard_normal(len(sizes)))
    r[sizes == 2] = 1.0  # a dimer's span is the contact distance
    table = _table(sizes, end_to_end=r)
    plain = fits.nu(table)
    assert plain.method == "lsq" and plain.value == pytest.approx(0.6, abs=0.03)
    assert fits.nu(table, n_min=3).n_used == 6
    # counting weights: the dimers' zero spread is capped by the floor, not infinite
    floored = fits.nu(table, weighting="counting")
    assert floored.method == "wls" and np.isfinite(floored.value)
    assert fits.nu(table, n_min=3, weighting="counting").method == "wls"
    with pytest.raises(ValueError, match="at least 3 points"):
        fits.nu(_table([2, 2, 3, 3], end_to_end=[1.0, 1.0, 1.5, 1.6]), min_count=2)


def test_eq1_recovers_the_ou_parameters_of_exact_moments():
    s = np.arange(1, 10)
    target = fits.theta2(s, 0.4, 0.5, 0.3)
    sizes, theta = [], []
    for size, mean_square in zip(s + 1, target, strict=True):
        # two values per size whose mean square is exact: ±sqrt(m (1 ± 0.1))
        theta += [np.sqrt(mean_square * 1.1), np.sqrt(mean_square * 0.9)]
        sizes += [size, size]
    fit = fits.eq1(_table(sizes, theta=theta))
    assert fit.params["a"] == pytest.approx(0.4, rel=1e-3)
    assert fits.eq1(_table(sizes, theta=theta), s_offset=0).params["a"] != pytest.approx(0.4)
    assert fits.eq1(_table(sizes, theta=theta), weighted=False).method == "lsq"
