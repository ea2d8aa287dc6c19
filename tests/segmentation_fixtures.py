"""Synthetic scans and their segmentations, computed once per test session and shared.

A pytest plugin (``pytest_plugins = ["segmentation_fixtures"]``): rendering and segmenting a
scan takes seconds, and several tests read the same one. The scans come from :mod:`scans`.
"""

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
