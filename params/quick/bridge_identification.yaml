n_grains: 400
box: 6.0
amplitude: 0.03
runs: 3
configs: 1
every: 30
control_runs: 3
control_cycles: 30
tolerances: [0.0001, 0.001, 0.003, 0.01, 0.02]
reference_tol: 0.001
n_boot: 200
