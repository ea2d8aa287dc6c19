"""The figures' panels: size distributions, conditional distributions, Eq. 1, bridges in 3D,
segmentation steps.

Every function draws plain data computed elsewhere (:mod:`bridges.stats`,
:mod:`bridges.fits`, :mod:`bridges.views`, :func:`bridges.imaging.segmentation_stages`) on a
matplotlib Axes, a new one when ``ax`` is None, and returns it. Conventions, so that panels of
different figures read alike:

- a fit is drawn over its own range only, and its legend entry quotes the value and error
  bar (the fit's analytic stderr unless the caller passes another, e.g. a bootstrap's);
- on log axes, points with zero counts are left out, and a lower error bar that would reach
  zero is drawn down to a tenth of the value instead of off the axis;
- angles are in degrees on axes (radians inside the library), lengths in the packing's
  units (``unit``, grain diameters ``d`` for simulations);
- one colour per packing fraction (:func:`colour`) and per grain role in a bridge
  (:data:`ROLE_COLOURS`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from mpl_toolkits.mplot3d import Axes3D

from bridges import fits, stats
from bridges._clusters import Bridge
from bridges._docs import filled
from bridges._format import value_with_error
from bridges._packing import Packing
from bridges.imaging import SegmentationStages
from bridges.stats import (
    Ccdf,
    ConditionalHistograms,
    Histogram,
    LinearShare,
    SizeDistribution,
    SizeMoments,
)
from bridges.views import unwrapped

__all__ = [
    "ROLE_COLOURS",
    "against_z",
    "against_z_panels",
    "base_extension_top",
    "bridge_3d",
    "ccdf",
    "colour",
    "conditional",
    "cost_curves",
    "describe",
    "end_to_end",
    "label_slice",
    "linear_share",
    "log_pdf",
    "segmentation_steps",
    "size_distribution",
    "size_distribution_panels",
    "slice_circles",
    "theta2",
    "tolerance_scores",
    "tolerance_sweep",
    "tornado",
    "tornado_panels",
    "volume_slice",
]

# The paper's packing fractions, its two "experiment" systems and the DEM stand-in for its
# monodisperse beads, each a fixed colour (colour-blind safe, from matplotlib's tab10) so that
# every figure agrees.
_PHI_COLOURS = {0.58: "#1f77b4", 0.59: "#2ca02c", 0.60: "#ff7f0e", 0.62: "#d62728"}
_SYSTEM_COLOURS = {"mono": "#9467bd", "poly": "#8c564b", "mono-dem": "#17becf"}
ROLE_COLOURS = {"member": "#d62728", "base": "#1f77b4", "backbone": "#222222",
                "support": "#7f7f7f"}
"""Colours of a bridge's members, base particles, backbone bonds and support links."""

# Line style of each triplet rule (bridges.supports) where rules are drawn side by side.
_RULE_STYLES = {"lowest-centroid": "o-", "lowest-separation": "s--"}

# A lower error bar is never drawn below this fraction of its value on a log axis.
_LOG_FLOOR = 0.1


def colour(phi: float | None = None, system: str | None = None) -> str:
    """The colour of a packing fraction (0.58, 0.59, 0.60, 0.62) or a system ('mono', 'poly',
    'mono-dem').

    Parameters
    ----------
    phi : float, optional
        Matched to the nearest of the paper's packing fractions within 0.005.
    system : {"mono", "poly", "mono-dem"}, optional

    Returns
    -------
    str
        A matplotlib colour.

    Raises
    ------
    ValueError
        Neither or both given, or a value with no colour.
    """
    if (phi is None) == (system is None):
        raise ValueError("give exactly one of phi and system")
    if system is not None:
        if system not in _SYSTEM_COLOURS:
            raise ValueError(f"system must be one of {sorted(_SYSTEM_COLOURS)}, got {system!r}")
        return _SYSTEM_COLOURS[system]
    known = np.array(sorted(_PHI_COLOURS))
    nearest = known[np.argmin(np.abs(known - float(phi)))]
    if abs(nearest - float(phi)) > 0.005:
        raise ValueError(f"no colour for phi = {phi}; known: {known.tolist()}")
    return _PHI_COLOURS[float(nearest)]


def _axes(ax: Axes | None, three_d: bool = False) -> Axes:
    if ax is None:
        if three_d:
            return plt.figure(figsize=(5, 5), constrained_layout=True).add_subplot(
                projection="3d")
        return plt.subplots(figsize=(5, 4), constrained_layout=True)[1]
    if not isinstance(ax, Axes):
        raise TypeError(f"ax must be a matplotlib Axes, got {type(ax).__name__}")
    if three_d != isinstance(ax, Axes3D):
        raise ValueError("this panel needs a 3-D Axes (projection='3d')" if three_d
                         else "this panel needs a 2-D Axes, got a 3-D one")
    return ax


def _quoted(fit: fits.Fit, error) -> str:
    """``value ± error`` of a fit; ``error`` a number (default: the fit's stderr) or an
    interval (low, high)."""
    if error is None:
        return value_with_error(fit.value, fit.stderr)
    if np.ndim(error) == 1 and len(error) == 2:
        low, high = (float(e) for e in error)
        return f"{fit.value:.3g} (68 % interval {low:.3g}–{high:.3g})"
    return value_with_error(fit.value, float(error))


# Texts that several panels' docstrings share, filled in at import (``%(name)s`` on a line of
# its own), so that one wording serves every panel and a change reaches all of them.
_SHARED_DOCS = {
    "ax": "ax : Axes, optional\n    Axes to draw on; a new figure when None.",
    "style": "label : str, optional\n    Legend text of the data (default: what it is, and "
             "how many).\ncolor, marker\n    Style of the points and of the fit line.",
    "error": "error : float or (float, float), optional\n    Error bar, or 68 % interval, "
             "quoted in the legend\n    instead of ``fit.stderr`` (e.g. a bootstrap's).",
    "returns": "Returns\n-------\nAxes",
}


def _shared_doc(**raises):
    """Fill a panel's docstring from :data:`_SHARED_DOCS`; ``raises`` (``data``, ``kind``,
    ``law``) adds to its Returns section the Raises section of :func:`_check_inputs`."""
    texts = dict(_SHARED_DOCS)
    if raises:
        texts["returns"] += (f"\n\nRaises\n------\nTypeError\n    ``{raises['data']}`` is not "
                             f"{raises['kind']}, or ``fit`` not a Fit.\nValueError\n    "
                             f"``fit`` is not {raises['law']}.")
    return filled(texts)


