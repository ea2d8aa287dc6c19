"""Real tomograms' field of view, contrast and voxels: ``mask``, ``grains`` and
``voxel_size`` of :func:`bridges.segment_grains`, whole-volume, block-wise and through
``bridges segment``.

The scans are the coarse Finney scan of :mod:`scans` (10 voxels per diameter, 56^3) with
the outside of a cylinder about the z axis set constant or to noise, as a reconstruction
leaves it, and the same scan with its contrast inverted.
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import bridges as br
from bridges.cli import main
from bridges.imaging import compare, segment_grains
from bridges.imaging._field_of_view import Cylinder, find_cylinder

# The field of view of the tests' scans: a cylinder of this radius (voxels) about the
# scan's axis.
FIELD_RADIUS = 22.0


def _axis_distance(centres, origin, h, shape):
    """Distance (voxels) of the centres (length units) from the scan's z axis."""
    voxels = (np.asarray(centres) - origin) / h
    middle = (np.array(shape[1:][::-1]) - 1) / 2
    return np.hypot(voxels[:, 0] - middle[0], voxels[:, 1] - middle[1])


def _outside(shape):
    jj, ii = np.indices(shape[1:])
    middle = (np.array(shape[1:]) - 1) / 2
    return (ii - middle[1]) ** 2 + (jj - middle[0]) ** 2 > FIELD_RADIUS**2


# the noisy outside repeats every case of the constant one at twice the cost: slow tier
@pytest.fixture(scope="module", params=["constant", pytest.param("noise", marks=pytest.mark.slow)])
def cylinder_scan(request, coarse_scan):
    """The coarse scan with the outside of the cylinder constant (below the void) or
    noise about the void level: (volume, h, origin, full-scan result)."""
    volume, h, origin, full = coarse_scan
    cropped = volume.copy()
    outside = _outside(volume.shape)
    if request.param == "constant":
        cropped[:, outside] = -0.4
    else:
        noise = np.random.default_rng(1).normal(0.0, 0.1, (volume.shape[0], outside.sum()))
        cropped[:, outside] = noise
    return cropped, h, origin, full


@pytest.fixture(scope="module")
def masked(cylinder_scan):
    """The cylinder scan segmented with ``mask="cylinder"``, whole-volume (several tests read
    it)."""
    volume, h, origin, _ = cylinder_scan
    return segment_grains(volume, h, origin=origin, mask="cylinder")


def test_the_cylinder_is_found_from_the_scan(cylinder_scan):
    volume, *_ = cylinder_scan
    found = find_cylinder(volume)
    middle = (volume.shape[1] - 1) / 2
    assert found.x == pytest.approx(middle, abs=0.1)
    assert found.y == pytest.approx(middle, abs=0.1)
    # the disc of the columns found, shrunk by a voxel
    assert found.radius == pytest.approx(FIELD_RADIUS - 1, abs=0.5)


@pytest.mark.parametrize("volume", [
    np.random.default_rng(2).normal(size=(20, 24, 24)),   # every column alike
    np.zeros((2, 24, 24)) + np.arange(24.0),             # too short
])
def test_a_scan_without_a_cylinder_is_refused(volume):
    with pytest.raises(ValueError, match="cylinder"):
        find_cylinder(volume)


def test_a_masked_scan_finds_no_grain_outside_and_the_inner_ones_as_the_full_scan(
        cylinder_scan, masked):
    volume, h, origin, full = cylinder_scan
    rho = _axis_distance(masked.centres, origin, h, volume.shape)
    radii = masked.radii / h
    assert np.all(rho - radii < FIELD_RADIUS)  # every grain has a part in the field of view
    # ...and is cut when it reaches out of it
    assert np.all(masked.cut[rho + radii > FIELD_RADIUS + 1])
    # Grains whose surface lies half a diameter inside the field of view, as in the full scan
    # (their neighbours' fits, cut by the field of view, move them by a few hundredths).
    full_rho = _axis_distance(full.centres, origin, h, volume.shape)
    inner = (full_rho + 2 * full.radii / h < FIELD_RADIUS) & ~full.cut
    assert inner.sum() > 20
    distance, index = cKDTree(masked.centres).query(full.centres[inner])
    assert distance.max() / h < 0.05
    np.testing.assert_allclose(masked.radii[index] / h, full.radii[inner] / h, atol=0.05)
    assert not masked.cut[index].any()
    # and at the full scan's accuracy against the truth
    truth = cKDTree(br.datasets.finney().centres)
    masked_error = truth.query(masked.centres[index])[0] / h
    full_error = truth.query(full.centres[inner])[0] / h
    assert np.sqrt(np.mean(masked_error**2)) < 1.2 * np.sqrt(np.mean(full_error**2)) + 0.005


@pytest.mark.slow  # eight blocks of the 56^3 scan, ~20 s; block-wise and mask: fast apart
def test_block_wise_masked_segmentation_is_the_whole_volumes(cylinder_scan, masked):
    volume, h, origin, _ = cylinder_scan
    whole = masked
    blocks = segment_grains(volume, h, origin=origin, mask="cylinder", _block_shape=(28,) * 3,
                            executor=br.ensemble.SerialExecutor(), progress=False)
    assert len(blocks) == len(whole)
    distance, index = cKDTree(whole.centres).query(blocks.centres)
    assert sorted(index) == list(range(len(whole)))
    uncut = ~whole.cut[index]
    assert np.median(distance[uncut]) / h < 0.01
    np.testing.assert_array_equal(blocks.cut, whole.cut[index])


