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
# `bridges.accuracy`; each curve's rows are written beside the figure as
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
counts = [2, 4, 8, 12]    # configurations per φ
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

import matplotlib.pyplot as plt

import bridges as br
from bridges import accuracy
from bridges.paths import FIGURES

FIGURES.mkdir(parents=True, exist_ok=True)
settings = br.ShakeSettings(box=(box, box))
curves = {}

# %% [markdown]
# ## Configurations per φ
# Bootstrap (over configurations) standard errors of α, τ and ν from the cached ensemble;
# the CPU time of `k` configurations is `k / configs` times that of one run and its
# analysis, measured here in this process. The paper's ≈ 200 configurations per φ are
# extrapolated as k^-1/2 (★).

# %%
ensemble = br.ensemble.run(phi=[phi], runs=runs, configs=configs, every=every,
                           equilibrate=equilibrate, n=n_grains, settings=settings)
tables = br.ensemble.analyse(ensemble, tol=tol)
amplitude, chosen = br.settings_for_phi(phi, settings=settings)
start = time.process_time()
one = br.simulate(n=n_grains, amplitude=amplitude, cycles=equilibrate + configs * every,
                  seed=1, settings=chosen)
for _ in range(configs):
    br.find_bridges(one, tol=tol)
one_run = time.process_time() - start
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
def curve(ax, rows, x, y, label, **style):
    rows = [r for r in rows if r[y] == r[y]]  # NaN-free
    line, = ax.plot([r[x] for r in rows], [abs(r[y]) for r in rows], "o-", label=label,
                    **style)
    for r in rows:
        if r["default"]:
            ax.plot(r[x], abs(r[y]), "*", ms=14, color=line.get_color())


fig, axes = plt.subplots(2, 3, figsize=(15, 9))
for name in ("alpha", "tau", "nu"):
    curve(axes[0, 0], curves["configurations"], "cpu_seconds", f"{name}_stderr", name)
axes[0, 0].set(title="configurations per φ", ylabel="bootstrap stderr")
for method in ("fit", "centroid", "plain scikit-image"):
    rows = [r for r in curves["segmentation"] if r["method"] == method and r["noise"] == 0.08]
    curve(axes[0, 1], rows, "cpu_seconds", "centre_rms_voxels", method)
axes[0, 1].set(title="segmentation, 6..10 voxels/d", ylabel="centre rms error (voxels)")
curve(axes[0, 2], curves["partial_volume"], "cpu_seconds", "rms_error", "vs exact")
axes[0, 2].set(title="partial-volume model", ylabel="rms voxel error (contrast)")
for knob in ("mc_sweeps", "contact_eps", "burn_in"):
    rows = [r for r in curves["shaking"] if r["knob"] == knob]
    curve(axes[1, 0], rows, "cpu_seconds", "phi_error", knob)
axes[1, 0].set(title="shaking (error 0 at the costliest: off the log axis)",
               ylabel="|φ - φ(costliest)|")
for law in ("alpha", "tau"):
    rows = [r for r in curves["fits"] if r["law"] == law and r["method"] != "bootstrap"]
    curve(axes[1, 1], rows, "cpu_seconds", "spread", f"{law}: mle / lsq spread")
curve(axes[1, 1], [r for r in curves["fits"] if r["method"] == "bootstrap"], "cpu_seconds",
      "spread", "bootstrap stderr spread")
axes[1, 1].set(title="fits on known laws", ylabel="spread")
curve(axes[1, 2], curves["tolerance"], "tol", "alpha", "α")
curve(axes[1, 2], curves["tolerance"], "tol", "Z", "Z")
seconds = max(r["cpu_seconds"] for r in curves["tolerance"])
axes[1, 2].set(title=f"contact tolerance (≤ {seconds:.2g} CPU s each, one search)",
               ylabel="value (not an error)", xlabel="tol (relative gap)")
for ax in axes.flat:
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    if not ax.get_xlabel():
        ax.set_xlabel("CPU s")
fig.tight_layout()
br.save_figure(fig, FIGURES / "accuracy_cost.png")

# %%
print(accuracy.summary_table(curves))
