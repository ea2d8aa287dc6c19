"""What accuracy costs in time: error against CPU seconds for the knobs a user turns.

Each function sweeps one knob (or a few) and returns a list of rows (dicts of plain numbers
and strings), one per setting, with the CPU seconds it took (``time.process_time`` of this
process, so work must run here: the ensemble's own cost is measured on one run done in this
process) and ``default`` True on the package's default setting. Errors are measured against
a known truth where there is one (a rendered packing, a sampled law, the exact partial
volume) and otherwise against the costliest setting of the sweep (named in each docstring).
:func:`write_csv` stores rows (atomic); ``notebooks/accuracy_cost.py`` draws them.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
import time
from collections.abc import Callable, Sequence

import numpy as np

from bridges import fits, stats
from bridges._clusters import find_bridges
from bridges._compare import match_grains
from bridges._contacts import contact_network, overlaps
from bridges._io import atomic_write
from bridges._packing import Packing
from bridges._supports import support_details
from bridges.imaging._evaluate import compare
from bridges.imaging._render import render
from bridges.imaging._scene import Blur, GaussianNoise, PartialVolume, Scene
from bridges.imaging._segment import Segmentation, segment_grains
from bridges.shaking._simulate import ShakeSettings, shake, simulate

__all__ = ["configurations_cost", "contact_tolerance", "fit_methods", "partial_volume_cost",
           "plain_watershed", "segmentation_cost", "shaking_cost", "summary_table",
           "write_csv"]


def _timed(function: Callable):
    """(result, CPU seconds of this process)."""
    start = time.process_time()
    result = function()
    return result, time.process_time() - start


def _or_nan(fit: Callable) -> tuple[float, float]:
    """Value and stderr of a fit, NaN where the sample cannot be fitted (too few bridges)."""
    try:
        result = fit()
    except ValueError:
        return math.nan, math.nan
    return float(result.value), float(result.stderr)


def write_csv(rows: Sequence[dict], path: str | os.PathLike) -> None:
    """Write rows (dicts with the same keys) as CSV, atomically; floats with repr."""
    if not rows:
        raise ValueError("no rows to write")
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    with atomic_write(path, "w") as handle:
        handle.write(buffer.getvalue())


# ---------------------------------------------------------------- configurations per φ
def _nu(tables) -> float:
    """ν of the linear bridges by the package's recipe (:func:`bridges.fits.nu`)."""
    return fits.nu(tables).value


def _boot_stderr(fit: Callable, configurations: list, n_boot: int, seed: int) -> float:
    """Bootstrap stderr over configurations, NaN when too few for the fit."""
    try:
        return float(fits.bootstrap(fit, configurations, n_boot=n_boot, seed=seed).stderr)
    except ValueError:
        return math.nan


def configurations_cost(analysed: Sequence, one_run_seconds: float, configs_per_run: int,
                        counts: Sequence[int], n_boot: int = 200, seed: int = 0,
                        default: int = 200) -> list[dict]:
    """Bootstrap standard errors of α, τ and ν against the number of configurations.

    Parameters
    ----------
    analysed : sequence of AnalysedConfiguration
        One condition of ``bridges.ensemble.analyse``, in run order.
    one_run_seconds : float
        CPU seconds of one run and its analysis (measured by the caller, in-process); the
        cost of ``k`` configurations is ``k / configs_per_run`` of them.
    configs_per_run : int
    counts : sequence of int
        Numbers of configurations (the first ``k`` are used; at least 2).
    n_boot, seed
        Of :func:`bridges.fits.bootstrap`.
    default : int
        The paper's number per φ (about 200), marked by extrapolating each stderr as
        k^-1/2 from the largest count measured.
    """
    rows = []
    for k in counts:
        chosen = list(analysed[:k])
        rows.append({
            "configurations": k, "cpu_seconds": k / configs_per_run * one_run_seconds,
            "default": k == default, "extrapolated": False,
            "alpha_stderr": _boot_stderr(lambda s: fits.exponential(s).value,
                                         stats.by_configuration(chosen, "size"), n_boot, seed),
            "tau_stderr": _boot_stderr(lambda s: fits.power_law(s, n_min=7).value,
                                       stats.by_configuration(chosen, "size", "all"),
                                       n_boot, seed),
            "nu_stderr": _boot_stderr(_nu, chosen, n_boot, seed)})
    last = rows[-1]
    scale = math.sqrt(last["configurations"] / default)
    rows.append({"configurations": default,
                 "cpu_seconds": default / configs_per_run * one_run_seconds,
                 "default": True, "extrapolated": True,
                 **{f"{name}_stderr": last[f"{name}_stderr"] * scale
                    for name in ("alpha", "tau", "nu")}})
    return rows


