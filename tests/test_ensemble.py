"""bridges.ensemble: the same tables from every executor, cache and resume, the command."""

import concurrent.futures as cf
import contextlib
import io
import math
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

import bridges as br
from bridges import ensemble
from bridges._cache import digest, versions
from bridges.cli import main

SETTINGS = br.ShakeSettings(box=(4.0, 4.0))
# 2 amplitudes x 2 runs, checkpoints at cycles 4, 8 (configuration 0) and 12 (configuration 1)
SMALL = {"amplitude": [0.05, 0.1], "runs": 2, "configs": 2, "every": 4, "equilibrate": 8,
         "n": 120, "settings": SETTINGS, "seed": 3}
SEGMENTS = 2 * 2 * 3
TOL = 1e-3
SERIAL = ensemble.SerialExecutor()


class Refuse(cf.Executor):
    """An executor that fails the test if anything is submitted to it."""

    def submit(self, fn, /, *args, **kwargs):
        raise AssertionError(f"computed {fn.__name__} although everything is cached")


def ensemble_and_tables(executor, cache, **changes):
    runs = ensemble.run(**{**SMALL, **changes}, executor=executor, cache=cache)
    return runs, ensemble.analyse(runs, tol=TOL, executor=executor, cache=cache)


def assert_identical(a, b):
    assert a.conditions == b.conditions
    for value in a.conditions:
        ta, tb = a.pooled(value), b.pooled(value)
        assert len(ta) == len(tb) > 0
        for name in ta.columns:
            if ta[name].dtype.kind == "f":
                assert np.array_equal(ta[name], tb[name], equal_nan=True), name
            else:
                assert list(ta[name]) == list(tb[name]), name
        for name, column in a.origin(value).items():
            assert np.array_equal(column, b.origin(value)[name]), name
        for ca, cb in zip(a[value], b[value], strict=True):
            assert (ca.coordination, ca.fraction_in_bridges) == \
                (cb.coordination, cb.fraction_in_bridges)
            assert np.array_equal(ca.packing_fraction, cb.packing_fraction, equal_nan=True)


@pytest.fixture(scope="module")
def reference():
    """The small ensemble computed serially, without a cache."""
    return ensemble_and_tables(SERIAL, None)


def test_serial_and_process_pool_give_bit_identical_tables(reference, tmp_path):
    _, expected = reference
    with cf.ProcessPoolExecutor(2) as pool:
        _, pooled = ensemble_and_tables(pool, tmp_path / "pool")
    assert_identical(expected, pooled)


