"""The numba kernels of bridge identification against their plain-Python reference."""

import numpy as np
import pytest
from engines import bind_references

import bridges as br
from bridges import _bridge_kernels as kernels
from bridges._clusters import bridges_from_supports
from bridges._descriptors import DescriptorOptions
from bridges._reference import bridges as reference
from bridges._supports import RULES
from bridges.datasets import jittered_fcc

PACKINGS = [
    (jittered_fcc((4, 4, 3), jitter, seed), tol)
    for seed, jitter, tol in [(1, 0.04, 0.02), (2, 0.06, 0.05), (3, 0.08, 0.05)]
] + [(jittered_fcc((4, 4, 3), 0.06, 4, periodic=False), 0.02)]


def _kernel_inputs(packing, tol):
    network = br.contact_network(packing, tol=tol)
    grounded = packing.fixed | network.touches_floor
    lx, ly = packing.box or (0.0, 0.0)
    return (np.ascontiguousarray(packing.centres), np.ascontiguousarray(packing.radii),
            float(lx), float(ly), np.ascontiguousarray(network.indptr),
            np.ascontiguousarray(network.neighbours), grounded)


# the pure-Python oracle takes a second a case: the periodic and the walled packing in the
# fast tier, the two other periodic ones in the slow tier
@pytest.mark.parametrize("packing, tol", [
    case if k in (0, len(PACKINGS) - 1) else pytest.param(*case, marks=pytest.mark.slow)
    for k, case in enumerate(PACKINGS)])
@pytest.mark.parametrize("rule", sorted(RULES))
def test_stabilising_triplets_match_reference(packing, tol, rule):
    inputs = _kernel_inputs(packing, tol)
    args = (*inputs, RULES[rule], 1e-9, 1e-9, float(packing.radii.mean()))
    fast = kernels.stabilising_triplets(*args)
    slow = reference.stabilising_triplets(*args)
    np.testing.assert_array_equal(fast[0], slow[0])
    np.testing.assert_allclose(fast[1], slow[1], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(fast[2], slow[2])
    assert (fast[2] > 1).sum() > 10  # the rule really chose somewhere


@pytest.mark.parametrize("packing, tol", PACKINGS)
@pytest.mark.parametrize("options", [
    DescriptorOptions(),
    DescriptorOptions(axis="member-triangles", weighting="area"),
    DescriptorOptions(axis="pca", extension_axis="main-axis"),
    DescriptorOptions(extension_axis="main-axis"),
])
def test_bridge_descriptors_match_reference(monkeypatch, packing, tol, options):
    details = br.support_details(packing, tol=tol)
    fast = bridges_from_supports(packing, details, options)
    with monkeypatch.context() as patch:
        bind_references(patch, kernels, reference, ["bridge_descriptors"])
        slow = bridges_from_supports(packing, details, options)
    assert len(fast) > 3 and fast.n_linear > 0
    np.testing.assert_array_equal(fast.spans_box, slow.spans_box)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a.members, b.members)
        np.testing.assert_array_equal(a.base, b.base)
        np.testing.assert_allclose([a.base_extension, a.theta, a.end_to_end],
                                   [b.base_extension, b.theta, b.end_to_end],
                                   rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(a.link_angles, b.link_angles, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("packing, tol", PACKINGS[:1])
@pytest.mark.parametrize("engine", ["python", "reference"])
def test_the_other_engines_find_the_same_bridges(request, packing, tol, engine):
    """engine="python" (the kernels uncompiled) and the references in the kernels' place."""
    fast = br.find_bridges(packing, tol=tol)
    if engine == "reference":
        request.getfixturevalue("bridge_references")
    slow = br.find_bridges(packing, tol=tol, engine="python" if engine == "python" else "numba")
    np.testing.assert_array_equal(fast.supports.triplets, slow.supports.triplets)
    fast_table, slow_table = fast.table(), slow.table()
    for name in ("size", "kind", "n_base"):
        np.testing.assert_array_equal(fast_table[name], slow_table[name])
    for name in ("base_extension", "theta", "end_to_end"):
        np.testing.assert_allclose(fast_table[name], slow_table[name], rtol=1e-10, atol=1e-12)


def test_an_unknown_engine_is_refused():
    packing = PACKINGS[0][0]
    with pytest.raises(ValueError, match="engine"):
        br.find_bridges(packing, tol=0.02, engine="cuda")
    with pytest.raises(TypeError, match="engine"):
        br.supports(packing, tol=0.02, engine=None)


def test_mutual_pairs_on_a_small_example():
    triplets = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3],
                         [br.FLOOR] * 3, [br.NO_SUPPORT] * 3])
    assert br.mutual_pairs(triplets).tolist() == [[0, 1], [0, 2], [1, 2]]
    with pytest.raises(ValueError, match="outside"):
        br.mutual_pairs(np.array([[0, 1, 7]]))