# ------------------------------------------------------------------------ segmentation
def plain_watershed(volume: np.ndarray, h: float, origin, min_distance: int = 7
                    ) -> Segmentation:
    """The plain scikit-image documentation recipe, packaged for scoring beside ``segment``.

    Otsu threshold, Euclidean distance transform, ``peak_local_max`` with a fixed
    ``min_distance`` (voxels), watershed of the negated distance map, label centroids, radius
    of the ball of the label's voxel count.
    """
    from scipy import ndimage
    from skimage import filters, segmentation
    from skimage.feature import peak_local_max

    binary = volume > filters.threshold_otsu(volume)
    distance = ndimage.distance_transform_edt(binary)
    peaks = peak_local_max(distance, min_distance=min_distance,
                           labels=binary.astype(np.int32), exclude_border=False)
    markers = np.zeros(volume.shape, dtype=np.int32)
    markers[tuple(peaks.T)] = np.arange(1, len(peaks) + 1)
    labels = segmentation.watershed(-distance, markers, mask=binary).astype(np.int32)
    ids = np.arange(1, int(labels.max()) + 1)
    zyx = np.array(ndimage.center_of_mass(binary, labels, ids)).reshape(-1, 3)
    radii = np.cbrt(3 * ndimage.sum_labels(binary, labels, ids) / (4 * np.pi))
    centres = zyx[:, ::-1]
    upper = np.array(volume.shape[::-1]) - 0.5
    cut = np.any((centres - radii[:, None] < -0.5) | (centres + radii[:, None] > upper), axis=1)
    return Segmentation(packing=Packing(np.asarray(origin) + centres * h, radii * h,
                                        max_overlap=None),
                        cut=cut, fitted=np.zeros(len(ids), dtype=bool), label_ids=ids,
                        labels=labels, voxel_size=h, origin=np.asarray(origin),
                        blur=float("nan"), radius_estimate=float("nan"))


def _identical_bridges(truth: Packing, found: Packing, interior: np.ndarray,
                       tol: float) -> float:
    """Share of the true bridges made of interior grains (members and base) that the found
    packing has with the same members and base."""
    reference = find_bridges(truth, tol=tol)
    mapping = match_grains(truth, found, 0.5 * truth.radii.mean())
    relabel = np.where(mapping >= 0, mapping, -1 - np.arange(len(found)))
    theirs = {frozenset(relabel[b.members].tolist()): frozenset(relabel[b.base].tolist())
              for b in find_bridges(found, tol=tol)}
    wanted = [b for b in reference if interior[b.members].all() and interior[b.base].all()]
    same = sum(theirs.get(frozenset(b.members.tolist())) == frozenset(b.base.tolist())
               for b in wanted)
    return same / len(wanted) if wanted else math.nan


def segmentation_cost(truth: Packing, cases: Sequence[tuple[float, float]], extent: float, *,
                      tol: float, blur: float = 1.0, default_refine: str = "fit") -> list[dict]:
    """Centre error, radius bias, contact F1 and identical bridges of three segmentations
    of synthetic scans, against the voxels per diameter and the noise, with their seconds.

    Parameters
    ----------
    truth : Packing
        Rendered in a cube of edge ``extent`` (in mean diameters) about its centre, blurred by
        ``blur`` voxels, with Gaussian noise, supersampled partial volume.
    cases : sequence of (voxels per diameter, noise)
        Noise as a fraction of the grain/void contrast.
    tol : float
        Contact tolerance of the contact F1 and of the bridges, on both sides.
    """
    middle = 0.5 * (truth.centres.min(axis=0) + truth.centres.max(axis=0))
    diameter = 2.0 * truth.radii.mean()
    rows = []
    for vpd, noise in cases:
        h = diameter / vpd
        size = round(extent * vpd)
        origin = tuple(middle - 0.5 * (size - 1) * h)
        lo, hi = np.asarray(origin) - 0.5 * h, np.asarray(origin) + (size - 0.5) * h
        interior = np.all((truth.centres - truth.radii[:, None] > lo)
                          & (truth.centres + truth.radii[:, None] < hi), axis=1)
        effects = [PartialVolume("supersampled", 4), Blur(blur)]
        if noise > 0:
            effects.append(GaussianNoise(noise, seed=1))
        volume = render(truth, Scene(voxel_size=h, shape=(size,) * 3, origin=origin,
                                     effects=effects))
        methods = {"fit": lambda v, h, o: segment_grains(v, h, origin=o, refine="fit"),
                   "centroid": lambda v, h, o: segment_grains(v, h, origin=o,
                                                              refine="centroid"),
                   "plain scikit-image": plain_watershed}
        for method, run in methods.items():
            found, seconds = _timed(lambda run=run, v=volume, h=h, o=origin: run(v, h, o))
            score = compare(truth, found, tol=tol)
            rows.append({
                "voxels_per_diameter": float(vpd), "noise": float(noise),
                "method": method, "voxels": size ** 3, "cpu_seconds": seconds,
                "centre_rms_voxels": score.centre_rms,
                "radius_bias_voxels": score.radius_bias,
                "contact_f1": score.contacts[2],
                "identical_bridges": _identical_bridges(truth, found.packing, interior, tol),
                "default": method == default_refine})
    return rows


