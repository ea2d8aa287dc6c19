"""Block-wise segmentation: grains on block faces, edges and corners found once, the same as
the whole-volume segmentation, whichever executor runs the blocks and whatever holds the scan.

The scan (fixture ``block_scan``) is 40^3 voxels cut into eight block cores of 20^3; the
overlaps reach across the scan, so every block sees every grain and the block-wise spheres
must be the whole-volume ones to rounding, which isolates the keeping of each grain once.
How far they differ where the overlaps do not reach across is measured by
``benchmarks/bench_blocks.py``.
"""

import concurrent.futures as cf

import numpy as np
import pytest
from scans import shaken_scan
from scipy.spatial import cKDTree
from segmentation_fixtures import BLOCK_CORE

import bridges as br
from bridges.cli import main
from bridges.ensemble import SerialExecutor
from bridges.imaging import _blocks, read_volume, segment_grains
from bridges.imaging._pipeline import Options, run_stages

CORES = (BLOCK_CORE,) * 3


@pytest.fixture(scope="module")
def block_wise(block_scan):
    volume, _ = block_scan
    return segment_grains(volume, _block_shape=CORES, executor=SerialExecutor(),
                          progress=False)


def _matches(expected, found):
    """Index of the nearest expected grain of each found one, and the distance (voxels)."""
    distance, index = cKDTree(expected.centres).query(found.centres)
    return index, distance


def test_grains_on_block_faces_edges_and_corners_are_found_once(block_scan, block_wise):
    _, whole = block_scan
    assert len(whole) == 27
    index, _ = _matches(whole, block_wise)
    assert sorted(index) == list(range(27))  # none lost, none twice
    # the fixture puts grains on both sides of every face between the cores
    sides = block_wise.centres >= BLOCK_CORE - 0.5
    on_face = np.abs(block_wise.centres - (BLOCK_CORE - 0.5)) < 0.5
    assert sides[on_face].any() and not sides[on_face].all()
    assert np.sum(on_face.all(axis=1)) == 1  # the grain at the corner of all eight cores
    np.testing.assert_allclose(block_wise.centres, whole.centres[index], atol=1e-3)
    np.testing.assert_allclose(block_wise.radii, whole.radii[index], atol=1e-3)
    np.testing.assert_array_equal(block_wise.cut, whole.cut[index])
    assert block_wise.blur == pytest.approx(whole.blur, abs=1e-3)


def test_block_wise_labels_name_each_grain_by_its_index(block_scan, block_wise):
    _, whole = block_scan
    np.testing.assert_array_equal(block_wise.label_ids, np.arange(1, 28))
    index, _ = _matches(whole, block_wise)
    # the same voxels as the whole-volume labels, renamed
    for grain, label in zip(index, block_wise.label_ids, strict=True):
        np.testing.assert_array_equal(block_wise.labels == label,
                                      whole.labels == whole.label_ids[grain])
    assert len(block_wise.label_adjacency()) == len(whole.label_adjacency())


@pytest.mark.slow  # two worker interpreters; the command line's --workers 2: fast tier
def test_a_process_pool_on_a_memory_mapped_npy_gives_the_same_grains(block_scan, block_wise,
                                                                      tmp_path):
    volume, _ = block_scan
    np.save(tmp_path / "scan.npy", volume)
    mapped = read_volume(tmp_path / "scan.npy")
    assert isinstance(mapped, np.memmap)
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        found = br.segment(mapped, 1.0, _block_shape=CORES, executor=pool, progress=False)
    np.testing.assert_array_equal(found.centres, block_wise.centres)
    np.testing.assert_array_equal(found.radii, block_wise.radii)


