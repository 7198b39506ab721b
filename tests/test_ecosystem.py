"""Fit with PettingZoo and SB3: versioned environment modules, max_cycles, clear errors before
reset, reset infos shaped like step infos, strict action dicts, VecEnv frames."""

import numpy as np
import pytest
from pettingzoo.test import max_cycles_test

import auv_formation_env as afe
from auv_formation_env import envs


@pytest.mark.parametrize("name", list(envs.ENVIRONMENTS))
def test_every_preset_is_a_versioned_module_that_passes_max_cycles_test(name):
    module = getattr(envs, name)
    max_cycles_test(module)
    assert module.parallel_env().metadata["name"] == f"auv_formation_{name}"


def test_metadata_names_differ_between_presets():
    names = {getattr(envs, n).parallel_env().metadata["name"] for n in envs.ENVIRONMENTS}
    assert len(names) == len(envs.ENVIRONMENTS)


@pytest.mark.parametrize("call", ["state", "render", "episode_conditions", "slot_senders"])
def test_reading_before_reset_is_a_clear_error(call):
    env = afe.parallel_env("paper-homogeneous", render_mode="rgb_array")
    with pytest.raises(RuntimeError, match=r"called before reset\(\)"):
        getattr(env, call)()


def test_reset_infos_have_the_step_infos_keys():
    env = afe.parallel_env("paper-homogeneous")
    _, reset_infos = env.reset(seed=0)
    _, _, _, _, step_infos = env.step({a: np.zeros(3) for a in env.agents})
    for agent in env.possible_agents:
        assert set(reset_infos[agent]) == set(step_infos[agent])


@pytest.mark.parametrize("actions, fragment", [
    ({"follower_9": np.zeros(3)}, "unknown agent 'follower_9'; allowed: follower_0"),
    (np.zeros((4, 3)), "actions: got ndarray; allowed: a dict"),
    ({f"follower_{i}": np.array([1j, 0, 0]) for i in range(4)}, "allowed: 3 real numbers"),
    ({f"follower_{i}": np.zeros(2) for i in range(4)}, "allowed: 3 real numbers"),
])
def test_bad_action_dicts_are_refused_naming_what_was_passed(actions, fragment):
    env = afe.parallel_env("paper-homogeneous")
    env.reset(seed=0)
    if isinstance(actions, dict) and "follower_9" in actions:
        actions = {**{a: np.zeros(3) for a in env.agents}, **actions}
    with pytest.raises(ValueError, match=fragment):
        env.step(actions)


def test_the_vector_module_is_an_attribute_of_the_package():
    pytest.importorskip("stable_baselines3", reason="the VecEnv is SB3's (the train extra)")
    assert afe.vector.make_vec_env is not None


def test_vec_env_frames_for_sb3_render():
    pytest.importorskip("stable_baselines3")
    venv = afe.vector.make_vec_env("paper-homogeneous", n_envs=2, seed=0,
                                   render_mode="rgb_array")
    venv.reset()
    venv.step(np.zeros((8, 3)))
    images = venv.get_images()
    assert len(images) == 2 and images[0].ndim == 3 and images[0].shape[2] == 3  # per world
    assert images[0].std() > 0
    height, width, _ = images[0].shape
    assert venv.render().shape == (2 * height, width, 3)  # SB3 tiles them: one tile a world


def test_infos_have_one_schema_of_numbers_from_reset_to_the_last_step():
    env = afe.parallel_env("paper-homogeneous", duration=0.5)
    _, infos = env.reset(seed=0)
    keys = set(infos["follower_0"])
    while env.agents:
        _, _, _, _, infos = env.step({a: np.zeros(3) for a in env.agents})
        assert set(infos["follower_0"]) == keys
    for value in infos["follower_0"].values():
        assert np.asarray(value).dtype.kind in "biuf"
