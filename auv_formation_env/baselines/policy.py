"""The policy protocol every baseline shares, mirroring SB3's ``predict``.

A policy maps observations to actions and keeps whatever memory it needs itself. It holds no
reference to the environment: a baseline is built from the observation layout (``slots``) and the
documented action scaling (``max_acceleration``), so it sees exactly what a learned policy sees.
``predict`` accepts one observation ``(obs_size,)``, a batch ``(n, obs_size)`` or a PettingZoo dict
of them, and returns actions of the same structure and the policy's state. Stateless policies pass
``state`` through; a policy with memory (:class:`~baselines.heterogeneous.PaperHeterogeneous`)
returns it, as SB3's recurrent policies do, so the caller hands it back on the next call, and
``episode_start`` (one flag per row, or one for all) clears it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from auv_formation_env.comms.random import mix64, uniforms
from auv_formation_env.task.observation import ObservationLayout
from auv_formation_env.validation import InputError


class Policy(ABC):
    """Base class: subclasses implement :meth:`act` on a batch of decoded observations."""

    name = "policy"

    def __init__(self, slots: int, max_acceleration: float = 2.0):
        if not (np.isfinite(max_acceleration) and max_acceleration > 0):
            raise InputError(f"max_acceleration: got {max_acceleration!r}; allowed: > 0 (m/s^2)")
        self.layout = ObservationLayout(slots)
        self.max_acceleration = float(max_acceleration)

    @abstractmethod
    def act(self, fields: dict[str, np.ndarray]) -> np.ndarray:
        """Actions ``(n, 3)`` in [-1, 1] from decoded observation fields of ``n`` agents."""

    def act_with_state(self, fields: dict[str, np.ndarray], state: Any,
                       episode_start: Any) -> tuple[np.ndarray, Any]:
        """:meth:`act` with the policy's memory; stateless policies pass ``state`` through."""
        return self.act(fields), state

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]:
        if isinstance(observation, dict):
            names = list(observation)
            if isinstance(episode_start, dict):
                episode_start = np.array([episode_start[a] for a in names])
            actions, state = self.predict(np.stack([observation[a] for a in names]), state,
                                          episode_start)
            return {a: actions[k] for k, a in enumerate(names)}, state
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        batch = obs[None] if single else obs.reshape(-1, obs.shape[-1])
        actions, state = self.act_with_state(self.layout.decode(batch), state, episode_start)
        actions = np.clip(actions, -1.0, 1.0).astype(np.float32)
        if single:
            return actions[0], state
        return actions.reshape(*obs.shape[:-1], 3), state

    def acceleration_to_action(self, acceleration: np.ndarray) -> np.ndarray:
        """The environment's acceleration-level scaling, inverted (then clipped by predict)."""
        return acceleration / self.max_acceleration


def restart_rows(episode_start: Any, rows: int) -> np.ndarray:
    """SB3's ``episode_start`` (None, one flag, or one per row) as a boolean mask ``(rows,)``."""
    if episode_start is None:
        return np.zeros(rows, dtype=bool)
    return np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (rows,))


class ZeroPolicy(Policy):
    """Always the zero action (hold velocity at the acceleration level)."""

    name = "zero"

    def act(self, fields):
        return np.zeros((fields["own_velocity"].shape[0], 3))


class RandomPolicy(Policy):
    """Uniform random actions, a pure function of (seed, agent, step of the episode).

    Counter-based draws (the channel's, :mod:`auv_formation_env.comms.random`) rather than one
    generator: an agent's actions depend only on its index within its world (row modulo
    ``n_agents``) and on how many steps its episode has run, so a world run alone and the same
    world in a batch act alike. The step counters are the policy's ``state`` (SB3's recurrent
    convention); ``episode_start`` restarts them.
    """

    name = "random"

    def __init__(self, slots: int, max_acceleration: float = 2.0, seed: int = 0,
                 n_agents: int = 1):
        super().__init__(slots, max_acceleration)
        if isinstance(n_agents, bool) or not isinstance(n_agents, int) or n_agents < 1:
            raise InputError(f"n_agents: got {n_agents!r}; allowed: an integer >= 1")
        self.n_agents = n_agents
        self.keys = mix64(np.uint64(seed) * np.uint64(0x100000001B3)
                          + np.arange(n_agents, dtype=np.uint64))

    def act_with_state(self, fields, state, episode_start):
        rows = fields["own_velocity"].shape[0]
        steps = np.zeros(rows, dtype=np.int64) if state is None else np.asarray(state).copy()
        if steps.shape != (rows,):
            raise InputError(f"state: got shape {steps.shape}; allowed: ({rows},) as returned "
                             "by the previous predict, or None")
        steps[restart_rows(episode_start, rows)] = 0
        keys = self.keys[np.arange(rows) % self.n_agents]
        actions = 2.0 * uniforms(keys, 0, steps, 3) - 1.0
        return actions, steps + 1

    def act(self, fields):
        return self.act_with_state(fields, None, None)[0]
