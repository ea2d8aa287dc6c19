"""Segmentation: recovery of a known packing from synthetic scans, against the truth.

Truth: Finney's measured packing of 176 ball bearings (diameter 2 units, real contacts),
rendered at a given number of voxels per diameter with the reference imaging conditions (blur
of one voxel, noise 8 % of the contrast, slow drift), supersampled partial volume so that
the image model differs from the segmentation's edge model. A second truth is a dense
random polydisperse packing grown here (radii within +-15 %), stored so that the fast tests
do not grow it again.

The scans several tests share are rendered and segmented once per session, by the fixtures
of ``segmentation_fixtures``; the scans are those of ``scans``.
"""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scans import ISSUE_EFFECTS, finney_scan
from scipy.spatial import cKDTree

import bridges as br
from bridges.imaging import (
    Blur,
    Cupping,
    Drift,
    GaussianNoise,
    PartialVolume,
    PoissonNoise,
    Scene,
    Segmentation,
    _occupancy,
    compare,
    pair_scores,
    render,
    segment,
    segment_grains,
)

POLYDISPERSE = Path(__file__).parent / "data" / "dense_polydisperse_packing.npz"


def _relax(centres, radii, side, iterations):
    """Push overlapping pairs apart (a quarter of the overlap each way, all pairs at once),
    inside the walls of the box [0, side]^3; returns the centres and the deepest overlap."""
    worst = np.inf
    for _ in range(iterations):
        pairs = cKDTree(centres).query_pairs(2 * radii.max(), output_type="ndarray")
        delta = centres[pairs[:, 1]] - centres[pairs[:, 0]]
        distance = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        overlap = radii[pairs[:, 0]] + radii[pairs[:, 1]] - distance
        worst = overlap.max(initial=0.0)
        if worst < 1e-4:
            break
        hit = overlap > 0
        push = 0.25 * (overlap[hit] / distance[hit])[:, None] * delta[hit]
        move = np.zeros_like(centres)
        np.add.at(move, pairs[hit, 0], -push)
        np.add.at(move, pairs[hit, 1], push)
        centres = np.clip(centres + move, radii[:, None], side - radii[:, None])
    return centres, worst


def dense_polydisperse_packing(n=150, spread=0.15, seed=1):
    """Random spheres (radii uniform within +-spread) grown in a walled box, relaxing the
    overlaps after each growth step and refining the step until growth jams; then shrunk by
    the last overlap, so that the closest pairs touch. Packing fraction ~0.49 with the walls,
    coordination ~4.4 at 2 % gap."""
    rng = np.random.default_rng(seed)
    shape = 1.0 + spread * rng.uniform(-1.0, 1.0, n)
    side = (np.sum(4 / 3 * np.pi * shape**3) / 0.62) ** (1 / 3)
    centres = rng.uniform(0, side, (n, 3))
    scale, growth = 0.5, 0.02
    while growth > 2e-4:
        trial, worst = _relax(centres, scale * (1 + growth) * shape, side, 300)
        if worst > 2e-3 * scale:
            growth /= 3
            continue
        centres, scale = trial, scale * (1 + growth)
    radii = scale * shape
    pairs = cKDTree(centres).query_pairs(2 * radii.max(), output_type="ndarray")
    distance = np.linalg.norm(centres[pairs[:, 1]] - centres[pairs[:, 0]], axis=1)
    radii *= min(1.0, np.min(distance / (radii[pairs[:, 0]] + radii[pairs[:, 1]])))
    return br.Packing(centres, radii)


@pytest.fixture(scope="module")
def polydisperse():
    """The packing of :func:`dense_polydisperse_packing` (default arguments), as stored."""
    with np.load(POLYDISPERSE) as stored:
        return br.Packing(stored["centres"], stored["radii"])


@pytest.mark.slow
def test_the_stored_polydisperse_packing_is_the_generators(polydisperse):
    grown = dense_polydisperse_packing()
    np.testing.assert_array_equal(grown.centres, polydisperse.centres)
    np.testing.assert_array_equal(grown.radii, polydisperse.radii)


def test_coarse_scan_finds_every_grain_within_the_issue_targets(coarse_scan):
    *_, result = coarse_scan
    score = compare(br.datasets.finney(), result, tol=0.02)
    assert score.recovered == score.n_true == 176  # every grain with its centre inside
    assert score.recovered_interior == score.n_interior > 100
    assert score.extra == 0
    assert score.centre_rms <= 0.08
    assert score.contacts[2] >= 0.9
    assert abs(score.radius_bias) <= 0.05 and score.radius_sd <= 0.05


