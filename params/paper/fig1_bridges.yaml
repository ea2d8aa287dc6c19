phi: 0.59
n_grains: 1630
box: 10.0
cycles: 2000
seed: 1
tol: 0.001
rule: lowest-centroid
min_size: 4
