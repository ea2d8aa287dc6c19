import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import bridges as br

# CI runs derandomized so that a submission's result does not depend on the draw; local runs
# keep exploring new examples.
settings.register_profile("ci", deadline=None, derandomize=True, max_examples=60,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, max_examples=60,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else "dev")


@pytest.fixture
def finney():
    return br.datasets.finney()


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