def test_a_cap_cut_by_the_scans_face_is_fitted_whatever_sphere_it_starts_from():
    """The failure mode behind block-wise and whole-volume results 9.5 voxels apart
    (benchmarks/bench_blocks.py, 200^3): a cap cut by the scan's face starts from its label's
    small sphere, and its fit was refused when it moved further than 3/4 of that sphere's
    radius, so it was kept or dropped by the path its fit had taken (a block's few sweeps, or
    the whole volume's). Its steps are now bounded by the radius prior's scale: from its
    label's sphere and from the truth it ends fitted, at the same sphere."""
    from bridges.imaging import _fit_kernels
    from bridges.imaging._edge_fit import EdgeFit
    from bridges.imaging._grey import normalise
    from bridges.imaging._markers import label_spheres, watershed_labels

    cap = [17.5, -4.5, 17.5]  # 2.5 voxels of it inside the scan
    truth = br.Packing([[10.0, 11.0, 10.0], [25.0, 11.0, 10.0], [10.0, 11.0, 25.0],
                        [25.0, 11.0, 25.0], cap], 7.0)
    scene = br.Scene(voxel_size=1.0, shape=(36, 28, 36), origin=(0.0, 0.0, 0.0),
                     effects=[br.imaging.Blur(1.0), br.imaging.GaussianNoise(0.05, seed=3)])
    volume = br.render(truth, scene)
    options = Options()
    _, void, contrast, normalised, binary = normalise(volume, options.denoise,
                                                      options.background)
    labels, radius = watershed_labels(binary, options.markers, None, None, None)
    ids, centres, radii = label_spheres(normalised, labels, radius)
    k = int(np.argmin(centres[:, 1]))
    assert radii[k] < 0.5 * 7.0 and centres[k, 1] > 0  # the label's sphere: small, inside

    def fit_from(centre, radius):
        start_centres, start_radii = centres.copy(), radii.copy()
        start_centres[k], start_radii[k] = centre, radius
        fit = EdgeFit(volume, void, contrast, labels.copy(), ids, start_centres, start_radii,
                      1.0, "prior", _fit_kernels)
        fit.run(normalised, estimate_blur=True, sweeps=options.sweeps)
        return fit

    from_label, from_truth = fit_from(centres[k], radii[k]), fit_from(cap, 7.0)
    assert from_label.fitted.all() and from_truth.fitted.all()
    np.testing.assert_allclose(from_label.centres, from_truth.centres, atol=1e-3)
    np.testing.assert_allclose(from_label.radii, from_truth.radii, atol=1e-3)
    assert np.linalg.norm(from_label.centres[k] - cap) < 1.0


def test_a_memory_limit_below_one_grain_and_its_window_is_refused(block_scan):
    volume, _ = block_scan
    with pytest.raises(ValueError, match="cannot hold one grain and its fit window"):
        br.segment(volume, 1.0, 4.5, memory_limit="2MB", progress=False)
    # beyond the interpreter's own memory (the blocks run in this process)
    beyond = _blocks._PROCESS_BYTES
    with pytest.raises(ValueError, match="cannot hold one grain and its fit window"):
        br.segment(volume, 1.0, 4.5, memory_limit=beyond + 2 * 10**6, executor=SerialExecutor(),
                   progress=False)
    with pytest.raises(ValueError, match="too small to set the grey levels"):
        br.segment(volume, 1.0, memory_limit=beyond + 1000, executor=SerialExecutor(),
                   progress=False)


@pytest.mark.parametrize("text, expected", [
    ("8GB", 8e9), ("8G", 8e9), ("512MiB", 512 * 2**20), ("1.5 kb", 1500), (2**20, 2**20),
])
def test_memory_limits_are_read_in_bytes(text, expected):
    assert _blocks.memory_bytes(text) == expected


@pytest.mark.parametrize("limit, error", [
    ("8 parsecs", ValueError), ("-1GB", ValueError), (0, ValueError), (True, TypeError),
    ([8], TypeError),
])
def test_bad_memory_limits_are_refused(limit, error):
    with pytest.raises(error, match="memory_limit"):
        _blocks.memory_bytes(limit)


