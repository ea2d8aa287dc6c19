"""Scenes and rendering: the grid convention, partial volume, locality, and each effect applied
exactly when listed."""

import itertools

import numpy as np
import pytest

import bridges as br
from bridges.imaging import (
    EFFECTS,
    Blur,
    Cupping,
    Drift,
    GaussianNoise,
    PartialVolume,
    PoissonNoise,
    Rings,
    Scene,
    _occupancy,
    occupancy,
    render,
    render_to,
)

ONE = br.Packing([[0.3, -0.2, 0.1]], 1.0)
# One instance of every post-processing effect, seeded, strong enough to be seen.
POST_EFFECTS = [Blur(1.0), GaussianNoise(0.08, seed=1), PoissonNoise(100.0, seed=2),
                Drift(0.2), Cupping(0.2), Rings(0.1, seed=3)]


def small_scene(*effects, **kwargs):
    return Scene(voxel_size=0.2, effects=effects, **kwargs)


def test_voxel_k_j_i_sits_at_origin_plus_i_j_k_times_voxel_size():
    grain = br.Packing([[1.0, 2.0, 3.0]], 0.6)
    scene = Scene(voxel_size=0.5, shape=(10, 8, 6), origin=(0.0, 0.0, 0.0))
    volume = render(grain, scene)
    assert volume.dtype == np.float32 and volume.shape == (10, 8, 6)
    # The grain centre (1, 2, 3) is voxel (i, j, k) = (2, 4, 6), i.e. volume[6, 4, 2].
    assert np.unravel_index(np.argmax(volume), volume.shape) == (6, 4, 2)
    assert volume[6, 4, 2] == 1.0


def test_default_grid_holds_every_grain_with_padding():
    scene = Scene(voxel_size=0.1, padding=2.0)
    origin, shape = scene.grid(ONE.centres, ONE.radii)
    np.testing.assert_allclose(origin, ONE.centres[0] - 1.0 - 0.2)
    assert shape == (25, 25, 25)
    volume = render(ONE, scene)
    assert volume[0].max() == 0 and volume[-1].max() == 0 and volume.max() == 1


def test_a_scene_without_effects_is_the_ideal_partial_volume_image():
    scene = small_scene()
    volume = render(ONE, scene)
    np.testing.assert_array_equal(volume, occupancy(ONE, scene))
    assert volume.min() == 0 and volume.max() == 1
    assert np.any((volume > 0) & (volume < 1))  # partial voxels at the surface
    assert volume.sum() * 0.2**3 == pytest.approx(4 / 3 * np.pi, rel=2e-3)


def test_grey_levels_follow_grain_and_void_values():
    volume = render(ONE, small_scene(grain_value=3.0, void_value=1.0))
    fraction = occupancy(ONE, small_scene())
    np.testing.assert_allclose(volume, 1.0 + 2.0 * fraction, atol=1e-6)


@pytest.mark.parametrize("radius", [2.0, 4.3, 7.6])
def test_exact_partial_volume_sums_to_the_sphere_volume(radius):
    centre = np.array([20.21, 19.63, 20.05])
    _, grid = _occupancy.voxel_box(centre, radius, (40, 40, 40))
    fraction = _occupancy.exact_fraction(grid, radius)
    assert fraction.sum() == pytest.approx(4 / 3 * np.pi * radius**3, rel=1e-9)
    assert fraction.min() >= 0 and fraction.max() <= 1


def test_supersampling_converges_to_the_exact_partial_volume():
    centre, radius = np.array([10.3, 10.1, 9.7]), 4.6
    _, grid = _occupancy.voxel_box(centre, radius, (21, 21, 21))
    exact = _occupancy.exact_fraction(grid, radius)
    errors = [np.sqrt(np.mean((_occupancy.supersampled_fraction(grid, radius, n) - exact) ** 2))
              for n in (2, 4, 8, 16)]
    assert all(b < a for a, b in itertools.pairwise(errors))
    assert errors[-1] < 0.01
    analytic = _occupancy.analytic_fraction(grid, radius)
    # The tangent-slab approximation: exact volume, per-voxel errors of a few per cent.
    assert analytic.sum() == pytest.approx(exact.sum(), rel=2e-3)
    assert np.abs(analytic - exact).max() < 0.1