@_shared_doc()
def describe(ax: Axes, *, tol: float | None = None, rule: str | None = None,
             configurations: int | None = None, where: str = "lower left") -> Axes:
    """State a panel's contact tolerance, triplet rule and number of configurations on it.

    On a panel with a legend the statement becomes the legend's title, so that the two never
    overlap and matplotlib places them together where they hide the least data; elsewhere it
    goes in the corner ``where``.

    Parameters
    ----------
    ax : Axes
    tol : float or sequence of float, optional
        Several (systems analysed at their own tolerances) are listed once each; an empty
        sequence (a panel whose systems are all left out) states none.
    rule : str, optional
    configurations : int, optional
    where : {"lower left", "lower right", "upper left", "upper right"}

    %(returns)s
    """
    corners = {"lower left": (0.02, 0.02, "left", "bottom"),
               "lower right": (0.98, 0.02, "right", "bottom"),
               "upper left": (0.02, 0.98, "left", "top"),
               "upper right": (0.98, 0.98, "right", "top")}
    if where not in corners:
        raise ValueError(f"where must be one of {sorted(corners)}, got {where!r}")
    parts = []
    if tol is not None and np.size(tol):
        parts.append("tol " + "/".join(f"{value:g}" for value in
                                       sorted(set(np.atleast_1d(tol).tolist()))))
    if rule is not None:
        parts.append(rule)
    if configurations is not None:
        parts.append(f"{configurations} configuration{'s' if configurations != 1 else ''}")
    if not parts:
        raise ValueError("nothing to describe: give tol, rule or configurations")
    x, y, ha, va = corners[where]
    text = ", ".join(parts)
    legend = ax.get_legend()
    if legend is not None and not isinstance(ax, Axes3D):
        ax.legend(fontsize=8, title=text, title_fontsize=8, loc="best", framealpha=0.85)
        return ax
    if isinstance(ax, Axes3D):
        ax.text2D(x, y, text, transform=ax.transAxes, ha=ha, va=va, fontsize=8, color="0.3")
    else:
        ax.text(x, y, text, transform=ax.transAxes, ha=ha, va=va, fontsize=8, color="0.3")
    return ax


# ------------------------------------------------------------------------ distributions
_P_LABELS = {"linear": r"$P_{lin}(n)$", "complex": r"$P_{comp}(n)$", "all": r"$P(n)$"}


def _check_inputs(value, kind: type, name: str, fit, params: tuple[str, ...],
                  what: str) -> bool:
    """Whether there is a fit to draw. TypeError unless ``value`` is the result object the
    panel draws and ``fit`` None or a Fit; ValueError for a fit of another law (one that has
    none of ``params``)."""
    if not isinstance(value, kind):
        raise TypeError(f"{name} must be a bridges.stats.{kind.__name__}, got "
                        f"{type(value).__name__}")
    if fit is None:
        return False
    if not isinstance(fit, fits.Fit):
        raise TypeError(f"fit must be a bridges.fits.Fit, got {type(fit).__name__}")
    if not any(name in fit.params for name in params):
        raise ValueError(f"fit must be {what}, got {fit.name}")
    return True

@_shared_doc()
def tornado(effects: Sequence[dict], *, label: str, default: float, ax: Axes | None = None,
            top: int | None = None) -> Axes:
    """Tornado plot of one quantity: each knob's change from the default with its error
    bar, largest on top (measurement knobs blue, simulation knobs orange).

    Parameters
    ----------
    effects : sequence of dict
        Rows with ``group``, ``knob``, ``value``, ``delta`` and ``delta_err``, largest first
        (:meth:`bridges.paper.fidelity.FidelityStudy.effects` of one quantity).
    label : str
        The quantity's symbol, for the axis.
    default : float
        The default's value of it.
    %(ax)s
    top : int, optional
        Only the first ``top`` effects.

    %(returns)s
    """
    effects = list(effects)[:top]
    if ax is None:
        ax = plt.figure(figsize=(5.5, 0.28 * max(len(effects), 4) + 1)).gca()
    y = np.arange(len(effects))[::-1]
    colours = ["tab:blue" if e["group"] == "measurement" else "tab:orange" for e in effects]
    ax.barh(y, [e["delta"] for e in effects], xerr=[e["delta_err"] for e in effects],
            color=colours, alpha=0.8, error_kw={"lw": 1})
    ax.set_yticks(y, [f"{e['knob']}: {e['value']}" for e in effects], fontsize=7)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel(f"Δ{label} from the default ({default:.3g})")
    ax.set_title("blue: measurement, orange: simulation", fontsize=8)
    return ax


