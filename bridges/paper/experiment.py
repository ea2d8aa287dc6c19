"""The paper's systems at one parameter scale, computed once and shared by the figure notebooks.

Two kinds of system:

- **Simulations** at φ = 0.58, 0.59, 0.60, 0.62: an ensemble of shaken monodisperse packings
  (:func:`bridges.ensemble.run`) with the parameters of the :class:`Scale`, so that every
  notebook analyses the same cached configurations (:func:`simulations`).
- **"Experiment" systems**, since no scan of the paper is public: shaken packings of beads
  like the paper's (:data:`BEADS`: 200 ± 15 µm at φ ≈ 0.623, 300 ± 50 µm at φ ≈ 0.597; their
  amplitudes come from calibration rows of their own size distribution), rendered with the
  scene of ``params/scenes/experiment_<name>.toml``, segmented with
  :func:`bridges.segment_grains` and analysed like a measured packing (:func:`scans`,
  :func:`experiment_tables`). The true packing of each scan is analysed the same way beside
  it, so that what imaging does to the numbers shows.
- **DEM stand-ins** (:data:`POURS`): a committed LAMMPS pour of frictional spheres
  (``paper/data/dem/``, made by ``scripts/dem_pours.py``) standing in for a bead system, a
  second, physically frictional packing beside the shaken one, rendered with that system's
  scene and segmented and analysed like its scans (:func:`scans` of a :class:`Pour`).

A scan is one packing, so its error bars come from a bootstrap over lateral blocks of the
analysed region (``Scale.blocks`` per side) of every scan: bridges of neighbouring blocks
are weakly correlated, which makes these error bars somewhat optimistic.

The shaken packings are cached by :mod:`bridges.ensemble`; the segmented scans beside them
(``<cache>/scans/<key>.npz``, atomic, read with ``allow_pickle=False``) under a digest of the
state, the scene, the voxel size and the source of the rendering and segmentation code.

At an archived scale (the paper's) the committed archive is the record instead: what it
lacks is shaken and added to it, unless the environment variable ``BRIDGES_ARCHIVE`` is
``as-is`` (``make figures SCALE=paper ARCHIVE=as-is``, :func:`archive_mode`): then the
archive is read as it stands, every run it holds and nothing shaken, and a bead system whose
scan it does not hold yet is left out (:func:`skipped_beads`).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bridges import archive, ensemble, fits, paths, recipe, stats
from bridges._cache import digest, source_digest, versions
from bridges._clusters import find_bridges
from bridges._compare import match_grains
from bridges._contacts import contacts as _contacts
from bridges._packing import Packing, load, read_lammps_dump
from bridges._table import BridgeTable
from bridges.imaging import Scene, pair_scores, render, segment_grains
from bridges.paper.results import Headline
from bridges.shaking import ShakeSettings, bond_order, calibrated_range, settings_for_phi, simulate

__all__ = ["ARCHIVE_MODES", "BEADS", "POURS", "SCALES", "TOLERANCES", "Beads", "ExperimentTables",
           "Pour", "Scale", "Scan", "System", "ToleranceRule", "alpha_variants", "archive_mode",
           "contact_tolerance", "dem_data", "ensemble_at", "estimate", "estimate_fit",
           "experiment_tables", "headline", "order", "pour_windows", "scale", "scan_archive",
           "scanned_packings", "scans", "shaken_packing", "simulation_archive", "simulation_runs",
           "simulations", "size_fits", "size_fits_text", "size_headlines", "skipped_beads",
           "systems", "tolerance_bracket", "tolerance_scores"]


@dataclass(frozen=True)
class Beads:
    """A bead system of the paper's experiment.

    Attributes
    ----------
    name : str
        ``"mono"`` or ``"poly"``.
    diameter_um, sd_um : float
        Mean diameter and its standard deviation, µm.
    count : int
        Beads in the paper's scan.
    phi : float
        The paper's packing fraction, the target of the shaking.
    """

    name: str
    diameter_um: float
    sd_um: float
    count: int
    phi: float

    @property
    def diameter_sd(self) -> float:
        """Relative standard deviation of the diameters (:class:`bridges.ShakeSettings`)."""
        return self.sd_um / self.diameter_um

    @property
    def system(self) -> str:
        """The name of the system in :mod:`bridges.paper.results`, e.g. ``"experiment.mono"``."""
        return f"experiment.{self.name}"

    @property
    def scene_file(self) -> Path:
        """The scene of its scans, ``params/scenes/experiment_<name>.toml``."""
        return paths.ROOT / "params" / "scenes" / f"experiment_{self.name}.toml"


BEADS = {"mono": Beads("mono", 200.0, 15.0, 18000, 0.623),
         "poly": Beads("poly", 300.0, 50.0, 5000, 0.597)}
"""The paper's two bead systems (its text: glass beads, µCT at 6.88 µm voxels)."""


@dataclass(frozen=True)
class Pour:
    """A committed DEM pour standing in for a bead system: frictional spheres poured by
    LAMMPS (``scripts/dem_pours.py``) as many as the bead system's scan holds.

    Attributes
    ----------
    name : str
        E.g. ``"mono-dem"``.
    beads : Beads
        The bead system it stands in for: its scans' scene, contact tolerance and φ.

    Notes
    -----
    The deck pours equal spheres, so a stand-in for beads with a spread of diameters is
    monodisperse; its friction was chosen by ``scripts/dem_pours.py`` (the μ whose smaller
    pours come nearest the beads' φ), and the manifest ``pours.csv`` says which.
    """

    name: str
    beads: Beads

    @property
    def system(self) -> str:
        """Its name in :mod:`bridges.paper.results`, the DEM variant of the bead system's,
        ``"experiment.mono:dem"``: listed beside it, without a paper value of its own."""
        return f"{self.beads.system}:dem"

    @property
    def path(self) -> Path:
        """The committed dump: the one untapped pour of the manifest
        ``paper/data/dem/pours.csv`` with as many grains as the beads' scan.

        Raises
        ------
        FileNotFoundError
            Without the manifest or the dump.
        ValueError
            If the manifest lists no such pour, or more than one.
        """
        manifest = dem_data() / "pours.csv"
        with open(manifest, newline="") as handle:
            rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
        chosen = [row["file"] for row in rows
                  if row["state"] == "pour" and int(row["grains"]) == self.beads.count]
        if len(chosen) != 1:
            raise ValueError(f"{manifest} lists {len(chosen)} untapped pours of "
                             f"{self.beads.count} grains for {self.system}, expected one "
                             f"(python scripts/dem_pours.py --stand-in makes it)")
        path = dem_data() / chosen[0]
        if not path.is_file():
            raise FileNotFoundError(f"{path}: the pour of {self.system} is in the manifest "
                                    f"but not on disk")
        return path

    def packing(self) -> Packing:
        """The poured packing (periodic in x and y, floor at the box's lower z)."""
        return read_lammps_dump(self.path)


