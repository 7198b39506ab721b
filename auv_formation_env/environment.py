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
from .core.task import ENDINGS, collision_pair
from .core.world import BatchedWorld
from .task.reward import step_metrics
from .task.scenario import Scenario, get_scenario
from .task.terms import reward_terms
from .validation import InputError

#: An action the dict did not hold (``dict.get``'s default in the action check).
_MISSING = object()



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
            ``$AUV_FORMATION_BACKEND`` (:mod:`auv_formation_env.backend`).
        observation_dtype: "float64" (the reference) or "float32" (for torch clients: the world
            writes the observations in float32, clipped to its range, as the VecEnv's).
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
    tensorize infos (TorchRL) carry them all. Because of that, a client that merges the reset's
    infos over the last step's (SuperSuit's vector wrappers) loses the last step's values; the
    ``final_ended_by``, ``final_end_time``, ``final_steps`` and ``final_formation_error``
    entries survive it: they hold the most recent episode end of this environment (from its
    last step on, through the reset after it; 0, -1, 0, -1 before the first end).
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
                 backend: str | None = None, observation_dtype: Any = "float64",
                 **overrides: Any):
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
        self.metadata = {**self.metadata, "name": env_name(self.scenario)}
        dtype = _observation_dtype(observation_dtype)
        self.world = BatchedWorld(self.scenario, batch=1, backend=backend,
                                  observation_dtype=dtype)
        self.layout = self.world.layout
        # The task's terms are fixed for the world's life: the info builder is chosen once.
        self._builtin_terms = self.world.task.terms == _INFO_TERMS
        followers = [f"follower_{i}" for i in range(self.scenario.n_followers)]
        self.possible_agents = (["leader"] if self.world.lead_agent else []) + followers
        self.agents: list[str] = []
        bound = np.inf
        self._observation_space = spaces.Box(-bound, bound, (self.layout.size,), dtype)
        self._action_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self.action_spaces = {a: self._action_space for a in self.possible_agents}
        self.state_space = spaces.Box(-bound, bound, (self.world.state_size,), np.float64)
        self._seeds = SeedStream()
        self._final = _no_final(len(self.possible_agents))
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
        observations = dict(zip(self.agents, list(observation[0].copy()), strict=True))
        snapshot = self.world.snapshot
        metrics = step_metrics(snapshot, self.world.agent_nodes)
        s = self.scenario
        _, terms = reward_terms(metrics, np.zeros((1, len(self.agents), 3)), s)
        self._steps = int(self.world.snapshot.ticks[0])
        columns = [terms[k][0].tolist() for k in self.world.task.terms] + [
            metrics.formation_error[0].tolist(), metrics.min_separation[0].tolist()]
        collision = (metrics.min_separation[0] < s.collision_distance).tolist()
        return observations, self._infos(columns, collision)

    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset()")
        batch = self._action_array(actions)
        result = self.world.step(batch[None], agent_names=self.agents)
        if self.record:
            self._history.append(self._frame())
        names = self.agents
        # The world's observation array is new each step and never written again: each agent
        # gets its own row of it, with no copy.
        observations = dict(zip(names, list(result.observation[0]), strict=True))
        rewards = dict(zip(names, result.reward[0].tolist(), strict=True))
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        terminations = dict.fromkeys(names, terminated)
        truncations = dict.fromkeys(names, truncated)
        self._steps = int(self.world.ticks[0])
        task = self.world.task
        columns = result.block[task.info_rows, 0].tolist()
        end = None
        if terminated or truncated:
            end = self.end_info(result.ended_by[0])
            self._final = _final(end, columns[len(task.terms)])
        infos = self._infos(columns, result.collision[0].tolist())
        if end is not None:
            for info in infos.values():
                info.update(end)
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _infos(self, columns: list[list], collision: list[bool]) -> dict:
        """The agents' infos (:func:`_infos`, or :func:`_named_infos` where terms beyond the
        built-in ones are registered)."""
        if self._builtin_terms:
            return _infos(self.agents, columns, collision, self._steps, self._final)
        return _named_infos(self.agents, self.world.task.terms, columns, collision, self._steps,
                            self._final)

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

    def _action_array(self, actions) -> np.ndarray:
        """The actions dict as ``(agents, 3)`` floats; anything else is a ``ValueError``.

        One dict lookup per agent and one conversion; the checks that name what is wrong run
        only when something is (so they may take longer)."""
        if not isinstance(actions, dict):
            raise InputError(f"actions: got {type(actions).__name__}; allowed: a dict from "
                             f"agent name to an array of 3 numbers ({', '.join(self.agents)})")
        agents = self.agents
        # .get, not [ ]: a defaultdict would fill in (and insert) what is missing
        values = [actions.get(a, _MISSING) for a in agents]
        if len(actions) != len(agents) or any(v is _MISSING for v in values):
            known = set(agents)
            unknown = [a for a in actions if a not in known]
            if unknown:
                raise InputError(f"actions: unknown agent{'s' if len(unknown) > 1 else ''} "
                                 f"{', '.join(map(repr, unknown))}; allowed: "
                                 f"{', '.join(agents)}")
            raise InputError(f"actions: missing for "
                             f"{', '.join(a for a in agents if a not in actions)}")
        try:
            array = np.array(values)
        except (ValueError, TypeError):  # ragged: named below
            array = None
        if array is not None and array.shape == (len(agents), 3) and array.dtype.kind in "biuf":
            return array.astype(float, copy=False)  # real triples: one conversion
        rows = []
        for a in agents:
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
        """The true state of the world now (a :class:`~.core.physics.Snapshot` of batch one).

        Valid until the next step or reset: on the numba backend it is the same object, updated
        in place, every step; keep ``snapshot.copy()`` to keep it."""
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


