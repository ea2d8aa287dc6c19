import os
from pathlib import Path

# Before numba is imported (by bridges): compiled kernels go to the project's cache, as under
# make, and not into bridges/__pycache__ of whatever checkout a bare `pytest` runs in.
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path(__file__).resolve().parent.parent
                                             / ".numba_cache"))
# Before the OpenMP runtime starts: its threads sleep between parallel regions instead of
# spinning. Spinning, they take the core the working thread needs on a loaded machine, and the
# domain-decomposed shaking cycle (a parallel region per phase) ran a hundred times slower
# after any other kernel had started the threads. Results do not depend on it.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import bridges as br

# Session fixtures of rendered and segmented scans, and the engines (compiled, uncompiled, the
# references in the kernels' place), shared by the tests that need them.
pytest_plugins = ["segmentation_fixtures", "engines"]

# CI runs derandomized so that a submission's result does not depend on the draw; local runs
# keep exploring new examples.
settings.register_profile("ci", deadline=None, derandomize=True, max_examples=60,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, max_examples=60,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture(autouse=True)
def archive_grows(monkeypatch):
    """Every test starts in the default archive mode, whatever the shell exported
    (``make ... ARCHIVE=as-is`` exports BRIDGES_ARCHIVE); a test sets its own."""
    monkeypatch.delenv("BRIDGES_ARCHIVE", raising=False)


@pytest.fixture
def finney():
    return br.datasets.finney()


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session", autouse=True)
def warm_kernels():
    """Load (or compile) every numba kernel once, before the first test: a test's duration is
    then its own work, and a kernel that fails to compile fails here, once. The same as
    ``bridges warm``, the domain-decomposed cycle included, or a child process (the CLI
    tests) would announce its compilation."""
    from bridges.warm import compile_kernels

    compile_kernels(log=None)