# ------------------------------------------------------------------ partial-volume model
def partial_volume_cost(radius_voxels: float = 5.0, grains: int = 8, seed: int = 0
                        ) -> list[dict]:
    """Image error of each partial-volume model against the exact one, and render seconds.

    ``grains`` spheres of ``radius_voxels`` at random sub-voxel positions on a loose lattice,
    rendered by each model; the error is per voxel, in units of the contrast.
    """
    rng = np.random.default_rng(seed)
    spacing = 2.0 * radius_voxels + 3.0
    side = math.ceil(grains ** (1 / 3))
    cells = np.array([(i, j, k) for i in range(side) for j in range(side)
                      for k in range(side)][:grains], dtype=float)
    centres = (cells + 0.5) * spacing + rng.uniform(-0.5, 0.5, size=cells.shape)
    packing = Packing(centres, radius_voxels)
    shape = (int(side * spacing),) * 3
    models = [("analytic", PartialVolume("analytic"))]
    models += [(f"supersampled {n}^3", PartialVolume("supersampled", n)) for n in (2, 4, 8)]
    models.append(("exact", PartialVolume("exact")))

    def draw(model):
        return render(packing, Scene(voxel_size=1.0, shape=shape, origin=(0.0, 0.0, 0.0),
                                     effects=[model]))

    exact, exact_seconds = _timed(lambda: draw(PartialVolume("exact")))
    default = Scene(voxel_size=1.0).partial_volume
    rows = []
    for name, model in models:
        image, seconds = (exact, exact_seconds) if model.method == "exact" else _timed(
            lambda model=model: draw(model))
        surface = (exact > 0) & (exact < 1)
        error = (image - exact)[surface]
        rows.append({"model": name, "cpu_seconds": seconds,
                     "rms_error": float(np.sqrt(np.mean(error ** 2))),
                     "max_error": float(np.abs(error).max()),
                     "volume_error": float(image.sum() / exact.sum() - 1.0),
                     "default": model == default})
    return rows


# --------------------------------------------------------------------------- shaking
def _violations(packing: Packing, eps: float) -> int:
    """Mobile grains without a stabilising triplet at the settling tolerance, plus pairs
    overlapping by more than it: the promises of a settled cycle, broken."""
    details = support_details(packing, tol=eps)
    mobile = ~packing.fixed
    unsupported = int(np.sum(np.all(details.triplets[mobile] == -1, axis=1)))
    deep = int(np.sum(overlaps(packing).depth > eps))
    return unsupported + deep


