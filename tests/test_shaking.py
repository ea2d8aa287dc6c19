"""The shaking simulation: kernels against their reference, stability, determinism, control."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import nnls
from shaking_reference import mutual_pair_members, unstable_grains

import bridges as br
from bridges._reference import shaking as reference
from bridges.shaking import (
    ShakeSettings,
    _kernels_descent,
    _kernels_random,
    deposit,
    load_state,
    save_state,
    shake,
    shake_iter,
)
from bridges.shaking import _kernels as kernels
from bridges.shaking._simulate import _Run

SMALL = ShakeSettings(box=(4.0, 4.0))
MEDIUM = ShakeSettings(box=(5.0, 5.0))


@pytest.fixture(scope="module")
def small_bed():
    return deposit(50, 3, SMALL)


@pytest.fixture(scope="module")
def medium_bed():
    return deposit(300, 7, MEDIUM)


# ------------------------------------------------------------------ kernels vs reference
def test_random_stream_matches_reference():
    state = np.array([2**64 - 5], dtype=np.uint64)
    python = reference.SplitMix64(2**64 - 5)
    for _ in range(100):
        assert int(_kernels_random.next_u64(state)) == python.next_u64()
    assert _kernels_random.uniform(state) == python.uniform()


def test_random_base_matches_reference():
    xy = kernels.random_base(4.0, 3.0, 1.0, 2000, np.array([9], dtype=np.uint64))
    expected = reference.random_base(4.0, 3.0, 1.0, 2000, np.array([9], dtype=np.uint64))
    np.testing.assert_array_equal(xy, expected)
    assert len(xy) >= 6


@given(st.integers(0, 7), st.integers(0, 2**32))
def test_cone_residual_matches_nnls(k, seed):
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(k, 3))
    normals[:, 2] += rng.uniform(-0.5, 1.5)  # mostly pointing up, as supports do
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    g = np.empty(3)
    active = np.empty(2, dtype=np.int64)
    held = _kernels_descent.cone_residual(np.ascontiguousarray(normals), k, g, active)
    expected, _, supports = reference.cone_residual(normals)
    np.testing.assert_allclose(g, expected, atol=1e-9)
    if held:
        assert np.linalg.norm(expected) < 1e-9
    elif np.linalg.norm(expected) > 1e-6:  # a clear descent: the same supports
        assert sorted(active[active >= 0]) == sorted(supports)
    if k:
        residual = nnls(normals.T, np.array([0.0, 0.0, 1.0]))[1]
        assert held or residual > 1e-9


@pytest.fixture(scope="module")
def small_polydisperse_bed():
    return deposit(40, 5, SMALL, diameters=lambda rng, n: rng.uniform(0.7, 1.3, n))


# The fast tier runs six of the 24 cases, in which every level of each parameter meets every
# level of every other (a pairwise covering); the other 18 repeat those pairs in other triples
# at ~0.2 s each against the pure-Python reference: slow tier.
_PAIRWISE_CYCLES = {
    ("small_bed", "collective", 0.0, False), ("small_polydisperse_bed", "collective", 0.1, True),
    ("small_bed", "sequential", 0.1, True), ("small_polydisperse_bed", "sequential", 0.0, False),
    ("small_bed", "layered", 0.0, True), ("small_polydisperse_bed", "layered", 0.1, False),
}


@pytest.mark.parametrize("bed, settling, amplitude, events", [
    pytest.param(bed, settling, amplitude, events, id=f"{bed}-{amplitude}-{settling}-{events}",
                 marks=() if (bed, settling, amplitude, events) in _PAIRWISE_CYCLES
                 else pytest.mark.slow)
    for bed in ("small_bed", "small_polydisperse_bed") for amplitude in (0.0, 0.1)
    for settling in ("collective", "sequential", "layered") for events in (False, True)])
def test_cycle_matches_reference(request, bed, settling, amplitude, events):
    _check_cycle_against_reference(request.getfixturevalue(bed), settling == "sequential",
                                   amplitude, mc=(5, 0.1, 0.3), events=events,
                                   layer=1.0 if settling == "layered" else 0.0)


def test_the_lift_after_the_dilation_matches_reference():
    # Small grains between base grains of diameter 2: the dilation pushes one of this bed
    # into a base grain (0.007 d), and both lift it clear alike.
    bed = deposit(40, 5, replace(SMALL, base_diameter=2.0),
                  diameters=lambda rng, n: rng.uniform(0.7, 1.3, n))
    dilated = bed.centres.copy()
    dilated[~bed.fixed, 2] *= 1.1
    pushed = br.overlaps(br.Packing(dilated, bed.radii, box=bed.box, floor=0.0,
                                    fixed=bed.fixed, max_overlap=None))
    assert any(bed.fixed[i] != bed.fixed[j] for i, j in pushed.pairs)
    _check_cycle_against_reference(bed, False, 0.1, mc=(5, 0.1, 0.3))


@pytest.mark.parametrize("mc", [(60, 0.03, 0.5), (30, 0.3, 0.0)])
def test_long_mc_phase_matches_reference(small_bed, mc):
    # Many MC moves: the kernel tests overlaps on Verlet rows and rebuilds them grain by
    # grain (every few moves with the long steps, rarely with the short ones).
    _check_cycle_against_reference(small_bed, False, 0.05, mc=mc)


def _check_cycle_against_reference(bed, sequential, amplitude, mc, events=False, layer=0.0):
    args = (4.0, 4.0, amplitude, *mc, 0.3, 0.05, 1e-3, sequential, layer, events, 1000,
            _Run(bed, SMALL).capacity)
    _check_against_reference("shake_cycle", bed, args, events)


# A row of supports no record writes (neither a grain nor FLOOR nor NO_SUPPORT).
UNRECORDED = -7


def _check_against_reference(cycle, bed, args, events):
    """The kernel ``cycle`` and its reference, same arguments after (pos, radii, mobile),
    recording the supports of the settling."""
    pos = np.ascontiguousarray(bed.centres).copy()
    expected = pos.copy()
    radii = np.ascontiguousarray(bed.radii)
    mobile = ~bed.fixed
    stats, expected_stats = np.zeros(kernels.N_STATS), np.zeros(kernels.N_STATS)
    state, expected_state = np.array([77], dtype=np.uint64), np.array([77], dtype=np.uint64)
    supports = np.full((len(radii), 3), UNRECORDED, dtype=np.int64)
    expected_supports = supports.copy()
    getattr(kernels, cycle)(pos, radii, mobile, *args, supports, state, stats)
    assert stats[kernels.STAT_OVERFLOW] == 0
    getattr(reference, cycle)(expected, radii, mobile, *args, expected_supports,
                              expected_state, expected_stats)
    np.testing.assert_array_equal(stats, expected_stats)
    np.testing.assert_array_equal(supports, expected_supports)
    # every mobile grain was found stable at least once, no fixed grain was visited
    assert np.all(supports[mobile] != UNRECORDED) and np.all(supports[~mobile] == UNRECORDED)
    assert stats[kernels.STAT_STUCK] == stats[kernels.STAT_LEFT] == 0
    assert stats[kernels.STAT_MOVES] > (5 if events else 20)  # one event move does many steps
    assert state[0] == expected_state[0]  # both drew the same numbers of the stream
    np.testing.assert_allclose(pos, expected, rtol=0, atol=1e-9)


# Two slabs of six cell columns: the narrowest box the domain chain allows at the default
# steps, small enough for the reference's brute-force neighbour searches.
STRIP = ShakeSettings(box=(12.5, 3.0), domains=2)


@pytest.fixture(scope="module")
def strip_bed():
    return deposit(45, 3, replace(STRIP, domains=0))


@pytest.mark.parametrize("amplitude, mc, events", [
    (0.0, (5, 0.1, 0.3), False), (0.1, (5, 0.1, 0.3), False), (0.0, (5, 0.1, 0.3), True),
    (0.1, (5, 0.1, 0.3), True),
    # long MC phases: Verlet rows rebuilt grain by grain and joined, in both slabs (the
    # reference's brute force takes seconds: slow tier)
    pytest.param(0.05, (60, 0.03, 0.5), False, marks=pytest.mark.slow),
    pytest.param(0.05, (30, 0.3, 0.0), False, marks=pytest.mark.slow),
])
def test_domain_cycle_matches_reference(strip_bed, amplitude, mc, events):
    run = _Run(strip_bed, replace(STRIP, mc_sweeps=mc[0], mc_step=mc[1], mc_bias=mc[2]))
    assert run.slabs == 2
    args = (12.5, 3.0, amplitude, *mc, 0.3, 0.05, 1e-3, events, 1000, run.slabs, run.capacity)
    _check_against_reference("shake_cycle_domains", strip_bed, args, events)


@pytest.mark.parametrize("moves, most_moves", [("steps", 60), ("events", 6)])
def test_a_grain_rolls_off_a_sphere_to_the_floor(moves, most_moves):
    # Off the top of a fixed grain: along its meridian to its equator, at floor height; an
    # arc of 1.52 d, in moves of at most fall_step = 0.3 d when exact.
    top = np.array([2.0 + 0.05, 2.0, 0.5 + np.sqrt(1.0 - 0.05**2)])
    packing = br.Packing([[2.0, 2.0, 0.5], top], 0.5, box=(4.0, 4.0), floor=0.0,
                         fixed=[True, False])
    engine = _Run(packing, ShakeSettings(box=(4.0, 4.0), settle_moves=moves))
    engine.cycle(0.0, np.array([1], dtype=np.uint64), mc_sweeps=0)
    assert 1 <= engine.stats[kernels.STAT_MOVES] <= most_moves
    end = engine.pos[1]
    assert end[2] == pytest.approx(0.5, abs=1e-3)
    if moves == "events":
        np.testing.assert_allclose(end, [3.0, 2.0, 0.5], rtol=0, atol=1e-12)



def test_the_dilation_does_not_push_a_small_grain_into_the_big_base_grains():
    # The run (a fidelity knob) that once left an overlap of 0.0013 d after cycle 6: a grain
    # of radius 0.5 lying lower than the centre of a base grain of radius 1 was pushed into
    # it by the dilation; it is now lifted clear (kernel and reference alike, see
    # test_cycle_matches_reference).
    side = 10.0 * np.sqrt(500 / 1630)
    settings = ShakeSettings(box=(side, side), base_diameter=2.0)
    shaken = br.simulate(n=500, amplitude=0.0372, cycles=6, seed=4838355478229313824,
                         settings=settings)
    assert br.overlaps(shaken).max_depth <= 1e-9

# ---------------------------------------------------------------------------- guarantees
def _check_state(packing):
    assert br.overlaps(packing).max_depth <= 1e-9
    assert len(unstable_grains(packing)) == 0


@pytest.mark.parametrize("moves", ["steps", "events"])
def test_every_cycle_ends_stable_without_overlaps(medium_bed, moves):
    _check_state(medium_bed)
    seen = []
    settings = ShakeSettings(box=(5.0, 5.0), settle_moves=moves)
    for cycle, state in shake_iter(medium_bed, 0.1, 4, seed=5, settings=settings):
        _check_state(state)
        seen.append(cycle)
    assert seen == [1, 2, 3, 4]
    assert np.array_equal(state.fixed, medium_bed.fixed)
    np.testing.assert_array_equal(state.centres[state.fixed], medium_bed.centres[state.fixed])


@pytest.mark.parametrize("settling", ["sequential", "layered"])
def test_sequential_and_layered_settling_are_stable_too(medium_bed, settling):
    settings = ShakeSettings(box=(5.0, 5.0), settling=settling)
    _check_state(shake(medium_bed, 0.1, 2, seed=5, settings=settings))


def test_polydisperse_grains_are_stable():
    def diameters(rng, n):  # 300 +- 50 um beads, in units of the mean diameter
        return np.clip(rng.normal(1.0, 50 / 300, n), 0.6, 1.4)

    packing = br.simulate(n=250, amplitude=0.1, cycles=3, seed=2, settings=MEDIUM,
                          diameters=diameters)
    mobile = ~packing.fixed
    assert packing.radii[mobile].std() > 0.05
    _check_state(packing)


def test_the_mc_phase_moves_grains(medium_bed):
    before = medium_bed.centres
    after = shake(medium_bed, 0.0, 1, seed=1, settings=MEDIUM).centres
    assert np.abs(after - before).max() > 0.01


# --------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("moves", ["steps", "events"])
def test_same_seed_same_packing_and_resuming_is_seamless(medium_bed, moves):
    settings = ShakeSettings(box=(5.0, 5.0), settle_moves=moves)
    once = shake(medium_bed, 0.1, 4, seed=11, settings=settings)
    again = shake(medium_bed, 0.1, 4, seed=11, settings=settings)
    assert once == again
    assert once != shake(medium_bed, 0.1, 4, seed=12, settings=settings)
    half = shake(medium_bed, 0.1, 2, seed=11, settings=settings)
    assert shake(half, 0.1, 2, seed=11, settings=settings, start_cycle=2) == once


def test_simulate_is_reproducible_and_takes_a_generator():
    a = br.simulate(n=60, amplitude=0.2, cycles=2, seed=3, settings=SMALL)
    b = br.simulate(n=60, amplitude=0.2, cycles=2, seed=3, settings=SMALL)
    assert a == b
    c = br.simulate(n=60, amplitude=0.2, cycles=2, seed=np.random.default_rng(3),
                    settings=SMALL)
    d = br.simulate(n=60, amplitude=0.2, cycles=2, seed=np.random.default_rng(3),
                    settings=SMALL)
    assert c == d
    assert int((~a.fixed).sum()) == 60 and a.fixed.sum() > 5


def test_callback_every_k_cycles(small_bed):
    calls = []
    shake(small_bed, 0.1, 5, seed=1, settings=SMALL, every=2,
          callback=lambda cycle, p: calls.append((cycle, len(p))))
    assert calls == [(2, len(small_bed)), (4, len(small_bed))]


# ----------------------------------------------------------------------------- physics
@pytest.fixture(scope="module")
def phi_by_amplitude(medium_bed):
    # The medium bed (300 grains), 30 cycles, the mean of the last 15: a third of the work
    # of 450 grains over 40 cycles, and the same margin (phi differs by 0.024-0.031 over
    # shaking seeds 1, 2, 3, 8 against the 0.01 asked; 0.029 at 450 grains).
    result = {}
    for amplitude in (0.3, 0.02):
        phis = [p.packing_fraction(margin=2)
                for _, p in shake_iter(medium_bed, amplitude, 30, seed=8, settings=MEDIUM)][15:]
        result[amplitude] = np.mean(phis)
    return result


def test_steady_state_phi_decreases_with_amplitude(phi_by_amplitude):
    assert phi_by_amplitude[0.3] < phi_by_amplitude[0.02] - 0.01


def _bridge_members(packing):
    """Grains in bridges (mutually stabilising), at the settling's contact tolerance."""
    return br.find_bridges(packing, tol=MEDIUM.contact_eps).label >= 0


