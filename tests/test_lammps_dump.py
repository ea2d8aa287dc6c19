"""LAMMPS / LIGGGHTS dumps: bridges.load, bridges.read_lammps_dump and the CLI on them.

Committed files (tests/data/):

- ``shaken_two_frames.dump.gz``: two shaken packings of 60 grains on a hard base of 10 (seeds
  2 and 1), box (4, 4) with its origin at (-2, -2, 0), written by :func:`write_dump` in
  scaled coordinates with shuffled ids (``python tests/test_lammps_dump.py`` writes it again);
- ``lammps_pour.dump.gz``: the last frame of ``lmp -in scripts/lammps/pour_small.in``
  (LAMMPS 29 Sep 2021, Debian's ``lammps`` package), 199 grains poured onto a wall at z = 0,
  untouched but for keeping only the last frame.
"""

from __future__ import annotations

import gzip
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
from cli_runner import run_cli

import bridges as br
from bridges import cli

DATA = Path(__file__).resolve().parent / "data"
ROOT = Path(__file__).resolve().parent.parent
TWO_FRAMES = DATA / "shaken_two_frames.dump.gz"
LAMMPS_POUR = DATA / "lammps_pour.dump.gz"
DECK = ROOT / "scripts" / "lammps" / "pour_small.in"
TOL = 1e-3
FLOAT_COLUMNS = ("base_extension", "theta", "end_to_end")


# ------------------------------------------------------------------------------ helpers
def dump_text(frames, bounds, *, flags="pp pp fm", columns=("id", "type", "x", "y", "z",
                                                             "radius"),
              seed=0, digits=17, tilt=None, shuffle=True) -> str:
    """A dump of ``frames`` (a list of ``(timestep, centres, radii)``, centres in the file's
    coordinates): columns named as LAMMPS names them, ids 1..N in a shuffled row order
    (in order with ``shuffle=False``)."""
    bounds = np.asarray(bounds, dtype=float)
    lo, length = bounds[:, 0], bounds[:, 1] - bounds[:, 0]
    rng = np.random.default_rng(seed)
    parts = []
    for step, centres, radii in frames:
        centres = np.asarray(centres, dtype=float)
        radii = np.broadcast_to(np.asarray(radii, dtype=float), (len(centres),))
        n = len(centres)
        scaled = (centres - lo) / length
        values = {"id": np.arange(1, n + 1), "type": np.ones(n), "radius": radii,
                  "diameter": 2.0 * radii, "mass": np.pi * radii ** 3, "vx": np.zeros(n),
                  "vz": np.full(n, -1.5e-05)}
        for k, axis in enumerate("xyz"):
            values[axis] = values[f"{axis}u"] = centres[:, k]
            values[f"{axis}s"] = values[f"{axis}su"] = scaled[:, k]
        order = rng.permutation(n) if shuffle else np.arange(n)
        if tilt is None:
            parts.append(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\n"
                         f"ITEM: BOX BOUNDS {flags}\n")
            parts.extend(f"{float(a)!r} {float(b)!r}\n" for a, b in bounds)
        else:
            parts.append(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\n"
                         f"ITEM: BOX BOUNDS xy xz yz {flags}\n")
            parts.extend(f"{float(a)!r} {float(b)!r} {float(t)!r}\n"
                         for (a, b), t in zip(bounds, tilt, strict=True))
        parts.append(f"ITEM: ATOMS {' '.join(columns)}\n")
        for row in order:
            parts.append(" ".join(f"{int(values[c][row])}" if c in ("id", "type")
                                  else f"{values[c][row]:.{digits}g}" for c in columns)
                         + "\n")
    return "".join(parts)


def shaken(seed: int) -> br.Packing:
    return br.simulate(n=60, amplitude=0.1, cycles=3, seed=seed,
                       settings=br.ShakeSettings(box=(4.0, 4.0)))


BOUNDS = ((-2.0, 2.0), (-2.0, 2.0), (0.0, 10.0))
ORIGIN = np.array([-2.0, -2.0, 0.0])  # the lower corner of BOUNDS