def test_label_adjacency_over_counts_contacts(coarse_scan):
    *_, result = coarse_scan
    score = compare(br.datasets.finney(), result, tol=0.02)
    assert score.adjacency[1] == 1.0  # it misses nothing...
    assert score.n_adjacent > 1.3 * score.n_true_contacts  # ...but over-counts by > 30 %
    assert score.adjacency[0] < score.contacts[0]


def test_cut_flags_mark_the_grains_the_faces_cut(coarse_scan):
    volume, h, origin, result = coarse_scan
    truth = br.datasets.finney()
    lo = np.asarray(origin) - 0.5 * h
    hi = np.asarray(origin) + (np.array(volume.shape[::-1]) - 0.5) * h
    true_cut = np.any((truth.centres - 1.0 < lo) | (truth.centres + 1.0 > hi), axis=1)
    nearest = np.argmin(np.linalg.norm(result.centres[:, None] - truth.centres[None], axis=2),
                        axis=1)
    assert np.mean(result.cut == true_cut[nearest]) >= 0.97
    assert 20 < result.cut.sum() < len(result)


def test_segmentation_result_is_consistent(coarse_scan):
    volume, *_, result = coarse_scan
    assert isinstance(result, Segmentation) and isinstance(result.packing, br.Packing)
    assert result.labels.shape == volume.shape and result.labels.dtype == np.int32
    assert len(result.label_ids) == len(result) == len(result.cut) == len(result.fitted)
    assert result.fitted.all()
    assert result.blur == pytest.approx(np.sqrt(1.0 + 1 / 12), abs=0.05)  # PSF + voxel box
    pairs = result.label_adjacency()
    assert pairs.shape[1] == 2 and np.all(pairs[:, 0] < pairs[:, 1])
    np.testing.assert_array_equal(result.contacts(tol=0.02), br.contacts(result.packing, tol=0.02))


def test_segment_returns_the_packing_of_segment_grains(pair_scan):
    volume, result = pair_scan
    packing = segment(volume)
    assert isinstance(packing, br.Packing)
    np.testing.assert_allclose(packing.centres, result.centres)
    np.testing.assert_allclose(packing.radii, result.radii)


def test_edge_fit_beats_the_label_centroid(coarse_scan):
    volume, h, origin, result = coarse_scan
    truth = br.datasets.finney()
    quick = segment_grains(volume, h, origin=origin, refine="centroid")
    fitted, centroid = compare(truth, result, tol=0.02), compare(truth, quick, tol=0.02)
    assert centroid.recovered == fitted.recovered
    assert fitted.centre_rms < 0.5 * centroid.centre_rms
    assert abs(fitted.radius_bias) < 0.2 * abs(centroid.radius_bias)
    # The label volumes' radii are too small to touch; calibrating the contact rule on the
    # contact peak of the gaps recovers the contacts.
    assert centroid.contacts[2] < 0.1
    assert quick.contact_offset() > 0.05 and abs(result.contact_offset()) < 0.01
    assert compare(truth, quick, tol=0.02, calibrate=True).contacts[2] > 0.9


def test_physical_units_follow_voxel_size_and_origin(pair_scan):
    volume, in_voxels = pair_scan
    h, origin = 0.2, (1.0, -2.0, 0.5)
    result = segment_grains(volume, h, origin=origin, radius=in_voxels.radius_estimate * h)
    np.testing.assert_allclose(result.centres, np.asarray(origin) + in_voxels.centres * h,
                               atol=1e-6)
    np.testing.assert_allclose(result.radii, in_voxels.radii * h, atol=1e-6)


@pytest.mark.slow  # renders and segments a scan of its own
def test_harder_scene_with_poisson_noise_and_cupping_still_finds_every_grain():
    effects = (PartialVolume("supersampled", 4), Blur(1.0), PoissonNoise(150.0, seed=3),
               Cupping(0.15), Drift(0.1))
    volume, h, origin = finney_scan(10, 48, effects=effects, shift=(0.3, -0.2, 0.4))
    score = compare(br.datasets.finney(), segment_grains(volume, h, origin=origin), tol=0.02)
    assert score.recovered == score.n_true and score.extra == 0
    assert score.centre_rms < 0.1 and score.contacts[2] > 0.9