def test_an_experiment_size_scan_is_planned_within_the_limit():
    shape, limit, workers = (720, 720, 720), _blocks.memory_bytes("8GB"), 2
    width = _blocks.overlap(14.5, 1.0)
    core = _blocks.core_shape(_blocks.block_share(limit, workers), width, shape)
    blocks = _blocks.with_overlap(_blocks.plan(shape, core), width, shape)
    extents = np.array([np.subtract(b.stop, b.start) for b in blocks])
    # the blocks' arrays and the processes' own memory (this one and the workers)
    arrays = np.prod(extents, axis=1).max() * _blocks.BLOCK_BYTES_PER_VOXEL * workers
    assert arrays + (workers + 1) * _blocks._PROCESS_BYTES <= limit
    # the cores tile the scan
    cores = sum(np.prod(np.subtract(b.core_stop, b.core_start)) for b in blocks)
    assert cores == np.prod(shape)


@pytest.mark.slow  # the stages on the whole 56^3 scan again, ~4 s
def test_grey_levels_of_a_binned_copy_give_the_scans_spheres(coarse_scan):
    """A scan too large for the limit takes its levels from a copy binned by 2 (here forced):
    the edge fit's local offset and contrast absorb the difference."""
    volume, _, _, whole = coarse_scan
    limit = volume.size * _blocks.BYTES_PER_VOXEL // 8
    constants = _blocks.scan_constants(volume, Options(), None, limit)
    levels, radius = constants.levels, constants.radius
    assert radius == whole.radius_estimate  # the scan is its own central window
    found = run_stages(volume, Options(), radius, levels)
    distance, index = cKDTree((whole.centres - whole.origin) / whole.voxel_size).query(
        found.centres)
    assert sorted(index) == list(range(len(whole)))
    assert distance.max() < 5e-3
    np.testing.assert_allclose(found.radii, whole.radii[index] / whole.voxel_size, atol=5e-3)


@pytest.mark.slow  # a whole segmentation of a 64 x 66 x 70 scan
def test_the_scan_constants_are_the_whole_volumes_and_the_central_windows(coarse_scan):
    """Block-wise, the grey levels of a scan that fits the limit are the whole-volume
    segmentation's own (on the same binned copy); the expected radius and the edge width are
    those the stages find on the central window, which the whole volume takes as well."""
    from bridges.imaging import _grey

    volume = coarse_scan[0]
    big = np.zeros((64, 66, 70), dtype=np.float32)
    big[:volume.shape[0], :volume.shape[1], :volume.shape[2]] = volume
    assert _grey.level_binning(big.shape) == 2
    options = Options()
    constants = _blocks.scan_constants(big, options, None, 10**10)
    _, void, _, _, _ = _grey.normalise(big, options.denoise, options.background)
    np.testing.assert_array_equal(
        constants.levels.fields_at(_grey.binned_axes(big.shape, big.shape))[0], void)
    window = _blocks.central_window(big.shape, constants.radius, 10**10)
    assert window.stop != big.shape  # the window is not the whole scan
    inside = window.read(big)
    found = run_stages(inside, options, levels=constants.levels, corner=window.start,
                       constants_only=True)
    assert (constants.radius, constants.blur) == (found.radius, found.blur)
    assert constants.grain_radius == np.median(found.radii[found.fitted])
    whole = segment_grains(big, progress=False)
    assert (whole.radius_estimate, whole.blur) == (constants.radius, constants.blur)


def test_the_command_line_takes_memory_and_workers(block_scan, tmp_path, capsys):
    volume, whole = block_scan
    np.save(tmp_path / "scan.npy", volume)
    assert main(["segment", str(tmp_path / "scan.npy"), "--voxel-size", "1", "--memory", "8G",
                 "--workers", "2", "-o", str(tmp_path / "found.csv")]) == 0
    assert "27 grains" in capsys.readouterr().out
    np.testing.assert_allclose(br.load(tmp_path / "found.csv").centres, whole.centres,
                               atol=1e-6)
    # 40^3 voxels need 6.4 MB whole, and so does any block of them (the overlaps reach across)
    assert main(["segment", str(tmp_path / "scan.npy"), "--voxel-size", "1", "--memory", "5MB",
                 "--workers", "1", "-o", str(tmp_path / "again.csv")]) == 2
    assert "cannot hold one grain and its fit window" in capsys.readouterr().err
    assert not (tmp_path / "again.csv").exists()