def test_library_bridges_agree_with_the_independent_reference(medium_bed):
    # two implementations of the same rules, written apart: bridges.find_bridges and the
    # plain-NumPy reference of the shaking tests
    packing = shake(medium_bed, 0.1, 3, seed=5, settings=MEDIUM)
    np.testing.assert_array_equal(_bridge_members(packing), mutual_pair_members(packing))


def test_bridges_with_collective_settling_and_almost_none_with_sequential(medium_bed):
    fractions = {}
    for mode, layer in (("collective", 2.0), ("sequential", 2.0), ("layered", 0.3),
                        ("layered", 100.0)):
        settings = ShakeSettings(box=(5.0, 5.0), settling=mode, settling_layer=layer)
        packing = shake(medium_bed, 0.1, 3, seed=2, settings=settings)
        fractions[mode, layer] = _bridge_members(packing)[~packing.fixed].mean()
    assert fractions["collective", 2.0] > 0.5
    assert fractions["sequential", 2.0] < 0.08
    # layers thinner than a grain come close to sequential settling
    assert fractions["layered", 0.3] < 0.5 * fractions["collective", 2.0]
    # one layer holding the whole bed is collective settling (the same schedule)
    assert fractions["layered", 100.0] == fractions["collective", 2.0]


# ------------------------------------------------------------------------- state files
def test_saved_state_resumes_and_loads_as_a_packing(tmp_path, small_bed):
    path = tmp_path / "run.npz"
    settings = ShakeSettings(box=(4.0, 4.0), mc_sweeps=7, settling="sequential")
    save_state(path, small_bed, cycle=12, seed=2**63 + 5, amplitude=0.25, settings=settings)
    packing, state = load_state(path)
    assert packing == small_bed == br.load(path)
    assert state == {"cycle": 12, "seed": 2**63 + 5, "amplitude": 0.25, "settings": settings}
    with pytest.raises(ValueError, match="not a saved simulation"):
        small_bed.save(tmp_path / "plain.npz")
        load_state(tmp_path / "plain.npz")