def env_name(scenario: Scenario, version: int = 1) -> str:
    """PettingZoo-style versioned name, one per preset and version
    (``auv_formation_paper_homogeneous_v1``; the unversioned constructor's is v1's)."""
    stem = "".join(c if c.isalnum() else "_" for c in (scenario.name or "custom")).lower()
    return f"auv_formation_{stem}_v{version}"


def parallel_env(scenario: str | Scenario = "paper-homogeneous", **kwargs: Any) -> AUVFormationEnv:
    """The ParallelEnv (PettingZoo's usual constructor name)."""
    return AUVFormationEnv(scenario, **kwargs)


def env(scenario: str | Scenario = "paper-homogeneous", **kwargs: Any):
    """The AEC form, converted from the ParallelEnv by PettingZoo's own wrapper."""
    return parallel_to_aec(AUVFormationEnv(scenario, **kwargs))


def _observation_dtype(value: Any) -> np.dtype:
    try:
        dtype = np.dtype(value)
    except TypeError:
        dtype = None
    if dtype not in (np.float64, np.float32):
        raise InputError(f"observation_dtype: got {value!r}; allowed: float64 or float32")
    return dtype


def _no_final(agents: int) -> tuple:
    """The ``final_*`` info entries before any episode has ended."""
    return 0, -1.0, 0, [-1.0] * agents


def _final(end: dict, formation_error: list[float]) -> tuple:
    """The ``final_*`` info entries of an episode end (``end_info`` and each agent's error)."""
    return end["ended_by"], end["end_time"], end["steps"], formation_error


def _infos(names: list[str], columns: list[list], collision: list[bool], steps: int,
           final: tuple) -> dict:
    """One info per agent from per-field lists (the reward terms in :data:`_INFO_TERMS` order, the
    formation error and the nearest distance): the same keys at reset and at every step, all
    numbers, so that clients that build their info specs from reset (TorchRL) carry every one
    of them. A dict display with constant keys is the cheapest dict CPython builds, so the keys
    are spelled out (tests/test_env.py checks them against the terms)."""
    final_by, final_time, final_steps, _ = final
    return dict(zip(names, [
        {"reward_formation_leader": t0, "reward_formation_neighbours": t1,
         "reward_velocity_consensus": t2, "reward_control_effort": t3, "reward_near_miss": t4,
         "reward_collision": t5, "reward_success": t6, "reward_formation_progress": t7,
         "reward_action_rate": t8, "formation_error": error,
         "min_separation": separation, "collision": hit, "steps": steps,
         "ended_by": 0,  # an index into ENDINGS: still running
         "end_time": -1.0,  # s; -1 while the episode runs
         "collision_pair": [-1, -1],
         # the most recent episode end (they survive SuperSuit's merge of the reset's infos)
         "final_ended_by": final_by, "final_end_time": final_time, "final_steps": final_steps,
         "final_formation_error": final_error}
        for t0, t1, t2, t3, t4, t5, t6, t7, t8, error, separation, hit, final_error
        in zip(*columns, collision, final[3], strict=True)], strict=True))



#: The reward terms :func:`_infos` spells out (the built-in ones, in the registry's order).
_INFO_TERMS = ("formation_leader", "formation_neighbours", "velocity_consensus",
               "control_effort", "near_miss", "collision", "success", "formation_progress",
               "action_rate")


def _named_infos(names: list[str], terms: tuple[str, ...], columns: list[list],
                 collision: list[bool], steps: int, final: tuple) -> dict:
    """:func:`_infos` for any registered terms: the same keys, ``reward_<term>`` for each of
    ``terms``, built by name (slower; only where terms beyond the built-in ones exist)."""
    final_by, final_time, final_steps, final_errors = final
    k = len(terms)
    out = {}
    for a, name in enumerate(names):
        info = {f"reward_{t}": columns[i][a] for i, t in enumerate(terms)}
        info.update({"formation_error": columns[k][a], "min_separation": columns[k + 1][a],
                     "collision": collision[a], "steps": steps, "ended_by": 0,
                     "end_time": -1.0, "collision_pair": [-1, -1],
                     "final_ended_by": final_by, "final_end_time": final_time,
                     "final_steps": final_steps, "final_formation_error": final_errors[a]})
        out[name] = info
    return out