@pytest.mark.slow  # a local dask cluster takes ~20 s to start and stop
def test_serial_and_dask_give_bit_identical_tables(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    _, expected = reference
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        _, on_dask = ensemble_and_tables(client.get_executor(), tmp_path / "dask")
    assert_identical(expected, on_dask)


def test_second_call_hits_the_cache_for_every_task(reference, tmp_path):
    runs, tables = ensemble_and_tables(SERIAL, tmp_path)
    assert (runs.computed, runs.cached) == (SEGMENTS, 0)
    assert (tables.computed, tables.cached) == (8, 0)
    again, tables_again = ensemble_and_tables(Refuse(), tmp_path)
    assert (again.computed, again.cached) == (0, SEGMENTS)
    assert (tables_again.computed, tables_again.cached) == (0, 8)
    assert_identical(reference[1], tables_again)
    assert_identical(reference[1], tables)


@pytest.mark.slow  # five ensembles shaken anew
def test_a_changed_parameter_never_serves_a_stale_state(tmp_path):
    ensemble_and_tables(SERIAL, tmp_path)
    for change in ({"seed": 4}, {"n": 121}, {"amplitude": [0.05, 0.11]},
                   {"settings": br.ShakeSettings(box=(4.0, 4.0), mc_step=0.09)}):
        runs = ensemble.run(**{**SMALL, **change}, executor=SERIAL, cache=tmp_path)
        fresh = 6 if "amplitude" in change else SEGMENTS  # the unchanged amplitude is reused
        assert (runs.computed, runs.cached) == (fresh, SEGMENTS - fresh), change
    runs = ensemble.run(**SMALL, executor=Refuse(), cache=tmp_path)
    other = ensemble.analyse(runs, tol=2e-3, executor=SERIAL, cache=tmp_path)
    assert (other.computed, other.cached) == (8, 0)
    other_rule = ensemble.analyse(runs, tol=TOL, rule="lowest-separation", executor=SERIAL,
                                  cache=tmp_path)
    assert other_rule.computed == 8


def test_more_configurations_extend_the_cached_runs(reference, tmp_path):
    ensemble.run(**{**SMALL, "configs": 1}, executor=SERIAL, cache=tmp_path)
    runs, tables = ensemble_and_tables(SERIAL, tmp_path)
    assert (runs.computed, runs.cached) == (4, SEGMENTS - 4)
    assert_identical(reference[1], tables)


def test_seeds_depend_on_the_condition_not_on_its_neighbours():
    alone = ensemble.validate(**{**SMALL, "amplitude": [0.1]})["conditions"][0]
    both = ensemble.validate(**SMALL)["conditions"][1]
    assert alone == both and alone.seed_key() == both.seed_key()
    keys = {c.seed_key() for c in ensemble.validate(**SMALL)["conditions"]}
    assert len(keys) == 2


class Flaky:
    """_segment that raises on its ``fail_at``-th call."""

    def __init__(self, fail_at):
        self.calls, self.fail_at = 0, fail_at
        self.segment = ensemble._segment

    def __call__(self, *args):
        self.calls += 1
        if self.calls == self.fail_at:
            raise RuntimeError("simulated failure")
        return self.segment(*args)


def test_a_task_that_raises_then_resume(reference, tmp_path, monkeypatch):
    flaky = Flaky(fail_at=6)
    monkeypatch.setattr(ensemble, "_segment", flaky)
    with pytest.raises(RuntimeError, match="simulated failure"):
        ensemble.run(**SMALL, executor=SERIAL, cache=tmp_path)
    monkeypatch.undo()
    runs, tables = ensemble_and_tables(SERIAL, tmp_path)
    assert (runs.computed, runs.cached) == (SEGMENTS - 5, 5)
    assert_identical(reference[1], tables)


def _die_after_cycle_4(n, amplitude, settings, seed, start, start_cycle, cycles):
    if start_cycle >= 8:
        os.kill(os.getpid(), signal.SIGKILL)
    return _REAL_SEGMENT(n, amplitude, settings, seed, start, start_cycle, cycles)


_REAL_SEGMENT = ensemble._segment


def test_a_killed_worker_then_resume(reference, tmp_path, monkeypatch):
    # fork: the workers inherit the patched task function
    monkeypatch.setattr(ensemble, "_segment", _die_after_cycle_4)
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool, \
            pytest.raises(RuntimeError, match="BrokenProcessPool"):
        ensemble.run(**SMALL, executor=pool, cache=tmp_path)
    monkeypatch.undo()
    runs, tables = ensemble_and_tables(SERIAL, tmp_path)
    assert 0 < runs.cached < SEGMENTS
    assert_identical(reference[1], tables)


CLI = ["ensemble", "--amplitude", "0.05", "0.1", "--runs", "2", "--configs", "3", "--every",
       "4", "--equilibrate", "16", "--n", "120", "--box", "4", "4", "--seed", "3",
       "--boot", "50", "--quiet", "--workers", "1"]


@pytest.mark.slow  # kills a real process mid-run and resumes it: two interpreters, ~5 s
def test_cli_killed_then_resumed_gives_the_same_tables(tmp_path):
    reference = tmp_path / "reference"
    assert main([*CLI, "--cache", str(tmp_path / "cache0"), "-o", str(reference)]) == 0
    cache, out = tmp_path / "cache", tmp_path / "out"
    command = [sys.executable, "-m", "bridges.cli", *CLI, "--cache", str(cache), "-o", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    states = cache / "states"
    deadline = time.monotonic() + 60
    while process.poll() is None and time.monotonic() < deadline:
        if states.is_dir() and len(list(states.glob("*.npz"))) >= 3:
            break
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert process.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    done = len(list(states.glob("*.npz")))
    assert 3 <= done < 4 * 6
    assert not list(out.glob("summary*"))
    assert main([*CLI, "--cache", str(cache), "-o", str(out)]) == 0
    for path in reference.glob("*.csv"):
        assert (out / path.name).read_bytes() == path.read_bytes(), path.name
    assert br.read_table(out / "amplitude0.05_tol0.001_lowest-centroid.csv")


@pytest.fixture(scope="module")
def cli_ensemble(tmp_path_factory):
    """`bridges ensemble` with ``CLI``, run once for the tests that read it: (exit status,
    its cache, its output directory, what it printed)."""
    directory = tmp_path_factory.mktemp("cli")
    cache, out = directory / "cache", directory / "o"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        status = main([*CLI, "--cache", str(cache), "-o", str(out)])
    return status, cache, out, printed.getvalue()


def test_cli_prints_the_summary(cli_ensemble):
    status, _, directory, out = cli_ensemble
    assert status == 0
    for word in ("alpha", "tau", "nu", "in bridges", "Z", "±"):
        assert word in out
    assert (directory / "summary_tol0.001_lowest-centroid.csv").is_file()


@pytest.mark.parametrize(("change", "message"), [
    (["--phi", "0.9"], "outside the calibrated range"),
    (["--runs", "0"], "runs must be"),
    (["--tol", "-1"], "--tol"),
    (["--workers", "0"], "workers must be"),
])
def test_cli_bad_parameters_give_one_line_and_status_2(tmp_path, capsys, change, message):
    args = list(CLI)
    if change[0] == "--phi":
        args[1:4] = change
    elif change[0] in args:
        args[args.index(change[0]) + 1] = change[1]
    else:
        args += change
    assert main([*args, "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "o").exists()


def test_cli_refuses_the_directory_of_another_ensemble(cli_ensemble, tmp_path, capsys):
    status, cache_directory, directory, _ = cli_ensemble
    assert status == 0
    cache = ["--cache", str(cache_directory)]
    other = [a if a != "0.1" else "0.2" for a in CLI]
    assert main([*other, *cache, "-o", str(directory)]) == 2
    assert "holds another ensemble (different amplitude)" in capsys.readouterr().err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    assert main([*CLI, *cache, "-o", str(tmp_path / "full")]) == 2


@pytest.mark.slow  # importing dask.distributed alone takes ~1 s; every dask test is slow
def test_an_unreachable_scheduler_is_a_clear_error():
    pytest.importorskip("distributed")
    with pytest.raises(ValueError, match="cannot reach the dask scheduler"), \
            ensemble.executor(scheduler="tcp://127.0.0.1:9", timeout=0.5):
        pass


@pytest.mark.parametrize(("kwargs", "error", "message"), [
    ({"runs": 0}, ValueError, "runs must be"),
    ({"every": 1.5}, ValueError, "every must be"),
    ({"phi": 0.6}, ValueError, "exactly one of phi and amplitude"),
    ({"amplitude": []}, ValueError, "non-empty"),
    ({"amplitude": [0.1, 0.1]}, ValueError, "repeat"),
    ({"amplitude": -0.1}, ValueError, "amplitude must be"),
    ({"settings": {"box": (4, 4)}}, TypeError, "ShakeSettings"),
    ({"cache": 3}, TypeError, "cache must be"),
    ({"executor": "serial"}, TypeError, "executor must be"),
    ({"record_supports": 1}, TypeError, "record_supports must be a bool"),
])
def test_bad_input_is_refused(kwargs, error, message):
    with pytest.raises(error, match=message):
        ensemble.run(**{**SMALL, "executor": Refuse(), "cache": None, **kwargs})


def test_bad_analysis_parameters_fail_before_any_task(reference):
    runs, _ = reference
    with pytest.raises(ValueError, match="rule"):
        ensemble.analyse(runs, tol=TOL, rule="highest", executor=Refuse(), cache=None)
    with pytest.raises(ValueError, match="axis"):
        ensemble.analyse(runs, tol=TOL, axis="diagonal", executor=Refuse(), cache=None)
    with pytest.raises(ValueError, match="tol"):
        ensemble.analyse(runs, tol=float("nan"), executor=Refuse(), cache=None)
    with pytest.raises(TypeError, match="Ensemble"):
        ensemble.analyse([], tol=TOL)


def test_tables_feed_stats_and_fits(reference):
    _, tables = reference
    configurations = tables[0.05]
    assert [c.configuration.run for c in configurations] == [0, 0, 1, 1]
    assert br.stats.column(configurations, "size", kind="all").tolist() == \
        tables.pooled(0.05)["size"].tolist()
    boot = br.fits.bootstrap(br.fits.exponential,
                             br.stats.by_configuration(configurations, "size", "linear"),
                             n_boot=20, seed=1)
    assert boot.n_configurations == 4
    with pytest.raises(KeyError, match="no condition"):
        tables[0.07]


@pytest.mark.slow
def test_a_real_dask_scheduler_and_workers_on_loopback(tmp_path):
    pytest.importorskip("distributed")
    scheduler_file = tmp_path / "scheduler.json"
    dask = [str(Path(sys.executable).parent / "dask")]
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    scheduler = subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                  "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        import json
        address = json.loads(scheduler_file.read_text())["address"]
        worker = subprocess.Popen([*dask, "worker", address, "--nworkers", "2", "--nthreads",
                                   "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, env=env)
        args = [a for a in CLI if a not in ("--workers", "1")]
        assert main([*args, "--workers", "2", "--cache", str(tmp_path / "c1"),
                     "-o", str(tmp_path / "local")]) == 0
        assert main([*args, "--scheduler", address, "--cache", str(tmp_path / "c2"),
                     "-o", str(tmp_path / "dask")]) == 0
        for path in (tmp_path / "local").glob("*.csv"):
            assert (tmp_path / "dask" / path.name).read_bytes() == path.read_bytes()
    finally:
        for process in (worker, scheduler):
            if process is not None:
                process.terminate()
                process.wait(timeout=30)


@pytest.mark.slow
def test_the_command_line_names_an_unreachable_scheduler(tmp_path, capsys):
    pytest.importorskip("distributed")
    args = [a for a in CLI if a not in ("--workers", "1")]
    assert main([*args, "--scheduler", "tcp://127.0.0.1:9", "-o", str(tmp_path / "o")]) == 2
    assert "cannot reach the dask scheduler" in capsys.readouterr().err


def test_the_summary_is_the_recipe_of_its_tables(reference):
    """The summary's α, τ, ν are bridges.fits.alpha / tau / nu of the same tables (n = 2..10
    for α), its error bars the bootstrap over configurations of those fits."""
    _, tables = reference
    for row in tables.summary(n_boot=40, seed=2):
        chosen = tables[row["value"]]
        assert row["alpha"] == br.fits.alpha(chosen).value
        assert br.fits.alpha(chosen).n_max == 10
        boot = br.fits.bootstrap(br.fits.alpha, chosen, n_boot=40, seed=2)
        assert row["alpha_err"] == pytest.approx(boot.stderr, rel=1e-12)
        for name in ("tau", "nu"):
            try:
                expected = getattr(br.fits, name)(chosen).value
            except ValueError:
                assert math.isnan(row[name]) and row[f"{name}_note"]
            else:
                assert row[name] == expected


def test_runs_by_index_give_the_states_of_the_whole(reference):
    runs, _ = reference
    subset = ensemble.run(**{**SMALL, "runs": [1]}, executor=SERIAL, cache=None)
    whole = [c for c in runs if c.run == 1]
    assert [(c.condition.value, c.run, c.index) for c in subset] == \
        [(c.condition.value, c.run, c.index) for c in whole]
    for mine, theirs in zip(subset, whole, strict=True):
        assert np.array_equal(mine.packing().centres, theirs.packing().centres)
    with pytest.raises(ValueError, match="run indices repeat"):
        ensemble.run(**{**SMALL, "runs": [1, 1]}, executor=Refuse(), cache=None)
    with pytest.raises(ValueError, match="run index"):
        ensemble.run(**{**SMALL, "runs": [-1]}, executor=Refuse(), cache=None)


# ------------------------------------------------------------------------ recorded supports
# the segments that end at a configuration: 2 conditions x 2 runs x 2 configurations
SAMPLED_SEGMENTS = 2 * 2 * 2


def test_recorded_supports_leave_the_states_and_their_keys_as_they_were(reference, tmp_path):
    plain, _ = reference
    recorded = ensemble.run(**SMALL, record_supports=True, executor=SERIAL, cache=tmp_path)
    assert recorded.record_supports and not plain.record_supports
    assert [c.key for c in recorded] == [c.key for c in plain]
    assert recorded.checkpoints == plain.checkpoints
    for mine, theirs in zip(recorded, plain, strict=True):
        packing = mine.packing()
        assert isinstance(packing, br.shaking.SettledPacking)
        assert type(theirs.packing()) is br.Packing
        assert np.array_equal(packing.centres, theirs.packing().centres)
    # the key is the digest of the state's own fields: recording is not one of them
    first = plain.configurations[0]
    fields = {"what": "state", **versions(), "source": ensemble._simulation_source(),
              "n": SMALL["n"], "amplitude": first.condition.amplitude,
              "settings": asdict(first.condition.settings), "seed": first.seed,
              "cycle": first.cycle}
    assert first.key == digest(fields)
    # a plain ensemble is served from the states a recording one cached
    again = ensemble.run(**SMALL, executor=Refuse(), cache=tmp_path)
    assert (again.computed, again.cached) == (0, SEGMENTS)
    assert type(again.configurations[0].packing()) is br.Packing


def test_an_ensembles_supports_are_those_of_its_runs_shaken_whole():
    recorded = ensemble.run(**SMALL, record_supports=True, executor=SERIAL, cache=None)
    for configuration in recorded.configurations[:2]:
        condition = configuration.condition
        whole = br.simulate(n=SMALL["n"], amplitude=condition.amplitude,
                            cycles=configuration.cycle, seed=configuration.seed,
                            settings=condition.settings, record_supports=True)
        packing = configuration.packing()
        assert np.array_equal(packing.centres, whole.centres)
        assert np.array_equal(packing.supports, whole.supports)
        assert (packing.supports[:, 0] >= 0).mean() > 0.5


def test_supports_asked_of_a_cached_ensemble_shake_only_the_sampled_segments(tmp_path):
    ensemble.run(**SMALL, executor=SERIAL, cache=tmp_path)
    # on worker processes: a recorded state starts the next segment there
    with cf.ProcessPoolExecutor(2) as pool:
        recorded = ensemble.run(**SMALL, record_supports=True, executor=pool, cache=tmp_path)
    assert (recorded.computed, recorded.cached) == (SAMPLED_SEGMENTS,
                                                    SEGMENTS - SAMPLED_SEGMENTS)
    again = ensemble.run(**SMALL, record_supports=True, executor=Refuse(), cache=tmp_path)
    assert (again.computed, again.cached) == (0, SEGMENTS)
    in_memory = ensemble.run(**SMALL, record_supports=True, executor=SERIAL, cache=None)
    for mine, theirs in zip(again, in_memory, strict=True):
        assert np.array_equal(mine.packing().supports, theirs.packing().supports)
