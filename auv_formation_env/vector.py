"""An SB3 ``VecEnv`` over the batched core: ``n_envs`` worlds x ``N`` agents sub-environments
sharing one policy (parameter sharing), with no SuperSuit and no per-agent dicts.

Sub-environment ``w * N + i`` is agent ``i`` of world ``w``. Semantics, following SB3:

- **Seeding is SB3's** ``make_vec_env`` **convention**: with ``seed=s``, world w plays the episode
  that a ParallelEnv reset with ``seed=s + w`` plays, and then, at each of its episode ends, the
  episode that ParallelEnv's next unseeded ``reset()`` would play (Gymnasium's rule, see
  :mod:`.core.seeding`), bit for bit in float64 before the float32 cast.
- **Worlds are independent**: each has its own clock, conditions and graph, and when a world's
  episode ends only that world resets. Its sub-environments' infos carry ``terminal_observation``,
  ``TimeLimit.truncated`` (true only for a real time limit), ``episode`` (return and length) and
  ``ended_by`` (an int, the index into :data:`~.environment.ENDINGS`, as in the ParallelEnv's
  and the TorchRL env's infos), ``end_time``, ``steps``; the other worlds go on untouched.
- ``reset()`` returns observations only and fills ``reset_infos``; ``seed(s)`` applies at the next
  ``reset()``.
- Observations are written in float32 by the world (clipped to float32's range, see
  :func:`~auv_formation_env.task.observation.as_float32`), with no float64 copy on the way.
- Between episode ends a sub-environment's info is an empty dict, and these empty dicts are
  the same objects from step to step (building 4,096 new ones cost 8 % of a 6-DoF step). The
  list is new each step and every dict at an episode end is new (SB3's wrappers write only
  into those). A caller that writes into an empty one writes into the dict that the earlier
  steps' lists hold too, since the last such write; from the next step on all of them are new.
- :meth:`AUVFormationVecEnv.episode_conditions` gives each world's current seed and conditions.
- ``stagger=True`` (for training) ends each world's first episode after a number of steps drawn
  uniformly from 1 to the horizon (from the VecEnv's seed; ``TimeLimit.truncated``, ended by
  ``horizon``), so the worlds' episode phases spread out and a rollout sees every part of an
  episode, not one phase of all of them at once. Later episodes run their full length, and the
  steps a first episode does run are the ParallelEnv's, as above.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from .core.seeding import SeedStream, check_seed, world_streams
from .core.world import BatchedWorld
from .environment import ENDINGS
from .task.scenario import Scenario, get_scenario
from .validation import InputError


def render_fps(scenario: Scenario) -> float:
    """Frames per second that play a recording (one frame a control step) at simulation speed."""
    return 1.0 / scenario.dt


class OneObjectVecEnv(VecEnv):
    """SB3's per-sub-environment attribute calls for a VecEnv that is one object (all its
    sub-environments share it): a method runs once per call, whatever the indices name, and
    its answer (as an attribute's value) is repeated per index."""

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
        value = getattr(self, method_name)(*method_args, **method_kwargs)
        return [value for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]


class AUVFormationVecEnv(OneObjectVecEnv):
    """See the module docstring. Observations are float32 for the policy network."""

    def __init__(self, scenario: str | Scenario, n_envs: int = 1, seed: int | None = None,
                 render_mode: str | None = None, backend: str | None = None,
                 stagger: bool = False, **overrides: Any):
        if not isinstance(stagger, (bool, np.bool_)):
            raise InputError(f"stagger: got {stagger!r}; allowed: True or False")
        self.render_mode = render_mode  # before the base __init__, which reads it
        self.stagger = bool(stagger)
        self._first_horizon: np.ndarray | None = None
        self.scenario = get_scenario(scenario, **overrides)
        self.world = BatchedWorld(self.scenario, batch=n_envs, backend=backend,
                                  observation_dtype=np.float32)
        self.n_worlds = n_envs
        self.n_agents = self.world.n_agents
        size = self.world.layout.size
        observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)
        action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        super().__init__(n_envs * self.n_agents, observation_space, action_space)
        self.metadata = {**self.metadata, "render_fps": render_fps(self.scenario)}
        self._seed = check_seed(seed)
        self._streams: list[SeedStream] | None = None
        self._actions: np.ndarray | None = None
        self._episode_returns = np.zeros(self.num_envs)
        self._episode_lengths = np.zeros(self.num_envs, dtype=np.int64)
        self._no_infos = [{} for _ in range(self.num_envs)]

    # -- seeding and reset ---------------------------------------------------------------------

    def seed(self, seed: int | None = None):
        """Apply ``seed`` at the next reset; returns the seeds of the worlds, per sub-env."""
        self._seed = check_seed(seed)
        self._streams = None
        return [None if seed is None else seed + k // self.n_agents
                for k in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        if self._streams is None or self._seed is not None:
            self._streams = world_streams(self._seed, self.n_worlds)
            self._seed = None
        observation = self.world.reset([stream.next() for stream in self._streams])
        if self.stagger:
            self._first_horizon = self._first_horizons()
        self._episode_returns[:] = 0.0
        self._episode_lengths[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._flat(observation)

    def _first_horizons(self) -> np.ndarray:
        """Each world's first-episode length for ``stagger``: uniform in 1..max_steps, drawn
        from the worlds' episode seeds (so a seeded VecEnv staggers alike every time)."""
        rng = np.random.default_rng([0x57A6, *(e.seed for e in self.world.episodes)])
        return rng.integers(1, self.scenario.max_steps, size=self.n_worlds, endpoint=True)

    def _flat(self, observation: np.ndarray) -> np.ndarray:
        """``(n_envs * N, size)`` float32, a view of the world's (new every step) array."""
        return observation.reshape(self.num_envs, -1)

    def _empty_infos(self) -> list[dict]:
        """One empty dict per sub-environment, reused while nobody has written into them."""
        if any(self._no_infos):
            self._no_infos = [{} for _ in range(self.num_envs)]
        return list(self._no_infos)

    # -- stepping ------------------------------------------------------------------------------

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions, dtype=float)
        if actions.shape not in ((self.num_envs, 3), (self.n_worlds, self.n_agents, 3)):
            raise InputError(f"actions: got shape {actions.shape}; allowed: ({self.num_envs}, "
                             "3), one row per sub-environment (or worlds x agents x 3)")
        self._actions = actions.reshape(self.n_worlds, self.n_agents, 3)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        result = self.world.step(self._actions)
        self._actions = None
        observation = self._flat(result.observation)
        rewards = result.reward.reshape(-1).astype(np.float32)
        self._episode_returns += rewards
        self._episode_lengths += 1
        # SB3 wants one dict per sub-environment; they stay empty between episode ends, so the
        # per-step path does no per-agent Python work. The true formation error of every step is
        # in ``last_formation_error`` (an array), and in each info at an episode's end.
        infos = self._empty_infos()
        self.last_formation_error = result.formation_error.reshape(-1)
        truncated, ended_by = result.truncated, result.ended_by
        if self._first_horizon is not None:
            truncated, ended_by = self._staggered_ends(result)
        ended = result.terminated | truncated
        dones = np.repeat(ended, self.n_agents)
        if ended.any():
            worlds = np.nonzero(ended)[0]
            snapshot = self.world.snapshot
            for w in worlds:
                end = {"ended_by": ENDINGS.index(str(ended_by[w])),
                       "end_time": float(snapshot.time[w]),
                       "steps": int(snapshot.ticks[w])}
                for k in range(w * self.n_agents, (w + 1) * self.n_agents):
                    info = infos[k] = {}
                    info["terminal_observation"] = observation[k].copy()
                    info["TimeLimit.truncated"] = bool(truncated[w])
                    info["formation_error"] = float(self.last_formation_error[k])
                    info["episode"] = {"r": float(self._episode_returns[k]),
                                       "l": int(self._episode_lengths[k])}
                    info.update(end)
            fresh = self.world.reset_worlds(worlds, [self._streams[w].next() for w in worlds])
            observation = self._flat(fresh)
            self._episode_returns[dones] = 0.0
            self._episode_lengths[dones] = 0
        return observation, rewards, dones, infos

    def _staggered_ends(self, result) -> tuple[np.ndarray, np.ndarray]:
        """Truncation and ended_by with the staggered first episodes ended at their horizon;
        a world's first horizon is spent when its first episode ends, however it ends."""
        horizon = self._first_horizon
        early = (self.world.ticks >= horizon) & ~result.terminated & ~result.truncated
        truncated = result.truncated | early
        ended_by = result.ended_by
        if early.any():
            ended_by = np.array(ended_by, dtype=object)
            ended_by[early] = "horizon"
        spent = result.terminated | truncated
        if spent.any():
            horizon = horizon.copy()
            horizon[spent] = np.iinfo(np.int64).max
            self._first_horizon = None if (horizon == np.iinfo(np.int64).max).all() else horizon
        return truncated, ended_by

    # -- the rest of the VecEnv interface ------------------------------------------------------

    def episode_conditions(self) -> list[dict]:
        """One dict per world: the current episode's seed and drawn conditions."""
        return self.world.episode_conditions()

    def episode_steps(self) -> np.ndarray:
        """``(n_envs,)`` control steps each world has taken in its current episode (0 right after
        its reset), a copy."""
        return self.world.ticks.copy()

    def close(self) -> None:
        return None

    def get_images(self):
        """One RGB frame per world (not per sub-environment: a world's agents would repeat it),
        which SB3's ``render()`` and ``VecVideoRecorder`` tile into one frame of every world;
        needs ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            raise InputError(f"render_mode: got {self.render_mode!r}; allowed: 'rgb_array' for "
                             "get_images()")
        from .visual.render import world_frame

        snapshot = self.world.snapshot
        return [world_frame(snapshot, w, self.world.episodes[w].plan.size, self.scenario.name)
                for w in range(self.n_worlds)]


def make_vec_env(scenario: str | Scenario = "paper-homogeneous", n_envs: int = 8,
                 seed: int | None = None, **overrides: Any) -> AUVFormationVecEnv:
    """``n_envs`` worlds x N agents as one SB3 VecEnv (parameter sharing); world w plays the
    episodes of a ParallelEnv seeded ``seed + w`` (SB3's ``make_vec_env`` convention)."""
    return AUVFormationVecEnv(scenario, n_envs=n_envs, seed=seed, **overrides)
