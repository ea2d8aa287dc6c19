"""Bridges found from a segmented synthetic scan against the bridges of the true packing."""

import pytest

import bridges as br
from bridges.imaging import Blur, Drift, GaussianNoise, PartialVolume, Scene


def _segmented_finney(voxels_per_diameter, size):
    truth = br.datasets.finney()  # diameter 2 units
    h = 2.0 / voxels_per_diameter
    scene = Scene(voxel_size=h, shape=(size,) * 3, origin=(-(size - 1) / 2 * h,) * 3,
                  effects=[PartialVolume("supersampled", 4), Blur(1.0),
                           GaussianNoise(0.08, seed=1), Drift(0.1)])
    found = br.segment(br.render(truth, scene), h, origin=scene.origin)
    return truth, found


def _agreement(truth, found, tol):
    mapping = br.match_grains(truth, found, 0.5)
    return br.bridge_agreement(br.find_bridges(truth, tol=tol),
                               br.find_bridges(found, tol=tol), mapping)


def test_bridges_survive_segmentation_at_10_voxels_per_diameter(coarse_scan):
    # The shared coarse scan (partial volume, blur, noise, drift) at 10 voxels per diameter.
    *_, result = coarse_scan
    agreement = _agreement(br.datasets.finney(), result.packing, 0.02)
    assert agreement.n_reference >= 10
    assert agreement.fraction_identical >= 0.85


@pytest.mark.slow
def test_bridges_are_identical_after_segmentation_at_20_voxels_per_diameter():
    truth, found = _segmented_finney(20, 120)
    for tol in (0.005, 0.02, 0.05):
        agreement = _agreement(truth, found, tol)
        # every true bridge is found with its members and base; at a tolerance near the centre
        # error (tol 0.005 allows a gap of 0.1 voxel here) one spurious bridge may appear
        assert agreement.same_members_and_base == agreement.n_reference
        assert agreement.n_other <= agreement.n_reference + 1