POURS = {"mono-dem": Pour("mono-dem", BEADS["mono"])}
"""The DEM stand-ins, each beside the bead system it stands in for."""


def dem_data() -> Path:
    """Where the DEM pours are committed (``scripts/dem_pours.py``)."""
    return paths.ROOT / "paper" / "data" / "dem"


@dataclass(frozen=True)
class Scale:
    """Every parameter of the shared systems at one scale (``"quick"`` or ``"paper"``).

    Attributes
    ----------
    name : str
    phis : tuple of float
        Target packing fractions of the simulations.
    n, box : int, float
        Mobile grains and lateral box (diameters) of a simulated packing.
    runs, configs, every, equilibrate, seed : int
        The ensemble (:func:`bridges.ensemble.run`).
    beads : int or None
        Beads per scan; None for the paper's counts.
    scans : int
        Independent scans per bead system.
    scan_equilibrate : int
        Shaking cycles of a scanned packing after its first deposit.
    voxels_per_diameter : float or None
        Resolution of the scans per mean bead diameter; None for the scene's (the paper's).
    blocks : int
        Lateral blocks per side of each scan for the bootstrap.
    margin : float
        Width (mean diameters) of the band along the scan's side faces whose grains may not
        be bridge members: their neighbours beyond the face are not in the scan.
    tolerance_beads : int
        Beads of the independent scan that measures the scans' contact tolerance
        (:func:`contact_tolerance`), at the scans' resolution and noise.
    archived : bool
        The simulations are kept as data in :func:`simulation_archive` (committed, read
        without shaking; only missing runs are shaken) rather than in the cache alone.
    """

    name: str
    phis: tuple[float, ...]
    n: int
    box: float
    runs: int
    configs: int
    every: int
    equilibrate: int
    seed: int
    beads: int | None
    scans: int
    scan_equilibrate: int
    voxels_per_diameter: float | None
    blocks: int
    margin: float
    tolerance_beads: int
    archived: bool = False

    def bead_count(self, beads: Beads) -> int:
        """Beads per scan of a system at this scale."""
        return beads.count if self.beads is None else self.beads

    def scan_box(self, beads: Beads, count: int | None = None) -> float:
        """Lateral box of a scanned packing of ``count`` beads (by default the scale's):
        as wide as the bed is high (a cubic sample)."""
        mean_volume = math.pi / 6 * (1 + 3 * beads.diameter_sd**2)  # <d³> of the Gaussian
        count = self.bead_count(beads) if count is None else count
        return (count * mean_volume / beads.phi) ** (1 / 3)

    def grain_cycles(self) -> int:
        """Grain-cycles of shaking the whole scale takes from an empty cache."""
        simulations = len(self.phis) * self.runs * self.n * (
            self.equilibrate + (self.configs - 1) * self.every)
        experiment = sum((self.scans * self.bead_count(b) + self.tolerance_beads)
                         * self.scan_equilibrate for b in BEADS.values())
        return simulations + experiment

    def expected_minutes(self, workers: int = 2) -> float:
        """Rough wall time of the shaking from an empty cache, in minutes.

        From the cost measured on this project's 2-core machine, about 2.5e-4 s per grain and
        cycle on one core (the strong MC phase of the high-φ rows costs about twice the
        default's); rendering and segmentation come on top.
        """
        return self.grain_cycles() * 2.5e-4 / max(int(workers), 1) / 60


SCALES = {
    # quick: minutes on two cores; small packings and few configurations, so the numbers
    # carry large error bars and their φ falls short of the targets (short equilibration)
    "quick": Scale("quick", (0.58, 0.59, 0.60, 0.62), n=500, box=6.0, runs=4, configs=3,
                   every=25, equilibrate=100, seed=0, beads=1000, scans=2,
                   scan_equilibrate=120, voxels_per_diameter=10.0, blocks=2, margin=1.0,
                   tolerance_beads=500),
    # paper: 1630 grains, 100 starts x 2 configurations 500 cycles apart (~200 per φ), the
    # paper's bead counts at the scanner's resolution; 1500 cycles of equilibration from a
    # fresh deposit: runs of 2100 cycles at each φ (paper/decorrelation.md) found φ
    # stationary from about cycle 950 at 0.59-0.62 (the calibration's 600-cycle runs saw
    # only 300), and 600 cycles left φ rising by 0.003 between the two kept configurations
    "paper": Scale("paper", (0.58, 0.59, 0.60, 0.62), n=1630, box=10.0, runs=100, configs=2,
                   every=500, equilibrate=1500, seed=0, beads=None, scans=1,
                   scan_equilibrate=2000, voxels_per_diameter=None, blocks=4, margin=2.0,
                   tolerance_beads=2000, archived=True),
}
"""The two parameter scales of the reports."""


def scale(name) -> Scale:
    """The :class:`Scale` called ``name`` (a key of :data:`SCALES`), or a Scale itself."""
    if isinstance(name, Scale):
        return name
    if not isinstance(name, str):
        raise TypeError(f"scale must be a name or a Scale, got {type(name).__name__}")
    if name not in SCALES:
        raise ValueError(f"scale must be one of {sorted(SCALES)}, got {name!r}")
    return SCALES[name]


# --------------------------------------------------------------------------- simulations
def simulation_archive() -> Path:
    """Where the paper-scale simulations are kept as data (:mod:`bridges.archive`)."""
    return paths.ROOT / "paper" / "data" / "simulations"


def scan_archive() -> Path:
    """Where the paper-scale scans are kept as data: per bead system, the shaken packing
    (:mod:`bridges.archive`) and beside it the grains segmented from its scan."""
    return paths.ROOT / "paper" / "data" / "scans"


ARCHIVE_MODES = ("grow", "as-is")
"""How an archived scale treats its archive (:func:`archive_mode`)."""


def archive_mode() -> str:
    """How an archived scale treats its archive, from the environment variable
    ``BRIDGES_ARCHIVE``: ``"grow"`` (unset or empty, the default) shakes and adds the runs
    it lacks; ``"as-is"`` reads the runs it holds and shakes nothing, leaving out the bead
    systems whose scans it does not hold yet (a build from a partial archive). In both, a
    scan the archive holds but has not segmented yet is segmented once and its grains kept
    beside it (``foundNNN.npz``, :func:`scans`).

    Raises
    ------
    ValueError
        For any other value.
    """
    mode = os.environ.get("BRIDGES_ARCHIVE", "") or "grow"
    if mode not in ARCHIVE_MODES:
        raise ValueError(f"BRIDGES_ARCHIVE must be one of {ARCHIVE_MODES} (or unset), "
                         f"got {mode!r}")
    return mode


