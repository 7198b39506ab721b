"""Shared test helpers.

The suite tests the numpy reference unless ``AUV_FORMATION_BACKEND`` says otherwise: CI runs it
as is, then runs the API and determinism modules again with ``AUV_FORMATION_BACKEND=numba``
(.ci/run); tests/kernels/ compare the two backends directly.
"""

import os

import numpy as np
import pytest

os.environ.setdefault("AUV_FORMATION_BACKEND", "numpy")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def read_only(array: np.ndarray) -> np.ndarray:
    """A copy that raises on any in-place write, to prove a function never mutates its inputs."""
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out
