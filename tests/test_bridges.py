"""Bridge identification on hand-built scenes with known answers, and its invariances."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scenes import HEIGHT, Scene, ring, staircase, star, zigzag_chain

import bridges as br

TOL = 1e-6


def _bridges(scene, **kwargs):
    packing = scene.packing(**kwargs)
    scene.check(packing)
    return packing, br.find_bridges(packing, tol=TOL)


def _member_sets(bridge_set):
    return {frozenset(b.members.tolist()) for b in bridge_set}


def test_two_grains_stabilising_each_other_are_the_smallest_bridge():
    scene = Scene()
    members, base = zigzag_chain(scene, 2)
    _, bs = _bridges(scene)
    assert len(bs) == 1
    (bridge,) = bs
    assert bridge.kind == "linear" and bridge.size == 2
    assert bridge.members.tolist() == members
    assert bridge.base.tolist() == [scene.index(b) for b in base]
    assert bridge.backbone.tolist() == [members]
    np.testing.assert_allclose(bridge.end_to_end, 1.0, rtol=1e-12)
    assert bs.summary()["fraction in bridges"] == 1.0
    assert bs.n_unsupported == 0


def test_linear_chain_of_four():
    scene = Scene()
    members, base = zigzag_chain(scene, 4)
    packing, bs = _bridges(scene)
    assert len(bs) == 1
    bridge = bs[0]
    assert (bridge.kind, bridge.size, bridge.n_base) == ("linear", 4, 6)
    assert bridge.members.tolist() == members
    assert bridge.base.tolist() == [scene.index(b) for b in base]
    assert len(bridge.backbone) == 3
    centres = packing.centres
    np.testing.assert_allclose(bridge.end_to_end,
                               np.linalg.norm(centres[members[0]] - centres[members[-1]]),
                               rtol=1e-12)
    base_xy = centres[bridge.base, :2]
    expected_b = np.sqrt(np.mean(np.sum((base_xy - base_xy.mean(0)) ** 2, axis=1)))
    np.testing.assert_allclose(bridge.base_extension, expected_b, rtol=1e-12)
    assert len(bridge.link_angles) == 4  # n + 2 distinct base particles: n triangles
    assert 0.0 <= bridge.theta < np.pi / 2


def test_flat_zigzag_base_gives_a_vertical_axis():
    # every base particle at the same height: all triangle normals vertical
    scene = Scene()
    zigzag_chain(scene, 5, tilt=np.pi / 4)
    _, bs = _bridges(scene)
    np.testing.assert_allclose(bs[0].theta, 0.0, atol=1e-7)
    np.testing.assert_allclose(bs[0].link_angles, 0.0, atol=1e-7)


@pytest.mark.parametrize("m", [3, 4, 5])
def test_loop_is_complex(m):
    scene = Scene()
    members = ring(scene, m)
    _, bs = _bridges(scene)
    assert len(bs) == 1
    bridge = bs[0]
    assert bridge.kind == "complex" and bridge.size == m
    assert sorted(bridge.members.tolist()) == members
    assert len(bridge.backbone) == m  # |E| = n: a loop
    assert bridge.n_base == m
    assert np.isnan(bridge.end_to_end)
    np.testing.assert_allclose(bridge.theta, 0.0, atol=1e-7)  # symmetric: axis vertical


def test_branch_is_complex():
    scene = Scene()
    top, legs = star(scene)
    packing, bs = _bridges(scene)
    assert len(bs) == 1
    bridge = bs[0]
    assert bridge.kind == "complex" and bridge.size == 4
    degree = np.bincount(bridge.backbone.ravel(), minlength=len(packing))
    assert degree[top] == 3 and all(degree[leg] == 1 for leg in legs)
    assert bridge.n_base == 6
    np.testing.assert_allclose(bridge.theta, 0.0, atol=1e-7)


def test_grain_on_three_coplanar_contacts_is_unsupported():
    # three contacts on the equator: the normals are coplanar (det = 0)
    scene = Scene()
    grain = scene.add_mobile([0.0, 0.0, HEIGHT])
    for k in range(3):
        angle = 2 * np.pi * k / 3 + 0.1
        scene.support(grain, [np.cos(angle), np.sin(angle), 0.0])
    for rotation in (0.0, 0.3, 1.234567):  # rotations leave det at round-off, not exactly 0
        packing = scene.packing(rotation=rotation)
        scene.check(packing)
        details = br.support_details(packing, tol=TOL)
        assert details.triplets[grain].tolist() == [br.NO_SUPPORT] * 3
        assert details.n_stabilising[grain] == 0
        assert details.unsupported.tolist() == [grain]


def test_grain_on_three_contacts_in_a_vertical_plane_is_unsupported():
    # all contacts on one great circle through the vertical: a 2D support, not a 3D one
    scene = Scene()
    grain = scene.add_mobile([0.0, 0.0, HEIGHT])
    for tilt in (-1.0, 0.0, 1.0):
        scene.support(grain, [np.sin(tilt), 0.0, np.cos(tilt)])
    packing = scene.packing(rotation=0.7)
    scene.check(packing)
    assert br.supports(packing, tol=TOL)[grain].tolist() == [br.NO_SUPPORT] * 3


def _edge_scene(offset=0.0):
    """A grain whose centre projects onto the edge between supports 1 and 2 (+ offset in x)."""
    scene = Scene()
    grain = scene.add_mobile([offset, 0.0, HEIGHT])
    scene.support(grain, [-offset, 0.6, np.sqrt(1 - 0.36 - offset ** 2)])
    scene.support(grain, [-offset, -0.6, np.sqrt(1 - 0.36 - offset ** 2)])
    scene.support(grain, [0.8, 0.0, 0.6])
    return scene, grain


def test_grain_exactly_above_a_triangle_edge_is_held_and_marginal():
    scene, grain = _edge_scene()
    for rotation in np.linspace(0.0, 2 * np.pi, 13):
        packing = scene.packing(rotation=rotation, shift=(1e3, -7.0, 0.0))
        scene.check(packing)
        details = br.support_details(packing, tol=TOL)
        assert details.triplets[grain].tolist() == [1, 2, 3]
        assert abs(details.min_multiplier[grain]) < 1e-12
        assert details.n_marginal == 1


@pytest.mark.parametrize("offset, held", [(1e-4, True), (-1e-4, False), (-1e-8, False)])
def test_grain_just_off_the_edge(offset, held):
    # the normals of supports 1 and 2 lean by -offset in x, the third's by +0.8: the third
    # multiplier is 2.5 * offset / sqrt(0.64 - offset**2) in units of the other two
    scene, grain = _edge_scene(offset)
    packing = scene.packing()
    scene.check(packing)
    row = br.supports(packing, tol=TOL)[grain]
    assert (row[0] >= 0) == held


@pytest.mark.parametrize("n", [4, 7])
def test_bridge_across_the_periodic_corner(n):
    # n = 7 spans 5.2 diameters in a 6 x 6 box: longer than half the box
    scene = Scene()
    zigzag_chain(scene, n, heading=0.6)
    free = scene.packing()
    free_set = br.find_bridges(free, tol=TOL)
    reference = free_set[0]
    span = free.centres[:, :2]
    middle = (span.min(0) + span.max(0)) / 2
    box = (6.0, 6.0)
    for corner in [(0.0, 0.0), (6.0, 0.0), (0.0, 6.0)]:
        wrapped = scene.packing(box=box, shift=(corner[0] - middle[0], corner[1] - middle[1], 0))
        assert wrapped.centres[:, 0].min() < 1 and wrapped.centres[:, 0].max() > 5
        scene.check(wrapped)
        bs = br.find_bridges(wrapped, tol=TOL)
        assert len(bs) == 1
        bridge = bs[0]
        assert bridge.members.tolist() == reference.members.tolist()
        assert bridge.base.tolist() == reference.base.tolist()
        for name in ("base_extension", "theta", "end_to_end"):
            np.testing.assert_allclose(getattr(bridge, name), getattr(reference, name),
                                       rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(bridge.link_angles, reference.link_angles, atol=1e-9)


def test_empty_and_bridgeless_packings():
    empty = br.Packing(np.empty((0, 3)), np.empty(0))
    bs = br.find_bridges(empty, tol=TOL)
    assert len(bs) == 0 and bs.fraction_in_bridges == 0.0 and len(bs.table()) == 0
    lone = br.Packing([[0, 0, 5.0]], 0.5, floor=0.0)
    bs = br.find_bridges(lone, tol=TOL)
    assert len(bs) == 0 and bs.n_unsupported == 1
    grounded = br.Packing([[0, 0, 0.5]], 0.5, floor=0.0)
    details = br.support_details(grounded, tol=TOL)
    assert details.triplets.tolist() == [[br.FLOOR] * 3] and details.grounded.all()


def test_supports_from_the_floor_do_not_make_members():
    # the two grains of the smallest bridge, lowered onto the floor: grounded, no bridge
    scene = Scene()
    zigzag_chain(scene, 2)
    packing = scene.packing()
    floored = br.Packing(packing.centres, packing.radii, floor=HEIGHT - 0.5, fixed=packing.fixed)
    assert len(br.find_bridges(floored, tol=TOL)) == 0


def test_table_matches_iteration_and_round_trips(tmp_path):
    scene = Scene()
    zigzag_chain(scene, 3)
    ring(scene, 4, centre=(10.0, 0.0))
    star(scene, centre=(0.0, 10.0))
    _, bs = _bridges(scene)
    table = bs.table()
    assert len(table) == len(bs) == 3
    for row, bridge in enumerate(bs):
        assert table["size"][row] == bridge.size
        assert table["kind"][row] == bridge.kind
        assert table["members"][row] == tuple(bridge.members.tolist())
        assert table["base"][row] == tuple(bridge.base.tolist())
        assert table["n_base"][row] == bridge.n_base
        np.testing.assert_equal(table["end_to_end"][row], bridge.end_to_end)
    path = tmp_path / "bridges.csv"
    table.to_csv(path)
    back = br.read_table(path)
    for name in table.columns:
        np.testing.assert_array_equal(back[name], table[name])
    summary = bs.summary()
    assert (summary["linear bridges"], summary["complex bridges"]) == (1, 2)


def test_inside_keeps_the_bridges_whose_members_are_all_in_the_region():
    scene = Scene()
    zigzag_chain(scene, 3)
    zigzag_chain(scene, 4, origin=(10.0, 0.0))
    _, bs = _bridges(scene)
    everything = (np.full(3, -np.inf), np.full(3, np.inf))
    assert bs.inside(everything).tolist() == [True, True]
    cut = (np.array([-np.inf, -np.inf, -np.inf]), np.array([11.0, np.inf, np.inf]))
    assert bs.inside(cut).tolist() == [True, False]
    assert len(bs.table().select(bs.inside(cut))) == 1
    with pytest.raises(ValueError, match="region"):
        bs.inside((np.zeros(2), np.ones(2)))


def test_descriptor_options_change_only_what_they_name():
    scene = Scene()
    zigzag_chain(scene, 5, tilt=0.9)
    packing = scene.packing()
    default = br.find_bridges(packing, tol=TOL)[0]
    for kwargs in ({"axis": "member-triangles"}, {"axis": "pca"}, {"weighting": "area"},
                   {"extension_axis": "main-axis"}):
        other = br.find_bridges(packing, tol=TOL, **kwargs)[0]
        assert other.members.tolist() == default.members.tolist()
        assert other.base.tolist() == default.base.tolist()
        assert other.end_to_end == default.end_to_end
        assert np.isfinite(other.theta) and np.isfinite(other.base_extension)
    with pytest.raises(ValueError, match="axis"):
        br.find_bridges(packing, tol=TOL, axis="longest")
    with pytest.raises(ValueError, match="rule"):
        br.find_bridges(packing, tol=TOL, rule="highest")


@pytest.mark.parametrize("bad, message", [
    (np.array([[0, 0]]), "itself"),
    (np.array([[0, 99]]), "outside"),
    (np.array([[0, 1], [1, 0]]), "more than once"),
    (np.array([[0.0, 1.0]]), "integer"),
    (np.array([0, 1]), r"\(M, 2\)"),
])
def test_bad_contacts_are_refused(bad, message):
    scene = Scene()
    zigzag_chain(scene, 2)
    with pytest.raises(ValueError, match=message):
        br.supports(scene.packing(), bad, tol=TOL)


def test_bad_tolerances_are_refused():
    scene = Scene()
    zigzag_chain(scene, 2)
    packing = scene.packing()
    with pytest.raises(ValueError, match="tol"):
        br.supports(packing, tol=float("nan"))
    with pytest.raises(ValueError, match="eps_lam"):
        br.supports(packing, tol=TOL, eps_lam=-1.0)
    with pytest.raises(TypeError):
        br.supports(packing.centres, tol=TOL)


# ------------------------------------------------------------------ properties

@st.composite
def chain_scenes(draw):
    """Up to three zig-zag chains with random shapes, far apart, in a 40 x 40 box."""
    scene = Scene()
    for k in range(draw(st.integers(1, 3))):
        zigzag_chain(scene, draw(st.integers(2, 7)),
                     origin=(4.0 + 13.0 * k, draw(st.floats(3.0, 30.0))),
                     heading=draw(st.floats(-np.pi, np.pi)),
                     tilt=draw(st.floats(0.6, 1.0)), width=draw(st.floats(0.3, 0.7)),
                     end_spread=draw(st.floats(0.9, 1.3)))
    return scene


def _usable(scene, **kwargs):
    """The scene's packing, or skip the example when random parts touch by accident."""
    packing = scene.packing(**kwargs)
    try:
        scene.check(packing)
    except AssertionError:
        assume(False)
    return packing


