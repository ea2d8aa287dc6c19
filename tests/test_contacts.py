import itertools

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import bridges as br


def brute_force_contacts(centres, radii, box, tol, margin=0.0):
    """O(N^2) reference, independent of the library: nearest of the 9 lateral images.

    Returns (contacts, undecided): pairs whose gap lies within ``margin`` of the threshold
    are reported as undecided, since two correct codes may round them differently.
    """
    shifts = [(0.0, 0.0)] if box is None else [
        (sx * box[0], sy * box[1]) for sx in (-1, 0, 1) for sy in (-1, 0, 1)
    ]
    found, undecided = set(), set()
    for i, j in itertools.combinations(range(len(radii)), 2):
        d = min(
            np.sqrt((centres[i][0] - centres[j][0] + sx) ** 2
                    + (centres[i][1] - centres[j][1] + sy) ** 2
                    + (centres[i][2] - centres[j][2]) ** 2)
            for sx, sy in shifts
        )
        excess = (d - (radii[i] + radii[j])) - tol * (radii[i] + radii[j])
        if abs(excess) <= margin:
            undecided.add((i, j))
        elif excess < 0:
            found.add((i, j))
    return found, undecided


def as_set(pairs):
    return {tuple(map(int, pair)) for pair in pairs}


def test_contacts_across_periodic_boundary_in_x_in_y_and_at_the_corner():
    box = (10.0, 8.0)
    centres = [
        [0.2, 4.0, 1.0], [9.5, 4.0, 1.0],      # across x
        [5.0, 0.1, 1.0], [5.0, 7.3, 1.0],      # across y
        [0.3, 0.3, 5.0], [9.6, 7.6, 5.0],      # across the corner (diagonal 1.0)
        [5.0, 4.0, 5.0],                       # isolated
    ]
    p = br.Packing(centres, 0.5, box=box)
    assert as_set(br.contacts(p, tol=1e-3)) == {(0, 1), (2, 3), (4, 5)}
    # Without periodicity none of those pairs touch.
    q = br.Packing(centres, 0.5)
    assert len(br.contacts(q, tol=1e-3)) == 0


def test_contacts_of_polydisperse_grains_use_the_relative_gap():
    # Gap 0.02 between radii 1 and 0.1: relative gap 0.02 / 1.1 = 0.018.
    p = br.Packing([[0, 0, 0], [1.12, 0, 0], [5, 0, 0], [5, 0, 2.2]], [1.0, 0.1, 1.0, 1.0])
    assert as_set(br.contacts(p, tol=0.019)) == {(0, 1)}
    assert as_set(br.contacts(p, tol=0.017)) == set()
    # The big pair, gap 0.2 over 2.0: relative 0.1.
    assert as_set(br.contacts(p, tol=0.1001)) == {(0, 1), (2, 3)}


def test_output_is_sorted_int64_with_i_below_j(rng):
    centres = rng.uniform(0, 6, (300, 3))
    pairs = br.contacts(br.Packing(centres, 0.4, box=(6.0, 6.0), max_overlap=None), tol=0.05)
    assert pairs.dtype == np.int64 and pairs.shape[1] == 2 and len(pairs) > 0
    assert np.all(pairs[:, 0] < pairs[:, 1])
    assert np.all(np.diff(pairs[:, 0] * len(centres) + pairs[:, 1]) > 0)


def check_against_brute_force(n, seed, periodic, polydispersity, tol, length):
    generator = np.random.default_rng(seed)
    radii = 0.5 * (1.0 - polydispersity * generator.random(n))
    centres = generator.uniform(-1.0, length + 1.0, (n, 3))
    box = (length, length * 0.8) if periodic else None
    assume(box is None or min(box) >= 2 * (1 + tol) * 2 * radii.max(initial=0))
    p = br.Packing(centres, radii, box=box, max_overlap=None)
    found, undecided = brute_force_contacts(p.centres, p.radii, box, tol, margin=1e-9)
    got = as_set(br.contacts(p, tol=tol))
    assert got - undecided == found


random_packings = dict(
    n=st.integers(0, 30),
    seed=st.integers(0, 2**32 - 1),
    periodic=st.booleans(),
    polydispersity=st.floats(0.0, 0.9),
    tol=st.floats(0.0, 0.3),
    length=st.floats(2.5, 6.0),
)


@given(**random_packings)
def test_contacts_match_brute_force(**case):
    check_against_brute_force(**case)


@pytest.mark.slow
@settings(max_examples=2000)
@given(**dict(random_packings, n=st.integers(0, 120), length=st.floats(2.05, 12.0)))
def test_contacts_match_brute_force_many_examples(**case):
    check_against_brute_force(**case)


