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
# # Contacts in a measured packing: how the tolerance sets the coordination number
#
# Finney's ball bearings (176-sphere subset, diameter 2 units) are real measured data with a
# coordinate error of about 0.2-0.3 % of a diameter. Every bridge statistic rests on the
# contact network, and the contact network on the gap tolerance `tol`
# (`|x_i - x_j| - (r_i + r_j) < tol (r_i + r_j)`), which the paper does not state. This
# notebook shows the distribution of near-contact gaps and the mean coordination number as a
# function of `tol`, the evidence a user needs to choose it.

# %% tags=["parameters"]
tolerances = [0.0, 0.0025, 0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1]
gap_range = 0.15  # largest relative gap shown in the histogram
bins = 60

# %%
import matplotlib.pyplot as plt
import numpy as np

import bridges as br
from bridges.paths import FIGURES

packing = br.datasets.finney()
print(packing)

# %% [markdown]
# Relative gaps of all pairs closer than `gap_range` (computed once, at the widest tolerance;
# every smaller tolerance is a subset of these pairs).

# %%
relative_gap = br.contact_network(packing, tol=gap_range).gaps
mean_coordination = [2 * np.sum(relative_gap < tol) / len(packing) for tol in tolerances]
for tol, z in zip(tolerances, mean_coordination, strict=True):
    print(f"tol = {tol:<7} mean coordination = {z:.3f}")

# %%
figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
left.hist(relative_gap, bins=bins, range=(relative_gap.min(), gap_range), color="0.4")
left.axvspan(-0.003, 0.003, color="tab:orange", alpha=0.3, label="coordinate error (±0.3 %)")
left.set_xlabel(r"relative gap $(|x_i-x_j|-r_i-r_j)/(r_i+r_j)$")
left.set_ylabel("pairs")
left.set_title("near-contact gaps, Finney packing")
left.legend()
right.plot(tolerances, mean_coordination, "o-")
right.set_xlabel("gap tolerance tol")
right.set_ylabel("mean coordination number Z")
right.set_title("Z against the contact tolerance")
right.grid(alpha=0.3)
br.save_figure(figure, FIGURES / "finney_contacts.png", dpi=150)
plt.show()

# %% [markdown]
# The gap distribution has no empty band between touching and near neighbours, so Z rises
# steadily with `tol` (table above) instead of levelling off: any bridge statistic of such
# data must say which tolerance it used and show how it moves with it.