def _signature(bs, relabel=None):
    """Bridges as comparable values, in terms of the original grain indices."""
    relabel = np.arange(len(bs.packing)) if relabel is None else relabel
    out = {}
    for bridge, spans in zip(bs, bs.spans_box, strict=True):
        members = frozenset(relabel[bridge.members].tolist())
        # b, Θ and R of a bridge flagged spans_box depend on where its unwrapping starts
        # (documented in bridges._descriptors): only its membership is compared
        descriptors = ((np.nan,) * 3 if spans else
                       (bridge.base_extension, bridge.theta, bridge.end_to_end))
        out[members] = (bridge.kind, frozenset(relabel[bridge.base].tolist()), *descriptors)
    return out


def _assert_same(a, b):
    assert a.keys() == b.keys()
    for key in a:
        assert a[key][:2] == b[key][:2]
        np.testing.assert_allclose(np.array(a[key][2:]), np.array(b[key][2:]),
                                   rtol=1e-9, atol=1e-9, equal_nan=True)


@given(chain_scenes(), st.floats(-100, 100), st.floats(-100, 100))
def test_bridges_unchanged_under_lateral_translation(scene, dx, dy):
    box = (40.0, 40.0)
    packing = _usable(scene, box=box)
    moved = scene.packing(box=box, shift=(dx, dy, 0.0))
    reference = _signature(br.find_bridges(packing, tol=TOL))
    assert len(reference) >= 1
    _assert_same(reference, _signature(br.find_bridges(moved, tol=TOL)))


