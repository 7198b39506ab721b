"""True formation metrics, from the true state (never the observation): what the reward terms
(:mod:`.terms`) and the reports read. Termination is the task's (``core/task.py``).

Pure functions: they compute and keep nothing between calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepMetrics:
    """True per-agent quantities of one step, ``(batch, agents)`` unless stated."""

    formation_error: np.ndarray  # m, distance to the slot: leader + offset
    neighbour_error: np.ndarray  # m, mean relative-offset error to true graph neighbours
    velocity_error: np.ndarray  # m/s, |v_i - f|
    min_separation: np.ndarray  # m, to the nearest other vehicle (leader included)
    distance_to_leader: np.ndarray  # m, to the reference point (the virtual leader)


def step_metrics(snapshot, agent_nodes: np.ndarray) -> StepMetrics:
    """Metrics from the true positions and velocities of a physics snapshot.

    Neighbours are the links whose true weight is > 0 now (a reward may use the truth; the
    observation never does). Per-world link sets are padded; padding links have weight 0.
    """
    pos = snapshot.node_position
    nodes = pos.shape[1]
    agent_position = snapshot.agent_position
    reference_position = snapshot.reference_position[:, None, :]
    formation_error = formation_errors(snapshot)
    velocity_error = np.linalg.norm(
        snapshot.agent_velocity - snapshot.reference_velocity[:, None, :], axis=-1)

    receivers, senders = snapshot.link_receivers, snapshot.link_senders
    offsets = snapshot.node_offset
    rel = (_gather(pos, receivers) - _gather(pos, senders)) - (
        _gather(offsets, receivers) - _gather(offsets, senders))
    up = snapshot.link_weights > 0
    link_error = np.linalg.norm(rel, axis=-1) * up
    total = per_receiver_sum(link_error, receivers, nodes)
    count = per_receiver_sum(up.astype(float), receivers, nodes)
    neighbour_error = (total / np.maximum(count, 1))[:, agent_nodes]
    return StepMetrics(
        formation_error=formation_error,
        neighbour_error=neighbour_error,
        velocity_error=velocity_error,
        min_separation=nearest_distance(pos)[:, agent_nodes],
        distance_to_leader=np.linalg.norm(agent_position - reference_position, axis=-1),
    )


def formation_errors(snapshot) -> np.ndarray:
    """Each agent's distance to its slot (leader + offset), ``(batch, agents)``, m."""
    slot = snapshot.reference_position[:, None, :] + snapshot.agent_offset
    return np.linalg.norm(snapshot.agent_position - slot, axis=-1)


def _gather(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``values[w, index[w, l]]`` for ``values`` ``(worlds, nodes, d)``: ``(worlds, links, d)``
    (one flat fancy index, cheaper than ``take_along_axis``)."""
    worlds, nodes = values.shape[:2]
    return values.reshape(worlds * nodes, -1)[index + nodes * np.arange(worlds)[:, None]]


def per_receiver_sum(values: np.ndarray, receivers: np.ndarray, nodes: int) -> np.ndarray:
    """Sum ``(batch, links)`` values into their receiving nodes, ``(batch, nodes)``, with one
    ``bincount`` over every world (linear in links; no dense link-by-node matrix). ``receivers``
    is ``(links,)`` or per world ``(batch, links)``."""
    batch = values.shape[0]
    index = np.broadcast_to(receivers, values.shape) + nodes * np.arange(batch)[:, None]
    return np.bincount(index.ravel(), weights=values.ravel(),
                       minlength=batch * nodes).reshape(batch, nodes)


#: Above this many vehicles per world, nearest neighbours come from a k-d tree (O(n log n))
#: instead of all pairwise distances (O(n^2)).
PAIRWISE_LIMIT = 64


def nearest_distance(positions: np.ndarray) -> np.ndarray:
    """Distance from each vehicle to the nearest other vehicle of its world, ``(batch, n)``.

    Small worlds use all pairwise distances. Large ones use one k-d tree over every world at
    once, so no Python loop runs over worlds and the cost grows as n log n: each world is lifted
    along a fourth axis by ``world * lift``, with ``lift`` longer than any world's diameter, so a
    point of another world is always farther than every point of the vehicle's own. The three
    coordinates are not moved, and the distance returned is recomputed from the positions of the
    pair found with the pairwise formula, so a world's result does not depend on the other worlds
    of the batch and equals the pairwise result bit for bit.
    """
    batch, n = positions.shape[:2]
    if n < 2:
        return np.full((batch, n), np.inf)
    if n <= PAIRWISE_LIMIT:
        diff = positions[:, :, None, :] - positions[:, None, :, :]
        dist = np.sqrt(np.sum(diff * diff, axis=-1))
        idx = np.arange(n)
        dist[:, idx, idx] = np.inf
        return dist.min(axis=2)
    from scipy.spatial import cKDTree

    # A world's diameter is at most sqrt(3) times its largest per-axis span; twice that plus 1 m
    # is a lift no in-world nearest neighbour can reach.
    span = float((positions.max(axis=1) - positions.min(axis=1)).max())
    lift = 2.0 * math.sqrt(3.0) * span + 1.0
    lifted = np.empty((batch, n, 4))
    lifted[..., 0:3] = positions
    lifted[..., 3] = lift * np.arange(batch)[:, None]
    points = lifted.reshape(-1, 4)
    _, index = cKDTree(points).query(points, k=2)
    # The second hit is the nearest other point; where points coincide it may be the point
    # itself (its twin came first), and the distance is 0 either way.
    flat = positions.reshape(-1, 3)
    diff = flat - flat[index[:, 1]]
    return np.sqrt(np.sum(diff * diff, axis=-1)).reshape(batch, n)