def tornado_panels(effects: Sequence[dict], quantities: Sequence[str], *, labels: dict,
                   defaults: dict, top: int | None = 12, columns: int = 3):
    """A tornado plot (:func:`tornado`) per quantity, side by side in rows of ``columns``.

    Parameters
    ----------
    effects : sequence of dict
        The effects of every quantity, each row with its ``quantity`` beside the keys
        :func:`tornado` reads, largest first within a quantity
        (:meth:`bridges.paper.fidelity.FidelityStudy.effects`).
    quantities : sequence of str
        The quantities drawn, in this order.
    labels : dict
        Quantity -> its symbol, for the axis.
    defaults : dict
        Quantity -> the default's value of it.
    top : int, optional
        Only the first ``top`` effects of each quantity.
    columns : int
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rows = math.ceil(len(quantities) / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(16, 5 * rows), squeeze=False)
    for ax, quantity in zip(axes.flat, quantities, strict=False):
        tornado([e for e in effects if e["quantity"] == quantity], label=labels[quantity],
                default=defaults[quantity], ax=ax, top=top)
    for ax in axes.flat[len(quantities):]:  # a last row not filled
        ax.remove()
    figure.tight_layout()
    return figure


@_shared_doc()
def size_distribution(distribution: SizeDistribution, fit: fits.Fit | None = None, *,
                      ax: Axes | None = None, log_x: bool = False, label: str | None = None,
                      color=None, marker: str = "o", error=None,
                      log_bins: bool | None = None) -> Axes:
    """P(n) with counting error bars on log-linear (``log_x=False``) or log-log axes.

    Parameters
    ----------
    distribution : bridges.stats.SizeDistribution
        From :func:`bridges.stats.size_distribution`.
    fit : Fit, optional
        An exponential (α, :func:`bridges.fits.exponential`) or power-law (τ,
        :func:`bridges.fits.power_law`) fit to the same bridges. Its law is normalised over
        its fit range, so it is drawn scaled by the share of the distribution's bridges it
        used, over its range (up to the largest size present).
    %(ax)s
    log_x : bool
        Log-log axes (for τ) instead of log-linear (for α).
    %(style)s
    %(error)s
    log_bins : bool, optional
        Draw P(n) averaged over bins growing by a factor 2
        (:func:`bridges.stats.log_binned`), as the paper draws P(n) of all bridges on
        log-log axes; default: on log-log axes only. False draws every size's count.

    %(returns)s

    Raises
    ------
    TypeError
        ``distribution`` is not a SizeDistribution, or ``fit`` not a Fit.
    ValueError
        The fit is neither exponential nor power law, or used more bridges than the
        distribution holds.
    """
    if _check_inputs(distribution, SizeDistribution, "distribution", fit, ("alpha", "tau"),
                     "exponential (α) or power law (τ)"):
        if fit.n_used > distribution.total:
            raise ValueError(f"the fit used {fit.n_used} bridges but the distribution holds "
                             f"{distribution.total}: they are not of the same bridges")
    ax = _axes(ax)
    binned = log_x if log_bins is None else bool(log_bins)
    shown = stats.log_binned(distribution) if binned else distribution
    seen = shown.p > 0
    n, p, p_err = shown.n[seen], shown.p[seen], shown.p_err[seen]
    lower = np.minimum(p_err, (1 - _LOG_FLOOR) * p)
    data_label = label if label is not None else (
        f"{distribution.kind} bridges ({distribution.total})")
    if binned:
        data_label += ", log bins"
    points = ax.errorbar(n, p, yerr=(lower, p_err), fmt=marker, color=color, ms=4, capsize=2,
                         lw=1, label=data_label)
    if fit is not None:
        top = min(fit.n_max, float(distribution.n.max()))
        grid = np.linspace(fit.n_min, top, 200) if log_x else np.arange(fit.n_min, top + 1)
        share = fit.n_used / distribution.total
        if "alpha" in fit.params:
            law = np.exp(fit.params["log_norm"] - fit.params["alpha"] * grid)
        else:
            law = np.exp(fit.params["log_norm"] - fit.params["tau"] * np.log(grid))
        upper = "∞" if math.isinf(fit.n_max) else f"{fit.n_max:g}"
        ax.plot(grid, share * law, "-", color=points[0].get_color(), lw=1.5,
                label=f"{fit.name} = {_quoted(fit, error)} ({fit.method}, "
                      f"n = {fit.n_min:g}..{upper})")
    ax.set_yscale("log")
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel("bridge size $n$")
    ax.set_ylabel(_P_LABELS[distribution.kind])
    ax.legend(fontsize=8)
    return ax


@_shared_doc()
def conditional(histograms: ConditionalHistograms, *, name: str, unit: str = "",
                ax: Axes | None = None, sizes: Sequence[int] | None = None,
                pooled: Histogram | None = None, angle: bool = False,
                cmap: str = "viridis") -> Axes:
    """A family of conditional distributions p(v|n), one line per size, with error bars.

    Parameters
    ----------
    histograms : bridges.stats.ConditionalHistograms
        From :func:`bridges.stats.conditional`.
    name : str
        Symbol of the variable for the axis labels, e.g. ``"b"`` or ``r"\\Theta"`` (TeX).
    unit : str
        Unit of the variable (``"d"``...); ignored with ``angle=True`` (degrees).
    %(ax)s
    sizes : sequence of int, optional
        The sizes to draw (default all of ``histograms.n``).
    pooled : bridges.stats.Histogram, optional
        The distribution pooled over all sizes, drawn as a thick black line.
    angle : bool
        The values are angles in radians: drawn in degrees, densities per degree.
    cmap : str
        Colour map of the sizes.

    %(returns)s

    Raises
    ------
    TypeError
        ``histograms`` or ``pooled`` of the wrong type.
    ValueError
        A size that ``histograms`` does not hold.
    """
    if not isinstance(histograms, ConditionalHistograms):
        raise TypeError(f"histograms must be a bridges.stats.ConditionalHistograms, got "
                        f"{type(histograms).__name__}")
    if pooled is not None and not isinstance(pooled, Histogram):
        raise TypeError(f"pooled must be a bridges.stats.Histogram, got "
                        f"{type(pooled).__name__}")
    wanted = histograms.n if sizes is None else np.asarray(sizes, dtype=np.int64)
    missing = np.setdiff1d(wanted, histograms.n)
    if missing.size:
        raise ValueError(f"no histogram for sizes {missing.tolist()}; held: "
                         f"{histograms.n.tolist()}")
    ax = _axes(ax)
    # radians -> degrees on the axis, and densities per degree so that they still integrate
    x_scale = 180 / np.pi if angle else 1.0
    colours = plt.get_cmap(cmap)(np.linspace(0.0, 0.9, max(len(wanted), 1)))
    for c, size in zip(colours, wanted, strict=False):
        k = int(np.flatnonzero(histograms.n == size)[0])
        ax.errorbar(histograms.centres * x_scale, histograms.density[k] / x_scale,
                    yerr=histograms.density_err[k] / x_scale, fmt="o-", ms=3, lw=1,
                    capsize=1.5, color=c, label=f"n = {size} ({histograms.total[k]})")
    if pooled is not None:
        ax.plot(pooled.centres * x_scale, pooled.density / x_scale, "-", color="k", lw=2.5,
                label=f"all n ({pooled.total})")
    shown_unit = "deg" if angle else unit
    ax.set_xlabel(f"${name}$" + (f" ({shown_unit})" if shown_unit else ""))
    ax.set_ylabel(f"$p({name}|n)$" + (f" (1/{shown_unit})" if shown_unit else ""))
    ax.legend(fontsize=8)
    return ax


@_shared_doc(data="moments", kind="SizeMoments", law="an Eq. 1 fit")
def theta2(moments: SizeMoments, fit: fits.Fit | None = None, *, ax: Axes | None = None,
           s_offset: int = 1, label: str | None = None, color=None, error=None,
           marker: str = "o") -> Axes:
    """<Θ²> against bridge size n, with the Eq. 1 fit over its range.

    Parameters
    ----------
    moments : bridges.stats.SizeMoments
        ``bridges.stats.mean_square(tables, "theta")`` (radians²).
    fit : Fit, optional
        From :func:`bridges.fits.fit_theta2`, fitted against s = n - ``s_offset``.
    %(ax)s
    s_offset : int
        s = n - s_offset: 1 for links (the default reading), 0 for s = n.
    %(style)s
    %(error)s
        It is quoted for ``a``; Eq. 1's fit can be bimodal in ``a``: quote a bootstrap
        interval.

    %(returns)s
    """
    _check_inputs(moments, SizeMoments, "moments", fit, ("a",),
                  "an Eq. 1 fit (bridges.fits.fit_theta2)")
    ax = _axes(ax)
    points = ax.errorbar(moments.n, moments.mean_square, yerr=moments.mean_square_err,
                         fmt=marker, ms=4, capsize=2, color=color,
                         label=label if label is not None else "linear bridges")
    if fit is not None:
        s = np.linspace(fit.n_min, fit.n_max, 200)
        curve = fits.theta2(s, fit.params["a"], fit.params["sigma0"], fit.params["sigma_eq"])
        ax.plot(s + s_offset, curve, "-", color=points[0].get_color(), lw=1.5,
                label=f"Eq. 1: a = {_quoted(fit, error)}, "
                      f"σ₀ = {fit.params['sigma0']:.2f}, σ_eq = {fit.params['sigma_eq']:.2f}")
    ax.set_xlabel("bridge size $n$")
    ax.set_ylabel(r"$\langle\Theta^2\rangle$ (rad$^2$)")
    ax.legend(fontsize=8)
    return ax


@_shared_doc(data="histogram", kind="a Histogram", law="an exponential-tail fit")
def log_pdf(histogram: Histogram, fit: fits.Fit | None = None, *, ax: Axes | None = None,
            name: str = "b", label: str | None = None, color=None, marker: str = "o") -> Axes:
    """A pooled pdf on a log axis against the scaled variable, e.g. log p(b) against b/<b>.

    Parameters
    ----------
    histogram : bridges.stats.Histogram
        From :func:`bridges.stats.pooled` (``scale_by_mean=True`` for x/<x>).
    fit : Fit, optional
        From :func:`bridges.fits.exponential_tail` of the same values, drawn over its range.
    %(ax)s
    name : str
        Symbol of the variable (TeX).
    %(style)s

    %(returns)s
    """
    _check_inputs(histogram, Histogram, "histogram", fit, ("k",),
                  "an exponential tail (bridges.fits.exponential_tail)")
    ax = _axes(ax)
    seen = histogram.counts > 0
    x, p, p_err = histogram.centres[seen], histogram.density[seen], histogram.density_err[seen]
    points = ax.errorbar(x, p, yerr=(np.minimum(p_err, (1 - _LOG_FLOOR) * p), p_err),
                         fmt=marker, ms=4, capsize=2, lw=1, color=color,
                         label=label if label is not None else f"{histogram.total} values")
    if fit is not None:
        grid = np.linspace(fit.n_min, float(x.max()), 50)
        ax.plot(grid, np.exp(fit.params["log_norm"] - fit.params["k"] * grid), "-",
                color=points[0].get_color(), lw=1.5,
                label=f"tail decay {value_with_error(fit.value, fit.stderr)}")
    scaled = histogram.scale != 1.0
    ax.set_yscale("log")
    ax.set_xlabel(f"${name}/\\langle {name}\\rangle$" if scaled else f"${name}$")
    ax.set_ylabel(f"$p({name}/\\langle {name}\\rangle)$" if scaled else f"$p({name})$")
    ax.legend(fontsize=8)
    return ax


@_shared_doc()
def ccdf(tail: Ccdf, *, ax: Axes | None = None, scale: float = 1.0, name: str = "b",
         label: str | None = None, color=None) -> Axes:
    """A complementary CDF P(X >= x) as a step line on a log axis.

    Parameters
    ----------
    tail : bridges.stats.Ccdf
        From :func:`bridges.stats.ccdf`.
    %(ax)s
    scale : float
        Divide x by it (e.g. the mean, for x/<x>).
    name : str
        Symbol of the variable (TeX).
    label : str, optional
        Legend text.
    color
        Colour of the line.

    %(returns)s
    """
    if not isinstance(tail, Ccdf):
        raise TypeError(f"tail must be a bridges.stats.Ccdf, got {type(tail).__name__}")
    ax = _axes(ax)
    ax.step(tail.x / scale, tail.ccdf, where="post", color=color, label=label)
    ax.set_yscale("log")
    shown = f"{name}/\\langle {name}\\rangle" if scale != 1.0 else name
    ax.set_xlabel(f"${shown}$")
    ax.set_ylabel(f"$P(\\geq {shown})$")
    if label is not None:
        ax.legend(fontsize=8)
    return ax


@_shared_doc()
def linear_share(share: LinearShare, *, ax: Axes | None = None, label: str | None = None,
                 color=None, marker: str = "o") -> Axes:
    """The share of linear bridges against bridge size, with binomial error bars.

    Parameters
    ----------
    share : bridges.stats.LinearShare
        From :func:`bridges.stats.linear_share`.
    %(ax)s
    %(style)s

    %(returns)s

    Raises
    ------
    TypeError
        ``share`` is not a LinearShare.
    """
    if not isinstance(share, LinearShare):
        raise TypeError(f"share must be a bridges.stats.LinearShare, got "
                        f"{type(share).__name__}")
    ax = _axes(ax)
    ax.errorbar(share.n, share.share, yerr=share.share_err, fmt=f"{marker}-", ms=3, lw=1,
                capsize=1.5, color=color, label=label)
    ax.axhline(0.5, color="0.6", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("bridge size $n$")
    ax.set_ylabel("share of linear bridges")
    if label is not None:
        ax.legend(fontsize=8)
    return ax


def size_distribution_panels(systems: Sequence, estimates: dict, *, tol: float, scan_tols,
                             rule: str):
    """Fig. 3: P_lin(n) with α and P(n) with τ of the scans (top) and of the simulations
    (bottom), each row ending with the share of linear bridges.

    Parameters
    ----------
    systems : sequence
        The systems, as :func:`bridges.paper.experiment.systems` returns them: each with
        ``key``, ``label``, ``colour``, ``marker``, ``configurations`` and ``experiment``
        (True for a scan or its truth).
    estimates : dict
        By system key, its ``"alpha"`` and ``"tau"`` estimates (:class:`bridges.recipe.Estimate`,
        their fit drawn with their error bar).
    tol : float
        Contact tolerance of the simulations.
    scan_tols : sequence of float
        Those of the scans.
    rule : str
        Triplet rule.

    Returns
    -------
    matplotlib.figure.Figure
    """
    figure, axes = plt.subplots(2, 3, figsize=(16, 9.5), constrained_layout=True)
    panels = {(True, "linear"): axes[0, 0], (True, "all"): axes[0, 1],
              (False, "linear"): axes[1, 0], (False, "all"): axes[1, 1]}
    for s in systems:
        for kind, fit_name in (("linear", "alpha"), ("all", "tau")):
            result = estimates[s.key][fit_name]
            size_distribution(stats.size_distribution(s.configurations, kind), result.fit,
                              ax=panels[(s.experiment, kind)], log_x=kind == "all",
                              label=s.label, color=s.colour, marker=s.marker,
                              error=result.stderr)
        linear_share(stats.linear_share(s.configurations),
                     ax=axes[0 if s.experiment else 1, 2], label=s.label, color=s.colour,
                     marker=s.marker)
    titles = {(0, 0): "(a) scans: linear bridges", (0, 1): "(b) scans: all bridges",
              (1, 0): "(c) simulations: linear bridges", (1, 1): "(d) simulations: all bridges",
              (0, 2): "scans: share of linear bridges", (1, 2): "simulations: share of linear"}
    for (row, col), title in titles.items():
        axes[row, col].set_title(title)
        experimental = row == 0
        n_conf = sum(len(s.configurations) for s in systems if s.experiment == experimental)
        describe(axes[row, col], tol=scan_tols if experimental else tol, rule=rule,
                 configurations=n_conf, where="upper right" if col == 2 else "lower left")
    return figure


def tolerance_sweep(rows: Sequence, *, control: float, control_tol: float,
                    linear_rule: str = "lowest-centroid"):
    """The fraction of mobile grains in bridges against the contact tolerance for each
    triplet rule, beside P_lin(n) at each tolerance for one rule.

    Parameters
    ----------
    rows : sequence
        One per tolerance and rule, as :func:`bridges.paper.identification.tolerance_rule_sweep`
        returns them: each with ``tol``, ``rule``, ``in_bridges`` and ``linear_sizes``.
    control : float
        The fraction in bridges of a control (sequential deposition), drawn as a line.
    control_tol : float
        Its contact tolerance.
    linear_rule : str
        The rule whose linear bridges the right panel draws.

    Returns
    -------
    matplotlib.figure.Figure
    """
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for rule in dict.fromkeys(row.rule for row in rows):
        selected = [row for row in rows if row.rule == rule]
        left.semilogx([row.tol for row in selected], [row.in_bridges for row in selected],
                      _RULE_STYLES[rule], label=rule)
    left.axhline(control, color="0.5", ls=":", label=f"sequential control (tol {control_tol:g})")
    left.set_xlabel("contact tolerance tol (relative gap)")
    left.set_ylabel("fraction of mobile grains in bridges")
    left.set_ylim(0, 1)
    left.legend()
    left.set_title("collective settling")
    for row in rows:
        if row.rule == linear_rule and len(row.linear_sizes):
            size_distribution(stats.size_distribution(
                [{"size": row.linear_sizes, "kind": np.full(len(row.linear_sizes), "linear")}]),
                ax=right, label=f"tol {row.tol:g}")
    right.set_title(f"linear bridges, {linear_rule.replace('-', ' ')}")
    return figure


@_shared_doc()
def tolerance_scores(tols, precision, recall, f1, *, ax: Axes | None = None,
                     label: str | None = None, color=None) -> Axes:
    """Contact scores of segmented spheres against the contact tolerance: F1 (solid, its
    maximum marked), precision (dashed) and recall (dotted), on a log axis.

    Parameters
    ----------
    tols, precision, recall, f1 : array_like
        One value per tolerance, e.g. a ``ToleranceRule``'s fields.
    %(ax)s
    %(style)s

    %(returns)s

    Raises
    ------
    ValueError
        The four arrays differ in length, or hold no tolerance.
    """
    tols, precision, recall, f1 = (np.asarray(v, dtype=float).ravel()
                                   for v in (tols, precision, recall, f1))
    if not len(tols) or not len(tols) == len(precision) == len(recall) == len(f1):
        raise ValueError(f"tols, precision, recall and f1 must be non-empty and of one length, "
                         f"got {len(tols)}, {len(precision)}, {len(recall)}, {len(f1)}")
    ax = _axes(ax)
    (line,) = ax.plot(tols, f1, "-", lw=1.5, color=color, label=label)
    colour_ = line.get_color()
    ax.plot(tols, precision, "--", lw=0.9, color=colour_)
    ax.plot(tols, recall, ":", lw=0.9, color=colour_)
    best = int(np.argmax(f1))
    ax.plot(tols[best], f1[best], "o", ms=5, color=colour_)
    ax.set_xscale("log")
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("contact tolerance of the segmented spheres")
    ax.set_ylabel("F1 (—), precision (--), recall (··)")
    if label is not None:
        ax.legend(fontsize=8)
    return ax


@_shared_doc(data="moments", kind="SizeMoments", law="a scaling fit")
def end_to_end(moments: SizeMoments, fit: fits.Fit | None = None, *, ax: Axes | None = None,
               label: str | None = None, color=None, marker: str = "o", error=None) -> Axes:
    """ln R_n against ln(n - 1), R_n the rms end-to-end length, with the ν fit over its range.

    Parameters
    ----------
    moments : bridges.stats.SizeMoments
        ``bridges.stats.mean_square(tables, "end_to_end")``.
    fit : Fit, optional
        From :func:`bridges.fits.nu` (or :func:`bridges.fits.scaling` of ``moments.rms``
        against ``moments.links``).
    %(ax)s
    %(style)s
    %(error)s

    %(returns)s
    """
    _check_inputs(moments, SizeMoments, "moments", fit, ("exponent",),
                  "a scaling fit (bridges.fits.nu)")
    ax = _axes(ax)
    x = np.log(moments.links)
    y = np.log(moments.rms)
    # the error of ln R is σ_R / R
    y_err = np.divide(moments.rms_err, moments.rms, out=np.zeros_like(moments.rms),
                      where=moments.rms > 0)
    points = ax.errorbar(x, y, yerr=y_err, fmt=marker, ms=4, capsize=2, color=color,
                         label=label if label is not None else "linear bridges")
    if fit is not None:
        grid = np.linspace(np.log(fit.n_min), np.log(fit.n_max), 50)
        ax.plot(grid, fit.params["log_prefactor"] + fit.params["exponent"] * grid, "-",
                color=points[0].get_color(), lw=1.5,
                label=f"ν = {_quoted(fit, error)} ({fit.method}, n - 1 = "
                      f"{fit.n_min:g}..{fit.n_max:g})")
    ax.set_xlabel(r"$\ln(n-1)$")
    ax.set_ylabel(r"$\ln R_n$")
    ax.legend(fontsize=8)
    return ax


# ------------------------------------------------------------------------ bridges in 3D
def _sphere(ax, centre, radius, colour, alpha, resolution=24):
    u = np.linspace(0, 2 * np.pi, resolution)
    v = np.linspace(0, np.pi, resolution // 2 + 1)
    x = centre[0] + radius * np.outer(np.cos(u), np.sin(v))
    y = centre[1] + radius * np.outer(np.sin(u), np.sin(v))
    z = centre[2] + radius * np.outer(np.ones_like(u), np.cos(v))
    # no edges: on a transparent sphere they show as a wire mesh
    return ax.plot_surface(x, y, z, color=colour, alpha=alpha, shade=True, linewidth=0,
                           edgecolor="none", antialiased=True)


def _base_centroid(coordinates, bridge: Bridge) -> np.ndarray:
    """Horizontal centroid (x, y) of the base, after checking that the bridge's b is the
    base's radius of gyration about the vertical axis through it."""
    base = coordinates.base
    if len(base) == 0:
        raise ValueError("the bridge has no base particles")
    centroid = base[:, :2].mean(axis=0)
    gyration = float(np.sqrt(np.mean(np.sum((base[:, :2] - centroid) ** 2, axis=1))))
    if not math.isclose(gyration, bridge.base_extension, rel_tol=1e-6, abs_tol=1e-9):
        raise ValueError(f"bridge.base_extension = {bridge.base_extension:.6g} is not the "
                         f"radius of gyration about the vertical axis ({gyration:.6g}): was "
                         f"it found with extension_axis='main-axis'?")
    return centroid


