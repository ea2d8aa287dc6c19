import numpy as np
import pytest

import bridges as br


def _grid(n_side=3, spacing=1.0, radius=0.5):
    axis = (np.arange(n_side) + 0.5) * spacing
    return np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3), radius


# ------------------------------------------------------------------ validation
ONE = dict(centres=np.zeros((1, 3)), radii=[1])
TWO = dict(centres=np.zeros((2, 3)), radii=[1, 1])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(centres=[[0, 0, np.nan]], radii=[1]), "NaN or inf"),
        (dict(TWO, centres=[[0, 0, 0], [np.inf, 0, 0]]), r"NaN or inf \(first at grain 1\)"),
        (dict(centres=[[0, 0, 0]], radii=[np.nan]), "radii contain NaN"),
        (dict(centres=[[0, 0, 0]], radii=[0.0]), "radii must be positive"),
        (dict(centres=[[0, 0, 0], [1, 1, 1]], radii=[1.0, -0.5]), r"positive \(grain 1"),
        (dict(centres=[[0, 0]], radii=[1]), r"shape \(N, 3\)"),
        (dict(centres=[0, 0, 0], radii=[1]), r"shape \(N, 3\)"),
        (dict(centres=np.zeros((2, 3, 1)), radii=[1, 1]), r"shape \(N, 3\)"),
        (dict(centres=[[0, 0, 0], [1, 1]], radii=[1, 1]), "centres must be"),
        (dict(centres=[["a", 0, 0]], radii=[1]), "real numbers"),
        (dict(centres=np.zeros((3, 3)), radii=[1, 1]), "radii has length 2 but centres has 3"),
        (dict(centres=np.zeros((2, 3)), radii=np.ones((2, 1))), r"radii must have shape \(N,\)"),
        (dict(ONE, box=(10.0, 0.0)), "box lengths must be positive"),
        (dict(ONE, box=(10.0, -1.0)), "box lengths must be positive"),
        (dict(ONE, box=(10.0, np.inf)), "positive and finite"),
        (dict(ONE, box=(10.0,)), "box must be"),
        (dict(ONE, box=(1, 2, 3)), "box must be"),
        (dict(ONE, floor=np.nan), "floor must be finite"),
        (dict(TWO, fixed=[True]), r"fixed must have shape \(2,\)"),
        (dict(TWO, fixed=[0, 2]), "fixed must be boolean"),
    ],
)
def test_bad_input_raises_naming_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        br.Packing(**kwargs)


@pytest.mark.parametrize("floor", ["low", True, [0.0]])
def test_a_floor_of_the_wrong_type_is_a_type_error(floor):
    with pytest.raises(TypeError, match="floor must be a real number"):
        br.Packing(np.zeros((1, 3)), 1.0, floor=floor)


def test_scalar_radius_and_fixed_as_integers():
    p = br.Packing(np.eye(3), 0.5, fixed=[1, 0, 1])
    np.testing.assert_array_equal(p.radii, [0.5, 0.5, 0.5])
    np.testing.assert_array_equal(p.fixed, [True, False, True])


def test_empty_packing_is_valid():
    p = br.Packing(np.empty((0, 3)), np.empty(0), box=(5, 5), floor=0)
    assert len(p) == 0
    assert br.contacts(p, tol=0.1).shape == (0, 2)
    assert len(br.overlaps(p)) == 0
    with pytest.raises(ValueError, match="empty packing"):
        p.packing_fraction()


def test_arrays_are_copied_and_read_only():
    centres = np.array([[0.5, 0.5, 0.5]])
    p = br.Packing(centres, [0.5])
    centres[0, 0] = 9.0
    assert p.centres[0, 0] == 0.5
    with pytest.raises(ValueError):
        p.centres[0, 0] = 1.0
    with pytest.raises(ValueError):
        p.radii[0] = 1.0


def test_grains_outside_periodic_box_are_wrapped_not_rejected():
    p = br.Packing([[-0.25, 10.5, 3.0], [21.0, -9.5, -1.0]], 0.5, box=(10.0, 10.0))
    np.testing.assert_allclose(p.centres, [[9.75, 0.5, 3.0], [1.0, 0.5, -1.0]])


def test_wrapping_a_tiny_negative_coordinate_stays_inside_the_box():
    # np.mod(-1e-17, 10) rounds to exactly 10.0, which lies outside [0, 10).
    p = br.Packing([[-1e-17, -1e-300, 0.0]], 0.5, box=(10.0, 7.0))
    assert np.all(p.centres[0, :2] >= 0) and p.centres[0, 0] < 10.0 and p.centres[0, 1] < 7.0


