phi: 0.59
n_grains: 1630
box: 10.0
every: 500
equilibrate: 1500
runs: 100
configs: 2
counts: [2, 5, 10, 20, 50, 100, 200]
n_boot: 1000
tol: 0.001
tolerances: [0.0001, 0.0003, 0.001, 0.003, 0.01, 0.02, 0.04]
segmentation_cases: [[6, 0.08], [8, 0.08], [10, 0.08], [14, 0.08], [20, 0.08], [30, 0.08], [10, 0.0], [10, 0.04], [10, 0.16], [10, 0.32]]
extent: 8.0
shaking_cycles: 100
mc_sweeps: [0, 5, 20, 50, 100, 200]
contact_eps: [0.0001, 0.0003, 0.001, 0.003, 0.01]
burn_in: [10, 50, 100, 500, 1000, 2000]
fit_bridges: 1000
fit_repeats: 400
boot_sizes: [50, 100, 200, 500, 1000, 2000]
timed_cycles: 100