def write_two_frames(path: Path) -> None:
    """The committed two-frame dump (see the module docstring)."""
    frames = []
    for step, seed in ((1000, 2), (2000, 1)):
        packing = shaken(seed)
        frames.append((step, packing.centres + ORIGIN, packing.radii))
    text = dump_text(frames, BOUNDS, columns=("id", "type", "xs", "ys", "zs", "radius", "vx"),
                     seed=7, digits=10)
    with gzip.GzipFile(path, "wb", mtime=0) as handle:
        handle.write(text.encode())


def read_by_hand(path: Path) -> list[br.Packing]:
    """Every frame of a gzipped dump in scaled coordinates, one line at a time: the grains
    read by hand into Packings with the dump's box and the floor at z = 0."""
    with gzip.open(path, "rt") as handle:
        lines = handle.read().splitlines()
    packings, k = [], 0
    while k < len(lines):
        assert lines[k] == "ITEM: TIMESTEP" and lines[k + 4].startswith("ITEM: BOX BOUNDS pp pp")
        n = int(lines[k + 3])
        (xlo, xhi), (ylo, yhi), (zlo, zhi) = (map(float, lines[k + 5 + i].split())
                                              for i in range(3))
        names = lines[k + 8].split()[2:]
        rows = sorted((dict(zip(names, map(float, line.split()), strict=True))
                       for line in lines[k + 9:k + 9 + n]), key=lambda row: row["id"])
        centres = [[row["xs"] * (xhi - xlo), row["ys"] * (yhi - ylo),
                    zlo + row["zs"] * (zhi - zlo)] for row in rows]
        packings.append(br.Packing(centres, [row["radius"] for row in rows],
                                   box=(xhi - xlo, yhi - ylo), floor=0.0))
        k += 9 + n
    return packings


def assert_same_bridges(table: br.BridgeTable, expected: br.BridgeTable) -> None:
    assert len(table) == len(expected) > 0
    for name in expected.columns:
        if name in FLOAT_COLUMNS:
            np.testing.assert_allclose(table[name], expected[name], rtol=1e-9, atol=1e-12)
        else:
            assert list(table[name]) == list(expected[name]), name


def write(path: Path, text: str) -> Path:
    if path.name.endswith(".gz"):
        with gzip.open(path, "wt") as handle:
            handle.write(text)
    else:
        path.write_text(text)
    return path


@pytest.fixture(scope="module")
def packing():
    return shaken(1)


@pytest.fixture
def grains(packing):
    """The simulated packing as a dump has it: the same grains, none fixed."""
    return br.Packing(packing.centres, packing.radii, box=packing.box, floor=packing.floor)


# ------------------------------------------------------------------------- done when
def test_the_committed_dump_is_what_the_generator_writes(tmp_path):
    write_two_frames(tmp_path / "again.dump.gz")
    with gzip.open(TWO_FRAMES, "rt") as committed, gzip.open(tmp_path / "again.dump.gz",
                                                              "rt") as again:
        assert committed.read() == again.read()


