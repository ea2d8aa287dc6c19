import numpy as np
import pytest

import bridges as br
from bridges._compare import bridge_agreement, match_grains


def _packing(seed=3):
    return br.datasets.jittered_fcc((4, 4, 3), 0.06, seed)


def test_match_grains_recovers_a_permutation_across_the_periodic_boundary():
    packing = _packing()
    rng = np.random.default_rng(0)
    order = rng.permutation(len(packing))
    noisy = packing.centres[order] + rng.normal(scale=0.01, size=(len(packing), 3))
    noisy[:, 0] -= packing.box[0]  # a whole box away: the same place
    other = br.Packing(noisy, packing.radii[order])
    np.testing.assert_array_equal(match_grains(packing, other, 0.1), order)


def test_match_grains_leaves_lost_and_far_grains_unmatched():
    packing = _packing()
    kept = np.arange(1, len(packing))
    centres = packing.centres[kept].copy()
    centres[0] += [0.0, 0.0, 0.4]
    other = br.Packing(centres, 0.5)
    mapping = match_grains(packing, other, 0.2)
    assert mapping[0] == -1
    np.testing.assert_array_equal(mapping[1:], kept[1:])
    with pytest.raises(ValueError, match="max_distance"):
        match_grains(packing, other, 0.0)


def test_agreement_of_an_analysis_with_itself_and_with_a_damaged_copy():
    packing = _packing()
    reference = br.find_bridges(packing, tol=0.02)
    same = bridge_agreement(reference, br.find_bridges(packing, tol=0.02))
    assert same.same_members == same.same_members_and_base == len(reference)
    assert same.fraction_identical == 1.0
    # losing one member grain breaks its bridge and no other
    victim = int(reference[0].members[0])
    kept = np.delete(np.arange(len(packing)), victim)
    damaged = br.Packing(packing.centres[kept], packing.radii[kept], box=packing.box,
                         floor=packing.floor)
    agreement = bridge_agreement(reference, br.find_bridges(damaged, tol=0.02), mapping=kept)
    assert agreement.same_members <= len(reference) - 1
    assert agreement.same_members >= len(reference) // 2
    with pytest.raises(ValueError, match="mapping"):
        bridge_agreement(reference, br.find_bridges(damaged, tol=0.02))
