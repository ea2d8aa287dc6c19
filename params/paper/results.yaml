reference_file: paper/reference_values.toml
markdown_file: paper/results.md
csv_file: paper/results.csv
scale: paper
effects_files: ["paper/fidelity_effects.csv", "build/fidelity/knob_effects_{scale}.csv"]
generators_file: paper/alpha_vs_z.csv