@_shared_doc()
def bridge_3d(packing: Packing, bridge: Bridge, *, ax: Axes | None = None,
              spheres: bool = True, triplets: np.ndarray | None = None,
              vertical_axis: bool = False, unit: str = "d") -> Axes:
    """A bridge in 3D: members, base particles and backbone drawn apart.

    With ``spheres=True`` members are opaque shaded spheres and base particles transparent
    spheres of another colour; with ``spheres=False`` (the backbone view) grains are points
    and the backbone, thick lines between member centres, is what shows. Coordinates are
    unwrapped across the periodic box (:func:`bridges.views.unwrapped`).

    Parameters
    ----------
    packing : Packing
    bridge : Bridge
        A bridge of ``packing`` (from :func:`bridges.find_bridges`).
    %(ax)s
        A 3-D Axes (``projection="3d"``).
    spheres : bool
        Grains as spheres, or as points (backbone view).
    triplets : ndarray of int, shape (N, 3), optional
        The packing's stabilising triplets (``BridgeSet.supports.triplets``): each member's
        links to its base supports are then drawn as thin lines.
    vertical_axis : bool
        Draw the base extension b: the vertical axis through the centroid of the base, the
        base centres dropped onto a plane below the bridge, and the circle of radius b (their
        radius of gyration about the axis) in that plane. The bridge must have been found
        with ``extension_axis="vertical"`` (the default).
    unit : str
        Length unit of the axis labels.

    %(returns)s

    Raises
    ------
    TypeError, ValueError
        Bad packing or bridge (see :func:`bridges.views.unwrapped`), a 2-D ``ax``,
        ``triplets`` of the wrong shape, or (with ``vertical_axis``) a bridge whose b is not
        about the vertical axis.
    """
    coordinates = unwrapped(packing, bridge)
    if triplets is not None:
        triplets = np.asarray(triplets)
        if triplets.shape != (len(packing), 3):
            raise ValueError(f"triplets must have shape ({len(packing)}, 3), got "
                             f"{triplets.shape}")
    # checked before anything is drawn
    centroid = _base_centroid(coordinates, bridge) if vertical_axis else None
    ax = _axes(ax, three_d=True)
    members, base = coordinates.members, coordinates.base
    radii_m, radii_b = packing.radii[bridge.members], packing.radii[bridge.base]
    if spheres:
        for centre, radius in zip(members, radii_m, strict=True):
            _sphere(ax, centre, radius, ROLE_COLOURS["member"], 1.0)
        for centre, radius in zip(base, radii_b, strict=True):
            _sphere(ax, centre, radius, ROLE_COLOURS["base"], 0.25)
    else:
        ax.scatter(*members.T, s=60, color=ROLE_COLOURS["member"], depthshade=False)
        ax.scatter(*base.T, s=30, color=ROLE_COLOURS["base"], alpha=0.5, depthshade=False)
    for a, b in coordinates.backbone:
        ax.plot(*np.column_stack([members[a], members[b]]), color=ROLE_COLOURS["backbone"],
                lw=4 if not spheres else 2.5, solid_capstyle="round")
    if triplets is not None:
        where = {int(grain): k for k, grain in enumerate(bridge.base)}
        for k, member in enumerate(bridge.members):
            for support in triplets[member]:
                if int(support) in where:
                    ax.plot(*np.column_stack([members[k], base[where[int(support)]]]),
                            color=ROLE_COLOURS["support"], lw=1, ls="--")
    if vertical_axis:
        b = bridge.base_extension
        low = float((base[:, 2] - radii_b).min())
        ax.plot([centroid[0]] * 2, [centroid[1]] * 2, [low, (members[:, 2] + 2 * radii_m).max()],
                color="k", lw=1.2, ls=":")
        # the base centres dropped onto a plane below the bridge, where b is their radius
        # of gyration about the axis
        for centre in base:
            ax.plot([centre[0]] * 2, [centre[1]] * 2, [centre[2], low], color="0.5", lw=0.8,
                    ls=":")
        ax.scatter(base[:, 0], base[:, 1], np.full(len(base), low), s=15,
                   color=ROLE_COLOURS["base"], depthshade=False)
        angle = np.linspace(0, 2 * np.pi, 100)
        ax.plot(centroid[0] + b * np.cos(angle), centroid[1] + b * np.sin(angle),
                np.full_like(angle, low), color="k", ls="--", lw=1.2)
        ax.plot([centroid[0], centroid[0] + b], [centroid[1]] * 2, [low, low], color="k",
                lw=2)
        ax.text(centroid[0] + 0.5 * b, centroid[1], low, f"  b = {b:.2f} {unit}", fontsize=9)
    everything = np.vstack([members, base])
    reach = np.concatenate([radii_m, radii_b])
    lo = (everything - reach[:, None]).min(axis=0)
    hi = (everything + reach[:, None]).max(axis=0)
    middle, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max()
    # equal scales on the three axes, or spheres look like eggs
    ax.set_xlim(middle[0] - half, middle[0] + half)
    ax.set_ylim(middle[1] - half, middle[1] + half)
    ax.set_zlim(middle[2] - half, middle[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.set_zlabel(f"z ({unit})")
    handles = [
        Line2D([], [], marker="o", ls="", color=ROLE_COLOURS["member"],
               label=f"members ({bridge.size})"),
        Line2D([], [], marker="o", ls="", color=ROLE_COLOURS["base"], alpha=0.5,
               label=f"base ({bridge.n_base})"),
        Line2D([], [], color=ROLE_COLOURS["backbone"], lw=3,
               label=f"backbone ({len(coordinates.backbone)} bonds)"),
    ]
    if triplets is not None:
        handles.append(Line2D([], [], color=ROLE_COLOURS["support"], lw=1, ls="--",
                              label="rests on base"))
    ax.legend(handles=handles, fontsize=8, loc="upper left")
    return ax


@_shared_doc()
def base_extension_top(packing: Packing, bridge: Bridge, *, ax: Axes | None = None,
                       unit: str = "d") -> Axes:
    """Top view of a bridge's base and its base extension b.

    Base particles and members are drawn projected on the horizontal plane; b, the radius
    of gyration of the base particles about the vertical axis through their centroid, is
    the radius of the dashed circle around that centroid, with the lines from the centroid
    to each base centre whose mean square it is.

    Parameters
    ----------
    packing : Packing
    bridge : Bridge
        Found with ``extension_axis="vertical"`` (the default).
    %(ax)s
    unit : str
        Length unit of the axis labels.

    %(returns)s

    Raises
    ------
    ValueError
        The bridge has no base, or its ``base_extension`` is not the radius of gyration
        about the vertical axis (it was found with ``extension_axis="main-axis"``).
    """
    coordinates = unwrapped(packing, bridge)
    base = coordinates.base
    centroid = _base_centroid(coordinates, bridge)
    b = bridge.base_extension
    ax = _axes(ax)
    for centre, radius in zip(base, packing.radii[bridge.base], strict=True):
        ax.add_patch(Circle(centre[:2], radius, facecolor=ROLE_COLOURS["base"], alpha=0.3,
                            edgecolor=ROLE_COLOURS["base"]))
        ax.plot(*np.column_stack([centroid, centre[:2]]), color="0.35", lw=0.8)
    for centre, radius in zip(coordinates.members, packing.radii[bridge.members],
                              strict=True):
        ax.add_patch(Circle(centre[:2], 0.5 * radius, facecolor="none",
                            edgecolor=ROLE_COLOURS["member"], lw=1.5))
    for a, c in coordinates.backbone:
        ax.plot(*np.column_stack([coordinates.members[a, :2], coordinates.members[c, :2]]),
                color=ROLE_COLOURS["backbone"], lw=2.5)
    ax.add_patch(Circle(centroid, b, facecolor="none", edgecolor="k", ls="--", lw=1.5))
    ax.annotate("", xy=(centroid[0] + b, centroid[1]), xytext=centroid,
                arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5})
    ax.text(centroid[0] + 0.5 * b, centroid[1] - 0.05 * b, f"b = {b:.2f} {unit}", ha="center",
            va="top", fontsize=10, bbox={"facecolor": "w", "edgecolor": "none", "alpha": 0.8})
    ax.plot(*centroid, "k+", ms=12, mew=2)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.legend(handles=[
        Line2D([], [], marker="o", ls="", color=ROLE_COLOURS["base"], alpha=0.5,
               label=f"base, projected ({bridge.n_base})"),
        Line2D([], [], marker="o", ls="", mfc="none", color=ROLE_COLOURS["member"],
               label=f"members ({bridge.size})"),
        Line2D([], [], color=ROLE_COLOURS["backbone"], lw=2.5, label="backbone"),
        Line2D([], [], color="k", ls="--", label="radius of gyration b"),
        Line2D([], [], color="k", marker="+", ls="", label="base centroid"),
    ], fontsize=8, loc="best")
    return ax


# ----------------------------------------------------------------- segmentation slices
def _extent(shape2d, voxel_size: float, origin) -> list[float]:
    """imshow extent (x0, x1, y0, y1) of a (ny, nx) slice: voxel centres at origin + i h."""
    h = float(voxel_size)
    ny, nx = shape2d
    return [origin[0] - 0.5 * h, origin[0] + (nx - 0.5) * h,
            origin[1] - 0.5 * h, origin[1] + (ny - 0.5) * h]


def _slice(volume: np.ndarray, k: int) -> np.ndarray:
    volume = np.asarray(volume)
    if volume.ndim != 3:
        raise ValueError(f"volume must be 3-D (z, y, x), got shape {volume.shape}")
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) \
            or not 0 <= k < volume.shape[0]:
        raise ValueError(f"slice index k must be an int in 0..{volume.shape[0] - 1}, got {k!r}")
    return volume[k]


