scale: quick
phi: 0.59
n_grains: 500
runs: 3
configs: 3
every: 20
equilibrate: 60
n_boot: 100
simulation_knobs: ["protocol=weak MC phase", "settling eps=1e-4", "MC sweeps=0", "polydispersity=17%", "burn-in=x2", "settling scheme=layered 2 d"]
seconds_per_cycle: 0.08
workers: 2
committed_dir: ""
