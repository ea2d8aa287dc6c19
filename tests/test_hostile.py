"""Nothing lost, nothing silently wrong: outputs, coincident grains, hostile files and values.

One test per class of failure, parametrised over its examples. The command-line tests run the
command (in this process in the fast tier, as a real process in the slow tier) and check its
status, that it printed one line and no traceback, and that no file was left behind or
damaged.
"""

import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from cli_runner import run_cli

import bridges as br
from bridges._io import atomic_write
from bridges.paths import DATA

FINNEY = str(DATA / "finney176.csv")


def run_process(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "bridges.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(params=["in-process", pytest.param("subprocess", marks=pytest.mark.slow)])
def run(request):
    """The command, run by ``bridges.cli.main`` in this process (the fast tier) and as a real
    process (the slow tier: its exit status, its own interpreter's warnings)."""
    return run_cli if request.param == "in-process" else run_process


def assert_one_line_failure(result, status=2, mentions=""):
    assert result.returncode == status, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr and lines[0].startswith("bridges: ")
    assert mentions in lines[0]


def listing(directory):
    return sorted(path.name for path in directory.iterdir())


# ----------------------------------------------------------------- 1. writing harms nothing
@pytest.fixture
def packing_file(tmp_path):
    path = tmp_path / "g.csv"
    path.write_text(Path(FINNEY).read_text())
    return path


def test_an_output_that_is_an_input_is_refused_and_the_input_kept(run, packing_file):
    before = packing_file.read_bytes()
    result = run("analyse", packing_file, "--tol", "0.02", "-o", packing_file)
    assert_one_line_failure(result, mentions="is the input")
    assert packing_file.read_bytes() == before


def _directory(d):
    (d / "out").mkdir()
    return d / "out"


def _read_only(d):
    (d / "ro.csv").write_text("keep")
    os.chmod(d / "ro.csv", 0o444)
    return d / "ro.csv"


@pytest.mark.parametrize("make_target, mentions", [
    (_directory, "directory"),
    (_read_only, "read-only"),
    (lambda d: d / "missing" / "out.csv", "directory does not exist"),
])
def test_outputs_that_cannot_be_written_are_refused_before_any_work(run, tmp_path, make_target,
                                                                    mentions):
    target = make_target(tmp_path)
    before = listing(tmp_path)
    result = run("analyse", FINNEY, "--tol", "0.02", "-o", target)
    assert_one_line_failure(result, mentions=mentions)
    assert listing(tmp_path) == before
    if target.is_file():  # untouched, still read-only
        assert target.read_text() == "keep"
        assert stat.S_IMODE(target.stat().st_mode) == 0o444


def test_a_symlink_is_written_through_and_stays_a_link(run, tmp_path):
    real = tmp_path / "real.csv"
    real.write_text("old")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    assert run("analyse", FINNEY, "--tol", "0.02", "-o", link).returncode == 0
    assert link.is_symlink() and real.read_text().startswith("size,")


def test_fifos_and_standard_output_are_streamed(run, tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE, text=True)
    assert run("analyse", FINNEY, "--tol", "0.02", "-o", fifo).returncode == 0
    assert reader.communicate(timeout=60)[0].startswith("size,")
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    to_stdout = run("analyse", FINNEY, "--tol", "0.02", "-o", "-")
    assert to_stdout.returncode == 0 and "size,kind," in to_stdout.stdout


def test_a_permission_bit_survives_an_overwrite(run, tmp_path):
    target = tmp_path / "t.csv"
    target.write_text("old")
    os.chmod(target, 0o640)
    assert run("analyse", FINNEY, "--tol", "0.02", "-o", target).returncode == 0
    assert stat.S_IMODE(target.stat().st_mode) == 0o640


def test_a_killed_writer_leaves_no_temporary_file(tmp_path):
    target = tmp_path / "big.bin"
    script = textwrap.dedent(f"""
        import time
        from bridges._io import atomic_write
        with atomic_write({str(target)!r}) as handle:
            handle.write(b"x" * 1000)
            handle.flush()
            print("writing", flush=True)
            time.sleep(60)
    """)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "writing"
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    assert listing(tmp_path) == []


def test_a_scan_and_its_sidecar_appear_together(tmp_path, monkeypatch):
    from bridges._io import _Pending

    volume = np.zeros((4, 4, 4), dtype=np.float32)
    original = _Pending.commit
    calls = []

    def second_fails(self):
        calls.append(self.target.name)
        if len(calls) == 2:
            raise OSError("disk full")
        original(self)

    monkeypatch.setattr(_Pending, "commit", second_fails)
    with pytest.raises(OSError, match="disk full"):
        br.imaging.write_scan(tmp_path / "scan.tif", volume, 0.1, (0, 0, 0))
    assert listing(tmp_path) == []
    monkeypatch.setattr(_Pending, "commit", original)
    sidecar = br.imaging.write_scan(tmp_path / "scan.tif", volume, 0.1, (0, 0, 0))
    assert listing(tmp_path) == ["scan.tif", sidecar.name]


def test_a_failing_command_writes_nothing(run, tmp_path):
    volume = tmp_path / "scan.npy"
    br.imaging.write_volume(volume, np.random.default_rng(0).random((8, 8, 8)))
    before = listing(tmp_path)
    result = run("segment", volume, "--voxel-size", "1", "--tol", "nan", "-o",
                 tmp_path / "c.csv")
    assert_one_line_failure(result, mentions="tol")
    assert listing(tmp_path) == before


def test_atomic_write_refuses_what_it_must_not_replace(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError):
        with atomic_write(tmp_path / "d", "w"):
            pass
    with atomic_write("/dev/null", "w") as handle:  # a device is written, never replaced
        handle.write("x")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


# --------------------------------------------------- 2. coincident and duplicated grains
@pytest.mark.parametrize("centres, radii, mentions", [
    (np.zeros((4, 3)) + 5.0, 0.5, "coincide"),                              # one point
    ([[0, 0, 1], [0.3, 0, 1]], 0.5, "overlap by 0.7"),                       # deep overlap
    ([[0, 0, 1], [1, 0, 1], [1, 0, 1]], 0.5, "grains 1 and 2 coincide"),     # duplicated row
    ([[0.05, 5, 5], [9.95, 5, 5]], [0.5, 0.5], "overlap by 0.9"),            # across the box
])
def test_coincident_and_deeply_overlapping_grains_are_refused_naming_the_pair(centres, radii,
                                                                               mentions):
    box = (10.0, 10.0) if mentions == "overlap by 0.9" else None
    with pytest.raises(ValueError, match=mentions):
        br.Packing(centres, radii, box=box)


def test_a_duplicated_row_of_a_file_is_refused_or_dropped_on_request(run, tmp_path):
    rows = Path(FINNEY).read_text().splitlines()
    header, data = rows[0], rows[1:]
    path = tmp_path / "dup.csv"
    path.write_text("\n".join([header, *data, data[10]]) + "\n")
    with pytest.raises(ValueError, match=r"dup\.csv: grains 10 and 176 coincide"):
        br.load(path)
    with pytest.warns(UserWarning, match="dropped 1 grains"):
        dropped = br.load(path, deep_overlaps="drop")
    assert dropped == br.datasets.finney()
    assert_one_line_failure(run("analyse", path, "--tol", "0.02"), mentions="coincide")


def test_two_thousand_identical_rows_are_refused_at_once(tmp_path):
    path = tmp_path / "same.csv"
    path.write_text("x,y,z,r\n" + "1.0,2.0,3.0,0.5\n" * 2000)
    # each row is checked against its 8 nearest only: linear however many rows repeat
    with pytest.raises(ValueError, match="coincide"):
        br.load(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert len(br.load(path, deep_overlaps="drop")) == 1


def test_a_nan_normal_never_passes_the_cone_test(bridge_engine):
    # four grains at one point in mid-air: every contact normal is 0/0
    point = br.Packing(np.full((4, 3), 3.0), 0.5, floor=0.0, max_overlap=None)
    bs = br.find_bridges(point, tol=1e-3, engine=bridge_engine)
    assert len(bs) == 0 and bs.n_unsupported == 4


# ------------------------------------------------------ 3. every failure is one line, 2
def _flipped_npz(tmp_path):
    path = tmp_path / "flip.npz"
    br.datasets.finney().save(path)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    return path


def _huge_npy(tmp_path):
    path = tmp_path / "huge.npy"
    header = "{'descr': '<f4', 'fortran_order': False, 'shape': (100000, 100000, 100000), }"
    header = header.ljust(118) + "\n"
    path.write_bytes(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode())
    return path


def _unreadable(tmp_path):
    path = tmp_path / "secret.csv"
    path.write_text(Path(FINNEY).read_text())
    os.chmod(path, 0)
    return path


@pytest.mark.parametrize("make_args, mentions", [
    (lambda d: ["info", _flipped_npz(d)], "flip.npz"),
    (lambda d: ["segment", _huge_npy(d), "--voxel-size", "1", "-o", d / "c.csv"], "huge.npy"),
    (lambda d: ["info", d / "absent.csv"], "absent.csv"),
    (lambda d: ["info", d], ""),
    (lambda d: ["simulate", "--amplitude", "0.05", "--cycles", "1", "--seed", "-3",
                "-o", d / "s.npz"], "seed"),
    (lambda d: ["simulate", "--amplitude", "0.05", "--cycles", "-1", "-o", d / "s.npz"],
     "cycles"),
    (lambda d: ["info", FINNEY, "--margin", "nan"], "margin"),
    (lambda d: ["analyse", FINNEY, "--tol", "1e300"], "tol"),
])
def test_every_failure_is_one_line_and_status_2(run, tmp_path, make_args, mentions):
    args = make_args(tmp_path)
    before = listing(tmp_path)
    assert_one_line_failure(run(*args), mentions=mentions)
    assert listing(tmp_path) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file")
def test_an_unreadable_input_is_one_line(run, tmp_path):
    assert_one_line_failure(run("info", _unreadable(tmp_path)), mentions="secret.csv")


@pytest.mark.slow  # a real process, interrupted once under way
def test_ctrl_c_is_status_130_without_a_traceback(tmp_path):
    state = tmp_path / "s.npz"
    child = subprocess.Popen(
        [sys.executable, "-m", "bridges.cli", "simulate", "--n", "400", "--amplitude", "0.05",
         "--cycles", "100000", "--every", "1", "--quiet", "-o", str(state)],
        stderr=subprocess.PIPE, text=True,
        # a suite started in the background (`make test-all &`) ignores SIGINT, and a child
        # inherits that: give it the terminal's default, as an interactive user's run has
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # interrupt once the run is under way (its first saved state), not during start-up
    deadline = time.monotonic() + 240
    while not state.exists() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    child.send_signal(signal.SIGINT)
    _, stderr = child.communicate(timeout=120)
    assert child.returncode == 130 and "Traceback" not in stderr
    assert stderr.strip().splitlines() == ["bridges: interrupted"]


# ---------------------------------------------------- 4. no silent coercion or nonsense
@pytest.mark.parametrize("call, error, mentions", [
    (lambda p: br.contacts(p, tol=True), TypeError, "tol"),
    (lambda p: br.contacts(p, tol=1e300), ValueError, "tol"),
    (lambda p: br.find_bridges(p, tol="0.01"), TypeError, "tol"),
    (lambda p: br.Packing([[0, 0, 0.5]], 0.5, floor=10.0), ValueError, "below the floor"),
    (lambda p: br.Packing([[0, 0, 0.5]], 0.5, floor=1 + 2j), TypeError, "floor"),
    (lambda p: br.Packing([[0, 0, 0.5]], 0.5, max_overlap="big"), TypeError, "max_overlap"),
    (lambda p: br.stats.size_distribution({"size": [2, 3], "kind": ["linear"] * 2}, n_min=-1),
     ValueError, "n_min"),
    (lambda p: br.fits.exponential([2, 3, 4], n_min=-2), ValueError, "n_min"),
    (lambda p: p.packing_fraction(margin=float("nan")), ValueError, "margin"),
])
def test_nonsense_values_are_refused_naming_them(call, error, mentions):
    with pytest.raises(error, match=mentions):
        call(br.datasets.finney())


@pytest.mark.parametrize("text, mentions", [
    ("x,y,z,r,r\n0,0,0,1,2\n", "more than once"),
    ("x,y,z,r\n0,0,0,1+2j\n", "cannot read"),
    ("x,y,z,r\n0,0,0,True\n", "cannot read"),
    ("x,y,z,r\n0,0,0,abc\n", "cannot read"),
])
def test_files_with_nonsense_are_refused_naming_the_file(tmp_path, text, mentions):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=f"bad.csv.*{mentions}"):
        br.load(path)


def test_a_spreadsheet_csv_with_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "excel.csv"
    path.write_bytes("\ufeffx,y,z,r\r\n0,0,0,0.5\r\n2,0,0,0.5\r\n".encode())
    assert len(br.load(path)) == 2



@pytest.mark.parametrize("column, value, mentions", [
    ("n_base", "3", "row 0: n_base is 3 but base lists 4"),
    ("members", "3", "row 0: size is 2 but members lists 1"),
    ("size", "2.5", "line 2"),
])
def test_a_bridge_table_whose_counts_disagree_with_its_ids_is_refused(tmp_path, column,
                                                                       value, mentions):
    table = br.BridgeTable({"size": [2], "kind": ["linear"], "base_extension": [0.5],
                            "theta": [0.1], "end_to_end": [1.0], "n_base": [4],
                            "members": [(3, 7)], "base": [(0, 1, 2, 4)]})
    table.to_csv(tmp_path / "good.csv")
    header, row = (tmp_path / "good.csv").read_text().splitlines()
    fields = row.split(",")
    fields[header.split(",").index(column)] = value
    (tmp_path / "bad.csv").write_text(f"{header}\n{','.join(fields)}\n")
    assert len(br.read_table(tmp_path / "good.csv")) == 1
    with pytest.raises(ValueError, match=f"bad.csv.*{mentions}"):
        br.read_table(tmp_path / "bad.csv")

# ------------------------------------------------------------ 5. big inputs stay linear
@pytest.mark.parametrize("call", [
    lambda: br.stats.histogram(np.arange(10.0), bins=10**9),
    lambda: br.stats.size_distribution({"size": [2, 10**12], "kind": ["linear"] * 2}),
])
def test_absurd_bins_are_refused_before_allocating(call):
    with pytest.raises(ValueError, match="refused before allocating"):
        call()


def test_zip_damage_is_a_value_error_naming_the_file(tmp_path):
    path = _flipped_npz(tmp_path)
    with pytest.raises((ValueError, zipfile.BadZipFile), match=r"flip\.npz"):
        br.load(path)


def test_a_raw_volume_of_objects_is_refused(tmp_path):
    path = tmp_path / "scan.raw"
    path.write_bytes(bytes(8 * 8))
    with pytest.raises(ValueError, match="not grey levels"):
        br.read_volume(path, dtype=object, shape=(1, 1, 8))


def test_slices_are_stacked_in_natural_order(tmp_path):
    import tifffile

    for k in (1, 2, 10):
        tifffile.imwrite(tmp_path / f"slice_{k}.tif", np.full((2, 2), k, dtype=np.uint8))
    assert br.read_volume(tmp_path)[:, 0, 0].tolist() == [1, 2, 10]


# ----------------------------------------------- 6. descriptors independent of numbering
@pytest.mark.parametrize("axis", ["chain", "member-triangles", "pca"])
@pytest.mark.parametrize("seed", [3, 448])
def test_descriptors_do_not_depend_on_the_numbering_of_grains(axis, seed):
    packing = br.datasets.jittered_fcc((4, 4, 3), 0.06, seed)
    order = np.random.default_rng(seed).permutation(len(packing))
    permuted = br.Packing(packing.centres[order], packing.radii[order], box=packing.box,
                          floor=packing.floor)

    def described(bs, relabel):
        return {frozenset(relabel[b.members].tolist()): (spans, b.theta, b.base_extension)
                for b, spans in zip(bs, bs.spans_box, strict=True)}

    first = described(br.find_bridges(packing, tol=0.02, axis=axis), np.arange(len(order)))
    second = described(br.find_bridges(permuted, tol=0.02, axis=axis), order)
    assert first.keys() == second.keys()
    compared = 0
    for members, (spans, theta, extension) in first.items():
        assert second[members][0] == spans  # the flag itself never depends on numbering
        if not spans:  # a flagged bridge's b and Θ depend on its unwrapping, by definition
            np.testing.assert_allclose(second[members][1:], (theta, extension), rtol=1e-9,
                                       atol=1e-12, equal_nan=True)
            compared += 1
    assert compared > 3


# ------------------------------------------------ 7. a fit that cannot see a decay refuses
@pytest.mark.parametrize("call", [
    lambda: br.fits.exponential([5] * 50),
    lambda: br.fits.exponential([5] * 50, n_max=10),
    lambda: br.fits.exponential([5] * 50 + [1, 40], n_max=10, method="lsq"),
    lambda: br.fits.power_law([9] * 40 + [3]),
    lambda: br.fits.power_law([9] * 40, method="lsq"),
])
def test_a_size_fit_of_one_populated_size_is_refused(call):
    with pytest.raises(ValueError, match="at least two populated sizes"):
        call()


def test_bootstrap_replicates_of_one_size_are_left_out_not_fatal():
    # a resample drawing only the first configuration sees one size
    configurations = [np.array([5, 5]), np.array([5, 6]), np.array([5, 7])]
    result = br.fits.bootstrap(br.fits.exponential, configurations, n_boot=200, seed=1)
    assert 0 < result.n_failed < 100
    assert len(result.replicates) == 200 - result.n_failed
    assert np.all(np.isfinite(result.replicates))


# ------------------------------------ 8. no command writes over a file it reads, however named
def _scan(directory):
    br.imaging.write_scan(directory / "scan.tif", np.zeros((4, 4, 4), dtype=np.float32), 0.1,
                          (0, 0, 0))
    return directory / "scan.tif"


def _slices(directory):
    import tifffile

    (directory / "slices").mkdir()
    for k in range(3):
        tifffile.imwrite(directory / "slices" / f"s{k:03d}.tif", np.zeros((4, 4), np.uint8))
    return directory / "slices"


def _cache_entry(directory):
    (directory / "cache" / "states").mkdir(parents=True)
    entry = directory / "cache" / "states" / "key.npz"
    br.datasets.finney().save(entry)
    (directory / "out").mkdir()
    return entry


def _packing(directory):
    (directory / "g.csv").write_text(Path(FINNEY).read_text())
    return directory / "g.csv"


def _report(d, output):
    return ["report", d / "g.csv", "--tol", "0.02", "-o", output]


@pytest.mark.parametrize("make_read, output_name, link, command", [
    (_packing, "o.html", "symlink", _report),
    (_packing, "o.html", "hard link", _report),
    (_packing, "g.csv", "..", lambda d, o: ["analyse", d / "g.csv", "--tol", "0.02", "-o", o]),
    (_packing, "o.tif.geometry.json", "symlink",  # the sidecar render writes beside -o
     lambda d, o: ["render", d / "g.csv", "--scene", d / "g.csv", "-o", d / "o.tif"]),
    (lambda d: br.imaging.geometry_path(_scan(d)), "o.csv", "symlink",
     lambda d, o: ["segment", d / "scan.tif", "-o", o]),
    (lambda d: _slices(d) / "s001.tif", "o.csv", "symlink",
     lambda d, o: ["segment", d / "slices", "--voxel-size", "1", "-o", o]),
    (lambda d: _slices(d) / "s002.tif", "o.html", "hard link",
     lambda d, o: ["report", d / "slices", "--tol", "0.02", "--voxel-size", "1", "-o", o]),
    (_cache_entry, "out/ensemble.json", "symlink",  # a file ensemble rewrites in its -o
     lambda d, o: ["ensemble", "--amplitude", "0.05", "--runs", "1", "--configs", "1",
                   "--every", "1", "--cache", d / "cache", "-o", d / "out"]),
])
def test_no_command_writes_over_a_file_it_reads(run, tmp_path, make_read, output_name, link,
                                                command):
    read = make_read(tmp_path)
    before = read.read_bytes()
    output = tmp_path / output_name
    if link == "symlink":
        output.symlink_to(read)
    elif link == "hard link":
        os.link(read, output)
    else:
        (tmp_path / "sub").mkdir()
        output = tmp_path / "sub" / ".." / output_name
    assert_one_line_failure(run(*command(tmp_path, output)), mentions="is the input")
    assert read.read_bytes() == before


# ----------------------------------------------- 9. two runs on one output: one is refused
@pytest.mark.parametrize("command", [
    lambda o: ["simulate", "--n", "20", "--amplitude", "0.05", "--cycles", "1", "--seed", "7",
               "-o", o / "s.npz"],
    lambda o: ["ensemble", "--amplitude", "0.05", "--runs", "1", "--configs", "1", "--every",
               "1", "--n", "20", "--workers", "1", "--cache", o / "cache", "-o", o / "e"],
])
def test_a_second_run_on_an_output_in_use_is_refused(run, tmp_path, command):
    from bridges._io import output_lock

    args = command(tmp_path)
    (tmp_path / "e").mkdir()
    with output_lock(args[-1]):  # the first run, still writing
        assert_one_line_failure(run(*args), mentions="another run is writing")
        assert not (tmp_path / "s.npz").exists() and listing(tmp_path / "e") == []
    assert not list(tmp_path.glob(".*.lock"))


def test_an_output_lock_is_released_and_a_stale_one_taken_over(tmp_path):
    from bridges._io import output_lock

    target = tmp_path / "s.npz"
    (tmp_path / ".s.npz.lock").write_text("")  # left by a killed run: no flock on it
    with output_lock(target):
        with pytest.raises(BlockingIOError, match="another run is writing"):
            with output_lock(target):
                pass
    with output_lock(target):  # released on exit
        pass
    assert listing(tmp_path) == []


# ------------------------------------- 10. bounded counts and archives, refused before work
@pytest.mark.parametrize("args, mentions", [
    (["simulate", "--amplitude", "0.05", "--cycles", "1000000000000", "-o", "s.npz"],
     "--cycles = 1000000000000 is above its bound"),
    (["simulate", "--amplitude", "0.05", "--cycles", "1", "--n", "10000000000", "-o", "s.npz"],
     "--n = 10000000000 is above its bound"),
    (["ensemble", "--amplitude", "0.05", "--runs", "1", "--configs", "1000000000000",
      "--every", "1", "-o", "e"], "configs = 1000000000000 is above its bound"),
    (["ensemble", "--amplitude", "0.05", "--runs", "2000", "--configs", "1000", "--every",
      "1", "-o", "e"], "the states the ensemble stores"),
    (["ensemble", "--amplitude", "0.05", "--runs", "1", "--configs", "1000", "--every",
      "10000000", "-o", "e"], "the cycles of one run"),
    (["ensemble", "--amplitude", "0.05", "--runs", "1", "--configs", "1", "--every", "1",
      "--boot", "1000000000000", "-o", "e"], "--boot = 1000000000000 is above its bound"),
    (["report", FINNEY, "--tol", "0.02", "--boot", "1000000000000", "-o", "r.html"],
     "n_boot = 1000000000000 is above its bound"),
])
def test_counts_that_cannot_be_met_are_refused_before_any_work(run, tmp_path, args, mentions):
    assert_one_line_failure(run(*args, cwd=tmp_path), mentions=mentions)
    assert listing(tmp_path) == []


@pytest.mark.parametrize("call", [
    lambda: br.fits.bootstrap(br.fits.exponential, [[2, 3]] * 3, n_boot=10**12),
    lambda: br.shaking.deposit(10**12, seed=0),
    lambda: br.ensemble.validate(amplitude=0.05, runs=10**12, configs=1, every=1),
])
def test_library_counts_that_cannot_be_met_are_refused(call):
    with pytest.raises(ValueError, match="above its bound"):
        call()


def _npz_declaring(tmp_path, uncompressed_size):
    """Finney's packing as .npz whose first member's directory entry declares this size."""
    path = tmp_path / "bomb.npz"
    br.datasets.finney().save(path)
    data = bytearray(path.read_bytes())
    entry = data.index(b"PK\x01\x02")  # the central directory entry of the first member
    data[entry + 24:entry + 28] = uncompressed_size.to_bytes(4, "little")
    path.write_bytes(bytes(data))
    return path


def _npz_with(tmp_path, members):
    path = tmp_path / "odd.npz"
    with warnings.catch_warnings(), zipfile.ZipFile(path, "w") as archive:
        warnings.simplefilter("ignore")  # zipfile warns of a duplicated name: that is the case
        for name, data in members:
            archive.writestr(name, data)
    return path


def _npy_bytes(array, header_shape=None):
    import io

    buffer = io.BytesIO()
    header = np.lib.format.header_data_from_array_1_0(array)
    if header_shape is not None:
        header["shape"] = header_shape
    np.lib.format.write_array_header_1_0(buffer, header)
    buffer.write(np.ascontiguousarray(array).tobytes())
    return buffer.getvalue()


CENTRES = np.array([[0.0, 0.0, 0.5], [2.0, 0.0, 0.5]])
RADII = np.array([0.5, 0.5])


@pytest.mark.parametrize("make, mentions", [
    (lambda d: _npz_declaring(d, 2**32 - 2), "above the limit of 1073741824"),
    (lambda d: _npz_with(d, [("centres.npy", _npy_bytes(CENTRES)),
                             ("radii.npy", _npy_bytes(RADII, header_shape=(10**15,)))]),
     "'radii.npy' declares 8000000000000000 bytes of data but holds 16"),
    (lambda d: _npz_with(d, [("centres.npy", _npy_bytes(CENTRES)),
                             ("radii.npy", _npy_bytes(RADII)),
                             ("radii.npy", _npy_bytes(2 * RADII))]),
     "'radii.npy' appears more than once"),
])
def test_an_archive_is_checked_before_it_is_inflated(run, tmp_path, make, mentions):
    path = make(tmp_path)
    with pytest.raises(ValueError, match=mentions):
        br.load(path)
    assert_one_line_failure(run("info", path), mentions=mentions)


# ------------------------------------------------------------------- 11. smaller holes
# A real process, for a pipe as its standard output (~1 s); /dev/stdout resolves to that pipe,
# the branch of atomic_write that test_fifos_and_standard_output_are_streamed takes in the
# fast tier: slow tier.
@pytest.mark.slow
def test_standard_output_named_as_a_device_is_streamed_into_a_pipe():
    result = run_process("analyse", FINNEY, "--tol", "0.02", "-o", "/dev/stdout")
    assert result.returncode == 0, result.stderr
    assert "size,kind," in result.stdout


def test_a_damaged_cache_entry_is_named_and_recomputed(tmp_path):
    def ensemble():
        runs = br.ensemble.run(amplitude=0.05, runs=1, configs=2, every=1, n=20,
                               settings=br.ShakeSettings(box=(3.0, 3.0)),
                               executor=br.ensemble.SerialExecutor(), cache=tmp_path)
        return runs, br.ensemble.analyse(runs, tol=0.02, executor=br.ensemble.SerialExecutor(),
                                         cache=tmp_path)

    first, tables = ensemble()
    for kind in ("states", "tables"):
        entry = sorted((tmp_path / kind).iterdir())[0]
        entry.write_bytes(entry.read_bytes()[:100])  # truncated
        with pytest.warns(UserWarning, match=f"damaged cache entry {entry}"):
            again, tables_again = ensemble()
        assert (again.computed, tables_again.computed) == ((1, 0) if kind == "states"
                                                           else (0, 1))
        assert [c.packing() for c in again] == [c.packing() for c in first]
        pooled, pooled_again = tables.pooled(0.05), tables_again.pooled(0.05)
        for name in pooled.columns:
            np.testing.assert_equal(pooled_again[name], pooled[name])


def test_size_columns_that_disagree_are_refused(tmp_path):
    path = tmp_path / "rd.csv"
    path.write_text("x,y,z,r,d\n0,0,0,0.5,1.0\n2,0,0,0.5,3.0\n")
    with pytest.raises(ValueError, match=r"columns r and d disagree: grain 1 has radius 0\.5"):
        br.load(path)
    path.write_text("x,y,z,r,d\n0,0,0,0.5,1.0\n2,0,0,0.5,1.0\n")  # agreeing columns are fine
    assert br.load(path).radii.tolist() == [0.5, 0.5]


@pytest.mark.parametrize("centres, radii, mentions", [
    (CENTRES + 1j, RADII, "centres must be an .* real numbers: got complex128"),
    (CENTRES, RADII > 0, "radii must be real numbers: got bool"),
])
def test_complex_and_boolean_arrays_are_refused_not_cast(tmp_path, centres, radii, mentions):
    np.savez(tmp_path / "odd.npz", centres=centres, radii=radii)
    with pytest.raises(ValueError, match=f"odd.npz: {mentions}"):
        br.load(tmp_path / "odd.npz")
    with pytest.raises(ValueError, match=mentions):
        br.Packing(centres, radii)


def test_raw_file_options_on_a_tiff_are_refused(run, tmp_path):
    scan = _scan(tmp_path)
    assert_one_line_failure(run("segment", scan, "--dtype", "<u2", "-o", tmp_path / "c.csv"),
                            mentions="--dtype describe a raw file")


@pytest.mark.parametrize("names, order", [
    (["s-1", "s0", "s1", "s-10", "s10"], ["s-10", "s-1", "s0", "s1", "s10"]),
    (["scan-0002", "scan-0010", "scan-0001"], ["scan-0001", "scan-0002", "scan-0010"]),
], ids=["negative indices", "a dash that separates"])
def test_slices_stack_in_the_numeric_order_of_their_names(tmp_path, names, order):
    import tifffile

    for k, name in enumerate(names):
        tifffile.imwrite(tmp_path / f"{name}.tif", np.full((2, 2), k, np.uint8))
    stacked = br.read_volume(tmp_path)[:, 0, 0].tolist()
    assert [names[k] for k in stacked] == order


def test_a_packing_of_no_grains_gives_empty_results_never_nan(run, tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("x,y,z,r\n")
    packing = br.load(empty)
    bridge_set = br.find_bridges(packing, tol=0.01)
    assert len(bridge_set) == 0 and len(bridge_set.table()) == 0
    assert bridge_set.summary()["fraction in bridges"] == 0.0
    with pytest.raises(ValueError, match="an empty packing has no analysis region"):
        packing.packing_fraction()
    assert br.Packing(np.empty((0, 3)), [], box=(3.0, 3.0), floor=0.0).packing_fraction(
        region=([0, 0, 0], [3, 3, 3])) == 0.0
    table = tmp_path / "table.csv"
    for args in (["info", empty], ["analyse", empty, "--tol", "0.01", "-o", table],
                 ["report", empty, "--tol", "0.01", "-o", tmp_path / "r.html"]):
        result = run(*args)
        assert result.returncode == 0, result.stderr
        assert "nan" not in (result.stdout + result.stderr).lower()
    assert "nan" not in (tmp_path / "r.html").read_text().lower()
    assert len(br.read_table(table)) == 0  # the empty table reads back


# ---------------------------------------------------------- 12. outliers set no grey level
def _pair_scan():
    """Two grains of radius 5 voxels, 0.2 voxel apart, in the smallest scan that holds them
    (17 x 17 x 28 voxels): its few voxels let one outlier weigh most."""
    from bridges.imaging import Blur, GaussianNoise, Scene

    pair = br.Packing([[0.0, 0.0, 0.0], [10.2, 0.0, 0.0]], 5.0)
    scene = Scene(voxel_size=1.0, effects=[Blur(1.0), GaussianNoise(0.05, seed=6)])
    origin, _ = scene.grid(pair.centres, pair.radii)
    return pair, br.render(pair, scene), origin


def _zinger(value):
    def spoil(volume):
        volume[tuple(n // 2 for n in volume.shape)] = value
    return spoil


def _stripe(width):
    def spoil(volume):
        k, j = volume.shape[0] // 2, volume.shape[1] // 2
        volume[k:k + width, j:j + width, :] = 50 * volume.max()
    return spoil


@pytest.fixture(scope="module")
def clean_pair_scan():
    """The pair scan and its segmentation by each denoising, shared by the outliers' cases:
    (truth, volume, origin, {denoise: found})."""
    pair, volume, origin = _pair_scan()
    volume.setflags(write=False)
    return pair, volume, origin, {denoise: br.segment(volume, denoise=denoise, origin=origin)
                                  for denoise in ("reconstruction", "none")}


@pytest.mark.parametrize("spoil", [_zinger(1e30), _zinger(-1e30), _stripe(1), _stripe(2)],
                         ids=["zinger", "negative zinger", "stripe", "stripe two wide"])
@pytest.mark.parametrize("denoise", ["reconstruction", "none"])
def test_an_outlier_sets_no_grey_level(clean_pair_scan, spoil, denoise):
    pair, volume, origin, cleanly = clean_pair_scan
    clean = cleanly[denoise]
    spoilt = volume.copy()
    spoil(spoilt)
    found = br.segment(spoilt, denoise=denoise, origin=origin)
    assert len(found) == len(clean) == 2
    # in the order of the truth (the labels' order may differ)
    found, clean = (p.centres[np.argsort(p.centres[:, 0])] for p in (found, clean))
    np.testing.assert_allclose(found, clean, atol=0.05)
    np.testing.assert_allclose(found, pair.centres, atol=0.1)


def test_a_scan_of_outliers_alone_is_refused_saying_so():
    volume = np.zeros((12, 12, 12))
    volume[6, 6, 6] = 1e30
    volume[2, 3, :] = 50.0
    with pytest.raises(ValueError, match="no contrast apart from isolated outlier voxels"):
        br.segment(volume)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"voxel_size": 1e300}, "voxel_size 1e\\+300 makes the scan"),
    ({"voxel_size": 1e-300}, "voxel_size 1e-300 makes the scan"),
    ({"radius": 1e300}, "more than the scan's 12 voxels across"),
])
def test_lengths_whose_squares_cannot_be_formed_are_refused(kwargs, message):
    volume = np.zeros((12, 12, 12), np.float32)
    volume[3:9, 3:9, 3:9] = 1.0
    with pytest.raises(ValueError, match=message):
        br.segment(volume, **kwargs)


def test_the_command_line_refuses_an_absurd_voxel_size_in_one_line(run, tmp_path):
    scan = tmp_path / "scan.npy"
    volume = np.zeros((12, 12, 12), np.float32)
    volume[3:9, 3:9, 3:9] = 1.0
    np.save(scan, volume)
    done = run("segment", scan, "--voxel-size", "1e300", "-o", tmp_path / "c.csv")
    assert done.returncode == 2 and "makes the scan" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "c.csv").exists()


