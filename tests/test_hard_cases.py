"""Hard cases, each listed with its outcome in docs/guide.md ("Hard cases").

Marginal and degenerate geometry, bridges that span the periodic box, Eq. 1 at the ends of
its range, fits on samples too small to fit, units, a million grains, and volumes with
(almost) nothing in them.
"""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import bridges as br
from bridges import fits, stats
from bridges.datasets import jittered_fcc


def _rotation_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotation(rng):
    """A random proper rotation (QR of a Gaussian matrix, signs fixed)."""
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


# ------------------------------------------------------ contacts at the tolerance boundary
def test_gap_exactly_at_tol_is_not_a_contact():
    # 1.25 and 0.25 are exact in binary: the gap equals tol * (r_i + r_j) to the last bit,
    # and the strict inequality of the contact rule leaves the pair out.
    pair = br.Packing([[0.0, 0.0, 5.0], [1.25, 0.0, 5.0]], 0.5)
    assert len(br.contacts(pair, tol=0.25)) == 0
    assert len(br.contacts(pair, tol=np.nextafter(0.25, 1.0))) == 1


@pytest.mark.parametrize("side", [-1, 1])
def test_gap_near_tol_survives_noise_and_rotation(rng, side):
    # Pairs 1e-12 (relative) inside or outside the boundary keep their verdict under
    # rotation and 1e-15 noise: round-off is three orders of magnitude smaller.
    tol = 0.01
    distance = 1.0 + tol * (1.0 + side * 1e-12)
    for _ in range(20):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        a = rng.uniform(-10, 10, size=3) + 20.0
        centres = np.array([a, a + distance * direction]) @ _rotation(rng).T
        centres += rng.normal(scale=1e-15, size=centres.shape)
        found = len(br.contacts(br.Packing(centres, 0.5), tol=tol))
        assert found == (1 if side < 0 else 0)


# ----------------------------------------------------------- degenerate, marginal triplets
def _square_seat(noise=0.0, angle=0.0, rng=None):
    """A grain seated on four fixed grains at the corners of a square: its centre projects
    onto the diagonal of every triangle of three corners, so every triplet is marginal
    (smallest multiplier 0)."""
    h = np.sqrt(0.5)
    centres = np.array([[0, 0, h + 0.5], [0.5, 0.5, 0.5], [-0.5, 0.5, 0.5],
                        [-0.5, -0.5, 0.5], [0.5, -0.5, 0.5]]) @ _rotation_z(angle).T
    if noise:
        centres = centres + rng.normal(scale=noise, size=centres.shape)
    return br.Packing(centres + np.array([5.0, 5.0, 0.0]), 0.5, floor=0.0,
                      fixed=[False, True, True, True, True])


def test_marginal_triplets_are_kept_and_counted(rng):
    details = br.support_details(_square_seat(), tol=1e-6)
    assert details.n_stabilising[0] == 4  # all four triangles pass within eps_lam
    assert details.n_marginal == 1
    chosen = details.triplets[0].tolist()
    # Under 1e-15 noise and rotation about the vertical the grain stays supported by a
    # marginal triplet (which of the tied four may change: they are equivalent).
    for k in range(10):
        seat = _square_seat(noise=1e-15, angle=0.3 * k, rng=rng)
        moved = br.support_details(seat, tol=1e-6)
        assert moved.triplets[0].min() >= 1 and moved.n_marginal == 1
    # the geometric tie-break among equals: the supports furthest towards -x (grains 2
    # and 3), then towards -y (grain 4), whatever their numbers
    assert chosen == [2, 3, 4]


def test_coplanar_contact_normals_give_no_support():
    # A grain between three grains at its own height: the normals are horizontal, the
    # triplet degenerate (det = 0), skipped, and the grain unsupported.
    ring = [[np.cos(t), np.sin(t), 0.0] for t in (0.0, 2 * np.pi / 3, 4 * np.pi / 3)]
    centres = np.array([[0.0, 0.0, 0.0], *ring]) + np.array([5.0, 5.0, 3.0])
    p = br.Packing(centres, 0.5, floor=0.0, fixed=[False, True, True, True])
    details = br.support_details(p, tol=1e-6)
    assert details.n_stabilising[0] == 0
    assert details.triplets[0].tolist() == [br.NO_SUPPORT] * 3


# ------------------------------------------------------------- bridges spanning the box
def _zigzag(members, box_members, drop=()):
    """A zig-zag chain of grains along x, each held by its two chain neighbours and one fixed
    grain below and outside it; the box holds ``box_members`` chain positions, so with
    ``box_members == members`` the chain closes on itself through the periodic boundary."""
    step, half_width, height = 0.8, 0.3, 1.5
    chain, base = [], []
    for i in range(members):
        side = 1 if i % 2 == 0 else -1
        chain.append([i * step, side * half_width, height])
        base.append([i * step, side * (half_width + 0.6), height - 0.8])
    kept = [c for i, c in enumerate(chain) if i not in drop]
    fixed = np.r_[np.zeros(len(kept), bool), np.ones(members, bool)]
    return br.Packing(np.array(kept + base), 0.5, box=(box_members * step, 6.0), floor=0.0,
                      fixed=fixed)