@_shared_doc()
def volume_slice(volume: np.ndarray, k: int, *, ax: Axes | None = None,
                 voxel_size: float = 1.0, origin=(0.0, 0.0, 0.0), cmap: str = "gray",
                 colorbar: str | None = None, unit: str = "d", **imshow_kwargs) -> Axes:
    """Slice ``k`` (along z) of a volume, in the packing's coordinates.

    Parameters
    ----------
    volume : ndarray, shape (nz, ny, nx)
    k : int
        Slice index along z.
    %(ax)s
    voxel_size : float
    origin : sequence of 3 float
        Position (x, y, z) of the centre of voxel (0, 0, 0).
    cmap : str
    colorbar : str, optional
        Label of a colour bar; none if None.
    unit : str
        Length unit of the axis labels.
    **imshow_kwargs
        Passed to :meth:`matplotlib.axes.Axes.imshow` (``vmin``, ``vmax``...).

    %(returns)s
    """
    image = _slice(volume, k)
    ax = _axes(ax)
    shown = ax.imshow(image.astype(float) if image.dtype == bool else image, cmap=cmap,
                      origin="lower", extent=_extent(image.shape, voxel_size, origin),
                      interpolation="nearest", **imshow_kwargs)
    if colorbar is not None:
        ax.figure.colorbar(shown, ax=ax, shrink=0.8, label=colorbar)
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    return ax