def shaking_cost(n: int, amplitude: float, settings: ShakeSettings, cycles: int,
                 mc_sweeps: Sequence[int], contact_eps: Sequence[float],
                 burn_in: Sequence[int], seed: int = 0, margin: float = 2.0) -> list[dict]:
    """φ error, stability violations and CPU seconds (total, and per cycle) of the shaking
    knobs.

    MC sweeps and the settling tolerance (``contact_eps``) are run for ``cycles`` cycles
    each from one deposit (deposit included in the seconds); their φ error is against the
    most expensive setting of the sweep (most sweeps, smallest tolerance). Burn-in: one run,
    φ at each burn-in length (positive) against φ at the longest, seconds cumulative from the
    deposit. ``settings`` carries every other knob; the defaults of :class:`ShakeSettings`
    are marked (the burn-in has none: the ensemble's ``equilibrate`` is the caller's).
    """
    rows = []
    defaults = ShakeSettings()

    def run(changed: dict):
        chosen = dataclasses.replace(settings, **changed)
        packing, seconds = _timed(lambda: simulate(n=n, amplitude=amplitude, cycles=cycles,
                                                   seed=seed, settings=chosen))
        return packing, seconds, chosen

    for knob, values, reference in (("mc_sweeps", mc_sweeps, max(mc_sweeps)),
                                    ("contact_eps", contact_eps, min(contact_eps))):
        measured = []
        for value in values:
            packing, seconds, chosen = run({knob: value})
            measured.append((value, packing.packing_fraction(margin=margin), seconds,
                             _violations(packing, chosen.contact_eps)))
        phi_reference = next(phi for value, phi, _, _ in measured if value == reference)
        for value, phi, seconds, broken in measured:
            rows.append({"knob": knob, "value": float(value), "phi": phi,
                         "phi_error": abs(phi - phi_reference), "violations": broken,
                         "cpu_seconds": seconds, "seconds_per_cycle": seconds / cycles,
                         "default": value == getattr(defaults, knob)})
    # burn-in: one run, shaken on from the deposit in stretches
    packing, spent = simulate(n=n, amplitude=amplitude, cycles=0, seed=seed,
                              settings=settings), 0.0
    states, done = [], 0
    for length in sorted(burn_in):
        packing, seconds = _timed(lambda p=packing, c=length - done, d=done: shake(
            p, amplitude, cycles=c, seed=seed, settings=settings, start_cycle=d))
        spent += seconds
        done = length
        states.append((length, packing.packing_fraction(margin=margin), spent,
                       _violations(packing, settings.contact_eps)))
    final = states[-1][1]
    for length, phi, seconds, broken in states:
        rows.append({"knob": "burn_in", "value": float(length), "phi": phi,
                     "phi_error": abs(phi - final), "violations": broken,
                     "cpu_seconds": seconds, "seconds_per_cycle": seconds / length,
                     "default": False})
    return rows


# -------------------------------------------------------------------------- fit methods
def _geometric(rng, alpha, size):
    """Sizes n >= 2 with P(n) ∝ e^{-αn}."""
    return 1 + rng.geometric(1.0 - math.exp(-alpha), size=size)


def _zeta(rng, tau, size, n_min=7, n_max=100_000):
    """Sizes n >= n_min with P(n) ∝ n^{-τ} (truncated far beyond any sample's reach)."""
    n = np.arange(n_min, n_max + 1)
    p = n.astype(float) ** -tau
    return rng.choice(n, size=size, p=p / p.sum())