@given(chain_scenes(), st.floats(0, 2 * np.pi))
def test_bridges_unchanged_under_rotation_about_z(scene, angle):
    packing = _usable(scene)
    reference = _signature(br.find_bridges(packing, tol=TOL))
    _assert_same(reference, _signature(br.find_bridges(scene.packing(rotation=angle), tol=TOL)))
    # a quarter turn of a square periodic box maps the box onto itself
    box = (40.0, 40.0)
    quarter = scene.packing(box=box, rotation=np.pi / 2)
    _assert_same(reference, _signature(br.find_bridges(quarter, tol=TOL)))


@given(chain_scenes(), st.randoms(use_true_random=False))
def test_bridges_unchanged_under_permutation(scene, random):
    packing = _usable(scene)
    order = list(range(len(packing)))
    random.shuffle(order)
    order = np.array(order)
    shuffled = br.Packing(packing.centres[order], packing.radii[order], fixed=packing.fixed[order])
    _assert_same(_signature(br.find_bridges(packing, tol=TOL)),
                 _signature(br.find_bridges(shuffled, tol=TOL), relabel=order))


@given(st.integers(2, 12), st.integers(0, 2**32 - 1))
def test_staircase_has_no_bridges(steps, seed):
    scene = Scene()
    grains = staircase(scene, steps, np.random.default_rng(seed))
    packing = _usable(scene)
    details = br.support_details(packing, tol=TOL)
    # every grain is held by the grain below and its own two supports
    assert (details.triplets[grains] >= 0).all()
    bs = br.find_bridges(packing, tol=TOL)
    assert len(bs) == 0 and len(bs.mutual_edges) == 0