@_shared_doc()
def label_slice(labels: np.ndarray, k: int, ridges: np.ndarray | None = None, *,
                ax: Axes | None = None, voxel_size: float = 1.0, origin=(0.0, 0.0, 0.0),
                unit: str = "d", seed: int = 0) -> Axes:
    """Slice ``k`` of watershed labels, one random colour per label, ridge lines white.

    Parameters
    ----------
    labels : ndarray of int, shape (nz, ny, nx)
        0 is void.
    k : int
    ridges : ndarray of bool, optional
        Same shape as ``labels``: voxels drawn white (the watershed ridge lines).
    %(ax)s
    voxel_size, origin, unit
        As in :func:`volume_slice`.
    seed : int
        Seed of the label colours (neighbours get unrelated colours).

    %(returns)s
    """
    image = _slice(labels, k)
    if image.dtype.kind not in "iu":
        raise ValueError(f"labels must be integers, got {image.dtype}")
    top = int(np.asarray(labels).max())
    colours = np.random.default_rng(seed).uniform(0.15, 0.95, size=(top + 1, 3))
    colours[0] = 0.0  # void black
    rgb = colours[image]
    if ridges is not None:
        ridges = np.asarray(ridges)
        if ridges.shape != np.shape(labels):
            raise ValueError(f"ridges has shape {ridges.shape}, labels {np.shape(labels)}")
        rgb[ridges[k]] = 1.0
    ax = _axes(ax)
    ax.imshow(rgb, origin="lower", extent=_extent(image.shape, voxel_size, origin),
              interpolation="nearest")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    return ax