def test_dot_files_are_not_slices_and_a_sidecar_may_omit_its_origin(tmp_path):
    import tifffile

    slices = tmp_path / "slices"
    slices.mkdir()
    for k in range(3):
        tifffile.imwrite(slices / f"s{k:03d}.tif", np.full((4, 5), k, np.uint8))
    (slices / "._s000.tif").write_bytes(b"\x00\x05\x16\x07 resource fork")  # not a TIFF
    volume = br.read_volume(slices)
    assert volume.shape == (3, 4, 5) and volume[:, 0, 0].tolist() == [0, 1, 2]
    scan = tmp_path / "scan.npy"
    np.save(scan, np.zeros((4, 4, 4), np.float32))
    br.imaging.geometry_path(scan).write_text('{"voxel_size": 0.5}')
    assert br.imaging.read_geometry(scan) == {"voxel_size": 0.5, "origin": (0.0, 0.0, 0.0)}


# ------------------------------------------------- 13. ties broken by geometry, not numbering
def _layers(sites, spacing, n_layers, box):
    """Horizontal layers of grains of diameter 1: ``sites(k)`` the (x, y) of layer k,
    ``spacing`` the height from one layer to the next, the first on the floor."""
    centres = [np.column_stack([sites(k), np.full(len(sites(k)), 0.5 + k * spacing)])
               for k in range(n_layers)]
    return br.Packing(np.concatenate(centres), 0.5, box=box, floor=0.0)