def test_contacts_of_a_dense_periodic_packing_match_brute_force(rng):
    # Jittered simple cubic, many contacts across every face of the box.
    axis = np.arange(6) + 0.5
    centres = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    centres = centres + rng.normal(0, 0.02, centres.shape)
    radii = rng.uniform(0.47, 0.5, len(centres))
    p = br.Packing(centres, radii, box=(6.0, 6.0), max_overlap=None)
    found, undecided = brute_force_contacts(p.centres, p.radii, p.box, 0.04, margin=1e-9)
    got = as_set(br.contacts(p, tol=0.04))
    assert len(found) > 200
    assert got - undecided == found


def test_floor_contact_rule():
    # Binary fractions, so that "gap == tol * 2r" is exact: the rule is gap <= tol * 2r.
    tol = 2.0**-7
    heights = [0.5, 0.5 + tol, 0.5 + 2 * tol, 0.25]
    p = br.Packing([[2.0 * k, 0, z] for k, z in enumerate(heights)], 0.5, floor=0.0)
    np.testing.assert_array_equal(br.touches_floor(p, tol=tol), [True, True, False, True])
    assert not br.touches_floor(br.Packing([[0, 0, 0.5]], 0.5), tol=0.1).any()


@pytest.mark.parametrize("tol, error", [(np.nan, ValueError), (np.inf, ValueError),
                                        (-1.0, ValueError), (-2.0, ValueError),
                                        ("x", TypeError), (None, TypeError), (True, TypeError)])
def test_bad_tolerance(tol, error):
    p = br.Packing(np.zeros((2, 3)), 1.0, max_overlap=None)
    with pytest.raises(error, match="tol must be"):
        br.contacts(p, tol=tol)
    with pytest.raises(error, match="tol must be"):
        br.touches_floor(p, tol=tol)


def test_box_too_small_for_the_minimum_image():
    # In a box of 2, grains 1 apart touch each other's image on both sides.
    p = br.Packing([[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]], 0.5, box=(2.0, 2.0))
    with pytest.raises(ValueError, match="shorter than twice the largest contact distance"):
        br.contacts(p, tol=0.01)


def test_not_a_packing():
    with pytest.raises(TypeError, match=r"expected a bridges\.Packing"):
        br.contacts(np.zeros((3, 3)), tol=0.1)


def test_tiny_samples():
    assert br.contacts(br.Packing(np.zeros((1, 3)), 1.0), tol=0.1).shape == (0, 2)
    # Two coincident grains: distance 0 is a (deep) overlap, not a NaN.
    pair = br.Packing(np.zeros((2, 3)), 1.0, max_overlap=None)
    np.testing.assert_array_equal(br.contacts(pair, tol=0.0), [[0, 1]])
    assert br.overlaps(pair).depth[0] == 2.0


@pytest.mark.parametrize(("tol", "mean_coordination"), [(0.005, 4.2), (0.02, 5.0), (0.05, 5.9)])
def test_finney_coordination_matches_its_provenance_note(finney, tol, mean_coordination):
    # The data README states 4.2 / 5.0 / 5.9 at gap tolerances of 0.5 %, 2 %, 5 % of d.
    coordination = br.contact_network(finney, tol=tol).coordination()
    assert coordination.mean() == pytest.approx(mean_coordination, abs=0.05)


def test_finney_contact_counts_regression(finney, data_regression):
    data_regression.check(
        {f"tol_{tol}": len(br.contacts(finney, tol=tol)) for tol in (0.0, 0.005, 0.02, 0.05)}
    )


def test_pair_distances_minimum_image_and_bad_pairs():
    p = br.Packing([[0.2, 0.0, 0.0], [9.7, 0.0, 0.0], [5.0, 0.0, 3.0]], 0.5, box=(10.0, 10.0))
    np.testing.assert_allclose(br.pair_distances(p, [[0, 1], [0, 2]]),
                               [0.5, np.hypot(4.8, 3.0)])
    assert br.pair_distances(p, np.empty((0, 2), dtype=int)).shape == (0,)
    with pytest.raises(ValueError, match=r"outside 0\.\.2"):
        br.pair_distances(p, [[0, 3]])
    with pytest.raises(ValueError, match=r"\(M, 2\) integer array"):
        br.pair_distances(p, [[0.0, 1.0]])
    with pytest.raises(ValueError, match=r"\(M, 2\) integer array"):
        br.pair_distances(p, [0, 1, 2])


