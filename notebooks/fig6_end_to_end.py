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
# # Figure 6: end-to-end length of linear bridges, R_n ~ (n − 1)^ν
#
# The paper's Fig. 6: ln R_n against ln(n − 1) for linear bridges, (a) experiment with
# ν = 0.61 ± 0.02, (b) simulations at every φ with ν = 0.60 ± 0.01. Here (a) shows the
# synthetic scans of both bead systems beside their true packings and (b) the shared
# simulated ensemble of the scale (`bridges.experiment.systems`, cached).
#
# Readings (algorithms.md §3): R_n is the rms distance between the two end members (the
# degree-1 nodes of the backbone) of linear bridges of size n, unwrapped across the periodic
# box; the abscissa is the number of links n − 1; ν is the slope of an **unweighted** least
# squares line in log-log (the paper's plot), over every size seen at least twice. The error
# bar is a bootstrap over configurations. The main alternatives: weights from the
# counting errors of R_n, which let the dimers (R_2 is the contact distance, nearly without
# spread) pin the line, and the fit without the dimers; their effect is tabulated below.

# %% tags=["parameters"]
scale = "quick"           # "quick" or "paper": the shared systems (bridges.experiment.SCALES)
tol = 1e-3                # contact tolerance of the simulations
tol_scan = 0.02           # contact tolerance of the scans and their true packings
rule = "lowest-centroid"  # the paper's triplet rule
n_boot = 200              # bootstrap replicates

# %%
import matplotlib.pyplot as plt

import bridges as br
from bridges import experiment, plot, stats
from bridges.fits import nu
from bridges.paths import FIGURES

S = experiment.scale(scale)
systems = experiment.systems(S, tol=tol, tol_scan=tol_scan, rule=rule)
print(f"scale {S.name}; " + "; ".join(f"{s.label}: {len(s.configurations)} configurations"
                                      for s in systems))

# %% [markdown]
# ## ν, and the effect of the alternative fits

# %%
variants = {"unweighted": {}, "weighted": {"weighting": "counting"},
            "without n = 2": {"n_min": 3}}
results = {s.key: {name: experiment.bootstrapped(nu, s, n_boot, **kwargs)
                   for name, kwargs in variants.items()} for s in systems}
print(f"{'system':<24}" + "".join(f"{'ν ' + name:>22}" for name in variants))
for s in systems:
    # a failed fit says why below the table
    cells = ["no fit" if isinstance(r, str) else f"{r.estimate.value:.3f} ± {r.stderr:.3f}"
             for r in results[s.key].values()]
    print(f"{s.label:<24}" + "".join(f"{c:>22}" for c in cells))
for s in systems:
    for name, r in results[s.key].items():
        if isinstance(r, str):
            print(f"{s.label}, ν {name}: {r}")

# %% [markdown]
# ## The figure

# %%
figure, axes = plt.subplots(1, 2, figsize=(13, 5.5), constrained_layout=True)
for s in systems:
    ax = axes[0 if s.experiment else 1]
    result = results[s.key]["unweighted"]
    fit = None if isinstance(result, str) else result.estimate
    try:
        moments = stats.mean_square(s.configurations, "end_to_end")
    except ValueError as error:  # too few linear bridges for a point
        print(f"{s.label}: {error}")
        continue
    plot.end_to_end(moments, fit, ax=ax, label=s.label, color=s.colour, marker=s.marker,
                    error=None if fit is None else result.stderr)
for ax, title, experimental in ((axes[0], "(a) scans and true packings", True),
                                (axes[1], "(b) simulations", False)):
    ax.set_title(title)
    plot.describe(ax, tol=tol_scan if experimental else tol, rule=rule,
                  configurations=sum(len(s.configurations) for s in systems
                                     if s.experiment == experimental), where="lower right")
br.save_figure(figure, FIGURES / "fig6_end_to_end.png", dpi=110)
plt.show()

# %%
headlines = []
for s in systems:
    headlines += experiment.headline(s, "nu", results[s.key]["unweighted"],
                                     "unweighted LSQ of ln R_n on ln(n-1), linear bridges",
                                     "fig6_end_to_end", S.name)
    headlines += experiment.headline(s, "nu_without_dimers", results[s.key]["without n = 2"],
                                     "unweighted LSQ, n >= 3", "fig6_end_to_end", S.name)
print(br.results.record("fig6_end_to_end", headlines))
