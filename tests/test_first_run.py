"""First run: a light ``import bridges``, a notice when numba kernels compile, and
``bridges warm``, which compiles them ahead."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from bridges import cli
from bridges._descriptors import AXES
from bridges._supports import RULES

ROOT = Path(__file__).resolve().parent.parent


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


@pytest.mark.slow  # compiles a kernel into a fresh cache in two child interpreters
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
            implementation("numba", tiny_kernels).double(1)
    """
    cache = str(tmp_path / "cache")
    first = _python(code, NUMBA_CACHE_DIR=cache).stderr
    second = _python(code, NUMBA_CACHE_DIR=cache).stderr
    assert first.count("compiling numba kernels") == 1
    assert "compiling" not in second


# The numba dispatchers of the kernel modules named, and how many of their signatures missed
# the on-disk cache (each a compilation) in this process.
_MISSES = textwrap.dedent("""
    import importlib
    def misses(*modules):
        total = 0
        for name in modules:
            for obj in vars(importlib.import_module(name)).values():
                if hasattr(obj, "py_func") and hasattr(obj, "stats"):
                    total += sum(obj.stats.cache_misses.values())
        return total
""")


@pytest.mark.slow  # compiles the bridge kernels into an empty cache
def test_warm_compiles_what_analyse_then_runs(tmp_path):
    cache = str(tmp_path / "cache")
    warmed = subprocess.run([sys.executable, "-m", "bridges.cli", "warm", "bridges"],
                            capture_output=True, text=True, check=True,
                            env={**os.environ, "NUMBA_CACHE_DIR": cache})
    assert "warming the kernels of bridge finding" in warmed.stderr
    assert "compiling numba kernels" not in warmed.stderr  # its own line instead
    analysed = _python(_MISSES + textwrap.dedent(f"""
        from bridges import cli
        cli.main(["analyse", {str(ROOT / "bridges" / "data" / "finney176.csv")!r}, "--tol", "0.01"])
        print("misses", misses("bridges._bridge_kernels"))
    """), NUMBA_CACHE_DIR=cache)
    assert "compiling" not in analysed.stderr
    assert analysed.stdout.split()[-2:] == ["misses", "0"]


def test_warm_refuses_an_unknown_family():
    done = subprocess.run([sys.executable, "-m", "bridges.cli", "warm", "bridges", "gpu"],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "unknown kernel families ['gpu']" in done.stderr


@pytest.mark.slow
def test_warm_leaves_no_kernel_to_compile(tmp_path):
    """Every kernel of every module that defines one has a cache entry after ``bridges
    warm``, and the commands' own calls find theirs."""
    cache = str(tmp_path / "cache")
    subprocess.run([sys.executable, "-m", "bridges.warm"], capture_output=True, check=True,
                   env={**os.environ, "NUMBA_CACHE_DIR": cache})
    modules = sorted(".".join(path.relative_to(ROOT).with_suffix("").parts)
                     for path in (ROOT / "bridges").rglob("*.py")
                     if "@njit" in path.read_text() or "numba.njit" in path.read_text())
    assert len(modules) >= 4
    checked = _python(_MISSES + textwrap.dedent(f"""
        import importlib
        from bridges._engine import _will_compile
        uncached = [f"{{name}}.{{key}}" for name in {modules!r}
                    for key, obj in vars(importlib.import_module(name)).items()
                    if hasattr(obj, "_cache") and _will_compile(obj)]
        from bridges import warm
        warm.compile_kernels(log=None)
        print(uncached, misses(*{modules!r}))
    """), NUMBA_CACHE_DIR=cache)
    assert checked.stdout.split() == ["[]", "0"]
