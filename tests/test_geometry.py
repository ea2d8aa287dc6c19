"""Sphere-box volumes and minimum image: exact cases, partitions, degenerate input."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bridges._geometry import disc_rectangle_area, minimum_image, sphere_box_volume

INF = np.inf
BALL = 4.0 / 3.0 * np.pi


def _volume(centre, radius, lo, hi):
    return sphere_box_volume(np.array([centre], float), np.array([radius], float),
                             np.array(lo, float), np.array(hi, float))[0]


@pytest.mark.parametrize(
    ("lo", "hi", "fraction"),
    [
        ([-2, -2, -2], [2, 2, 2], 1.0),
        ([0, -INF, -INF], [INF, INF, INF], 0.5),
        ([-INF, 0, -INF], [INF, INF, 0], 0.25),
        ([0, 0, 0], [INF, INF, INF], 0.125),
        ([1, -INF, -INF], [INF, INF, INF], 0.0),
        ([-INF, -INF, -INF], [INF, INF, -1], 0.0),
    ],
)
def test_exact_fractions_of_a_ball(lo, hi, fraction):
    assert _volume([0, 0, 0], 1.0, lo, hi) == pytest.approx(fraction * BALL, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("height", [-0.999, -0.3, 0.0, 0.7, 0.999999])
def test_spherical_cap(height):
    cap = np.pi * (1 - height) ** 2 * (2 + height) / 3  # cap above z = height, r = 1
    assert _volume([0, 0, 0], 1.0, [-INF, -INF, height], [INF, INF, INF]) == pytest.approx(
        cap, rel=1e-10, abs=1e-15
    )


def test_cube_inside_the_ball():
    assert _volume([0, 0, 0], 1.0, [-0.5] * 3, [0.5] * 3) == pytest.approx(1.0, rel=1e-12)


@given(
    point=st.tuples(*[st.floats(-0.99, 0.99)] * 3),
    radius=st.floats(1e-3, 1e3),
)
def test_eight_orthants_through_any_point_add_up_to_the_ball(point, radius):
    p = np.array(point) * radius / np.sqrt(3)
    total = 0.0
    for corner in np.ndindex(2, 2, 2):
        lo = np.where(np.array(corner) == 0, -INF, p)
        hi = np.where(np.array(corner) == 0, p, INF)
        total += _volume([0, 0, 0], radius, lo, hi)
    assert total == pytest.approx(BALL * radius**3, rel=1e-7)


@given(cuts=st.lists(st.floats(-1.2, 1.2), min_size=1, max_size=6))
def test_boxes_tiling_space_add_up_to_the_ball(cuts):
    # Slabs in x times finite cut boxes: any tiling of space sums to the whole volume.
    edges = np.concatenate([[-INF], np.sort(cuts), [INF]])
    total = sum(
        _volume([0.1, -0.2, 0.3], 1.0, [edges[k], -0.4, -INF], [edges[k + 1], INF, INF])
        + _volume([0.1, -0.2, 0.3], 1.0, [edges[k], -INF, -INF], [edges[k + 1], -0.4, INF])
        for k in range(len(edges) - 1)
    )
    assert total == pytest.approx(BALL, rel=1e-7)


def test_tiny_and_degenerate_inputs():
    assert sphere_box_volume(np.empty((0, 3)), np.empty(0), np.zeros(3), np.ones(3)).shape == (0,)
    # A ball tangent to a face from outside contributes nothing, from inside everything.
    assert _volume([0, 0, -1], 1.0, [-INF, -INF, 0], [INF] * 3) == 0.0
    assert _volume([0, 0, 1], 1.0, [-INF, -INF, 0], [INF] * 3) == pytest.approx(BALL)
    # Very small ball far from the origin: no cancellation into negative or NaN volume.
    v = _volume([1e6, 1e6, 1e6], 1e-6, [1e6, 1e6 - 1, 1e6 - 1], [INF] * 3)
    assert v == pytest.approx(0.5 * BALL * 1e-18, rel=1e-6)


def test_disc_rectangle_area_never_negative_or_above_the_disc():
    rng = np.random.default_rng(1)
    n = 2000
    lo = np.array([-0.3, -0.2])
    hi = np.array([0.4, 0.9])
    rho = rng.uniform(0, 2, n)
    area = disc_rectangle_area(rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rho, lo, hi)
    assert np.all(np.isfinite(area))
    assert np.all(area >= 0)
    assert np.all(area <= np.minimum(np.pi * rho**2, np.prod(hi - lo)) * (1 + 1e-12))


def test_minimum_image():
    delta = np.array([[9.0, -9.5, 30.0], [4.9, 5.1, 0.0]])
    np.testing.assert_allclose(minimum_image(delta.copy(), (10.0, 10.0)),
                               [[-1.0, 0.5, 30.0], [4.9, -4.9, 0.0]])
    np.testing.assert_array_equal(minimum_image(delta.copy(), None), delta)