def _from_archive(directory: Path, *, phi, runs: int, provenance: dict | None = None,
                  executor, cache, progress, **shaking) -> ensemble.Ensemble:
    """Runs 0..runs-1 of an archive at each φ: the missing ones shaken and added first, or
    under ``BRIDGES_ARCHIVE=as-is`` only those it holds."""
    if archive_mode() == "as-is":
        return archive.read(directory, phi=phi, runs=range(runs), missing="skip")
    archive.grow(directory, phi=np.atleast_1d(phi).tolist(), runs=runs, executor=executor,
                 cache=cache, progress=progress, provenance=provenance, **shaking)
    return archive.read(directory, phi=phi, runs=range(runs))


def _shaking(s: Scale) -> dict:
    return {"configs": s.configs, "every": s.every, "equilibrate": s.equilibrate, "n": s.n,
            "settings": ShakeSettings(box=(s.box, s.box)), "seed": s.seed}


def simulation_runs(scale_, *, phis=None, runs: int | None = None, executor=None, cache=True,
                    progress: bool = False) -> ensemble.Ensemble:
    """The shaken configurations of a scale's simulations, before any analysis.

    At an archived scale they are the committed archive's (:func:`simulation_archive`),
    whose missing runs are shaken and added, or under ``BRIDGES_ARCHIVE=as-is`` the runs it
    holds (:func:`archive_mode`); otherwise the ensemble's cache.

    Parameters
    ----------
    scale_ : str or Scale
    phis : sequence of float, optional
        Target packing fractions, by default the scale's.
    runs : int, optional
        Runs 0..runs-1 of each φ, by default the scale's.
    executor, cache, progress
        As in :func:`bridges.ensemble.run`.

    Returns
    -------
    bridges.ensemble.Ensemble
    """
    s = scale(scale_)
    phis = list(s.phis if phis is None else phis)
    runs = s.runs if runs is None else runs
    if s.archived:
        return _from_archive(simulation_archive(), phi=phis, runs=runs, executor=executor,
                             cache=cache, progress=progress, **_shaking(s))
    return ensemble.run(phi=phis, runs=runs, executor=executor, cache=cache, progress=progress,
                        **_shaking(s))


def simulations(scale_, *, tol: float, rule: str = "lowest-centroid", executor=None,
                cache=True, progress: bool = False) -> ensemble.EnsembleTables:
    """The simulated ensemble of a scale (:func:`simulation_runs`), analysed at ``tol`` and
    ``rule`` (cached).

    Parameters
    ----------
    scale_ : str or Scale
    tol : float
        Relative contact gap tolerance.
    rule : str
        Stabilising-triplet rule.
    executor, cache, progress
        As in :func:`bridges.ensemble.run`.

    Returns
    -------
    bridges.ensemble.EnsembleTables
    """
    runs = simulation_runs(scale_, executor=executor, cache=cache, progress=progress)
    return ensemble.analyse(runs, tol=tol, rule=rule, executor=executor, cache=cache,
                            progress=progress)


def _archived_scale(phi: float, **protocol) -> Scale | None:
    """The archived scale whose simulations run at ``phi`` with these :class:`Scale`
    fields (``n``, ``box``, ``every``...), if any."""
    for s in SCALES.values():
        if (s.archived and any(math.isclose(phi, p) for p in s.phis)
                and all(getattr(s, k) == v for k, v in protocol.items())):
            return s
    return None


def ensemble_at(phi: float | None = None, *, amplitude: float | None = None, runs: int,
                configs: int, every: int, equilibrate: int | None = None, n: int,
                settings: ShakeSettings | None = None, seed: int = 0, executor=None,
                cache=True, progress: bool = False) -> ensemble.Ensemble:
    """:func:`bridges.ensemble.run` at one condition, read from the committed archive when
    an archived scale's simulations are this ensemble: target ``phi``, default settings in
    the scale's box, the scale's ``n``, ``configs``, ``every``, ``equilibrate`` and
    ``seed`` (:func:`simulation_runs`, so that nothing archived is shaken again).

    Parameters
    ----------
    phi, amplitude : float
        The condition (exactly one), as in :func:`bridges.ensemble.run`.
    runs, configs, every, equilibrate, n, settings, seed, executor, cache, progress
        As in :func:`bridges.ensemble.run` (``runs`` a count).

    Returns
    -------
    bridges.ensemble.Ensemble
    """
    shaking = {"runs": runs, "configs": configs, "every": every, "equilibrate": equilibrate,
               "n": n, "settings": settings, "seed": seed, "executor": executor,
               "cache": cache, "progress": progress}
    if phi is not None and amplitude is None:
        archived = _archived_scale(phi, n=n, configs=configs, every=every,
                                   equilibrate=equilibrate, seed=seed)
        if archived is not None and settings == _shaking(archived)["settings"]:
            return simulation_runs(archived, phis=[phi], runs=runs, executor=executor,
                                   cache=cache, progress=progress)
    return ensemble.run(phi=None if phi is None else [phi], amplitude=amplitude, **shaking)


def shaken_packing(phi: float, *, n: int, box: float, cycles: int, seed: int
                   ) -> tuple[Packing, str]:
    """One packing shaken at target ``phi``: where an archived scale's simulations sample
    ``n`` grains in this box at ``cycles``, the configuration of its run ``seed`` there
    (read, or shaken into the archive when it lacks it); otherwise :func:`bridges.simulate`
    with ``seed`` at the calibrated settings.

    Parameters
    ----------
    phi : float
    n, box, cycles, seed
        Mobile grains, side of the square box, shaking cycles after the first deposit, and
        the seed (at an archived scale: the run).

    Returns
    -------
    packing : Packing
    source : str
        Where it comes from, in words.
    """
    s = _archived_scale(phi, n=n, box=float(box))
    if (s is not None and 0 <= seed < s.runs
            and cycles in [s.equilibrate + k * s.every for k in range(s.configs)]):
        chosen = [c for c in simulation_runs(s, phis=[phi], runs=seed + 1)
                  if c.run == seed and c.cycle == cycles]
        if not chosen:
            raise ValueError(f"the {s.name}-scale archive at phi {phi:g} holds no run {seed} "
                             f"(BRIDGES_ARCHIVE={archive_mode()})")
        return chosen[0].packing(), f"run {seed} of the {s.name}-scale archive, cycle {cycles}"
    amplitude, settings = settings_for_phi(phi, settings=ShakeSettings(box=(box, box)))
    return (simulate(n=n, amplitude=amplitude, cycles=cycles, seed=seed, settings=settings),
            f"shaken here: seed {seed}, {cycles} cycles at amplitude {amplitude:.4f}")


