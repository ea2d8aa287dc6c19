import os

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import bridges as br
from bridges._io import atomic_write


def _packing(rng, box, floor, fixed):
    # a jittered lattice of spacing 1.6: random floats, no grain deeper in another than
    # Packing allows (diameters up to 1.4)
    n = 17
    grid = np.stack(np.meshgrid(np.arange(3), np.arange(3), np.arange(2), indexing="ij"), -1)
    centres = 1.6 * grid.reshape(-1, 3)[:n] + rng.uniform(-0.05, 0.05, (n, 3)) + [0, 0, 0.8]
    radii = rng.uniform(0.3, 0.7, n)
    return br.Packing(centres, radii, box=box, floor=floor,
                      fixed=(rng.random(n) < 0.3) if fixed else None)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
@pytest.mark.parametrize("box", [None, (5.0, 6.5)])
@pytest.mark.parametrize("floor", [None, 0.0, -1.25])
@pytest.mark.parametrize("fixed", [False, True])
def test_round_trip_is_lossless(tmp_path, rng, suffix, box, floor, fixed):
    p = _packing(rng, box, floor, fixed)
    path = tmp_path / f"packing{suffix}"
    p.save(path)
    q = br.load(path)
    assert q == p  # exact float64 equality, box, floor and fixed included
    assert q.box == box and q.floor == floor


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_round_trip_of_empty_packing(tmp_path, suffix):
    p = br.Packing(np.empty((0, 3)), np.empty(0), box=(3, 3))
    p.save(tmp_path / f"empty{suffix}")
    assert br.load(tmp_path / f"empty{suffix}") == p


def test_finney_csv_without_header_reads_as_x_y_z_r(finney):
    assert len(finney) == 176
    np.testing.assert_array_equal(finney.radii, 1.0)
    assert finney.box is None and finney.floor is None


def test_csv_with_named_columns_in_any_order(tmp_path):
    path = tmp_path / "named.csv"
    path.write_text("# measured\nid diameter z y x\n0 2.0 3 2 1\n1 1.0 6 5 4\n")
    p = br.load(path)
    np.testing.assert_array_equal(p.centres, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_array_equal(p.radii, [1.0, 0.5])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("x,y,z\n1,2,3\n", "radius"),
        ("x,y,r\n1,2,3\n", "columns x, y, z are required"),
        ("x,y,z,r\n1,2,3\n", "rows have 3 columns, header names 4"),
        ("x,y,z,r\n1,2,3,1\n1,2,3\n", "cannot read the data rows"),
        ("x,y,z,r\n1,2,3,abc\n", "cannot read the data rows"),
        ("x,y,z,r\n1,2,nan,1\n", "NaN or inf"),
        ("x,y,z,r\n1,2,3,-1\n", "radii must be positive"),
        ("# bridges: box=5 floor=none\nx,y,z,r\n1,2,3,1\n", "box must be"),
        ("# bridges: box=5,5 floor=low\nx,y,z,r\n1,2,3,1\n", "floor"),
        ("# only a comment\n", "no header and no data"),
    ],
)
def test_bad_csv_raises_naming_file_and_problem(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        br.load(path)
    assert "bad.csv" in str(info.value)


def test_npz_with_object_array_is_refused_not_unpickled(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(path, centres=np.array([object()], dtype=object), radii=np.ones(1))
    with pytest.raises(ValueError, match="unreadable array"):
        br.load(path)


def test_npz_missing_fields_and_garbage(tmp_path):
    np.savez(tmp_path / "partial.npz", centres=np.zeros((1, 3)))
    with pytest.raises(ValueError, match=r"missing arrays \['radii'\]"):
        br.load(tmp_path / "partial.npz")
    (tmp_path / "garbage.npz").write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match=r"not a readable \.npz"):
        br.load(tmp_path / "garbage.npz")


def test_unknown_suffix_and_missing_file(tmp_path):
    p = br.Packing(np.zeros((1, 3)), 1.0)
    with pytest.raises(ValueError, match="unsupported file type"):
        p.save(tmp_path / "packing.txt")
    with pytest.raises(ValueError, match="unsupported file type"):
        br.load(tmp_path / "packing.json")
    with pytest.raises(FileNotFoundError):
        br.load(tmp_path / "absent.csv")


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_failed_write_leaves_no_file_and_keeps_the_old_one(tmp_path, monkeypatch, suffix):
    path = tmp_path / f"packing{suffix}"
    old = br.Packing(np.zeros((1, 3)), 1.0)
    old.save(path)
    before = path.read_bytes()

    def explode(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", explode)
    with pytest.raises(OSError, match="disk full"):
        br.Packing(np.ones((4, 3)), 2.0, max_overlap=None).save(path)
    assert path.read_bytes() == before
    assert sorted(f.name for f in tmp_path.iterdir()) == [path.name]


def test_atomic_write_removes_the_temporary_file_on_error(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError), atomic_write(target, "w") as handle:
        handle.write("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_written_file_has_ordinary_permissions(tmp_path):
    path = tmp_path / "p.npz"
    br.Packing(np.zeros((1, 3)), 1.0).save(path)
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask


def test_npy_is_not_an_npz(tmp_path):
    path = tmp_path / "array.npz"
    with open(path, "wb") as handle:
        np.save(handle, np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"not an \.npz archive"):
        br.load(path)


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@given(
    centres=st.lists(st.tuples(finite, finite, finite), max_size=8),
    radius=st.floats(min_value=5e-324, max_value=1e300),
    floor=st.none() | finite,
)
def test_csv_and_npz_round_trips_keep_every_float64_bit(tmp_path_factory, centres, radius,
                                                        floor):
    # Subnormal and huge values, negative zero: 17 significant digits restore them all.
    p = br.Packing(np.array(centres, dtype=float).reshape(-1, 3), radius, floor=floor,
                   max_overlap=None)
    directory = tmp_path_factory.mktemp("round_trip")
    for suffix in (".csv", ".npz"):
        p.save(directory / f"p{suffix}")
        q = br.load(directory / f"p{suffix}", deep_overlaps="allow")
        assert q == p
        np.testing.assert_array_equal(np.signbit(q.centres), np.signbit(p.centres))


def test_whitespace_separated_csv_with_comments(tmp_path):
    path = tmp_path / "plain.csv"
    path.write_text("# from a tracking code\n\n1.0 2.0 3.0 0.5\n# interleaved comment\n4 5 6 0.5\n")
    p = br.load(path)
    np.testing.assert_array_equal(p.centres, [[1, 2, 3], [4, 5, 6]])


def test_save_figure_is_atomic_and_creates_the_directory(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots()
    axes.plot([0, 1], [1, 0])
    path = br.save_figure(figure, tmp_path / "new" / "line.png", dpi=50)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="needs a suffix"):
        br.save_figure(figure, tmp_path / "line")
    with pytest.raises(ValueError):  # matplotlib refuses an unknown format: no file left
        br.save_figure(figure, tmp_path / "new" / "line.unknownformat")
    assert sorted(f.name for f in (tmp_path / "new").iterdir()) == ["line.png"]
    plt.close(figure)
