"""The task's per-step work on the ``numba`` backend: the observation, the true metrics and the
reward terms, each one compiled call (:mod:`auv_formation_env.kernels`), returning what the
numpy functions of :mod:`.observation` and :mod:`.reward` return, bit for bit
(tests/test_kernels_task.py)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..kernels import metrics as metrics_kernel
from ..kernels import observation as observation_kernel
from .observation import FLOAT32_MAX, ObservationLayout, SlotMap
from .reward import PAIRWISE_LIMIT, StepMetrics, nearest_distance
from .scenario import RewardWeights

#: The reward's terms, in :func:`~.reward.reward_terms`' order.
TERMS = ("formation_leader", "formation_neighbours", "velocity_consensus", "control_effort",
         "near_miss", "collision", "success")


@lru_cache(maxsize=64)
def _weights(weights: RewardWeights) -> np.ndarray:
    return np.array([getattr(weights, name) for name in TERMS], dtype=float)


def build_observation(layout: ObservationLayout, snapshot, slots: SlotMap,
                      dtype=np.float64) -> np.ndarray:
    """:func:`~.observation.build_observation`, compiled; with ``dtype=np.float32`` it is
    :func:`~.observation.as_float32` of it, written in one pass."""
    kernel = observation_kernel
    worlds, agents = snapshot.agent_position.shape[:2]
    out = np.empty((worlds, agents, kernel.OWN_SIZE + kernel.SLOT_SIZE * layout.slots),
                   dtype=dtype)
    limit = FLOAT32_MAX if out.dtype == np.float32 else np.inf
    view = snapshot.channel
    c = np.ascontiguousarray  # one layout whatever the batch size: one compiled signature
    kernel.build(c(snapshot.agent_position), c(snapshot.agent_velocity),
                 c(snapshot.agent_attitude), c(snapshot.agent_offset),
                 c(snapshot.reference_velocity), c(snapshot.reference_acceleration),
                 c(view.valid), c(view.age), c(view.weight), c(view.content),
                 c(view.own_at_send), c(snapshot.node_offset), slots.links, slots.present,
                 slots.senders, slots.from_leader, limit, out)
    return out


def metrics_and_rewards(snapshot, agent_nodes: np.ndarray, actions: np.ndarray,
                        weights: RewardWeights, collision_distance: float,
                        near_miss_distance: float, success_threshold: float):
    """``(StepMetrics, reward, terms)`` as :func:`~.reward.step_metrics` then
    :func:`~.reward.reward_terms` give them."""
    kernel = metrics_kernel
    pos = snapshot.node_position
    worlds, agents = snapshot.agent_position.shape[:2]
    values = np.empty((5, worlds, agents))
    pairwise = pos.shape[1] <= PAIRWISE_LIMIT
    c = np.ascontiguousarray  # one layout whatever the batch size: one compiled signature
    kernel.step_metrics(c(pos), c(snapshot.node_offset), c(snapshot.agent_position),
                        c(snapshot.agent_velocity), c(snapshot.agent_offset),
                        c(snapshot.reference_position), c(snapshot.reference_velocity),
                        c(snapshot.link_receivers), c(snapshot.link_senders),
                        c(snapshot.link_weights), c(agent_nodes), pairwise, values)
    if pos.shape[1] < 2:
        values[3] = np.inf
    elif not pairwise:
        values[3] = nearest_distance(pos)[:, agent_nodes]
    metrics = StepMetrics(values[0], values[1], values[2], values[3], values[4])
    w = _weights(weights)
    terms, total = np.empty((7, worlds, agents)), np.empty((worlds, agents))
    kernel.reward_terms(values, np.ascontiguousarray(actions, dtype=float), w,
                        collision_distance, near_miss_distance, success_threshold, terms, total)
    return metrics, total, dict(zip(TERMS, terms, strict=True))
