"""Ensembles of shaken packings: many seeded runs, cached, resumable, on any executor.

An ensemble is ``runs`` independent runs per condition (a target packing fraction φ, whose
amplitude and MC settings come from the calibration table, or an amplitude), each shaken for
``equilibrate`` cycles and then sampled ``configs`` times, ``every`` cycles apart:

.. code-block:: python

    import bridges as br
    runs = br.ensemble.run(phi=[0.58, 0.62], runs=100, configs=2, every=500, n=1630)
    tables = br.ensemble.analyse(runs, tol=1e-3)
    tables[0.58]            # one entry per configuration, accepted by bridges.stats/fits
    tables.pooled(0.58)     # one BridgeTable of every bridge at phi = 0.58
    tables.summary()        # phi, Z, fraction in bridges, alpha, tau, nu with error bars

**Work units.** A run is a chain of segments, each a task: from the state at one checkpoint
cycle to the next. The checkpoints are every ``every`` cycles during equilibration and the
sampled configurations after it, so a killed ensemble loses at most the segments in flight.
The analysis of one configuration at one tolerance and rule is a task too.

**Seeds.** Run ``r`` of a condition draws from ``SeedSequence(seed, spawn_key=(c, r))``,
``c`` a digest of the condition (so adding a φ leaves the others' runs unchanged). Cycle
``k`` of a run draws from a stream keyed by ``k`` (:func:`bridges.shake`), so a segment's
result does not depend on which worker runs it, on how many there are or on where the chain
was resumed: every executor gives bit-identical tables.

**Executors.** Any :class:`concurrent.futures.Executor` (tasks are module-level functions
of plain, picklable arguments): :class:`SerialExecutor` (in this process), a local process
pool (the default, all cores), or a ``dask.distributed.Client(address).get_executor()``
(:func:`executor` makes each from a worker count or a scheduler address). Only this process
reads and writes the cache, so dask workers need no shared file system.

**Cache.** A state is stored under the digest of everything that determines it: grains,
amplitude, every :class:`bridges.ShakeSettings` field, the run's seed, the cycle, the
package and numpy versions and the source of the simulation; a table under the digest of
its state, the analysis parameters and the source of the analysis. Files are ``.npz``
written atomically and read with ``allow_pickle=False``. A state depends on its cycle and
not on ``every`` or ``equilibrate``, so a longer ensemble extends a shorter one's runs.

**Recorded supports.** With ``record_supports=True`` every sampled configuration also carries
the supports each grain rested on when the settling last found it stable (its packing is a
:class:`bridges.shaking.SettledPacking`). Recording changes no position, so the states and
their keys are those of the same ensemble run without it; the supports are cached beside
them under the digest of their state, and an ensemble cached without them shakes again only
the segments that end at a configuration.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import warnings
import zipfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from bridges import _validate as check
from bridges import paths, recipe
from bridges._cache import Store, digest, source_digest, versions
from bridges._clusters import find_bridges
from bridges._contacts import contact_network
from bridges._descriptors import DescriptorOptions
from bridges._docs import filled
from bridges._executors import SerialExecutor, drive, executor, resolve
from bridges._io import atomic_write
from bridges._packing import Packing, load
from bridges._supports import supports
from bridges._table import BridgeTable
from bridges.shaking import (
    SettledPacking,
    ShakeSettings,
    Stationarity,
    burn_in_for_phi,
    settings_for_phi,
    shake,
    simulate,
    stationarity,
)

__all__ = [
    "AnalysedConfiguration",
    "Condition",
    "Configuration",
    "Ensemble",
    "EnsembleTables",
    "GaussianDiameters",
    "SerialExecutor",
    "analyse",
    "burn_in",
    "default_cache",
    "executor",
    "run",
    "validate",
]



def default_cache() -> Path:
    """The default cache directory, ``bridges.paths.CACHE / "ensemble"``."""
    return paths.CACHE / "ensemble"


def _simulation_source() -> str:
    return source_digest([simulate, shake])


def _analysis_source() -> str:
    return source_digest([find_bridges, supports, contact_network, DescriptorOptions,
                           BridgeTable, Packing])


# --------------------------------------------------------------------------- conditions
@dataclass(frozen=True)
class Condition:
    """One state point of an ensemble.

    Attributes
    ----------
    label : {"phi", "amplitude"}
        What the user asked for.
    value : float
        The target packing fraction or the amplitude asked for.
    amplitude : float
        The dilation amplitude run.
    settings : bridges.ShakeSettings
        The settings run (for a φ, with the MC phase of its calibration branch).
    """

    label: str
    value: float
    amplitude: float
    settings: ShakeSettings

    def seed_key(self) -> int:
        """32-bit digest of the condition: the first spawn key of its runs' seeds."""
        text = f"{self.label}={self.value!r}".encode()
        return int.from_bytes(hashlib.sha256(text).digest()[:4], "little")

    def __str__(self) -> str:
        return f"{self.label} {self.value:g}"


