"""First run: a light ``import bridges`` and a notice when numba kernels compile."""

import os
import subprocess
import sys
import textwrap

from bridges import cli
from bridges._descriptors import AXES
from bridges._supports import RULES


def _python(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, check=True, env={**os.environ, **env})


def test_import_and_cli_leave_heavy_modules_unloaded():
    out = _python("""
        import sys
        import bridges, bridges.cli
        bridges.__version__
        print(sorted(m for m in ("skimage", "scipy.optimize", "scipy.ndimage", "numba")
                     if m in sys.modules))
    """).stdout
    assert out.split() == ["[]"]


def test_public_names_load_on_first_use():
    out = _python("""
        import sys
        import bridges
        before = "scipy.optimize" in sys.modules
        bridges.fits.exponential([2, 3])
        print(before, "scipy.optimize" in sys.modules, "fits" in vars(bridges))
    """).stdout
    assert out.split() == ["False", "True", "True"]


def test_cli_choices_are_the_library_names():
    assert cli.RULE_NAMES == tuple(sorted(RULES))
    assert cli.AXIS_NAMES == tuple(sorted(AXES))


def test_compilation_is_announced_once_and_not_when_cached(tmp_path):
    (tmp_path / "tiny_kernels.py").write_text(textwrap.dedent("""
        from numba import njit

        @njit(cache=True)
        def double(x):
            return 2 * x
    """))
    code = f"""
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        import tiny_kernels
        from bridges._engine import implementation
        for _ in range(2):
            implementation("numba", tiny_kernels, None).double(1)
    """
    cache = str(tmp_path / "cache")
    first = _python(code, NUMBA_CACHE_DIR=cache).stderr
    second = _python(code, NUMBA_CACHE_DIR=cache).stderr
    assert first.count("compiling numba kernels") == 1
    assert "compiling" not in second