@given(st.integers(0, 2**32 - 1), st.floats(-50, 50), st.floats(-50, 50))
def test_generic_packing_invariant_under_relabelling_translation_and_quarter_turn(seed, dx, dy):
    packing = br.datasets.jittered_fcc((4, 4, 3), 0.06, seed)
    reference = _signature(br.find_bridges(packing, tol=0.02))
    assert reference
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(packing))
    centres = packing.centres[order] + [dx, dy, 0.0]
    moved = br.Packing(centres, packing.radii[order], box=packing.box, floor=packing.floor)
    _assert_same(reference, _signature(br.find_bridges(moved, tol=0.02), relabel=order))
    x, y, z = packing.centres.T
    turned = br.Packing(np.column_stack([-y, x, z]), packing.radii, box=packing.box,
                        floor=packing.floor)
    _assert_same(reference, _signature(br.find_bridges(turned, tol=0.02)))


# ---------------------------------------------------------------- bridges of given triplets
def test_given_triplets_reproduce_the_found_bridges():
    packing = br.datasets.finney()
    found = br.find_bridges(packing, tol=0.01)
    given = br.bridges_from_triplets(packing, found.supports.triplets[:, ::-1])
    np.testing.assert_array_equal(given.label, found.label)
    np.testing.assert_array_equal(given.mutual_edges, found.mutual_edges)
    np.testing.assert_array_equal(given.linear, found.linear)
    assert given.supports.rule == "given"


@pytest.mark.parametrize("row", [[0, 1, 2], [1, 1, 2], [1, 2, 10**7], [1, 2, -5],
                                 [br.FLOOR, br.FLOOR, 1], [br.FLOOR, br.NO_SUPPORT,
                                                           br.NO_SUPPORT]])
def test_given_triplets_are_checked(row):
    packing = br.datasets.finney()
    triplets = np.full((len(packing), 3), br.NO_SUPPORT)
    triplets[0] = row
    with pytest.raises(ValueError, match="row 0"):
        br.bridges_from_triplets(packing, triplets)
    with pytest.raises(ValueError, match="integer array"):
        br.bridges_from_triplets(packing, triplets[:-1])
