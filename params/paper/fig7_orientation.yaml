# 300 bootstrap replicates: each refits Eq. 1 (about 27 ms of CPU), 1000 would cost ~7 min of
# the build for a 68 % interval that 300 resolve
scale: paper
tol: 0.001
tol_scan: null
rule: lowest-centroid
n_boot: 300
sizes: [2, 3, 4, 6]
n_max: 10
bins: 18
