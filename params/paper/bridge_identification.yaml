# the collective packings: 10 runs x 2 configurations of the committed ensemble at phi 0.59
# (its protocol: 1500 cycles of equilibration, 500 between configurations), read, not shaken
n_grains: 1630
box: 10.0
phi: 0.59
runs: 10
configs: 2
every: 500
equilibrate: 1500
control_runs: 2
control_cycles: 200
tolerances: [0.0001, 0.001, 0.003, 0.01, 0.02]
reference_tol: 0.001
n_boot: 1000
