"""Bridge identification: how much the choices the paper leaves open move its numbers.

The paper states its pipeline (contacts, one stabilising triplet per grain, mutual
stabilisation, clusters) but not its contact threshold, and describes the main axis of a
bridge only in words. The bridge_identification report runs the readings side by side on
shaken packings (:func:`shaken`): every contact tolerance with both triplet rules
(:func:`tolerance_rule_sweep`, drawn by :func:`bridges.plot.tolerance_sweep`) and the
main-axis constructions of Θ (:func:`theta_by_axis`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridges import recipe
from bridges._clusters import find_bridges
from bridges._contacts import contact_network
from bridges._packing import Packing
from bridges.paper.experiment import ensemble_at
from bridges.shaking import ShakeSettings

__all__ = ["RULES", "SweepRow", "shaken", "sweep_table", "theta_by_axis",
           "tolerance_rule_sweep"]

RULES = ("lowest-centroid", "lowest-separation")
"""The paper's triplet rule (LCOM) and the lowest mean squared separation (LSQS)."""


def shaken(settling: str, *, phi: float | None, amplitude: float | None, n: int, box: float,
           **protocol) -> tuple[list[Packing], str]:
    """Independent shaken packings of one settling mode, and a line saying what they are.

    Parameters
    ----------
    settling : {"collective", "sequential"}
        :attr:`bridges.ShakeSettings.settling`.
    phi, amplitude : float or None
        The condition: a target φ (read from the committed archive where it holds this
        ensemble, :func:`bridges.paper.experiment.ensemble_at`), else the amplitude.
    n : int
        Mobile grains per configuration.
    box : float
        Lateral periodic box, in diameters.
    **protocol
        ``runs``, ``configs``, ``every``, ``equilibrate`` of
        :func:`bridges.paper.experiment.ensemble_at`.

    Returns
    -------
    packings : list of Packing
        One per configuration (cached and resumable, :mod:`bridges.ensemble`).
    summary : str
        The configurations, runs, cycles and bulk φ (2 d from every face).
    """
    ensemble = ensemble_at(phi, amplitude=amplitude if phi is None else None, n=n,
                           settings=ShakeSettings(box=(box, box), settling=settling),
                           **protocol)
    packings = [configuration.packing() for configuration in ensemble]
    bulk = np.mean([p.packing_fraction(margin=2.0) for p in packings])
    return packings, (f"{settling:<11} {len(packings)} configurations of {ensemble.runs} runs "
                      f"(every {ensemble.every} cycles from cycle {ensemble.equilibrate}), "
                      f"bulk phi = {bulk:.4f}")


@dataclass(frozen=True)
class SweepRow:
    """One contact tolerance and triplet rule over a set of packings: a row of
    :func:`tolerance_rule_sweep`.

    Attributes
    ----------
    tol : float
        Relative contact gap tolerance (:func:`bridges.contacts`).
    rule : str
        Triplet rule (:func:`bridges.supports`).
    coordination : float
        Mean contact number of the mobile grains (mean over packings).
    in_bridges : float
        Fraction of the mobile grains in bridges (mean over packings).
    unsupported : float
        Grains without a stabilising triplet per packing.
    linear_sizes : ndarray of int
        Sizes of the linear bridges of all packings.
    alpha : bridges.recipe.Estimate
        α of the linear bridges, its error bar the bootstrap over the packings.
    """

    tol: float
    rule: str
    coordination: float
    in_bridges: float
    unsupported: float
    linear_sizes: np.ndarray
    alpha: recipe.Estimate


def tolerance_rule_sweep(packings: list[Packing], tolerances, *, rules=RULES,
                         n_boot: int) -> list[SweepRow]:
    """Bridges of every packing at each tolerance with each rule.

    Parameters
    ----------
    packings : list of Packing
    tolerances : sequence of float
        Relative contact gap tolerances (:func:`bridges.contacts`).
    rules : sequence of str
        Triplet rules (:func:`bridges.supports`).
    n_boot : int
        Bootstrap replicates of α.

    Returns
    -------
    list of SweepRow
        Tolerance by tolerance, the rules in their order within each.
    """
    rows = []
    for tol in tolerances:
        coordination = float(np.mean([contact_network(p, tol=tol).coordination()[~p.fixed]
                                      .mean() for p in packings]))
        for rule in rules:
            sets = [find_bridges(p, tol=tol, rule=rule) for p in packings]
            rows.append(SweepRow(
                tol, rule, coordination, float(np.mean([bs.fraction_in_bridges for bs in sets])),
                float(np.mean([bs.n_unsupported for bs in sets])),
                np.concatenate([bs.sizes[bs.linear] for bs in sets]),
                recipe.estimate("alpha", [bs.table() for bs in sets], n_boot=n_boot)))
    return rows


def sweep_table(rows: list[SweepRow]) -> str:
    """:func:`tolerance_rule_sweep` as a text table, a row per tolerance and rule."""
    lines = [f"{'tol':>7} {'rule':<18} {'Z':>5} {'in bridges':>10} {'unsupp.':>8} "
             f"{'linear':>7}  alpha (MLE n = 2..10, bootstrap over packings)"]
    lines += [f"{row.tol:>7g} {row.rule:<18} {row.coordination:>5.2f} {row.in_bridges:>10.3f} "
              f"{row.unsupported:>8.1f} {len(row.linear_sizes):>7}  {row.alpha.text()}"
              for row in rows]
    return "\n".join(lines)


def theta_by_axis(packings: list[Packing], *, tol: float,
                  axes=("chain", "member-triangles", "pca")) -> dict[str, np.ndarray]:
    """Θ of the linear bridges of all packings for each main-axis construction.

    Parameters
    ----------
    packings : list of Packing
    tol : float
        Contact tolerance.
    axes : sequence of str
        Main-axis constructions (``axis`` of :func:`bridges.find_bridges`).

    Returns
    -------
    dict of str to ndarray
        Θ in degrees by construction, bridges without one left out.
    """
    found = {}
    for name in axes:
        theta = np.concatenate([bs.table()["theta"][bs.linear] for bs in
                                (find_bridges(p, tol=tol, axis=name) for p in packings)])
        found[name] = np.degrees(theta[np.isfinite(theta)])
    return found
