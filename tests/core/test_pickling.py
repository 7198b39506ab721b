"""Environments pickle and deep-copy on both backends (kernels re-bound on load, core/pickling):
a copy taken mid-episode plays on, bit for bit, what the original plays, over an episode end and
its reset; in this process (pickle, deepcopy) and in another (spawn), and the copy's steps leave
the original untouched."""

import copy
import multiprocessing as mp
import pickle

import numpy as np
import pytest

import auv_formation_env as afe

SHORT = {"duration": 2.0}  # 40 steps an episode
CASES = [("paper-homogeneous", "numpy"), ("paper-homogeneous", "numba"),
         ("paper-remus", "numba"), ("paper-random-delay", "numba")]


def actions(steps: int = 50) -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, (steps, 4, 3))


def play(env, acts) -> dict:
    """Every observation, reward and info number of ``acts`` (resetting at episode ends)."""
    obs, rewards, infos = [], [], []
    for a in acts:
        o, r, term, trunc, info = env.step(dict(zip(env.agents, a, strict=True)))
        obs.append(np.stack([o[k] for k in env.possible_agents]))
        rewards.append([r[k] for k in env.possible_agents])
        infos.append([sorted(info[k].items()) for k in env.possible_agents])
        if term[env.possible_agents[0]] or trunc[env.possible_agents[0]]:
            o, _ = env.reset()
            obs.append(np.stack([o[k] for k in env.possible_agents]))
    return {"obs": np.stack(obs), "rewards": np.array(rewards), "infos": infos}


def started(scenario: str, backend: str):
    env = afe.parallel_env(scenario, backend=backend, **SHORT)
    env.reset(seed=3)
    play(env, actions(7))  # mid-episode
    return env


def assert_same(a: dict, b: dict) -> None:
    np.testing.assert_array_equal(a["obs"], b["obs"])
    np.testing.assert_array_equal(a["rewards"], b["rewards"])
    assert a["infos"] == b["infos"]


def _play_pickled(data: bytes) -> dict:
    return play(pickle.loads(data), actions())


@pytest.mark.parametrize(("scenario", "backend"), CASES)
def test_pickle_and_deepcopy_play_on_bit_for_bit(scenario, backend):
    env = started(scenario, backend)
    loaded, copied = pickle.loads(pickle.dumps(env)), copy.deepcopy(env)
    played_by_copy = play(copied, actions())  # first: the original must not feel it
    expected = play(env, actions())
    assert expected["obs"].shape[0] == 51  # the episode ended and reset on the way
    assert_same(expected, play(loaded, actions()))
    assert_same(expected, played_by_copy)


def test_a_pickled_numba_env_plays_on_in_another_process():
    env = started("paper-homogeneous", "numba")
    data = pickle.dumps(env)
    with mp.get_context("spawn").Pool(1) as pool:
        remote = pool.apply(_play_pickled, (data,))
    assert_same(play(env, actions()), remote)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_the_vec_env_pickles_and_deep_copies(backend):
    pytest.importorskip("stable_baselines3", reason="the VecEnv is SB3's (the train extra)")
    from auv_formation_env.vector import make_vec_env

    venv = make_vec_env("paper-homogeneous", n_envs=3, seed=2, backend=backend, **SHORT)
    venv.reset()
    acts = np.random.default_rng(1).uniform(-1, 1, (45, venv.num_envs, 3))
    for a in acts[:5]:
        venv.step(a)
    copies = [pickle.loads(pickle.dumps(venv)), copy.deepcopy(venv)]
    for a in acts[5:]:
        expected = venv.step(a)
        for other in copies:
            got = other.step(a)
            np.testing.assert_array_equal(got[0], expected[0])
            np.testing.assert_array_equal(got[1], expected[1])
            np.testing.assert_array_equal(got[2], expected[2])
            assert [sorted(i) for i in got[3]] == [sorted(i) for i in expected[3]]