# --------------------------------------------------------------------------------- scans
@dataclass(frozen=True, eq=False)
class Scan:
    """One synthetic scan of a shaken bead packing and the grains segmented from it, as
    :func:`scans` returns them (cached by ``key``).

    Attributes
    ----------
    beads : Beads
        The bead system scanned, or the one a DEM pour stands in for.
    truth : Packing
        The scanned packing: the shaken one (periodic, floor at 0, base grains fixed), or a
        DEM pour or a lateral window of it (:func:`pour_windows`).
    found : Packing
        Centres and radii recovered from the scan (no box, no floor).
    cut : ndarray of bool
        Recovered grains cut by a face of the scan.
    voxel_size : float
        Voxel edge, in mean bead diameters.
    shape : tuple of int
        Scan shape (nz, ny, nx).
    key : str
        Its cache key.
    target_phi : float
        The φ it was shaken to: the beads' φ, or the nearest end of the calibrated range of
        their size distribution when that does not reach it (see :func:`scans`); for a DEM
        pour, the beads' φ its friction was chosen for.
    width : float
        Lateral side of the scanned sample: its side faces are at 0 and ``width`` in x and y.
    """

    beads: Beads
    truth: Packing
    found: Packing
    cut: np.ndarray
    voxel_size: float
    shape: tuple[int, int, int]
    key: str
    target_phi: float
    width: float


def _scene(beads: Beads, s: Scale) -> Scene:
    scene = Scene.from_toml(beads.scene_file)
    if s.voxels_per_diameter is not None:
        scene = dataclasses.replace(scene, voxel_size=1.0 / s.voxels_per_diameter)
    return scene


def _scan_key(state_key: str, scene: Scene) -> str:
    source = source_digest([render, segment_grains, Scene])
    return digest({"what": "scan", **versions(), "source": source,
                             "state": state_key, "scene": repr(scene)})


def _segmented(truth: Packing, scene: Scene, key: str, path: Path | None
               ) -> tuple[Packing, np.ndarray, tuple[int, int, int]]:
    """The grains segmented from the scan of ``truth`` and which of them a face cuts, read
    from ``path`` when stored there, else rendered, segmented and stored (``path`` None:
    not stored); and the scan's shape."""
    origin, shape = scene.grid(truth.centres, truth.radii)
    if path is not None and path.is_file():
        packing = load(path, deep_overlaps="allow")  # our own segmentation, stored
        with np.load(path, allow_pickle=False) as stored:
            cut = stored["cut"]
    else:
        volume = render(truth, scene)
        segmentation = segment_grains(volume, scene.voxel_size, origin=origin)
        packing, cut = segmentation.packing, segmentation.cut
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            packing.save(path, extra={"cut": cut, "scan_key": np.array(key)})
    return packing, np.asarray(cut, dtype=bool), tuple(int(k) for k in shape)


def _beads(beads) -> Beads:
    if isinstance(beads, str):
        if beads not in BEADS:
            raise ValueError(f"beads must be one of {sorted(BEADS)}, got {beads!r}")
        return BEADS[beads]
    if not isinstance(beads, Beads):
        raise TypeError(f"beads must be a name or a Beads, got {type(beads).__name__}")
    return beads


def _scan_record(beads: Beads, independent: bool) -> Path:
    return scan_archive() / (f"{beads.name}-tolerance" if independent else beads.name)


def skipped_beads(scale_, *, tolerance: bool = True) -> dict[str, str]:
    """The bead systems left out of a build from the archive as it stands
    (``BRIDGES_ARCHIVE=as-is`` at an archived scale): those whose scanned packing, or with
    ``tolerance`` the independent packing of their contact tolerance
    (:func:`contact_tolerance`), the archive does not hold yet.

    Returns
    -------
    dict
        Name -> one line saying what is missing (empty in every other case).
    """
    s = scale(scale_)
    if not s.archived or archive_mode() != "as-is":
        return {}
    skipped = {}
    for name, beads in BEADS.items():
        needed = (False, True) if tolerance else (False,)
        absent = [_scan_record(beads, independent) for independent in needed
                  if not list(_scan_record(beads, independent).glob("phi_*/run*.npz"))]
        if absent:
            where = " and ".join(str(path.relative_to(paths.ROOT) if path.is_relative_to(
                paths.ROOT) else path) for path in absent)
            skipped[name] = (f"{beads.system}: left out, the archive holds no scan in {where} "
                             f"yet (BRIDGES_ARCHIVE=as-is)")
    return skipped


def scanned_packings(beads, scale_, *, independent: bool = False, executor=None, cache=True,
                     progress: bool = False, provenance: dict | None = None):
    """The shaken packings of a bead system's scans, before any imaging.

    At an archived scale the runs the archive lacks are shaken and added to it (resumable:
    a long run checkpoints every 500 cycles in the cache), which lets the shaking run on its
    own, ahead of rendering and segmentation.

    Parameters
    ----------
    beads : str or Beads
        ``"mono"``, ``"poly"`` or a :class:`Beads`.
    scale_ : str or Scale
    independent : bool
        The independent packing of ``Scale.tolerance_beads`` beads (its own seed and archive
        folder ``<beads>-tolerance``) whose scan measures the contact tolerance, instead of
        the analysed ones.
    executor, cache, progress
        As in :func:`bridges.ensemble.run`.
    provenance : dict, optional
        Written with archived runs (:func:`bridges.archive.write`).

    Returns
    -------
    runs : bridges.ensemble.Ensemble
        The shaken runs, one configuration each.
    directory : Path or None
        Where their segmentations are kept (None without a cache at the quick scale).
    target : float
        The φ they were shaken to (see :func:`scans`).
    """
    beads = _beads(beads)
    s = scale(scale_)
    count = s.tolerance_beads if independent else s.bead_count(beads)
    box = s.scan_box(beads, count)
    settings = ShakeSettings(box=(box, box), diameter_sd=beads.diameter_sd)
    target = float(np.clip(beads.phi, *calibrated_range(settings)))
    # checkpoints every 500 cycles at most, so that a long paper-scale run resumes
    shaking = {"configs": 1, "every": min(500, s.scan_equilibrate),
               "equilibrate": s.scan_equilibrate,
               "n": count,
               "settings": settings, "seed": s.seed + 1 if independent else s.seed}
    runs_wanted = 1 if independent else s.scans
    if s.archived:
        # the committed packing and its segmentation are the record (scan_archive)
        record = _scan_record(beads, independent)
        runs = _from_archive(record, phi=target, runs=runs_wanted, provenance=provenance,
                             executor=executor, cache=cache, progress=progress, **shaking)
        directory = record / archive.folder_name("phi", target)
    else:
        runs = ensemble.run(phi=target, runs=runs_wanted, executor=executor, cache=cache,
                            progress=progress, **shaking)
        directory = runs.cache / "scans" if runs.cache is not None else None
    return runs, directory, target


