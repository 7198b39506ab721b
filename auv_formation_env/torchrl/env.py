"""A native TorchRL environment over :class:`~auv_formation_env.core.world.BatchedWorld`.

``make_env(scenario, num_envs, seed=s)`` is an ``EnvBase`` with ``batch_size=(num_envs,)``: one
batch entry per world, every world stepped by one call into the batched core (no loop over
worlds or agents, no ParallelEnv underneath). The vehicles are one group, ``"agents"``, in
TorchRL's multi-agent layout (the VMAS and PettingZoo wrappers' layout):

- ``("agents", "observation")`` ``(worlds, agents, size)`` float32, written in float32 by the
  world (:class:`~auv_formation_env.task.observation.ObservationLayout` names the fields);
- ``("agents", "action")`` ``(worlds, agents, 3)`` in [-1, 1] (clipped, as in the ParallelEnv);
- ``("agents", "reward")`` ``(worlds, agents, 1)`` float32;
- ``done``/``terminated``/``truncated`` per world ``(worlds, 1)`` and per agent
  ``("agents", ...)`` ``(worlds, agents, 1)`` (a world's team ends together);
- ``("agents", "info", name)`` ``(worlds, agents)``: every weighted reward term
  (``reward_<term>``, the task's registered terms), the step metrics (``formation_error``,
  ``min_separation``, ...) as float32 and ``collision`` (bool);
- ``("info", "ended_by")`` ``(worlds,)`` int64, an index into
  :data:`~auv_formation_env.environment.ENDINGS` (0 while running), ``("info", "end_time")``
  (s, -1 while running) and ``("info", "steps")``, the control steps of the world's episode;
- ``"state"`` ``(worlds, state_size)`` (the ParallelEnv's ``state()``) when ``state=True``.

At a step that ends a world's episode those entries are in the step's ``"next"``; TorchRL then
resets only the worlds that ended (the ``"_reset"`` mask), the others go on. At a reset the info
entries of the worlds reset are 0 (``end_time`` -1): a reset is not a step.

Seeding follows the VecEnv: with ``seed=s`` (or ``set_seed(s)``, applied at the next full
reset) world w plays the episode of a ParallelEnv reset with ``seed=s + w``, and at each of its
episode ends the one that ParallelEnv's next ``reset()`` plays, bit for bit (the float32 cast
aside). Nothing is reset in the constructor, so the first ``rollout()`` plays episode s + w.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from ..core.seeding import SeedStream, check_seed, world_streams
from ..core.task import BLOCK_ROWS, ENDINGS, TERMS
from ..core.world import BatchedWorld
from ..task.scenario import Scenario, get_scenario
from ..validation import InputError

#: The one agent group's name (TorchRL's ``MarlGroupMapType.ALL_IN_ONE_GROUP`` convention).
GROUP = "agents"
_FLAGS = ("done", "terminated", "truncated")


def info_names(task=None) -> tuple[str, ...]:
    """Float entries of ``("agents", "info")``, in the world's block order: each reward term as
    ``reward_<term>``, then every metric (read from ``task``, a world's
    :class:`~auv_formation_env.core.task.Task`, so registered terms appear by themselves; None:
    the terms registered at import)."""
    terms, rows = (TERMS, BLOCK_ROWS) if task is None else (task.terms, task.block_rows)
    metrics = rows[len(terms):-1]  # the last row is the total reward
    return (*(f"reward_{t}" for t in terms), *metrics)


class AUVFormationTorchEnv(EnvBase):
    """See the module docstring.

    Args:
        scenario: a preset name or a :class:`~auv_formation_env.task.scenario.Scenario`.
        num_envs: number of worlds (the batch size).
        seed: world w's first episode is seed + w (None: fresh OS entropy).
        state: add the global ``"state"`` (for centralised critics; it costs a copy a step).
        device: where the tensors go (the worlds themselves run on the CPU).
        backend: "numpy" or "numba"; None reads ``$AUV_FORMATION_BACKEND``.
        **overrides: scenario fields to replace.
    """

    def __init__(self, scenario: str | Scenario = "paper-homogeneous", num_envs: int = 1,
                 seed: int | None = None, state: bool = False,
                 device: str | torch.device = "cpu", backend: str | None = None,
                 **overrides: Any):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise InputError(f"num_envs: got {num_envs!r}; allowed: an integer >= 1")
        if not isinstance(state, bool):
            raise InputError(f"state: got {state!r}; allowed: True or False")
        self.scenario = get_scenario(scenario, **overrides)
        self.world = BatchedWorld(self.scenario, batch=num_envs, backend=backend,
                                  observation_dtype=np.float32)
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.n_worlds, self.n_agents = num_envs, self.world.n_agents
        names = [f"follower_{i}" for i in range(self.scenario.n_followers)]
        self.agent_names = (["leader"] if self.world.lead_agent else []) + names
        self.return_state = state
        self._info_names = info_names(self.world.task)
        self._seed = check_seed(seed)
        self._streams: list[SeedStream] | None = None
        self._make_specs()

    @property
    def group_map(self) -> dict[str, list[str]]:
        """The agent groups: one, :data:`GROUP`, holding every vehicle's name."""
        return {GROUP: list(self.agent_names)}

    @property
    def layout(self):
        """The observation layout (``env.layout.decode(obs)`` names the fields)."""
        return self.world.layout

    # -- specs ---------------------------------------------------------------------------------

    def _make_specs(self) -> None:
        w, n, d = self.n_worlds, self.n_agents, self.device
        agents = (w, n)
        info = {name: Unbounded(shape=agents, dtype=torch.float32, device=d)
                for name in self._info_names}
        info["collision"] = Categorical(2, shape=agents, dtype=torch.bool, device=d)
        world_info = Composite(
            ended_by=Categorical(len(ENDINGS), shape=(w,), dtype=torch.int64, device=d),
            end_time=Unbounded(shape=(w,), dtype=torch.float32, device=d),
            steps=Unbounded(shape=(w,), dtype=torch.int64, device=d), shape=(w,), device=d)
        observation = Composite(
            {GROUP: Composite(
                observation=Unbounded(shape=(*agents, self.layout.size), dtype=torch.float32,
                                      device=d),
                info=Composite(info, shape=agents, device=d), shape=agents, device=d),
             "info": world_info}, shape=(w,), device=d)
        if self.return_state:
            observation["state"] = Unbounded(shape=(w, self.world.state_size),
                                             dtype=torch.float32, device=d)
        self.observation_spec = observation
        self.action_spec = Composite(
            {GROUP: Composite(action=Bounded(-1.0, 1.0, shape=(*agents, 3), dtype=torch.float32,
                                             device=d), shape=agents, device=d)},
            shape=(w,), device=d)
        self.reward_spec = Composite(
            {GROUP: Composite(reward=Unbounded(shape=(*agents, 1), dtype=torch.float32,
                                               device=d), shape=agents, device=d)},
            shape=(w,), device=d)

        def flags(shape):
            return {k: Categorical(2, shape=shape, dtype=torch.bool, device=d) for k in _FLAGS}

        self.done_spec = Composite(
            {**flags((w, 1)), GROUP: Composite(flags((*agents, 1)), shape=agents, device=d)},
            shape=(w,), device=d)

    # -- seeding and reset ---------------------------------------------------------------------

    def _set_seed(self, seed: int | None) -> None:
        """Applied at the next full reset (as the VecEnv's ``seed``)."""
        self._seed = check_seed(seed)
        self._streams = None

    def _reset_mask(self, tensordict: TensorDictBase | None) -> np.ndarray | None:
        """The worlds to reset (bool ``(worlds,)``), or None for all of them."""
        if tensordict is None:
            return None
        mask = None
        for key in ("_reset", (GROUP, "_reset")):
            value = tensordict.get(key, None)
            if value is not None:
                value = value.reshape(self.n_worlds, -1).any(-1).cpu().numpy()
                mask = value if mask is None else mask | value
        return None if mask is None or mask.all() else mask

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = self._reset_mask(tensordict)
        if mask is None or self._streams is None:
            if self._streams is None or self._seed is not None:
                self._streams = world_streams(self._seed, self.n_worlds)
                self._seed = None
            observation = self.world.reset([stream.next() for stream in self._streams])
        else:  # only the worlds that ended; one seed each, from its own stream
            rows = np.nonzero(mask)[0]
            observation = self.world.reset_worlds(rows, [self._streams[w].next() for w in rows])
        w, n = self.n_worlds, self.n_agents
        ended = np.zeros(w, dtype=bool)
        block = np.zeros((len(self._info_names), w, n), dtype=np.float32)
        return self._pack(observation, None, block, np.zeros((w, n), dtype=bool), ended, ended,
                          np.zeros(w, dtype=np.int64), np.full(w, -1.0, dtype=np.float32))

    # -- one step ------------------------------------------------------------------------------

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get((GROUP, "action"))
        actions = action.detach().cpu().numpy().astype(np.float64)
        result = self.world.step(actions)
        ended = result.terminated | result.truncated
        ended_by = np.zeros(self.n_worlds, dtype=np.int64)
        end_time = np.full(self.n_worlds, -1.0, dtype=np.float32)
        if ended.any():
            for code, name in enumerate(ENDINGS[1:], start=1):  # a loop over the 3 endings
                ended_by[result.ended_by == name] = code
            end_time[ended] = self.world.snapshot.time[ended]
        block = result.block[:len(self._info_names)].astype(np.float32)
        reward = result.reward.astype(np.float32)[..., None]
        return self._pack(result.observation, reward, block, result.collision,
                          result.terminated, result.truncated, ended_by, end_time)

    def _pack(self, observation, reward, block, collision, terminated, truncated, ended_by,
              end_time) -> TensorDictBase:
        """The tensors of one reset or step (numpy arrays in, shared where they are new)."""
        w, n = self.n_worlds, self.n_agents
        info = dict(zip(self._info_names, torch.from_numpy(block).unbind(0), strict=True))
        info["collision"] = torch.from_numpy(np.ascontiguousarray(collision))
        flags = np.stack((terminated | truncated, terminated, truncated))[:, :, None]  # (3, w, 1)
        world_flags = dict(zip(_FLAGS, torch.from_numpy(flags).unbind(0), strict=True))
        agent_flags = dict(zip(_FLAGS, torch.from_numpy(
            np.repeat(flags[:, :, None], n, axis=2)).unbind(0), strict=True))
        group = {"observation": torch.from_numpy(observation),
                 "info": TensorDict(info, batch_size=(w, n)), **agent_flags}
        if reward is not None:
            group["reward"] = torch.from_numpy(reward)
        out = {GROUP: TensorDict(group, batch_size=(w, n)), **world_flags,
               "info": TensorDict({"ended_by": torch.from_numpy(ended_by),
                                   "end_time": torch.from_numpy(end_time),
                                   "steps": torch.from_numpy(self.world.ticks.copy())},
                                  batch_size=(w,))}
        if self.return_state:
            out["state"] = torch.from_numpy(self.world.global_state().astype(np.float32))
        result = TensorDict(out, batch_size=self.batch_size)
        return result if self.device == torch.device("cpu") else result.to(self.device)

    # -- the rest ------------------------------------------------------------------------------

    def episode_conditions(self) -> list[dict]:
        """One dict per world: the current episode's seed and drawn conditions."""
        return self.world.episode_conditions()


def make_env(scenario: str | Scenario = "paper-homogeneous", num_envs: int = 64,
             seed: int | None = None, **overrides: Any) -> AUVFormationTorchEnv:
    """``num_envs`` worlds of ``scenario`` as one TorchRL ``EnvBase`` (see the module docstring);
    ``overrides`` are scenario fields, plus ``state``, ``device`` and ``backend``."""
    return AUVFormationTorchEnv(scenario, num_envs=num_envs, seed=seed, **overrides)
