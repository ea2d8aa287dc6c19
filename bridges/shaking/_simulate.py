"""Hybrid Monte Carlo shaking of hard spheres on a hard disordered base (algorithms.md §1).

One cycle (all micro-parameters are a reconstruction, hence :class:`ShakeSettings`):

1. **Dilation**: every mobile centre's height above the floor is multiplied by
   ``1 + amplitude``. This parts mobile grains from each other and from the fixed grains
   beneath them, but would push a mobile grain lying lower than a fixed grain's centre (a
   small grain between large base grains: ``base_diameter`` > 1 or polydisperse runs) into
   it; such a grain is lifted straight up until it overlaps nothing. Equal grains on the
   default base never lie that low, so nothing is lifted there.
2. **Random MC phase**: ``mc_sweeps`` sweeps, each visiting the mobile grains in random
   order; a trial move ``mc_step * (u_x, u_y, u_z - mc_bias)``, ``u ~ U(-1, 1)^3``, is accepted
   when it overlaps no grain and keeps the grain above the floor.
3. **Drop-and-roll settling**: a grain with contacts (gap below ``contact_eps`` times the sum
   of radii) whose normals' cone holds the vertical, or touching the floor, is stable.
   Otherwise it moves along the constrained steepest descent, minus the residual of the
   non-negative least squares of z-hat on its contact normals (free fall, rolling on one
   grain, rolling in a groove), by at most ``fall_step`` when free and ``roll_step`` when
   touching, stopped at the first collision; after a roll it drops vertically back onto its
   supports (``settle_moves="steps"``, default). With ``settle_moves="events"`` a move goes
   instead exactly along the descent path to the grain's next contact event, by at most
   ``fall_step`` along the path: straight down in free fall, along the great circle about
   its support when rolling on one grain (until its centre reaches the support's equator),
   along the circle about the line of centres when rolling in a groove (until a multiplier
   of the cone test reaches 0 or the circle's lowest point), stopped at the first new
   contact. A roll of ~1 d then takes one visit instead of ~20 steps of 0.05 d, but grains
   advance event by event rather than in small simultaneous steps: a different
   reconstruction of the settling, to be compared on its statistics (paper/simulation.md).
   In ``"collective"`` settling (default) every unstable grain takes one step per
   sweep, in random order, so that grains come to rest together and can hold one another
   (mutual stabilisation, bridges). In ``"sequential"`` settling unstable grains settle one
   at a time, lowest first, each to rest before the next moves, and grains still waiting for
   their turn are absent meanwhile (one that overlaps a settled grain when its turn comes is
   first lifted vertically clear of it): a deposition one grain at a time, the control that
   makes (almost) no bridges. ``"layered"`` settling is partly sequential: at the start of
   the settling the grains are sorted by height and arrive in horizontal layers
   ``settling_layer`` diameters thick, from the bottom up (the lowest waiting grain and
   every waiting grain less than ``settling_layer`` above it); the grains present settle
   collectively, and the next layer arrives (lifted clear where a grain has moved into its
   place) when no present grain is left to move. A thin layer approaches sequential
   settling, one thicker than the bed is collective settling. Settling ends when no grain
   is left to move, so at the end of every cycle every mobile grain is stable.

**Domain decomposition** (``ShakeSettings(domains="auto")`` or an even number of slabs; off by
default): the MC phase and collective settling run on every numba thread. The box is cut across
x into slabs of whole cell columns, coloured alternately even and odd, and each slab at least
as wide as twice the distance (in columns) a grain can reach in one visit: its longest move,
``max(mc_step, fall_step, 2 roll_step)``, plus how far it reads and writes: its settling
neighbours, ``2 r_max (1 + contact_eps) + max(fall_step, 2 roll_step)``, or a new Verlet row of
the MC phase, ``2 r_max`` + its skin, which it joins to its members' rows (6 columns, about 6
d, at the default steps and at the strong MC phase's). Every MC sweep and every settling
sweep is two colour phases, even slabs then odd ones; in a phase each slab takes the grains
that are in its cells at the start of the phase, in index order, shuffles them with a random
stream of its own (one per slab, drawn from the cycle's stream at its start) and visits each
once, as the serial chain does (one MC trial, or one settling step), the grains of the other
colour held still. A grain visited in the first phase of a sweep is not visited again in its
second, so a sweep still visits every grain (MC) or every unstable grain (settling) once. Two
slabs of one colour never touch the same grain or cell, so they run in parallel, and **the
result of a seed is bit-identical whatever the number of threads**. The guarantees are those of
the serial chain: every move is the same collision-limited move against frozen neighbours, and
settling ends when no grain anywhere is left to move. But it is **a different Markov chain**
from the serial one: a sweep's order is random within a slab and alternates the colours instead
of being random over the whole bed, so a seed gives another packing, and its statistics are
compared with the serial chain's in ``paper/domains_equivalence.md``
(``scripts/domains_equivalence.py``). It needs ``settling="collective"`` and a box at least two
slabs wide (ValueError otherwise); both cores pay off from about 15 000 grains (four slabs or
more: ``benchmarks/bench_shaking.py --threads``).

Lengths are in grain diameters (mean diameter 1 for polydisperse runs), the floor is at
``z = 0`` and the box is periodic in x and y.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
from tqdm import tqdm  # the text bar: tqdm.auto warns in notebooks without ipywidgets

from bridges import _validate as check
from bridges._contacts import overlaps
from bridges._engine import DEFAULT_ENGINE, implementation
from bridges._packing import Packing, check_packing, load
from bridges.shaking import _kernels, _kernels_settle, _kernels_slabs

__all__ = ["SettledPacking", "ShakeSettings", "deposit", "load_state", "save_state", "shake",
           "shake_iter", "simulate"]

SETTLING_MODES = ("collective", "sequential", "layered")
SETTLE_MOVES = ("steps", "events")
# Keys of a saved run's resumable state inside its .npz (beside the Packing's own arrays).
_STATE_PREFIX = "shake_"
# Spawn keys of the streams derived from the user's seed.
_KEY_CYCLE, _KEY_BASE, _KEY_GAS, _KEY_DIAMETERS, _KEY_DEPOSIT = 0, 1, 2, 3, 4


@dataclass(frozen=True)
class ShakeSettings:
    """Micro-parameters of the shaking algorithm (a reconstruction; algorithms.md §1, §1.3).

    Attributes
    ----------
    box : (float, float)
        Lateral periodic box ``(Lx, Ly)`` of a new simulation, in diameters. Default
        ``(10, 10)``, which gives a bed about 14 d high for 1630 grains.
    mc_sweeps : int
        Sweeps of the random MC phase per cycle. Default 20.
    mc_step : float
        MC trial step ``delta``. Default 0.1.
    mc_bias : float
        Downward bias ``beta`` of the MC trial moves, in ``[0, 1]``. Default 0.3.
    fall_step : float
        Longest settling step of a grain without contacts (with ``settle_moves="events"``:
        longest move of any grain along its path). Default 0.3.
    roll_step : float
        Longest settling step of a grain with contacts, and of its drop back onto its
        supports. Default 0.05. At most ``fall_step``.
    contact_eps : float
        Relative gap below which two grains touch while settling (gap < eps * (r_i + r_j));
        a grain touches the floor when its gap to it is below ``eps * 2 r``. Default 1e-3.
    settling : {"collective", "sequential", "layered"}
        Settling schedule, see the module docstring. Default ``"collective"``.
    settling_layer : float
        Thickness, in diameters, of the layers of ``settling="layered"`` (unused otherwise).
        Default 2.
    settle_moves : {"steps", "events"}
        Settling moves: collision-limited steps of ``fall_step`` / ``roll_step`` (default,
        the calibrated reconstruction), or exact moves along the descent path to the next
        contact event, at most ``fall_step`` long (faster; see the module docstring).
    max_settle_sweeps : int
        Safety bound on settling sweeps per cycle; reaching it raises ``RuntimeError``.
    base_diameter : float
        Diameter of the fixed base grains. Default 1.
    base_attempts : float
        Random sequential addition attempts per unit area when building the base monolayer
        (the default 200 comes close to the 2D saturation coverage of about 0.547).
    gas_spacing : float
        Lattice spacing, in largest diameters, of the dilute start before the first deposit.
    domains : int or "auto"
        Domain decomposition of the MC phase and of collective settling over both cores
        (numba threads): 0 (default) for the serial chain; an even number of slabs across x,
        or ``"auto"`` for as many as the box holds, each at least the width that keeps the
        slabs of one colour apart in everything they touch (about 6 d at the default
        steps). A different Markov chain from the serial one, see the module docstring;
        its result does not depend on the number of threads. Needs ``settling="collective"``.
    diameter_sd : float
        Relative standard deviation of the mobile grains' diameters in a new simulation:
        a Gaussian about 1 truncated at three standard deviations (0, the default, for
        monodisperse grains; the paper's beads are 200 +- 15 um, 0.075, and 300 +- 50 um,
        1/6). It selects the calibration rows of :func:`bridges.settings_for_phi`; diameters
        passed to :func:`deposit` or :func:`simulate` replace the draw.
    """

    box: tuple[float, float] = (10.0, 10.0)
    mc_sweeps: int = 20
    mc_step: float = 0.1
    mc_bias: float = 0.3
    fall_step: float = 0.3
    roll_step: float = 0.05
    contact_eps: float = 1e-3
    settling: str = "collective"
    settling_layer: float = 2.0
    settle_moves: str = "steps"
    max_settle_sweeps: int = 100_000
    base_diameter: float = 1.0
    base_attempts: float = 200.0
    gas_spacing: float = 1.2
    diameter_sd: float = 0.0
    domains: int | str = 0

    def __post_init__(self):
        box = tuple(float(length) for length in np.ravel(self.box))
        if len(box) != 2 or not all(np.isfinite(box)) or min(box) <= 0:
            raise ValueError(f"box must be two positive lengths, got {self.box!r}")
        object.__setattr__(self, "box", box)
        for name in ("mc_sweeps", "max_settle_sweeps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {value!r}")
        for name in ("mc_step", "fall_step", "roll_step", "contact_eps", "settling_layer",
                     "base_diameter", "base_attempts"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be positive and finite, got {value!r}")
        if not 0.0 <= self.mc_bias <= 1.0:
            raise ValueError(f"mc_bias must lie in [0, 1], got {self.mc_bias!r}")
        if self.roll_step > self.fall_step:
            raise ValueError(f"roll_step ({self.roll_step}) must not exceed fall_step "
                             f"({self.fall_step})")
        if self.contact_eps >= 0.1:
            raise ValueError(f"contact_eps must be well below 0.1, got {self.contact_eps}")
        if not np.isfinite(self.gas_spacing) or self.gas_spacing <= 1.0:
            raise ValueError(f"gas_spacing must exceed 1, got {self.gas_spacing!r}")
        # three standard deviations below 1 must stay a positive diameter
        if not np.isfinite(self.diameter_sd) or not 0.0 <= self.diameter_sd < 1.0 / 3.0:
            raise ValueError(f"diameter_sd must lie in [0, 1/3), got {self.diameter_sd!r}")
        if self.settling not in SETTLING_MODES:
            raise ValueError(f"settling must be one of {SETTLING_MODES}, got {self.settling!r}")
        if self.settle_moves not in SETTLE_MOVES:
            raise ValueError(f"settle_moves must be one of {SETTLE_MOVES}, got "
                             f"{self.settle_moves!r}")
        if isinstance(self.domains, str):
            if self.domains != "auto":
                raise ValueError(f"domains must be 'auto' or an even number, got "
                                 f"{self.domains!r}")
        elif isinstance(self.domains, bool) or not isinstance(self.domains, int | np.integer):
            raise TypeError(f"domains must be 'auto' or an int, got "
                            f"{type(self.domains).__name__}")
        elif self.domains < 0 or self.domains % 2:
            raise ValueError(f"domains must be 0 or a positive even number, got {self.domains}")
        else:
            object.__setattr__(self, "domains", int(self.domains))
        if self.domains != 0 and self.settling != "collective":
            raise ValueError(f"domains need settling='collective', got {self.settling!r}")


# ------------------------------------------------------------------------------ randomness
def _kernel_state(entropy: int, *key: int) -> np.ndarray:
    """A SplitMix64 state for one stream of the run (one per cycle, base, gas...)."""
    sequence = np.random.SeedSequence(entropy, spawn_key=key)
    return sequence.generate_state(1, dtype=np.uint64)


# ----------------------------------------------------------------------------- the engine
class _Run:
    """Arrays of a running simulation and one call per cycle into the kernel of its engine."""

    def __init__(self, packing: Packing, settings: ShakeSettings,
                 engine: str = DEFAULT_ENGINE, record_supports: bool = False):
        self.settings = settings
        self.run = implementation(engine, _kernels)
        self.box = packing.box
        self.pos = np.ascontiguousarray(packing.centres, dtype=np.float64).copy()
        self.radii = np.ascontiguousarray(packing.radii, dtype=np.float64)
        self.fixed = packing.fixed.copy()
        self.mobile = np.ascontiguousarray(~packing.fixed)
        self.stats = np.zeros(_kernels.N_STATS)
        rmax, rmin = float(self.radii.max()), float(self.radii.min())
        cell = 2.0 * rmax * (1.0 + settings.contact_eps)
        # Sphere centres at least 2 rmin apart in a cube of side `cell`: a packing-density
        # bound on how many fit, with room to spare.
        self.capacity = int(0.7405 * (cell + 2 * rmin) ** 3 / (math.pi / 6 * (2 * rmin) ** 3)) + 2
        self.slabs = _slabs(settings, self.box[0], rmax)
        # Fixed grains are grounded; a mobile grain's row is written by every cycle's settling.
        self.supports = np.empty((0, 3), np.int64)
        if record_supports:
            self.supports = np.full((len(self.radii), 3), _kernels_settle.NO_SUPPORT, np.int64)
            self.supports[self.fixed] = _kernels_settle.FLOOR

    def cycle(self, amplitude: float, state: np.ndarray, mc_sweeps: int | None = None) -> None:
        s = self.settings
        sweeps = s.mc_sweeps if mc_sweeps is None else mc_sweeps
        if self.slabs:
            self.run.shake_cycle_domains(
                self.pos, self.radii, self.mobile, self.box[0], self.box[1], float(amplitude),
                sweeps, s.mc_step, s.mc_bias, s.fall_step, s.roll_step, s.contact_eps,
                s.settle_moves == "events", s.max_settle_sweeps, self.slabs, self.capacity,
                self.supports, state, self.stats)
        else:
            self.run.shake_cycle(
                self.pos, self.radii, self.mobile, self.box[0], self.box[1], float(amplitude),
                sweeps, s.mc_step, s.mc_bias, s.fall_step, s.roll_step, s.contact_eps,
                s.settling == "sequential", s.settling_layer if s.settling == "layered" else 0.0,
                s.settle_moves == "events", s.max_settle_sweeps, self.capacity, self.supports,
                state, self.stats)
        if self.stats[_kernels.STAT_OVERFLOW]:
            raise RuntimeError("internal error: cell list capacity exceeded")
        if self.stats[_kernels.STAT_STUCK]:
            raise RuntimeError(
                f"{int(self.stats[_kernels.STAT_STUCK])} unstable grains could not move "
                f"(blocked by rounding); try another seed or roll_step")
        if self.stats[_kernels.STAT_LEFT]:
            raise RuntimeError(
                f"settling did not finish within max_settle_sweeps={s.max_settle_sweeps} "
                f"({int(self.stats[_kernels.STAT_LEFT])} grains still unstable)")

    def packing(self) -> Packing:
        if len(self.supports):
            return SettledPacking(self.pos, self.radii, box=self.box, floor=0.0,
                                  fixed=self.fixed, supports=self.supports)
        return Packing(self.pos, self.radii, box=self.box, floor=0.0, fixed=self.fixed)


class SettledPacking(Packing):
    """A shaken packing with the supports each grain rested on when the settling last found
    it stable (:func:`shake` with ``record_supports=True``).

    The settling holds a grain when the cone of its contact normals (gaps below
    ``contact_eps``) holds the vertical: some triplet of contacts, or the floor. The record
    is that triplet, or among several holding triplets the one whose smallest cone
    multiplier is largest (ties to the smallest grain ids), taken as the grain came to rest
    in the last cycle. :func:`bridges.bridges_from_triplets` builds the bridges of these
    supports, to set beside :func:`bridges.find_bridges`, which re-chooses every triplet
    from the contacts of the final positions.

    Parameters
    ----------
    centres, radii, box, floor, fixed
        As :class:`bridges.Packing` takes them.
    supports : array_like of int, shape (N, 3)
        Sorted grain ids per grain; rows of ``bridges.FLOOR`` for grains on the floor and
        fixed grains, of ``bridges.NO_SUPPORT`` for grains no triplet held (held up to
        rounding by one or two contacts).

    Attributes
    ----------
    supports : ndarray of int64, shape (N, 3)
        Read-only.
    """

    def __init__(self, centres, radii, box=None, floor=None, fixed=None, *, supports):
        super().__init__(centres, radii, box, floor, fixed)
        supports = np.array(supports, dtype=np.int64)
        if supports.shape != (len(self), 3):
            raise ValueError(f"supports must have shape ({len(self)}, 3), got "
                             f"{supports.shape}")
        supports.setflags(write=False)
        self.supports = supports


def _slabs(settings: ShakeSettings, lx: float, rmax: float) -> int:
    """Slabs of the domain-decomposed cycle (0: the serial one) for a box ``lx`` wide and
    grains of largest radius ``rmax``; ValueError when the box cannot hold them."""
    if settings.domains == 0:
        return 0
    s = settings
    columns, fewest = _kernels_slabs.slab_layout(lx, rmax, s.contact_eps, s.mc_step,
                                                 s.mc_bias, s.fall_step, s.roll_step)
    most = columns // fewest // 2 * 2
    slabs = most if s.domains == "auto" else s.domains
    if slabs < 2 or slabs > most:
        width = 2 * fewest * lx / columns
        raise ValueError(f"domains={s.domains!r}: the box holds {most} slabs of at least "
                         f"{fewest} cell columns (Lx = {lx:g}; two need Lx >= about "
                         f"{width:.3g} at these steps)")
    return slabs


def _check_packing(packing: Packing) -> None:
    check_packing(packing)
    if packing.box is None or packing.floor != 0.0:
        raise ValueError("shaking needs a laterally periodic packing (box) with its floor at 0")
    if not (~packing.fixed).any():
        raise ValueError("the packing has no mobile grain")
    deepest = overlaps(packing).max_depth
    if deepest > 1e-9:
        raise ValueError(f"the packing has overlaps or grains below the floor (deepest "
                         f"{deepest:.3g})")


def _truncated_normal_diameters(rng: np.random.Generator, n: int, sd: float) -> np.ndarray:
    """``n`` diameters from a Gaussian of mean 1 and standard deviation ``sd``, truncated
    at 1 +- 3 sd by redrawing (so the mean stays 1)."""
    values = rng.normal(1.0, sd, n)
    while np.any(outside := np.abs(values - 1.0) > 3.0 * sd):
        values[outside] = rng.normal(1.0, sd, int(outside.sum()))
    return values


# ----------------------------------------------------------------------------- public API
def _diameters(n: int, diameters, entropy: int, sd: float = 0.0) -> np.ndarray:
    if diameters is None and sd == 0.0:
        return np.ones(n)
    if diameters is None or callable(diameters):
        rng = np.random.default_rng(np.random.SeedSequence(entropy, spawn_key=(_KEY_DIAMETERS,)))
        diameters = (_truncated_normal_diameters(rng, n, sd) if diameters is None
                     else diameters(rng, n))
    values = np.asarray(diameters, dtype=float)
    if values.shape != (n,):
        raise ValueError(f"diameters must have shape ({n},), got {values.shape}")
    if not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise ValueError("diameters must be positive and finite")
    return values


def deposit(n: int, seed, settings: ShakeSettings | None = None, diameters=None, *,
            engine: str = DEFAULT_ENGINE) -> Packing:
    """A first collective (or sequential) deposit of ``n`` grains on a fresh random base.

    The base is a monolayer of fixed grains at ``z = base_diameter / 2`` placed by random
    sequential addition (periodic in x and y); the ``n`` mobile grains start on a jittered
    dilute lattice above it and settle once, without dilation or MC phase.

    Parameters
    ----------
    n : int
        Number of mobile grains.
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
    settings : ShakeSettings, optional
    diameters : array_like (n,) or callable, optional
        Mobile grain diameters, or ``f(rng, n)`` drawing them from a distribution with the
        run's generator (e.g. ``lambda rng, n: rng.normal(1, 1 / 6, n)`` for the paper's
        300 +- 50 um beads). Default: drawn as ``settings.diameter_sd`` says (all 1 for
        the default 0).

    Returns
    -------
    Packing
        Base grains first (``fixed``), then the mobile grains; every mobile grain stable.
    """
    settings = settings or ShakeSettings()
    n = check.count(n, "n", minimum=1, maximum=check.MAX_GRAINS)
    entropy = check.entropy(seed)
    radii = 0.5 * _diameters(n, diameters, entropy, settings.diameter_sd)
    lx, ly = settings.box
    d_base = settings.base_diameter
    attempts = int(settings.base_attempts * lx * ly)
    run = implementation(engine, _kernels)
    base = run.random_base(lx, ly, d_base, attempts, _kernel_state(entropy, _KEY_BASE))

    d_max = 2.0 * float(radii.max())
    spacing = settings.gas_spacing * d_max
    nx, ny = int(lx / spacing), int(ly / spacing)
    if nx < 1 or ny < 1:
        raise ValueError(f"box {settings.box} is narrower than one grain spacing {spacing:g}")
    layers = -(-n // (nx * ny))
    jitter = 0.45 * (spacing - d_max)
    z0 = d_base + 0.5 * d_max + 0.5 * (spacing - d_max)
    ix, iy, iz = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(layers), indexing="ij")
    sites = np.column_stack([(ix.ravel(order="F") + 0.5) * lx / nx,
                             (iy.ravel(order="F") + 0.5) * ly / ny,
                             z0 + iz.ravel(order="F") * spacing])[:n]
    rng = np.random.default_rng(np.random.SeedSequence(entropy, spawn_key=(_KEY_GAS,)))
    gas = sites + rng.uniform(-jitter, jitter, sites.shape)

    centres = np.vstack([np.column_stack([base, np.full(len(base), 0.5 * d_base)]), gas])
    all_radii = np.concatenate([np.full(len(base), 0.5 * d_base), radii])
    fixed = np.arange(len(all_radii)) < len(base)
    state = _Run(Packing(centres, all_radii, box=(lx, ly), floor=0.0, fixed=fixed),
                    settings, engine)
    state.cycle(0.0, _kernel_state(entropy, _KEY_DEPOSIT), mc_sweeps=0)
    return state.packing()


def shake_iter(packing: Packing, amplitude: float, cycles: int, seed,
               settings: ShakeSettings | None = None, start_cycle: int = 0, every: int = 1,
               progress: bool = False, *, engine: str = DEFAULT_ENGINE,
               record_supports: bool = False) -> Iterator[tuple[int, Packing]]:
    """Shake a packing, yielding ``(cycles done, Packing)`` after every ``every`` cycles.

    Parameters are those of :func:`shake`; the last cycle is always yielded.
    """
    settings = settings or ShakeSettings()
    _check_packing(packing)
    amplitude = check.non_negative(amplitude, "amplitude")
    cycles = check.count(cycles, "cycles", maximum=check.MAX_CYCLES)
    start_cycle = check.count(start_cycle, "start_cycle")
    every = check.count(every, "every")
    if every == 0:
        raise ValueError("every must be at least 1")
    if not isinstance(record_supports, bool):
        raise TypeError(f"record_supports must be a bool, got {type(record_supports).__name__}")
    entropy = check.entropy(seed)
    state = _Run(packing, settings, engine, record_supports)
    with tqdm(total=cycles, disable=not progress, unit="cycle") as bar:
        for k in range(1, cycles + 1):
            cycle = start_cycle + k
            state.cycle(amplitude, _kernel_state(entropy, _KEY_CYCLE, cycle))
            bar.update()
            if k % every == 0 or k == cycles:
                yield cycle, state.packing()


def shake(packing: Packing, amplitude: float, cycles: int, seed,
          settings: ShakeSettings | None = None, start_cycle: int = 0, every: int = 0,
          callback: Callable[[int, Packing], None] | None = None,
          progress: bool = False, *, engine: str = DEFAULT_ENGINE,
          record_supports: bool = False) -> Packing:
    """Go on shaking a packing for ``cycles`` cycles of the hybrid MC algorithm.

    Parameters
    ----------
    packing : Packing
        Laterally periodic, floor at 0, fixed grains are the base; no overlaps.
        Its box is used (``settings.box`` only sizes new simulations).
    amplitude : float
        Dilation amplitude ``A >= 0``: heights above the floor grow by ``1 + A``.
    cycles : int
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        Cycle ``c`` (counted from the start of the run) draws from a stream keyed by
        ``(seed, c)``, so shaking 10 cycles and then 10 more with ``start_cycle=10`` is
        bit-for-bit the same as shaking 20 at once.
    settings : ShakeSettings, optional
    start_cycle : int, optional
        Cycles already done in this run (for resuming).
    every : int, optional
        Call ``callback(cycles done, Packing)`` every ``every`` cycles (0: never).
    callback : callable, optional
    progress : bool, optional
        Show a tqdm progress bar. Default off.
    engine : {"numba", "python"}
        The compiled kernels (default) or the same kernels uncompiled, as plain Python, for
        a few dozen grains at most (:mod:`bridges._engine`).
    record_supports : bool
        Record the supports each grain rested on when the settling last found it stable,
        and return a :class:`SettledPacking` that holds them. Off by default: it costs
        about one more visit per stable grain, and changes nothing else (the positions are
        the same bit for bit).

    Returns
    -------
    Packing
        The state after the last cycle, every mobile grain stable (a
        :class:`SettledPacking` with ``record_supports``).

    Raises
    ------
    ValueError
        On bad input.
    RuntimeError
        If settling does not end within ``settings.max_settle_sweeps``.

    Examples
    --------
    Ten more cycles of a run, in two halves: resuming with ``start_cycle`` continues the
    random streams where they stopped, so the result is that of one call of ten cycles.

    >>> import bridges as br
    >>> settings = br.ShakeSettings(box=(4.0, 4.0))
    >>> start = br.shaking.deposit(30, seed=2, settings=settings)
    >>> half = br.shake(start, 0.05, 5, seed=2, settings=settings)
    >>> resumed = br.shake(half, 0.05, 5, seed=2, settings=settings, start_cycle=5)
    >>> resumed == br.shake(start, 0.05, 10, seed=2, settings=settings)
    True
    """
    every = check.count(every, "every")
    result = packing
    for cycle, state in shake_iter(packing, amplitude, cycles, seed, settings, start_cycle,
                                   every or max(cycles, 1), progress, engine=engine,
                                   record_supports=record_supports):
        if callback is not None and every and (cycle - start_cycle) % every == 0:
            callback(cycle, state)
        result = state
    return result


def simulate(n: int = 1630, amplitude: float = 0.03, cycles: int = 100, seed=0,
             settings: ShakeSettings | None = None, diameters=None, every: int = 0,
             callback: Callable[[int, Packing], None] | None = None,
             progress: bool = False, *, engine: str = DEFAULT_ENGINE,
             record_supports: bool = False) -> Packing:
    """A shaken packing: :func:`deposit` of ``n`` grains, then :func:`shake`.

    Parameters
    ----------
    n : int
        Mobile grains (default 1630, as in the paper); base grains come on top of these.
    amplitude, cycles, seed, settings, every, callback, progress, engine, record_supports
        As in :func:`shake`. The amplitude that gives a target packing fraction comes from
        :func:`bridges.amplitude_for_phi`.
    diameters : array_like or callable, optional
        As in :func:`deposit`; default drawn as ``settings.diameter_sd`` says
        (monodisperse, diameter 1, for the default 0).

    Returns
    -------
    Packing
        Base grains (``fixed``) and mobile grains, box ``settings.box``, floor 0.

    Examples
    --------
    >>> import bridges as br
    >>> settings = br.ShakeSettings(box=(4.0, 4.0))
    >>> p = br.simulate(n=40, amplitude=0.1, cycles=2, seed=1, settings=settings)
    >>> int((~p.fixed).sum())
    40
    """
    settings = settings or ShakeSettings()
    entropy = check.entropy(seed)
    start = deposit(n, entropy, settings, diameters, engine=engine)
    return shake(start, amplitude, cycles, entropy, settings, every=every, callback=callback,
                 progress=progress, engine=engine, record_supports=record_supports)


# ------------------------------------------------------------------------ resumable files
def save_state(path: str | os.PathLike, packing: Packing, *, cycle: int, seed: int,
               amplitude: float, settings: ShakeSettings) -> None:
    """Write a packing and what resuming its run needs to one ``.npz`` (atomic, no pickle).

    :func:`bridges.load` reads the file as a plain packing; :func:`load_state` also returns
    the run's state.
    """
    extra = {f"{_STATE_PREFIX}cycle": np.array(check.count(cycle, "cycle")),
             f"{_STATE_PREFIX}seed": np.array(check.entropy(seed), dtype=np.uint64),
             f"{_STATE_PREFIX}amplitude": np.array(check.non_negative(amplitude, "amplitude"))}
    for name, value in asdict(settings).items():
        extra[f"{_STATE_PREFIX}setting_{name}"] = np.array(value)
    if Path(path).suffix.lower() != ".npz":
        raise ValueError(f"a simulation state is saved as .npz, got {path}")
    packing.save(path, extra=extra)


def load_state(path: str | os.PathLike) -> tuple[Packing, dict]:
    """Read a file written by :func:`save_state`.

    Returns
    -------
    packing : Packing
    state : dict
        ``cycle`` (int), ``seed`` (int), ``amplitude`` (float), ``settings``
        (:class:`ShakeSettings`).
    """
    packing = load(path)
    with np.load(path, allow_pickle=False) as archive:
        names = set(archive.files)
        required = {f"{_STATE_PREFIX}{key}" for key in ("cycle", "seed", "amplitude")}
        if not required <= names:
            raise ValueError(f"{path}: not a saved simulation (missing {sorted(required - names)})")
        values = {}
        for field in fields(ShakeSettings):
            key = f"{_STATE_PREFIX}setting_{field.name}"
            if key in names:
                value = archive[key]
                values[field.name] = (tuple(value.tolist()) if value.ndim else value.item())
        state = {"cycle": int(archive[f"{_STATE_PREFIX}cycle"]),
                 "seed": int(archive[f"{_STATE_PREFIX}seed"]),
                 "amplitude": float(archive[f"{_STATE_PREFIX}amplitude"]),
                 "settings": ShakeSettings(**values)}
    return packing, state
