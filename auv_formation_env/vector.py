"""An SB3 ``VecEnv`` over the batched core: ``n_envs`` worlds x ``N`` followers sub-environments
sharing one policy (parameter sharing), with no SuperSuit and no per-agent dicts.

Sub-environment ``w * N + i`` is follower ``i`` of world ``w``. Semantics, following SB3:

- ``reset()`` returns observations only and fills ``reset_infos``;
- ``seed(s)`` is applied once, at the next reset; each later batch reset draws its seed from a
  ``SeedSequence`` of it, so a run is reproducible from one seed;
- at an episode's end each sub-environment's info holds ``terminal_observation`` and
  ``TimeLimit.truncated``, and the batch auto-resets; truncation is never reported as termination.

**Episodes end together.** The worlds of one batch share a clock and a channel, so when any world's
episode ends, the batch resets as a whole: the world that ended reports its own termination or
truncation, and every other world reports a truncation (``TimeLimit.truncated = True``, done, with
its terminal observation), which SB3 bootstraps from like a time limit. In the paper's presets
episodes end only at the horizon, where all worlds end together anyway. Randomised conditions
(delay, loss, topology) are drawn per batch reset, shared by the worlds of that batch.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .task.scenario import Scenario, get_scenario
from .world import BatchedWorld


class AUVFormationVecEnv(VecEnv):
    """See the module docstring. Observations are float32 for the policy network."""

    def __init__(self, scenario: str | Scenario, n_envs: int = 1, seed: int | None = None,
                 render_mode: str | None = None, **overrides: Any):
        self.render_mode = render_mode  # before the base __init__, which reads it
        self.scenario = get_scenario(scenario, **overrides)
        self.world = BatchedWorld(self.scenario, batch=n_envs)
        self.n_worlds = n_envs
        self.n_agents = self.world.n_agents
        size = self.world.layout.size
        observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)
        action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        super().__init__(n_envs * self.n_agents, observation_space, action_space)
        self._seed_sequence = np.random.SeedSequence(seed)
        self._pending_seed: int | None = seed
        self._actions: np.ndarray | None = None
        self._episode_returns = np.zeros(self.num_envs)
        self._episode_lengths = np.zeros(self.num_envs, dtype=np.int64)

    # -- seeding and reset ---------------------------------------------------------------------

    def seed(self, seed: int | None = None):
        """Apply ``seed`` at the next reset; returns the seeds of the sub-environments."""
        self._pending_seed = seed
        self._seed_sequence = np.random.SeedSequence(seed)
        return [None if seed is None else seed + k for k in range(self.num_envs)]

    def _next_seed(self) -> int:
        if self._pending_seed is not None:
            seed, self._pending_seed = self._pending_seed, None
            return int(seed)
        return int(self._seed_sequence.spawn(1)[0].generate_state(1)[0])

    def _reset_world(self) -> np.ndarray:
        observation = self.world.reset(self._next_seed())
        self._episode_returns[:] = 0.0
        self._episode_lengths[:] = 0
        return self._flat(observation)

    def reset(self) -> np.ndarray:
        observation = self._reset_world()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return observation

    def _flat(self, observation: np.ndarray) -> np.ndarray:
        return observation.reshape(self.num_envs, -1).astype(np.float32)

    # -- stepping ------------------------------------------------------------------------------

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=float).reshape(self.n_worlds, self.n_agents, 3)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        result = self.world.step(self._actions)
        self._actions = None
        observation = self._flat(result.observation)
        rewards = result.reward.reshape(-1).astype(np.float32)
        self._episode_returns += rewards
        self._episode_lengths += 1
        ended = bool(result.terminated.any() or result.truncated.any())
        world_terminated = np.repeat(result.terminated, self.n_agents)
        # SB3 wants one dict per sub-environment; they stay empty between episode ends, so the
        # per-step path does no per-agent Python work. The true formation error of every step is
        # in ``last_formation_error`` (an array), and in each info at an episode's end.
        infos = [{} for _ in range(self.num_envs)]
        self.last_formation_error = result.formation_error.reshape(-1)
        dones = np.zeros(self.num_envs, dtype=bool)
        if ended:
            dones[:] = True
            error = self.last_formation_error
            for k, info in enumerate(infos):
                info["terminal_observation"] = observation[k].copy()
                info["TimeLimit.truncated"] = not bool(world_terminated[k])
                info["formation_error"] = float(error[k])
                info["episode"] = {"r": float(self._episode_returns[k]),
                                   "l": int(self._episode_lengths[k])}
            observation = self._reset_world()
        return observation, rewards, dones, infos

    # -- the rest of the VecEnv interface ------------------------------------------------------

    def close(self) -> None:
        return None

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = getattr(self, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]


def make_vec_env(scenario: str | Scenario = "paper-homogeneous", n_envs: int = 8,
                 seed: int | None = None, **overrides: Any) -> AUVFormationVecEnv:
    """``n_envs`` worlds x N followers as one SB3 VecEnv (parameter sharing)."""
    return AUVFormationVecEnv(scenario, n_envs=n_envs, seed=seed, **overrides)
