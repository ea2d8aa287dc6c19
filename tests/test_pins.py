"""Regression pins of the whole chain: α, τ, ν (with their standard errors), φ, Z and the
bridge counts by kind, on seeded small runs.

Two chains: simulation → bridges → fits (a shaken bed of 400 grains, 5 cycles) and synthetic
scan → segmentation → bridges → fits (Finney's packing rendered at 10 voxels per diameter,
the session's ``coarse_scan``). Baselines are what the code computes (``tests/test_pins/``);
a change that moves one says why in its commit. Counts are exact; floats carry explicit
tolerances: 1e-9 relative for φ and Z (sums of exact geometry), 1e-6 relative for the fits
(iterative optimisers whose last digits follow BLAS and libm).
"""

import dataclasses

import numpy as np
import pytest

import bridges as br
from bridges import fits, stats

FIT_TOLERANCE = {"rtol": 1e-6, "atol": 1e-10}
GEOMETRY_TOLERANCE = {"rtol": 1e-9, "atol": 1e-12}


def _fit_or_reason(fit):
    """A fit's value and stderr, or the ValueError message that refused it (documented
    failure: e.g. τ needs bridges of n >= 7, which a small scan does not have)."""
    try:
        result = fit()
    except ValueError as error:
        return {"value": float("nan"), "stderr": float("nan")}, str(error)
    return {"value": result.value, "stderr": result.stderr}, "fitted"


def _chain(packing, tol, margin):
    """Bridges, Z, φ and the three fits of one packing, split into floats and exact data."""
    network = br.contact_network(packing, tol=tol)
    bridge_set = br.find_bridges(packing, tol=tol, contacts=network)
    table = bridge_set.table()
    floats = {"phi": packing.packing_fraction(margin=margin),
              "Z": network.coordination()[~packing.fixed].mean()}
    exact = {"linear": bridge_set.n_linear, "complex": bridge_set.n_complex,
             "spanning the box": int(table["spans_box"].sum()),
             "sizes": {int(n): int(c) for n, c in zip(*np.unique(table["size"],
                                                                  return_counts=True),
                                                      strict=True)}}

    for name, fit in (("alpha", lambda: fits.exponential(stats.column(table, "size"))),
                      ("tau", lambda: fits.power_law(stats.column(table, "size", "all"),
                                                     n_min=7)),
                      # the recipe of fits.nu; sizes seen twice enter, since one packing
                      # of a few hundred grains has few sizes seen ten times
                      ("nu", lambda: fits.nu(table, min_count=2))):
        values, outcome = _fit_or_reason(fit)
        floats[name], floats[f"{name}_stderr"] = values["value"], values["stderr"]
        exact[f"{name} fit"] = outcome
    return floats, exact


@pytest.fixture(scope="module")
def shaken_bed():
    amplitude, settings = br.settings_for_phi(0.59)
    # a 6 d box keeps 400 grains about 10 d deep: a bulk region for φ
    settings = dataclasses.replace(settings, box=(6.0, 6.0))
    return br.simulate(n=400, amplitude=amplitude, cycles=5, seed=13, settings=settings)


def _check(num_regression, data_regression, floats, exact):
    tolerances = {name: FIT_TOLERANCE for name in floats if name not in ("phi", "Z")}
    num_regression.check({k: [v] for k, v in floats.items()}, tolerances=tolerances,
                         default_tolerance=GEOMETRY_TOLERANCE)
    data_regression.check(exact)


def test_simulation_to_fits(shaken_bed, num_regression, data_regression):
    floats, exact = _chain(shaken_bed, tol=1e-3, margin=2.0)
    assert exact["tau fit"] == exact["alpha fit"] == exact["nu fit"] == "fitted"
    _check(num_regression, data_regression, floats, exact)


def test_scan_to_fits(coarse_scan, num_regression, data_regression):
    _, _, _, segmentation = coarse_scan
    floats, exact = _chain(segmentation.packing, tol=0.02, margin=1.0)
    # Finney's 176 grains give no bridge of n >= 7: the τ fit is refused (pinned message).
    assert exact["alpha fit"] == exact["nu fit"] == "fitted"
    _check(num_regression, data_regression, floats, exact)
