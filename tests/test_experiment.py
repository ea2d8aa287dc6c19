"""bridges.paper.experiment: the shared systems of the figure notebooks, their scans and blocks."""

import dataclasses
import math

import numpy as np
import pytest

import bridges as br
from bridges.paper import experiment
from bridges.paper.experiment import BEADS, SCALES, Beads

# A monodisperse stand-in for the beads (the stored table's monodisperse rows reach 0.59)
# and a scale small enough for seconds: one scan of 120 grains at 9 voxels per diameter.
TINY_BEADS = Beads("mono", 200.0, 0.0, 120, 0.59)
TINY = dataclasses.replace(SCALES["quick"], name="tiny", phis=(0.58,), n=120, box=4.0,
                           runs=2, configs=1, every=2, equilibrate=2, beads=120, scans=1,
                           scan_equilibrate=2, voxels_per_diameter=9.0, blocks=2,
                           margin=0.5, tolerance_beads=100)


def test_beads_and_scales():
    assert BEADS["mono"].diameter_sd == pytest.approx(0.075)
    assert BEADS["poly"].diameter_sd == pytest.approx(1 / 6)
    assert BEADS["poly"].system == "experiment.poly"
    assert BEADS["mono"].scene_file.is_file() and BEADS["poly"].scene_file.is_file()
    assert experiment.scale("quick") is SCALES["quick"]
    assert experiment.scale(TINY) is TINY
    with pytest.raises(ValueError, match="scale must be one of"):
        experiment.scale("huge")
    with pytest.raises(TypeError):
        experiment.scale(3)
    paper = SCALES["paper"]
    assert paper.n == 1630 and paper.runs * paper.configs == 200
    assert paper.bead_count(BEADS["mono"]) == 18000
    # a cubic sample: box^3 * phi = the beads' volume
    box = paper.scan_box(BEADS["mono"])
    assert box**3 * 0.623 == pytest.approx(18000 * np.pi / 6 * (1 + 3 * 0.075**2))
    assert paper.expected_minutes() > 10 * SCALES["quick"].expected_minutes()


def test_interior_blocks_keep_bridges_inside_the_margin_and_split_them():
    centres = np.array([[0.2, 2, 1], [1, 1, 1], [1.5, 1, 1], [3, 3, 1], [3.5, 3, 1],
                        [3.9, 2, 1]], dtype=float)
    packing = br.Packing(centres, 0.5)
    table = br.BridgeTable({"size": [2, 2, 2], "kind": ["linear"] * 3,
                            "base_extension": [1.0] * 3, "theta": [0.1] * 3,
                            "end_to_end": [1.0] * 3, "n_base": [4] * 3,
                            "members": [(0, 1), (1, 2), (3, 4)], "base": [(5, 6, 7, 8)] * 3})
    blocks = experiment._interior_blocks(packing, table, box=4.0, margin=0.5, blocks=2)
    assert len(blocks) == 4
    assert [len(b) for b in blocks] == [1, 0, 0, 1]  # (0, 1) leaves: grain 0 is in the margin
    assert blocks[0]["members"][0] == (1, 2)


