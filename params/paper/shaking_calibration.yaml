targets: [0.58, 0.59, 0.60, 0.62]
check_cycles: 1000
check_grains: 1630
