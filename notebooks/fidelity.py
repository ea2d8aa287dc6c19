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
# # Fidelity: which reconstructed choice moves α, τ, ν (issue 14)
#
# From the default reconstruction (tol 1e-3, lowest centroid, linear = simple path of
# mutual edges, α by MLE over n = 2..10, τ by MLE over n ≥ 7, ν by the unweighted fit of
# `fits.nu`), one choice at a time is changed and α, τ, ν, the fraction of grains in
# bridges, Z and the linear share at n = 10 are measured again, each with a bootstrap
# error bar over configurations. Measurement knobs re-analyse the default's
# configurations (paired errors); simulation knobs are new ensembles (`br.ensemble`,
# cached). The study's machinery is `bridges.fidelity`; the paper's values are read by
# the results notebook only, never here. What the paper's sources report is in
# `paper/fidelity_sources.md`.

# %% tags=["parameters"]
scale = "quick"
phi = 0.59                 # target φ: both MC branches of the calibration reach it
n_grains = 500
runs = 3
configs = 3
every = 20
equilibrate = 60
n_boot = 100
simulation_knobs = ["MC branch=other", "settling eps=1e-4", "polydispersity=17%"]  # or "all"
seconds_per_cycle = 0.08   # of one core at n_grains, for the time estimate
workers = 2

# %%
import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges import fidelity
from bridges.paths import BUILD, FIGURES

knobs = [k for k in fidelity.KNOBS if k.group == "measurement"
         or simulation_knobs == "all" or k.key in simulation_knobs]
unknown = set(simulation_knobs) - {k.key for k in fidelity.KNOBS} if simulation_knobs != "all" \
    else set()
assert not unknown, f"unknown knobs {unknown}"
# expected time from an empty cache: cycles of every ensemble, spread over the workers
cycles = 0
for k in [None] + [k for k in knobs if k.group == "simulation"]:
    s = k.simulation if k else fidelity.Simulation()
    size = (s.n or n_grains) / n_grains
    cycles += runs * (equilibrate * s.equilibrate_scale + (configs - 1) * every) * size
print(f"{len(knobs)} knobs ({sum(k.group == 'simulation' for k in knobs)} simulation); "
      f"expected about {cycles * seconds_per_cycle / workers / 60:.0f} min from an empty "
      f"cache ({cycles:.0f} grain-scaled cycles)")

# %%
result = fidelity.study(phi, knobs, n=n_grains, runs=runs, configs=configs, every=every,
                        equilibrate=equilibrate, n_boot=n_boot)
out = BUILD / "fidelity"
result.to_csv(out / f"fidelity_{scale}.csv")
result.effects_csv(out / f"knob_effects_{scale}.csv")
br.results.record("fidelity", result.headlines("fidelity", scale))
d = result.default
print(f"default at target φ {phi}: measured φ {d['phi']:.4f} ± {d['phi_err']:.4f}, "
      f"{d['configurations']} configurations")

# %% [markdown]
# ## Burn-in: is φ stationary before the first kept configuration?

# %%
b = result.burn_in
print(f"burn-in by the stationarity test: {b.burn_in} cycles (kept from {equilibrate}); "
      f"steady φ {b.steady_phi:.4f} ± {b.steady_phi_err:.4f}; reached before the first kept "
      f"configuration: {b.reached_before(equilibrate)}")
table = br.shaking.calibration_table()
if "burn_in" in table:
    for row in zip(table["amplitude"], table["mc_sweeps"], table["phi"], table["burn_in"],
                   strict=True):
        print("calibration row A={:g}, {:g} sweeps: phi {:.4f}, burn-in {:g} cycles".format(*row))

# %% [markdown]
# ## The knob table (each change Δ from the default, with its error bar)

# %%
names = ["alpha", "tau", "nu", "fraction", "z", "linear_share"]
print(f"{'knob':<34}" + "".join(f"{fidelity.QUANTITIES[q]:>18.14}" for q in names))
for row in result.rows:
    label = "default" if row["group"] == "default" else f"{row['knob']}: {row['value']}"
    cells = []
    for q in names:
        value, err = (row[q], row[f"{q}_err"]) if row["group"] == "default" else \
            (row[f"d_{q}"], row[f"d_{q}_err"])
        cells.append(f"{value:+8.3f} ± {err:5.3f}" if row["group"] != "default"
                     else f"{value:8.3f} ± {err:5.3f}")
    print(f"{label:<34.34}" + "".join(f"{c:>18}" for c in cells))

# %% [markdown]
# ## Tornado plots: the largest effects first (blue measurement, orange simulation)

# %%
fig, axes = plt.subplots(2, 3, figsize=(16, 10))
for ax, q in zip(axes.flat, names, strict=True):
    fidelity.tornado(result, q, ax=ax, top=12)
fig.tight_layout()
br.save_figure(fig, FIGURES / "fidelity_tornado.png")

# %% [markdown]
# ## Which choices move each quantity most (the data of the verdict)

# %%
for q in names:
    top = [e for e in result.effects() if e["quantity"] == q][:3]
    print(f"{fidelity.QUANTITIES[q]:<24}" + "; ".join(
        f"{e['knob']} {e['value']}: {e['delta']:+.3f} ± {e['delta_err']:.3f}" for e in top))

# %% [markdown]
# ## Beside the sources (paper/fidelity_sources.md)
#
# - Arévalo, Maza & Pugnaloni, PRE 74, 021303 (2006),
#   https://ar5iv.labs.arxiv.org/html/cond-mat/0603801 :
#   "typically, 70 % of the particles are part of arches in a granular packing of hard
#   spheres" (citing Pugnaloni & Barker 2004), about 60 % for hard disks.
# - Mehta, Barker & Luck, J. Stat. Mech. (2004) P10014,
#   https://tomesphere.com/paper/cond-mat/0312410 :
#   the linear-bridge length distribution is exponential; no α, τ or ν value was reachable.
# - Commun. Phys. (2025), s42005-025-02229-4, Fig. 3,
#   https://preview-www.nature.com/articles/s42005-025-02229-4/figures/3 :
#   p = e^{−α} and ⟨n⟩ for LCOM, LSQS and RANDOM against Z; the numbers are in the figure
#   only, not in the text reached.

# %%
print(f"ours: fraction in bridges {d['fraction']:.3f} ± {d['fraction_err']:.3f} at Z = "
      f"{d['z']:.2f} (tol 1e-3); p = e^-α = {np.exp(-d['alpha']):.3f}; ν = {d['nu']:.3f} ± "
      f"{d['nu_err']:.3f}")
for row in result.rows:
    if row["knob"] == "contact tol":
        print(f"  tol {row['value']:>6}: Z = {row['z']:.2f}, fraction {row['fraction']:.3f}, "
              f"p = e^-α = {np.exp(-row['alpha']):.3f}")
