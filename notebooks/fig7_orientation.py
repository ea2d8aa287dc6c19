# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Figure 7: orientation Θ of linear bridges, p(Θ|n) and <Θ²>(n) with Eq. 1
#
# The paper's Fig. 7: (a) p(Θ|n) of the experiment with the pooled p(Θ), a peak near 20°
# and Θ decreasing with n; (b) <Θ²> against n with the fit of Eq. 1; (c), (d) the same from
# simulations. Here the "experiment" is the synthetic scan of the monodisperse beads beside
# its true packing; the simulations are the shared ensemble of the scale
# (`bridges.paper.experiment.systems`, cached).
#
# Readings (algorithms.md §3): the main axis is the sum of the upward unit normals of the
# consecutive triangles of base particles along the chain (`axis="chain"`, unit weights); Θ
# its angle to the vertical; the paper's "cumulative" p(Θ) is read as the pdf pooled over n;
# Eq. 1 is fitted against s = n − 1 (links) over n = 2..`n_max`, weighted by the standard
# errors of <Θ²>. The fit can be bimodal in `a` (two minima of nearly equal depth over this
# short range), so `a` is quoted with its bootstrap 68 % interval over configurations, not
# the linearised error. The main alternative, s = n, is fitted beside it.

# %% tags=["parameters"]
scale = "quick"           # "quick" or "paper": the shared systems (bridges.paper.experiment.SCALES)
tol = 1e-3                # contact tolerance of the simulations
tol_scan = None           # contact tolerance of the scans and their truth; None: by the rule
                          # of experiment.contact_tolerance, measured per bead system
rule = "lowest-centroid"  # the paper's triplet rule
n_boot = 200              # bootstrap replicates
sizes = [2, 3, 4, 6]      # the n of p(Θ|n)
n_max = 10                # largest n of the Eq. 1 fit
bins = 18                 # bins of Θ over 0..90°

# %%
import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges import plot, stats
from bridges.fits import eq1
from bridges.paper import experiment
from bridges.paths import FIGURES

S = experiment.scale(scale)
for line in experiment.skipped_beads(S, tolerance=tol_scan is None).values():
    print(line)
systems = experiment.systems(S, tol=tol, tol_scan=tol_scan, rule=rule)
scan_tols = [s.tol for s in systems if s.experiment]
print(f"scale {S.name}; " + "; ".join(f"{s.label}: {len(s.configurations)} configurations"
                                      for s in systems))

# %% [markdown]
# ## The peak of p(Θ), and Eq. 1 with its bootstrap interval

# %%
results, peaks = {}, {}
for s in systems:
    pooled = stats.pooled(s.configurations, "theta", bins=bins, range=(0, np.pi / 2))
    peaks[s.key] = float(np.degrees(pooled.centres[np.argmax(pooled.density)]))
    results[s.key] = {offset: experiment.estimate_fit(
        eq1, s, n_boot, quantity="eq1_a", method=f"Eq. 1 WLS, s = n - {offset}, n = 2..{n_max}",
        n_max=n_max, s_offset=offset) for offset in (1, 0)}
    line = f"{s.label:<24} p(Θ) peaks at {peaks[s.key]:.0f}°"
    for offset, result in results[s.key].items():
        line += f"; s = n - {offset}: a = {result.text()}"
        if result.fit is not None:
            line += (f", σ0 = {result.fit.params['sigma0']:.2f}, "
                     f"σ_eq = {result.fit.params['sigma_eq']:.2f}")
    print(line)

# %% [markdown]
# ## The figure

# %%
figure, axes = plt.subplots(2, 2, figsize=(13, 10), constrained_layout=True)
shown = {True: [s for s in systems if s.key.startswith("experiment.mono")],
         False: [s for s in systems if not s.experiment]}
for row, experimental in enumerate((True, False)):
    if not shown[experimental]:  # every scan left out
        axes[row, 0].set_title("(a) p(Θ|n): no scan")
        continue
    first = shown[experimental][0] if experimental else shown[experimental][-1]
    present = np.unique(stats.column(first.configurations, "size"))
    conditional = stats.conditional(first.configurations, "theta",
                                    sizes=[n for n in sizes if n in present], bins=bins,
                                    range=(0, np.pi / 2))
    pooled = stats.pooled(first.configurations, "theta", bins=bins, range=(0, np.pi / 2))
    plot.conditional(conditional, name=r"\Theta", ax=axes[row, 0], pooled=pooled, angle=True)
    axes[row, 0].set_title(f"({'ac'[row]}) p(Θ|n) and pooled p(Θ), {first.label}")
    for s in shown[experimental]:
        result = results[s.key][1]
        plot.theta2(stats.mean_square(s.configurations, "theta"), result.fit, ax=axes[row, 1],
                    label=s.label, color=s.colour, marker=s.marker, error=result.interval)
    axes[row, 1].set_title(f"({'bd'[row]}) <Θ²>(n) with Eq. 1 (s = n − 1)")
    for ax in axes[row]:
        plot.describe(ax, tol=scan_tols if experimental else tol, rule=rule,
                      configurations=sum(len(s.configurations) for s in shown[experimental]),
                      where="lower right")
br.save_figure(figure, FIGURES / "fig7_orientation.png", dpi=110)
plt.show()

# %%
headlines = []
for s in systems:
    headlines += experiment.headline(s, results[s.key][1], "fig7_orientation", S.name)
    headlines.append(br.paper.results.Headline(s.key, "theta_peak_degrees", peaks[s.key],
                                         float("nan"), f"mode of pooled p(Θ), {bins} bins",
                                         "fig7_orientation", S.name))
print(br.paper.results.record("fig7_orientation", headlines))