def fit_methods(alpha: float, tau: float, bridges: int, repeats: int,
                boot_sizes: Sequence[int], configurations: int = 10, seed: int = 0
                ) -> list[dict]:
    """Bias, spread and seconds of the fits on samples drawn from known laws.

    α (maximum likelihood and least squares) on ``bridges`` sizes of a discrete exponential,
    τ (both methods) on ``bridges`` sizes n >= 7 of a discrete power law, each ``repeats``
    times; and the bootstrap of α over ``configurations`` configurations for each number of
    resamples, whose "estimate" is the bootstrap stderr and whose truth is the spread of
    the MLE over repeats.
    """
    rng = np.random.default_rng(seed)
    rows = []
    for law, truth, draw, fit in (
            ("alpha", alpha, lambda: _geometric(rng, alpha, bridges), fits.exponential),
            ("tau", tau, lambda: _zeta(rng, tau, bridges), fits.power_law)):
        samples = [draw() for _ in range(repeats)]
        for method in ("mle", "lsq"):
            values, seconds = _timed(lambda fit=fit, method=method, samples=samples: [
                _or_nan(lambda s=s: fit(s, method=method))[0] for s in samples])
            values = np.asarray(values)
            rows.append({"law": law, "method": method, "setting": 0, "truth": truth,
                         "bias": float(np.nanmean(values) - truth),
                         "spread": float(np.nanstd(values)),
                         "cpu_seconds": seconds / repeats, "default": method == "mle"})
    mle_spread = rows[0]["spread"] * math.sqrt(configurations)  # per-configuration sample
    per = bridges // configurations
    for n_boot in boot_sizes:
        def boots(n_boot=n_boot):
            return [fits.bootstrap(fits.exponential,
                                   [_geometric(rng, alpha, per) for _ in range(configurations)],
                                   n_boot=n_boot, seed=rng).stderr
                    for _ in range(max(repeats // 5, 2))]
        errors, seconds = _timed(boots)
        rows.append({"law": "alpha", "method": "bootstrap", "setting": n_boot,
                     "truth": mle_spread / math.sqrt(configurations),
                     "bias": float(np.mean(errors)) - mle_spread / math.sqrt(configurations),
                     "spread": float(np.std(errors)),
                     "cpu_seconds": seconds / max(repeats // 5, 2),
                     "default": n_boot == 1000})
    return rows


# ------------------------------------------------------------------- contact tolerance
def contact_tolerance(packings: Sequence[Packing], tolerances: Sequence[float],
                      reference: float) -> list[dict]:
    """Z, α, τ and bridge counts against the contact tolerance, pooled over packings.

    One neighbour search per packing at the largest tolerance, filtered to each smaller one
    (``ContactNetwork.filter``). ``reference`` is the tolerance the figures use (the library
    has no default on purpose); it is marked as the default.
    """
    networks, search_seconds = _timed(lambda: [contact_network(p, tol=max(tolerances))
                                               for p in packings])
    rows = []
    for tol in sorted(tolerances):
        def analyse(tol=tol):
            nets = [net.filter(tol=tol) for net in networks]
            sets = [find_bridges(p, tol=tol, contacts=net)
                    for p, net in zip(packings, nets, strict=True)]
            z = np.mean([net.coordination()[~p.fixed].mean()
                         for p, net in zip(packings, nets, strict=True)])
            return sets, z
        (sets, z), seconds = _timed(analyse)
        tables = [bs.table() for bs in sets]
        alpha = _or_nan(lambda t=tables: fits.exponential(stats.column(t, "size")))
        tau = _or_nan(lambda t=tables: fits.power_law(stats.column(t, "size", "all"), n_min=7))
        rows.append({"tol": float(tol), "Z": float(z), "alpha": alpha[0],
                     "alpha_stderr": alpha[1], "tau": tau[0], "tau_stderr": tau[1],
                     "linear": sum(bs.n_linear for bs in sets),
                     "complex": sum(bs.n_complex for bs in sets),
                     "n_ge_7": int(sum((bs.sizes >= 7).sum() for bs in sets)),
                     "fraction_in_bridges": float(np.mean([bs.fraction_in_bridges
                                                           for bs in sets])),
                     "cpu_seconds": seconds + search_seconds / len(tolerances),
                     "default": tol == reference})
    return rows


def summary_table(curves: dict) -> str:
    """One line per measured setting (error and CPU seconds) of the curves of
    ``notebooks/accuracy_cost.py``, keyed as there; ``*`` marks a default."""
    measured = [r for r in curves["configurations"] if not r["extrapolated"]]
    lines = [f"{'setting':<56} {'error':>10} {'CPU s':>9}"]

    def add(name, row, error, seconds="cpu_seconds"):
        mark = "*" if row["default"] else " "
        lines.append(f"{mark}{name:<55} {row[error]:>10.3g} {row[seconds]:>9.3g}")

    for row in [*measured, curves["configurations"][-1]]:
        extra = " (extrapolated)" if row["extrapolated"] else ""
        add(f"alpha stderr, {row['configurations']} configurations{extra}", row,
            "alpha_stderr")
    for row in curves["segmentation"]:
        add(f"centre rms (voxels), {row['method']}, {row['voxels_per_diameter']:g} v/d, "
            f"noise {row['noise']:g}", row, "centre_rms_voxels")
    for row in curves["partial_volume"]:
        add(f"rms voxel error, partial volume {row['model']}", row, "rms_error")
    for row in curves["shaking"]:
        add(f"|phi error|, {row['knob']} = {row['value']:g} ({row['violations']} "
            "violations)", row, "phi_error")
    for row in curves["fits"]:
        setting = f" n_boot={row['setting']}" if row["method"] == "bootstrap" else ""
        add(f"bias, {row['law']} {row['method']}{setting}", row, "bias")
    for row in curves["tolerance"]:
        lines.append(f"{'*' if row['default'] else ' '}tol {row['tol']:g}: Z {row['Z']:.2f}, "
                     f"alpha {row['alpha']:.2f}, tau {row['tau']:.2f}, {row['linear']} linear, "
                     f"{row['complex']} complex, {row['n_ge_7']} with n >= 7")
    return "\n".join(lines)
