# the lookup checked on the committed paper-scale runs (1630 grains, 1500 + 500 cycles)
targets: [0.58, 0.59, 0.60, 0.62]
check_cycles: 0
check_grains: 1630
check_scale: paper
