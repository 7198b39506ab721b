"""The true step metrics and reward terms (:mod:`auv_formation_env.task.reward`), compiled:
one pass over the agents, one over the links and one over the pairs of each world.

Sums run in the reference's order (three-entry norms left to right, per-receiver sums in link
order, the reward's terms in their listed order), so the results are the reference's bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def _norm3(a0, a1, a2):
    return math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)


@njit(cache=True, error_model="numpy")
def step_metrics(node_position, node_offset, agent_position, agent_velocity, agent_offset,
                 reference_position, reference_velocity, receivers, senders, link_weights,
                 agent_nodes, pairwise, out):
    """``out`` ``(5, worlds, agents)``: formation, neighbour and velocity errors, the nearest
    distance (only where ``pairwise``; else left for the caller) and the distance to the
    leader."""
    worlds, agents = agent_position.shape[0], agent_position.shape[1]
    nodes, links = node_position.shape[1], receivers.shape[1]
    total, count = np.empty(nodes), np.empty(nodes)
    nearest = np.empty(nodes)
    for b in range(worlds):
        for a in range(agents):
            out[0, b, a] = _norm3(
                agent_position[b, a, 0] - (reference_position[b, 0] + agent_offset[b, a, 0]),
                agent_position[b, a, 1] - (reference_position[b, 1] + agent_offset[b, a, 1]),
                agent_position[b, a, 2] - (reference_position[b, 2] + agent_offset[b, a, 2]))
            out[2, b, a] = _norm3(agent_velocity[b, a, 0] - reference_velocity[b, 0],
                                  agent_velocity[b, a, 1] - reference_velocity[b, 1],
                                  agent_velocity[b, a, 2] - reference_velocity[b, 2])
            out[4, b, a] = _norm3(agent_position[b, a, 0] - reference_position[b, 0],
                                  agent_position[b, a, 1] - reference_position[b, 1],
                                  agent_position[b, a, 2] - reference_position[b, 2])
        total[:] = 0.0
        count[:] = 0.0
        for k in range(links):
            i, j = receivers[b, k], senders[b, k]
            up = 1.0 if link_weights[b, k] > 0 else 0.0
            d0 = (node_position[b, i, 0] - node_position[b, j, 0]) - (
                node_offset[b, i, 0] - node_offset[b, j, 0])
            d1 = (node_position[b, i, 1] - node_position[b, j, 1]) - (
                node_offset[b, i, 1] - node_offset[b, j, 1])
            d2 = (node_position[b, i, 2] - node_position[b, j, 2]) - (
                node_offset[b, i, 2] - node_offset[b, j, 2])
            total[i] += _norm3(d0, d1, d2) * up
            count[i] += up
        for a in range(agents):
            node = agent_nodes[a]
            out[1, b, a] = total[node] / max(count[node], 1.0)
        if not pairwise:
            continue
        for i in range(nodes):
            best = np.inf
            for j in range(nodes):
                if j != i:
                    d = _norm3(node_position[b, i, 0] - node_position[b, j, 0],
                               node_position[b, i, 1] - node_position[b, j, 1],
                               node_position[b, i, 2] - node_position[b, j, 2])
                    best = min(best, d)
            nearest[i] = best
        for a in range(agents):
            out[3, b, a] = nearest[agent_nodes[a]]


@njit(cache=True, error_model="numpy")
def reward_terms(metrics, actions, weights, collision_distance, near_miss_distance,
                 success_threshold, terms, total):
    """``terms`` ``(7, worlds, agents)`` in ``reward_terms``' order, and their sum ``total``."""
    worlds, agents = actions.shape[0], actions.shape[1]
    for b in range(worlds):
        for a in range(agents):
            sep = metrics[3, b, a]
            effort = actions[b, a, 0] * actions[b, a, 0] + actions[b, a, 1] * actions[
                b, a, 1] + actions[b, a, 2] * actions[b, a, 2]
            terms[0, b, a] = -weights[0] * metrics[0, b, a]
            terms[1, b, a] = -weights[1] * metrics[1, b, a]
            terms[2, b, a] = -weights[2] * metrics[2, b, a]
            terms[3, b, a] = -weights[3] * effort
            terms[4, b, a] = -weights[4] * (1.0 if sep < near_miss_distance else 0.0)
            terms[5, b, a] = -weights[5] * (1.0 if sep < collision_distance else 0.0)
            terms[6, b, a] = weights[6] * (1.0 if metrics[0, b, a] < success_threshold else 0.0)
            acc = 0.0
            for t in range(7):
                acc = acc + terms[t, b, a]
            total[b, a] = acc


