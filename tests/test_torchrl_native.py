"""The native TorchRL environment (auv_formation_env.torchrl; optional: skips without torchrl).

Checks: TorchRL's own spec check; world w of a batch seeded s plays, bit for bit after the
float32 cast, the episodes of a ParallelEnv seeded s + w, over an episode end and the automatic
reset; partial resets touch only the worlds named; the terminal infos; seeding through
``set_seed``; consecutive observations share no memory; bad input and a missing extra.
"""

import subprocess
import sys

import numpy as np
import pytest

torchrl = pytest.importorskip("torchrl", reason="the torchrl extra is not installed")

import torch  # noqa: E402
from tensordict import TensorDict  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import auv_formation_env as afe  # noqa: E402
from auv_formation_env.core.task import TERMS  # noqa: E402
from auv_formation_env.environment import ENDINGS  # noqa: E402
from auv_formation_env.task.observation import as_float32  # noqa: E402
from auv_formation_env.torchrl import GROUP, info_names, make_env  # noqa: E402
from auv_formation_env.validation import InputError  # noqa: E402

SHORT = {"duration": 2.0}  # 40 control steps an episode


def actions(steps: int, worlds: int, agents: int) -> np.ndarray:
    return np.random.default_rng(1).uniform(-1, 1, (steps, worlds, agents, 3)).astype(
        np.float32)


def torch_run(env, acts):
    """Step the env through ``acts`` as a TorchRL rollout does (step_and_maybe_reset)."""
    root = env.reset()
    first = root[GROUP, "observation"].clone()
    steps, roots = [], []
    for a in acts:
        root[GROUP, "action"] = torch.from_numpy(a)
        data, root = env.step_and_maybe_reset(root)
        steps.append(data["next"].clone())
        roots.append(root[GROUP, "observation"].clone())
    return first, steps, roots


def parallel_run(world: int, seed: int, acts, backend=None):
    env = afe.parallel_env("paper-homogeneous", backend=backend, **SHORT)
    obs, _ = env.reset(seed=seed + world)
    first = np.stack([obs[a] for a in env.possible_agents])
    out = []
    for a in acts[:, world]:
        obs, rew, term, trunc, infos = env.step(dict(zip(env.agents, a, strict=True)))
        row = {"obs": np.stack([obs[k] for k in env.possible_agents]),
               "reward": np.array([rew[k] for k in env.possible_agents]),
               "done": term["follower_0"] or trunc["follower_0"],
               "info": infos["follower_0"], "infos": infos}
        if row["done"]:
            obs, _ = env.reset()
            row["reset_obs"] = np.stack([obs[k] for k in env.possible_agents])
        out.append(row)
    return first, out


def test_check_env_specs_and_the_layout():
    env = make_env("paper-homogeneous", 3, seed=0, **SHORT)
    check_env_specs(env)
    assert env.batch_size == torch.Size([3])
    assert env.group_map == {GROUP: ["follower_0", "follower_1", "follower_2", "follower_3"]}
    spec = env.observation_spec[GROUP, "observation"]
    assert spec.shape == (3, 4, env.layout.size) and spec.dtype == torch.float32
    assert env.full_reward_spec[GROUP, "reward"].shape == (3, 4, 1)
    assert set(env.done_keys) == {"done", "terminated", "truncated", (GROUP, "done"),
                                  (GROUP, "terminated"), (GROUP, "truncated")}
    assert {f"reward_{t}" for t in TERMS} <= set(info_names())  # read from the task
    with_state = make_env("paper-homogeneous", 2, seed=0, state=True, **SHORT)
    check_env_specs(with_state)
    assert with_state.observation_spec["state"].shape == (2, with_state.world.state_size)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_world_w_is_the_parallel_env_seeded_s_plus_w_over_an_automatic_reset(backend):
    worlds, seed, steps = 3, 11, 45  # the episode ends at step 40 and the worlds reset
    acts = actions(steps, worlds, 4)
    env = make_env("paper-homogeneous", worlds, seed=seed, backend=backend, **SHORT)
    first, got, roots = torch_run(env, acts)
    for w in range(worlds):
        p_first, expected = parallel_run(w, seed, acts, backend)
        np.testing.assert_array_equal(first[w].numpy(), as_float32(p_first))
        for t, row in enumerate(expected):
            step = got[t]
            np.testing.assert_array_equal(step[GROUP, "observation"][w].numpy(),
                                          as_float32(row["obs"]))
            np.testing.assert_array_equal(step[GROUP, "reward"][w, :, 0].numpy(),
                                          row["reward"].astype(np.float32))
            assert bool(step["done"][w, 0]) == row["done"]
            assert step[GROUP, "done"][w, :, 0].tolist() == [row["done"]] * 4
            error = [row["infos"][a]["formation_error"] for a in env.agent_names]
            np.testing.assert_array_equal(step[GROUP, "info", "formation_error"][w].numpy(),
                                          np.float32(error))
            assert int(step["info", "ended_by"][w]) == row["info"]["ended_by"]
            assert int(step["info", "steps"][w]) == row["info"]["steps"]
            if row["done"]:
                assert t == 39 and ENDINGS[row["info"]["ended_by"]] == "horizon"
                assert float(step["info", "end_time"][w]) == np.float32(row["info"]["end_time"])
                np.testing.assert_array_equal(roots[t][w].numpy(), as_float32(row["reset_obs"]))
            else:
                assert float(step["info", "end_time"][w]) == -1.0


