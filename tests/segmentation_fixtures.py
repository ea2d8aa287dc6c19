"""Synthetic scans and their segmentations, computed once per test session and shared.

A pytest plugin (``pytest_plugins = ["segmentation_fixtures"]``): rendering and segmenting a
scan takes seconds, and several tests read the same one. The scans come from :mod:`scans`.
"""

import numpy as np
import pytest
from scans import finney_scan

import bridges as br
from bridges.imaging import Blur, GaussianNoise, Scene, render, segment_grains


@pytest.fixture(scope="session")
def coarse_scan():
    """10 voxels per diameter, 56^3, the fast acceptance case: (volume, h, origin, result)."""
    volume, h, origin = finney_scan(10, 56)
    volume.setflags(write=False)
    return volume, h, origin, segment_grains(volume, h, origin=origin)


@pytest.fixture(scope="session")
def pair_scan():
    """Two grains of radius 5 voxels, 0.2 voxel apart, blur 1, noise 5 %: (volume, result)."""
    pair = br.Packing([[0.0, 0.0, 0.0], [10.2, 0.0, 0.0]], 5.0)
    volume = render(pair, Scene(voxel_size=1.0, effects=[Blur(1.0), GaussianNoise(0.05, seed=6)]))
    volume.setflags(write=False)
    return volume, segment_grains(volume)


# Block cores of the block-wise tests: the scan is two cores along each axis, so the faces
# between cores lie at voxel 19.5 (a centre x >= 19.5 belongs to the second core).
BLOCK_CORE = 20


@pytest.fixture(scope="session")
def block_scan():
    """27 grains of radius 4.5 voxels on a lattice of spacing 11 about the corner where the
    eight block cores of ``BLOCK_CORE`` meet (centres jittered by up to 0.3 voxel each way):
    one grain at that corner, 6 on the edges between cores, 12 on their faces, 8 inside;
    blur 1, noise 5 %, 40^3 voxels. (volume, whole-volume result)."""
    rng = np.random.default_rng(15)
    axis = BLOCK_CORE - 0.5 + np.array([-11.0, 0.0, 11.0])
    lattice = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    truth = br.Packing(lattice + rng.uniform(-0.3, 0.3, lattice.shape), 4.5)
    scene = Scene(voxel_size=1.0, shape=(2 * BLOCK_CORE,) * 3, origin=(0.0, 0.0, 0.0),
                  effects=[Blur(1.0), GaussianNoise(0.05, seed=15)])
    volume = render(truth, scene)
    volume.setflags(write=False)
    return volume, segment_grains(volume)