def _square(n, offset):
    return np.stack(np.meshgrid(np.arange(n), np.arange(n)), -1).reshape(-1, 2) + offset


def _simple_cubic(n=5):
    """Every grain on the one below and beside four: four equal marginal triplets."""
    return _layers(lambda k: _square(n, 0.5), 1.0, n, (n, n))


def _fcc_square_layers(n=4):
    """fcc with (100) layers horizontal: every grain in the hollow of four below, on four
    equal marginal triplets."""
    return _layers(lambda k: _square(n, 0.25 + 0.5 * (k % 2)), np.sqrt(0.5), n, (n, n))


def _hcp(n=4):
    """Triangular layers stacked ABAB: every grain in the hollow of three."""
    rows = _square(n, 0.0)
    layer = np.column_stack([rows[:, 0] + 0.5 * (rows[:, 1] % 2), rows[:, 1] * np.sqrt(0.75)])
    shift = np.array([0.5, np.sqrt(3) / 6])
    return _layers(lambda k: layer + (k % 2) * shift, np.sqrt(2 / 3), n,
                   (n, n * np.sqrt(0.75)))


def _micrometre_cubic_with_noise():
    """The simple cubic lattice in micrometres, off the origin, its centres moved by 1e-14
    of a diameter (a hundred times round-off): ties within the tolerances (1e-12 of the
    radius), which scale with the grains."""
    cubic = _simple_cubic()
    noise = np.random.default_rng(5).normal(scale=1e-14, size=cubic.centres.shape)
    return br.Packing((cubic.centres + noise + 30.0) * 1e-6, cubic.radii * 1e-6,
                      box=(5e-6, 5e-6), floor=30e-6)