@given(seed=st.integers(0, 2**32 - 1), offset_exponent=st.integers(0, 6))
def test_contacts_are_invariant_under_relabelling_and_translation(seed, offset_exponent):
    generator = np.random.default_rng(seed)
    n = 60
    centres = generator.uniform(0, 4, (n, 3))
    radii = generator.uniform(0.3, 0.5, n)
    reference = as_set(br.contacts(br.Packing(centres, radii, max_overlap=None), tol=0.05))
    # Relabelled grains give the same contacts under the new labels.
    order = generator.permutation(n)
    relabelled = as_set(br.contacts(br.Packing(centres[order], radii[order], max_overlap=None),
                                    tol=0.05))
    assert {tuple(sorted((int(order[i]), int(order[j])))) for i, j in relabelled} == reference
    # A far translation loses digits to cancellation in the differences, but the contact
    # set only changes for pairs within that rounding of the threshold.
    offset = 10.0**offset_exponent * np.array([1.0, -2.0, 3.0])
    moved = as_set(br.contacts(br.Packing(centres + offset, radii, max_overlap=None), tol=0.05))
    _, undecided = brute_force_contacts(centres, radii, None, 0.05,
                                        margin=1e-15 * 10.0**offset_exponent * 10)
    assert moved - undecided == reference - undecided


def test_network_distances_agree_with_pair_distances(rng):
    p = br.Packing(rng.uniform(0, 6, (200, 3)), rng.uniform(0.3, 0.5, 200), box=(6.0, 6.0),
                   max_overlap=None)
    network = br.contact_network(p, tol=0.05)
    np.testing.assert_array_equal(network.pairs, br.contacts(p, tol=0.05))
    np.testing.assert_array_equal(network.distances, br.pair_distances(p, network.pairs))


# ---------------------------------------------------------------------- ContactNetwork
@pytest.mark.parametrize("periodic", [True, False])
def test_a_filtered_network_is_the_network_searched_at_that_tolerance(periodic):
    packing = br.datasets.jittered_fcc((4, 4, 3), 0.06, 5, periodic=periodic)
    wide = br.contact_network(packing, tol=0.1)
    for tol in (-0.02, 0.0, 1e-6, 0.01, 0.05, 0.1):
        searched = br.contact_network(packing, tol=tol)
        filtered = wide.filter(tol=tol)
        np.testing.assert_array_equal(filtered.pairs, searched.pairs)
        np.testing.assert_array_equal(filtered.distances, searched.distances)
        np.testing.assert_array_equal(filtered.touches_floor, br.touches_floor(packing, tol=tol))
        assert filtered.tol == tol


def test_network_rows_coordination_and_gaps():
    packing = br.datasets.jittered_fcc((3, 3, 3), 0.05, 2)
    network = br.contact_network(packing, tol=0.03)
    assert len(network) == len(br.contacts(packing, tol=0.03))
    for i in range(len(packing)):
        row = network.neighbours[network.indptr[i]:network.indptr[i + 1]]
        expected = sorted({int(j) for a, b in network.pairs for j in (a, b)
                           if i in (a, b) and j != i})
        assert row.tolist() == expected
    np.testing.assert_array_equal(network.coordination(include_floor=False),
                                  np.diff(network.indptr))
    np.testing.assert_array_equal(network.coordination(),
                                  np.diff(network.indptr) + network.touches_floor)
    assert np.all(network.gaps < 0.03)
    np.testing.assert_allclose(network.gaps * network.sum_radii + network.sum_radii,
                               br.pair_distances(packing, network.pairs), rtol=1e-14)
    for array in (network.pairs, network.distances, network.indptr, network.gaps):
        assert not array.flags.writeable


def test_a_network_cannot_be_widened_or_used_for_another_packing():
    packing = br.datasets.jittered_fcc((3, 3, 3), 0.05, 2)
    network = br.contact_network(packing, tol=0.01)
    with pytest.raises(ValueError, match="build it at the largest tolerance"):
        network.filter(tol=0.02)
    with pytest.raises(TypeError, match=r"keyword|positional"):
        network.filter(0.005)
    other = br.datasets.jittered_fcc((3, 3, 3), 0.05, 3)
    with pytest.raises(ValueError, match="another packing"):
        br.find_bridges(other, tol=0.01, contacts=network)


def test_supports_and_bridges_from_a_network_equal_a_fresh_search():
    packing = br.datasets.jittered_fcc((4, 4, 3), 0.06, 1)
    network = br.contact_network(packing, tol=0.05)
    for tol in (0.02, 0.05):
        np.testing.assert_array_equal(br.supports(packing, network, tol=tol),
                                      br.supports(packing, tol=tol))
        fresh, reused = br.find_bridges(packing, tol=tol), br.find_bridges(
            packing, tol=tol, contacts=network)
        np.testing.assert_array_equal(fresh.sizes, reused.sizes)
        np.testing.assert_array_equal(fresh.label, reused.label)


def test_tol_is_keyword_only_everywhere():
    packing = br.datasets.jittered_fcc((2, 2, 2), 0.05, 2)
    for function in (br.contacts, br.contact_network, br.touches_floor):
        with pytest.raises(TypeError):
            function(packing, 0.01)
    with pytest.raises(TypeError, match="tol must be a real number"):
        br.contacts(packing, tol="0.01")
    with pytest.raises(ValueError, match="tol must be finite"):
        br.contacts(packing, tol=float("nan"))