def scans(beads, scale_, *, independent: bool = False, executor=None, cache=True,
          progress: bool = False) -> list[Scan]:
    """The scans of a bead system at a scale: shaken, rendered, segmented, all cached; or
    those of a DEM stand-in, its windows (:func:`pour_windows`) rendered with the scene of
    the beads it stands in for and segmented (cached in ``<cache>/scans``).

    Parameters
    ----------
    beads, scale_, independent
        As in :func:`scanned_packings` (``independent``: the scan that measures the contact
        tolerance; a bead system only). ``beads`` may also be a :class:`Pour` or the name of
        one (a key of :data:`POURS`).
    executor, cache, progress
        As in :func:`bridges.ensemble.run` (the shaking runs on the executor; rendering and
        segmentation in this process).

    Returns
    -------
    list of Scan

    Notes
    -----
    The shaking targets the beads' φ through the calibration rows of their size
    distribution. Where those rows do not reach it (from fresh deposits the 200 ± 15 µm
    beads saturate at 0.620 in the stored calibration, below their 0.623), the nearest
    calibrated φ is the target instead and ``Scan.target_phi`` says so; the φ reached is
    measured, never assumed.
    """
    if isinstance(beads, Pour) or beads in POURS:
        if independent:
            raise ValueError("a DEM pour has no independent scan: its contact tolerance is "
                             "that of the beads it stands in for")
        return _pour_scans(POURS.get(beads, beads), scale(scale_), cache)
    beads = _beads(beads)
    s = scale(scale_)
    runs, directory, target = scanned_packings(beads, s, independent=independent,
                                               executor=executor, cache=cache,
                                               progress=progress)
    scene = _scene(beads, s)
    found = []
    for configuration in runs:
        truth = configuration.packing()
        key = _scan_key(configuration.key, scene)
        name = f"found{configuration.run:03d}" if s.archived else key
        path = directory / f"{name}.npz" if directory is not None else None
        packing, cut, shape = _segmented(truth, scene, key, path)
        found.append(Scan(beads, truth, packing, cut, scene.voxel_size, shape, key, target,
                          truth.box[0]))
    return found


def pour_windows(pour: Pour, scale_) -> list[tuple[Packing, float]]:
    """The scanned samples of a DEM pour at a scale, each a packing and its lateral side.

    At a scale whose scans hold the paper's bead count (the pour's), the whole periodic pour.
    At a scale of fewer beads per scan, ``Scale.scans`` disjoint square windows of the pour's
    full height holding about that many grains each, their lower corners spaced along the
    box's diagonal: the grains whose centres lie in the window (the pour is periodic, so a
    window may wrap), shifted so that it spans [0, side) in x and y, with no box (a window
    is not periodic) and the pour's floor.

    Parameters
    ----------
    pour : Pour
    scale_ : str or Scale

    Returns
    -------
    list of (Packing, float)

    Raises
    ------
    ValueError
        If the windows would overlap (more scans than fit side by side along the diagonal).
    """
    s = scale(scale_)
    whole = pour.packing()
    box = float(whole.box[0])
    count = s.bead_count(pour.beads)
    if count >= len(whole):
        return [(whole, box)]
    side = box * math.sqrt(count / len(whole))  # grains per floor area are uniform
    if s.scans * side > box:
        raise ValueError(f"{s.scans} windows of side {side:.3g} do not fit apart along the "
                         f"diagonal of the {box:.3g} box of {pour.system}")
    windows = []
    for k in range(s.scans):
        shifted = whole.centres.copy()
        shifted[:, :2] = np.mod(shifted[:, :2] - k * box / s.scans, box)
        inside = np.all(shifted[:, :2] < side, axis=1)
        windows.append((Packing(shifted[inside], whole.radii[inside], box=None,
                                floor=whole.floor), side))
    return windows


def _pour_scans(pour: Pour, s: Scale, cache) -> list[Scan]:
    scene = _scene(pour.beads, s)
    store = ensemble._cache_dir(cache)
    dump = hashlib.sha256(pour.path.read_bytes()).hexdigest()
    found = []
    for k, (truth, side) in enumerate(pour_windows(pour, s)):
        key = _scan_key(digest({"what": "pour window", "dump": dump, "window": k,
                                "side": side, "grains": len(truth)}), scene)
        path = store / "scans" / f"{key}.npz" if store is not None else None
        packing, cut, shape = _segmented(truth, scene, key, path)
        found.append(Scan(pour.beads, truth, packing, cut, scene.voxel_size, shape, key,
                          pour.beads.phi, side))
    return found


# ------------------------------------------------------------------------------ analysis
@dataclass(frozen=True, eq=False)
class ExperimentTables:
    """The bridges of a bead system's scans, as blocks for the bootstrap
    (:func:`experiment_tables`).

    Attributes
    ----------
    beads : Beads
        The bead system scanned, or the one a DEM pour stands in for.
    tol : float
    rule : str
    found, truth : list of bridges.BridgeTable
        One table per lateral block of each scan: the segmented grains, and the true packing
        analysed the same way (as a measured packing: no box, the floor at 0).
    scans : list of Scan
    """

    beads: Beads
    tol: float
    rule: str
    found: list
    truth: list
    scans: list

    def tables(self, which: str) -> list:
        """``found`` or ``truth``."""
        if which not in ("found", "truth"):
            raise ValueError(f"which must be 'found' or 'truth', got {which!r}")
        return self.found if which == "found" else self.truth


def _interior_blocks(packing: Packing, table: BridgeTable, box: float, margin: float,
                     blocks: int) -> list[BridgeTable]:
    """The bridges whose members all lie at least ``margin`` inside the side faces, split
    into ``blocks`` x ``blocks`` lateral blocks by the centroid of their members."""
    centres = packing.centres
    inside = np.array([np.all((centres[list(m), :2] >= margin)
                              & (centres[list(m), :2] <= box - margin)) for m in table["members"]],
                      dtype=bool)
    kept = table.select(inside) if len(table) else table
    if not len(kept):
        return [kept] * blocks**2
    centroid = np.array([centres[list(m), :2].mean(axis=0) for m in kept["members"]])
    cell = np.clip(((centroid - margin) / (box - 2 * margin) * blocks).astype(int),
                   0, blocks - 1)
    index = cell[:, 0] * blocks + cell[:, 1]
    return [kept.select(index == k) for k in range(blocks**2)]