@pytest.mark.parametrize("make, tol, n_bridges", [
    (_simple_cubic, 1e-6, 0),
    (_micrometre_cubic_with_noise, 1e-6, 0),
    (_fcc_square_layers, 1e-6, 0),
    (_hcp, 1e-6, 0),
    (lambda: br.datasets.jittered_fcc((4, 4, 3), 0.06, 3), 0.02, 24),
    (br.datasets.finney, 0.02, 17),
], ids=["simple cubic", "simple cubic in micrometres, noisy", "fcc (100) layers", "hcp",
        "jittered fcc", "finney"])
def test_renumbering_the_grains_changes_no_support_and_no_bridge(make, tol, n_bridges):
    packing = make()
    supports = br.supports(packing, tol=tol)
    bridges = {frozenset(b.members.tolist()) for b in br.find_bridges(packing, tol=tol)}
    assert len(bridges) == n_bridges
    for seed in range(3):
        order = np.random.default_rng(seed).permutation(len(packing))
        renumbered = br.Packing(packing.centres[order], packing.radii[order], box=packing.box,
                                floor=packing.floor, fixed=packing.fixed[order])
        # grain order[k] of the packing is grain k of the renumbered one
        again = br.supports(renumbered, tol=tol)
        back = np.where(again >= 0, order[np.maximum(again, 0)], again)
        inverse = np.argsort(order)
        assert [set(row) for row in back[inverse].tolist()] == [set(row)
                                                                for row in supports.tolist()]
        assert {frozenset(order[b.members].tolist())
                for b in br.find_bridges(renumbered, tol=tol)} == bridges


