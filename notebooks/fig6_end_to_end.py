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
# simulated ensemble of the scale (`bridges.paper.experiment.systems`, cached).
#
# Readings (algorithms.md §3): R_n is the rms distance between the two end members (the
# degree-1 nodes of the backbone) of linear bridges of size n, unwrapped across the periodic
# box; the abscissa is the number of links n − 1; ν is the slope of an **unweighted** least
# squares line in log-log (the paper's plot), over every size seen at least twice. The error
# bar is a bootstrap over configurations. The main alternatives: weights from the
# counting errors of R_n, which let the dimers (R_2 is the contact distance, nearly without
# spread) pin the line, and the fit without the dimers; their effect is tabulated below.

# %% tags=["parameters"]
scale = "quick"           # "quick" or "paper": the shared systems (bridges.paper.experiment.SCALES)
tol = 1e-3                # contact tolerance of the simulations
tol_scan = None           # contact tolerance of the scans and their truth; None: by the rule
                          # of experiment.contact_tolerance, measured per bead system
rule = "lowest-centroid"  # the paper's triplet rule
n_boot = 200              # bootstrap replicates

# %%
import matplotlib.pyplot as plt

import bridges as br
from bridges import plot, stats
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
# ## ν, and the effect of the alternative fits

# %%
variants = {"weighted": ("nu", "counting-weighted LSQ", {"weighting": "counting"}),
            "without n = 2": ("nu_without_dimers", "unweighted LSQ, n >= 3", {"n_min": 3})}
results = {s.key: {"unweighted": experiment.estimate("nu", s, n_boot),
                   **{name: experiment.estimate_fit(br.fits.nu, s, n_boot, quantity=quantity,
                                                    method=method, **kwargs)
                      for name, (quantity, method, kwargs) in variants.items()}}
           for s in systems}
print(f"{'system':<24}" + "".join(f"{'ν ' + name:>22}" for name in results[systems[0].key]))
for s in systems:
    # a failed fit says why below the table
    cells = ["no fit" if r.note and r.value != r.value else r.text()
             for r in results[s.key].values()]
    print(f"{s.label:<24}" + "".join(f"{c:>22}" for c in cells))
for s in systems:
    for name, r in results[s.key].items():
        if r.note:
            print(f"{s.label}, ν {name}: {r.note}")

# %% [markdown]
# ## The figure

# %%
figure, axes = plt.subplots(1, 2, figsize=(13, 5.5), constrained_layout=True)
for s in systems:
    ax = axes[0 if s.experiment else 1]
    result = results[s.key]["unweighted"]
    try:
        moments = stats.mean_square(s.configurations, "end_to_end")
    except ValueError as error:  # too few linear bridges for a point
        print(f"{s.label}: {error}")
        continue
    plot.end_to_end(moments, result.fit, ax=ax, label=s.label, color=s.colour,
                    marker=s.marker, error=result.stderr)
for ax, title, experimental in ((axes[0], "(a) scans and true packings", True),
                                (axes[1], "(b) simulations", False)):
    ax.set_title(title)
    plot.describe(ax, tol=scan_tols if experimental else tol, rule=rule,
                  configurations=sum(len(s.configurations) for s in systems
                                     if s.experiment == experimental), where="lower right")
br.save_figure(figure, FIGURES / "fig6_end_to_end.png", dpi=110)
plt.show()

# %%
headlines = []
for s in systems:
    for name in ("unweighted", "without n = 2"):
        headlines += experiment.headline(s, results[s.key][name], "fig6_end_to_end", S.name)
print(br.paper.results.record("fig6_end_to_end", headlines))