def test_packing_save_extra_arrays(tmp_path, small_bed):
    path = tmp_path / "extra.npz"
    small_bed.save(path, extra={"note": np.arange(3)})
    assert br.load(path) == small_bed
    with np.load(path) as archive:
        np.testing.assert_array_equal(archive["note"], np.arange(3))
    with pytest.raises(ValueError, match="free string key"):
        small_bed.save(path, extra={"radii": np.arange(3)})
    with pytest.raises(ValueError, match=r"only be saved to \.npz"):
        small_bed.save(tmp_path / "x.csv", extra={"note": 1})
    with pytest.raises(ValueError, match="objects"):
        small_bed.save(path, extra={"note": np.array([None])})


# ---------------------------------------------------------------------------- validation
@pytest.mark.parametrize("change", [
    {"mc_sweeps": -1}, {"mc_step": 0.0}, {"mc_bias": 1.5}, {"roll_step": 0.5},
    {"settling": "both"}, {"settle_moves": "jumps"}, {"box": (1.0, -2.0)},
    {"contact_eps": 0.2}, {"gas_spacing": 1.0},
])
def test_bad_settings_are_refused(change):
    with pytest.raises(ValueError):
        ShakeSettings(**change)


def test_bad_calls_are_refused(small_bed):
    with pytest.raises(ValueError, match="amplitude"):
        shake(small_bed, -0.1, 1, seed=1)
    with pytest.raises(ValueError, match="seed"):
        shake(small_bed, 0.1, 1, seed=-1)
    with pytest.raises(ValueError, match="cycles"):
        shake(small_bed, 0.1, 1.5, seed=1)
    with pytest.raises(ValueError, match="periodic"):
        shake(br.Packing(small_bed.centres, small_bed.radii, floor=0.0), 0.1, 1, seed=1)
    overlapping = br.Packing([[1, 1, 1], [1, 1, 1.5]], 0.5, box=(4, 4), floor=0.0)
    with pytest.raises(ValueError, match="overlaps"):
        shake(overlapping, 0.1, 1, seed=1)
    with pytest.raises(ValueError, match="diameters"):
        deposit(10, 1, SMALL, diameters=np.ones(3))