def test_overlaps_reports_pairs_depth_and_floor():
    p = br.Packing([[0, 0, 0.45], [0.9, 0, 0.45], [3, 0, 1.0]], 0.5, floor=0.0)
    overlaps = br.overlaps(p)
    np.testing.assert_array_equal(overlaps.pairs, [[0, 1]])
    np.testing.assert_allclose(overlaps.depth, [0.1])
    np.testing.assert_array_equal(overlaps.floor_grains, [0, 1])
    np.testing.assert_allclose(overlaps.floor_depth, [0.05, 0.05])
    assert len(overlaps) == 3
    assert overlaps.max_depth == pytest.approx(0.1)


def test_touching_grains_do_not_overlap():
    centres, radius = _grid(3)
    assert len(br.overlaps(br.Packing(centres, radius, floor=0.0))) == 0


# ----------------------------------------------------------- derived quantities
# A simple cubic lattice at contact is periodic with period 1 in x, y and z, so its mean
# density over any box whose sides are whole periods is exactly the unit-cell value pi/6,
# wherever the box cuts the grains.
def test_packing_fraction_of_periodic_simple_cubic_lattice():
    centres, radius = _grid(8)
    p = br.Packing(centres, radius, box=(8.0, 8.0), floor=0.0)
    assert p.packing_fraction(margin=1.0) == pytest.approx(np.pi / 6, rel=1e-12)
    assert p.packing_fraction(region=([0, 0, 1.3], [0, 0, 6.3])) == pytest.approx(
        np.pi / 6, rel=1e-9
    )
    # Not a whole number of layers: the density profile's ripple shows.
    assert p.packing_fraction(region=([0, 0, 1.0], [0, 0, 2.25])) != pytest.approx(
        np.pi / 6, rel=1e-3
    )


def test_packing_fraction_of_nonperiodic_lattice_with_cut_grains():
    centres, radius = _grid(8)
    p = br.Packing(centres, radius)
    assert p.packing_fraction(region=([1.5, 2.5, 0.5], [6.5, 5.5, 7.5])) == pytest.approx(
        np.pi / 6, rel=1e-12
    )
    assert p.packing_fraction(region=([1.2, 2.7, 0.9], [6.2, 5.7, 7.9])) == pytest.approx(
        np.pi / 6, rel=1e-9
    )


def test_packing_fraction_region_errors():
    centres, radius = _grid(3)
    p = br.Packing(centres, radius)
    with pytest.raises(ValueError, match="leaves no analysis region"):
        p.packing_fraction(margin=3.0)
    # A margin that leaves a sliver narrower than two diameters is refused too: its
    # "bulk" fraction would say more about one grain than about the packing.
    with pytest.raises(ValueError, match="at least 2 diameters wide"):
        p.packing_fraction(margin=0.6)
    assert 0 < p.packing_fraction(margin=0.2) < 1
    with pytest.raises(ValueError, match="region is empty"):
        p.packing_fraction(region=([0, 0, 2], [3, 3, 1]))
    with pytest.raises(ValueError, match="margin must be non-negative"):
        p.packing_fraction(margin=-1)


def test_coordination_counts_contacts_and_floor():
    centres, radius = _grid(3)
    p = br.Packing(centres, radius, floor=0.0)
    network = br.contact_network(p, tol=1e-6)
    z = network.coordination()
    # Simple cubic 3x3x3: a grain has one neighbour per lattice direction that stays inside
    # the grid (corner 3 ... centre 6); the bottom layer also touches the floor.
    interior_counts = np.array(
        [sum(1 for axis in range(3) for step in (-1, 1) if 0 <= k[axis] + step < 3)
         for k in np.ndindex(3, 3, 3)]
    )
    bottom = np.array([k[2] == 0 for k in np.ndindex(3, 3, 3)])
    np.testing.assert_array_equal(z, interior_counts + bottom)
    np.testing.assert_array_equal(network.coordination(include_floor=False), interior_counts)


def test_equality_is_by_value():
    a = br.Packing(np.eye(2, 3) * 2, 1.0, box=(5, 5), floor=0.0)
    b = br.Packing(np.eye(2, 3) * 2, [1.0, 1.0], box=(5.0, 5.0), floor=0)
    assert a == b
    assert a != br.Packing(np.eye(2, 3) * 2, 1.0, box=(5, 5))
