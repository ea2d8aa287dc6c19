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
# # Figure 4: the base extension of a bridge
#
# The paper defines the base extension b as "the radius of gyration of the base particles
# about the z-axis". An axis through the box origin would make b depend on where the bridge
# sits, so `bridges` reads it as the vertical axis through the centroid of the base
# (algorithms.md §3, a reconstruction):
# b² = (1/N_B) Σ_k [(x_k − X̄)² + (y_k − Ȳ)²] over the N_B base particles. The sketch draws
# one typical linear bridge of a shaken packing (`bridges.views.typical_bridge`), its base,
# the base centres dropped onto a horizontal plane, and b as the radius of the circle about
# the axis (at the paper scale the packing is a configuration of the committed ensemble,
# `bridges.paper.experiment.shaken_packing`, as in fig1). The alternative reading, the same
# radius of gyration about the bridge's main axis (`extension_axis="main-axis"`), is printed
# beside it.

# %% tags=["parameters"]
phi = 0.59                # target bulk packing fraction (sets the shaking amplitude)
n_grains = 400            # mobile grains
box = 6.0                 # lateral periodic box, diameters
cycles = 40               # shaking cycles after the first deposit
seed = 1
tol = 1e-3                # relative contact gap tolerance
rule = "lowest-centroid"
min_size = 5              # the bridge drawn: median size among linear bridges this big

# %%
import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges import plot, views
from bridges.paper import experiment
from bridges.paths import FIGURES

packing, source = experiment.shaken_packing(phi, n=n_grains, box=box, cycles=cycles, seed=seed)
bridges_found = br.find_bridges(packing, tol=tol, rule=rule)
bridge = views.typical_bridge(bridges_found, "linear", min_size)
print(f"{source}: {bridges_found}\nthe bridge drawn: n = {bridge.size}, {bridge.n_base} base "
      f"particles")

# %% [markdown]
# ## b under the two readings
# The bridge sets differ only in their descriptors, so the same index is the same bridge.

# %%
index = next(k for k, other in enumerate(bridges_found)
             if np.array_equal(other.members, bridge.members))
main_axis = br.find_bridges(packing, tol=tol, rule=rule, extension_axis="main-axis")
print(f"b about the vertical axis through the base centroid: {bridge.base_extension:.3f} d")
print(f"b about the main axis (Θ = {np.degrees(bridge.theta):.1f}°) through the centroid: "
      f"{main_axis[index].base_extension:.3f} d")
b_all = bridges_found.table()["base_extension"][bridges_found.linear]
b_main = main_axis.table()["base_extension"][main_axis.linear]
print(f"mean over the {len(b_all)} linear bridges: <b> = {np.nanmean(b_all):.3f} d "
      f"(vertical), {np.nanmean(b_main):.3f} d (main axis)")

# %% [markdown]
# ## The sketch
# (a) the bridge in 3D: members red, base particles transparent blue, backbone black; the
# dotted vertical line is the axis through the base centroid, the dotted drops bring the
# base centres onto the plane below, where the dashed circle has radius b. (b) the same seen
# from above: the lines from the centroid (+) to the base centres are those whose root mean
# square length is b.

# %%
figure = plt.figure(figsize=(12, 5.6), constrained_layout=True)
ax = figure.add_subplot(1, 2, 1, projection="3d")
plot.bridge_3d(packing, bridge, ax=ax, vertical_axis=True)
ax.set_title(f"(a) a linear bridge, n = {bridge.size}, and its base extension")
plot.describe(ax, tol=tol, rule=rule, configurations=1, where="upper right")
ax = figure.add_subplot(1, 2, 2)
plot.base_extension_top(packing, bridge, ax=ax)
ax.set_title("(b) seen from above: b about the vertical axis")
br.save_figure(figure, FIGURES / "fig4_base_extension_sketch.png", dpi=130)
plt.show()
