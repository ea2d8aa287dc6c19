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
# # Shaking amplitude against steady-state packing fraction
#
# The simulation is calibrated against φ and nothing else. This report shows the stored
# calibration table (`bridges/data/shaking_calibration.csv`, written by
# `scripts/calibrate.py`; its header says at which scale), the amplitude and MC settings
# `br.settings_for_phi` returns for the paper's four packing fractions, and the order
# parameters that would flag the crystallisation the paper mentions at φ = 0.62.
# Optionally (`check_cycles > 0`) it shakes a fresh packing at each target to check the
# lookup.

# %% tags=["parameters"]
targets = [0.58, 0.59, 0.60, 0.62]
check_cycles = 0          # cycles of a fresh check run per target (0: no run)
check_grains = 1630
check_scale = ""          # an archived scale ("paper") whose committed runs check the lookup

# %%
import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges.paper import experiment
from bridges.paths import FIGURES
from bridges.shaking import calibration_table

table = calibration_table()
print("\n".join(table["header"]))
# the monodisperse rows: the bead distributions of the experiment have rows of their own
mono = table["diameter_sd"] == 0
branches = sorted({(int(s), float(d), float(b)) for s, d, b in
                   zip(table["mc_sweeps"][mono], table["mc_step"][mono], table["mc_bias"][mono],
                       strict=True)})

# %%
print(f"{'target phi':>10} {'amplitude':>10} {'MC sweeps':>10} {'MC step':>8} {'bias':>5}")
chosen = {}
for phi in targets:
    amplitude, settings = br.settings_for_phi(phi)
    chosen[phi] = (amplitude, settings)
    print(f"{phi:>10.3f} {amplitude:>10.4f} {settings.mc_sweeps:>10} {settings.mc_step:>8g} "
          f"{settings.mc_bias:>5g}")

# %%
figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
for sweeps, step, bias in branches:
    rows = (mono & (table["mc_sweeps"] == sweeps) & (table["mc_step"] == step)
            & (table["mc_bias"] == bias))
    label = f"MC {sweeps} x {step:g}, bias {bias:g}"
    left.errorbar(table["amplitude"][rows], table["phi"][rows], table["phi_sem"][rows],
                  marker="o", capsize=2, label=label)
    right.plot(table["phi"][rows], table["q6_global"][rows], "o-", label=f"global q6, {label}")
    right.plot(table["phi"][rows], table["solid_fraction"][rows], "s:",
               label=f"solid-like fraction, {label}")
for phi, (amplitude, _) in chosen.items():
    left.plot(amplitude, phi, "k*", markersize=10)
left.set_xscale("log")
left.set_xlabel("dilation amplitude A")
left.set_ylabel(r"steady-state bulk $\phi$")
left.set_title(r"calibration (stars: the paper's $\phi$)")
left.legend(fontsize=8)
right.set_xlabel(r"$\phi$")
right.set_ylabel("order parameter")
right.set_title("ordering check")
right.legend(fontsize=7)
br.save_figure(figure, FIGURES / "shaking_calibration.png", dpi=150)
plt.show()

# %% [markdown]
# A global q6 near zero and a solid-like fraction below one per cent mean no crystalline
# order at any amplitude of the table: the onset of ordering the paper reports at 0.62 has
# not appeared in these runs.

# %%
if check_scale:
    runs = experiment.simulation_runs(check_scale, phis=targets)
    for phi in targets:
        reached = np.array([br.recipe.bulk_packing_fraction(c.packing()) for c in runs
                            if c.condition.value == phi])
        error = reached.std(ddof=1) / np.sqrt(len(reached)) if len(reached) > 1 else np.nan
        print(f"target {phi:.3f}: bulk phi {br.recipe.format_value(reached.mean(), error, 1)} "
              f"(mean ± s.e.) over the {len(reached)} archived configurations "
              f"({check_scale} scale, cycles {sorted({c.cycle for c in runs})})")
for phi, (amplitude, settings) in chosen.items():
    if check_cycles <= 0:
        break
    packing = br.simulate(n=check_grains, amplitude=amplitude, cycles=check_cycles, seed=7,
                          settings=settings, progress=True)
    print(f"target {phi:.3f}: phi after {check_cycles} cycles "
          f"{packing.packing_fraction(margin=3.0):.4f}")