@_shared_doc()
def slice_circles(ax: Axes, packing: Packing, z: float, *, color="w", ls: str = "-",
                  lw: float = 1.0, marker: str = "+", label: str | None = None,
                  centre_window: float = 0.5) -> Axes:
    """Outline where a packing's grains cut the plane at height ``z``, and mark centres.

    Each grain crossing the plane is drawn as its cross-section circle; the centres of those
    within ``centre_window`` radii of the plane are marked.

    Parameters
    ----------
    ax : Axes
    packing : Packing
    z : float
        Height of the plane, in the packing's units.
    color, ls, lw, marker
        Style of circles and centre markers.
    label : str, optional
        Legend text.
    centre_window : float
        Grains with ``|z_i - z| < centre_window * r_i`` get their centre marked.

    %(returns)s
    """
    if not isinstance(packing, Packing):
        raise TypeError(f"packing must be a Packing, got {type(packing).__name__}")
    ax = _axes(ax)
    # circles beyond the image must not widen the view
    limits = ax.get_xlim(), ax.get_ylim()
    height = packing.centres[:, 2] - float(z)
    radii = packing.radii
    cut = np.abs(height) < radii
    for centre, radius, dz in zip(packing.centres[cut], radii[cut], height[cut], strict=True):
        ax.add_patch(Circle(centre[:2], math.sqrt(radius**2 - dz**2), fill=False, color=color,
                            ls=ls, lw=lw))
    near = np.abs(height) < centre_window * radii
    ax.plot(packing.centres[near, 0], packing.centres[near, 1], marker, color=color, ls="",
            ms=9 if marker == "+" else 6, mew=1.5, label=label)
    ax.set_xlim(limits[0])
    ax.set_ylim(limits[1])
    return ax


def segmentation_steps(stages: SegmentationStages, k: int, truth: Packing | None = None,
                       found: Packing | None = None, *, unit: str = "d"):
    """The segmentation of one slice, step by step: a figure of six panels.

    (a) raw slice; (b) after noise removal; (c) binarised; (d) distance map with the
    markers near the slice; (e) watershed labels with ridge lines; (f) the raw slice with
    the true grains (white, ``+``) and the recovered ones (red dashed, ``x``).

    Parameters
    ----------
    stages : bridges.imaging.SegmentationStages
    k : int
        Slice index along z.
    truth, found : Packing, optional
        The packing the scan was rendered from and the one segmentation recovered, both in
        the scan's coordinates; panel (f) shows whichever are given.
    unit : str
        Length unit of the axis labels.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not isinstance(stages, SegmentationStages):
        raise TypeError(f"stages must be SegmentationStages, got {type(stages).__name__}")
    figure, axes = plt.subplots(2, 3, figsize=(13, 8.6), constrained_layout=True)
    axes = axes.ravel()
    grid = {"voxel_size": stages.voxel_size, "origin": stages.origin, "unit": unit}
    z = stages.origin[2] + k * stages.voxel_size
    volume_slice(stages.raw, k, ax=axes[0], colorbar="grey level", **grid)
    volume_slice(stages.denoised, k, ax=axes[1], colorbar="grey level", **grid)
    volume_slice(stages.binary, k, ax=axes[2], **grid)
    volume_slice(stages.distance * stages.voxel_size, k, ax=axes[3], cmap="magma",
                 colorbar=f"distance to void ({unit})", **grid)
    near = np.abs(stages.marker_centres[:, 2] - z) < \
        0.5 * stages.radius_estimate * stages.voxel_size
    axes[3].plot(*stages.marker_centres[near, :2].T, "o", color="c", ms=4,
                 label="markers (near the slice)")
    axes[3].legend(fontsize=8, loc="upper right")
    label_slice(stages.labels, k, stages.ridges, ax=axes[4], **grid)
    volume_slice(stages.raw, k, ax=axes[5], **grid)
    if truth is not None:
        slice_circles(axes[5], truth, z, color="w", lw=2.5, marker="+", label="true")
    if found is not None:
        slice_circles(axes[5], found, z, color="r", ls="--", marker="x", label="recovered")
    if truth is not None or found is not None:
        axes[5].legend(fontsize=8, loc="upper right")
    titles = ("(a) raw slice", "(b) noise removed", "(c) binarised",
              "(d) distance map and markers", "(e) watershed labels, ridge lines (white)",
              "(f) centres: recovered on true")
    for axis, title in zip(axes, titles, strict=True):
        axis.set_title(title, fontsize=10)
    return figure


def _curve(ax, rows, x, y, label, **style):
    """One curve of rows, |y| against x, the default setting starred."""
    rows = [r for r in rows if r[y] == r[y]]  # NaN-free
    line, = ax.plot([r[x] for r in rows], [abs(r[y]) for r in rows], "o-", label=label,
                    **style)
    for r in rows:
        if r["default"]:
            ax.plot(r[x], abs(r[y]), "*", ms=14, color=line.get_color())


def cost_curves(curves: dict, noise: float):
    """The six panels of error (or value) against CPU seconds, the defaults starred.

    Parameters
    ----------
    curves : dict
        Rows per knob, as the functions of :mod:`bridges.paper.accuracy` return them: keys
        ``configurations``, ``segmentation``, ``partial_volume``, ``shaking``, ``fits`` and
        ``tolerance``.
    noise : float
        The noise level of the segmentation cases drawn (one curve per method).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(2, 3, figsize=(15, 9))
    for name in ("alpha", "tau", "nu"):
        _curve(axes[0, 0], curves["configurations"], "cpu_seconds", f"{name}_stderr", name)
    axes[0, 0].set(title="configurations per φ", ylabel="bootstrap stderr")
    for method in ("fit", "centroid", "plain scikit-image"):
        rows = [r for r in curves["segmentation"]
                if r["method"] == method and r["noise"] == noise]
        _curve(axes[0, 1], rows, "cpu_seconds", "centre_rms_voxels", method)
    axes[0, 1].set(title="segmentation, 6..10 voxels/d", ylabel="centre rms error (voxels)")
    _curve(axes[0, 2], curves["partial_volume"], "cpu_seconds", "rms_error", "vs exact")
    axes[0, 2].set(title="partial-volume model", ylabel="rms voxel error (contrast)")
    for knob in ("mc_sweeps", "contact_eps", "burn_in"):
        rows = [r for r in curves["shaking"] if r["knob"] == knob]
        _curve(axes[1, 0], rows, "cpu_seconds", "phi_error", knob)
    axes[1, 0].set(title="shaking (error 0 at the costliest: off the log axis)",
                   ylabel="|φ - φ(costliest)|")
    for law in ("alpha", "tau"):
        rows = [r for r in curves["fits"] if r["law"] == law and r["method"] != "bootstrap"]
        _curve(axes[1, 1], rows, "cpu_seconds", "spread", f"{law}: mle / lsq spread")
    _curve(axes[1, 1], [r for r in curves["fits"] if r["method"] == "bootstrap"], "cpu_seconds",
          "spread", "bootstrap stderr spread")
    axes[1, 1].set(title="fits on known laws", ylabel="spread")
    _curve(axes[1, 2], curves["tolerance"], "tol", "alpha", "α")
    _curve(axes[1, 2], curves["tolerance"], "tol", "Z", "Z")
    seconds = max(r["cpu_seconds"] for r in curves["tolerance"])
    axes[1, 2].set(title=f"contact tolerance (≤ {seconds:.2g} CPU s each, one search)",
                   ylabel="value (not an error)", xlabel="tol (relative gap)")
    for ax in axes.flat:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.legend(fontsize=8)
        if not ax.get_xlabel():
            ax.set_xlabel("CPU s")
    fig.tight_layout()
    return fig