def test_rendering_touches_only_each_grain_s_bounding_box(monkeypatch):
    sizes = []
    original = _occupancy.analytic_fraction

    def spy(grid, radius):
        sizes.append(np.prod([len(axis) for axis in grid]))
        return original(grid, radius)

    monkeypatch.setattr(_occupancy, "analytic_fraction", spy)
    centres = [[1.0, 1.0, 1.0], [3.0, 1.0, 1.0], [30.0, 1.0, 1.0]]  # the last one is outside
    scene = Scene(voxel_size=0.1, shape=(20, 20, 41), origin=(0.0, 0.0, 0.0))
    render(br.Packing(centres, 1.0), scene)
    assert len(sizes) == 2  # a grain that misses the volume costs nothing
    assert max(sizes) <= 23**3  # (2 r / h + 3)^3, far below the 16 400-voxel volume x grains


def test_touching_and_overlapping_grains_never_exceed_one():
    pair = br.Packing([[0.0, 0.0, 0.0], [1.5, 0.0, 0.0]], 1.0)  # overlap 0.5
    for method in ("analytic", "supersampled", "exact"):
        volume = occupancy(pair, small_scene(PartialVolume(method)))
        assert volume.max() == pytest.approx(1.0)


def test_disjoint_grains_sharing_a_voxel_add_their_fractions():
    pair = br.Packing([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]], 1.0)  # touching at x = 1
    scene = Scene(voxel_size=0.2, origin=(-1.4, -1.4, -1.4), shape=(15, 15, 25),
                  effects=[PartialVolume("exact")])
    both = occupancy(pair, scene)
    assert both.sum() * 0.2**3 == pytest.approx(2 * 4 / 3 * np.pi, rel=1e-6)


# ------------------------------------------------------------------ each effect when listed


def test_every_effect_kind_is_covered_here():
    assert {type(e) for e in POST_EFFECTS} | {PartialVolume} == set(EFFECTS.values())


@pytest.mark.parametrize("effect", POST_EFFECTS, ids=lambda e: e.kind)
def test_an_effect_changes_the_image_only_when_listed(effect):
    plain = render(ONE, small_scene())
    with_it = render(ONE, small_scene(effect))
    assert not np.allclose(with_it, plain)
    others = [e for e in POST_EFFECTS if type(e) is not type(effect)]
    np.testing.assert_array_equal(render(ONE, small_scene(*others)),
                                  render(ONE, small_scene(*others)))
    assert with_it.dtype == np.float32 and with_it.shape == plain.shape


@pytest.mark.parametrize("listed", [[], [0], [3, 1], [5, 0, 2], [4, 2, 1, 0, 5, 3]])
def test_only_listed_effects_run_in_the_listed_order(monkeypatch, listed):
    calls = []
    for effect_class in {type(e) for e in POST_EFFECTS}:
        original = effect_class.apply

        def spy(self, volume, scene, original=original):
            calls.append(self.kind)
            return original(self, volume, scene)

        monkeypatch.setattr(effect_class, "apply", spy)
    effects = [POST_EFFECTS[i] for i in listed]
    render(ONE, small_scene(*effects))
    assert calls == [e.kind for e in effects]


def test_partial_volume_models_differ_and_default_to_analytic():
    images = {m: render(ONE, small_scene(PartialVolume(m))) for m in
              ("analytic", "supersampled", "exact")}
    np.testing.assert_array_equal(images["analytic"], render(ONE, small_scene()))
    assert not np.array_equal(images["analytic"], images["exact"])
    assert np.abs(images["supersampled"] - images["exact"]).max() < 0.1


def test_blur_keeps_the_grey_level_sum():
    plain = render(ONE, small_scene(padding=8))
    blurred = render(ONE, small_scene(Blur(1.5), padding=8))
    assert blurred.sum() == pytest.approx(plain.sum(), rel=1e-4)
    assert blurred.max() < plain.max()


