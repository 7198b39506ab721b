"""Shared test helpers.

The suite tests the numpy reference unless ``AUV_FORMATION_BACKEND`` says otherwise: CI runs it
as is, then runs the API and determinism modules again with ``AUV_FORMATION_BACKEND=numba``
(.ci/run); tests/kernels/ compare the two backends directly.
"""

import os
import signal

import numpy as np
import pytest

os.environ.setdefault("AUV_FORMATION_BACKEND", "numpy")


KERNELS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "kernels")


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (see pyproject's addopts), tests/kernels/ runs on one worker: on a
    fresh clone its numba kernels compile there once rather than on each worker."""
    for item in items:
        if str(item.path).startswith(KERNELS + os.sep):
            item.add_marker(pytest.mark.xdist_group("numba_kernels"))


@pytest.fixture(autouse=True)
def _sigint_handler_left_as_found():
    """Every test leaves the process's Ctrl-C handler as it found it: a handler changed here
    would be every later test's, and an ignored SIGINT is inherited by every process started
    after it. Whatever the suite started with is kept (a background job of a non-interactive
    shell starts with SIGINT ignored, and Python keeps it so); only a change is an error."""
    before = signal.getsignal(signal.SIGINT)
    yield
    after = signal.getsignal(signal.SIGINT)
    if after != before:
        signal.signal(signal.SIGINT, before)  # so the tests after this one run as they would
        pytest.fail(f"the test left the SIGINT handler changed: {before!r} -> {after!r}",
                    pytrace=False)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def read_only(array: np.ndarray) -> np.ndarray:
    """A copy that raises on any in-place write, to prove a function never mutates its inputs."""
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out
