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
# # Bridge identification: how much the reconstructed choices move the results
#
# The paper states the pipeline (contacts, a unique stabilising triplet per grain chosen by
# the lowest centroid, mutual stabilisation, clusters) but not its contact threshold, and
# the main axis of a bridge is described only in words. `bridges` takes the readings of
# `algorithms.md` as defaults and exposes the others. This report runs them side by side on
# shaken packings (collective settling; at the paper scale the committed ensemble at
# `phi`, read by `experiment.ensemble_at`, not shaken) and on the sequential-deposition
# control:
#
# - the contact tolerance `tol` (relative gap), which sets the coordination number Z;
# - the triplet rule: lowest centroid (LCOM, the paper's) or lowest mean squared separation
#   (LSQS);
# - the main-axis construction for Θ: the chain of base triangles (default), the member
#   triangles, or the principal axis of the base.

# %% tags=["parameters"]
n_grains = 400            # mobile grains per configuration
box = 6.0                 # lateral periodic box, diameters
phi = None                # target φ of the shaken packings; None: at `amplitude`
amplitude = 0.03
runs = 3                  # independent runs (seeds) of the collective packings
configs = 1               # configurations per run, `every` cycles apart
every = 30                # shaking cycles after the first deposit, then between configurations
equilibrate = None        # cycles before the first configuration (None: `every`)
control_runs = 3          # runs of the sequential control, one configuration each
control_cycles = 30       # after `control_cycles` cycles
tolerances = [1e-4, 1e-3, 3e-3, 1e-2, 2e-2]
reference_tol = 1e-3      # tolerance of the rule and axis comparisons
n_boot = 200              # bootstrap replicates of α over the configurations

# %%
import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges import plot
from bridges.paper import identification
from bridges.paths import FIGURES

shaking = {"phi": phi, "amplitude": amplitude, "n": n_grains, "box": box}
collective, summary = identification.shaken("collective", runs=runs, configs=configs,
                                            every=every, equilibrate=equilibrate, **shaking)
print(summary)
sequential, summary = identification.shaken("sequential", runs=control_runs, configs=1,
                                            every=control_cycles, **shaking)
print(summary)

# %% [markdown]
# ## Contact tolerance and triplet rule
# For each tolerance and rule: mean coordination of the mobile grains, the fraction of
# mobile grains in bridges, unsupported grains, and α of the linear bridges (maximum
# likelihood over all configurations pooled). The simulation settles grains into contact at
# a gap below `ShakeSettings.contact_eps` (1e-3 by default), so a tolerance below that misses
# real contacts and leaves grains unsupported.

# %%
rows = identification.tolerance_rule_sweep(collective, tolerances, n_boot=n_boot)
print(identification.sweep_table(rows))

# %%
control = [br.find_bridges(p, tol=reference_tol) for p in sequential]
control_fraction = np.mean([bs.fraction_in_bridges for bs in control])
print(f"sequential deposition control at tol {reference_tol}: fraction of mobile grains in "
      f"bridges {control_fraction:.4f}, "
      f"{sum(len(bs) for bs in control)} bridges in {len(control)} configurations")

# %%
figure = plot.tolerance_sweep(rows, control=control_fraction, control_tol=reference_tol)
br.save_figure(figure, FIGURES / "bridge_identification_tol.png", dpi=150)
plt.show()

# %% [markdown]
# ## Main axis and orientation Θ
# Θ of the linear bridges at the reference tolerance, for the three main-axis
# constructions (all pooled over configurations).

# %%
figure, axis = plt.subplots(figsize=(6, 4), constrained_layout=True)
for name, theta in identification.theta_by_axis(collective, tol=reference_tol).items():
    print(f"{name:<17} {len(theta)} linear bridges, mean theta {theta.mean():.1f} deg, "
          f"median {np.median(theta):.1f} deg")
    axis.hist(theta, bins=18, range=(0, 90), histtype="step", density=True, label=name)
axis.set_xlabel(r"$\Theta$ (degrees)")
axis.set_ylabel(r"$p(\Theta)$")
axis.legend(title="main axis")
br.save_figure(figure, FIGURES / "bridge_identification_theta.png", dpi=150)
plt.show()

# %% [markdown]
# The tables above are the evidence for choosing the defaults and the size of the effect of
# each choice: every figure of the paper's reproduction states its tolerance, rule and axis.