@pytest.mark.slow  # segments a polydisperse scan of its own
def test_polydisperse_packing_cut_by_every_face(polydisperse):
    truth = polydisperse
    assert br.overlaps(truth).max_depth == 0
    assert br.contact_network(truth, tol=0.02).coordination().mean() > 4
    assert np.ptp(truth.radii) > 0.25 * truth.radii.mean()
    h, size = 2 * truth.radii.mean() / 10, 48
    origin = tuple(truth.centres.mean(axis=0) - (size - 1) / 2 * h)
    scene = Scene(voxel_size=h, shape=(size,) * 3, origin=origin, effects=ISSUE_EFFECTS)
    result = segment_grains(render(truth, scene), h, origin=origin)
    score = compare(truth, result, tol=0.02)
    assert result.cut.sum() > 50  # the scan is cut inside the packing on every side
    assert score.recovered == score.n_true and score.extra == 0
    assert score.centre_rms <= 0.08 and score.contacts[2] >= 0.9
    assert abs(score.radius_bias) <= 0.03 and score.radius_sd <= 0.03


@pytest.mark.slow
@pytest.mark.parametrize("shift", [(0.0, 0.0, 0.0), (0.37, -0.21, 0.13)])
def test_fine_scan_meets_the_issue_targets(shift):
    volume, h, origin = finney_scan(20, 120, shift=shift)
    score = compare(br.datasets.finney(), segment_grains(volume, h, origin=origin), tol=0.02)
    assert score.recovered_interior == score.n_interior > 140
    assert score.extra == 0
    assert score.centre_rms <= 0.05
    assert score.contacts[2] >= 0.97
    assert abs(score.radius_bias) <= 0.02


@pytest.mark.slow
def test_coarse_scan_at_an_other_offset_finds_every_grain():
    volume, h, origin = finney_scan(10, 64, shift=(0.5, 0.25, -0.3))
    score = compare(br.datasets.finney(), segment_grains(volume, h, origin=origin), tol=0.02)
    assert score.recovered == score.n_true and score.extra == 0
    assert score.centre_rms <= 0.08 and score.contacts[2] >= 0.9


@pytest.mark.slow
def test_crop_with_no_void_margin_meets_the_coarse_targets():
    """A scan cut inside the packing, as real scans are: every face cuts grains, and caps
    whose distance-map peak merged into a neighbour's basin must be found from the fit's
    residual, or they bias their neighbours."""
    volume, h, origin = finney_scan(10, 48)
    score = compare(br.datasets.finney(), segment_grains(volume, h, origin=origin), tol=0.02)
    assert score.recovered == score.n_true and score.extra == 0
    assert score.centre_rms <= 0.08 and score.contacts[2] >= 0.9


def test_isolated_sphere_is_recovered_to_a_hundredth_of_a_voxel():
    grain = br.Packing([[0.31, -0.17, 0.08]], 5.0)
    scene = Scene(voxel_size=1.0, shape=(24, 24, 24), origin=(-11.5, -11.5, -11.5),
                  effects=[PartialVolume("exact"), Blur(1.0)])
    result = segment_grains(render(grain, scene), 1.0, origin=scene.origin)
    assert len(result) == 1 and not result.cut[0]
    np.testing.assert_allclose(result.centres[0], grain.centres[0], atol=0.01)
    assert result.radii[0] == pytest.approx(5.0, abs=0.01)


def test_touching_pair_is_split_and_found_in_contact():
    pair = br.Packing([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]], 5.0)
    scene = Scene(voxel_size=1.0, effects=[Blur(1.0), GaussianNoise(0.05, seed=2)])
    origin, _ = scene.grid(pair.centres, pair.radii)
    result = segment_grains(render(pair, scene), 1.0, origin=origin)
    assert len(result) == 2
    np.testing.assert_array_equal(result.contacts(tol=0.02), [[0, 1]])


# ----------------------------------------------------------------------- the edge model


def test_ball_profile_derivatives_match_finite_differences():
    rho = np.linspace(3.0, 7.0, 41)
    value, d_rho, d_radius, d_sigma = _occupancy.ball_profile_derivatives(rho, 5.0, 1.1)
    np.testing.assert_allclose(value, _occupancy.ball_profile(rho, 5.0, 1.1))
    step = 1e-6
    for derivative, shifted in [
        (d_rho, lambda e: _occupancy.ball_profile(rho + e, 5.0, 1.1)),
        (d_radius, lambda e: _occupancy.ball_profile(rho, 5.0 + e, 1.1)),
        (d_sigma, lambda e: _occupancy.ball_profile(rho, 5.0, 1.1 + e)),
    ]:
        numeric = (shifted(step) - shifted(-step)) / (2 * step)
        np.testing.assert_allclose(derivative, numeric, atol=1e-7)


