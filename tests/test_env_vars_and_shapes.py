"""Environment variables and action arrays are input: checked, one-line InputError."""

from __future__ import annotations

import numpy as np
import pytest

from auv_formation_env.backend import resolve_backend, threads
from auv_formation_env.validation import InputError
from auv_formation_env.vector import AUVFormationVecEnv


@pytest.mark.parametrize(("value", "backend"), [("NUMBA", "numba"), (" numpy ", "numpy"),
                                                ("Numpy", "numpy"), ("", None)])
def test_the_backend_variable_is_read_in_any_case(monkeypatch, value, backend):
    monkeypatch.setenv("AUV_FORMATION_BACKEND", value)
    assert resolve_backend() == (backend or resolve_backend.__globals__["DEFAULT"])


@pytest.mark.parametrize("value", ["bogus", "num ba", "cuda"])
def test_an_unknown_backend_is_one_line_input_error(monkeypatch, value):
    monkeypatch.setenv("AUV_FORMATION_BACKEND", value)
    with pytest.raises(InputError, match=rf"^AUV_FORMATION_BACKEND: got {value!r}; allowed: "
                                         r"numpy, numba \(any case\)$"):
        resolve_backend()
    with pytest.raises(InputError, match=r"^backend: got 'NUMBA'; allowed: numpy, numba$"):
        resolve_backend("NUMBA")  # an argument is code, not a variable: exact names


@pytest.mark.parametrize("value", ["0", "abc", "-1", "1.5", "2000", "\u0663"])
def test_a_bad_thread_count_is_one_line_input_error(monkeypatch, value):
    monkeypatch.setenv("AUV_FORMATION_THREADS", value)
    with pytest.raises(InputError, match=r"^AUV_FORMATION_THREADS: got .*; allowed: an integer "
                                         r"in 1\.\.1024$"):
        threads()
    monkeypatch.setenv("AUV_FORMATION_THREADS", " 2 ")
    assert threads() == 2


def test_the_vec_env_refuses_actions_of_any_other_shape():
    env = AUVFormationVecEnv("paper-homogeneous", n_envs=2, seed=0, backend="numpy")
    env.reset()
    n = env.num_envs  # 2 worlds x 4 agents
    for shape in ((3, n), (n + 1, 3), (n * 3,), (n, 2)):
        with pytest.raises(InputError, match=rf"^actions: got shape \({shape[0]},"):
            env.step_async(np.zeros(shape))
    env.step_async(np.zeros((n, 3)))
    env.step_wait()


def test_get_scenario_can_override_the_name():
    from auv_formation_env.task.scenario import get_scenario

    renamed = get_scenario("paper-homogeneous", name="mine", description="my copy")
    assert renamed.name == "mine" and renamed.description == "my copy"
    assert renamed.n_followers == get_scenario("paper-homogeneous").n_followers
