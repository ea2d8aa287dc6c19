import os
import subprocess
import sys

from bridges import paths


def test_paths_are_absolute_and_rooted_at_the_checkout():
    for path in (paths.ROOT, paths.BUILD, paths.CACHE, paths.FIGURES, paths.REPORTS, paths.DATA):
        assert path.is_absolute()
    assert (paths.DATA / "finney176.csv").is_file()
    assert paths.FIGURES.parent == paths.ROOT


def test_bridges_root_overrides_the_output_root(tmp_path):
    code = "from bridges import paths; print(paths.FIGURES)"
    env = dict(os.environ, BRIDGES_ROOT=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == str(tmp_path.resolve() / "figures")
