"""The task of a batch: neighbour slots, observations, reward terms, termination and truncation,
all read from the physics' :class:`~.physics.Snapshot` (dm_control's physics/task split).

Pure with respect to the physics: the task never changes the physics' state; its own state is the
slot map of each world's episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..task.observation import ObservationLayout, SlotMap, as_float32, build_observation
from ..task.reward import StepMetrics, reward_terms, step_metrics
from ..task.scenario import Scenario
from .episode import EpisodeSetup

#: How an episode ended ('' while it runs).
ENDINGS = ("horizon", "collision", "left_region")


@dataclass(frozen=True)
class Outcome:
    """The task's reading of one step, per world ``(worlds,)`` or per agent
    ``(worlds, agents)``."""

    reward: np.ndarray
    terms: dict[str, np.ndarray]
    metrics: StepMetrics
    collision: np.ndarray  # (worlds, agents)
    terminated: np.ndarray  # (worlds,)
    truncated: np.ndarray  # (worlds,)
    ended_by: np.ndarray  # (worlds,) str: '' (running), horizon, collision or left_region


class Task:
    """Slots, observation, reward and termination of ``worlds`` worlds."""

    def __init__(self, scenario: Scenario, worlds: int, agent_nodes: np.ndarray,
                 backend: str = "numpy", observation_dtype=np.float64):
        self.scenario, self.worlds, self.agent_nodes = scenario, worlds, agent_nodes
        self.backend = backend
        self.observation_dtype = np.dtype(observation_dtype)
        if self.observation_dtype not in (np.float64, np.float32):
            raise ValueError(f"observation_dtype: got {self.observation_dtype}; allowed: "
                             "float64 or float32")
        if backend == "numba":
            from ..task import compiled

            self._compiled = compiled
        self.layout = ObservationLayout(scenario.neighbour_slots)
        self.slots = SlotMap.empty(worlds, len(agent_nodes), scenario.neighbour_slots)

    def start(self, rows: np.ndarray, setups: list[EpisodeSetup]) -> None:
        for world, setup in zip(rows, setups, strict=True):
            self.slots.fill(int(world), setup.plan.receivers, setup.plan.senders,
                            self.agent_nodes)

    def observe(self, snapshot) -> np.ndarray:
        """Observations ``(worlds, agents, size)`` in ``observation_dtype`` (float32 ones are
        clipped to float32's range: :func:`~auv_formation_env.task.observation.as_float32`)."""
        if self.backend == "numba":
            return self._compiled.build_observation(self.layout, snapshot, self.slots,
                                                    self.observation_dtype)
        observation = build_observation(self.layout, snapshot, self.slots)
        return as_float32(observation) if self.observation_dtype == np.float32 else observation

    def outcome(self, snapshot, actions: np.ndarray) -> Outcome:
        s = self.scenario
        if self.backend == "numba":
            metrics, reward, terms = self._compiled.metrics_and_rewards(
                snapshot, self.agent_nodes, actions, s.rewards, s.collision_distance,
                s.near_miss_distance, s.success_threshold)
        else:
            metrics = step_metrics(snapshot, self.agent_nodes)
            reward, terms = reward_terms(metrics, actions, s.rewards, s.collision_distance,
                                         s.near_miss_distance, s.success_threshold)
        collision = metrics.min_separation < s.collision_distance
        lost = (metrics.distance_to_leader > s.region_radius).any(axis=1)
        collided = collision.any(axis=1) & s.terminate_on_collision
        terminated = lost | collided
        truncated = (snapshot.ticks >= s.max_steps) & ~terminated
        ended_by = np.full(self.worlds, "", dtype=object)
        ended_by[truncated] = "horizon"
        ended_by[lost] = "left_region"
        ended_by[collided] = "collision"
        return Outcome(reward, terms, metrics, collision, terminated, truncated, ended_by)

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