def test_percolating_bridge_is_flagged(bridge_engine):
    bs = br.find_bridges(_zigzag(10, 10), tol=1e-6, engine=bridge_engine)
    table = bs.table()
    # a closed loop around the box: every grain in one complex bridge
    assert table["size"].tolist() == [10] and table["kind"].tolist() == ["complex"]
    assert table["spans_box"].tolist() == [True]
    assert bs.summary()["bridges spanning the box"] == 1


def test_bridge_wider_than_half_the_box_is_flagged(bridge_engine):
    # Without grain 0 the chain is open: grains 1 and 9 lose a neighbour and their support,
    # leaving a linear bridge of 7 grains, 4.8 d long in a 8 d box.
    table = br.find_bridges(_zigzag(10, 10, drop=(0,)), tol=1e-6, engine=bridge_engine).table()
    assert table["size"].tolist() == [7] and table["kind"].tolist() == ["linear"]
    assert table["spans_box"].tolist() == [True]
    np.testing.assert_allclose(table["end_to_end"], 6 * 0.8, rtol=1e-12)


def test_the_same_bridge_in_a_wide_box_is_not_flagged():
    # The chain of 10 in a box of 20 positions: ends unsupported, 8 grains 5.6 d long < 8 d.
    table = br.find_bridges(_zigzag(10, 20), tol=1e-6).table()
    assert table["size"].tolist() == [8] and table["spans_box"].tolist() == [False]


def test_stats_exclude_spanning_bridges_on_request():
    spanning = br.find_bridges(_zigzag(10, 10, drop=(0,)), tol=1e-6).table()
    inside = br.find_bridges(_zigzag(10, 20), tol=1e-6).table()
    tables = [spanning, inside]
    assert stats.column(tables, "size").tolist() == [7, 8]
    assert stats.column(tables, "size", exclude_spanning=True).tolist() == [8]
    assert [len(c) for c in stats.by_configuration(tables, "size",
                                                   exclude_spanning=True)] == [0, 1]
    assert stats.size_distribution(tables, exclude_spanning=True).total == 1
    without_column = {"size": [2], "kind": ["linear"]}
    with pytest.raises(ValueError, match="spans_box"):
        stats.column(without_column, "size", exclude_spanning=True)


def test_spans_box_round_trips_csv_and_old_csvs_read(tmp_path):
    table = br.find_bridges(_zigzag(10, 10, drop=(0,)), tol=1e-6).table()
    table.to_csv(tmp_path / "new.csv")
    back = br.read_table(tmp_path / "new.csv")
    assert back["spans_box"].tolist() == [True]
    # a file from before the column: read as spanning nothing
    lines = (tmp_path / "new.csv").read_text().splitlines()
    old = [",".join(line.split(",")[:-1]) for line in lines]
    (tmp_path / "old.csv").write_text("\n".join(old) + "\n")
    legacy = br.read_table(tmp_path / "old.csv")
    assert legacy["spans_box"].tolist() == [False]
    np.testing.assert_array_equal(legacy["size"], table["size"])


# --------------------------------------------------------------------- Eq. 1 and fits
def test_eq1_is_finite_and_monotone_from_zero_to_a_million():
    s = np.concatenate([[0.0], np.logspace(-300, 6, 400)])
    a, sigma0, sigma_eq = 1.0, 0.5, 0.3
    value = fits.theta2(s, a, sigma0, sigma_eq)
    assert np.all(np.isfinite(value))
    assert value[0] == sigma0 ** 2
    assert np.all(np.diff(value) <= 1e-15)  # decays from σ0² when σ0 > σ_eq
    # the limits: σ0² as a s -> 0, 2 σ_eq² / (a s) as a s -> ∞
    np.testing.assert_allclose(value[1], sigma0 ** 2, rtol=1e-15)
    np.testing.assert_allclose(value[-1], 2 * sigma_eq ** 2 / (a * s[-1]), rtol=1e-5)


def test_eq1_float32_input_matches_float64():
    s = np.array([0, 1e-6, 1e-3, 0.5, 2, 10, 1e3, 1e6])
    single = fits.theta2(s.astype(np.float32), np.float32(0.4), np.float32(0.5),
                         np.float32(0.3))
    double = fits.theta2(s, 0.4, 0.5, 0.3)
    assert np.all(np.isfinite(single))
    np.testing.assert_allclose(single, double, rtol=1e-6)


