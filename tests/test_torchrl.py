"""TorchRL's PettingZooWrapper around the ParallelEnv (optional: runs where torchrl is installed,
in its own environment; README "Evaluation", the RLlib paragraph, gives the command).

Checks: TorchRL's own spec check, a rollout that carries the infos (TorchRL builds its info specs
from reset, so reset's infos must have step's keys), and reproducibility with ``set_seed``.
"""

import numpy as np
import pytest

torchrl = pytest.importorskip("torchrl")

import torch  # noqa: E402
from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import auv_formation_env as afe  # noqa: E402


def wrapped(**kwargs):
    return PettingZooWrapper(env=afe.parallel_env("paper-random-delay", duration=2.0, **kwargs),
                             return_state=True)


def test_specs_check_and_a_rollout_carries_the_infos():
    env = wrapped()
    check_env_specs(env)
    data = env.rollout(10, break_when_any_done=False)
    group = next(k for k in env.group_map)
    keys = {k[-1] for k in data[group].keys(include_nested=True, leaves_only=True)
            if isinstance(k, tuple) and "info" in k}
    assert {"formation_error", "min_separation", "reward_formation_leader"} <= keys
    error = data[group]["info"]["formation_error"]
    assert error.shape[:2] == (10, 4) and torch.all(error >= 0)


def test_set_seed_reproduces_a_rollout_over_resets():
    def run():
        env = wrapped()
        env.set_seed(3)
        torch.manual_seed(0)
        return env.rollout(90, break_when_any_done=False)  # 40 steps an episode: two resets

    a, b = run(), run()
    group = next(k for k in a.keys() if k not in ("done", "terminated", "truncated", "state",
                                                     "next"))
    np.testing.assert_array_equal(a[group]["observation"].numpy(),
                                  b[group]["observation"].numpy())
    np.testing.assert_array_equal(a["next", group, "reward"].numpy(),
                                  b["next", group, "reward"].numpy())
