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
# # What accuracy costs in time
#
# Measured curves of error against CPU seconds (`time.process_time`) for the knobs a user
# turns, each with the package's default marked (★). The measuring code is
# `bridges.paper.accuracy`; each curve's rows are written beside the figure as
# `figures/accuracy_cost_<knob>.csv`. Errors are against a known truth where there is one
# (Finney's measured packing for segmentation, sampled laws for the fits, the exact
# partial volume) and otherwise against the costliest setting of the sweep.

# %% tags=["parameters"]
phi = 0.59
n_grains = 300            # tiny systems at quick scale
box = 5.0
every = 20
equilibrate = 40
runs = 6
configs = 2
counts = [2, 4, 8, 12]    # configurations per φ (those above the ensemble's are left out)
timed_cycles = None       # cycles of the run timed here (the rest scaled); None: all of them
n_boot = 200
tol = 1e-3                # the figures' tolerance (the library has no default)
tolerances = [3e-4, 1e-3, 3e-3, 1e-2, 2e-2]
segmentation_cases = [[6, 0.08], [8, 0.08], [10, 0.08], [8, 0.0], [8, 0.16]]
extent = 5.6              # scan edge, diameters
shaking_cycles = 8
mc_sweeps = [0, 5, 20, 60]
contact_eps = [3e-4, 1e-3, 3e-3]
burn_in = [5, 10, 20, 40]
fit_bridges = 500
fit_repeats = 40
boot_sizes = [50, 200, 1000]

# %%
import time

import bridges as br
from bridges import plot
from bridges.paper import accuracy, experiment
from bridges.paths import FIGURES

FIGURES.mkdir(parents=True, exist_ok=True)
settings = br.ShakeSettings(box=(box, box))
curves = {}

# %% [markdown]
# ## Configurations per φ
# Bootstrap (over configurations) standard errors of α, τ and ν from the ensemble (at the
# paper scale the committed archive's runs, `experiment.ensemble_at`); the CPU time of `k`
# configurations is `k / configs` times that of one run and its analysis, measured here in
# this process: the deposit and `timed_cycles` cycles are timed, the run's other cycles
# scaled from them. The paper's ≈ 200 configurations per φ are extrapolated as k^-1/2 (★).

# %%
ensemble = experiment.ensemble_at(phi, runs=runs, configs=configs, every=every,
                                  equilibrate=equilibrate, n=n_grains, settings=settings)
tables = br.ensemble.analyse(ensemble, tol=tol)
counts = [k for k in counts if k <= len(tables[phi])]
print(f"{len(tables[phi])} configurations of {ensemble.runs} runs at phi {phi}; "
      f"configurations per point: {counts}")
amplitude, chosen = br.settings_for_phi(phi, settings=settings)
cycles = equilibrate + (configs - 1) * every  # a run's: its first configuration at equilibrate
timed = cycles if timed_cycles is None else min(timed_cycles, cycles)
start = time.process_time()
one = br.simulate(n=n_grains, amplitude=amplitude, cycles=0, seed=1, settings=chosen)
deposit = time.process_time() - start
one = br.shake(one, amplitude, cycles=timed, seed=1, settings=chosen)
shaking = time.process_time() - start - deposit
start = time.process_time()
for _ in range(configs):
    br.find_bridges(one, tol=tol)
one_run = deposit + shaking * cycles / timed + time.process_time() - start
print(f"one run: {one_run:.3g} CPU s ({timed} of its {cycles} cycles timed)")
curves["configurations"] = accuracy.configurations_cost(tables[phi], one_run, configs, counts,
                                                        n_boot=n_boot)

# %% [markdown]
# ## Contact tolerance (the known sensitivity)
# One neighbour search at the largest tolerance, filtered to each (`ContactNetwork.filter`).

# %%
packings = [c.packing() for c in ensemble]
curves["tolerance"] = accuracy.contact_tolerance(packings, tolerances, reference=tol)

# %% [markdown]
# ## Segmentation: voxels per diameter and noise
# Finney's packing rendered (supersampled partial volume, blur of one voxel, Gaussian noise)
# and segmented by `segment_grains(refine="fit")` (default), `refine="centroid"` and the
# plain scikit-image recipe. Errors in voxels; contact F1 and identical bridges at 2 % gap.

# %%
curves["segmentation"] = accuracy.segmentation_cost(br.datasets.finney(), segmentation_cases,
                                                    extent=extent, tol=0.02)

# %% [markdown]
# ## Renderer: partial-volume model

# %%
curves["partial_volume"] = accuracy.partial_volume_cost()

# %% [markdown]
# ## Shaking: MC sweeps, settling tolerance, burn-in

# %%
curves["shaking"] = accuracy.shaking_cost(n_grains, amplitude, chosen, shaking_cycles,
                                          mc_sweeps, contact_eps, burn_in, seed=2)

# %% [markdown]
# ## Fit method on known laws (α = 0.5, τ = 2.5)

# %%
curves["fits"] = accuracy.fit_methods(0.5, 2.5, fit_bridges, fit_repeats, boot_sizes)
for name, rows in curves.items():
    accuracy.write_csv(rows, FIGURES / f"accuracy_cost_{name}.csv")

# %% [markdown]
# ## Summary: error against CPU seconds (★ = default)


# %%
fig = plot.cost_curves(curves, noise=segmentation_cases[0][1])
br.save_figure(fig, FIGURES / "accuracy_cost.png")

# %%
print(accuracy.summary_table(curves))
