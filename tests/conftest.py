"""Fixtures. Helpers shared by several test modules live in helpers.py, the slow obvious
references in naive.py."""
import numpy as np
import pytest

# Imported by name from here by tests written before helpers.py; new tests import from helpers.
from helpers import smooth_noise, texture, write_mp4, write_png  # noqa: F401


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