@njit(cache=True, error_model="numpy")
def nearest_sweep(node_position, agent_nodes, out):
    """``out`` ``(worlds, agents)``: each agent's distance to the nearest other vehicle of its
    world, for worlds too large for all pairs. The nodes are sorted along the axis of widest
    spread and each one scans outwards until the gap along that axis exceeds its best distance
    (no other node can then be nearer), so a formation spread over a plane costs about
    n sqrt(n), not n^2. Every distance is the pairwise formula's, so the minimum is the
    pairwise result bit for bit."""
    worlds, nodes = node_position.shape[0], node_position.shape[1]
    coord, best = np.empty(nodes), np.empty(nodes)
    for b in range(worlds):
        axis, widest = 0, -1.0
        for d in range(3):
            lo, hi = np.inf, -np.inf
            for i in range(nodes):
                v = node_position[b, i, d]
                lo, hi = min(lo, v), max(hi, v)
            if hi - lo > widest:
                axis, widest = d, hi - lo
        for i in range(nodes):
            coord[i] = node_position[b, i, axis]
        order = np.argsort(coord)
        for r in range(nodes):
            i = order[r]
            here = coord[i]
            found = np.inf
            # A distance is at least its gap along the axis, up to rounding: stop a little
            # beyond the best distance, never before it.
            for step in (1, -1):
                s = r + step
                while 0 <= s < nodes:
                    j = order[s]
                    if abs(coord[j] - here) > found * (1.0 + 1e-9):
                        break
                    d = _norm3(node_position[b, i, 0] - node_position[b, j, 0],
                               node_position[b, i, 1] - node_position[b, j, 1],
                               node_position[b, i, 2] - node_position[b, j, 2])
                    found = min(found, d)
                    s += step
            best[i] = found
        for a in range(agent_nodes.shape[0]):
            out[b, a] = best[agent_nodes[a]]


@njit(cache=True, error_model="numpy")
def outcome(node_position, node_offset, agent_position, agent_velocity, agent_offset,
            reference_position, reference_velocity, receivers, senders, link_weights,
            agent_nodes, ticks, actions, weights, settings, block, collision, terminated,
            truncated):
    """The task's whole reading of a step in one call: ``block`` ``(13, worlds, agents)`` gets
    the seven reward terms (:func:`reward_terms`' order), the five metrics
    (:func:`step_metrics`' order) and the total reward; then each agent's collision flag and
    each world's termination and truncation. ``settings``: collision distance, near-miss
    distance, success threshold, region radius, terminate on collision (0 or 1), max steps,
    the pairwise limit."""
    worlds, agents = agent_position.shape[0], agent_position.shape[1]
    nodes = node_position.shape[1]
    collision_distance, near_miss, success = settings[0], settings[1], settings[2]
    radius, stop_on_collision, max_steps = settings[3], settings[4] > 0, settings[5]
    pairwise = nodes <= settings[6]
    metrics = block[7:12]
    step_metrics(node_position, node_offset, agent_position, agent_velocity, agent_offset,
                 reference_position, reference_velocity, receivers, senders, link_weights,
                 agent_nodes, pairwise, metrics)
    if nodes < 2:
        metrics[3] = np.inf
    elif not pairwise:
        nearest_sweep(node_position, agent_nodes, metrics[3])
    reward_terms(metrics, actions, weights, collision_distance, near_miss, success, block[0:7],
                 block[12])
    for b in range(worlds):
        lost, collided = False, False
        for a in range(agents):
            hit = metrics[3, b, a] < collision_distance
            collision[b, a] = hit
            collided = collided or hit
            lost = lost or metrics[4, b, a] > radius
        collided = collided and stop_on_collision
        terminated[b] = lost or collided
        truncated[b] = ticks[b] >= max_steps and not terminated[b]
