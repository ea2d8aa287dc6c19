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
# # Fidelity: which reconstructed choice moves α, τ, ν
#
# From the default reconstruction (tol 1e-3, lowest centroid, linear = simple path of mutual
# edges, α by MLE over n = 2..10, τ by MLE over n ≥ 7, ν by the unweighted fit of `fits.nu`), one
# choice at a time is changed and α, τ, ν, the fraction of grains in bridges, Z and the linear
# share at n = 10 are measured again, each with a bootstrap error bar over configurations.
# Measurement knobs re-analyse the default's configurations (paired errors), `supports` with the
# triplets the settling recorded on them (`br.bridges_from_triplets`, the default shaken with
# `record_supports`); simulation knobs are new ensembles (`br.ensemble`, cached). The study's
# machinery is `bridges.paper.fidelity`; the paper's values are read by the results notebook only,
# with one exception: the α(Z) figure at the end draws the paper's α as a reference band for the
# reader, read from `paper/reference_values.toml` after every number is computed. What the paper's
# sources report is in `paper/fidelity_sources.md`. With `committed_dir`, the study is kept there
# as committed files and read back when they hold this very study (φ, knobs and parameters), so
# that a study of hours is not run again; a build from the archive as it stands
# (`BRIDGES_ARCHIVE=as-is`) shakes nothing and leaves out a study not committed yet.

# %% tags=["parameters"]
scale = "quick"
phi = 0.59                 # target φ: both MC branches of the calibration reach it
n_grains = 500
runs = 3
configs = 3
every = 20
equilibrate = 60
n_boot = 100
# the simulation knobs to shake, by key, or "all"
simulation_knobs = ["protocol=weak MC phase", "settling eps=1e-4", "polydispersity=17%"]
seconds_per_cycle = 0.08   # of one core at n_grains, for the time estimate
workers = 2
committed_dir = ""         # keep the study here and read it back (e.g. "paper")
alpha_vs_z_dir = ""        # also write alpha_vs_z.csv and .md here (e.g. "paper")

# %%
from IPython.display import Markdown, display

import bridges as br
from bridges import plot
from bridges.paper import alpha_vs_z, experiment, fidelity
from bridges.paths import BUILD, FIGURES, ROOT

knobs = fidelity.chosen_knobs(simulation_knobs)
protocol = dict(n=n_grains, runs=runs, configs=configs, every=every, equilibrate=equilibrate)
print(fidelity.expected_time(knobs, seconds_per_cycle, workers, **protocol))

# %%
made = fidelity.provenance(scale, simulation_knobs, phi=phi, n_boot=n_boot, **protocol)
with br.ensemble.executor(workers=workers) as pool:
    result, how = fidelity.kept_study(
        ROOT / committed_dir if committed_dir else None, phi, knobs, comment=made,
        compute=experiment.archive_mode() != "as-is", n_boot=n_boot, executor=pool, **protocol)
print(f"{how}{' (BRIDGES_ARCHIVE=as-is shakes nothing)' if result is None else ''}")
if result is not None:
    result.to_csv(BUILD / "fidelity" / f"fidelity_{scale}.csv")
    result.effects_csv(BUILD / "fidelity" / f"knob_effects_{scale}.csv")
    print(fidelity.default_text(result))
br.paper.results.record("fidelity", [] if result is None else result.headlines("fidelity", scale),
                        scale=scale)

# %% [markdown]
# ## Burn-in: is φ stationary before the first kept configuration?

# %%
print("\n".join(fidelity.burn_in_lines(result)))

# %% [markdown]
# ## The knob table (each change Δ from the default, with its error bar) and its tornado plots
# (the largest effects first; blue measurement, orange simulation)

# %%
if result is not None:
    display(Markdown(result.markdown()))
    figure = plot.tornado_panels(result.effects(), fidelity.TABLE_QUANTITIES,
                                 labels=fidelity.QUANTITIES, defaults=result.default)
    br.save_figure(figure, FIGURES / "fidelity_tornado.png")