# Marker and colour of each generator of the α(Z) panels (bridges.paper.alpha_vs_z).
_GENERATOR_STYLES = {"MC shaking": ("o", "#1f77b4"), "MC archive": ("s", "#2ca02c"),
                     "LAMMPS pour": ("^", "#d62728"), "LAMMPS tapped": ("v", "#9467bd")}


@_shared_doc()
def against_z(rows: Sequence[dict], *, quantity: str = "alpha", ax: Axes | None = None,
              reference: tuple[float, float, str] | None = None,
              supported: float = 0.05) -> Axes:
    """A quantity of the α(Z) table against the mean contact number Z: one marker per
    generator, one line per series through its tolerances, error bars in both directions.

    Rows where more than ``supported`` of the grains have no stabilising triplet are drawn
    hollow (the tolerance is below the generator's contact precision).

    Parameters
    ----------
    rows : sequence of dict
        Rows of :func:`bridges.paper.alpha_vs_z.series` (or its CSV): ``generator``,
        ``knob``, ``tol``, ``z``, ``z_err``, ``unsupported``, ``<quantity>`` and
        ``<quantity>_err``.
    quantity : str
        The column drawn, e.g. ``"alpha"``, ``"tau"``, ``"fraction_in_bridges"``.
    %(ax)s
    reference : (value, stderr, label), optional
        A value to show for the reader as a horizontal band (e.g. a published one).
    supported : float
        Largest share of unsupported grains drawn as a filled marker.

    %(returns)s
    """
    ax = _axes(ax)
    series: dict[tuple[str, str], list[dict]] = {}
    for row in rows:
        series.setdefault((row["generator"], row["knob"]), []).append(row)
    labelled = set()
    for (generator, knob), group in series.items():
        group = sorted((r for r in group if math.isfinite(r[quantity])), key=lambda r: r["z"])
        if not group:
            continue
        marker, color = _GENERATOR_STYLES.get(generator, ("D", "#7f7f7f"))
        default = generator != "MC shaking" or knob == "default"
        style = {"color": color, "alpha": 0.9 if default else 0.35, "lw": 1.0}
        z = np.array([r["z"] for r in group])
        y = np.array([r[quantity] for r in group])
        ax.plot(z, y, "-", **style)
        held = np.array([r["unsupported"] <= supported for r in group])
        errors = {"xerr": [r["z_err"] if math.isfinite(r["z_err"]) else 0.0 for r in group],
                  "yerr": [r[f"{quantity}_err"] if math.isfinite(r[f"{quantity}_err"]) else 0.0
                           for r in group]}
        ax.errorbar(z, y, fmt="none", ecolor=color, elinewidth=0.8, alpha=style["alpha"],
                    **errors)
        label = None if generator in labelled else generator
        labelled.add(generator)
        ax.plot(z[held], y[held], marker, color=color, alpha=style["alpha"], ms=5, ls="none",
                label=label)
        ax.plot(z[~held], y[~held], marker, mec=color, mfc="none", alpha=style["alpha"],
                ms=5, ls="none")
    if reference is not None:
        value, stderr, text = reference
        width = stderr if math.isfinite(stderr) else 0.0
        ax.axhspan(value - width, value + width, color="0.5", alpha=0.25, lw=0)
        ax.axhline(value, color="0.3", lw=0.8, ls="--", label=text)
    ax.plot([], [], "o", mec="k", mfc="none", ls="none",
            label=f"hollow: > {supported:.0%} of grains unsupported")
    ax.set_xlabel("Z (mean contacts per mobile grain, floor counted)")
    ax.set_ylabel(quantity.replace("_", " ") if quantity not in ("alpha", "tau")
                  else {"alpha": "α (linear bridges, MLE n = 2..10)",
                        "tau": "τ (all bridges, MLE n ≥ 7)"}[quantity])
    ax.legend(fontsize=7)
    return ax


def against_z_panels(rows: Sequence[dict], *, reference: tuple[float, float, str] | None = None,
                     supported: float = 0.05):
    """α, τ and the fraction in bridges against Z side by side (:func:`against_z`).

    Parameters
    ----------
    rows : sequence of dict
        As in :func:`against_z`.
    reference : (value, stderr, label), optional
        A value of α to show for the reader, on the α panel.
    supported : float
        As in :func:`against_z`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    figure, axes = plt.subplots(1, 3, figsize=(17, 5.5))
    panels = (("alpha", "α against Z", reference), ("tau", "τ against Z", None),
              ("fraction_in_bridges", "fraction in bridges against Z", None))
    for ax, (quantity, title, shown) in zip(axes, panels, strict=True):
        against_z(rows, quantity=quantity, ax=ax, supported=supported, reference=shown)
        ax.set_title(title)
    figure.tight_layout()
    return figure