# ------------------------------------------------------ 14. precision that is lost is said
def _shifted_text(tmp_path, shift):
    """Finney's packing as a CSV whose coordinates are shifted by ``shift``, exactly in
    decimal, as a file of absolute positions far from zero would hold them."""
    import decimal

    context = decimal.Context(prec=400)
    lines = Path(FINNEY).read_text().splitlines()
    rows = [line.split(",") for line in lines if not line.startswith("#")]
    text = "x,y,z,r\n" + "".join(
        ",".join([*(str(context.add(decimal.Decimal(v), decimal.Decimal(shift)))
                    for v in row[:3]), row[3]]) + "\n" for row in rows)
    path = tmp_path / "far.csv"
    path.write_text(text)
    return path


def _members(bridge_set):
    return {frozenset(b.members.tolist()) for b in bridge_set}


@pytest.mark.parametrize("shift", ["1e6", "1e10", "1e14", "1e300"])
def test_a_file_far_from_zero_gives_the_bridges_of_the_packing_near_it(tmp_path, shift):
    far = br.load(_shifted_text(tmp_path, shift))
    finney = br.datasets.finney()
    for tol in (1e-3, 0.01):
        assert _members(br.find_bridges(far, tol=tol)) == _members(
            br.find_bridges(finney, tol=tol))
    # beyond 1e9 float64 keeps too few digits: the offset is kept apart, the smallest x
    lowest_x = float(finney.centres[:, 0].min())
    assert far.origin[0] == (0.0 if shift == "1e6" else float(shift) + lowest_x)
    # and a round trip through either format keeps it
    for suffix in (".csv", ".npz"):
        far.save(tmp_path / f"again{suffix}")
        assert br.load(tmp_path / f"again{suffix}") == far