@pytest.fixture(scope="module")
def tiny_tables(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    serial = br.ensemble.SerialExecutor()
    first = experiment.experiment_tables(TINY_BEADS, TINY, tol=0.02, executor=serial,
                                         cache=cache)
    return first, cache


@pytest.mark.slow  # shakes, renders and segments the tiny experiment
def test_scans_are_segmented_cached_and_analysed_beside_the_truth(tiny_tables):
    tables, cache = tiny_tables
    assert len(tables.scans) == 1 and len(tables.found) == len(tables.truth) == 4
    scan = tables.scans[0]
    assert scan.voxel_size == pytest.approx(1 / 9)
    # most grains are recovered (the faces cut some)
    assert 0.8 * len(scan.truth) < len(scan.found) < 1.2 * len(scan.truth)
    assert scan.found.box is None
    assert len(list((cache / "scans").glob("*.npz"))) == 1
    assert sum(len(t) for t in tables.truth) > 0
    # a second call reads every scan from the cache: nothing is rendered or shaken again
    refuse = Refuse()
    again = experiment.scans(TINY_BEADS, TINY, executor=refuse, cache=cache)
    assert [s.key for s in again] == [s.key for s in tables.scans]
    np.testing.assert_array_equal(again[0].found.centres, scan.found.centres)
    assert tables.tables("found") is tables.found
    with pytest.raises(ValueError):
        tables.tables("both")


class Refuse(br.ensemble.SerialExecutor):
    def submit(self, fn, /, *args, **kwargs):
        raise AssertionError("computed although everything is cached")


@pytest.mark.slow  # renders and segments the tiny scan again, into the archive
def test_archived_scans_keep_the_packing_and_its_segmentation_as_data(
        tiny_tables, tmp_path, monkeypatch):
    tables, _ = tiny_tables
    monkeypatch.setattr(experiment, "scan_archive", lambda: tmp_path / "scans")
    archived = dataclasses.replace(TINY, archived=True)
    (scan,) = experiment.scans(TINY_BEADS, archived, executor=br.ensemble.SerialExecutor(),
                               cache=None)
    folder = next((tmp_path / "scans" / "mono").glob("phi_*"))
    assert (folder / "run000.npz").is_file() and (folder / "found000.npz").is_file()
    # the same packing and grains as the cached path gives
    np.testing.assert_array_equal(scan.truth.centres, tables.scans[0].truth.centres)
    np.testing.assert_array_equal(scan.found.centres, tables.scans[0].found.centres)

    def refuse(*args, **kwargs):
        raise AssertionError("rendered a scan the archive holds")

    monkeypatch.setattr(experiment, "render", refuse)
    (again,) = experiment.scans(TINY_BEADS, archived, executor=Refuse(), cache=None)
    np.testing.assert_array_equal(again.found.centres, scan.found.centres)
    np.testing.assert_array_equal(again.cut, scan.cut)


def _row_of_grains(gaps):
    """Grains of diameter 1 along x, the i-th gap after grain i (in diameters)."""
    x = np.concatenate([[0.0], np.cumsum(1.0 + np.asarray(gaps, dtype=float))])
    return br.Packing(np.column_stack([x, np.zeros_like(x), np.ones_like(x)]), 0.5)


def test_tolerance_scores_against_a_known_network():
    truth = _row_of_grains([0.0005, 0.004, 0.03, 0.5])  # true contacts at 1e-3: one pair
    nothing_cut = np.zeros(len(truth), dtype=bool)
    precision, recall, f1, true_contacts = experiment.tolerance_scores(
        truth, truth, nothing_cut, tol_truth=1e-3, tols=(1e-3, 5e-3, 0.05))
    assert true_contacts == 1
    np.testing.assert_allclose(recall, 1.0)
    # wider tolerances add the gaps of 0.004 and 0.03 as false contacts (gap < tol * (2r))
    np.testing.assert_allclose(precision, [1.0, 1 / 2, 1 / 3])
    np.testing.assert_allclose(f1, [1.0, 2 / 3, 1 / 2])
    # a found grain cut by a face leaves the score, with its true partner's pairs
    cut = nothing_cut.copy()
    cut[1] = True
    _, _, _, scored = experiment.tolerance_scores(truth, truth, cut, tol_truth=1e-3)
    assert scored == 0
    # found spheres shrunk by a segmentation bias need the wider tolerance
    shrunk = br.Packing(truth.centres, truth.radii - 0.002)
    _, _, f1, _ = experiment.tolerance_scores(truth, shrunk, nothing_cut, tol_truth=1e-3,
                                              tols=(1e-3, 5e-3))
    assert f1.tolist() == [0.0, 1.0]  # gaps 0.0045 and 0.008 of 0.996: one within 5e-3


@pytest.mark.slow  # shakes, renders and segments an independent scan
def test_the_contact_tolerance_is_measured_on_an_independent_scan(tiny_tables):
    tables, cache = tiny_tables
    found = experiment.contact_tolerance(TINY_BEADS, TINY, tol=1e-3, cache=cache,
                                         executor=br.ensemble.SerialExecutor())
    assert found.tols == experiment.TOLERANCES and len(found.f1) == len(found.tols)
    assert found.best == found.tols[int(np.argmax(found.f1))]
    assert found.bracket == (found.best / 2, found.best, found.best * 2)
    assert found.true_contacts > 0 and found.voxels_per_diameter == pytest.approx(9.0)
    assert "F1" in found.describe()
    (independent,) = experiment.scans(TINY_BEADS, TINY, independent=True, cache=cache)
    assert np.sum(~independent.truth.fixed) == TINY.tolerance_beads
    assert not np.array_equal(independent.truth.centres[:5], tables.scans[0].truth.centres[:5])
    rows = experiment.tolerance_bracket(TINY_BEADS, TINY, tol=1e-3, n_boot=20, cache=cache,
                                        quantities=("alpha",))
    tols = sorted({1e-3, *found.bracket})
    assert [(key, at) for key, at, _ in rows] == [
        (f"experiment.mono{part}:tol={at:.3g}", at) for at in tols for part in ("", ":truth")]
    assert all(result.quantity == "alpha" for _, _, result in rows)


def test_scans_refuse_unknown_beads():
    with pytest.raises(ValueError, match="beads must be one of"):
        experiment.scans("glass", TINY)
    with pytest.raises(TypeError):
        experiment.scans(3, TINY)


def test_simulations_are_the_scales_ensemble(tmp_path):
    tables = experiment.simulations(TINY, tol=1e-3, executor=br.ensemble.SerialExecutor(),
                                    cache=tmp_path)
    assert tables.conditions == (0.58,)
    assert len(tables[0.58]) == 2
    assert tables.ensemble.n == 120


def test_an_archived_scale_reads_its_committed_runs_and_shakes_only_the_missing(
        tmp_path, monkeypatch):
    monkeypatch.setattr(experiment, "simulation_archive", lambda: tmp_path / "archive")
    archived = dataclasses.replace(TINY, archived=True)
    first = experiment.simulations(archived, tol=1e-3, executor=br.ensemble.SerialExecutor(),
                                   cache=None)
    assert br.archive.missing_runs(tmp_path / "archive", TINY.runs, phi=0.58) == []
    plain = experiment.simulations(TINY, tol=1e-3, executor=br.ensemble.SerialExecutor(),
                                   cache=None)
    assert first.pooled(0.58)["size"].tolist() == plain.pooled(0.58)["size"].tolist()

    class Refuse(br.ensemble.SerialExecutor):
        def submit(self, fn, /, *args, **kwargs):
            if fn.__name__ == "_segment":
                raise AssertionError("shook a run the archive holds")
            return super().submit(fn, *args, **kwargs)

    again = experiment.simulations(archived, tol=1e-3, executor=Refuse(), cache=None)
    assert again.pooled(0.58)["size"].tolist() == first.pooled(0.58)["size"].tolist()


def _system(configurations, key="experiment.mono:truth"):
    return experiment.System(key, "test", configurations, 0.02, "lowest-centroid", "k", "s",
                             0.6, 0.001, 0.62)


def test_estimates_become_headlines_and_failures_become_words():
    rng = np.random.default_rng(4)
    configurations = [{"size": 1 + rng.geometric(0.45, 300), "kind": ["linear"] * 300}
                      for _ in range(6)]
    system = _system(configurations)
    assert system.experiment
    result = experiment.estimate("alpha", system, n_boot=30)
    # the recipe's α is fits.alpha of the pooled tables, its error the bootstrap of fits.alpha
    assert result.value == br.fits.alpha(configurations).value
    boot = br.fits.bootstrap(br.fits.alpha, configurations, n_boot=30, seed=0)
    assert result.stderr == pytest.approx(boot.stderr, rel=1e-12)
    (row,) = experiment.headline(system, result, "test", "quick")
    assert row.system == "experiment.mono:truth" and row.value == result.value
    assert row.quantity == "alpha" and "MLE n = 2..10 (linear)" in row.method
    assert "bootstrap over 6 blocks" in row.method and "tol 0.02" in row.method
    failed = experiment.estimate_fit(br.fits.tau, system, n_boot=30, quantity="tau",
                                     method="MLE", n_min=1000)
    assert math.isnan(failed.value) and failed.note
    assert experiment.headline(system, failed, "test", "quick") == []
    simulated = _system(configurations, key="simulation.0.58")
    assert not simulated.experiment
    simulated_result = experiment.estimate("alpha", simulated, n_boot=30)
    assert "configurations" in experiment.headline(simulated, simulated_result, "t",
                                                   "quick")[0].method


def test_the_order_of_a_simulated_system_is_its_configurations_bond_order(tmp_path):
    tables = experiment.simulations(dataclasses.replace(TINY, n=300), tol=1e-3, cache=tmp_path,
                                    executor=br.ensemble.SerialExecutor())
    chosen = tables[0.58]
    system = experiment.System("simulation.0.58", "φ 0.58", chosen, 1e-3, "lowest-centroid",
                               "k", "o", math.nan, math.nan, 0.58)
    found = experiment.order(system)
    q = [br.shaking.bond_order(c.configuration.packing()).q_local for c in chosen]
    assert found["q_local"] == pytest.approx((np.mean(q), np.std(q, ddof=1) / math.sqrt(2)))
    assert 0 <= found["solid_fraction"][0] <= 1
    scan = dataclasses.replace(system, key="experiment.mono")
    with pytest.raises(ValueError, match="simulated configurations"):
        experiment.order(scan)


def test_the_archive_mode_comes_from_one_environment_variable(monkeypatch):
    monkeypatch.delenv("BRIDGES_ARCHIVE", raising=False)
    assert experiment.archive_mode() == "grow"
    monkeypatch.setenv("BRIDGES_ARCHIVE", "")
    assert experiment.archive_mode() == "grow"
    monkeypatch.setenv("BRIDGES_ARCHIVE", "as-is")
    assert experiment.archive_mode() == "as-is"
    monkeypatch.setenv("BRIDGES_ARCHIVE", "asis")
    with pytest.raises(ValueError, match="BRIDGES_ARCHIVE must be one of"):
        experiment.archive_mode()


class RefuseShaking(br.ensemble.SerialExecutor):
    """Runs the analysis, refuses to shake."""

    def submit(self, fn, /, *args, **kwargs):
        if fn.__name__ == "_segment":
            raise AssertionError("shook a run")
        return super().submit(fn, *args, **kwargs)


@pytest.fixture
def partial_archive(tmp_path, monkeypatch):
    """An archived tiny scale whose archive holds one of its two runs and no scan."""
    monkeypatch.setattr(experiment, "simulation_archive", lambda: tmp_path / "archive")
    monkeypatch.setattr(experiment, "scan_archive", lambda: tmp_path / "scans")
    archived = dataclasses.replace(TINY, archived=True)
    monkeypatch.setitem(experiment.SCALES, "tiny", archived)
    experiment.simulations(dataclasses.replace(archived, runs=1), tol=1e-3,
                           executor=br.ensemble.SerialExecutor(), cache=None)
    monkeypatch.setenv("BRIDGES_ARCHIVE", "as-is")
    return archived


def test_as_is_reads_the_runs_held_and_shakes_nothing(partial_archive, tmp_path):
    tables = experiment.simulations(partial_archive, tol=1e-3, executor=RefuseShaking(),
                                    cache=None)
    assert len(tables[0.58]) == 1 and tables.ensemble.runs == 1
    assert br.archive.missing_runs(tmp_path / "archive", 2, phi=0.58) == [1]
    # the scans are not archived: their systems are left out, each said in one line
    skipped = experiment.skipped_beads(partial_archive)
    assert sorted(skipped) == ["mono", "poly"] and "as-is" in skipped["mono"]
    found = experiment.systems(partial_archive, tol=1e-3, executor=RefuseShaking(), cache=None)
    assert [s.key for s in found] == ["simulation.0.58"]
    assert experiment.skipped_beads(TINY) == {}  # a scale without archive leaves nothing out


def test_the_scans_held_decide_which_bead_systems_stay(partial_archive, monkeypatch):
    monkeypatch.setenv("BRIDGES_ARCHIVE", "grow")
    experiment.scanned_packings(TINY_BEADS, partial_archive,
                                executor=br.ensemble.SerialExecutor(), cache=None)
    monkeypatch.setenv("BRIDGES_ARCHIVE", "as-is")
    assert sorted(experiment.skipped_beads(partial_archive, tolerance=False)) == ["poly"]
    # the mono system still lacks the independent scan of its contact tolerance
    assert "mono-tolerance" in experiment.skipped_beads(partial_archive)["mono"]


def test_ensembles_and_packings_come_from_the_archive_where_it_holds_them(partial_archive):
    protocol = {"configs": TINY.configs, "every": TINY.every, "equilibrate": TINY.equilibrate,
                "n": TINY.n, "settings": br.ShakeSettings(box=(TINY.box, TINY.box))}
    runs = experiment.ensemble_at(0.58, runs=2, executor=Refuse(), cache=None, **protocol)
    assert len(runs) == 1  # as it stands: the one run held
    packing, source = experiment.shaken_packing(0.58, n=TINY.n, box=TINY.box,
                                                cycles=TINY.equilibrate, seed=0)
    np.testing.assert_array_equal(packing.centres, runs.configurations[0].packing().centres)
    assert "run 0 of the tiny-scale archive" in source
    with pytest.raises(ValueError, match="holds no run 1"):
        experiment.shaken_packing(0.58, n=TINY.n, box=TINY.box, cycles=TINY.equilibrate,
                                  seed=1)
    # another protocol is shaken here, as before
    other, source = experiment.shaken_packing(0.58, n=TINY.n, box=TINY.box, cycles=3, seed=0)
    assert source.startswith("shaken here") and np.sum(~other.fixed) == TINY.n
    sequential = experiment.ensemble_at(
        0.58, runs=1, cache=None, executor=br.ensemble.SerialExecutor(),
        **{**protocol, "settings": br.ShakeSettings(box=(TINY.box, TINY.box),
                                                    settling="sequential")})
    assert len(sequential) == 1 and sequential.configurations[0].condition.settings.settling \
        == "sequential"


def test_the_paper_parameters_read_the_committed_archive(monkeypatch):
    """The paper-scale parameter files of the notebooks that shake packings name the
    archive's protocol, so that a paper build reads them instead of shaking for hours (the
    archive's reading itself is tested on a small archive above; this holds while the
    committed one is still growing)."""
    import yaml  # a dependency of dask, of the test extra

    def refuse(*args, **kwargs):
        raise AssertionError("would shake instead of reading the archive")

    class Archived:
        def __init__(self, run, cycle):
            self.run, self.cycle = run, cycle

        def packing(self):
            return f"run {self.run} at cycle {self.cycle}"

    read = []

    def archived_runs(s, *, phis, runs, **kwargs):
        read.append((s.name, phis, runs))
        return [Archived(r, s.equilibrate + k * s.every) for r in range(runs)
                for k in range(s.configs)]

    monkeypatch.setattr(experiment, "simulate", refuse)
    monkeypatch.setattr(experiment.ensemble, "run", refuse)
    monkeypatch.setattr(experiment, "simulation_runs", archived_runs)
    params = br.paths.ROOT / "params" / "paper"
    for name in ("fig1_bridges", "fig2_segmentation", "fig4_base_extension_sketch"):
        p = yaml.safe_load((params / f"{name}.yaml").read_text())
        packing, source = experiment.shaken_packing(p["phi"], n=p["n_grains"], box=p["box"],
                                                    cycles=p["cycles"], seed=p["seed"])
        assert "paper-scale archive" in source, name
        assert packing == f"run {p['seed']} at cycle {p['cycles']}", name
    for name in ("accuracy_cost", "bridge_identification"):
        p = yaml.safe_load((params / f"{name}.yaml").read_text())
        runs = experiment.ensemble_at(p["phi"], runs=p["runs"], configs=p["configs"],
                                      every=p["every"], equilibrate=p["equilibrate"],
                                      n=p["n_grains"],
                                      settings=br.ShakeSettings(box=(p["box"], p["box"])))
        assert read[-1] == ("paper", [p["phi"]], p["runs"]), name
        assert len(runs) == p["runs"] * p["configs"], name


def _same_estimate(a, b):
    return (a.value, a.stderr, str(a)) == (b.value, b.stderr, str(b))


def _sized_configurations(top, seed=4):
    """Six tables of linear and complex bridges whose sizes reach ``top`` at most."""
    rng = np.random.default_rng(seed)
    return [{"size": np.minimum(1 + rng.geometric(0.4, 300), top),
             "kind": rng.choice(["linear", "complex"], 300, p=[0.7, 0.3])} for _ in range(6)]


def test_size_fits_are_figure_3s_numbers_of_a_system(monkeypatch):
    configurations = _sized_configurations(40)
    scan = _system(configurations)
    found = experiment.size_fits(scan, n_boot=20)
    assert _same_estimate(found["alpha"], experiment.estimate("alpha", scan, 20))
    assert _same_estimate(found["tau"], experiment.estimate("tau", scan, 20))
    shares = br.stats.linear_share(configurations)
    at10 = shares.n == 10
    assert found["share10"] == (shares.share[at10][0], shares.share_err[at10][0])
    assert "order" not in found  # a scan's blocks hold no packings
    monkeypatch.setattr(experiment, "order", lambda system: {"q_local": (0.36, 0.001)})
    simulated = _system(configurations, key="simulation.0.58")
    assert experiment.size_fits(simulated, n_boot=20)["order"] == {"q_local": (0.36, 0.001)}
    simulated_fits = experiment.size_fits(simulated, 20)
    lines = experiment.size_fits_text(simulated, simulated_fits)
    assert lines.splitlines()[0] == f"{'test':<24} {simulated_fits['alpha']}"
    assert lines.splitlines()[2].endswith(f"linear share at n = 10: {found['share10'][0]:.2f}")
    assert lines.splitlines()[3].split() == ["q_local", "0.3600", "±", "0.0010"]
    without = experiment.size_fits(_system(_sized_configurations(9)), n_boot=20)
    assert all(math.isnan(value) for value in without["share10"])


def test_size_headlines_hold_each_systems_numbers_and_skip_what_is_missing(monkeypatch):
    monkeypatch.setattr(experiment, "order", lambda system: {"q_local": (0.36, 0.001)})
    scan, simulated = (_system(_sized_configurations(9)),
                       _system(_sized_configurations(40), key="simulation.0.58"))
    found = {s.key: experiment.size_fits(s, n_boot=20) for s in (scan, simulated)}
    rows = experiment.size_headlines([scan, simulated], found, "fig3", "quick")
    assert {(row.system, row.quantity) for row in rows} == {
        (scan.key, "alpha"), (scan.key, "tau"), (scan.key, "phi"),
        (simulated.key, "alpha"), (simulated.key, "tau"), (simulated.key, "phi"),
        (simulated.key, "q_local"), (simulated.key, "linear_share_n10")}
    assert all(row.source == "fig3" and row.scale == "quick" for row in rows)
    (phi,) = [row for row in rows if row.system == scan.key and row.quantity == "phi"]
    assert (phi.value, phi.stderr) == (scan.phi, scan.phi_err)


def test_alpha_variants_change_one_reading_each():
    configurations = _sized_configurations(40)
    system, other = _system(configurations), _system(_sized_configurations(40, seed=5))
    every, lsq, other_rule = experiment.alpha_variants(system, other, n_boot=20)
    assert every.value == br.fits.alpha(configurations, kind="all").value
    assert lsq.value == br.fits.alpha(configurations, method="lsq").value
    assert _same_estimate(other_rule, experiment.estimate("alpha", other, 20))
    assert "(all)" in every.method and lsq.method.startswith("LSQ")