@pytest.mark.parametrize("fit, sample, message", [
    (fits.exponential, [], "empty"),
    (fits.exponential, [2, 2, 2], "two populated sizes"),
    (fits.power_law, [], "empty"),
    (fits.power_law, [7, 7], "two populated sizes"),
    (fits.power_law, [2, 3, 4], "fit range"),
])
def test_size_fits_refuse_empty_and_degenerate_samples(fit, sample, message):
    with pytest.raises(ValueError, match=message):
        fit(sample)


def test_size_fits_on_tiny_samples_are_finite_with_large_errors():
    alpha = fits.exponential([2, 3])
    assert np.isfinite(alpha.value) and alpha.stderr > 0.5 * alpha.value
    tau = fits.power_law([7, 8])
    assert np.isfinite(tau.value) and tau.stderr > 0.5 * tau.value


def test_scaling_and_eq1_fits_refuse_degenerate_points():
    with pytest.raises(ValueError, match="at least 3"):
        fits.scaling([1, 2], [1, 2], weights=None)
    with pytest.raises(ValueError, match="equal"):
        fits.scaling([1, 1, 1], [1, 2, 3], weights=None)
    with pytest.raises(ValueError, match="at least 4"):
        fits.fit_theta2([1, 2], [0.1, 0.1])
    with pytest.raises(ValueError, match="not identifiable"):
        fits.fit_theta2([1, 2, 3, 4], [0.1] * 4)


# ----------------------------------------------------------------------- units and scale
@pytest.mark.parametrize("unit", [200.0, 200e-6])  # a 200 µm grain in µm, then in m
def test_the_same_packing_in_other_units_gives_the_same_bridges(unit):
    p = jittered_fcc((4, 4, 3), 0.06, 2)
    scaled = br.Packing(p.centres * unit, p.radii * unit, box=tuple(np.array(p.box) * unit),
                        floor=p.floor * unit, fixed=p.fixed)
    ours = br.find_bridges(p, tol=0.05).table()
    theirs = br.find_bridges(scaled, tol=0.05).table()
    assert len(ours) > 10
    for name in ("size", "kind", "n_base", "members", "base", "spans_box"):
        np.testing.assert_array_equal(ours[name], theirs[name])
    np.testing.assert_allclose(theirs["base_extension"], ours["base_extension"] * unit,
                               rtol=1e-9)
    np.testing.assert_allclose(theirs["theta"], ours["theta"], rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------------------ a million grains
_MILLION = textwrap.dedent("""
    import resource, sys
    import bridges as br
    p = br.datasets.jittered_fcc((63, 63, 63), 0.04, 1)   # 1 000 188 grains
    bs = br.find_bridges(p, tol=0.02)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(len(p), len(bs), peak)
""")


@pytest.mark.slow
def test_a_million_grains_fit_in_4_gb():
    # In a subprocess: the peak resident size is then that of this case alone.
    out = subprocess.run([sys.executable, "-c", _MILLION], capture_output=True, text=True,
                         check=True, timeout=1800).stdout.split()
    grains, n_bridges, peak = (int(v) for v in out)
    assert grains >= 10 ** 6 and n_bridges > 1000
    assert peak < 4 * 2 ** 30, f"peak resident memory {peak / 2 ** 30:.2f} GiB"


# -------------------------------------------------------------------- near-empty volumes
def test_volumes_of_two_voxels_are_refused():
    with pytest.raises(ValueError, match="at least 3 voxels"):
        br.segment(np.zeros((2, 2, 2), np.float32), 1.0)


@pytest.mark.parametrize("value", [0.0, 1.0])
def test_a_constant_volume_is_refused(value):
    with pytest.raises(ValueError, match="constant"):
        br.segment(np.full((12, 12, 12), value, np.float32), 1.0)


def test_one_grain_is_found_once():
    grain = br.Packing([[10.0, 10.0, 10.0]], 4.0)
    scene = br.Scene(voxel_size=1.0, shape=(21, 21, 21), origin=(0.0, 0.0, 0.0))
    found = br.segment_grains(br.render(grain, scene), 1.0)
    assert len(found.packing) == 1 and not found.cut[0]
    np.testing.assert_allclose(found.packing.centres[0], [10.0, 10.0, 10.0], atol=0.05)
    np.testing.assert_allclose(found.packing.radii[0], 4.0, rtol=0.02)


def test_a_grain_cut_by_every_face_is_found_and_marked_cut():
    grain = br.Packing([[8.0, 8.0, 8.0]], 9.0)
    volume = br.render(grain, br.Scene(voxel_size=1.0, shape=(16, 16, 16),
                                       origin=(0.0, 0.0, 0.0)))
    found = br.segment_grains(volume, 1.0)
    assert len(found.packing) == 1 and found.cut.tolist() == [True]
    np.testing.assert_allclose(found.packing.centres[0], 8.0, atol=0.05)
    np.testing.assert_allclose(found.packing.radii[0], 9.0, rtol=0.02)
