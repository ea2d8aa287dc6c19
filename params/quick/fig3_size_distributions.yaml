scale: quick
tol: 0.001
tol_scan: null
rule: lowest-centroid
n_boot: 200
