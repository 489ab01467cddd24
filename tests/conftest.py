"""Fixtures. Helpers shared by several test modules live in helpers.py, the slow obvious
references in naive.py."""
import os

import numpy as np
import pytest

# Imported by name from here by tests written before helpers.py; new tests import from helpers.
from helpers import smooth_noise, texture, write_mp4, write_png  # noqa: F401


def pytest_configure(config):
    if os.environ.get("PYTEST_XDIST_WORKER"):
        # two workers of two numba threads each on two cores: threads waiting for a parallel
        # kernel's next launch sleep instead of spinning on a core the other worker needs
        os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
