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
# # The paper's numbers beside the reproduced ones
#
# Every number the letter quotes (`paper/reference_values.toml`, read here and, for the
# reference band of its α(Z) figure only, by the fidelity report) is set beside the value
# the figure notebooks reproduce, with its error bar, how it was obtained (fit method,
# range, error bar) and the deviation in units of the combined error. Each figure notebook
# records its headline numbers in `build/results/<notebook>.csv`
# (`bridges.paper.results.record`); Make runs this notebook after every other report. A paper
# number that no report records is listed as not reproduced; a reproduced number the paper
# does not quote (a variant such as the true packing of a segmented scan, `system:truth`)
# is listed without a paper value. Above the table, one verdict per quantity says whether
# it is reproduced within 2σ, or by how much it is not, with the reconstructed choices that
# move it most (the knob effects of the fidelity report, `bridges.paper.results.verdicts`) and,
# for α and τ, where the paper's values sit among the supported rows of every generator's
# α(Z) and τ(Z) (`bridges.paper.alpha_vs_z.reach`: can any packing of the kind measured
# reach them with its grains supported?). The
# table is written to `paper/results.md` and `paper/results.csv`, generated files that are
# never edited by hand.

# %% tags=["parameters"]
reference_file = "paper/reference_values.toml"   # relative to the project root
markdown_file = "paper/results.md"
csv_file = "paper/results.csv"
scale = "quick"
# knob effects of the fidelity study: the first that exists (the committed largest run,
# then this scale's fidelity report)
effects_files = ["paper/fidelity_effects.csv", "build/fidelity/knob_effects_{scale}.csv"]
# α and τ against Z across generators (the fidelity report's), for why a value is out of reach
generators_file = "paper/alpha_vs_z.csv"

# %%
import math

from IPython.display import Markdown, display

from bridges import paths
from bridges.paper import alpha_vs_z, results

references = results.read_reference(paths.ROOT / reference_file)
# a scale not built here (no headline CSVs) keeps its rows of the committed table
headlines = results.gather(kept=paths.ROOT / csv_file)
rows = results.compare(references, headlines)
found = [paths.ROOT / f.format(scale=scale) for f in effects_files
         if (paths.ROOT / f.format(scale=scale)).is_file()]
effects = results.read_effects(found[0]) if found else []
made = found[0].read_text(encoding="utf-8").partition("\n")[0].lstrip("# ") if found else ""
note = (f"Knob effects: `{found[0].relative_to(paths.ROOT)}` ({made or 'this scale'})."
        if found else "No knob effects (the fidelity report has not run).")
print(note)
generators = (alpha_vs_z.read_csv(paths.ROOT / generators_file)
              if (paths.ROOT / generators_file).is_file() else [])


def reach(quantity, paper_values):
    """Where the paper's values sit among every generator's supported α or τ."""
    if quantity not in ("alpha", "tau") or not generators:
        return ""
    return alpha_vs_z.reach(generators, paper_values, quantity=quantity, source=generators_file)


verdicts = results.verdicts(rows, effects, explain=reach)
written = results.write_comparison(rows, paths.ROOT / markdown_file, paths.ROOT / csv_file,
                                   verdicts=verdicts, verdict_note=note)
sources = sorted({h.source for h in headlines})
print(f"{len(references)} paper numbers, {len(headlines)} reproduced numbers from "
      f"{len(sources)} reports ({', '.join(sources) or 'none'}) -> "
      f"{', '.join(str(path.relative_to(paths.ROOT)) for path in written)}")

# %% [markdown]
# ## Where they disagree
# Rows more than two combined standard errors from the paper's value.

# %%
far = [row for row in rows if not math.isnan(row.deviation) and abs(row.deviation) > 2]
for row in far:
    print(f"{row.system:<24} {row.quantity:<8} paper {row.reference.value:.4g}, reproduced "
          f"{row.headline.value:.4g} ({row.deviation:+.1f} σ, {row.headline.source})")
print(f"{len(far)} of {sum(1 for row in rows if not math.isnan(row.deviation))} compared "
      f"numbers deviate by more than 2 σ")

# %% [markdown]
# ## Verdict per quantity

# %%
for verdict in verdicts:
    print(f"{verdict.family} {verdict.quantity}: {verdict.text}")

# %% [markdown]
# ## The table

# %%
display(Markdown(written[0].read_text(encoding="utf-8")))
