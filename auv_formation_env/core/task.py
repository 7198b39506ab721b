"""The task of a batch: neighbour slots, observations, reward terms, termination and truncation,
all read from the physics' :class:`~.physics.Snapshot` (dm_control's physics/task split).

Pure with respect to the physics: the task never changes the physics' state; its own state is the
slot map of each world's episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..task.observation import ObservationLayout, SlotMap, as_float32, build_observation
from ..task.reward import (
    PAIRWISE_LIMIT,
    STATEFUL_TERMS,
    TERMS,
    StepMetrics,
    action_rate_term,
    formation_errors,
    progress_term,
    reward_terms,
    step_metrics,
)
from ..task.scenario import Scenario
from ..validation import InputError
from .episode import EpisodeSetup

#: How an episode ended ('' while it runs).
ENDINGS = ("horizon", "collision", "left_region")
#: Rows of :attr:`Outcome.block`: the reward terms (:data:`~..task.reward.TERMS`), the metrics
#: (:class:`~..task.reward.StepMetrics`' fields) and the total reward.
BLOCK_ROWS = (*TERMS, "formation_error", "neighbour_error", "velocity_error", "min_separation",
              "distance_to_leader", "reward")
#: The rows an agent's info carries, in the info's order: every term, the formation error and
#: the nearest distance (one gather and one ``tolist`` give the API layer all of them).
INFO_ROWS = np.array([*range(len(TERMS)), BLOCK_ROWS.index("formation_error"),
                      BLOCK_ROWS.index("min_separation")])
_DISTANCE_TO_LEADER = BLOCK_ROWS.index("distance_to_leader")
_FORMATION_ERROR = BLOCK_ROWS.index("formation_error")
#: The compiled outcome's rows: the stateless terms, then the metrics from _METRICS_ROW (the
#: stateful terms between them are added by the task, in TERMS order).
_STATELESS = len(TERMS) - len(STATEFUL_TERMS)
assert TERMS[_STATELESS:] == STATEFUL_TERMS  # the kernel writes the leading, stateless rows
_PROGRESS, _ACTION_RATE = (TERMS.index(t) for t in STATEFUL_TERMS)
_METRICS_ROW = len(TERMS)


@dataclass(frozen=True)
class Outcome:
    """The task's reading of one step, per world ``(worlds,)`` or per agent
    ``(worlds, agents)``; the terms and metrics are rows of :attr:`block`, named on demand
    (the per-step path reads the block)."""

    reward: np.ndarray
    collision: np.ndarray  # (worlds, agents)
    terminated: np.ndarray  # (worlds,)
    truncated: np.ndarray  # (worlds,)
    ended_by: np.ndarray  # (worlds,) str: '' (running), horizon, collision or left_region
    block: np.ndarray  # (len(BLOCK_ROWS), worlds, agents), rows BLOCK_ROWS

    @property
    def terms(self) -> dict[str, np.ndarray]:
        return dict(zip(TERMS, self.block[:len(TERMS)], strict=True))

    @property
    def metrics(self) -> StepMetrics:
        return StepMetrics(*self.block[len(TERMS):-1])


class Task:
    """Slots, observation, reward and termination of ``worlds`` worlds.

    Its state is each world's slot map and, for the stateful reward terms
    (:data:`~..task.reward.STATEFUL_TERMS`), the last step's formation error and action.
    """

    def __init__(self, scenario: Scenario, worlds: int, agent_nodes: np.ndarray,
                 backend: str = "numpy", observation_dtype=np.float64):
        self.scenario, self.worlds, self.agent_nodes = scenario, worlds, agent_nodes
        self.backend = backend
        self.observation_dtype = np.dtype(observation_dtype)
        if self.observation_dtype not in (np.float64, np.float32):
            raise InputError(f"observation_dtype: got {self.observation_dtype}; allowed: "
                             "float64 or float32")
        s = scenario
        if backend == "numba":
            from ..kernels import metrics
            from ..task import compiled

            self._compiled, self._kernel = compiled, metrics.outcome
            self._weights = np.array([getattr(s.rewards, t) for t in TERMS[:_STATELESS]],
                                     dtype=float)
            self._settings = np.array([s.collision_distance, s.near_miss_distance,
                                       s.success_threshold, s.region_radius,
                                       float(s.terminate_on_collision), s.max_steps,
                                       PAIRWISE_LIMIT], dtype=float)
            self._agent_nodes = np.ascontiguousarray(agent_nodes, dtype=np.int64)
        self.layout = ObservationLayout(scenario.neighbour_slots)
        self.slots = SlotMap.empty(worlds, len(agent_nodes), scenario.neighbour_slots)
        agents = len(agent_nodes)
        # The stateful terms' memory, kept only for a term of nonzero weight (v2's; v1 keeps
        # nothing). An episode's first step has no previous action: its tick is then 1.
        self._progress = s.rewards.formation_progress != 0.0
        self._rate = s.rewards.action_rate != 0.0
        self._previous_error = np.zeros((worlds, agents)) if self._progress else None
        self._previous_actions = np.zeros((worlds, agents, 3)) if self._rate else None
        # While no world has ended, every step's ended_by is this one read-only array.
        self._running = np.full(worlds, "", dtype=object)
        self._running.flags.writeable = False

    def start(self, rows: np.ndarray, setups: list[EpisodeSetup], snapshot) -> None:
        """New episodes in ``rows``: their slot maps, and the stateful terms' memory from the
        reset state (the progress term's first step measures from the initial error)."""
        for world, setup in zip(rows, setups, strict=True):
            self.slots.fill(int(world), setup.plan.receivers, setup.plan.senders,
                            self.agent_nodes)
        if self._progress:
            self._previous_error[rows] = formation_errors(snapshot)[rows]

    def _remember(self, formation_error: np.ndarray, actions: np.ndarray) -> None:
        """The step's formation error (a copy: the block it is a row of is handed out) and
        action (the world's own clipped array, new each step), for the next step's terms."""
        if self._progress:
            self._previous_error = formation_error.copy()
        if self._rate:
            self._previous_actions = actions

    def observe(self, snapshot) -> np.ndarray:
        """Observations ``(worlds, agents, size)`` in ``observation_dtype`` (float32 ones are
        clipped to float32's range: :func:`~auv_formation_env.task.observation.as_float32`)."""
        if self.backend == "numba":
            return self._compiled.build_observation(self.layout, snapshot, self.slots,
                                                    self.observation_dtype)
        observation = build_observation(self.layout, snapshot, self.slots)
        return as_float32(observation) if self.observation_dtype == np.float32 else observation

    def outcome(self, snapshot, actions: np.ndarray) -> Outcome:
        if self.backend == "numba":
            return self._compiled_outcome(snapshot, actions)
        s = self.scenario
        metrics = step_metrics(snapshot, self.agent_nodes)
        reward, terms = reward_terms(metrics, actions, s.rewards, s.collision_distance,
                                     s.near_miss_distance, s.success_threshold,
                                     self._previous_error, self._previous_actions,
                                     snapshot.ticks > 1)
        self._remember(metrics.formation_error, actions)
        collision = metrics.min_separation < s.collision_distance
        lost, collided = self._lost_and_collided(metrics.distance_to_leader, collision)
        terminated = lost | collided
        truncated = (snapshot.ticks >= s.max_steps) & ~terminated
        ended_by = self._ended_by(terminated, truncated, lost, collided)
        block = np.stack((*terms.values(), metrics.formation_error, metrics.neighbour_error,
                          metrics.velocity_error, metrics.min_separation,
                          metrics.distance_to_leader, reward))
        return Outcome(reward, collision, terminated, truncated, ended_by, block)

    def _compiled_outcome(self, snapshot, actions: np.ndarray) -> Outcome:
        """:meth:`outcome` in one compiled call (:func:`~..kernels.metrics.outcome`); the
        arrays are new each step (a step's result may be kept), the constants are not."""
        worlds, agents = self.worlds, len(self.agent_nodes)
        block = np.empty((len(BLOCK_ROWS), worlds, agents))
        collision = np.empty((worlds, agents), dtype=bool)
        terminated, truncated = np.empty(worlds, dtype=bool), np.empty(worlds, dtype=bool)
        ended = self._kernel(
            snapshot.node_position, snapshot.node_offset, snapshot.agent_position,
            snapshot.agent_velocity, snapshot.agent_offset, snapshot.reference_position,
            snapshot.reference_velocity, snapshot.link_receivers, snapshot.link_senders,
            snapshot.link_weights, self._agent_nodes, snapshot.ticks, actions, self._weights,
            self._settings, block, _METRICS_ROW, collision, terminated, truncated)
        if self._progress or self._rate:
            self._add_stateful_terms(block, actions, snapshot.ticks)
        else:  # v1: the stateful rows hold 0 and the total is the stateless sum
            block[_STATELESS:len(TERMS)] = 0.0
        ended_by = self._running
        if ended:
            ended_by = self._ended_by(terminated, truncated, *self._lost_and_collided(
                block[_DISTANCE_TO_LEADER], collision))
        return Outcome(block[-1], collision, terminated, truncated, ended_by, block)

    def _add_stateful_terms(self, block: np.ndarray, actions: np.ndarray,
                            ticks: np.ndarray) -> None:
        """The stateful terms into ``block`` and its total, after the compiled stateless ones
        and in the reference's order (so the sums are the reference's bit for bit); a term of
        weight 0 is left at 0 (adding it would not change the total)."""
        rewards = self.scenario.rewards
        error = block[_FORMATION_ERROR]
        block[_PROGRESS] = progress_term(rewards, self._previous_error, error) \
            if self._progress else 0.0
        block[_ACTION_RATE] = action_rate_term(rewards, self._previous_actions, actions,
                                               ticks > 1) if self._rate else 0.0
        if self._progress:
            block[-1] += block[_PROGRESS]
        if self._rate:
            block[-1] += block[_ACTION_RATE]
        self._remember(error, actions)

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
