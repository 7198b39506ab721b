"""``BatchedWorld``: ``batch`` independent worlds of one scenario, stepped together.

``step`` composes, in order: the action adapter and the vehicle dynamics, the (virtual) leader on
its reference path, the links and the channel (:class:`~.physics.Physics`), then the task:
observation, reward terms, termination and truncation (:class:`~.task.Task`). The ParallelEnv is
its batch-of-one view and the SB3 VecEnv its many-world view; nothing here makes per-agent dicts.

Each world has its own episode seed, drawn conditions, graph, clock and end, and world w of a
batch is, bit for bit, the episode its seed gives in a batch of one: every random draw of an
episode comes from its own seed (:mod:`.episode`, and the counter-based channel draws), and no
step mixes worlds. :meth:`reset_worlds` restarts some worlds while the others go on.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..backend import pick, resolve_backend, threads
from ..task.observation import ObservationLayout
from ..task.scenario import Scenario, scenario_to_dict
from ..validation import InputError
from .episode import EpisodeSetup, check_slots_for_every_draw, setup_episode
from .fleet import CHECK_ACTIONS
from .physics import PHYSICS, Snapshot, scenario_max_delay
from .pickling import dumps, loads
from .seeding import SEED_LIMIT, check_seed
from .task import TASK


@dataclass(frozen=True)
class StepResult:
    """Arrays of one batched step; per-agent arrays are ``(batch, agents)``."""

    observation: np.ndarray  # (batch, agents, obs_size)
    reward: np.ndarray
    terminated: np.ndarray  # (batch,) a world's team ends together
    truncated: np.ndarray  # (batch,)
    formation_error: np.ndarray
    min_separation: np.ndarray
    collision: np.ndarray
    ended_by: np.ndarray  # (batch,) '' while running, else horizon, collision or left_region
    #: ``(rows, batch, agents)``: the reward terms, metrics and total reward as rows
    #: (:attr:`rows`), so that per-agent numbers leave in one conversion.
    block: np.ndarray
    #: The task's reward terms, in the block's first rows (:attr:`~.task.Task.terms`).
    term_names: tuple[str, ...]

    @property
    def terms(self) -> dict[str, np.ndarray]:
        """Each weighted reward term ``(batch, agents)`` by name (they sum to the reward)."""
        names = self.term_names
        return dict(zip(names, self.block[:len(names)], strict=True))


#: Most memory the worlds of one batch may hold together (bytes, estimated by
#: :func:`world_bytes`): the upper bound on ``batch``, unless ``$AUV_FORMATION_BATCH_GIB`` sets
#: another (GiB; for a machine with more memory).
BATCH_MEMORY_LIMIT = 16 * 2**30


def batch_memory_limit() -> int:
    """:data:`BATCH_MEMORY_LIMIT`, or ``$AUV_FORMATION_BATCH_GIB`` GiB when it is set."""
    text = os.environ.get("AUV_FORMATION_BATCH_GIB", "").strip()
    if not text:
        return BATCH_MEMORY_LIMIT
    try:
        gib = float(text)
    except ValueError:
        gib = -1.0
    if not (math.isfinite(gib) and gib > 0):
        raise InputError(f"AUV_FORMATION_BATCH_GIB: got {text!r}; allowed: a positive number "
                         "of GiB")
    return int(gib * 2**30)


def world_bytes(scenario: Scenario) -> int:
    """Estimated memory of one world: its channel's history (:attr:`Scenario.channel_bytes`)
    and its per-step arrays (state, observations and the buffers around them, about four float64
    copies of an observation-sized row per agent)."""
    agents = scenario.n_followers + int(scenario.leader == "agent")
    row = ObservationLayout(scenario.neighbour_slots, scenario.observation_blocks).size + 64
    return scenario.channel_bytes + agents * row * 8 * 4


#: Scenario fields a world may set for itself (its conditions); every other field is shared by
#: the worlds of a batch, because the arrays and the task are.
CONDITIONS = ("name", "description", "delay", "loss", "topology", "randomisation")


class BatchedWorld:
    """``batch`` worlds of one scenario; see the module docstring.

    Args:
        scenario: the scenario of every world, or the shared one when ``conditions`` is given.
        batch: number of worlds.
        conditions: optionally one scenario per world, differing from ``scenario`` only in their
            conditions (:data:`CONDITIONS`: delay and loss models, graph, randomisation), so that
            one batch can run several delays and graphs at once (the evaluation does).
        backend: "numpy" (the reference) or "numba" (compiled per-step kernels); None reads
            ``$AUV_FORMATION_BACKEND`` (:mod:`auv_formation_env.backend`).
        observation_dtype: float64, or float32 for a policy network (the SB3 VecEnv's): the
            observations are then written in float32 directly, clipped to its range.
    """

    def __init__(self, scenario: Scenario, batch: int = 1,
                 conditions: Sequence[Scenario] | None = None, backend: str | None = None,
                 observation_dtype=np.float64):
        if not (isinstance(batch, int) and not isinstance(batch, bool) and batch >= 1):
            raise InputError(f"batch: got {batch!r}; allowed: an integer >= 1")
        self.scenario = scenario
        self.batch = batch
        self.backend = resolve_backend(backend)
        threads()  # $AUV_FORMATION_THREADS is checked whatever the model (a bad value is input)
        self.conditions = self._check_conditions(scenario, batch, conditions)
        per_world = max(world_bytes(v) for v in {id(v): v for v in self.conditions}.values())
        limit = batch_memory_limit()
        if batch * per_world > limit:
            raise InputError(
                f"batch (n_envs): got {batch}: a world of this scenario holds about "
                f"{per_world / 2**20:.3g} MiB (its channel history and step arrays), "
                f"{batch * per_world / 2**30:.3g} GiB in all; allowed: at most "
                f"{limit // per_world} worlds ({limit / 2**30:g} GiB; "
                "$AUV_FORMATION_BATCH_GIB sets another bound)")
        self.lead_agent = scenario.leader == "agent"
        self.n_agents = scenario.n_followers + int(self.lead_agent)
        # Agent a is graph node a + 1 (followers) or a (when the leader is agent 0).
        self.agent_nodes = np.arange(self.n_agents) + (0 if self.lead_agent else 1)
        for variant in {id(v): v for v in self.conditions}.values():
            check_slots_for_every_draw(variant, self.agent_nodes)
        max_delay = max(map(scenario_max_delay, self.conditions))
        # The backend is resolved once, here: each part's form is picked (backend.pick).
        self.physics = pick(PHYSICS, self.backend, "the physics")(
            scenario, batch, self.agent_nodes, self.lead_agent, max_delay=max_delay,
            backend=self.backend)
        self.task = pick(TASK, self.backend, "the task")(
            scenario, batch, self.agent_nodes, self.backend, observation_dtype)
        self._check_actions = pick(CHECK_ACTIONS, self.backend, "the action check")
        self._formation_error = self.task.row("formation_error")
        self._min_separation = self.task.row("min_separation")
        self.layout = self.task.layout
        self.episodes: list[EpisodeSetup | None] = [None] * batch
        self._observation: np.ndarray | None = None

    @staticmethod
    def _check_conditions(scenario: Scenario, batch: int,
                          conditions: Sequence[Scenario] | None) -> list[Scenario]:
        if conditions is None:
            return [scenario] * batch
        conditions = list(conditions)
        if len(conditions) != batch:
            raise InputError(f"conditions: got {len(conditions)} scenarios; allowed: one per "
                             f"world ({batch})")
        shared = {k: v for k, v in scenario_to_dict(scenario).items() if k not in CONDITIONS}
        for w, variant in enumerate(conditions):
            if not isinstance(variant, Scenario):
                raise InputError(f"conditions[{w}]: got {type(variant).__name__}; allowed: a "
                                 "Scenario")
            mine = scenario_to_dict(variant)
            differ = sorted(k for k, v in shared.items() if mine[k] != v)
            if differ:
                raise InputError(f"conditions[{w}]: differs from the batch's scenario in "
                                 f"{', '.join(differ)}; allowed: only {', '.join(CONDITIONS)}")
        return conditions

    # -- pickling (kernels re-bound on load, :mod:`.pickling`) ----------------------------------

    def __getstate__(self) -> dict:
        return {"world": dumps(self.__dict__)}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(loads(state["world"]))

    # -- episodes ------------------------------------------------------------------------------

    def reset(self, seeds: int | Sequence[int] | None = None) -> np.ndarray:
        """Start an episode in every world: ``seeds`` is one seed per world, or one seed s (world
        w gets s + w), or None (fresh OS entropy per world). Returns ``(batch, agents, obs)``."""
        if seeds is None:
            root = np.random.SeedSequence()
            seeds = [int(v) for v in root.generate_state(self.batch, np.uint64) >> np.uint64(1)]
        elif isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
            start = check_seed(seeds)
            seeds = [start + w for w in range(self.batch)]
        return self.reset_worlds(np.arange(self.batch), seeds)

    def reset_worlds(self, worlds: Sequence[int] | np.ndarray, seeds: Sequence[int]) -> np.ndarray:
        """Start new episodes in the given worlds (indices, or a bool mask over the batch) with
        the given seeds; the other worlds keep their state. Returns every world's observation."""
        worlds = np.asarray(worlds)
        rows = np.nonzero(worlds)[0] if worlds.dtype == bool else worlds.astype(np.int64)
        seeds = [check_seed(s, "seeds") for s in seeds]
        if len(seeds) != len(rows) or any(s is None for s in seeds):
            raise InputError(f"seeds: got {len(seeds)}; allowed: one integer seed in [0, "
                             f"{SEED_LIMIT}) per world reset ({len(rows)})")
        if len(rows) == 0:
            return self.observation
        setups = [setup_episode(self.conditions[int(w)], s, self.agent_nodes, self.lead_agent)
                  for w, s in zip(rows, seeds, strict=True)]
        for world, setup in zip(rows, setups, strict=True):
            self.episodes[int(world)] = setup
        snapshot = self.physics.start(rows, setups)
        self.task.start(rows, setups, snapshot)
        observation = self.task.observe(snapshot)
        if self._observation is None:
            self._observation = observation
        else:  # a new array: a StepResult already handed out keeps its terminal observations
            self._observation = self._observation.copy()
            self._observation[rows] = observation[rows]
        return self._observation

    @property
    def observation(self) -> np.ndarray:
        if self._observation is None:
            raise RuntimeError("observation read before reset()")
        return self._observation

    # -- one step ------------------------------------------------------------------------------

    def step(self, actions: np.ndarray, agent_names: list[str] | None = None) -> StepResult:
        """Advance every world one control step with ``actions`` ``(batch, agents, 3)``."""
        expected = (self.batch, self.n_agents, 3)
        actions = np.asarray(actions)
        if actions.shape != expected:
            raise InputError(f"actions: got shape {actions.shape}; allowed: {expected}")
        if actions.dtype.kind not in "biuf":
            raise InputError(f"actions: got dtype {actions.dtype}; allowed: real numbers")
        actions = self._check_actions(actions, agent_names)
        snapshot = self.physics.step(actions)
        outcome = self.task.outcome(snapshot, actions)
        self._observation = self.task.observe(snapshot)
        block, task = outcome.block, self.task
        return StepResult(self._observation, outcome.reward, outcome.terminated,
                          outcome.truncated, block[self._formation_error],
                          block[self._min_separation], outcome.collision, outcome.ended_by,
                          block, task.terms)

    # -- what users read -----------------------------------------------------------------------

    @property
    def snapshot(self) -> Snapshot:
        """The worlds' true state now; valid until the next step or reset (on numba one object
        updated in place): keep ``snapshot.copy()``."""
        if self.physics.snapshot is None:
            raise RuntimeError("snapshot read before reset()")
        return self.physics.snapshot

    @property
    def ticks(self) -> np.ndarray:
        """``(batch,)`` steps taken in each world's current episode."""
        return self.physics.ticks

    def episode_conditions(self) -> list[dict]:
        """One dict per world: the current episode's seed and drawn conditions."""
        if any(e is None for e in self.episodes):
            raise RuntimeError("episode_conditions() called before reset()")
        return [e.conditions() for e in self.episodes]

    def global_state(self) -> np.ndarray:
        return self.task.global_state(self.snapshot)

    @property
    def state_size(self) -> int:
        return self.task.state_size
