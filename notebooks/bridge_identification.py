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
from bridges.paper import experiment
from bridges.paths import FIGURES


def shaken(settling: str, **protocol) -> list[br.Packing]:
    """Independent shaken packings: an ensemble, cached and resumable (bridges.ensemble), or
    the committed archive's where it holds this one."""
    ensemble = experiment.ensemble_at(phi, amplitude=amplitude if phi is None else None,
                                      n=n_grains, settings=br.ShakeSettings(
                                          box=(box, box), settling=settling), **protocol)
    packings = [configuration.packing() for configuration in ensemble]
    bulk = np.mean([p.packing_fraction(margin=2.0) for p in packings])
    print(f"{settling:<11} {len(packings)} configurations of {ensemble.runs} runs (every "
          f"{ensemble.every} cycles from cycle {ensemble.equilibrate}), bulk phi = {bulk:.4f}")
    return packings


collective = shaken("collective", runs=runs, configs=configs, every=every,
                    equilibrate=equilibrate)
sequential = shaken("sequential", runs=control_runs, configs=1, every=control_cycles)

# %% [markdown]
# ## Contact tolerance and triplet rule
# For each tolerance and rule: mean coordination of the mobile grains, the fraction of
# mobile grains in bridges, unsupported grains, and α of the linear bridges (maximum
# likelihood over all configurations pooled). The simulation settles grains into contact at
# a gap below `ShakeSettings.contact_eps` (1e-3 by default), so a tolerance below that misses
# real contacts and leaves grains unsupported.

# %%
rows = []
for tol in tolerances:
    for rule in ("lowest-centroid", "lowest-separation"):
        sets = [br.find_bridges(p, tol=tol, rule=rule) for p in collective]
        mobile_z = np.mean([br.contact_network(p, tol=tol).coordination()[~p.fixed].mean()
                            for p in collective])
        linear = np.concatenate([bs.sizes[bs.linear] for bs in sets])
        alpha_text = br.recipe.estimate("alpha", [bs.table() for bs in sets],
                                        n_boot=n_boot).text()
        rows.append((tol, rule, mobile_z, np.mean([bs.fraction_in_bridges for bs in sets]),
                     np.mean([bs.n_unsupported for bs in sets]), len(linear), alpha_text))
print(f"{'tol':>7} {'rule':<18} {'Z':>5} {'in bridges':>10} {'unsupp.':>8} "
      f"{'linear':>7}  alpha (MLE n = 2..10, bootstrap over packings)")
for tol, rule, z, fraction, unsupported, n_linear, alpha_text in rows:
    print(f"{tol:>7g} {rule:<18} {z:>5.2f} {fraction:>10.3f} {unsupported:>8.1f} "
          f"{n_linear:>7}  {alpha_text}")

# %%
control = [br.find_bridges(p, tol=reference_tol) for p in sequential]
print(f"sequential deposition control at tol {reference_tol}: fraction of mobile grains in "
      f"bridges {np.mean([bs.fraction_in_bridges for bs in control]):.4f}, "
      f"{sum(len(bs) for bs in control)} bridges in {len(control)} configurations")

# %%
figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
for rule, marker in (("lowest-centroid", "o-"), ("lowest-separation", "s--")):
    selected = [row for row in rows if row[1] == rule]
    left.semilogx([row[0] for row in selected], [row[3] for row in selected], marker,
                  label=rule)
left.axhline(np.mean([bs.fraction_in_bridges for bs in control]), color="0.5", ls=":",
             label=f"sequential control (tol {reference_tol:g})")
left.set_xlabel("contact tolerance tol (relative gap)")
left.set_ylabel("fraction of mobile grains in bridges")
left.set_ylim(0, 1)
left.legend()
left.set_title("collective settling")
for tol in tolerances:
    sizes = np.concatenate([bs.sizes[bs.linear] for bs in
                            (br.find_bridges(p, tol=tol) for p in collective)])
    if len(sizes):
        distribution = br.stats.size_distribution([{"size": sizes,
                                                    "kind": np.full(len(sizes), "linear")}])
        # a log axis cannot show an error bar reaching zero: clip the lower bar
        lower = np.minimum(distribution.p_err, 0.9 * distribution.p)
        right.errorbar(distribution.n, distribution.p, (lower, distribution.p_err), marker="o",
                       capsize=2, label=f"tol {tol:g}")
right.set_yscale("log")
right.set_xlabel("bridge size n")
right.set_ylabel(r"$P_{lin}(n)$")
right.set_title("linear bridges, lowest centroid")
right.legend()
br.save_figure(figure, FIGURES / "bridge_identification_tol.png", dpi=150)
plt.show()

# %% [markdown]
# ## Main axis and orientation Θ
# Θ of the linear bridges at the reference tolerance, for the three main-axis
# constructions (all pooled over configurations).

# %%
figure, axis = plt.subplots(figsize=(6, 4), constrained_layout=True)
for name in ("chain", "member-triangles", "pca"):
    theta = np.concatenate([
        bs.table()["theta"][bs.linear]
        for bs in (br.find_bridges(p, tol=reference_tol, axis=name) for p in collective)])
    theta = np.degrees(theta[np.isfinite(theta)])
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
