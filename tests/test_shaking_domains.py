"""The domain-decomposed shaking chain (ShakeSettings(domains=...)): the same result
whatever the number of threads, the guarantees of a cycle, validation. Its kernel is checked
against its reference in test_shaking.py, beside the serial one."""

from dataclasses import replace

import numba
import numpy as np
import pytest
from shaking_reference import unstable_grains

import bridges as br
from bridges.shaking import ShakeSettings, deposit, shake, shake_iter
from bridges.shaking._simulate import _Run

# Two slabs of six cell columns: the narrowest box the default steps allow.
STRIP = ShakeSettings(box=(12.5, 3.0), domains=2)
# Four slabs, two per colour: both threads at work.
WIDE = ShakeSettings(box=(25.0, 4.0), domains="auto")


@pytest.fixture(scope="module")
def strip_bed():
    return deposit(45, 3, replace(STRIP, domains=0))


@pytest.fixture(scope="module")
def wide_bed():
    return deposit(400, 5, replace(WIDE, domains=0))


def test_a_different_chain_from_the_serial_one(strip_bed):
    serial = shake(strip_bed, 0.1, 1, seed=4, settings=replace(STRIP, domains=0))
    domains = shake(strip_bed, 0.1, 1, seed=4, settings=STRIP)
    assert not np.array_equal(serial.centres, domains.centres)


@pytest.mark.slow  # three cycles of 400 grains, twice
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


# the default moves in the fast tier, the exact contact events in the slow one
@pytest.mark.parametrize("moves", ["steps", pytest.param("events", marks=pytest.mark.slow)])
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
