"""The SB3 VecEnv over the batched core: SB3's VecEnv semantics and a reproducible PPO run."""

import numpy as np
import pytest

sb3 = pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize  # noqa: E402

from auv_formation_env.environment import ENDINGS  # noqa: E402
from auv_formation_env.vector import make_vec_env  # noqa: E402


def test_reset_returns_observations_only_and_fills_reset_infos():
    venv = make_vec_env("paper-homogeneous", n_envs=3, seed=0)
    obs = venv.reset()
    assert isinstance(obs, np.ndarray) and obs.shape == (12, venv.observation_space.shape[0])
    assert obs.dtype == np.float32 and len(venv.reset_infos) == 12


def test_seed_is_applied_once_at_the_next_reset():
    venv = make_vec_env("paper-homogeneous", n_envs=2)
    venv.seed(5)
    first = venv.reset()
    second = venv.reset()
    venv.seed(5)
    again = venv.reset()
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, second)


def test_auto_reset_with_terminal_observation_and_truncation_flag():
    venv = make_vec_env("paper-homogeneous", n_envs=2, seed=1, duration=1.0)
    venv.reset()
    actions = np.zeros((venv.num_envs, 3))
    for step in range(1, 21):
        obs, _, dones, infos = venv.step(actions)
        if step < 20:
            assert not dones.any()
    assert dones.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == venv.observation_space.shape
    assert (venv.episode_steps() == 0).all()  # auto-reset happened
    assert not np.array_equal(obs[0], infos[0]["terminal_observation"])


def test_infos_between_episode_ends_are_empty_and_new_after_a_write():
    venv = make_vec_env("paper-homogeneous", n_envs=2, seed=1, duration=0.2)
    venv.reset()
    actions = np.zeros((venv.num_envs, 3))
    first = venv.step(actions)[3]
    second = venv.step(actions)[3]
    assert first is not second and all(info == {} for info in first + second)
    assert first[0] is second[0]  # the empty ones are shared across steps (the docstring)
    second[0]["mine"] = 1  # a caller writes into an info
    third = venv.step(actions)[3]
    assert third[0] == {} and second[0] == {"mine": 1} and first[0] == {"mine": 1}
    assert all("episode" in info for info in venv.step(actions)[3])  # 4 steps: 0.2 s
    assert all(info == {} for info in venv.step(actions)[3])


def test_termination_is_not_reported_as_truncation_and_only_that_world_resets():
    # Followers start up to ~14 m from the leader; with a 13 m region some worlds end at once.
    venv = make_vec_env("paper-homogeneous", n_envs=8, seed=3, region_radius=13.0)
    venv.reset()
    _, _, dones, infos = venv.step(np.zeros((venv.num_envs, 3)))
    worlds = dones.reshape(8, 4)
    assert np.all(worlds == worlds[:, :1])  # a world's agents agree
    ended = worlds[:, 0]
    assert ended.any() and not ended.all()
    for k, info in enumerate(infos):
        if dones[k]:
            assert info["TimeLimit.truncated"] is False
            assert ENDINGS[info["ended_by"]] == "left_region" and type(info["ended_by"]) is int
        else:
            assert info == {}
    ticks = venv.episode_steps()
    assert np.all(ticks[ended] == 0) and np.all(ticks[~ended] == 1)


def test_get_attr_set_attr_env_method_env_is_wrapped():
    venv = make_vec_env("paper-homogeneous", n_envs=2, seed=0)
    assert venv.get_attr("n_agents") == [4] * 8
    assert venv.get_attr("n_agents", indices=[0, 3]) == [4, 4]
    venv.set_attr("custom_flag", 7)
    assert venv.get_attr("custom_flag", indices=1) == [7]
    assert venv.env_method("seed", 3, indices=[0]) == [[3 + k // 4 for k in range(8)]]
    assert venv.env_is_wrapped(VecMonitor) == [False] * 8
    assert venv.render_mode is None


def test_wrappers_and_ppo_train_reproducibly():
    def train():
        torch.set_num_threads(1)
        venv = VecNormalize(VecMonitor(make_vec_env("paper-random-delay", n_envs=2, seed=0,
                                                    duration=3.0)))
        model = PPO("MlpPolicy", venv, n_steps=128, batch_size=128, n_epochs=2, seed=0,
                    device="cpu", verbose=0)
        model.learn(total_timesteps=3072)
        return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])

    first, second = train(), train()
    np.testing.assert_array_equal(first, second)


def test_the_vec_env_spread_over_processes_is_the_same_vec_env():
    from auv_formation_env.subproc_vector import make_subproc_vec_env

    one = make_vec_env("paper-random-delay", n_envs=4, seed=7, duration=0.5)
    two = make_subproc_vec_env("paper-random-delay", n_procs=2, worlds_per_proc=2, seed=7,
                               duration=0.5)
    try:
        np.testing.assert_array_equal(one.reset(), two.reset())
        rng = np.random.default_rng(0)
        for _ in range(14):  # 10 steps an episode: one automatic reset of every world
            actions = rng.uniform(-1, 1, (16, 3))
            a, b = one.step(actions), two.step(actions)
            for x, y in zip(a[:3], b[:3], strict=True):
                np.testing.assert_array_equal(x, y)
            assert [sorted(i) for i in a[3]] == [sorted(i) for i in b[3]]
        assert one.episode_conditions() == two.episode_conditions()
    finally:
        two.close()


def test_stagger_spreads_the_first_episodes_and_keeps_their_steps():
    """With stagger, the first episodes end at different, seed-determined steps, truncated at
    their horizon; the steps they run are those of the unstaggered VecEnv; later episodes run
    full length."""
    from auv_formation_env.environment import ENDINGS

    kwargs = dict(n_envs=6, seed=3, duration=1.0)
    staggered = make_vec_env("paper-homogeneous", stagger=True, **kwargs)
    plain = make_vec_env("paper-homogeneous", **kwargs)
    agents, steps = staggered.n_agents, staggered.scenario.max_steps
    obs_a, obs_b = staggered.reset(), plain.reset()
    horizons = staggered._first_horizon.copy()
    first_end = np.full(6, -1)
    later = []
    for t in range(2 * steps + 1):
        action = np.full((6 * agents, 3), 0.3, dtype=np.float32)
        obs_a, _, done_a, infos = staggered.step(action)
        obs_b, *_ = plain.step(action)
        worlds = done_a.reshape(6, agents)[:, 0]
        for w in np.nonzero(worlds)[0]:
            info = infos[w * agents]
            assert info["TimeLimit.truncated"] and info["ended_by"] == ENDINGS.index("horizon")
            if first_end[w] < 0:
                first_end[w] = t + 1
            else:
                later.append(info["steps"])
        running = (first_end < 0) & ~worlds
        rows = np.repeat(running, agents)
        np.testing.assert_array_equal(obs_a[rows], obs_b[rows])
    assert len(set(first_end.tolist())) > 1 and first_end.min() >= 1
    assert first_end.max() <= steps
    assert later and all(n == steps for n in later)
    again = make_vec_env("paper-homogeneous", stagger=True, **kwargs)
    again.reset()
    np.testing.assert_array_equal(again._first_horizon, horizons)
    np.testing.assert_array_equal(first_end, horizons)