def test_ball_profile_is_the_blurred_ball():
    """Against a numerically blurred exact partial-volume ball (variance 1/12 of the voxel box
    added to the blur's)."""
    from scipy import ndimage

    radius, sigma = 6.0, 1.5
    scene = Scene(voxel_size=1.0, shape=(33, 33, 33), origin=(-16.0, -16.0, -16.0),
                  effects=[PartialVolume("exact")])
    blurred = ndimage.gaussian_filter(
        render(br.Packing([[0.0, 0.0, 0.0]], radius), scene).astype(np.float64), sigma)
    k = np.arange(33) - 16.0
    rho = np.sqrt(k[:, None, None] ** 2 + k[None, :, None] ** 2 + k[None, None, :] ** 2)
    near = np.abs(rho - radius) < 3
    model = _occupancy.ball_profile(rho[near], radius, np.sqrt(sigma**2 + 1 / 12))
    assert np.abs(model - blurred[near]).max() < 0.01


# ------------------------------------------------------------------------ bad input


@pytest.mark.parametrize("volume, message", [
    (np.zeros((10, 10)), "3-D"),
    (np.zeros((0, 10, 10)), "at least 3"),
    (np.ones((8, 8, 8)), "constant"),
    (np.where(np.eye(8, dtype=bool)[None].repeat(8, 0), np.nan, 1.0), "NaN"),
    (np.full((8, 8, 8), np.inf), "NaN or infinite"),
    (np.zeros((8, 8, 8), dtype=complex), "real numbers"),
    (np.zeros((8, 8, 8), dtype=bool), "real numbers"),
    (np.full((8, 8, 8), "a"), "real numbers"),
])
def test_bad_volumes_are_refused(volume, message):
    with pytest.raises(ValueError, match=message):
        segment(volume)


@pytest.mark.parametrize("options, message", [
    (dict(voxel_size=0.0), "voxel_size"),
    (dict(radius=-1.0), "radius"),
    (dict(origin=(0.0, 1.0)), "origin"),
    (dict(denoise="wiener"), "denoise"),
    (dict(markers="random"), "markers"),
    (dict(refine="spline"), "refine"),
    (dict(background="cubic"), "background"),
    (dict(sweeps=0), "sweeps"),
    (dict(blur=0.0), "blur"),
    (dict(marker_depth=float("nan")), "marker_depth"),
    (dict(min_distance=-2.0), "min_distance"),
])
def test_bad_options_are_refused(options, message):
    volume = np.zeros((12, 12, 12))
    volume[3:9, 3:9, 3:9] = 1.0
    with pytest.raises(ValueError, match=message):
        segment(volume, **options)


def test_integer_volumes_are_segmented_like_float_ones():
    pair = br.Packing([[0.0, 0.0, 0.0], [10.4, 0.0, 0.0]], 5.0)
    scene = Scene(voxel_size=1.0, grain_value=40000.0, void_value=1000.0,
                  effects=[Blur(1.0), GaussianNoise(0.03, seed=5)])
    volume = render(pair, scene)
    as_int = segment(np.clip(np.round(volume), 0, 65535).astype(np.uint16))
    as_float = segment(volume)
    np.testing.assert_allclose(as_int.centres, as_float.centres, atol=0.01)


def test_pair_scores():
    truth = np.array([[0, 1], [1, 2], [2, 3]])
    assert pair_scores(truth, np.array([[1, 0], [2, 3], [0, 3]])) == pytest.approx(
        (2 / 3, 2 / 3, 2 / 3))
    assert pair_scores(truth, np.zeros((0, 2), dtype=int)) == (1.0, 0.0, 0.0)


# ---------------------------------------------------------------- kernel and regression


def test_tabulated_normal_is_within_2e_10_of_erf_and_exp():
    """The edge fit's interpolated normal distribution and density, across the table, at its
    nodes, and beyond its span (0, 1 and 0)."""
    import math

    from bridges.imaging import _occupancy

    t = np.concatenate([np.linspace(-12.0, 12.0, 240_001), _occupancy.NORMAL_NODES])
    cdf, pdf = _occupancy.tabulated_normal(t)
    exact_cdf = np.array([0.5 * math.erfc(-x / math.sqrt(2.0)) for x in t])
    exact_pdf = np.exp(-0.5 * t * t) / math.sqrt(2.0 * math.pi)
    assert np.abs(cdf - exact_cdf).max() < 2e-10 and np.abs(pdf - exact_pdf).max() < 2e-10
    assert np.all(np.diff(cdf[:240_001]) > -1e-15)  # a distribution still, to rounding


