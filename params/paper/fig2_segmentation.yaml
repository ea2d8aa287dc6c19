# the scene's own voxel size (~29 voxels per diameter): a scan of ~4e7 voxels, ~1.5 GB
phi: 0.62
n_grains: 1630
box: 10.0
cycles: 2000
seed: 2
scene_file: params/scenes/experiment_mono.toml
voxels_per_diameter: null
slice_height: 5.0
tol: 0.02
scale: paper
tol_simulations: 0.001
