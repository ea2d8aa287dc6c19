scale: paper
tol: 0.001
tol_scan: 0.02
rule: lowest-centroid
n_boot: 1000