def test_normal_equations_kernel_matches_its_numpy_reference(rng):
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _fit_kernels

    points = rng.uniform(0.0, 12.0, (300, 3))
    centre = np.array([6.1, 5.9, 6.2])
    params = np.array([*centre, 4.3, 1.1, 0.9, 0.05, 0.01, -0.02, 0.03, 0.02, -0.01, 0.04])
    values = rng.random(300)
    others = rng.random(300) * 0.3
    local = (points - centre) / 4.3
    weights = rng.uniform(0.0, 1.0, len(points))
    kernel = _fit_kernels.normal_equations(points, values, others, local, weights, params, 0.3)
    reference = imaging_reference.normal_equations(points, values, others, local, weights,
                                                   params, 0.3)
    for got, expected in zip(kernel, reference, strict=True):
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("fix_sigma, with_prior", [(True, False), (False, False), (True, True)])
def test_fit_sphere_kernel_matches_its_reference(rng, fix_sigma, with_prior):
    """One noisy blurred grain, fitted from an offset start: the kernel's and the reference's
    Levenberg-Marquardt loops end at the same parameters, near the truth."""
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _fit_kernels, _occupancy

    truth = np.array([10.2, 9.7, 10.1])
    image_shape, radius, sigma = (21, 21, 21), 6.0, 0.9
    slices, (dz, dy, dx) = _occupancy.voxel_box(truth, radius + 5.0, image_shape)
    rho = np.sqrt(dz[:, None, None] ** 2 + dy[None, :, None] ** 2 + dx[None, None, :] ** 2)
    image = np.zeros(image_shape, dtype=np.float32)
    image[slices] = 0.2 + 0.7 * _occupancy.blurred_ball(rho, radius, sigma)
    image += rng.normal(0.0, 0.03, image_shape).astype(np.float32)
    start = truth + np.array([0.4, -0.3, 0.2])
    slices, (dz, dy, dx) = _occupancy.voxel_box(start, radius + 4.0, image_shape)
    corner = np.array([axis.start for axis in slices])
    points, values, local, weights = _fit_kernels.shell_points(image, corner, dz, dy, dx, start,
                                                               radius, 4.0, 1, 1.0)
    others = np.zeros(len(values))
    params = np.array([*start, radius * 0.95, 1.0, 0.6, 0.25, *np.zeros(6)])
    free = np.ones(13, dtype=bool)
    free[_fit_kernels.SIGMA] = not fix_sigma
    prior, stiffness = (6.3, 2.0) if with_prior else (0.0, 0.0)
    arguments = (points, values, others, local, weights, params, free, 0.3 * 0.7, prior,
                 stiffness, radius, 1e-6)
    kernel, solved = _fit_kernels.fit_sphere(*arguments)
    reference, reference_solved = imaging_reference.fit_sphere(*arguments)
    assert solved and reference_solved
    np.testing.assert_allclose(kernel, reference, rtol=1e-9, atol=1e-9)
    assert np.abs(kernel[:3] - truth).max() < 0.05
    assert kernel[_fit_kernels.SIGMA] == 1.0 if fix_sigma else abs(kernel[4] - sigma) < 0.1
    np.testing.assert_array_equal(params[:3], start)  # the start is not changed in place


def test_fit_sphere_of_degenerate_points_fails_cleanly():
    """All points in one place: a singular system; the loops (compiled, uncompiled and the
    reference) say so and return the start."""
    from bridges._engine import uncompiled
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _fit_kernels

    points = np.full((60, 3), 3.0)
    params = np.array([3.0, 3.0, 3.0, 2.0, 1.0, 1.0, 0.0, *np.zeros(6)])
    free = np.ones(13, dtype=bool)
    arguments = (points, np.ones(60), np.zeros(60), np.zeros((60, 3)), np.ones(60), params,
                 free, 0.3, 0.0, 0.0, 2.0, 1e-4)
    for fit in (_fit_kernels.fit_sphere, uncompiled(_fit_kernels).fit_sphere,
                imaging_reference.fit_sphere):
        result, solved = fit(*arguments)
        assert not solved
        np.testing.assert_array_equal(result, params)


def test_shell_points_kernel_matches_its_numpy_reference(rng):
    """A box cut by the image's faces, float32 grey levels read as float64, in C order."""
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _fit_kernels, _occupancy

    image = rng.random((20, 18, 16)).astype(np.float32)
    centre, radius, shell = np.array([3.3, 9.1, 15.6]), 6.2, 2.4
    slices, (dz, dy, dx) = _occupancy.voxel_box(centre, radius + shell, image.shape)
    corner = np.array([axis.start for axis in slices])
    counts = []
    for stride in (1, 2):
        kernel = _fit_kernels.shell_points(image, corner, dz, dy, dx, centre, radius, shell,
                                           stride, 1.0)
        reference = imaging_reference.shell_points(image, corner, dz, dy, dx, centre, radius,
                                                   shell, stride, 1.0)
        for got, expected in zip(kernel, reference, strict=True):
            np.testing.assert_allclose(got, expected, rtol=1e-15, atol=1e-15)
        counts.append(len(reference[1]))
        points, _, local, weights = kernel
        np.testing.assert_allclose(local * radius + centre, points, atol=1e-12)
        # the taper: from 0 at the shell's faces to the stride a voxel inside them
        depth = shell - np.abs(np.linalg.norm(local, axis=1) * radius - radius)
        np.testing.assert_allclose(weights, stride * np.minimum(depth, 1.0), atol=1e-12)
        assert weights.max() == stride and weights.min() < 0.5 * stride
    # the checkerboard holds half the shell, no two of its voxels face to face
    assert counts[0] > 100 and abs(counts[1] - counts[0] / 2) < 0.05 * counts[0]
    offsets = np.round(kernel[0] - kernel[0][0]).astype(int)
    assert np.all(offsets.sum(axis=1) % 2 == 0)


