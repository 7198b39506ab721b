"""The PettingZoo ParallelEnv: the batch-of-one view of :class:`BatchedWorld`.

Agents are the followers, ``follower_0`` ... ``follower_{N-1}`` (graph nodes 1..N; node 0 is the
scripted virtual leader), plus ``leader`` (node 0) when the scenario's ``leader`` is "agent".
Dicts are made here, at the API boundary, and nowhere else.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec

from .task.scenario import Scenario, get_scenario
from .world import BatchedWorld


class AUVFormationEnv(ParallelEnv):
    """Formation control of an AUV group over delayed, lossy acoustic links.

    Args:
        scenario: a preset name or a :class:`Scenario`.
        render_mode: None, "rgb_array" or "human".
        render_view: "top" (links coloured by message age) or "3d" (trajectories with depth).
        **overrides: scenario fields to replace (sections as dicts).

    Observations follow :class:`~auv_formation_env.task.observation.ObservationLayout`
    (``env.layout.decode(obs)`` names the fields). Actions are ``Box(-1, 1, (3,))``, scaled as the
    fleet module documents; out-of-range values are clipped, NaN or inf raise ``ValueError``
    naming the agent. ``infos[agent]`` holds every weighted reward term (``reward_<name>``), the
    true ``formation_error`` (m), ``min_separation`` (m) and ``collision``.
    """

    metadata: ClassVar[dict] = {
        "name": "auv_formation_v0",
        "render_modes": ["rgb_array", "human"],
        "is_parallelizable": True,
        "render_fps": 10,
    }

    def __init__(self, scenario: str | Scenario = "paper-homogeneous",
                 render_mode: str | None = None, render_view: str = "top", **overrides: Any):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: got {render_mode!r}; allowed: None, "
                             f"{', '.join(self.metadata['render_modes'])}")
        if render_view not in ("top", "3d"):
            raise ValueError(f"render_view: got {render_view!r}; allowed: top, 3d")
        self.render_mode = render_mode
        self.render_view = render_view
        self.scenario = get_scenario(scenario, **overrides)
        self.world = BatchedWorld(self.scenario, batch=1)
        self.layout = self.world.layout
        followers = [f"follower_{i}" for i in range(self.scenario.n_followers)]
        self.possible_agents = (["leader"] if self.world.lead_agent else []) + followers
        self.agents: list[str] = []
        bound = np.inf
        self._observation_space = spaces.Box(-bound, bound, (self.layout.size,), np.float64)
        self._action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self.action_spaces = {a: self._action_space for a in self.possible_agents}
        self.state_space = spaces.Box(-bound, bound, (self.world.state_size,), np.float64)
        self._history: list[dict] = []

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        observation = self.world.reset(seed)
        self.agents = list(self.possible_agents)
        self._history = [self._frame()]
        observations = {a: observation[0, i].copy() for i, a in enumerate(self.agents)}
        infos = {a: {} for a in self.agents}
        return observations, infos

    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions: missing for {', '.join(missing)}")
        batch = np.stack([np.asarray(actions[a], dtype=float).reshape(3) for a in self.agents])
        result = self.world.step(batch[None], agent_names=self.agents)
        self._history.append(self._frame())
        names = self.agents
        observations = {a: result.observation[0, i].copy() for i, a in enumerate(names)}
        rewards = {a: float(result.reward[0, i]) for i, a in enumerate(names)}
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        terminations = dict.fromkeys(names, terminated)
        truncations = dict.fromkeys(names, truncated)
        infos = {}
        for i, a in enumerate(names):
            info = {f"reward_{k}": float(v[0, i]) for k, v in result.terms.items()}
            info["formation_error"] = float(result.formation_error[0, i])
            info["min_separation"] = float(result.min_separation[0, i])
            info["collision"] = bool(result.collision[0, i])
            infos[a] = info
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        return self.world.global_state()[0].copy()

    def _frame(self) -> dict:
        world = self.world
        return {"time": world.time, "leader": world.node_pv[0, 0].copy(),
                "followers": world.node_pv[0, 1:].copy(),
                "offsets": world.node_offsets[0, 1:].copy(),
                "reference": world.reference_pv[0].copy()}

    @property
    def history(self) -> list[dict]:
        """True positions of this episode, one entry per step (for rendering and tests)."""
        return self._history

    def render(self):
        if self.render_mode is None:
            return None
        from .render import render_frame

        return render_frame(self, self.render_mode)

    def close(self) -> None:
        if self.render_mode == "human":
            from .render import close_windows

            close_windows()


def parallel_env(scenario: str | Scenario = "paper-homogeneous", **kwargs: Any) -> AUVFormationEnv:
    """The ParallelEnv (PettingZoo's usual constructor name)."""
    return AUVFormationEnv(scenario, **kwargs)


def env(scenario: str | Scenario = "paper-homogeneous", **kwargs: Any):
    """The AEC form, converted from the ParallelEnv by PettingZoo's own wrapper."""
    return parallel_to_aec(AUVFormationEnv(scenario, **kwargs))
