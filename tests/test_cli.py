import subprocess
import sys

import numpy as np
from scenes import Scene, ring, zigzag_chain

import bridges as br
from bridges.cli import main
from bridges.paths import DATA


def test_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exit_:
        assert exit_.code == 0
    assert capsys.readouterr().out.strip() == f"bridges {br.__version__}"


def test_info_on_finney(capsys):
    assert main(["info", str(DATA / "finney176.csv"), "--tol", "0.02", "--margin", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "grains         176" in out
    assert "mean 5.034 at tol 0.02" in out
    assert "box            none" in out


def test_info_on_periodic_npz_with_floor(tmp_path, capsys):
    axis = np.arange(8) + 0.5
    centres = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    br.Packing(centres, 0.5, box=(8, 8), floor=0.0).save(tmp_path / "cubic.npz")
    assert main(["info", str(tmp_path / "cubic.npz"), "--margin", "1"]) == 0
    out = capsys.readouterr().out
    assert "phi            0.5236" in out
    assert "overlaps       0 pairs, 0 into the floor" in out


def test_bad_file_gives_an_error_message_and_status_2(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text("x,y,z,r\n0,0,nan,1\n")
    assert main(["info", str(path)]) == 2
    assert "NaN or inf" in capsys.readouterr().err


def test_console_script_runs():
    result = subprocess.run([sys.executable, "-m", "bridges.cli", "--version"],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0 and result.stdout.startswith("bridges ")


def test_analyse_writes_the_table_of_the_library(tmp_path, capsys):
    scene = Scene()
    zigzag_chain(scene, 4)
    ring(scene, 3, centre=(10.0, 3.0))
    packing = scene.packing(box=(20.0, 20.0))
    packing.save(tmp_path / "scene.npz")
    out_csv = tmp_path / "bridges.csv"
    assert main(["analyse", str(tmp_path / "scene.npz"), "--tol", "1e-6", "-o",
                 str(out_csv)]) == 0
    out = capsys.readouterr().out
    assert "linear bridges               1" in out
    assert "complex bridges              1" in out
    table = br.read_table(out_csv)
    expected = br.find_bridges(packing, tol=1e-6).table()
    for name in expected.columns:
        np.testing.assert_array_equal(table[name], expected[name])


def test_analyse_measured_centres_without_output(capsys):
    assert main(["analyse", str(DATA / "finney176.csv"), "--tol", "0.02",
                 "--rule", "lowest-separation"]) == 0
    assert "grains                       176" in capsys.readouterr().out


def test_analyse_requires_a_tolerance(capsys):
    try:
        main(["analyse", str(DATA / "finney176.csv")])
    except SystemExit as exit_:
        assert exit_.code == 2
    assert "--tol" in capsys.readouterr().err