def experiment_tables(beads, scale_, *, tol: float, rule: str = "lowest-centroid",
                      executor=None, cache=True, progress: bool = False) -> ExperimentTables:
    """The bridges of a bead system's scans and of their true packings, in blocks.

    Both are analysed as measured packings: no periodicity, a floor at the container's
    bottom (z = 0), and only bridges whose members lie ``Scale.margin`` inside the scan's
    side faces.

    Parameters
    ----------
    beads : str, Beads or Pour
        A bead system or a DEM stand-in (:func:`scans`).
    scale_ : str or Scale
    tol : float
        Relative contact gap tolerance (the paper gives none for its scans).
    rule : str
        Stabilising-triplet rule.
    executor, cache, progress
        As in :func:`scans`.

    Returns
    -------
    ExperimentTables
    """
    s = scale(scale_)
    taken = scans(beads, s, executor=executor, cache=cache, progress=progress)
    found, truth = [], []
    for scan in taken:
        box = scan.width
        for packing, into in ((scan.found, found), (scan.truth, truth)):
            # as a scan is measured: no periodic box, floor at 0; a segmentation may overlap
            # deeply where it split a grain, which is its result, not corrupt input
            measured = Packing(packing.centres, packing.radii, box=None, floor=0.0,
                               max_overlap=None)
            table = find_bridges(measured, tol=tol, rule=rule).table()
            into.extend(_interior_blocks(measured, table, box, s.margin, s.blocks))
    return ExperimentTables(taken[0].beads, float(tol), rule, found, truth, taken)


# ----------------------------------------------------------------------- contact tolerance
TOLERANCES = tuple(float(t) for t in np.round(np.geomspace(1e-3, 0.1, 17), 6))
"""Candidate contact tolerances of the scans: 1e-3 to 0.1 in steps of a factor 10^(1/8)."""


@dataclass(frozen=True)
class ToleranceRule:
    """The contact tolerance of a bead system's scans, measured (:func:`contact_tolerance`).

    Attributes
    ----------
    beads : str
    tol_truth : float
        Tolerance of the true network the scan's is scored against (the simulations').
    tols, precision, recall, f1 : tuple of float
        Candidate tolerances of the segmented spheres and the scores of their contacts.
    true_contacts : int
        True contacts among the scored grains.
    voxels_per_diameter : float
    """

    beads: str
    tol_truth: float
    tols: tuple[float, ...]
    precision: tuple[float, ...]
    recall: tuple[float, ...]
    f1: tuple[float, ...]
    true_contacts: int
    voxels_per_diameter: float

    @property
    def best(self) -> float:
        """The candidate of highest F1 (the smallest of equals)."""
        return self.tols[int(np.argmax(self.f1))]

    @property
    def bracket(self) -> tuple[float, float, float]:
        """The best tolerance with a factor of two below and above it, where the notebooks
        show how much the scans' numbers depend on it."""
        return (self.best / 2, self.best, self.best * 2)

    def describe(self) -> str:
        """One line: the rule and its outcome."""
        i = int(np.argmax(self.f1))
        return (f"{self.beads} scans: tol {self.best:.3g}, where the contacts of the segmented "
                f"spheres best match the true ones at tol {self.tol_truth:g} (F1 "
                f"{self.f1[i]:.3f}, precision {self.precision[i]:.3f}, recall "
                f"{self.recall[i]:.3f}, {self.true_contacts} true contacts; independent scan "
                f"at {self.voxels_per_diameter:.3g} voxels per diameter)")