@pytest.mark.parametrize("frame", [None, 0, 1, -2])
def test_a_gzipped_two_frame_scaled_dump_gives_the_bridges_of_its_grains(frame):
    by_hand = read_by_hand(TWO_FRAMES)
    options = {} if frame is None else {"frame": frame}
    packing = br.load(TWO_FRAMES, **options)
    expected = by_hand[-1 if frame is None else frame]
    assert packing.box == expected.box == (4.0, 4.0) and packing.floor == 0.0
    np.testing.assert_allclose(packing.centres, expected.centres, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(packing.radii, expected.radii)
    assert_same_bridges(br.find_bridges(packing, tol=TOL).table(),
                        br.find_bridges(expected, tol=TOL).table())


@pytest.mark.parametrize("frame", [None, "0"])
def test_bridges_analyse_on_the_dump_writes_the_same_bridges(tmp_path, frame):
    output = tmp_path / "bridges.csv"
    extra = [] if frame is None else ["--frame", frame]
    result = run_cli("analyse", TWO_FRAMES, "--tol", TOL, "-o", output, *extra, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    step = 2000 if frame is None else 1000
    assert f"frame {1 if frame is None else 0} (timestep {step}) of a LAMMPS dump" in (
        result.stdout)
    expected = read_by_hand(TWO_FRAMES)[-1 if frame is None else 0]
    assert_same_bridges(br.read_table(output), br.find_bridges(expected, tol=TOL).table())


def test_the_committed_lammps_pour_reads_as_its_rows_say():
    packing = br.load(LAMMPS_POUR)
    with gzip.open(LAMMPS_POUR, "rt") as handle:
        lines = handle.read().splitlines()
    rows = np.array([line.split() for line in lines[9:]], dtype=float)
    rows = rows[np.argsort(rows[:, 0])]
    assert len(packing) == 199 == int(lines[3])
    assert packing.box == (7.0, 7.0) and packing.floor == 0.0  # boundary p p fm, zlo = 0
    # columns id type xu yu zu x y z radius ...: the wrapped x y z, shifted by the origin
    np.testing.assert_allclose(packing.centres, rows[:, 5:8] + [3.5, 3.5, 0.0], atol=1e-12)
    np.testing.assert_array_equal(packing.radii, rows[:, 8])
    bridges = br.find_bridges(packing, tol=0.01)
    summary = bridges.summary()
    assert summary["unsupported grains"] == 0 and summary["bridges"] > 10


def test_unwrapped_coordinates_give_the_same_packing(tmp_path):
    # the same frame with the x y z columns dropped: xu yu zu are used, and wrapped
    with gzip.open(LAMMPS_POUR, "rt") as handle:
        lines = handle.read().splitlines()
    kept = [0, 1, 2, 3, 4, 8, 9, 10, 11]
    lines[8] = "ITEM: ATOMS " + " ".join(np.array(lines[8].split()[2:])[kept])
    lines[9:] = [" ".join(np.array(line.split())[kept]) for line in lines[9:]]
    unwrapped = write(tmp_path / "unwrapped.lammpstrj", "\n".join(lines) + "\n")
    # LAMMPS writes 6 significant digits: xu of a grain that left the box once is rounded
    # at another place than its x
    np.testing.assert_allclose(br.load(unwrapped).centres, br.load(LAMMPS_POUR).centres,
                               rtol=0, atol=5e-6)


@pytest.mark.slow
def test_a_real_lammps_pour(tmp_path):
    lmp = shutil.which("lmp") or shutil.which("lmp_serial")
    if lmp is None:
        pytest.skip("LAMMPS (lmp or lmp_serial, Debian's lammps package) is not installed")
    dump = tmp_path / "pour.dump"
    subprocess.run([lmp, "-in", str(DECK), "-var", "dump", str(dump), "-log", "none",
                    "-screen", "none"], check=True, cwd=tmp_path, timeout=600)
    frames = br.load(dump, frame="all")
    assert len(frames) == 4 and len(frames[0]) == 0  # the pour starts from an empty box
    packing = frames[-1]
    assert packing == br.load(dump) == br.read_lammps_dump(dump, frame=3)
    assert 150 <= len(packing) <= 200 and packing.box == (7.0, 7.0) and packing.floor == 0.0
    assert 0.45 <= packing.radii.min() and packing.radii.max() <= 0.55
    assert br.overlaps(packing).max_depth < 0.02  # settled under a stiff enough contact
    summary = br.find_bridges(packing, tol=0.01).summary()
    assert summary["unsupported grains"] == 0 and summary["bridges"] > 10
    output = tmp_path / "bridges.csv"
    assert cli.main(["analyse", str(dump), "--tol", "0.01", "-o", str(output)]) == 0
    assert len(br.read_table(output)) == summary["bridges"]


# ---------------------------------------------------------------------- the format
@pytest.mark.parametrize("names", [("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"),
                                   ("xsu", "ysu", "zsu")])
def test_every_kind_of_coordinates(tmp_path, grains, names):
    text = dump_text([(0, grains.centres + ORIGIN, grains.radii)], BOUNDS,
                     columns=("id", "type", *names, "radius"))
    packing = br.load(write(tmp_path / "p.dump", text))
    np.testing.assert_allclose(packing.centres, grains.centres, atol=1e-13)
    assert packing.box == grains.box and packing.floor == 0.0


def test_columns_in_any_order_with_extra_and_repeated_ones(tmp_path, grains):
    # a LIGGGHTS deck's "type type", a mass, a diameter in place of the radius
    columns = ("vz", "diameter", "z", "type", "type", "id", "mass", "y", "x", "vx")
    text = dump_text([(0, grains.centres, grains.radii)], ((0, 4), (0, 4), (0, 10)),
                     columns=columns)
    packing = br.load(write(tmp_path / "p.dump", text))
    assert packing == grains


def test_without_ids_the_file_order_is_kept(tmp_path, grains):
    text = dump_text([(0, grains.centres, grains.radii)], ((0, 4), (0, 4), (0, 10)),
                     columns=("x", "y", "z", "radius"), seed=3)
    packing = br.load(write(tmp_path / "p.dump", text))
    order = np.random.default_rng(3).permutation(len(grains))
    np.testing.assert_array_equal(packing.centres, grains.centres[order])


def test_a_dump_atom_file_needs_a_radius(tmp_path, grains):
    # dump atom: id type xs ys zs, no radius
    text = dump_text([(0, grains.centres, grains.radii)], ((0, 4), (0, 4), (0, 10)),
                     columns=("id", "type", "xs", "ys", "zs"))
    path = write(tmp_path / "atom.dump", text)
    with pytest.raises(ValueError, match=r"atom\.dump: frame 0 \(timestep 0\): no radius or "
                                         r"diameter column .* radius="):
        br.load(path)
    packing = br.load(path, radius=0.5)
    np.testing.assert_allclose(packing.centres, grains.centres, atol=1e-13)
    assert np.all(packing.radii == 0.5)
    assert np.all(br.load(path, radius={1: 0.25}).radii == 0.25)
    with pytest.raises(ValueError, match=r"no radius for the atom type 1$"):
        br.load(path, radius={2: 0.5})


def test_radius_wins_over_the_file_column(tmp_path, grains):
    text = dump_text([(0, grains.centres, grains.radii)], ((0, 4), (0, 4), (0, 10)))
    assert np.all(br.load(write(tmp_path / "p.dump", text), radius=0.49).radii == 0.49)


def test_box_origin_and_boundaries(tmp_path):
    centres = [[-1.5, 0.5, 1.5], [1.5, 0.5, 1.5]]  # touching across the x faces
    bounds = ((-2.0, 2.0), (-1.0, 3.0), (1.0, 9.0))

    def read(flags, **options):
        text = dump_text([(0, centres, 0.5)], bounds, flags=flags)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            packing = br.load(write(tmp_path / f"{flags.replace(' ', '')}.dump", text),
                              **options)
        return packing, [str(w.message) for w in caught]

    periodic, notes = read("pp pp fm")
    assert periodic.box == (4.0, 4.0) and periodic.floor == 1.0 and not notes
    np.testing.assert_allclose(periodic.centres, [[0.5, 1.5, 1.5], [3.5, 1.5, 1.5]])
    assert len(br.contacts(periodic, tol=1e-9)) == 1
    walls, notes = read("ff ff ff")
    assert walls.box is None and walls.floor == 1.0 and not notes
    np.testing.assert_array_equal(walls.centres, centres)
    assert read("ff ff ff", floor=None)[0].floor is None
    assert read("pp pp pp", floor=0.75)[0].floor == 0.75
    z_periodic, notes = read("pp pp pp")
    assert z_periodic.floor is None and not notes
    half, notes = read("pp ff fm")
    assert half.box is None and half.floor == 1.0
    assert len(notes) == 1 and "only x is periodic" in notes[0]
    shrunk, notes = read("pp pp ss")
    assert shrunk.floor is None
    assert len(notes) == 1 and "shrink-wrapped" in notes[0] and "floor=" in notes[0]


def test_a_periodic_z_is_wrapped_into_the_box(tmp_path):
    text = dump_text([(0, [[0.5, 0.5, 10.5]], 0.5)], ((0, 4), (0, 4), (0, 10)),
                     flags="pp pp pp", columns=("id", "xu", "yu", "zu", "radius"))
    assert br.load(write(tmp_path / "p.dump", text)).centres[0, 2] == pytest.approx(0.5)


def test_triclinic_boxes(tmp_path):
    centres, bounds = [[0.5, 0.5, 0.5]], ((0, 4), (0, 4), (0, 10))
    flat = write(tmp_path / "flat.dump", dump_text([(0, centres, 0.5)], bounds,
                                                   tilt=(0.0, 0.0, 0.0)))
    assert br.load(flat).box == (4.0, 4.0)
    tilted = write(tmp_path / "tilted.dump", dump_text([(0, centres, 0.5)], bounds,
                                                       tilt=(0.5, 0.0, 0.0)))
    with pytest.raises(ValueError, match=r"tilted\.dump: frame 0 \(timestep 0\): a "
                                         r"triclinic box \(xy = 0\.5, xz = 0, yz = 0\) is "
                                         r"not supported"):
        br.load(tilted)


def test_frames(tmp_path):
    frames = [(step, [[0.5, 0.5, 0.5 + k]], 0.5) for k, step in enumerate((0, 100, 200))]
    path = write(tmp_path / "three.lammpstrj.gz", dump_text(frames, ((0, 4), (0, 4),
                                                                     (0, 10))))
    heights = [p.centres[0, 2] for p in br.load(path, frame="all")]
    assert heights == [0.5, 1.5, 2.5]
    for frame, height in ((0, 0.5), (2, 2.5), (-1, 2.5), (-3, 0.5)):
        assert br.read_lammps_dump(path, frame=frame).centres[0, 2] == height
    assert br.load(path).centres[0, 2] == 2.5
    for frame in (3, -4):
        with pytest.raises(ValueError, match=rf"three\.lammpstrj\.gz: has 3 frames, no frame "
                                             rf"{frame} \(frames are 0\.\.2, or -3\.\.-1"):
            br.load(path, frame=frame)
    for frame in (1.0, "last", True):
        with pytest.raises(TypeError, match="frame must be an integer"):
            br.load(path, frame=frame)


def test_units_and_time_items_before_the_timestep(tmp_path):
    text = ("ITEM: UNITS\nsi\nITEM: TIME\n0.5\n"
            + dump_text([(7, [[0.5, 0.5, 0.5]], 0.5)], ((0, 4), (0, 4), (0, 10))))
    path = write(tmp_path / "units", text)  # no suffix: recognised by its first line
    assert len(br.load(path)) == 1
    from bridges._packing import _dump_frames

    ((_, frame),) = _dump_frames(path)
    assert frame.units == "si" and frame.timestep == 7


@pytest.mark.parametrize("name, recognised", [("pour.dump", True), ("pour.DUMP", True),
                                              ("pour.lammpstrj", True),
                                              ("pour.dump.gz", True), ("dump.pour", True),
                                              ("post.liggghts", True), ("pour.gz", True)])
def test_dumps_are_recognised_by_suffix_or_first_line(tmp_path, name, recognised):
    text = dump_text([(0, [[0.5, 0.5, 0.5]], 0.5)], ((0, 4), (0, 4), (0, 10)))
    assert len(br.load(write(tmp_path / name, text))) == 1


def test_other_files_are_not_dumps(tmp_path):
    (tmp_path / "notes.txt").write_text("x y z r\n")
    with pytest.raises(ValueError, match=r"unsupported file type '\.txt'"):
        br.load(tmp_path / "notes.txt")
    with pytest.raises(FileNotFoundError):
        br.load(tmp_path / "absent.dump")


def test_dump_options_are_refused_for_other_files(tmp_path):
    br.datasets.finney().save(tmp_path / "finney.csv")
    with pytest.raises(TypeError, match=r"frame=, floor= apply to LAMMPS dumps only, and "
                                        r".*finney\.csv is not one"):
        br.load(tmp_path / "finney.csv", frame=0, floor=None)
    text = dump_text([(0, [[0.5, 0.5, 0.5]], 0.5)], ((0, 4), (0, 4), (0, 10)))
    with pytest.raises(TypeError, match="unexpected keyword argument 'frames'"):
        br.load(write(tmp_path / "p.dump", text), frames="all")


# ---------------------------------------------------------------------- bad dumps
GOOD = dump_text([(0, [[0.5, 0.5, 0.5], [1.5, 0.5, 0.5], [2.5, 0.5, 0.5]], 0.5),
                  (10, [[0.5, 0.5, 0.5], [1.5, 0.5, 0.5], [2.5, 0.5, 0.5]], 0.5)],
                 ((0, 4), (0, 4), (0, 10)), digits=6, shuffle=False)
GOOD_LINES = GOOD.splitlines(keepends=True)  # a frame: 9 header lines and 3 rows


def _replace_row(text_lines, index, row):
    lines = list(text_lines)
    lines[index] = row
    return "".join(lines)


BAD = {
    "truncated frame": ("".join(GOOD_LINES[:-1]),
                        r"frame 1 \(timestep 10\) is truncated: NUMBER OF ATOMS is 3, the "
                        r"file ends after 2 atom rows"),
    "truncated header": ("".join(GOOD_LINES[:16]),
                         r"frame 1 \(from line 13\) is truncated: the file ends in its header"),
    "fewer rows than the count": (GOOD.replace("NUMBER OF ATOMS\n3", "NUMBER OF ATOMS\n4", 1),
                                  r"frame 0 \(timestep 0\) has 3 atom rows, NUMBER OF ATOMS "
                                  r"says 4 \(line 13 starts the next section\)"),
    "more rows than the count": (GOOD.replace("NUMBER OF ATOMS\n3", "NUMBER OF ATOMS\n2", 1),
                                 r"frame 0 \(timestep 0\) has 3 atom rows, NUMBER OF ATOMS "
                                 r"says 2"),
    "missing coordinates": (GOOD.replace("ITEM: ATOMS id type x y z radius",
                                         "ITEM: ATOMS id type x y q radius"),
                            r"frame 0 \(timestep 0\): no coordinate columns: ITEM: ATOMS "
                            r"needs x y z, xu yu zu, xs ys zs or xsu ysu zsu \(it names id "
                            r"type x y q radius\)"),
    "a value that is no number": (_replace_row(GOOD_LINES, 10, "2 1 1.5 0.5 abc 0.5\n"),
                                  r"frame 0 \(timestep 0\), line 11: z = 'abc' is not a "
                                  r"number"),
    "a short row": (_replace_row(GOOD_LINES, 10, "2 1 1.5 0.5\n"),
                    r"frame 0 \(timestep 0\), line 11: 4 values, but ITEM: ATOMS names 6 "
                    r"columns"),
    "a long row": (_replace_row(GOOD_LINES, 9, "1 1 0.5 0.5 0.5 0.5 7\n"),
                   r"frame 0 \(timestep 0\), line 10: 7 values, but ITEM: ATOMS names 6 "
                   r"columns"),
    "a repeated id": (_replace_row(GOOD_LINES, 10, GOOD_LINES[9].replace("0.5 0.5 0.5",
                                                                         "3.5 2.5 0.5", 1)),
                      r"frame 0 \(timestep 0\): atom id \d appears more than once"),
    "no count": (GOOD.replace("ITEM: NUMBER OF ATOMS\n3\n", "", 1),
                 r"frame 0 \(timestep 0\): no ITEM: NUMBER OF ATOMS in its header"),
    "a count that is no number": (GOOD.replace("NUMBER OF ATOMS\n3", "NUMBER OF ATOMS\nthree",
                                               1),
                                  r"ITEM: NUMBER OF ATOMS should be followed by one integer"),
    "no box": (GOOD.replace("ITEM: BOX BOUNDS pp pp fm\n0.0 4.0\n0.0 4.0\n0.0 10.0\n", "", 1),
               r"frame 0 \(timestep 0\): no ITEM: BOX BOUNDS in its header"),
    "a bad box": (GOOD.replace("0.0 10.0", "0.0 ten", 1),
                  r"ITEM: BOX BOUNDS should be followed by 3 lines of 2 numbers"),
    "not a dump": ("x y z r\n0 0 0 1\n", r"line 1: expected an ITEM: line .* not a LAMMPS "
                                         r"text dump"),
    "an empty file": ("", r"holds no frame"),
    "overlapping grains": (_replace_row(GOOD_LINES, 10, GOOD_LINES[9].replace("1 1", "2 1",
                                                                              1)),
                           r"frame 0 \(timestep 0\): grains 0 and 1 coincide"),
}


@pytest.mark.parametrize("problem", sorted(BAD))
def test_a_bad_dump_gives_one_clear_line(tmp_path, problem):
    text, message = BAD[problem]
    path = write(tmp_path / "bad.dump", text)
    with pytest.raises(ValueError, match=message) as caught:
        br.load(path, frame=-1 if "frame 1" in message else 0)
    assert str(caught.value).startswith(f"{path}: ") and "\n" not in str(caught.value)


def test_a_corrupt_gzip_stream(tmp_path):
    path = tmp_path / "bad.dump.gz"
    path.write_bytes(gzip.compress(GOOD.encode())[:-30])
    with pytest.raises(ValueError, match=r"bad\.dump\.gz: cannot be read \(EOFError"):
        br.load(path)


def test_bad_options(tmp_path):
    path = write(tmp_path / "p.dump", GOOD)
    with pytest.raises(ValueError, match="radius must be positive"):
        br.load(path, radius=-1.0)
    with pytest.raises(ValueError, match="floor must be 'auto', a number or None"):
        br.load(path, floor="wall")


# ---------------------------------------------------------------------------- the CLI
def test_cli_info_on_a_dump_with_options(tmp_path, capsys):
    path = write(tmp_path / "atom.dump", GOOD.replace(" radius", "").replace(" 0.5\n", "\n"))
    assert cli.main(["info", str(path), "--radius", "0.5", "--frame", "0", "--floor",
                     "none"]) == 0
    out = capsys.readouterr().out
    assert "grains         3" in out and "floor          none" in out
    assert "dump           frame 0 (timestep 0) of a LAMMPS dump" in out


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = write(tmp_path / "bad.dump", BAD["truncated frame"][0])
    assert cli.main(["analyse", str(bad), "--tol", "0.01"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is truncated" in err and str(bad) in err
    good = write(tmp_path / "good.dump", GOOD)
    assert cli.main(["analyse", str(good), "--tol", "0.01", "--frame", "all"]) == 2
    assert "--frame all gives one packing per frame" in capsys.readouterr().err
    br.datasets.finney().save(tmp_path / "finney.csv")
    assert cli.main(["info", str(tmp_path / "finney.csv"), "--floor", "0"]) == 2
    assert "--floor: for LAMMPS dumps only" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["info", str(good), "--frame", "last"])
    assert "expected a frame index or 'all'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["info", str(good), "--radius", "1:x"])
    assert "radii by atom type (1:0.5,2:0.75)" in capsys.readouterr().err


@pytest.mark.slow  # two reports of the dump, one bootstrapped over its frames
def test_cli_report_takes_every_frame_as_a_configuration(tmp_path, capsys):
    output = tmp_path / "report.html"
    assert cli.main(["report", str(TWO_FRAMES), "--tol", str(TOL), "--frame", "all", "--boot",
                     "20", "-o", str(output)]) == 0
    assert "1 file(s) (2 configurations)" in capsys.readouterr().out
    page = output.read_text()
    assert "Bridges in 2 packing(s)" in page
    assert "LAMMPS dump, frame 0 (timestep 1000)" in page
    assert "LAMMPS dump, frame 1 (timestep 2000)" in page
    assert "bootstrap over the 2 configurations of 1 file(s)" in page
    assert "in mean grain diameters d" in page
    from bridges.reports import packing_report

    report = packing_report([TWO_FRAMES], tmp_path / "last.html", tol=TOL, n_boot=20)
    assert report.files == report.configurations == 1


if __name__ == "__main__":
    write_two_frames(TWO_FRAMES)
    print(f"wrote {TWO_FRAMES}")