# ---------------------------------------------------------------------------- regression
def test_seeded_run_regression(num_regression, medium_bed):
    packing = shake(medium_bed, 0.1, 3, seed=21, settings=MEDIUM)
    mobile = ~packing.fixed
    num_regression.check(
        {"phi": packing.packing_fraction(margin=2),
         "mean_height": packing.centres[mobile, 2].mean(),
         "mutual_members": int(_bridge_members(packing)[mobile].sum()),
         "base_grains": int(packing.fixed.sum())},
        default_tolerance={"rtol": 1e-9, "atol": 1e-12})


@pytest.mark.slow
def test_paper_size_cycles_are_stable():
    start = deposit(1630, 3)
    _check_state(start)
    packing = shake(start, 0.03, 5, seed=3)
    _check_state(packing)
    assert start.packing_fraction() < packing.packing_fraction() < 0.64


@pytest.mark.parametrize("moves", ["steps", "events"])
@pytest.mark.parametrize("name", ["stalled_state", "stuck_state"])
def test_states_that_once_failed_settle(name, moves):
    # States (with the cycle's random state) on which settling once failed: a grain pinched
    # between two nearly opposite contacts made zero-length moves for ever (stalled), or
    # was blocked by the rounding of its direction into one of them (stuck).
    path = Path(__file__).with_name("test_shaking") / f"{name}.npz"
    packing = br.load(path)
    with np.load(path) as archive:
        state = archive["kernel_state"].copy()
        amplitude = float(archive["amplitude"]) if "amplitude" in archive else 0.3
        sweeps, step, bias = archive["mc"] if "mc" in archive else (20, 0.1, 0.3)
    settings = ShakeSettings(max_settle_sweeps=2000, mc_sweeps=int(sweeps),
                             mc_step=float(step), mc_bias=float(bias), settle_moves=moves)
    engine = _Run(packing, settings)
    engine.cycle(amplitude, state)
    _check_state(engine.packing())