def test_gaussian_noise_has_the_requested_level_and_follows_its_seed():
    scene = small_scene(GaussianNoise(0.05, seed=7), grain_value=2.0, void_value=0.0)
    noisy = render(ONE, scene)
    noise = noisy - render(ONE, small_scene(grain_value=2.0))
    assert noise.std() == pytest.approx(0.05 * 2.0, rel=0.05)
    assert abs(noise.mean()) < 0.01
    np.testing.assert_array_equal(noisy, render(ONE, scene))
    other = render(ONE, small_scene(GaussianNoise(0.05, seed=8), grain_value=2.0))
    assert not np.array_equal(noisy, other)
    generator = render(ONE, small_scene(GaussianNoise(0.05, seed=np.random.default_rng(7)),
                                        grain_value=2.0))
    assert generator.shape == noisy.shape


def test_poisson_noise_is_unbiased_with_variance_level_over_photons():
    scene = Scene(voxel_size=0.2, shape=(20, 20, 20), origin=(-2.0, -2.0, -2.0),
                  effects=[PoissonNoise(50.0, seed=3)])
    big = br.Packing([[0.0, 0.0, 0.0]], 10.0)  # fills the volume: every voxel is grain
    volume = render(big, scene)
    assert volume.mean() == pytest.approx(1.0, abs=0.01)
    assert volume.var() == pytest.approx(1.0 / 50.0, rel=0.1)


def test_drift_is_a_ramp_of_the_given_amplitude_along_its_axis():
    empty = br.Packing(np.zeros((0, 3)), np.zeros(0))
    scene = Scene(voxel_size=1.0, shape=(11, 4, 5), origin=(0.0, 0.0, 0.0),
                  effects=[Drift(0.3, axis="z")])
    volume = render(empty, scene)
    np.testing.assert_allclose(volume[:, 0, 0], np.linspace(-0.15, 0.15, 11), atol=1e-6)
    assert np.ptp(volume[3]) == 0  # constant within a slice


def test_cupping_darkens_grains_near_the_rotation_axis():
    full = br.Packing([[0.0, 0.0, 0.0]], 100.0)
    scene = Scene(voxel_size=1.0, shape=(3, 21, 21), origin=(-10.0, -10.0, -1.0),
                  effects=[Cupping(0.2)])
    volume = render(full, scene)
    assert volume[1, 10, 10] == pytest.approx(0.8, abs=1e-6)
    assert volume[1, 0, 0] == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_array_equal(volume[0], volume[2])


def test_rings_are_the_same_on_every_slice_and_centred_on_the_axis():
    empty = br.Packing(np.zeros((0, 3)), np.zeros(0))
    scene = Scene(voxel_size=1.0, shape=(4, 31, 31), origin=(0.0, 0.0, 0.0),
                  effects=[Rings(0.1, count=5, seed=4)])
    volume = render(empty, scene)
    np.testing.assert_array_equal(volume[0], volume[3])
    np.testing.assert_allclose(volume[1], volume[1].T, atol=1e-6)  # symmetric about the axis
    np.testing.assert_allclose(volume[1], volume[1][::-1, ::-1], atol=1e-6)
    assert np.abs(volume).max() > 0.01


# ------------------------------------------------------------------------ validation, TOML


@pytest.mark.parametrize("kwargs, message", [
    (dict(voxel_size=0.0), "voxel_size"),
    (dict(voxel_size=float("nan")), "voxel_size"),
    (dict(voxel_size=0.1, shape=(4, 4)), "shape"),
    (dict(voxel_size=0.1, shape=(4, 0, 4)), "shape"),
    (dict(voxel_size=0.1, origin=(0.0, 1.0)), "origin"),
    (dict(voxel_size=0.1, grain_value=1.0, void_value=1.0), "differ"),
    (dict(voxel_size=0.1, effects=["blur"]), "not an imaging effect"),
    (dict(voxel_size=0.1, effects=[Blur(), PartialVolume()]), "first"),
])
def test_bad_scenes_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Scene(**kwargs)


