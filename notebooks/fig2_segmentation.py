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
# # Figure 2: from the raw tomogram to the segmented grains
#
# The paper's Fig. 2 shows the image-processing steps of its marker-based watershed: noise
# removal (erosion, dilation, reconstruction), binarisation, the distance transform
# (`bwdist`), and the watershed with its ridge lines. No scan of the paper is public, so the
# scan here is synthetic: a shaken monodisperse packing rendered with the "experiment" scene
# of `params/scenes/experiment_mono.toml` (blur, cupping, drift, noise), then segmented with
# `br.segment_grains`. The images of each step come from
# `bridges.imaging.segmentation_stages`, which runs the same steps with the same
# defaults; the last panel sets the recovered centres on the true ones.
#
# Readings (the paper names the steps, not their parameters): noise removal by opening and
# closing by reconstruction with a unit ball (`denoise="reconstruction"`); markers are the
# h-maxima of the distance map deeper than 0.2 radius. The paper finds "contacting
# neighbours" from the watershed; here contacts come from the sub-voxel spheres fitted to
# each label (gap below `tol`), and the main alternative, contact wherever two labels touch
# across a ridge line, is scored beside it.

# %% tags=["parameters"]
phi = 0.62                # target bulk packing fraction of the shaken packing
n_grains = 250            # mobile grains
box = 5.0                 # lateral periodic box, diameters
cycles = 20               # shaking cycles after the first deposit
seed = 2
scene_file = "params/scenes/experiment_mono.toml"
voxels_per_diameter = 11.0  # quick scale: coarser than the scene's ~29; None: the scene's
slice_height = 3.0        # height of the slice shown, diameters above the floor
tol = 0.02                # contact tolerance of the contact scores
scale = "quick"           # the scans' tolerance rule at this scale (bridges.paper.experiment)
tol_simulations = 1e-3    # the simulations' tolerance, whose true contacts the rule aims at

# %%
import dataclasses

import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges import plot
from bridges.imaging import Scene, compare, segmentation_stages
from bridges.paper import experiment
from bridges.paths import FIGURES, ROOT

truth, source = experiment.shaken_packing(phi, n=n_grains, box=box, cycles=cycles, seed=seed)
scene = Scene.from_toml(ROOT / scene_file)
if voxels_per_diameter is not None:
    scene = dataclasses.replace(scene, voxel_size=1.0 / voxels_per_diameter)
volume = br.render(truth, scene)
origin, shape = scene.grid(truth.centres, truth.radii)
print(f"{len(truth)} grains ({source}), scan {shape} voxels (z, y, x), "
      f"{1 / scene.voxel_size:.1f} voxels per diameter; effects: "
      f"{', '.join(effect.kind for effect in scene.effects)}")

# %% [markdown]
# ## Segmentation, scored against the true packing

# %%
stages = segmentation_stages(volume, scene.voxel_size, origin=origin)
segmented = br.segment_grains(volume, scene.voxel_size, origin=origin)
print(f"{int(stages.markers.max())} markers, {int(stages.labels.max())} watershed labels, "
      f"{len(segmented)} grains after refinement; estimated radius "
      f"{stages.radius_estimate:.2f} voxels (true {0.5 / scene.voxel_size:.2f})")
score = compare(truth, segmented, tol=tol)
print(f"recovered {score.recovered}/{score.n_true} grains, {score.extra} spurious; centre "
      f"error rms {score.centre_rms:.3f} voxels, radius bias {score.radius_bias:+.3f} voxels")
for name, (precision, recall, _) in (("fitted spheres, gap < tol", score.contacts),
                                     ("watershed label adjacency", score.adjacency)):
    print(f"contacts from {name:<26} precision {precision:.3f}, recall {recall:.3f} "
          f"(true contacts at tol {tol}: {score.n_true_contacts})")

# %% [markdown]
# ## The figure
# One horizontal slice through the bulk. In (e) each watershed label has its own colour and
# the ridge lines between touching grains are white; in (f) the true grains' cross-sections
# are white with `+` at the centres near the slice, the recovered ones red dashed with `x`.

# %%
k = int(np.clip(round((slice_height - origin[2]) / scene.voxel_size), 0, shape[0] - 1))
figure = plot.segmentation_steps(stages, k, truth=truth, found=segmented.packing)
figure.suptitle(f"slice z = {origin[2] + k * scene.voxel_size:.2f} d of a synthetic scan "
                f"({1 / scene.voxel_size:.0f} voxels per diameter)")
br.save_figure(figure, FIGURES / "fig2_segmentation.png", dpi=130)
plt.show()

# %% [markdown]
# ## The scans' contact tolerance, measured
# The paper gives no contact tolerance for its scans. The figures' rule
# (`experiment.contact_tolerance`): on an independent scan of each bead system, at the
# analysed scans' resolution and noise, the tolerance at which the contacts of the segmented
# spheres best match the true contacts at the simulations' tolerance (highest F1, the dot).
# The analysed scans never choose their own tolerance; fig3 shows α and τ a factor of two
# either side of it. A build from the archive as it stands leaves out the bead systems whose
# scans are not archived yet (`experiment.skipped_beads`).

# %%
skipped = experiment.skipped_beads(scale)
for line in skipped.values():
    print(line)
figure, ax = plt.subplots(figsize=(6.5, 4), constrained_layout=True)
for name in [name for name in experiment.BEADS if name not in skipped]:
    rule = experiment.contact_tolerance(name, scale, tol=tol_simulations)
    print(rule.describe())
    plot.tolerance_scores(rule.tols, rule.precision, rule.recall, rule.f1, ax=ax,
                          label=f"{name}: {rule.voxels_per_diameter:.3g} voxels per diameter",
                          color=plot.colour(system=name))
ax.set_title(f"segmented contacts against the true ones at tol {tol_simulations:g}")
br.save_figure(figure, FIGURES / "fig2_contact_tolerance.png", dpi=110)
plt.show()
