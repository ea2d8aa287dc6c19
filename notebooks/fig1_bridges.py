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
# # Figure 1: a typical linear and a typical complex bridge, and their backbones
#
# The paper's Fig. 1 shows (a) a typical linear bridge, (b) its backbone, (c) a typical
# complex bridge, (d) its backbone. Here both come from one shaken packing (hybrid MC
# shaking, collective settling, at the amplitude the calibration table gives for `phi`): at
# the paper scale a configuration of the committed ensemble (`paper/data/simulations`, run
# `seed`), read rather than shaken (`bridges.paper.experiment.shaken_packing`).
# "Typical" is a fixed rule, `bridges.views.typical_bridge`: among the bridges of that kind
# with at least `min_size` members, one of median size (the first such in the set).
#
# Readings of the paper used here (algorithms.md §2): the stabilising triplet of each grain
# is chosen by the lowest centroid (`rule`), and the backbone is the graph of
# mutual-stabilisation bonds among the members (not every contact among them); a bridge is
# linear when its backbone is a simple path. The effect of the other triplet rule on the
# counts is printed below.

# %% tags=["parameters"]
phi = 0.59                # target bulk packing fraction (sets the shaking amplitude)
n_grains = 400            # mobile grains
box = 6.0                 # lateral periodic box, diameters
cycles = 40               # shaking cycles after the first deposit
seed = 1
tol = 1e-3                # relative contact gap tolerance
rule = "lowest-centroid"  # the paper's triplet rule
min_size = 4              # smallest bridge considered "typical"
scale = "quick"           # the parameter set this run is of, recorded with its numbers

# %%
import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges import interactive, plot, views
from bridges.paper import experiment, results
from bridges.paths import FIGURES

packing, source = experiment.shaken_packing(phi, n=n_grains, box=box, cycles=cycles, seed=seed)
print(f"{len(packing)} grains ({int(packing.fixed.sum())} fixed base), {source}, bulk phi "
      f"{packing.packing_fraction(margin=2.0):.3f} (target {phi}; reached only in the "
      f"steady state, i.e. at paper scale)")

# %% [markdown]
# ## Bridges, and the effect of the triplet rule

# %%
found = {}
for name in ("lowest-centroid", "lowest-separation"):
    found[name] = br.find_bridges(packing, tol=tol, rule=name)
    bs = found[name]
    big = bs.sizes >= min_size
    print(f"{name:<18} {bs}; of size >= {min_size}: {int(np.sum(big & bs.linear))} linear, "
          f"{int(np.sum(big & ~bs.linear))} complex")
bridges_found = found[rule]

# %%
typical = {kind: views.typical_bridge(bridges_found, kind, min_size)
           for kind in ("linear", "complex")}
for kind, bridge in typical.items():
    print(f"typical {kind} bridge: n = {bridge.size}, {bridge.n_base} base particles, "
          f"{len(bridge.backbone)} backbone bonds, Θ = {np.degrees(bridge.theta):.1f}°, "
          f"b = {bridge.base_extension:.2f} d")

# %% [markdown]
# ## The figure
# Members are red spheres, base particles transparent blue spheres; in the backbone views
# the thick black lines are the mutual-stabilisation bonds and the dashed grey lines the
# members' links to their base supports. Coordinates are unwrapped across the periodic box.

# %%
figure = plt.figure(figsize=(11, 10.5), constrained_layout=True)
panels = [("(a) a typical linear bridge", "linear", True),
          ("(b) the backbone of (a)", "linear", False),
          ("(c) a typical complex bridge", "complex", True),
          ("(d) the backbone of (c)", "complex", False)]
for position, (title, kind, spheres) in enumerate(panels, start=1):
    ax = figure.add_subplot(2, 2, position, projection="3d")
    plot.bridge_3d(packing, typical[kind], ax=ax, spheres=spheres,
                   triplets=None if spheres else bridges_found.supports.triplets)
    ax.set_title(f"{title}, n = {typical[kind].size}")
    plot.describe(ax, tol=tol, rule=rule, configurations=1, where="upper right")
br.save_figure(figure, FIGURES / "fig1_bridges.png", dpi=130)
plt.show()

# %% [markdown]
# ## In 3D, interactively
# Drag to rotate, scroll to zoom, choose a bridge in the list (or step with the arrows),
# click a grain to identify it; "backbone" shrinks the grains so that the
# mutual-stabilisation bonds show. The view opens on the typical complex bridge; the
# typical linear one is next, then the largest. It is drawn by a short script inside this
# file (`bridges.interactive.bridge_viewer`), so it works offline.

# %%
others = [b for b in bridges_found if b is not typical["complex"] and b is not typical["linear"]]
interactive.bridge_viewer(packing, [typical["complex"], typical["linear"], *others])

# %% [markdown]
# ## Headline numbers
# Of one packing of `n_grains` grains after `cycles` cycles (at quick scale not yet in the
# steady state; at paper scale one configuration of the ensemble), so they are recorded as a
# variant
# (`simulation.<phi>:fig1-one-packing`) with no paper value beside them. α is the recipe's
# (`bridges.recipe`: maximum likelihood over n = 2..10 of the linear bridges, as fig3) with
# its analytic error (one configuration: no bootstrap).

# %%
alpha = br.recipe.estimate("alpha", bridges_found.table())
system = f"simulation.{phi:.2f}:fig1-one-packing"
bulk = br.recipe.bulk_packing_fraction(packing)
results.record("fig1_bridges", [
    results.Headline(system, "alpha", alpha.value, alpha.stderr,
                     f"{alpha.method}, {alpha.error}, {alpha.fit.n_used} linear bridges of "
                     f"one packing, tol {tol:g}, {rule}", "fig1_bridges", scale),
    results.Headline(system, "phi", bulk, float("nan"),
                     f"bulk packing fraction (margin {br.recipe.PHI_MARGIN:g} d) of the one "
                     f"packing", "fig1_bridges", scale)])
print(alpha)
