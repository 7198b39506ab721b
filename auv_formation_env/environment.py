"""The PettingZoo ParallelEnv: the batch-of-one view of :class:`BatchedWorld`.

Agents are the followers, ``follower_0`` ... ``follower_{N-1}`` (graph nodes 1..N; node 0 is the
scripted virtual leader), plus ``leader`` (node 0) when the scenario's ``leader`` is "agent".
Dicts are made here, at the API boundary, and nowhere else.

Seeding follows Gymnasium: ``reset(seed=s)`` plays episode s; a later ``reset()`` plays the next
episode of the stream that s started (:mod:`.core.seeding`), so two environments seeded alike
stay identical over any number of unseeded resets.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils import parallel_to_aec

from .core.seeding import SeedStream
from .core.task import collision_pair
from .core.world import BatchedWorld
from .task.reward import reward_terms, step_metrics
from .task.scenario import Scenario, get_scenario
from .validation import InputError

#: Values of ``infos[agent]["ended_by"]``: an index into this tuple (0 while the episode runs).
ENDINGS = ("running", "horizon", "collision", "left_region")


class AUVFormationEnv(ParallelEnv):
    """Formation control of an AUV group over delayed, lossy acoustic links.

    Args:
        scenario: a preset name or a :class:`Scenario`.
        render_mode: None, "rgb_array" or "human".
        render_view: "top" (links coloured by message age) or "3d" (trajectories with depth).
        record: keep every step's true positions in :attr:`history` (rendering turns it on).
        max_cycles: end episodes by truncation after this many steps (PettingZoo's convention;
            None keeps the scenario's horizon).
        backend: "numpy" or "numba" (compiled per-step kernels); None reads
            ``$AUV_FORMATION_BACKEND`` (:mod:`auv_formation_env.kernels.backend`).
        **overrides: scenario fields to replace (sections as dicts).

    Observations follow :class:`~auv_formation_env.task.observation.ObservationLayout`
    (``env.layout.decode(obs)`` names the fields). Actions are ``Box(-1, 1, (3,))``, scaled as the
    fleet module documents; out-of-range values are clipped, NaN or inf raise ``ValueError``
    naming the agent. ``infos[agent]`` holds every weighted reward term (``reward_<name>``), the
    true ``formation_error`` (m), ``min_separation`` (m), ``collision`` and ``steps``, and how
    the episode ended: ``ended_by`` (an index into :data:`ENDINGS`: 0 while running, then
    horizon, collision or left_region), ``end_time`` (s; -1 while running) and
    ``collision_pair`` (the two agents' indices, -1 for the virtual leader or while none). The
    keys are the same at reset and at every step, and every value is a number, so clients that
    tensorize infos (TorchRL) carry them all.
    """

    metadata: ClassVar[dict] = {
        "name": "auv_formation_v1",
        "render_modes": ["rgb_array", "human"],
        "is_parallelizable": True,
        "render_fps": 10,
    }

    def __init__(self, scenario: str | Scenario = "paper-homogeneous",
                 render_mode: str | None = None, render_view: str = "top",
                 record: bool = False, max_cycles: int | None = None,
                 backend: str | None = None, **overrides: Any):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise InputError(f"render_mode: got {render_mode!r}; allowed: None, "
                             f"{', '.join(self.metadata['render_modes'])}")
        if render_view not in ("top", "3d"):
            raise InputError(f"render_view: got {render_view!r}; allowed: top, 3d")
        if max_cycles is not None:
            if isinstance(max_cycles, bool) or not isinstance(max_cycles, int) or max_cycles < 1:
                raise InputError(f"max_cycles: got {max_cycles!r}; allowed: None or an integer "
                                 ">= 1")
            base = get_scenario(scenario, **overrides)
            overrides = {**overrides, "duration": max_cycles * base.dt}
        self.render_mode = render_mode
        self.render_view = render_view
        self._renderer = None  # visual.render.Renderer, made on the first frame
        self.record = bool(record) or render_mode is not None
        self.scenario = get_scenario(scenario, **overrides)
        self.metadata = {**self.metadata, "name": _env_name(self.scenario)}
        self.world = BatchedWorld(self.scenario, batch=1, backend=backend)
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
        self._seeds = SeedStream()
        self._history: list[dict] = []
        self._started = False

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._seeds = SeedStream(seed)
        observation = self.world.reset([self._seeds.next()])
        self._started = True
        self.agents = list(self.possible_agents)
        self._history = [self._frame()] if self.record else []
        observations = {a: observation[0, i].copy() for i, a in enumerate(self.agents)}
        snapshot = self.world.snapshot
        metrics = step_metrics(snapshot, self.world.agent_nodes)
        s = self.scenario
        _, terms = reward_terms(metrics, np.zeros((1, len(self.agents), 3)), s.rewards,
                                s.collision_distance, s.near_miss_distance, s.success_threshold)
        self._steps = int(self.world.snapshot.ticks[0])
        infos = {a: self._info(terms, metrics.formation_error, metrics.min_separation,
                               metrics.min_separation < s.collision_distance, i)
                 for i, a in enumerate(self.agents)}
        return observations, infos

    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset()")
        batch = self._action_array(actions)
        result = self.world.step(batch[None], agent_names=self.agents)
        if self.record:
            self._history.append(self._frame())
        names = self.agents
        rows = result.observation[0].copy()  # one copy; each agent gets its own row of it
        observations = {a: rows[i] for i, a in enumerate(names)}
        rewards = dict(zip(names, result.reward[0].tolist(), strict=True))
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        terminations = dict.fromkeys(names, terminated)
        truncations = dict.fromkeys(names, truncated)
        self._steps = int(self.world.snapshot.ticks[0])
        lists = self._info_lists(result.terms, result.formation_error, result.min_separation,
                                 result.collision)
        infos = {a: self._info(*lists, i) for i, a in enumerate(names)}
        if terminated or truncated:
            end = self.end_info(result.ended_by[0])
            for info in infos.values():
                info.update(end)
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def end_info(self, ended_by: str) -> dict:
        """How and when the current episode ended, as the last step's info entries."""
        snapshot = self.world.snapshot
        out = {"ended_by": ENDINGS.index(str(ended_by)), "end_time": float(snapshot.time[0]),
               "steps": int(snapshot.ticks[0])}
        if ended_by == "collision":
            pair = collision_pair(snapshot, 0, self.world.agent_nodes, self.possible_agents)
            out["collision_pair"] = [self._index(a) for a in pair]
        return out

    def _index(self, name: str) -> int:
        return self.possible_agents.index(name) if name in self.possible_agents else -1

    def _info(self, terms, error, separation, collision, i) -> dict:
        """One agent's info: the same keys at reset and at every step, all numbers, so that
        clients that build their info specs from reset (TorchRL) carry every one of them.
        Arrays are turned into Python numbers once per step (:meth:`_info_lists`)."""
        if not isinstance(error, list):
            terms, error, separation, collision = self._info_lists(terms, error, separation,
                                                                   collision)
        info = {key: values[i] for key, values in terms}
        info["formation_error"] = error[i]
        info["min_separation"] = separation[i]
        info["collision"] = collision[i]
        info["steps"] = self._steps
        info["ended_by"] = 0  # an index into ENDINGS: still running
        info["end_time"] = -1.0  # s; -1 while the episode runs
        info["collision_pair"] = [-1, -1]
        return info

    @staticmethod
    def _info_lists(terms, error, separation, collision):
        """World 0's per-agent values as Python lists, for :meth:`_info`."""
        return ([(f"reward_{k}", v[0].tolist()) for k, v in terms.items()], error[0].tolist(),
                separation[0].tolist(), [bool(c) for c in collision[0].tolist()])

    def _action_array(self, actions) -> np.ndarray:
        """The actions dict as ``(agents, 3)`` floats; anything else is a ``ValueError``."""
        if not isinstance(actions, dict):
            raise InputError(f"actions: got {type(actions).__name__}; allowed: a dict from "
                             f"agent name to an array of 3 numbers ({', '.join(self.agents)})")
        unknown = [a for a in actions if a not in self.agents]
        if unknown:
            raise InputError(f"actions: unknown agent{'s' if len(unknown) > 1 else ''} "
                             f"{', '.join(map(repr, unknown))}; allowed: {', '.join(self.agents)}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise InputError(f"actions: missing for {', '.join(missing)}")
        values = [actions[a] for a in self.agents]
        if all(isinstance(v, np.ndarray) and v.shape == (3,) and v.dtype.kind in "biuf"
               for v in values):
            return np.array(values, dtype=float)  # real triples: one conversion, no checks left
        rows = []
        for a in self.agents:
            value = np.asarray(actions[a])
            if value.dtype.kind not in "biuf" or value.size != 3:
                raise InputError(f"action of {a}: got {actions[a]!r}; allowed: 3 real numbers")
            rows.append(value.astype(float).reshape(3))
        return np.stack(rows)

    def state(self) -> np.ndarray:
        if not self._started:
            raise RuntimeError("state() called before reset()")
        return self.world.global_state()[0].copy()

    def episode_conditions(self) -> dict:
        """The current episode's seed and drawn conditions (topology with its adjacency, delay
        and loss models with their parameters)."""
        if not self._started:
            raise RuntimeError("episode_conditions() called before reset()")
        return self.world.episode_conditions()[0]

    def slot_senders(self) -> np.ndarray:
        """``(agents, K)`` graph node whose messages fill each neighbour slot this episode, -1 for
        an empty slot (a diagnostic: the observation itself says nothing of a slot until a
        message has arrived)."""
        if not self._started:
            raise RuntimeError("slot_senders() called before reset()")
        slots = self.world.task.slots
        return np.where(slots.present[0], slots.senders[0], -1)

    @property
    def snapshot(self):
        """The true state of the world now (a :class:`~.core.physics.Snapshot` of batch one)."""
        return self.world.snapshot

    def _frame(self) -> dict:
        snapshot = self.world.snapshot
        nodes = np.concatenate((snapshot.node_position[0], snapshot.node_velocity[0]), axis=-1)
        return {"time": float(snapshot.time[0]), "leader": nodes[0].copy(),
                "followers": nodes[1:].copy(), "offsets": snapshot.node_offset[0, 1:].copy(),
                "reference": np.concatenate((snapshot.reference_position[0],
                                             snapshot.reference_velocity[0]))}

    @property
    def history(self) -> list[dict]:
        """True positions of this episode, one entry per step, when recording (``record=True`` or
        a render mode); empty otherwise."""
        return self._history

    def render(self):
        if self.render_mode is None:
            return None
        if not self._started:
            raise RuntimeError("render() called before reset()")
        if self._renderer is None:
            from .visual.render import Renderer

            self._renderer = Renderer(self.render_mode, self.render_view)
        return self._renderer.frame(self)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _env_name(scenario: Scenario) -> str:
    """PettingZoo-style versioned name, one per preset (``auv_formation_paper_homogeneous_v1``)."""
    stem = "".join(c if c.isalnum() else "_" for c in (scenario.name or "custom")).lower()
    return f"auv_formation_{stem}_v1"


def parallel_env(scenario: str | Scenario = "paper-homogeneous", **kwargs: Any) -> AUVFormationEnv:
    """The ParallelEnv (PettingZoo's usual constructor name)."""
    return AUVFormationEnv(scenario, **kwargs)


def env(scenario: str | Scenario = "paper-homogeneous", **kwargs: Any):
    """The AEC form, converted from the ParallelEnv by PettingZoo's own wrapper."""
    return parallel_to_aec(AUVFormationEnv(scenario, **kwargs))