@pytest.mark.slow  # a second masked segmentation, by the array
def test_a_boolean_mask_is_the_cylinders(cylinder_scan, masked):
    volume, h, origin, _ = cylinder_scan
    region = find_cylinder(volume)
    by_array = segment_grains(volume, h, origin=origin, mask=region.inside())
    by_name = masked
    np.testing.assert_array_equal(by_array.centres, by_name.centres)
    np.testing.assert_array_equal(by_array.cut, by_name.cut)


@pytest.mark.slow  # a whole segmentation of the 56^3 scan to find it unchanged
def test_a_mask_that_holds_every_voxel_changes_nothing(coarse_scan):
    volume, h, origin, full = coarse_scan
    found = segment_grains(volume, h, origin=origin, mask=np.ones(volume.shape, dtype=bool))
    np.testing.assert_array_equal(found.centres, full.centres)


@pytest.mark.parametrize("mask, error, message", [
    (np.ones((4, 4, 4), dtype=bool), ValueError, "shape"),
    (np.zeros((12, 12, 12), dtype=bool), ValueError, "holds no voxel"),
    (np.ones((12, 12, 12)), ValueError, "boolean"),
    ("circle", ValueError, "cylinder"),
    ([True], TypeError, "boolean array"),
])
def test_bad_masks_are_refused(mask, error, message):
    volume = np.zeros((12, 12, 12))
    volume[3:9, 3:9, 3:9] = 1.0
    with pytest.raises(error, match=message):
        br.segment(volume, mask=mask)


def test_a_cylinders_binned_field_of_view_holds_whole_cells_only():
    region = Cylinder(x=10.3, y=9.1, radius=7.2, shape=(9, 20, 21))
    inside = region.inside()
    binned = region.binned(2)
    assert binned.shape == (4, 10, 10)
    cells = inside[:8, :20, :20].reshape(4, 2, 10, 2, 10, 2).all(axis=(1, 3, 5))
    np.testing.assert_array_equal(binned, cells)
    np.testing.assert_array_equal(region.inside((3, 5, 6), (2, 4, 5)), inside[3:5, 5:9, 6:11])


# ------------------------------------------------------------------------ contrast
@pytest.mark.slow  # a whole segmentation; dark grains through the command line: fast tier
def test_dark_grains_are_segmented_as_bright_ones(coarse_scan):
    volume, h, origin, bright = coarse_scan
    dark = volume.max() + volume.min() - volume
    found = segment_grains(dark, h, origin=origin, grains="dark")
    truth = br.datasets.finney()
    found_score, bright_score = compare(truth, found, tol=0.02), compare(truth, bright, tol=0.02)
    assert found_score.recovered == bright_score.recovered == 176
    assert found_score.extra == 0
    assert found_score.centre_rms == pytest.approx(bright_score.centre_rms, abs=1e-4)
    assert found_score.radius_bias == pytest.approx(bright_score.radius_bias, abs=1e-4)
    assert found_score.contacts == bright_score.contacts


@pytest.mark.slow  # a whole segmentation of the inverted 56^3 scan for its warning
def test_dark_grains_segmented_as_bright_warn_naming_grains_dark(coarse_scan):
    volume, h, origin, _ = coarse_scan
    with pytest.warns(UserWarning, match="grains='dark'"):
        segment_grains(volume.max() + volume.min() - volume, h, origin=origin)


def test_unknown_grains_are_refused():
    with pytest.raises(ValueError, match="grains"):
        br.segment(np.eye(8)[None].repeat(8, 0), grains="grey")


# ------------------------------------------------------------------------ voxel size
@pytest.mark.slow  # a whole segmentation of the 56^3 scan to find it unchanged
def test_three_equal_voxel_edges_are_one(coarse_scan):
    volume, h, origin, full = coarse_scan
    found = br.segment(volume, (h, h, h), origin=origin)
    np.testing.assert_array_equal(found.centres, full.centres)


@pytest.mark.parametrize("voxel_size, message", [
    ((0.2, 0.1, 0.1), "anisotropic.*resample"),
    ((0.1, 0.1), "three"),
    ("thin", "number or three"),
    ((0.1, -0.1, 0.1), "positive"),
])
def test_anisotropic_or_bad_voxel_sizes_are_refused(voxel_size, message):
    volume = np.zeros((12, 12, 12))
    volume[3:9, 3:9, 3:9] = 1.0
    with pytest.raises(ValueError, match=message):
        br.segment(volume, voxel_size)


# ------------------------------------------------------------------------ command line
def test_the_command_line_takes_a_cylinder_and_dark_grains(cylinder_scan, masked, tmp_path,
                                                           capsys):
    volume, h, origin, _ = cylinder_scan
    np.save(tmp_path / "scan.npy", volume.max() + volume.min() - volume)
    arguments = ["segment", str(tmp_path / "scan.npy"), "--voxel-size", str(h), "--origin",
                 *map(str, origin), "--mask", "cylinder", "--grains", "dark", "--quiet"]
    assert main([*arguments, "-o", str(tmp_path / "found.csv")]) == 0
    assert "cut by the volume's faces or the mask" in capsys.readouterr().out
    expected = masked
    found = br.load(tmp_path / "found.csv")
    assert len(found) == len(expected)
    assert cKDTree(expected.centres).query(found.centres)[0].max() < 1e-3 * h
    np.save(tmp_path / "mask.npy", np.ones(3))
    assert main([*arguments[:-5], "--mask", str(tmp_path / "mask.npy"), "-o",
                 str(tmp_path / "again.csv")]) == 2
    assert "boolean array of the scan's shape" in capsys.readouterr().err
    assert not (tmp_path / "again.csv").exists()
