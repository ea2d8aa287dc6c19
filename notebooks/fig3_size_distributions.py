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
# # Figure 3: size distributions of linear bridges (α) and of all bridges (τ)
#
# The paper's Fig. 3: (a) P_lin(n) of the experiments with exponential fits (α), (b) P(n) of
# all bridges with power laws for n ≥ 7 (τ), (c), (d) the same for simulations at
# φ = 0.58, 0.59, 0.60, 0.62. The "experiment" systems here are synthetic scans of shaken
# bead packings like the paper's, each beside its true packing (squares); simulations and
# scans come from `bridges.paper.experiment.systems`, computed once, cached for every notebook.
#
# Readings (algorithms.md §2): lowest-centroid triplets (`rule`); a bridge is linear when its
# backbone of mutual-stabilisation bonds is a simple path; α and τ by `bridges.recipe` (MLE
# over n = 2..10 and n ≥ 7; the paper states no method), error bars by bootstrap over
# configurations (lateral blocks of the scans); the scans' contact threshold is `tol_scan`.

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
print(f"scale {S.name}: simulations of {S.n} grains, {S.runs} runs x {S.configs} "
      f"configurations per phi; scans of {S.beads or 'the paper'} beads at "
      f"{S.voxels_per_diameter or 'the scene'} voxels per diameter; shaking all from scratch "
      f"about {S.expected_minutes():.0f} min on 2 cores")
skipped = experiment.skipped_beads(S, tolerance=tol_scan is None)
for line in skipped.values():
    print(line)
systems = experiment.systems(S, tol=tol, tol_scan=tol_scan, rule=rule)
scan_tols = [s.tol for s in systems if s.experiment]
for s in systems:
    print(f"{s.label:<24} phi {s.phi:.3f}, {len(s.configurations)} configurations, "
          f"{sum(len(stats.column([c], 'size', 'all')) for c in s.configurations)} bridges")

# %% [markdown]
# ## Fits, with bootstrap error bars over configurations
# Beside them, for the simulations, the order the paper blames for τ at 0.62: the mean local
# Steinhardt q6 of the bulk's grains and their fraction of solid-like grains
# (`experiment.order`, `br.shaking.bond_order`), ± standard error over configurations.

# %%
results = {s.key: experiment.size_fits(s, n_boot) for s in systems}
for s in systems:
    print(experiment.size_fits_text(s, results[s.key]))

# %% [markdown]
# ## The figure

# %%
figure = plot.size_distribution_panels(systems, results, tol=tol, scan_tols=scan_tols, rule=rule)
br.save_figure(figure, FIGURES / "fig3_size_distributions.png", dpi=110)
plt.show()

# %% [markdown]
# ## The main alternatives and their effect on α
# One reading changed per column: every bridge in P_lin; least squares on ln P; the
# lowest-separation rule.

# %%
other_rule = "lowest-separation" if rule == "lowest-centroid" else "lowest-centroid"
others = {s.key: s for s in experiment.systems(S, tol=tol, tol_scan=tol_scan, rule=other_rule)}
print(f"{'system':<24} {'α default':>16} {'α all bridges':>16} {'α lsq':>16} "
      f"{'α ' + other_rule:>20}")
for s in systems:
    cells = [results[s.key]["alpha"], *experiment.alpha_variants(s, others[s.key], n_boot)]
    print(f"{s.label:<24} " + " ".join(f"{c.text():>16}" for c in cells))

# %% [markdown]
# ## What hangs on the scans' contact tolerance
# The scans' tolerance comes from a measured rule (fig2, `experiment.contact_tolerance`).
# α and τ of each scan and its truth at that tolerance, a factor of two below and above it,
# and at the simulations' tolerance, which separates the tolerance's effect from imaging's.

# %%
bracketed, chosen = [], {s.key: s.tol for s in systems}
for name in [name for name in experiment.BEADS if name not in experiment.skipped_beads(S)]:
    for key, at, result in experiment.tolerance_bracket(name, S, tol=tol, rule=rule,
                                                        n_boot=n_boot):
        print(f"{key:<36} {result}")
        if at != chosen[key.partition(":tol=")[0]]:  # the chosen tolerance's rows are above
            bracketed += experiment.headline(key, result, "fig3_size_distributions", S.name,
                                             tol=at)

# %%
source = "fig3_size_distributions"
headlines = bracketed + experiment.size_headlines(systems, results, source, S.name)
print(br.paper.results.record(source, headlines))

# %% [markdown]
# ## Were 500 cycles between configurations needed?
# The paper keeps configurations 500 cycles apart "to avoid correlation effects". Integrated
# autocorrelation times measured at the paper's scale (`scripts/decorrelation.py`, note in
# `paper/decorrelation.md`) give what its 100 runs x 2 are worth at 500 and at 50 cycles.

# %%
try:
    rows = br.shaking.read_decorrelation()
    print(br.shaking.decorrelation_table(rows), br.shaking.decorrelation_summary(rows), sep="\n")
except FileNotFoundError as missing:
    print(f"no decorrelation table ({missing.filename}): run python scripts/decorrelation.py")
