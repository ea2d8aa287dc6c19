# The largest feasible run of the fidelity study (paper/fidelity_table.*, paper/fidelity_effects.csv):
#   jupytext --to ipynb -o build/fidelity_largest.ipynb notebooks/fidelity.py
#   papermill -k python3 --cwd . -f params/paper/fidelity_largest.yaml build/fidelity_largest.ipynb build/fidelity_largest.out.ipynb
# (one worker)
scale: largest
phi: 0.59
n_grains: 500
runs: 5
configs: 4
every: 20
equilibrate: 200
n_boot: 200
simulation_knobs: ["settling steps=roll 0.01", "settling steps=fall 0.05", "settling eps=1e-4", "settling scheme=sequential", "settling scheme=layered 2 d", "MC sweeps=0", "MC step=x2", "MC bias=0", "protocol=weak MC phase", "burn-in=x2", "system size=N=1630", "system size=N=5000", "box aspect=side x0.75", "base roughness=base d=0.5", "base roughness=base d=2", "polydispersity=7.5%", "polydispersity=17%"]
seconds_per_cycle: 0.1
workers: 1
committed_dir: paper