# Grains whose centre lies this many radii inside every face of the scan are its interior:
# the memory limit must not change them beyond 1e-3 voxel.
_INTERIOR_RADII = 3


def _assert_block_wise_is_whole(whole, block_wise, shape):
    """Every grain found once both ways, the constants the same numbers, and the spheres of
    the scan's interior the same to 1e-3 voxel (centres and radii). Returns the interior
    grains' centres (x, y, z, voxels)."""
    assert (block_wise.blur, block_wise.radius_estimate) == (whole.blur, whole.radius_estimate)
    a = (whole.centres - whole.origin) / whole.voxel_size
    b = (block_wise.centres - block_wise.origin) / block_wise.voxel_size
    _, index = cKDTree(b).query(a)
    assert len(block_wise) == len(whole) and len(set(index)) == len(whole)
    r = whole.radii / whole.voxel_size
    reach = _INTERIOR_RADII * r[:, None]
    interior = np.all((a - reach > -0.5) & (a + reach < np.array(shape[::-1]) - 0.5), axis=1)
    np.testing.assert_allclose(b[index][interior], a[interior], rtol=0, atol=1e-3)
    np.testing.assert_allclose(block_wise.radii[index][interior] / whole.voxel_size,
                               r[interior], rtol=0, atol=1e-3)
    return a[interior]


@pytest.mark.slow  # a shaken scan segmented whole and in two blocks, ~15 s; the block seams
def test_block_wise_is_the_whole_volume_across_block_seams():  # of block_scan: fast tier
    """The memory limit does not change a grain: cut into two blocks whose overlaps do not
    reach across the scan (cores of 44 voxels along x), every grain of its interior, those on
    the seam included, is the whole-volume segmentation's to 1e-3 voxel
    (1.2e-4 at most here)."""
    volume, h, origin = shaken_scan(11, box=(8.0, 5.0, 5.0), corner=(0.0, 0.0, 3.0))
    whole = segment_grains(volume, h, origin=origin, progress=False)
    core = (volume.shape[0], volume.shape[1], volume.shape[2] // 2)
    width = _blocks.overlap(np.median(whole.radii) / h, whole.blur)
    assert core[2] + width < volume.shape[2]  # each block sees but a part of the scan
    block_wise = segment_grains(volume, h, origin=origin, _block_shape=core,
                                executor=SerialExecutor(), progress=False)
    interior = _assert_block_wise_is_whole(whole, block_wise, volume.shape)
    assert len(interior) >= 20
    seam = np.abs(interior[:, 0] - (core[2] - 0.5))  # voxels from the face between the cores
    assert np.sum(seam < np.median(whole.radii) / h) >= 3


@pytest.mark.slow
def test_block_wise_is_the_whole_volume_on_a_scan_of_ten_million_voxels():
    """As above on 11 Mvox (6500 grains at 13 voxels per diameter), within a memory limit
    that cuts it into blocks of at most 3.5 Mvox (cores and overlaps)."""
    volume, h, origin = shaken_scan(13, box=(20.0, 20.0, 13.0), corner=(0.0, 0.0, 0.5),
                                    tiles=(2, 2))
    assert volume.size >= 10**7
    whole = segment_grains(volume, h, origin=origin, progress=False, _keep_labels=False)
    block_wise = segment_grains(volume, h, origin=origin, memory_limit="700MB",
                                executor=SerialExecutor(), progress=False, _keep_labels=False)
    assert len(_assert_block_wise_is_whole(whole, block_wise, volume.shape)) >= 0.3 * len(whole)
