phi: 0.59
n_grains: 400
box: 6.0
cycles: 40
seed: 1
tol: 0.001
rule: lowest-centroid
min_size: 4
