n_grains: 1630
box: 10.0
amplitude: 0.03
cycles: 500
configurations: 20
tolerances: [0.0001, 0.001, 0.003, 0.01, 0.02]
reference_tol: 0.001
n_boot: 1000
