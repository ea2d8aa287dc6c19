"""bridges.imaging.segmentation_stages: the images of the segmentation steps."""

import numpy as np
import pytest

import bridges as br
from bridges.imaging import Blur, GaussianNoise, Scene, segmentation_stages

VOXEL = 0.1


@pytest.fixture(scope="module")
def scan():
    centres = [[0.0, 0.0, 0.0], [1.0, 0.05, 0.0], [0.5, 0.85, 0.1], [0.4, 0.3, 0.85]]
    truth = br.Packing(centres, 0.5)
    scene = Scene(voxel_size=VOXEL, effects=[Blur(1.0), GaussianNoise(0.05, seed=3)])
    origin, _ = scene.grid(truth.centres, truth.radii)
    return truth, br.render(truth, scene), origin


def test_stages_have_the_scan_shape_and_their_types(scan):
    truth, volume, origin = scan
    stages = segmentation_stages(volume, VOXEL, origin=origin)
    for name, kind in [("raw", "f"), ("denoised", "f"), ("normalised", "f"),
                       ("binary", "b"), ("distance", "f"), ("markers", "i"),
                       ("labels", "i"), ("ridges", "b")]:
        image = getattr(stages, name)
        assert image.shape == volume.shape, name
        assert image.dtype.kind == kind, name
    assert stages.raw.dtype == np.float32 and stages.labels.dtype == np.int32
    # ridge lines lie in the grain phase, between labels
    assert stages.ridges.any()
    assert not np.any(stages.ridges & ~stages.binary)
    assert not np.any(stages.ridges & (stages.labels > 0))
    assert np.all(stages.distance[~stages.binary] == 0)
    # one marker per grain, near its centre
    assert len(stages.marker_centres) == int(stages.markers.max()) == len(truth)
    distances = np.linalg.norm(stages.marker_centres[:, None] - truth.centres[None], axis=2)
    assert np.all(distances.min(axis=1) < 0.1)


def test_stage_labels_are_those_segment_grains_uses(scan):
    _, volume, origin = scan
    for options in ({}, {"denoise": "median", "markers": "peaks"}):
        stages = segmentation_stages(volume, VOXEL, origin=origin, **options)
        # refine="centroid" stops at the watershed labels (the fit may add labels)
        found = br.segment_grains(volume, VOXEL, origin=origin, refine="centroid", **options)
        np.testing.assert_array_equal(stages.labels, found.labels)
        assert stages.radius_estimate == pytest.approx(found.radius_estimate)


def test_stages_refuse_bad_input(scan):
    _, volume, _ = scan
    with pytest.raises(ValueError, match="3-D"):
        segmentation_stages(volume[0], VOXEL)
    with pytest.raises(ValueError, match="denoise"):
        segmentation_stages(volume, VOXEL, denoise="wiener")
    with pytest.raises(ValueError, match="voxel_size"):
        segmentation_stages(volume, -1.0)
    with pytest.raises(ValueError, match="origin"):
        segmentation_stages(volume, VOXEL, origin=(0.0, 0.0))