def test_add_blurred_ball_kernel_matches_its_numpy_reference():
    """Two overlapping balls, one cut by the image's faces, added into one model."""
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _fit_kernels, _occupancy

    models = [np.zeros((20, 22, 24), dtype=np.float32) for _ in range(2)]
    for centre, radius, sigma in (([8.3, 9.6, 10.1], 5.2, 0.8), ([2.0, 15.5, 12.0], 4.0, 1.3)):
        centre = np.array(centre)
        slices, (dz, dy, dx) = _occupancy.voxel_box(centre, radius + 6 * sigma, (20, 22, 24))
        corner = np.array([axis.start for axis in slices])
        for add, model in zip((_fit_kernels.add_blurred_ball, imaging_reference.add_blurred_ball),
                              models, strict=True):
            add(model, corner, dz, dy, dx, radius, sigma)
    np.testing.assert_allclose(models[0], models[1], rtol=0, atol=1e-6)
    assert models[0].max() > 1.0 and (models[0] == 0).any()  # an overlap, and void


def test_neighbour_occupancy_kernel_matches_its_numpy_reference(rng):
    """Points inside, across the edges of and outside three overlapping blurred balls."""
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _fit_kernels

    centres = np.array([[6.0, 7.0, 8.0], [12.5, 7.5, 8.0], [10.0, 14.0, 9.0]])
    points = np.vstack([rng.uniform(0.0, 20.0, (2000, 3)), centres])
    radii, sigmas = np.array([4.3, 5.0, 3.1]), np.array([0.5, 0.3, 0.3])
    kernel = _fit_kernels.neighbour_occupancy(points, centres, radii, sigmas)
    reference = imaging_reference.neighbour_occupancy(points, centres, radii, sigmas)
    assert np.any(reference == 0) and np.any(reference == 1) and np.any(reference > 1)
    np.testing.assert_allclose(kernel, reference, rtol=1e-12, atol=1e-14)
    assert _fit_kernels.neighbour_occupancy(points, centres[:0], radii[:0], sigmas[:0]).sum() == 0


@pytest.mark.parametrize("shape, levels", [((9, 11, 13), None), ((12, 12, 12), 4),
                                           ((1, 20, 7), 3), ((5, 1, 1), None)])
def test_reconstruction_kernel_matches_its_reference(rng, shape, levels):
    """Random grey levels, and few levels (plateaus, where the propagation queue works)."""
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _morphology_kernels

    mask = rng.random(shape).astype(np.float32)
    if levels:
        mask = np.floor(mask * levels).astype(np.float32)
    seed = np.minimum(mask, rng.random(shape).astype(np.float32) * mask.max() * 0.7)
    for seed_, mask_ in ((seed, mask), (-mask, -seed)):  # by dilation, and by erosion
        expected = imaging_reference.reconstruct_dilation(seed_, mask_, 1)
        for scan_pairs in (1, 2, 3):  # the same image, whatever the scans before the queue
            np.testing.assert_array_equal(
                _morphology_kernels.reconstruct_dilation(seed_, mask_, scan_pairs), expected)


@pytest.mark.parametrize("shape", [(9, 11, 13), (1, 1, 17), (17, 1, 1), (1, 19, 1), (2, 2, 2),
                                   (30, 4, 25)])
@pytest.mark.parametrize("fraction", [0.02, 0.5, 0.97])
def test_distance_kernel_is_scipys_to_the_bit(rng, shape, fraction):
    """Sparse, half and nearly full grain phases, lines and a tiny cube: the kernel's distances
    are scipy's exactly (integer squared distances, one rounding: the square root)."""
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _morphology_kernels

    binary = rng.random(shape) < fraction
    binary.flat[rng.integers(binary.size)] = False  # at least one void voxel
    np.testing.assert_array_equal(_morphology_kernels.distance_to_void(binary),
                                  imaging_reference.distance_to_void(binary))


