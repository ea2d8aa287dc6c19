phi: 0.59
n_grains: 300
box: 5.0
every: 20
equilibrate: 40
runs: 6
configs: 2
counts: [2, 4, 8, 12]
n_boot: 200
tol: 0.001
tolerances: [0.0003, 0.001, 0.003, 0.01, 0.02]
segmentation_cases: [[6, 0.08], [8, 0.08], [10, 0.08], [8, 0.0], [8, 0.16]]
extent: 5.6
shaking_cycles: 8
mc_sweeps: [0, 5, 20, 60]
contact_eps: [0.0003, 0.001, 0.003]
burn_in: [5, 10, 20, 40]
fit_bridges: 500
fit_repeats: 40
boot_sizes: [50, 200, 1000]