# %% [markdown]
# ## Which choices move each quantity most (the data of the verdicts in paper/results.md)

# %%
if result is not None:  # nothing when the study is left out
    print("\n".join(fidelity.largest_effects(result)))

# %% [markdown]
# ## Beside the sources (paper/fidelity_sources.md)
#
# - Arévalo, Maza & Pugnaloni, PRE 74, 021303 (2006), arXiv cond-mat/0603801: "typically,
#   70 % of the particles are part of arches in a granular packing of hard spheres" (citing
#   Pugnaloni & Barker 2004), about 60 % for hard disks.
# - Mehta, Barker & Luck, J. Stat. Mech. (2004) P10014, arXiv cond-mat/0312410: the
#   linear-bridge length distribution is exponential; no α, τ or ν value was reachable.
# - Commun. Phys. (2025), s42005-025-02229-4, Fig. 3,
#   https://preview-www.nature.com/articles/s42005-025-02229-4/figures/3 :
#   p = e^{−α} and ⟨n⟩ for LCOM, LSQS and RANDOM against Z; the numbers are in the figure
#   only, not in the text reached.

# %%
if result is not None:
    print("\n".join(fidelity.beside_sources(result)))

# %% [markdown]
# ## α and τ against Z across generators (`bridges.paper.alpha_vs_z`)
#
# Does α collapse onto one curve α(Z), whatever made the packing? A series is one generator
# at one setting at every tolerance of `alpha_vs_z.TOLERANCES`: the MC default and knobs
# above (same cached ensembles), the paper-scale MC archive (N = 1630, per φ), the LAMMPS
# pours of `paper/data/dem/` (N = 1630 on a flat frictional floor, per μ; the taps). Hollow:
# over 5 % of grains without a triplet (`SUPPORTED`). Last, the verdict: can any generator
# reach the paper's α and τ with its grains supported (`alpha_vs_z.reach`)?

# %%
with br.ensemble.executor(workers=workers) as pool:
    z_rows = alpha_vs_z.build(phi=phi, knobs=knobs, n_boot=n_boot, executor=pool,
                              archive=experiment.simulation_archive(), shake=result is not None,
                              dem=ROOT / "paper" / "data" / "dem", **protocol)
alpha_vs_z.write_csv(z_rows, BUILD / "fidelity" / f"alpha_vs_z_{scale}.csv")
# the paper's values, for the reader only (never an input of what is computed above)
references = br.paper.results.read_reference(ROOT / "paper" / "reference_values.toml")
paper_alpha = next(r for r in references if (r.system, r.quantity) == ("simulation.0.59", "alpha"))
if alpha_vs_z_dir:
    made = alpha_vs_z.provenance(scale, phi=phi, n_boot=n_boot, **protocol)
    alpha_vs_z.write_note(z_rows, ROOT / alpha_vs_z_dir, reference=paper_alpha, comment=made)
display(Markdown(alpha_vs_z.markdown_table(z_rows)))

# %%
label = f"paper, simulation φ 0.58-0.60: {paper_alpha.value:g} ± {paper_alpha.stderr:g}"
figure = plot.against_z_panels(z_rows, supported=alpha_vs_z.SUPPORTED,
                               reference=(paper_alpha.value, paper_alpha.stderr, label))
br.save_figure(figure, FIGURES / "fidelity_alpha_vs_z.png")

# %%
paper = {q: [r.value for r in references if r.quantity == q] for q in ("alpha", "tau")}
print("\n".join(alpha_vs_z.collapse_lines(z_rows)
                + alpha_vs_z.summary_lines(z_rows, reference_alpha=paper_alpha.value)
                + [f"verdict, {q}: " + alpha_vs_z.reach(z_rows, v, quantity=q)
                   for q, v in paper.items()]))
