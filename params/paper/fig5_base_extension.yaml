scale: paper
tol: 0.001
tol_scan: null
rule: lowest-centroid
n_boot: 1000
sizes: [2, 3, 4, 6]
bins: 20