@pytest.mark.parametrize("shift", [1e6, 1e10])
def test_coordinates_that_keep_the_digits_of_tol_give_the_same_bridges(shift):
    finney = br.datasets.finney()
    far = br.Packing(finney.centres + shift, finney.radii)
    assert _members(br.find_bridges(far, tol=0.01)) == _members(
        br.find_bridges(finney, tol=0.01))


def test_coordinates_that_lost_the_digits_of_tol_are_refused_naming_them(run, tmp_path):
    finney = br.datasets.finney()
    far = br.Packing(finney.centres + 1e14, finney.radii)
    with pytest.raises(ValueError, match=r"steps by 0\.0156 .* 12\.9 digits are lost"):
        br.find_bridges(far, tol=1e-3)
    with pytest.raises(ValueError, match="digits are lost"):
        br.contact_network(br.Packing(finney.centres, finney.radii, floor=-1e14), tol=0.01)
    # periodic: wrapping into the box hides the magnitude, not what it cost
    wrapped = br.Packing(finney.centres + np.array([1e15, 0.0, 10.0]), finney.radii,
                         box=(40.0, 40.0))
    with pytest.raises(ValueError, match="digits are lost"):
        br.supports(wrapped, tol=0.01)
    far.save(tmp_path / "far.npz")  # binary: the digits were lost before the file
    assert_one_line_failure(run("analyse", tmp_path / "far.npz", "--tol", "0.01"),
                            mentions="digits are lost")


def test_a_scan_origin_far_from_zero_is_kept_apart_from_the_grains(run, tmp_path):
    _, volume, origin = _pair_scan()
    near = br.segment(volume, origin=origin)
    for far in ([1e300, 0.0, 0.0], [1e14, -1e20, 5.0]):
        found = br.segment(volume, origin=np.add(far, origin))
        np.testing.assert_array_equal(found.centres + origin, near.centres)
        assert found.origin == tuple(np.add(far, origin))
    scan = tmp_path / "scan.npy"
    br.imaging.write_scan(scan, volume, 1.0, np.add([1e300, 0.0, 0.0], origin))
    assert run("segment", scan, "-o", tmp_path / "grains.csv").returncode == 0
    grains = br.load(tmp_path / "grains.csv")
    assert grains.origin[0] == 1e300 and len(grains) == 2
    assert run("analyse", tmp_path / "grains.csv", "--tol", "0.05").returncode == 0