def test_distance_without_void_is_the_references():
    """No void voxel: the distance is undefined, the kernel is not asked; both engines give the
    reference's (scipy's) values, the same whichever engine is named."""
    from scipy import ndimage

    from bridges.imaging._markers import distance_to_void

    full = np.ones((4, 5, 6), dtype=bool)
    for engine in ("numba", "python"):
        np.testing.assert_array_equal(distance_to_void(full, engine),
                                      ndimage.distance_transform_edt(full))
    assert not distance_to_void(~full).any()


@pytest.mark.parametrize("depth", [0.5, 1.0, 2.0, 3.5, 100.0])
def test_h_maxima_are_scikit_images(rng, depth):
    """A distance map with plateaus and close maxima, and noise: the same voxels whichever
    engine reconstructs (and none when the depth exceeds the range)."""
    from scipy import ndimage
    from skimage import morphology

    from bridges.imaging._markers import h_maxima

    grains = rng.random((24, 26, 22)) < 0.55
    distance = ndimage.distance_transform_edt(ndimage.binary_opening(grains)).astype(np.float32)
    noisy = distance + rng.normal(0.0, 0.2, distance.shape).astype(np.float32)
    for image in (distance, noisy):
        expected = morphology.h_maxima(image, depth).astype(bool)
        for engine in ("numba", "python"):
            np.testing.assert_array_equal(h_maxima(image, depth, engine), expected)
    assert h_maxima(distance, 1.0).any() and not h_maxima(distance, 100.0).any()


def _touching_balls(rng, shape=(18, 20, 22), count=9):
    """The distance map of overlapping random balls (necks between them: ridge lines), with
    half-voxel ties, and one marker per ball centre."""
    from scipy import ndimage

    z, y, x = np.indices(shape)
    centres = rng.uniform(3, np.array(shape) - 3, (count, 3))
    inside = np.zeros(shape, dtype=bool)
    for c in centres:
        inside |= (z - c[0]) ** 2 + (y - c[1]) ** 2 + (x - c[2]) ** 2 < rng.uniform(9, 20)
    distance = np.round(2 * ndimage.distance_transform_edt(inside)) / 2
    markers = np.zeros(shape, dtype=np.int32)
    for label, c in enumerate(np.round(centres).astype(int), start=1):
        markers[tuple(c)] = label if inside[tuple(c)] else 0
    return (-distance).astype(np.float32), markers, inside


@pytest.mark.parametrize("seed", range(4))
def test_watershed_kernel_matches_its_reference(seed):
    """Same labels and ridges; no two different labels touch across a face; every grain voxel
    is labelled or a ridge voxel beside two labels."""
    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _morphology_kernels

    image, markers, mask = _touching_balls(np.random.default_rng(seed))
    labels = _morphology_kernels.watershed(image, markers, mask)
    np.testing.assert_array_equal(labels, imaging_reference.watershed(image, markers, mask))
    ridge = mask & (labels == 0)
    assert ridge.any() and set(np.unique(labels[mask])) - {0} == set(np.unique(markers)) - {0}
    padded = np.pad(labels, 1)
    around = [np.roll(padded, shift, axis)[1:-1, 1:-1, 1:-1] for axis in range(3)
              for shift in (-1, 1)]
    for other in around:
        assert not np.any((labels > 0) & (other > 0) & (labels != other))
    distinct = [len(set(values) - {0}) for values in np.stack(around, axis=-1)[ridge]]
    assert min(distinct) >= 2
    assert np.all(labels[~mask & (markers == 0)] == 0)


def test_label_moments_kernel_matches_its_reference_and_scipy(rng):
    """Counts, clipped grey sums and centroids per label, as scipy.ndimage computes them."""
    from scipy import ndimage

    from bridges._reference import imaging as imaging_reference
    from bridges.imaging import _morphology_kernels

    labels = rng.integers(0, 6, (7, 9, 11)).astype(np.int32)
    values = rng.uniform(-0.3, 1.3, labels.shape).astype(np.float32)
    sums = _morphology_kernels.label_moments(values, labels)
    np.testing.assert_array_equal(sums, imaging_reference.label_moments(values, labels))
    ids = np.arange(1, 6)
    weight = np.clip(values, 0.0, 1.0)
    np.testing.assert_array_equal(sums[ids, 0], ndimage.sum_labels(np.ones_like(labels),
                                                                    labels, ids))
    np.testing.assert_array_equal(sums[ids, 1], ndimage.sum_labels(weight, labels, ids))
    np.testing.assert_array_equal(sums[ids, 2:] / sums[ids, 1:2],
                                  np.array(ndimage.center_of_mass(weight, labels, ids)))
    assert _morphology_kernels.label_moments(values, np.zeros_like(labels)).shape == (1, 5)