def test_the_python_engine_runs_the_same_simulation():
    settings = ShakeSettings(box=(4.0, 4.0), mc_sweeps=3)
    fast = br.simulate(n=12, amplitude=0.05, cycles=1, seed=3, settings=settings,
                       record_supports=True)
    slow = br.simulate(n=12, amplitude=0.05, cycles=1, seed=3, settings=settings,
                       engine="python", record_supports=True)
    np.testing.assert_allclose(slow.centres, fast.centres, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(slow.fixed, fast.fixed)
    np.testing.assert_array_equal(slow.supports, fast.supports)
    with pytest.raises(ValueError, match="engine"):
        br.simulate(n=12, amplitude=0.05, cycles=1, seed=3, settings=settings, engine="gpu")


@pytest.mark.parametrize("seed", [np.random.SeedSequence(4), np.random.default_rng(4), None])
def test_every_kind_of_seed_runs(seed):
    packing = deposit(10, seed, SMALL)
    assert int((~packing.fixed).sum()) == 10


@pytest.mark.parametrize("seed, error", [(-1, ValueError), (1.5, TypeError), ("1", TypeError),
                                         (True, TypeError)])
def test_bad_seeds_are_refused(seed, error):
    with pytest.raises(error, match="seed"):
        deposit(10, seed, SMALL)


def test_diameter_sd_draws_a_truncated_gaussian_of_mean_one():
    settings = br.ShakeSettings(box=(6.0, 6.0), diameter_sd=0.15)
    bed = deposit(300, 2, settings)
    diameters = 2 * bed.radii[~bed.fixed]
    assert abs(diameters.mean() - 1) < 0.03
    assert 0.12 < diameters.std() < 0.17
    assert np.all(np.abs(diameters - 1) <= 3 * 0.15)
    assert np.array_equal(deposit(300, 2, settings).radii, bed.radii)  # seeded
    given = deposit(20, 2, settings, diameters=np.full(20, 0.9))
    assert np.all(given.radii[~given.fixed] == 0.45)  # explicit diameters win


@pytest.mark.parametrize("bad", [-0.1, 0.34, float("nan")])
def test_diameter_sd_is_checked(bad):
    with pytest.raises(ValueError, match="diameter_sd"):
        br.ShakeSettings(diameter_sd=bad)


# ------------------------------------------------------------------------ recorded supports
@pytest.mark.parametrize("settings", [MEDIUM, replace(MEDIUM, settle_moves="events")])
def test_recording_supports_changes_nothing_else(medium_bed, settings):
    plain = shake(medium_bed, 0.05, 2, seed=3, settings=settings)
    recorded = shake(medium_bed, 0.05, 2, seed=3, settings=settings, record_supports=True)
    assert type(plain) is br.Packing and isinstance(recorded, br.shaking.SettledPacking)
    assert recorded == plain
    rows = recorded.supports
    assert np.all(rows[recorded.fixed] == br.FLOOR)
    grains = rows[:, 0] >= 0
    assert grains.mean() > 0.9
    # a recorded triplet is three distinct grains touching the grain (within contact_eps)
    touching = br.contacts(recorded, tol=2 * settings.contact_eps)
    pairs = {tuple(p) for p in np.sort(touching, axis=1).tolist()}
    for i in np.flatnonzero(grains)[:50]:
        assert len(set(rows[i])) == 3
        assert all(tuple(sorted((i, int(j)))) in pairs for j in rows[i])


def test_recorded_supports_make_bridges(medium_bed):
    recorded = shake(medium_bed, 0.05, 2, seed=3, settings=MEDIUM, record_supports=True)
    bs = br.bridges_from_triplets(recorded, recorded.supports)
    assert bs.supports.rule == "given" and len(bs) > 0
    assert 0.0 < bs.fraction_in_bridges < 1.0


def test_record_constants_are_the_bridge_finders():
    from bridges.shaking import _kernels_settle

    assert (_kernels_settle.FLOOR, _kernels_settle.NO_SUPPORT) == (br.FLOOR, br.NO_SUPPORT)


def test_record_supports_must_be_a_bool(small_bed):
    with pytest.raises(TypeError, match="record_supports"):
        shake(small_bed, 0.05, 1, seed=1, settings=SMALL, record_supports=1)