def test_a_partial_reset_restarts_only_the_worlds_named():
    worlds, seed = 3, 4
    acts = actions(5, worlds, 4)
    env = make_env("paper-homogeneous", worlds, seed=seed, **SHORT)
    _, _, roots = torch_run(env, acts)
    before = roots[-1].clone()
    mask = torch.tensor([[False], [True], [False]])
    root = env.reset(TensorDict({"_reset": mask, GROUP: {"observation": before}},
                                batch_size=[worlds]))
    after = root[GROUP, "observation"]
    np.testing.assert_array_equal(after[[0, 2]].numpy(), env.world.observation[[0, 2]])
    # world 1 starts the next episode of its own stream, as a ParallelEnv's reset() would
    parallel = afe.parallel_env("paper-homogeneous", **SHORT)
    parallel.reset(seed=seed + 1)
    obs, _ = parallel.reset()
    np.testing.assert_array_equal(after[1].numpy(),
                                  as_float32(np.stack([obs[a] for a in parallel.agents])))
    assert env.world.ticks.tolist() == [5, 0, 5]
    assert not root["done"].any()


def test_set_seed_and_a_rollout_reproduce_and_the_first_episode_is_the_seed():
    def run(env):
        torch.manual_seed(0)
        return env.rollout(45, break_when_any_done=False)

    a = run(make_env("paper-homogeneous", 2, seed=5, **SHORT))
    env = make_env("paper-homogeneous", 2, **SHORT)
    env.set_seed(5)
    b = run(env)
    for key in ((GROUP, "observation"), ("next", GROUP, "reward"), ("next", "info", "ended_by")):
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0)
    parallel = afe.parallel_env("paper-homogeneous", **SHORT)
    obs, _ = parallel.reset(seed=6)  # world 1 of seed 5
    np.testing.assert_array_equal(a[GROUP, "observation"][1, 0].numpy(),
                                  as_float32(np.stack([obs[k] for k in parallel.agents])))
    ended = a["next", "info", "ended_by"]
    assert ended[:, 39].tolist() == [ENDINGS.index("horizon")] * 2
    assert (ended[:, :39] == 0).all() and (a["next", "info", "steps"][:, 39] == 40).all()


def test_consecutive_observations_share_no_memory():
    env = make_env("paper-homogeneous", 2, seed=0, **SHORT)
    root = env.reset()
    root[GROUP, "action"] = torch.zeros(2, 4, 3)
    first = root[GROUP, "observation"]
    kept = first.clone()
    data, root = env.step_and_maybe_reset(root)
    second = data["next", GROUP, "observation"]
    assert first.data_ptr() != second.data_ptr()
    second.add_(1.0)
    torch.testing.assert_close(first, kept, rtol=0, atol=0)


@pytest.mark.parametrize(("kwargs", "field"), [({"num_envs": 0}, "num_envs"),
                                               ({"num_envs": 2.5}, "num_envs"),
                                               ({"num_envs": 2, "state": 1}, "state"),
                                               ({"num_envs": 2, "seed": -1}, "seed")])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError, match=rf"^{field}: got .*; allowed: "):
        make_env("paper-homogeneous", **kwargs)


def test_without_torchrl_the_import_names_the_extra():
    code = ("import sys; sys.modules['torchrl'] = sys.modules['tensordict'] = None\n"
            "try:\n    import auv_formation_env.torchrl\n"
            "except ImportError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "'torchrl' extra" in out and "pip install" in out and "[torchrl]" in out