def test_watershed_kernel_edge_cases():
    """No markers: nothing labelled; one marker fills its connected part of the mask only."""
    from bridges.imaging import _morphology_kernels

    mask = np.zeros((4, 5, 6), dtype=bool)
    mask[:, :2] = mask[:, 3:] = True
    image = np.zeros(mask.shape, dtype=np.float32)
    markers = np.zeros(mask.shape, dtype=np.int32)
    assert not _morphology_kernels.watershed(image, markers, mask).any()
    markers[0, 0, 0] = 7
    labels = _morphology_kernels.watershed(image, markers, mask)
    assert np.all(labels[:, :2] == 7) and not labels[:, 2:].any()


def test_the_kernels_and_the_references_give_the_same_segmentation(pair_scan,
                                                                    imaging_references):
    volume, with_kernel = pair_scan
    with_reference = segment_grains(volume)
    np.testing.assert_allclose(with_reference.centres, with_kernel.centres, atol=1e-9)
    np.testing.assert_allclose(with_reference.radii, with_kernel.radii, atol=1e-9)


def test_the_python_engine_gives_the_same_labels_and_first_spheres(pair_scan):
    """The kernels uncompiled (engine="python") and compiled: the same distance map, labels
    and first spheres, to the bit (the edge fit: the slow test below)."""
    from bridges.imaging._markers import distance_map, label_spheres, watershed_labels

    volume, _ = pair_scan
    binary = volume > 0.5
    results = {}
    for engine in ("numba", "python"):
        distance = distance_map(binary, engine)
        labels, radius = watershed_labels(binary, "h-maxima", None, None, None, engine,
                                          distance=distance)
        results[engine] = (distance, labels, *label_spheres(volume, labels, radius, engine))
    for compiled, uncompiled in zip(results["numba"], results["python"], strict=True):
        np.testing.assert_array_equal(compiled, uncompiled)


@pytest.mark.slow
def test_the_python_engine_gives_the_same_segmentation(pair_scan):
    """The kernels uncompiled (40 s here, most of it the edge fit's normal equations)."""
    volume, with_kernel = pair_scan
    uncompiled = segment_grains(volume, engine="python")
    np.testing.assert_allclose(uncompiled.centres, with_kernel.centres, atol=1e-9)
    np.testing.assert_allclose(uncompiled.radii, with_kernel.radii, atol=1e-9)


@pytest.mark.parametrize("engine, error", [("cuda", ValueError), ("Numba", ValueError),
                                           (None, TypeError), (1, TypeError)])
def test_unknown_engines_are_refused(pair_scan, engine, error):
    volume, _ = pair_scan
    with pytest.raises(error, match="engine"):
        segment(volume, engine=engine)


def test_coarse_scan_regression(coarse_scan, data_regression, num_regression):
    *_, result = coarse_scan
    score = compare(br.datasets.finney(), result, tol=0.02)
    data_regression.check({"found": score.n_found, "recovered": score.recovered,
                           "contacts": score.n_found_contacts, "adjacent": score.n_adjacent,
                           "cut": int(result.cut.sum())})
    num_regression.check({"centre_rms": [score.centre_rms], "radius_bias": [score.radius_bias],
                          "blur": [result.blur]}, default_tolerance=dict(atol=1e-6, rtol=1e-6))


@pytest.mark.slow  # renders and segments fifteen scans
@given(offset=st.tuples(*[st.floats(-0.5, 0.5)] * 3), radius=st.floats(4.0, 8.0),
       sigma=st.floats(0.6, 1.6))
@settings(max_examples=15)
def test_any_isolated_sphere_is_recovered(offset, radius, sigma):
    grain = br.Packing([offset], radius)
    scene = Scene(voxel_size=1.0, shape=(26, 26, 26), origin=(-12.5, -12.5, -12.5),
                  effects=[PartialVolume("supersampled", 6), Blur(sigma)])
    result = segment_grains(render(grain, scene), 1.0, origin=scene.origin)
    assert len(result) == 1
    np.testing.assert_allclose(result.centres[0], grain.centres[0], atol=0.02)
    assert result.radii[0] == pytest.approx(radius, abs=0.03)
    # The edge width is the model's, a Gaussian standing for the discrete blur of the voxel
    # box: near the PSF plus the box's variance for wide blurs, below it for narrow ones.
    assert 0.9 * sigma < result.blur < np.hypot(sigma, np.sqrt(1 / 12)) + 0.05
