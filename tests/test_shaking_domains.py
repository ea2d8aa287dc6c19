"""The domain-decomposed shaking chain (ShakeSettings(domains=...)): kernel against its
reference, the same result whatever the number of threads, the guarantees of a cycle."""

from dataclasses import replace

import numba
import numpy as np
import pytest
from shaking_reference import unstable_grains

import bridges as br
from bridges._reference import shaking as reference
from bridges.shaking import ShakeSettings, deposit, shake, shake_iter
from bridges.shaking import _kernels as kernels
from bridges.shaking._simulate import _Run

# Two slabs of six cell columns: the narrowest box the default steps allow, small enough
# for the reference's brute-force neighbour searches.
STRIP = ShakeSettings(box=(12.5, 3.0), domains=2)
# Four slabs, two per colour: both threads at work.
WIDE = ShakeSettings(box=(25.0, 4.0), domains="auto")


@pytest.fixture(scope="module")
def strip_bed():
    return deposit(45, 3, replace(STRIP, domains=0))


@pytest.fixture(scope="module")
def wide_bed():
    return deposit(400, 5, replace(WIDE, domains=0))


@pytest.mark.parametrize("events", [False, True])
@pytest.mark.parametrize("amplitude", [0.0, 0.1])
def test_cycle_matches_reference(strip_bed, amplitude, events):
    _check_against_reference(strip_bed, amplitude, (5, 0.1, 0.3), events)


@pytest.mark.parametrize("mc", [(60, 0.03, 0.5), (30, 0.3, 0.0)])
def test_long_mc_phase_matches_reference(strip_bed, mc):
    # Verlet rows rebuilt grain by grain and joined to their members' rows, in both slabs
    _check_against_reference(strip_bed, 0.05, mc)


def _check_against_reference(bed, amplitude, mc, events=False):
    pos = np.ascontiguousarray(bed.centres).copy()
    expected = pos.copy()
    radii = np.ascontiguousarray(bed.radii)
    mobile = ~bed.fixed
    stats, expected_stats = np.zeros(kernels.N_STATS), np.zeros(kernels.N_STATS)
    state, expected_state = np.array([77], dtype=np.uint64), np.array([77], dtype=np.uint64)
    settings = replace(STRIP, mc_sweeps=mc[0], mc_step=mc[1], mc_bias=mc[2])
    run = _Run(bed, settings)
    assert run.slabs == 2
    args = (12.5, 3.0, amplitude, *mc, 0.3, 0.05, 1e-3, events, 1000, run.slabs,
            run.capacity)
    kernels.shake_cycle_domains(pos, radii, mobile, *args, state, stats)
    assert stats[kernels.STAT_OVERFLOW] == 0
    reference.shake_cycle_domains(expected, radii, mobile, *args, expected_state,
                                  expected_stats)
    np.testing.assert_array_equal(stats, expected_stats)
    assert stats[kernels.STAT_STUCK] == stats[kernels.STAT_LEFT] == 0
    assert stats[kernels.STAT_MOVES] > (5 if events else 20)
    assert state[0] == expected_state[0]
    np.testing.assert_allclose(pos, expected, rtol=0, atol=1e-9)


def test_a_different_chain_from_the_serial_one(strip_bed):
    serial = shake(strip_bed, 0.1, 1, seed=4, settings=replace(STRIP, domains=0))
    domains = shake(strip_bed, 0.1, 1, seed=4, settings=STRIP)
    assert not np.array_equal(serial.centres, domains.centres)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
def test_same_result_whatever_the_number_of_threads(wide_bed):
    assert _Run(wide_bed, WIDE).slabs == 4
    results = []
    threads = numba.get_num_threads()
    try:
        for count in (1, 2):
            numba.set_num_threads(count)
            results.append(shake(wide_bed, 0.05, 3, seed=8, settings=WIDE).centres)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(results[0], results[1])


@pytest.mark.parametrize("moves", ["steps", "events"])
def test_every_cycle_ends_stable_without_overlaps(wide_bed, moves):
    settings = replace(WIDE, settle_moves=moves)
    for _, state in shake_iter(wide_bed, 0.1, 3, seed=5, settings=settings):
        assert br.overlaps(state).max_depth <= 1e-9
        assert len(unstable_grains(state)) == 0


def test_resuming_is_seamless(strip_bed):
    half = shake(strip_bed, 0.05, 2, seed=2, settings=STRIP)
    resumed = shake(half, 0.05, 2, seed=2, settings=STRIP, start_cycle=2)
    assert resumed == shake(strip_bed, 0.05, 4, seed=2, settings=STRIP)


@pytest.mark.parametrize("domains, error", [
    (3, ValueError), (-2, ValueError), ("many", ValueError), (True, TypeError),
    (2.0, TypeError), (None, TypeError),
])
def test_bad_domains_are_refused(domains, error):
    with pytest.raises(error, match="domains"):
        ShakeSettings(domains=domains)


def test_domains_need_collective_settling():
    with pytest.raises(ValueError, match="collective"):
        ShakeSettings(domains="auto", settling="layered")


@pytest.mark.parametrize("domains", ["auto", 2, 6])
def test_a_box_too_narrow_for_the_slabs_is_refused(strip_bed, domains):
    narrow = deposit(20, 1, ShakeSettings(box=(8.0, 3.0)))
    bed = narrow if domains != 6 else strip_bed
    with pytest.raises(ValueError, match="slabs"):
        shake(bed, 0.05, 1, seed=1, settings=replace(STRIP, domains=domains))