@pytest.mark.parametrize("make, message, error", [
    (lambda: Blur(-1.0), "sigma", ValueError),
    (lambda: Blur("wide"), "sigma", TypeError),
    (lambda: GaussianNoise(0.1, seed=-3), "seed", ValueError),
    (lambda: GaussianNoise(0.1, seed="x"), "seed", TypeError),
    (lambda: PartialVolume("cubic"), "method", ValueError),
    (lambda: PartialVolume("supersampled", 0), "samples", ValueError),
    (lambda: PartialVolume("supersampled", 2.5), "samples", ValueError),
    (lambda: Drift(0.1, axis="w"), "axis", ValueError),
    (lambda: Cupping(1.5), "cupping", ValueError),
    (lambda: Rings(0.1, count=0), "count", ValueError),
    (lambda: PoissonNoise(0.0), "photons", ValueError),
])
def test_bad_effects_are_refused(make, message, error):
    with pytest.raises(error, match=message):
        make()


def test_render_refuses_what_is_not_a_packing_and_a_scene():
    with pytest.raises(ValueError, match="Packing"):
        render(np.zeros((1, 3)), small_scene())
    with pytest.raises(ValueError, match="Scene"):
        render(ONE, {"voxel_size": 0.1})


def test_scene_from_toml_keeps_the_effects_in_order(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text("""
voxel_size = 0.1
shape = [30, 20, 10]
origin = [-1.0, -1.0, -1.5]
[[effects]]
kind = "partial_volume"
method = "supersampled"
samples = 3
[[effects]]
kind = "blur"
sigma = 1.0
[[effects]]
kind = "gaussian_noise"
sigma = 0.08
seed = 1
[[effects]]
kind = "drift"
amplitude = 0.05
axis = "x"
""")
    scene = Scene.from_toml(path)
    assert scene.effects == (PartialVolume("supersampled", 3), Blur(1.0),
                             GaussianNoise(0.08, seed=1), Drift(0.05, axis="x"))
    assert scene.shape == (30, 20, 10) and scene.origin == (-1.0, -1.0, -1.5)
    assert render(ONE, scene).shape == (30, 20, 10)


@pytest.mark.parametrize("text, message", [
    ("voxel = 0.1", "unknown scene keys"),
    ("shape = [3, 3, 3]", "voxel_size"),
    ('voxel_size = 0.1\n[[effects]]\nkind = "sharpen"', "kind must be one of"),
    ('voxel_size = 0.1\n[[effects]]\nkind = "blur"\nradius = 2', "unknown keys"),
    ("voxel_size = ", "not valid TOML"),
])
def test_bad_scene_files_are_refused(tmp_path, text, message):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        Scene.from_toml(path)


# ------------------------------------------------------------------ slab by slab


def test_rendering_slab_by_slab_into_a_file_gives_the_same_voxels(tmp_path):
    finney = br.datasets.finney()
    # coarse voxels: the one-slice slabs re-render their halo for every slice
    scene = Scene(voxel_size=0.4, effects=[PartialVolume("supersampled", 2), *POST_EFFECTS])
    whole = render(finney, scene)
    slice_bytes = 16 * whole.shape[1] * whole.shape[2]
    halo = 2 * Blur(1.0).halo
    for depth in (1, 7, whole.shape[0] - 1):  # slabs of one slice, a few, all but one
        found = render_to(tmp_path / "scan.npy", finney, scene,
                          memory_limit=(depth + halo) * slice_bytes)
        assert isinstance(found, np.memmap)
        np.testing.assert_array_equal(found, whole)


def test_slab_rendering_refuses_what_it_cannot_reproduce(tmp_path):
    finney = br.datasets.finney()
    noise_first = Scene(voxel_size=0.25, effects=[GaussianNoise(0.08, seed=1), Blur(1.0)])
    with pytest.raises(ValueError, match="noise before a blur"):
        render_to(tmp_path / "scan.npy", finney, noise_first, memory_limit="1MB")
    with pytest.raises(ValueError, match="cannot hold one slice"):
        render_to(tmp_path / "scan.npy", finney, small_scene(Blur(1.0)), memory_limit=1000)
    with pytest.raises(ValueError, match=r"writes \.npy files"):
        render_to(tmp_path / "scan.tif", finney, small_scene())
    assert not (tmp_path / "scan.npy").exists()
