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
# # Figure 5: base extensions b of linear bridges
#
# The paper's Fig. 5: (a) p(b|n) of the experiment for several n, sharply peaked and
# flattening as n grows; (b) log p(b) against b/<b> pooled over n, with an exponential tail;
# (c), (d) the same from simulations, the tail independent of φ. The "experiment" here is
# the synthetic scan of the monodisperse beads beside its true packing; the simulations are
# the shared ensemble of the scale (`bridges.paper.experiment.systems`, cached).
#
# Readings (algorithms.md §3): b is the radius of gyration of the base particles about the
# **vertical axis through their centroid** (the paper's "about the z-axis"); the paper's
# "cumulative" p(b) is read as the pdf pooled over n (the complementary CDF is drawn beside
# it); linear bridges only. The headline is the decay rate of the pooled tail,
# ln p(b) ≈ c − k b/<b> for b/<b> ≥ 1 (least squares on the non-empty bins, bootstrap over
# configurations); the effect of the main alternative reading of b (about the bridge's main
# axis, `extension_axis="main-axis"`) is shown on one configuration set below.

# %% tags=["parameters"]
scale = "quick"           # "quick" or "paper": the shared systems (bridges.paper.experiment.SCALES)
tol = 1e-3                # contact tolerance of the simulations
tol_scan = None           # contact tolerance of the scans and their truth; None: by the rule
                          # of experiment.contact_tolerance, measured per bead system
rule = "lowest-centroid"  # the paper's triplet rule
n_boot = 200              # bootstrap replicates
sizes = [2, 3, 4, 6]      # the n of p(b|n)
bins = 20                 # bins of b and of b/<b>

# %%
import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges import plot, stats
from bridges.fits import exponential_tail
from bridges.paper import experiment
from bridges.paths import FIGURES

S = experiment.scale(scale)
for line in experiment.skipped_beads(S, tolerance=tol_scan is None).values():
    print(line)
systems = experiment.systems(S, tol=tol, tol_scan=tol_scan, rule=rule)
scan_tols = [s.tol for s in systems if s.experiment]
shown = [s for s in systems if s.key in ("experiment.mono", "experiment.mono:truth")
         or not s.experiment]
print(f"scale {S.name}; " + "; ".join(f"{s.label}: {len(s.configurations)} configurations"
                                      for s in shown))

# %% [markdown]
# ## The tail of the pooled p(b), with bootstrap error bars

# %%
TAIL = "LSQ of ln p(b/<b>) for b/<b> >= 1"
tails = {s.key: experiment.estimate_fit(exponential_tail, s, n_boot, quantity="b_tail_decay",
                                        method=TAIL, name="base_extension", bins=bins)
         for s in systems}
for s in systems:
    print(f"{s.label:<24} <b> = {stats.column(s.configurations, 'base_extension').mean():.3f} d, "
          f"tail decay k = {tails[s.key].text()}")

# %% [markdown]
# ## The figure

# %%
figure, axes = plt.subplots(2, 3, figsize=(16, 9), constrained_layout=True)
scan = next((s for s in shown if s.key == "experiment.mono"), None)  # None: left out
simulation = next(s for s in shown if s.key == f"simulation.{S.phis[-1]:.2f}")
for ax, s, letter in ((axes[0, 0], scan, "a"), (axes[1, 0], simulation, "c")):
    if s is None:
        ax.set_title(f"({letter}) p(b|n): no scan")
        continue
    present = np.unique(stats.column(s.configurations, "size"))
    conditional = stats.conditional(s.configurations, "base_extension",
                                    sizes=[n for n in sizes if n in present], bins=bins)
    plot.conditional(conditional, name="b", unit="d", ax=ax)
    ax.set_title(f"({letter}) p(b|n), {s.label}")
for s in shown:
    row = 0 if s.experiment else 1
    pooled = stats.pooled(s.configurations, "base_extension", bins=bins, scale_by_mean=True)
    plot.log_pdf(pooled, ax=axes[row, 1], label=s.label, color=s.colour, marker=s.marker,
                 fit=tails[s.key].fit)
    values = stats.column(s.configurations, "base_extension")
    plot.ccdf(stats.ccdf(values), ax=axes[row, 2], scale=values.mean(), label=s.label,
              color=s.colour)
for row, name in ((0, "scan and true packing"), (1, "simulations")):
    axes[row, 1].set_title(f"({'bd'[row]}) pooled log p(b) against b/<b>, {name}")
    axes[row, 2].set_title(f"complementary CDF of b/<b>, {name}")
    for ax in axes[row]:
        n_conf = sum(len(s.configurations) for s in shown if s.experiment == (row == 0))
        plot.describe(ax, tol=scan_tols if row == 0 else tol, rule=rule,
                      configurations=n_conf, where="lower left")
br.save_figure(figure, FIGURES / "fig5_base_extension.png", dpi=110)
plt.show()

# %% [markdown]
# ## The alternative reading of b: about the main axis
# The ensemble is analysed once more with `extension_axis="main-axis"` on the bridges of the
# simulation at the highest φ.

# %%
configurations = [c.configuration.packing() for c in simulation.configurations]
alternative = [br.find_bridges(p, tol=tol, rule=rule, extension_axis="main-axis").table()
               for p in configurations]
for name, tables in (("vertical axis (default)", simulation.configurations),
                     ("main axis", alternative)):
    values = stats.column(tables, "base_extension")
    result = experiment.estimate_fit(exponential_tail, tables, n_boot, quantity="b_tail_decay",
                                     method=TAIL, name="base_extension", bins=bins)
    print(f"b about the {name:<24} <b> = {values.mean():.3f} d, tail decay k = "
          f"{result.text()}")

# %%
headlines = []
for s in systems:
    headlines += experiment.headline(s, tails[s.key], "fig5_base_extension", S.name)
    headlines.append(br.paper.results.Headline(
        s.key, "b_mean", float(stats.column(s.configurations, "base_extension").mean()),
        float("nan"), f"mean b of linear bridges, d; tol {s.tol:g}", "fig5_base_extension",
        S.name))
print(br.paper.results.record("fig5_base_extension", headlines))
