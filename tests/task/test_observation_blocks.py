"""Registered observation blocks appended after the slots (task/observation_blocks.py)."""

import numpy as np
import pytest

import auv_formation_env as afe
from auv_formation_env.baselines import build_policy
from auv_formation_env.task.observation import ObservationLayout
from auv_formation_env.task.scenario import get_scenario, load_toml, save_toml


def rollout(backend, blocks, steps=30, policy="predictor"):
    env = afe.parallel_env("paper-homogeneous", backend=backend, observation_blocks=blocks,
                           duration=4.0)
    obs, _ = env.reset(seed=3)
    controller = build_policy(policy, env.scenario)
    seen = [obs]
    for _ in range(steps):
        actions, _ = controller.predict(obs, None, None)
        obs, *_ = env.step(actions)
        seen.append(obs)
    return env, seen


def test_no_blocks_by_default_and_the_layout_is_as_documented():
    scenario = get_scenario("paper-homogeneous")
    assert scenario.observation_blocks == ()
    layout = ObservationLayout(scenario.neighbour_slots)
    assert layout.size == layout.base_size == 19 + 22 * scenario.neighbour_slots


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_episode_progress_is_the_elapsed_fraction_and_decodes_by_name(backend):
    if backend == "numba":
        pytest.importorskip("numba")
    env, seen = rollout(backend, ["episode_progress"])
    progress = [env.layout.decode(o["follower_0"])["episode_progress"] for o in seen]
    dt, duration = env.scenario.dt, env.scenario.duration
    np.testing.assert_allclose(progress, np.arange(len(seen)) * dt / duration, atol=1e-6)
    assert len(set(np.round(progress, 6))) == len(seen)  # it moves every step


def test_a_block_leaves_every_other_entry_and_the_baselines_actions_unchanged():
    _, plain = rollout("numpy", [])
    _, extended = rollout("numpy", ["episode_progress"])
    for a, b in zip(plain, extended, strict=True):
        for agent in a:
            np.testing.assert_array_equal(b[agent][:len(a[agent])], a[agent])


def test_the_vecenv_carries_blocks_in_float32():
    from auv_formation_env.vector import make_vec_env

    venv = make_vec_env("paper-homogeneous", n_envs=2, seed=0, backend="numpy",
                        observation_blocks=["episode_progress"])
    obs = venv.reset()
    assert obs.dtype == np.float32 and obs.shape[-1] == venv.world.layout.size
    obs, *_ = venv.step(np.zeros((venv.num_envs, 3), dtype=np.float32))
    assert np.all(obs[:, -1] == np.float32(venv.world.scenario.dt / venv.world.scenario.duration))


@pytest.mark.parametrize("value, message", [
    (["no_such_block"], "got 'no_such_block'; allowed: episode_progress"),
    (["episode_progress", "episode_progress"], "each block once"),
    ([3], "a list of strings"),
])
def test_bad_blocks_name_the_field(value, message):
    with pytest.raises(ValueError, match=r"^scenario\.observation_blocks: .*" + message):
        get_scenario("paper-homogeneous", observation_blocks=value)


def test_blocks_round_trip_through_toml(tmp_path):
    scenario = get_scenario("paper-homogeneous", observation_blocks=["episode_progress"])
    assert scenario.observation_blocks == ("episode_progress",)
    save_toml(scenario, tmp_path / "s.toml")
    assert load_toml(tmp_path / "s.toml") == scenario
    save_toml(get_scenario("paper-homogeneous"), tmp_path / "plain.toml")
    assert "observation_blocks" not in (tmp_path / "plain.toml").read_text()