def tolerance_scores(truth: Packing, found: Packing, cut, *, tol_truth: float,
                     tols=TOLERANCES) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Precision, recall and F1 of the found spheres' contacts at each of ``tols`` against
    the true contacts at ``tol_truth``.

    Both sides are taken as measured (no periodic box: the scan does not wrap) and scored on
    the pairs of true grains matched one-to-one by a found grain that no face of the scan
    cuts.

    Parameters
    ----------
    truth, found : Packing
    cut : array of bool
        Found grains cut by a face of the scan.
    tol_truth : float
    tols : sequence of float

    Returns
    -------
    precision, recall, f1 : ndarray
        One value per tolerance.
    true_contacts : int
    """
    measured = Packing(truth.centres, truth.radii, box=None, floor=None, max_overlap=None)
    segmented = Packing(found.centres, found.radii, box=None, floor=None, max_overlap=None)
    to_truth = match_grains(measured, segmented, 0.5 * float(np.mean(truth.radii)))
    to_truth[np.asarray(cut, dtype=bool)] = -1
    scored = np.zeros(len(truth), dtype=bool)
    scored[to_truth[to_truth >= 0]] = True

    def kept(pairs):
        return pairs[scored[pairs[:, 0]] & scored[pairs[:, 1]]]

    true_pairs = kept(_contacts(measured, tol=tol_truth))
    scores = []
    for tol in tols:
        pairs = to_truth[_contacts(segmented, tol=float(tol))]
        scores.append(pair_scores(true_pairs, kept(pairs[np.all(pairs >= 0, axis=1)])))
    precision, recall, f1 = np.array(scores).T
    return precision, recall, f1, len(true_pairs)


def contact_tolerance(beads, scale_, *, tol: float, executor=None, cache=True,
                      progress: bool = False) -> ToleranceRule:
    """The scans' contact tolerance by a measured rule: the tolerance at which the segmented
    contact network best matches the true one at the simulations' ``tol``.

    The paper gives no tolerance for its scans. A segmented sphere's centre and radius carry
    an error of a fraction of a voxel, so at the simulations' tolerance most true contacts
    would be lost, and at a wide one many gaps would count as contacts. The rule scores the
    contacts of the segmented spheres at each of :data:`TOLERANCES` against the true contacts
    at ``tol`` (F1, :func:`tolerance_scores`) on an independent scan — a packing of
    ``Scale.tolerance_beads`` beads of the same system, rendered with the same scene — and
    takes the tolerance of highest F1, so the analysed scans never choose their own.

    Parameters
    ----------
    beads : str or Beads
    scale_ : str or Scale
    tol : float
        The simulations' contact tolerance.
    executor, cache, progress
        As in :func:`scans`.

    Returns
    -------
    ToleranceRule
    """
    (scan,) = scans(beads, scale_, independent=True, executor=executor, cache=cache,
                    progress=progress)
    precision, recall, f1, true_contacts = tolerance_scores(scan.truth, scan.found, scan.cut,
                                                            tol_truth=tol)
    return ToleranceRule(scan.beads.name, float(tol), TOLERANCES, tuple(precision.tolist()),
                         tuple(recall.tolist()), tuple(f1.tolist()), true_contacts,
                         float(1.0 / scan.voxel_size))


# ------------------------------------------------------------------------------- systems
@dataclass(frozen=True, eq=False)
class System:
    """One system of the figures: its bridge tables, one per configuration (or block).

    Attributes
    ----------
    key : str
        Its name in :mod:`bridges.paper.results` (``"simulation.0.58"``, ``"experiment.mono"``,
        ``"experiment.mono:truth"``, ``"experiment.mono:dem"``...).
    label : str
        Legend text.
    configurations : list
        Bridge tables (or analysed configurations), the input of :mod:`bridges.stats` and
        :func:`bridges.fits.bootstrap`.
    tol : float
    rule : str
    colour : str
        Its colour in :mod:`bridges.plot` (a scan and its truth share one).
    marker : str
        Filled ``"o"`` for simulations and scans, open-looking ``"s"`` for the truth.
    phi, phi_err : float
        Measured bulk packing fraction and its standard error (NaN for one value).
    target : float
        The φ aimed at (a scan's ``target_phi``).
    """

    key: str
    label: str
    configurations: list
    tol: float
    rule: str
    colour: str
    marker: str
    phi: float
    phi_err: float
    target: float

    @property
    def experiment(self) -> bool:
        """Whether it is an "experiment" system (a scan or its truth)."""
        return self.key.startswith("experiment.")


def _mean_err(values) -> tuple[float, float]:
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float(values.mean()), math.nan
    return float(values.mean()), float(values.std(ddof=1) / math.sqrt(len(values)))


def _scan_phi(scan: Scan, packing: Packing, margin: float) -> float:
    """Bulk packing fraction of the scan's analysed region (3 d above the floor and below
    the surface, ``margin`` inside the side faces), the same region for scan and truth."""
    box = scan.width
    # only the slab's heights come from the truth: viewed across its side faces as if
    # periodic, which a window of a pour is not, its analysis region is the slab alone
    slab = Packing(scan.truth.centres, scan.truth.radii, box=(box, box),
                   floor=scan.truth.floor, max_overlap=None)
    lo, hi = slab.analysis_region(3.0)
    region = (np.array([margin, margin, lo[2]]), np.array([box - margin, box - margin, hi[2]]))
    return Packing(packing.centres, packing.radii,
                   max_overlap=None).packing_fraction(region=region)


def systems(scale_, *, tol: float, tol_scan: float | None = None, rule: str = "lowest-centroid",
            which=("simulation", "experiment"), executor=None, cache=True,
            progress: bool = False) -> list[System]:
    """Every system of a scale: the simulations at each φ, then each bead system's scan and
    its true packing, then each DEM stand-in's (:data:`POURS`) scan and its true packing,
    at the contact tolerance of the beads it stands in for.

    Parameters
    ----------
    scale_ : str or Scale
    tol : float
        Contact tolerance of the simulations.
    tol_scan : float, optional
        Contact tolerance of the scans and of their truth (the paper gives none); by default
        each bead system's measured by the rule of :func:`contact_tolerance`.
    rule : str
        Stabilising-triplet rule.
    which : sequence of {"simulation", "experiment"}
        Which kinds of system.
    executor, cache, progress
        As in :func:`bridges.ensemble.run`.

    Returns
    -------
    list of System
        Without the bead systems of :func:`skipped_beads`, nor their stand-ins.
    """
    from bridges.plot import colour  # plot imports matplotlib: only when systems are drawn

    s = scale(scale_)
    unknown = set(which) - {"simulation", "experiment"}
    if unknown:
        raise ValueError(f"which must name 'simulation' and/or 'experiment', got {unknown}")
    skipped = skipped_beads(s, tolerance=tol_scan is None)
    found = []
    if "simulation" in which:
        tables = simulations(s, tol=tol, rule=rule, executor=executor, cache=cache,
                             progress=progress)
        for phi in s.phis:
            chosen = tables[phi]
            mean, err = _mean_err([c.packing_fraction for c in chosen])
            found.append(System(f"simulation.{phi:.2f}", f"simulation φ = {phi:.2f}",
                                chosen, tol, rule, colour(phi=phi), "o", mean, err, phi))
    if "experiment" in which:
        tols = {}
        for name, scanned in [*BEADS.items(), *POURS.items()]:
            beads = scanned.beads if isinstance(scanned, Pour) else scanned
            if beads.name in skipped:
                continue
            if beads.name not in tols:
                tols[beads.name] = (tol_scan if tol_scan is not None else
                                    contact_tolerance(beads, s, tol=tol, executor=executor,
                                                      cache=cache, progress=progress).best)
            chosen_tol = tols[beads.name]
            analysed = experiment_tables(scanned, s, tol=chosen_tol, rule=rule,
                                         executor=executor, cache=cache, progress=progress)
            for part, suffix, marker, words in (("found", "", "o", "scan"),
                                                ("truth", ":truth", "s", "true packing")):
                mean, err = _mean_err([_scan_phi(scan, getattr(scan, part), s.margin)
                                       for scan in analysed.scans])
                found.append(System(f"{scanned.system}{suffix}", f"{name} {words}",
                                    analysed.tables(part), chosen_tol, rule,
                                    colour(system=name), marker, mean, err,
                                    analysed.scans[0].target_phi))
    return found


def order(system: System) -> dict[str, tuple[float, float]]:
    """Bond order of a simulated system (:func:`bridges.shaking.bond_order` of each
    configuration's bulk): the mean local q6 and the fraction of solid-like grains, each as
    (mean, standard error over configurations).

    Raises
    ------
    ValueError
        For an experiment system, whose blocks hold bridge tables, not packings.
    """
    if system.experiment:
        raise ValueError(f"{system.key}: the order is measured on simulated configurations")
    orders = [bond_order(c.configuration.packing()) for c in system.configurations]
    return {name: _mean_err([getattr(o, name) for o in orders])
            for name in ("q_local", "solid_fraction")}


def _configurations_of(system) -> tuple[list, str]:
    if isinstance(system, System):
        return system.configurations, "blocks" if system.experiment else "configurations"
    return system, "configurations"


def estimate(quantity: str, system, n_boot: int, seed: int = 0) -> recipe.Estimate:
    """α, τ or ν of a system by the recipe (:func:`bridges.recipe.estimate`), its error
    bar the bootstrap over the system's configurations (lateral blocks of a scan).

    Parameters
    ----------
    quantity : {"alpha", "tau", "nu"}
    system : System or list
        A system, or its list of configurations.
    n_boot, seed
        As in :func:`bridges.fits.bootstrap`.

    Returns
    -------
    bridges.recipe.Estimate
    """
    configurations, unit = _configurations_of(system)
    return recipe.estimate(quantity, configurations, n_boot=n_boot, seed=seed, unit=unit)


def estimate_fit(fit, system, n_boot: int, *, quantity: str, method: str, seed: int = 0,
                 **kwargs) -> recipe.Estimate:
    """Any other fit of a system with the recipe's error bar
    (:func:`bridges.recipe.estimate_fit`); ``kwargs`` go to ``fit``."""
    configurations, unit = _configurations_of(system)
    chosen = functools.partial(fit, **kwargs) if kwargs else fit
    return recipe.estimate_fit(chosen, configurations, quantity=quantity, method=method,
                               n_boot=n_boot, seed=seed, unit=unit)


def headline(system, result: recipe.Estimate, source: str, scale_name: str, *,
             tol: float | None = None) -> list:
    """The :class:`bridges.paper.results.Headline` of an estimate (none for a failed fit), its
    method completed with the contact tolerance, rule and error bar.

    Parameters
    ----------
    system : System or str
        The system, or the key of a variant of one (``"experiment.mono:tol=0.005"``), which
        then needs ``tol``; its rule is the recipe's name of the estimate's.
    result : bridges.recipe.Estimate
    source, scale_name : str
        The report and the scale it comes from.
    tol : float, optional
        The contact tolerance, by default the system's.
    """
    if not math.isfinite(result.value):
        return []
    key, rule = (system.key, system.rule) if isinstance(system, System) else (system, None)
    tol = system.tol if tol is None else tol
    full = ", ".join(part for part in (result.method, f"tol {tol:g}", rule, result.error)
                     if part)
    if result.note:
        full += f"; {result.note}"
    return [Headline(key, result.quantity, result.value, result.stderr, full, source,
                     scale_name)]


def size_fits(system: System, n_boot: int) -> dict:
    """The numbers Fig. 3 reports of one system: α and τ (:func:`estimate`), the share of
    linear bridges at n = 10 and, for a simulation, its bond order (:func:`order`).

    Parameters
    ----------
    system : System
    n_boot : int
        Bootstrap replicates.

    Returns
    -------
    dict
        ``"alpha"``, ``"tau"``: :class:`bridges.recipe.Estimate`; ``"share10"``: (share,
        binomial error), both NaN without a bridge of n = 10; ``"order"``, for a simulation
        only: as :func:`order` returns it.
    """
    found = {"alpha": estimate("alpha", system, n_boot), "tau": estimate("tau", system, n_boot)}
    shares = stats.linear_share(system.configurations)
    at10 = shares.n == 10
    found["share10"] = ((float(shares.share[at10][0]), float(shares.share_err[at10][0]))
                        if at10.any() else (math.nan, math.nan))
    if not system.experiment:
        found["order"] = order(system)
    return found


def size_fits_text(system: System, found: dict) -> str:
    """:func:`size_fits` of a system as lines under its label."""
    indent = f"{'':<24} "
    lines = [f"{system.label:<24} {found['alpha']}", f"{indent}{found['tau']}",
             f"{indent}linear share at n = 10: {found['share10'][0]:.2f}"]
    if "order" in found:
        lines.append(indent + ", ".join(f"{name} {recipe.format_value(*value)}"
                                        for name, value in found["order"].items()))
    return "\n".join(lines)


def alpha_variants(system: System, other_rule: System, n_boot: int) -> list[recipe.Estimate]:
    """α of a system read three other ways, one reading changed each: every bridge in P_lin
    instead of the linear ones, least squares on ln P instead of the MLE, and the other
    triplet rule.

    Parameters
    ----------
    system : System
    other_rule : System
        The same system analysed with the other triplet rule.
    n_boot : int
        Bootstrap replicates.

    Returns
    -------
    list of bridges.recipe.Estimate
        In that order.
    """
    return [estimate_fit(fits.alpha, system, n_boot, quantity="alpha",
                         method="MLE n = 2..10 (all)", kind="all"),
            estimate_fit(functools.partial(fits.alpha, method="lsq"), system, n_boot,
                         quantity="alpha", method="LSQ n = 2..10 (linear)"),
            estimate("alpha", other_rule, n_boot)]


def size_headlines(systems: list[System], found: dict, source: str,
                   scale_name: str) -> list[Headline]:
    """The headline numbers of Fig. 3: each system's α and τ (:func:`headline`), its bulk φ,
    a simulation's bond order and the share of linear bridges at n = 10 where it has any.

    Parameters
    ----------
    systems : list of System
    found : dict
        :func:`size_fits` of each system, by its key.
    source, scale_name : str
        As in :func:`headline`.

    Returns
    -------
    list of bridges.paper.results.Headline
    """
    rows = []
    for s in systems:
        fitted = found[s.key]
        for quantity in ("alpha", "tau"):
            rows += headline(s, fitted[quantity], source, scale_name)
        rows.append(Headline(s.key, "phi", s.phi, s.phi_err, "bulk slab, margin 3 d", source,
                             scale_name))
        for name, value in fitted.get("order", {}).items():
            rows.append(Headline(s.key, name, *value, "bond_order of the bulk, cutoff 1.4 "
                                 "(r_i + r_j), mean over configurations", source, scale_name))
        if not math.isnan(fitted["share10"][0]):  # NaN: no bridge of n = 10
            rows.append(Headline(s.key, "linear_share_n10", *fitted["share10"],
                                 f"binomial error, tol {s.tol:g}, {s.rule}", source,
                                 scale_name))
    return rows


def tolerance_bracket(beads, scale_, *, tol: float, rule: str = "lowest-centroid",
                      n_boot: int, quantities=("alpha", "tau"), executor=None, cache=True,
                      progress: bool = False) -> list[tuple[str, float, recipe.Estimate]]:
    """How a scan's numbers hang on its contact tolerance: ``quantities`` of the scans and
    their true packings at the measured tolerance (:func:`contact_tolerance`), a factor of
    two below and above it, and at the simulations' ``tol``.

    Parameters
    ----------
    beads, scale_, tol
        As in :func:`contact_tolerance`.
    rule : str
    n_boot : int
        Bootstrap replicates (over lateral blocks).
    quantities : sequence of {"alpha", "tau", "nu"}
    executor, cache, progress
        As in :func:`scans`.

    Returns
    -------
    list of (key, tol, Estimate)
        ``key`` names the system and its tolerance (``"experiment.mono:truth:tol=0.005"``).
    """
    beads = _beads(beads)
    measured = contact_tolerance(beads, scale_, tol=tol, executor=executor, cache=cache,
                                 progress=progress)
    rows = []
    for chosen in sorted({tol, *measured.bracket}):
        analysed = experiment_tables(beads, scale_, tol=chosen, rule=rule, executor=executor,
                                     cache=cache, progress=progress)
        for part, suffix in (("found", ""), ("truth", ":truth")):
            key = f"{beads.system}{suffix}:tol={chosen:.3g}"
            rows.extend((key, chosen, estimate(quantity, analysed.tables(part), n_boot))
                        for quantity in quantities)
    return rows