def _conditions(phi, amplitude, settings: ShakeSettings) -> list[Condition]:
    if (phi is None) == (amplitude is None):
        raise ValueError("give exactly one of phi and amplitude")
    label = "phi" if phi is not None else "amplitude"
    values = np.atleast_1d(np.asarray(phi if phi is not None else amplitude, dtype=float))
    if values.ndim != 1 or len(values) == 0:
        raise ValueError(f"{label} must be a number or a non-empty list of numbers")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{label} values must be finite, got {values.tolist()}")
    if len(set(values.tolist())) != len(values):
        raise ValueError(f"{label} values repeat: {values.tolist()}")
    conditions = []
    for value in values.tolist():
        if label == "phi":
            chosen, chosen_settings = settings_for_phi(value, settings)
        else:
            if value < 0:
                raise ValueError(f"amplitude must be >= 0, got {value}")
            chosen, chosen_settings = value, settings
        conditions.append(Condition(label, value, float(chosen), chosen_settings))
    return conditions


def _count(value, name: str, minimum: int, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if maximum is not None:
        check.at_most(value, maximum, name)
    return int(value)


def _run_indices(runs) -> tuple[int, ...]:
    """Run indices from ``runs``: a count (runs 0..runs-1) or a sequence of distinct indices."""
    if isinstance(runs, int | np.integer) and not isinstance(runs, bool):
        return tuple(range(_count(runs, "runs", 1, check.MAX_CONFIGURATIONS)))
    if isinstance(runs, str) or not isinstance(runs, Sequence | range | np.ndarray):
        raise ValueError(f"runs must be a count or a sequence of run indices, got {runs!r}")
    check.at_most(len(runs), check.MAX_CONFIGURATIONS, "runs")
    indices = tuple(_count(r, "run index", 0) for r in runs)
    if not indices:
        raise ValueError("runs must name at least one run")
    if len(set(indices)) != len(indices):
        raise ValueError(f"run indices repeat: {list(indices)}")
    return indices


def _cache_dir(cache) -> Path | None:
    if cache is True:
        return default_cache()
    if cache is False or cache is None:
        return None
    if isinstance(cache, str | os.PathLike):
        return Path(cache)
    raise TypeError(f"cache must be a directory, True (the default cache) or None, "
                    f"got {type(cache).__name__}")


# ------------------------------------------------------------------------------- states
@dataclass(frozen=True, eq=False)
class Configuration:
    """One sampled configuration of an ensemble, as :func:`run` lists them: where it comes
    from, and how to load its packing from the cache.

    Attributes
    ----------
    condition : Condition
    run : int
        Index of the independent run (start) within its condition.
    index : int
        Index of the configuration within its run (0 after ``equilibrate`` cycles).
    cycle : int
        Shaking cycles done when it was sampled.
    seed : int
        The run's seed (passed to :func:`bridges.simulate` / :func:`bridges.shake`).
    key : str
        Digest of everything that determines the state (its cache key).
    """

    condition: Condition
    run: int
    index: int
    cycle: int
    seed: int
    key: str
    _path: Path | None = field(default=None, repr=False)
    _packing: Packing | None = field(default=None, repr=False)
    _source: Callable[[], Packing] | None = field(default=None, repr=False)
    _supports_path: Path | None = field(default=None, repr=False)

    def packing(self) -> Packing:
        """The configuration's packing (read from the cache or the archive that holds it): a
        :class:`bridges.shaking.SettledPacking` when its supports were recorded."""
        if self._packing is not None:
            return self._packing
        packing = self._source() if self._source is not None else load(self._path)
        if self._supports_path is None:
            return packing
        return SettledPacking(packing.centres, packing.radii, box=packing.box,
                              floor=packing.floor, fixed=packing.fixed,
                              supports=_read_supports(self._supports_path,
                                                      _supports_key(self.key)))


def _supports_key(state_key: str) -> str:
    """Cache key of the recorded supports of a state (the state's key holds all they depend
    on: they are recorded by the shaking that made it)."""
    return digest({"what": "supports", "state": state_key})


def _read_supports(path: Path, key: str) -> np.ndarray:
    try:
        with np.load(path, allow_pickle=False) as archive:
            if str(archive["ensemble_key"]) != key:
                raise ValueError("it holds other supports than its name says")
            return archive["supports"]
    except (ValueError, OSError, KeyError, zipfile.BadZipFile) as error:
        raise ValueError(f"damaged cache entry {path} ({error}): remove it and run again to "
                         f"recompute it") from None


def _state_key(condition: Condition, n: int, seed: int, cycle: int, source: str,
               polydispersity: float = 0.0) -> str:
    fields_ = {"what": "state", **versions(), "source": source, "n": n,
               "amplitude": condition.amplitude, "settings": asdict(condition.settings),
               "seed": seed, "cycle": cycle}
    if polydispersity:  # absent for monodisperse runs, so their keys stay what they were
        fields_["polydispersity"] = polydispersity
    return digest(fields_)


@dataclass(frozen=True)
class GaussianDiameters:
    """Diameters ``N(1, width)`` truncated to ``1 ± 2 width`` (redrawn outside), as
    :func:`bridges.simulate` takes them (``diameters(rng, n)``); picklable for the workers.

    The mean stays 1, so lengths stay in mean diameters; ``width`` 0.075 is the
    experiment's 200 ± 15 µm beads, 0.17 its 300 ± 50 µm ones.
    """

    width: float

    def __call__(self, rng: np.random.Generator, n: int) -> np.ndarray:
        values = rng.normal(1.0, self.width, n)
        while np.any(bad := np.abs(values - 1.0) > 2.0 * self.width):
            values[bad] = rng.normal(1.0, self.width, int(bad.sum()))
        return values


def _segment(n: int, amplitude: float, settings: ShakeSettings, seed: int,
             start: Packing | None, start_cycle: int, cycles: int,
             polydispersity: float = 0.0, record_supports: bool = False) -> Packing:
    """One task: shake a run from ``start`` (a fresh deposit when None) by ``cycles``; with
    ``record_supports``, a :class:`bridges.shaking.SettledPacking` of the last state."""
    if record_supports:
        # The record is that of the last cycle's settling alone (every mobile grain settles
        # in every cycle), so only that cycle pays for it; a cycle draws from its own stream,
        # so the split shakes the same run.
        before = _segment(n, amplitude, settings, seed, start, start_cycle, cycles - 1,
                          polydispersity)
        return shake(before, amplitude, 1, seed, settings=settings,
                     start_cycle=start_cycle + cycles - 1, record_supports=True)
    if start is None:
        diameters = GaussianDiameters(polydispersity) if polydispersity else None
        return simulate(n=n, amplitude=amplitude, cycles=cycles, seed=seed,
                        settings=settings, diameters=diameters)
    return shake(start, amplitude, cycles, seed, settings=settings, start_cycle=start_cycle)


class _RunChain:
    """The segments of one run still to compute, from its last cached checkpoint."""

    def __init__(self, condition, run, n, seed, checkpoints, sampled, store, source,
                 polydispersity=0.0, record_supports=False):
        self.condition, self.run, self.n, self.seed = condition, run, n, seed
        self.store, self.sampled = store, sampled
        self.polydispersity = polydispersity
        self.keys = {c: _state_key(condition, n, seed, c, source, polydispersity)
                     for c in checkpoints}
        # the sampled configurations whose supports are recorded
        self.supports_keys = ({c: _supports_key(self.keys[c]) for c in sampled}
                              if record_supports else {})
        self.checkpoints = checkpoints
        # checkpoints already cached are never recomputed: a chain resumes from them (a state
        # cached without the supports asked for is shaken again, to record them)
        self.todo = [c for c in checkpoints if not store.has("states", self.keys[c])
                     or (c in self.supports_keys
                         and not store.has("supports", self.supports_keys[c]))]
        self.last: tuple[int, Packing] | None = None

    def remaining(self) -> int:
        return len(self.todo)

    def next_task(self):
        if not self.todo:
            return None
        target = self.todo[0]
        # every checkpoint before the first missing one is cached or was just computed
        earlier = [c for c in self.checkpoints if c < target]
        start_cycle = earlier[-1] if earlier else 0
        if start_cycle == 0:
            start = None
        elif self.last is not None and self.last[0] == start_cycle:
            start = self.last[1]
        else:
            start = load(self.store.path("states", self.keys[start_cycle]))
        args = (self.n, self.condition.amplitude, self.condition.settings, self.seed, start,
                start_cycle, target - start_cycle)
        record = target in self.supports_keys
        if self.polydispersity or record:  # the task of a plain run keeps its signature
            args += (self.polydispersity, record)
        return _segment, args, (f"{self.condition}, run {self.run}, cycles "
                                f"{start_cycle}-{target}")

    def done(self, packing: Packing) -> None:
        target = self.todo.pop(0)
        path = self.store.path("states", self.keys[target])
        if path is not None:
            if not self.store.has("states", self.keys[target]):
                packing.save(path, extra={"ensemble_key": np.array(self.keys[target])})
            if target in self.supports_keys:
                key = self.supports_keys[target]
                with atomic_write(self.store.path("supports", key), "wb") as handle:
                    np.savez(handle, ensemble_key=np.array(key), supports=packing.supports)
        elif target in self.sampled:  # without a cache the sampled states stay in memory
            self.sampled[target] = packing
        self.last = (target, packing)


@dataclass(frozen=True, eq=False)
class Ensemble:
    """The configurations of :func:`run`, ordered by condition, run and index.

    Attributes
    ----------
    conditions : tuple of Condition
    configurations : tuple of Configuration
    n, runs, configs, every, equilibrate, seed : int
        The parameters of :func:`run`.
    computed, cached : int
        Segments computed by this call and checkpoints found in the cache.
    cache : Path or None
    polydispersity : float
        Relative width of the diameters (0: monodisperse).
    checkpoints : dict
        ``(condition value, run) -> {cycle: state key}`` of every checkpoint (equilibration
        included), for :func:`burn_in`.
    record_supports : bool
        Whether the configurations carry the supports the settling recorded (their packings
        are :class:`bridges.shaking.SettledPacking`).
    """

    conditions: tuple[Condition, ...]
    configurations: tuple[Configuration, ...]
    n: int
    runs: int
    configs: int
    every: int
    equilibrate: int
    seed: int
    computed: int
    cached: int
    cache: Path | None
    polydispersity: float = 0.0
    checkpoints: dict = field(default_factory=dict, repr=False)
    record_supports: bool = False

    def __len__(self) -> int:
        return len(self.configurations)

    def __iter__(self) -> Iterator[Configuration]:
        return iter(self.configurations)


def validate(phi=None, *, amplitude=None, runs: int, configs: int, every: int,
             equilibrate: int | str | None = None, n: int = 1630,
             settings: ShakeSettings | None = None, seed: int = 0,
             polydispersity: float = 0.0) -> dict:
    """Check the parameters of :func:`run` without running anything.

    Returns
    -------
    dict
        ``conditions`` (list of :class:`Condition`, φ resolved through the calibration),
        ``runs``, ``configs``, ``every``, ``equilibrate`` (default or ``"calibrated"`` filled
        in), ``n``, ``seed``, ``polydispersity``.

    Raises
    ------
    ValueError
        Naming the first bad parameter (e.g. a φ outside the calibration table).
    TypeError
        If ``settings`` is not a :class:`bridges.ShakeSettings`.
    """
    every = _count(every, "every", 1, check.MAX_CYCLES)
    calibrated = isinstance(equilibrate, str)
    if calibrated and equilibrate != "calibrated":
        raise ValueError(f"equilibrate must be an integer or 'calibrated', got {equilibrate!r}")
    indices = _run_indices(runs)
    checked = {"runs": len(indices), "run_indices": indices,
               "configs": _count(configs, "configs", 1, check.MAX_CONFIGURATIONS),
               "every": every,
               "equilibrate": every if equilibrate is None or calibrated
               else _count(equilibrate, "equilibrate", 1, check.MAX_CYCLES),
               "n": _count(n, "n", 1, check.MAX_GRAINS), "seed": _count(seed, "seed", 0)}
    if settings is None:
        settings = ShakeSettings()
    elif not isinstance(settings, ShakeSettings):
        raise TypeError(f"settings must be a bridges.ShakeSettings, got "
                        f"{type(settings).__name__}")
    width = check.non_negative(polydispersity, "polydispersity")
    if width >= 0.5:  # truncated at 2 widths: a diameter must stay positive
        raise ValueError(f"polydispersity must be below 0.5, got {width}")
    checked["polydispersity"] = width
    checked["conditions"] = _conditions(phi, amplitude, settings)
    needed = _calibrated_burn_in(checked["conditions"], settings)
    if calibrated:
        if phi is None:
            raise ValueError("equilibrate='calibrated' needs phi (the calibration's burn-in)")
        if needed is None:
            raise ValueError("the calibration table has no burn-in that reaches these phi "
                             "from a fresh deposit (bridges.shaking.burn_in_for_phi is None: "
                             "see the table's burn_in and burn_in_phi columns); give "
                             "equilibrate=")
        checked["equilibrate"] = max(needed, every)
    _check_size(checked)
    if not calibrated and needed is not None and checked["equilibrate"] < needed:
        warnings.warn(f"equilibrate={checked['equilibrate']} is shorter than the calibrated "
                      f"burn-in of {needed} cycles (bridges.shaking.burn_in_for_phi): the first "
                      f"configurations may not be steady-state samples (check with "
                      f"bridges.ensemble.burn_in, or use equilibrate='calibrated')",
                      UserWarning, stacklevel=3)
    return checked


def _check_size(checked: dict) -> None:
    """Refuse, before any work, an ensemble whose runs or stored states cannot be met."""
    runs, configs, every = checked["runs"], checked["configs"], checked["every"]
    check.at_most(checked["equilibrate"] + (configs - 1) * every, check.MAX_CYCLES,
                  "the cycles of one run (equilibrate + (configs - 1) * every)")
    # one cached state per checkpoint (every `every` cycles of equilibration, then each
    # configuration), each keyed in memory by its run
    states = len(checked["conditions"]) * runs * (checked["equilibrate"] // every + configs)
    check.at_most(states, check.MAX_CONFIGURATIONS,
                  "the states the ensemble stores (conditions x runs x (equilibrate / every "
                  "+ configs))")


def _calibrated_burn_in(conditions, settings: ShakeSettings) -> int | None:
    """The largest calibrated burn-in of the φ conditions; None if one is unknown or the
    conditions are amplitudes."""
    if conditions[0].label != "phi":
        return None
    needed = [burn_in_for_phi(c.value, settings) for c in conditions]
    return None if None in needed else max(needed)


# The small seeded ensemble of the docstrings' examples (see bridges._docs).
_shared_doc = filled({"small_ensemble": """\
>>> import bridges as br
>>> runs = br.ensemble.run(amplitude=0.05, runs=2, configs=2, every=2, n=40,
...                        settings=br.ShakeSettings(box=(4.0, 4.0)),
...                        executor=br.ensemble.SerialExecutor(), cache=None)"""})


@_shared_doc
def run(phi=None, *, amplitude=None, runs: int, configs: int, every: int,
        equilibrate: int | str | None = None, n: int = 1630,
        settings: ShakeSettings | None = None, seed: int = 0, executor=None,
        cache=True, progress: bool = False, polydispersity: float = 0.0,
        record_supports: bool = False) -> Ensemble:
    """Shake ``runs`` independent runs per condition and sample ``configs`` configurations.

    Parameters
    ----------
    phi : float or sequence of float, optional
        Target steady-state packing fractions; amplitude and MC settings come from
        :func:`bridges.settings_for_phi` (ValueError outside the calibration).
    amplitude : float or sequence of float, optional
        Dilation amplitudes instead of ``phi`` (with ``settings`` as given).
    runs : int or sequence of int
        Independent runs (starts) per condition: a count (runs ``0 .. runs - 1``), or the
        indices of the runs to compute (a run's seed depends on its index alone, so a
        subset gives the same states as the whole: an ensemble can grow in pieces).
    configs : int
        Configurations sampled per run.
    every : int
        Cycles between sampled configurations, and between checkpoints of equilibration.
    equilibrate : int or "calibrated", optional
        Cycles before the first configuration (default ``every``). ``"calibrated"`` (with
        ``phi``): the largest burn-in the calibration table measured for the φ asked for
        (:func:`bridges.shaking.burn_in_for_phi`), so that φ is stationary before any
        configuration is kept; ValueError when the table has none. With ``phi`` and a
        shorter ``equilibrate`` than that, a UserWarning says so; :func:`burn_in` checks
        the ensemble's own runs.
    n : int
        Mobile grains (default 1630, as in the paper).
    settings : bridges.ShakeSettings, optional
        Base settings (box, settling...); for ``phi`` its MC phase is the calibration's.
    seed : int
        Root seed of the ensemble.
    executor : concurrent.futures.Executor, optional
        Where the segments run; default a local process pool on every core (see
        :func:`executor`).
    cache : path-like, True or None
        Cache directory; True (default) for :func:`default_cache`; None stores nothing and
        keeps the configurations in memory.
    progress : bool
        Show a progress bar over the segments, with an ETA.
    polydispersity : float
        Relative width of the mobile grains' diameters (:class:`GaussianDiameters`); 0
        (default) is monodisperse, as in the paper's simulation.
    record_supports : bool
        Also record, for every configuration, the supports each grain rested on when the
        settling last found it stable (:func:`bridges.shake`); its packing is then a
        :class:`bridges.shaking.SettledPacking`. The states are the same as without it;
        only the last cycle before each configuration is recorded, which costs about a
        tenth of a cycle per configuration (more when the states are cached without the
        supports: the segments ending at the configurations are shaken again).

    Returns
    -------
    Ensemble

    Raises
    ------
    ValueError
        On bad parameters.
    TypeError
        If ``record_supports`` is not a bool.
    RuntimeError
        If a task fails; finished tasks are cached and a new call resumes.

    Examples
    --------
    %(small_ensemble)s
    >>> [(c.run, c.index, c.cycle) for c in runs]
    [(0, 0, 2), (0, 1, 4), (1, 0, 2), (1, 1, 4)]
    """
    checked = validate(phi, amplitude=amplitude, runs=runs, configs=configs, every=every,
                       equilibrate=equilibrate, n=n, settings=settings, seed=seed,
                       polydispersity=polydispersity)
    if not isinstance(record_supports, bool):
        raise TypeError(f"record_supports must be a bool, got {type(record_supports).__name__}")
    conditions, runs, indices, configs, every, equilibrate, n, seed, width = (
        checked[key] for key in ("conditions", "runs", "run_indices", "configs", "every",
                                 "equilibrate", "n", "seed", "polydispersity"))
    store = Store(_cache_dir(cache))
    store.prepare("states")
    if record_supports:
        store.prepare("supports")
    sampled_cycles = [equilibrate + k * every for k in range(configs)]
    checkpoints = sorted(set(range(every, equilibrate, every)) | set(sampled_cycles))
    source = _simulation_source()

    chains = []
    for condition in conditions:
        for r in indices:
            sequence = np.random.SeedSequence(seed, spawn_key=(condition.seed_key(), r))
            run_seed = int(sequence.generate_state(1, dtype=np.uint64)[0])
            chains.append(_RunChain(condition, r, n, run_seed, checkpoints,
                                    dict.fromkeys(sampled_cycles), store, source, width,
                                    record_supports))
    cached = sum(len(checkpoints) - chain.remaining() for chain in chains)
    with resolve(executor) as pool:
        computed = drive(pool, chains, progress, "shaking")

    configurations = []
    for chain in chains:
        for k, cycle in enumerate(sampled_cycles):
            key = chain.keys[cycle]
            supports_path = (store.path("supports", chain.supports_keys[cycle])
                             if record_supports else None)
            configurations.append(Configuration(
                chain.condition, chain.run, k, cycle, chain.seed, key,
                store.path("states", key), chain.sampled[cycle],
                _supports_path=supports_path))
    return Ensemble(tuple(conditions), tuple(configurations), n, runs, configs, every,
                    equilibrate, seed, computed, cached, store.directory, width,
                    {(chain.condition.value, chain.run): dict(chain.keys) for chain in chains},
                    record_supports)


# ------------------------------------------------------------------------------ analysis
@dataclass(frozen=True, eq=False)
class AnalysedConfiguration:
    """The bridges of one configuration, and where it comes from.

    :mod:`bridges.stats` and :func:`bridges.fits.bootstrap` accept a list of these as a
    list of per-configuration tables (through :meth:`table`).

    Attributes
    ----------
    configuration : Configuration
    bridge_table : bridges.BridgeTable
    coordination : float
        Mean contacts per mobile grain at the analysis tolerance (floor included).
    fraction_in_bridges : float
        Fraction of mobile grains in bridges.
    packing_fraction : float
        Bulk packing fraction (margin 3 d; NaN for a bed too shallow for a bulk region).
    """

    configuration: Configuration
    bridge_table: BridgeTable
    coordination: float
    fraction_in_bridges: float
    packing_fraction: float

    def table(self) -> BridgeTable:
        """The bridge table (the protocol of :mod:`bridges.stats`)."""
        return self.bridge_table


def _analyse_one(packing: Packing, tol: float, rule: str, axis: str,
                 linear_rule: str = "path") -> dict:
    """One task: the bridges of one packing as plain arrays (the layout of the cache)."""
    network = contact_network(packing, tol=tol)  # one neighbour search for bridges and Z
    bridge_set = find_bridges(packing, tol=tol, rule=rule, axis=axis, contacts=network,
                              linear_rule=linear_rule)
    table = bridge_set.table()
    mobile = ~packing.fixed
    phi = recipe.bulk_packing_fraction(packing)
    arrays = {name: np.asarray(table[name]) for name in ("size", "base_extension", "theta",
                                                          "end_to_end", "n_base")}
    arrays["kind"] = np.asarray(table["kind"], dtype=str)
    arrays["spans_box"] = np.asarray(table["spans_box"], dtype=bool)
    for name in ("members", "base"):
        rows = [np.asarray(ids, dtype=np.int64) for ids in table[name]]
        arrays[f"{name}_flat"] = (np.concatenate(rows) if rows
                                  else np.zeros(0, dtype=np.int64))
        arrays[f"{name}_offsets"] = np.cumsum([0] + [len(ids) for ids in rows],
                                              dtype=np.int64)
    # contacts per grain, the floor counting as one, from the two functions the public API
    # has always had (the result objects around them are changing)
    coordination = network.coordination()
    arrays["coordination"] = np.array(coordination[mobile].mean())
    arrays["fraction_in_bridges"] = np.array(bridge_set.fraction_in_bridges)
    arrays["packing_fraction"] = np.array(phi)
    return arrays


def _from_arrays(configuration: Configuration, arrays) -> AnalysedConfiguration:
    def split(name):
        flat, offsets = arrays[f"{name}_flat"], arrays[f"{name}_offsets"]
        return [tuple(flat[a:b].tolist()) for a, b in itertools.pairwise(offsets)]

    columns = {name: arrays[name] for name in ("size", "kind", "base_extension", "theta",
                                               "end_to_end", "n_base", "spans_box")}
    columns["members"], columns["base"] = split("members"), split("base")
    return AnalysedConfiguration(configuration, BridgeTable(columns),
                                 float(arrays["coordination"]),
                                 float(arrays["fraction_in_bridges"]),
                                 float(arrays["packing_fraction"]))


class _TableChain:
    """The analysis of one configuration: a chain of zero or one task."""

    def __init__(self, configuration, key, store, parameters):
        self.configuration, self.key, self.store = configuration, key, store
        self.parameters = parameters
        self.arrays = None
        self.todo = not store.has("tables", key)

    def remaining(self) -> int:
        return int(self.todo)

    def next_task(self):
        if not self.todo:
            return None
        c = self.configuration
        return (_analyse_one, (c.packing(), *self.parameters),
                f"analysis of {c.condition}, run {c.run}, configuration {c.index}")

    def done(self, arrays: dict) -> None:
        self.todo = False
        path = self.store.path("tables", self.key)
        if path is not None:
            with atomic_write(path, "wb") as handle:
                np.savez(handle, ensemble_key=np.array(self.key), **arrays)
        self.arrays = arrays

    def result(self) -> AnalysedConfiguration:
        if self.arrays is None:
            path = self.store.path("tables", self.key)
            try:
                with np.load(path, allow_pickle=False) as archive:
                    if str(archive["ensemble_key"]) != self.key:
                        raise ValueError("it holds another table than its name says")
                    self.arrays = {name: archive[name] for name in archive.files}
            except (ValueError, OSError, KeyError, zipfile.BadZipFile) as error:
                raise ValueError(f"damaged cache entry {path} ({error}): remove it and run "
                                 f"again to recompute it") from None
        return _from_arrays(self.configuration, self.arrays)


class EnsembleTables:
    """Bridge tables of an ensemble at one tolerance, rule, axis and linear rule
    (from :func:`analyse`).

    ``tables[value]`` is the list of :class:`AnalysedConfiguration` of the condition whose
    φ (or amplitude) is ``value``, in run and index order: pass it to :mod:`bridges.stats`
    and :func:`bridges.fits.bootstrap` as a list of configurations.

    Attributes
    ----------
    ensemble : Ensemble
    tol : float
    rule, axis, linear_rule : str
    configurations : tuple of AnalysedConfiguration
    computed, cached : int
        Tables computed by this call and found in the cache.
    """

    def __init__(self, ensemble, tol, rule, axis, configurations, computed, cached,
                 linear_rule="path"):
        self.ensemble, self.tol, self.rule, self.axis = ensemble, tol, rule, axis
        self.linear_rule = linear_rule
        self.configurations = tuple(configurations)
        self.computed, self.cached = computed, cached

    def __repr__(self) -> str:
        return (f"EnsembleTables({len(self.configurations)} configurations of "
                f"{len(self.ensemble.conditions)} conditions, tol {self.tol:g}, {self.rule})")

    @property
    def conditions(self) -> tuple[float, ...]:
        """The values (φ or amplitude) of the conditions, in the order of the ensemble."""
        return tuple(c.value for c in self.ensemble.conditions)

    def __getitem__(self, value: float) -> list[AnalysedConfiguration]:
        chosen = [c for c in self.configurations if c.configuration.condition.value == value]
        if not chosen:
            raise KeyError(f"no condition {value!r}; conditions are {self.conditions}")
        return chosen

    def pooled(self, value: float) -> BridgeTable:
        """Every bridge of one condition in one :class:`bridges.BridgeTable`.

        Rows come configuration by configuration, in the order of ``self[value]``;
        :meth:`origin` gives the run, configuration and cycle of each row.
        """
        chosen = self[value]
        tables = [c.bridge_table for c in chosen]
        columns = {}
        for name in tables[0].columns:
            parts = [t[name] for t in tables]
            columns[name] = (np.concatenate(parts) if parts[0].dtype != object
                             else [row for part in parts for row in part])
        return BridgeTable(columns)

    def origin(self, value: float) -> dict[str, np.ndarray]:
        """Columns ``run``, ``config`` and ``cycle`` for the rows of :meth:`pooled`."""
        chosen = self[value]
        repeat = [len(c.bridge_table) for c in chosen]
        return {name: np.repeat([getattr(c.configuration, attribute) for c in chosen], repeat)
                for name, attribute in (("run", "run"), ("config", "index"),
                                        ("cycle", "cycle"))}

    def to_pandas(self):
        """Every bridge of every condition in one :class:`pandas.DataFrame`.

        The columns of :meth:`to_csv`: ``phi`` (or ``amplitude``: the condition's value),
        ``run``, ``config`` and ``cycle`` (int64), then those of
        :meth:`bridges.BridgeTable.to_pandas`; rows condition by condition, each as
        :meth:`pooled` orders them, on a fresh RangeIndex named ``bridge``. Select a
        condition with ``frame[frame.phi == 0.58]``, group configurations by
        ``["phi", "run", "config"]``.

        Requires pandas (``pip install 'bridges[pandas]'``).

        Raises
        ------
        ImportError
            If pandas is not installed.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("EnsembleTables.to_pandas needs pandas: pip install "
                              "'bridges[pandas]' (or pip install 'pandas>=2')") from None
        parts = []
        for condition in self.ensemble.conditions:
            frame = self.pooled(condition.value).to_pandas()
            origin = self.origin(condition.value)
            front = {condition.label: np.full(len(frame), float(condition.value)),
                     **{name: np.asarray(values, dtype=np.int64)
                        for name, values in origin.items()}}
            for position, (name, values) in enumerate(front.items()):
                frame.insert(position, name, values)
            parts.append(frame)
        frame = pd.concat(parts, ignore_index=True)
        frame.index.name = "bridge"
        return frame

    def to_csv(self, directory: str | os.PathLike) -> list[Path]:
        """Write each condition's pooled table as CSV; returns the paths written.

        ``<label><value>_tol<tol>_<rule>.csv`` with the columns ``phi`` (or ``amplitude``),
        ``run``, ``config``, ``cycle`` and those of :meth:`bridges.BridgeTable.to_csv`
        (which :func:`bridges.read_table` reads back, ignoring the first four). Atomic.
        """
        directory = Path(directory)
        written = []
        for condition in self.ensemble.conditions:
            table, origin = self.pooled(condition.value), self.origin(condition.value)
            header = [condition.label, "run", "config", "cycle", *table.columns]
            lines = [",".join(header)]
            for row in range(len(table)):
                values = [repr(condition.value), *(str(origin[k][row]) for k in origin)]
                for name in table.columns:
                    value = table[name][row]
                    if name in ("members", "base"):
                        values.append(" ".join(map(str, value)))
                    elif isinstance(value, np.floating):
                        values.append(repr(float(value)))
                    else:
                        values.append(str(value))
                lines.append(",".join(values))
            # repr: distinct values never share a file name
            path = directory / (f"{condition.label}{condition.value!r}_tol{self.tol!r}_"
                                f"{self.rule}.csv")
            with atomic_write(path, "w") as handle:
                handle.write("\n".join(lines) + "\n")
            written.append(path)
        return written

    def summary(self, n_boot: int = recipe.N_BOOT, seed: int = 0) -> list[dict]:
        """Per condition: measured φ, Z, fraction in bridges, α, τ and ν with error bars.

        The numbers of :mod:`bridges.recipe` (:func:`bridges.recipe.headlines`): φ, Z and
        the fraction are means over configurations with their standard error; α (n =
        2..10, linear), τ (n >= 7, all) and ν carry the bootstrap error over
        configurations. A value the data cannot support is NaN, and an error bar the
        bootstrap cannot give (no spread, split between modes) is NaN, the reason under
        ``"<name>_note"``.

        Returns
        -------
        list of dict
            Keys ``label``, ``value``, ``configurations``, ``bridges``, ``phi``,
            ``phi_err``, ``z``, ``z_err``, ``fraction``, ``fraction_err``, ``alpha``,
            ``alpha_err``, ``tau``, ``tau_err``, ``nu``, ``nu_err`` (and notes).
        """
        rows = []
        for condition in self.ensemble.conditions:
            chosen = self[condition.value]
            row = {"label": condition.label, "value": condition.value,
                   "configurations": len(chosen),
                   "bridges": sum(len(c.bridge_table) for c in chosen)}
            for name, found in recipe.headlines(chosen, n_boot=n_boot, seed=seed).items():
                row[name], row[f"{name}_err"] = found.value, found.stderr
                if found.note:
                    row[f"{name}_note"] = found.note
            rows.append(row)
        return rows


@_shared_doc
def analyse(runs: Ensemble, *, tol: float, rule: str = "lowest-centroid", axis: str = "chain",
            executor=None, cache=True, progress: bool = False,
            linear_rule: str = "path") -> EnsembleTables:
    """The bridges of every configuration of an ensemble, cached like the states.

    Parameters
    ----------
    runs : Ensemble
        From :func:`run`.
    tol : float
        Relative contact gap tolerance (see :func:`bridges.find_bridges`).
    rule : str
        Stabilising-triplet rule (``"lowest-centroid"`` or ``"lowest-separation"``).
    axis : str
        Main-axis construction for Θ.
    linear_rule : str
        Linear/complex criterion (``"path"``, ``"base"`` or ``"loops"``; see
        :func:`bridges.find_bridges`).
    executor : concurrent.futures.Executor, optional
        As in :func:`run`.
    cache : path-like, True or None
        As in :func:`run` (the tables go beside the states).
    progress : bool
        Show a progress bar over the configurations.

    Returns
    -------
    EnsembleTables

    Examples
    --------
    %(small_ensemble)s
    >>> tables = br.ensemble.analyse(runs, tol=1e-3, executor=br.ensemble.SerialExecutor(),
    ...                              cache=None)
    >>> len(tables[0.05])
    4
    """
    if not isinstance(runs, Ensemble):
        raise TypeError(f"runs must be the Ensemble of bridges.ensemble.run, "
                        f"got {type(runs).__name__}")
    if isinstance(tol, bool) or not isinstance(tol, int | float | np.floating) \
            or not np.isfinite(tol) or tol < 0:
        raise ValueError(f"tol must be a finite number >= 0, got {tol!r}")
    for name, value in (("rule", rule), ("axis", axis), ("linear_rule", linear_rule)):
        if not isinstance(value, str):
            raise TypeError(f"{name} must be a string, got {type(value).__name__}")
    tol = float(tol)
    # bad analysis parameters should fail here, in one line, and not in every task: the
    # library validates them on a one-grain packing
    find_bridges(Packing([[0.0, 0.0, 0.5]], [0.5], box=(2.0, 2.0), floor=0.0),
                    tol=tol, rule=rule, axis=axis, linear_rule=linear_rule)
    store = Store(_cache_dir(cache))
    store.prepare("tables")
    source = _analysis_source()
    chains = []
    for configuration in runs:
        key = digest({"what": "table", **versions(), "source": source,
                       "state": configuration.key, "tol": tol, "rule": rule, "axis": axis,
                       "linear_rule": linear_rule})
        chains.append(_TableChain(configuration, key, store, (tol, rule, axis, linear_rule)))
    cached = sum(1 - chain.remaining() for chain in chains)
    with resolve(executor) as pool:
        computed = drive(pool, chains, progress, f"bridges at tol {tol:g}")
    return EnsembleTables(runs, tol, rule, axis, [chain.result() for chain in chains],
                          computed, cached, linear_rule)


def burn_in(runs: Ensemble, value: float | None = None, z: float = 2.0) -> Stationarity:
    """Check the burn-in of an ensemble: is φ stationary before the first kept configuration?

    φ (bulk, margin 3 d) is read from every cached checkpoint of every run of one condition
    (the equilibration checkpoints every ``every`` cycles and the sampled configurations)
    and tested by :func:`bridges.shaking.stationarity` with the runs as independent
    repeats. ``result.reached_before(runs.equilibrate)`` says whether the kept
    configurations are steady-state samples; ``result.burn_in`` is the cycle the runs
    needed.

    Parameters
    ----------
    runs : Ensemble
        From :func:`run` with a cache (the checkpoints are read from it).
    value : float, optional
        The condition (φ or amplitude); default the only one.
    z : float
        Standard errors allowed by the test.

    Returns
    -------
    bridges.shaking.Stationarity
        Over the checkpoint cycles (at least 4 are needed: ``equilibrate`` a few times
        ``every``, or more configurations).
    """
    if not isinstance(runs, Ensemble):
        raise TypeError(f"runs must be the Ensemble of bridges.ensemble.run, "
                        f"got {type(runs).__name__}")
    if runs.cache is None:
        raise ValueError("burn_in reads the checkpoints from the cache: run with a cache")
    values = [c.value for c in runs.conditions]
    if value is None:
        if len(values) != 1:
            raise ValueError(f"give value=, one of {values}")
        value = values[0]
    if value not in values:
        raise ValueError(f"no condition {value!r}; conditions are {values}")
    store = Store(runs.cache)
    chains = [keys for (condition, _), keys in runs.checkpoints.items() if condition == value]
    cycles = np.array(sorted(chains[0]), dtype=np.int64)
    phi = np.array([[load(store.path("states", keys[c])).packing_fraction(
        margin=recipe.PHI_MARGIN) for c in cycles] for keys in chains])
    return stationarity(cycles, phi, z=z, min_points=min(8, max(4, len(cycles) // 2)))
