"""bridges.views: the typical-bridge rule and unwrapped bridge coordinates."""

import numpy as np
import pytest
from scenes import Scene, ring, star, zigzag_chain

import bridges as br
from bridges.views import typical_bridge, unwrapped

TOL = 1e-6


def _bridges_of(linear_sizes, with_complex=True):
    """A BridgeSet with linear chains of the given sizes and, optionally, a ring of 5 and a
    star of 4 (both complex), each far from the others."""
    scene = Scene()
    for k, n in enumerate(linear_sizes):
        zigzag_chain(scene, n, origin=(0.0, 10.0 * k))
    if with_complex:
        ring(scene, 5, centre=(30.0, 0.0))
        star(scene, centre=(30.0, 10.0))
    packing = scene.packing()
    scene.check(packing)
    return br.find_bridges(packing, tol=TOL)


def test_typical_bridge_is_of_lower_median_size_and_first_of_it():
    bs = _bridges_of([9, 5, 2, 4, 5, 3])
    linear = typical_bridge(bs, "linear")
    # sizes >= 4: 4, 5, 5, 9; lower median 5; two of them, the first in the set's order
    assert linear.kind == "linear" and linear.size == 5
    fives = [b for b in bs if b.kind == "linear" and b.size == 5]
    assert len(fives) == 2
    assert linear.members.min() == min(b.members.min() for b in fives)
    # complex: the star (4) and the ring (5): lower median 4
    assert typical_bridge(bs, "complex").size == 4
    assert typical_bridge(bs, "linear", min_size=2).size == 4  # 2, 3, 4, 5, 5, 9


def test_typical_bridge_refuses_what_it_cannot_choose():
    bs = _bridges_of([3, 4], with_complex=False)
    with pytest.raises(ValueError, match="no complex bridge of size >= 4"):
        typical_bridge(bs, "complex")
    with pytest.raises(ValueError, match="no linear bridge of size >= 5"):
        typical_bridge(bs, "linear", min_size=5)
    with pytest.raises(ValueError, match="kind must be one of"):
        typical_bridge(bs, "straight")
    with pytest.raises(ValueError, match="min_size"):
        typical_bridge(bs, "linear", min_size=1)
    with pytest.raises(TypeError, match="BridgeSet"):
        typical_bridge(bs.table(), "linear")


def test_unwrapped_keeps_a_bridge_whole_across_the_periodic_corner():
    # 7 members span 5.2 diameters: longer than half the 6 x 6 box
    scene = Scene()
    zigzag_chain(scene, 7, heading=0.6)
    free = scene.packing()
    reference = unwrapped(free, br.find_bridges(free, tol=TOL)[0])
    middle = (free.centres[:, :2].min(0) + free.centres[:, :2].max(0)) / 2
    wrapped = scene.packing(box=(6.0, 6.0), shift=(-middle[0], -middle[1], 0.0))
    bridge = br.find_bridges(wrapped, tol=TOL)[0]
    found = unwrapped(wrapped, bridge)
    # the same shape, up to one translation
    shift = found.members[0] - reference.members[0]
    np.testing.assert_allclose(found.members - shift, reference.members, atol=1e-9)
    np.testing.assert_allclose(found.base - shift, reference.base, atol=1e-9)
    # touching grains one diameter apart: backbone bonds and each base grain to a member
    bonds = found.members[found.backbone[:, 0]] - found.members[found.backbone[:, 1]]
    np.testing.assert_allclose(np.linalg.norm(bonds, axis=1), 1.0, atol=1e-6)
    gaps = np.linalg.norm(found.base[:, None] - found.members[None], axis=2).min(axis=1)
    np.testing.assert_allclose(gaps, 1.0, atol=1e-6)
    assert found.backbone.shape == (6, 2)


def test_unwrapped_refuses_a_bridge_of_another_packing():
    bs = _bridges_of([4], with_complex=False)
    small = br.Packing([[0.0, 0.0, 0.0], [0.0, 0.0, 2.0]], 0.5)
    with pytest.raises(ValueError, match="not all grains of this packing"):
        unwrapped(small, bs[0])
    with pytest.raises(TypeError, match="Bridge"):
        unwrapped(bs.packing, bs)
