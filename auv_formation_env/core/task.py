"""The task of a batch: neighbour slots, observations, reward terms, termination and truncation,
all read from the physics' :class:`~.physics.Snapshot` (dm_control's physics/task split).

Pure with respect to the physics: the task never changes the physics' state; its own state is the
slot map of each world's episode and the stateful reward terms' memories.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..backend import Forms
from ..task.observation import (
    ObservationLayout,
    SlotMap,
    as_float32,
    build_observation,
    fill_blocks,
)
from ..task.observation_blocks import OBSERVATION_BLOCKS
from ..task.reward import StepMetrics, step_metrics
from ..task.scenario import Scenario
from ..task.terms import REWARD_TERMS, TermStep
from ..validation import InputError
from .episode import EpisodeSetup

#: How an episode ended: ``infos[agent]["ended_by"]`` is an index into it (0 while it runs), the
#: evaluation's CSV one of its names after "running".
ENDINGS = ("running", "horizon", "collision", "left_region")
#: The metric rows of a block (:class:`~..task.reward.StepMetrics`' fields), after the terms.
METRIC_ROWS = tuple(f.name for f in fields(StepMetrics))


def block_rows(terms: tuple[str, ...]) -> tuple[str, ...]:
    """Rows of :attr:`Outcome.block`: the reward terms, the metrics and the total reward."""
    return (*terms, *METRIC_ROWS, "reward")


#: The reward terms registered when the package was imported (the built-in ones, and any a
#: module of the package adds); a task reads the registry when it is made (:attr:`Task.terms`).
TERMS = REWARD_TERMS.names()
#: :func:`block_rows` of :data:`TERMS`.
BLOCK_ROWS = block_rows(TERMS)


@dataclass(frozen=True)
class Outcome:
    """The task's reading of one step, per world ``(worlds,)`` or per agent
    ``(worlds, agents)``; the terms and metrics are rows of :attr:`block` (the task's
    :attr:`Task.block_rows`)."""

    reward: np.ndarray
    collision: np.ndarray  # (worlds, agents)
    terminated: np.ndarray  # (worlds,)
    truncated: np.ndarray  # (worlds,)
    ended_by: np.ndarray  # (worlds,) str: '' (running), horizon, collision or left_region
    block: np.ndarray  # (len(block_rows), worlds, agents)


class Task:
    """Slots, observation, reward and termination of ``worlds`` worlds.

    Its reward is the registered terms (:data:`~..task.terms.REWARD_TERMS`, read once, here);
    its state is each world's slot map and, for a stateful term of nonzero weight, that term's
    memory (the previous step's formation error, action, ...), one row per world.
    """

    def __init__(self, scenario: Scenario, worlds: int, agent_nodes: np.ndarray,
                 backend: str = "numpy", observation_dtype=np.float64):
        self.scenario, self.worlds, self.agent_nodes = scenario, worlds, agent_nodes
        self.backend = backend
        self.observation_dtype = np.dtype(observation_dtype)
        if self.observation_dtype not in (np.float64, np.float32):
            raise InputError(f"observation_dtype: got {self.observation_dtype}; allowed: "
                             "float64 or float32")
        self.layout = ObservationLayout(scenario.neighbour_slots, scenario.observation_blocks)
        self._blocks = [OBSERVATION_BLOCKS.resolve(name, backend)(scenario)
                        for name in self.layout.blocks]
        self.slots = SlotMap.empty(worlds, len(agent_nodes), scenario.neighbour_slots)
        #: The reward terms of this task, in the order they are summed, and the block's rows.
        self.terms = REWARD_TERMS.names()
        self.block_rows = block_rows(self.terms)
        #: Rows an agent's info carries, in the info's order: every term, the formation error
        #: and the nearest distance (one gather and one ``tolist`` give the API all of them).
        self.info_rows = np.array([*range(len(self.terms)), self.row("formation_error"),
                                   self.row("min_separation")])
        weights = scenario.rewards
        unknown = sorted(set(dict(weights.extra)) - set(self.terms))
        if unknown:  # a scenario made where a term was registered, run where it is not
            raise InputError(f"rewards.extra: got {', '.join(map(repr, unknown))}; allowed: "
                             f"registered terms ({', '.join(self.terms)}); import the module "
                             "that registers it in this process")
        #: ``(row, term)`` of each term, built with its weight.
        self._terms = [(k, REWARD_TERMS.get(name)(weights.weight(name)))
                       for k, name in enumerate(self.terms)]
        # Memory only for a stateful term of nonzero weight (v2's; v1 keeps none).
        self._memory = {t.name: None for _, t in self._terms if t.stateful and t.weight != 0.0}
        # While no world has ended, every step's ended_by is this one read-only array.
        self._running = np.full(worlds, "", dtype=object)
        self._running.flags.writeable = False

    def row(self, name: str) -> int:
        """The block row called ``name`` (a term, a metric or "reward")."""
        return self.block_rows.index(name)

    def start(self, rows: np.ndarray, setups: list[EpisodeSetup], snapshot) -> None:
        """New episodes in ``rows``: their slot maps, and the stateful terms' memories from the
        reset state (the progress term's first step measures from the initial error)."""
        for world, setup in zip(rows, setups, strict=True):
            self.slots.fill(int(world), setup.plan.receivers, setup.plan.senders,
                            self.agent_nodes)
        for _, term in self._terms:
            if term.name in self._memory:
                fresh, kept = term.initial(snapshot), self._memory[term.name]
                if kept is None:
                    self._memory[term.name] = np.array(fresh)
                else:  # a copy: the kept array may be one a step handed out
                    kept = kept.copy()
                    kept[rows] = fresh[rows]
                    self._memory[term.name] = kept

    def observe(self, snapshot) -> np.ndarray:
        """Observations ``(worlds, agents, size)`` in ``observation_dtype`` (float32 ones are
        clipped to float32's range: :func:`~auv_formation_env.task.observation.as_float32`)."""
        observation = build_observation(self.layout, snapshot, self.slots)
        if self._blocks:
            fill_blocks(observation, self.layout, self._blocks, snapshot)
        return as_float32(observation) if self.observation_dtype == np.float32 else observation

    def _term_values(self, step: TermStep, terms) -> list[np.ndarray]:
        """Each of ``terms`` (``(row, term)``) at ``step``, then every stateful term's memory
        moved on; a stateful term of weight 0 is 0 (it keeps no memory)."""
        memory = self._memory
        values = [term(step, memory.get(term.name)) if term.name in memory or not term.stateful
                  else np.zeros(step.metrics.formation_error.shape) for _, term in terms]
        for _, term in terms:
            if term.name in memory:
                memory[term.name] = term.keep(step)
        return values

    def outcome(self, snapshot, actions: np.ndarray) -> Outcome:
        s = self.scenario
        metrics = step_metrics(snapshot, self.agent_nodes)
        terms = self._term_values(TermStep(metrics, actions, s, snapshot.ticks <= 1),
                                  self._terms)
        reward = sum(terms)
        collision = metrics.min_separation < s.collision_distance
        lost, collided = self._lost_and_collided(metrics.distance_to_leader, collision)
        terminated = lost | collided
        truncated = (snapshot.ticks >= s.max_steps) & ~terminated
        ended_by = self._ended_by(terminated, truncated, lost, collided)
        block = np.stack((*terms, metrics.formation_error, metrics.neighbour_error,
                          metrics.velocity_error, metrics.min_separation,
                          metrics.distance_to_leader, reward))
        return Outcome(reward, collision, terminated, truncated, ended_by, block)

    def _lost_and_collided(self, distance_to_leader, collision) -> tuple:
        """Per world: a vehicle left the region; a collision ends the episode (the compiled
        outcome applies the same rule in :func:`~..kernels.metrics.outcome`)."""
        s = self.scenario
        lost = (distance_to_leader > s.region_radius).any(axis=1)
        return lost, collision.any(axis=1) & s.terminate_on_collision

    def _ended_by(self, terminated, truncated, lost, collided) -> np.ndarray:
        """How each world's episode ended; only made when one did (object arrays are slow)."""
        if not (terminated.any() or truncated.any()):
            return self._running
        ended_by = np.full(self.worlds, "", dtype=object)
        ended_by[truncated] = "horizon"
        ended_by[lost] = "left_region"
        ended_by[collided] = "collision"
        return ended_by

    def global_state(self, snapshot) -> np.ndarray:
        """True state for centralised critics ``(worlds, 10 + 9 agents)``: time, the reference
        point's position and velocity, f'(t), then per agent its position, velocity and offset."""
        agents = np.concatenate((snapshot.agent_position, snapshot.agent_velocity,
                                 snapshot.agent_offset), axis=-1)
        return np.concatenate((snapshot.time[:, None], snapshot.reference_position,
                               snapshot.reference_velocity, snapshot.reference_acceleration,
                               agents.reshape(self.worlds, -1)), axis=1)

    @property
    def state_size(self) -> int:
        return 10 + 9 * len(self.agent_nodes)


def collision_pair(snapshot, world: int, agent_nodes: np.ndarray,
                   names: list[str]) -> list[str]:
    """The two closest vehicles of one world (agent names, or "virtual_leader"), for reports."""
    positions = snapshot.node_position[world]
    diff = positions[:, None, :] - positions[None, :, :]
    distance = np.sqrt(np.sum(diff * diff, axis=-1))
    np.fill_diagonal(distance, np.inf)
    label = {int(node): names[k] for k, node in enumerate(agent_nodes)}
    rows = list(agent_nodes)
    block = distance[np.ix_(rows, range(len(positions)))]
    a, b = np.unravel_index(np.argmin(block), block.shape)
    return sorted([label[int(rows[a])], label.get(int(b), "virtual_leader")])


#: The task's two forms (:mod:`.compiled_task`: the observation and the outcome compiled).
TASK = Forms(Task, "auv_formation_env.core.compiled_task:CompiledTask")
