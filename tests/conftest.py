"""Shared test helpers."""

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def read_only(array: np.ndarray) -> np.ndarray:
    """A copy that raises on any in-place write, to prove a function never mutates its inputs."""
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out
