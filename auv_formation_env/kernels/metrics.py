"""The true step metrics and reward terms (:mod:`auv_formation_env.task.reward`), compiled:
one pass over the agents, one over the links and one over the pairs of each world (above
:data:`~auv_formation_env.task.reward.PAIRWISE_LIMIT` vehicles, a grid search instead, linear in
the vehicles). :func:`outcome` is the task's whole reading of a step in one call.

Sums run in the reference's order (three-entry norms left to right, per-receiver sums in link
order, the reward's terms in their listed order), so the results are the reference's bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
from numba import njit

from ..task.reward import StepMetrics
from .layouts import digest, guard

#: The metric rows, named from the reference's :class:`~auv_formation_env.task.reward.
#: StepMetrics` (compile-time constants of the kernels below).
_METRICS = tuple(f.name for f in fields(StepMetrics))
FORMATION, NEIGHBOUR, VELOCITY, SEPARATION, TO_LEADER = (_METRICS.index(m) for m in (
    "formation_error", "neighbour_error", "velocity_error", "min_separation",
    "distance_to_leader"))
N_METRICS = len(_METRICS)
#: The reward terms this kernel computes, in the order of its rows: their compiled form
#: (:data:`auv_formation_env.task.terms.OUTCOME_KERNEL`).
TERMS = ("formation_leader", "formation_neighbours", "velocity_consensus", "control_effort",
         "near_miss", "collision", "success")
LEADER, NEIGHBOURS, CONSENSUS, EFFORT, NEAR_MISS, COLLISION, SUCCESS = range(len(TERMS))
#: Entries of :func:`outcome`'s ``settings`` array, in order.
SETTINGS = ("collision_distance", "near_miss_distance", "success_threshold", "region_radius",
            "terminate_on_collision", "max_steps", "pairwise_limit")
(_COLLISION_DISTANCE, _NEAR_MISS_DISTANCE, _SUCCESS_THRESHOLD, _REGION_RADIUS, _TERMINATE,
 _MAX_STEPS, _PAIRWISE_LIMIT) = range(len(SETTINGS))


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
            out[FORMATION, b, a] = _norm3(
                agent_position[b, a, 0] - (reference_position[b, 0] + agent_offset[b, a, 0]),
                agent_position[b, a, 1] - (reference_position[b, 1] + agent_offset[b, a, 1]),
                agent_position[b, a, 2] - (reference_position[b, 2] + agent_offset[b, a, 2]))
            out[VELOCITY, b, a] = _norm3(agent_velocity[b, a, 0] - reference_velocity[b, 0],
                                  agent_velocity[b, a, 1] - reference_velocity[b, 1],
                                  agent_velocity[b, a, 2] - reference_velocity[b, 2])
            out[TO_LEADER, b, a] = _norm3(agent_position[b, a, 0] - reference_position[b, 0],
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
            out[NEIGHBOUR, b, a] = total[node] / max(count[node], 1.0)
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
            out[SEPARATION, b, a] = nearest[agent_nodes[a]]


@njit(cache=True, error_model="numpy")
def reward_terms(metrics, actions, weights, collision_distance, near_miss_distance,
                 success_threshold, terms, total):
    """``terms`` ``(7, worlds, agents)``: the seven stateless terms in :data:`TERMS` order (the
    reference's, :mod:`auv_formation_env.task.terms`), and their sum ``total`` (the task adds
    the terms without a compiled form after, in the registry's order)."""
    worlds, agents = actions.shape[0], actions.shape[1]
    for b in range(worlds):
        for a in range(agents):
            sep = metrics[SEPARATION, b, a]
            effort = actions[b, a, 0] * actions[b, a, 0] + actions[b, a, 1] * actions[
                b, a, 1] + actions[b, a, 2] * actions[b, a, 2]
            terms[LEADER, b, a] = -weights[LEADER] * metrics[FORMATION, b, a]
            terms[NEIGHBOURS, b, a] = -weights[NEIGHBOURS] * metrics[NEIGHBOUR, b, a]
            terms[CONSENSUS, b, a] = -weights[CONSENSUS] * metrics[VELOCITY, b, a]
            terms[EFFORT, b, a] = -weights[EFFORT] * effort
            near = 1.0 if sep < near_miss_distance else 0.0
            hit = 1.0 if sep < collision_distance else 0.0
            good = 1.0 if metrics[FORMATION, b, a] < success_threshold else 0.0
            terms[NEAR_MISS, b, a] = -weights[NEAR_MISS] * near
            terms[COLLISION, b, a] = -weights[COLLISION] * hit
            terms[SUCCESS, b, a] = weights[SUCCESS] * good
            acc = 0.0
            for t in range(terms.shape[0]):
                acc = acc + terms[t, b, a]
            total[b, a] = acc


@njit(cache=True, error_model="numpy")
def nearest_grid(node_position, agent_nodes, out):
    """``out`` ``(worlds, agents)``: each agent's distance to the nearest other vehicle of its
    world, for worlds too large for all pairs, in time linear in the vehicles.

    The vehicles are binned in a grid over the two axes of widest spread (about one vehicle a
    cell); each searches rings of cells around its own until the nearest found is no farther
    than the ring's edge (no vehicle beyond it can be nearer). Every distance is the pairwise
    formula's, so the minimum is the pairwise result bit for bit.
    """
    worlds, nodes = node_position.shape[0], node_position.shape[1]
    cell = np.empty(nodes, dtype=np.int64)
    members = np.empty(nodes, dtype=np.int64)
    best = np.empty(nodes)
    lo, span = np.empty(3), np.empty(3)
    for b in range(worlds):
        for d in range(3):
            low, high = np.inf, -np.inf
            for i in range(nodes):
                v = node_position[b, i, d]
                if not abs(v) < np.inf:  # NaN or inf: no grid (and the k-d tree refuses too)
                    raise ValueError("node positions must be finite for the nearest distances")
                low, high = min(low, v), max(high, v)
            lo[d], span[d] = low, high - low
        # The two widest axes carry the grid; the third only enters the distances.
        u, w = 0, 1
        if span[2] > span[0] and span[0] <= span[1]:
            u = 2
        elif span[2] > span[1]:
            w = 2
        size = max(math.sqrt(span[u] * span[w] / nodes), max(span[u], span[w]) / nodes, 1e-6)
        nu = min(int(span[u] / size) + 1, nodes)
        nw = min(int(span[w] / size) + 1, nodes)
        size_u, size_w = max(span[u] / nu, 1e-6), max(span[w] / nw, 1e-6)
        # Binning and the reach are rounded at the coordinates' scale: stop only clear of it.
        tol = 1e-9 * (max(abs(lo[u]), abs(lo[w])) + span[u] + span[w] + 1.0)
        starts = np.zeros(nu * nw + 1, dtype=np.int64)
        for i in range(nodes):
            cu = min(int((node_position[b, i, u] - lo[u]) / size_u), nu - 1)
            cw = min(int((node_position[b, i, w] - lo[w]) / size_w), nw - 1)
            cell[i] = cu * nw + cw
            starts[cell[i] + 1] += 1
        for c in range(nu * nw):
            starts[c + 1] += starts[c]
        fill = starts[:-1].copy()
        for i in range(nodes):
            members[fill[cell[i]]] = i
            fill[cell[i]] += 1
        for i in range(nodes):
            pu, pw = node_position[b, i, u], node_position[b, i, w]
            cu, cw = cell[i] // nw, cell[i] % nw
            found = np.inf
            ring = 0
            while True:
                for gu in range(max(cu - ring, 0), min(cu + ring, nu - 1) + 1):
                    edge = abs(gu - cu) == ring
                    step = 1 if edge else 2 * ring  # inside the ring: only its two ends
                    gw = cw - ring
                    while gw <= cw + ring:
                        if 0 <= gw < nw:
                            c = gu * nw + gw
                            for m in range(starts[c], starts[c + 1]):
                                j = members[m]
                                if j != i:
                                    found = min(found, _norm3(
                                        node_position[b, i, 0] - node_position[b, j, 0],
                                        node_position[b, i, 1] - node_position[b, j, 1],
                                        node_position[b, i, 2] - node_position[b, j, 2]))
                        gw += max(step, 1)
                # Every vehicle not yet seen lies beyond this block of cells along u or w.
                reach = min(pu - (lo[u] + (cu - ring) * size_u),
                            lo[u] + (cu + ring + 1) * size_u - pu,
                            pw - (lo[w] + (cw - ring) * size_w),
                            lo[w] + (cw + ring + 1) * size_w - pw)
                covered = cu - ring <= 0 and cu + ring >= nu - 1 and cw - ring <= 0 and (
                    cw + ring >= nw - 1)
                if covered or found * (1.0 + 1e-9) + tol < reach:
                    break
                ring += 1
            best[i] = found
        for a in range(agent_nodes.shape[0]):
            out[b, a] = best[agent_nodes[a]]


@njit(cache=True, error_model="numpy")
def outcome(node_position, node_offset, agent_position, agent_velocity, agent_offset,
            reference_position, reference_velocity, receivers, senders, link_weights,
            agent_nodes, ticks, actions, weights, settings, block, metrics_row, collision,
            terminated, truncated):
    """The task's whole reading of a step in one call, into ``block`` (rows
    :data:`~auv_formation_env.core.task.BLOCK_ROWS`): its first rows get the stateless reward
    terms (:func:`reward_terms`' order, one per entry of ``weights``), the five rows from
    ``metrics_row`` the metrics (:func:`step_metrics`' order) and the last row their sum (the
    task adds the stateful terms, whose rows lie between); then each agent's collision flag
    and each world's termination and truncation. ``settings``: collision distance, near-miss
    distance, success threshold, region radius, terminate on collision (0 or 1), max steps,
    the pairwise limit (:data:`SETTINGS`). Returns True if some world's episode ended."""
    worlds, agents = agent_position.shape[0], agent_position.shape[1]
    nodes = node_position.shape[1]
    collision_distance = settings[_COLLISION_DISTANCE]
    near_miss, success = settings[_NEAR_MISS_DISTANCE], settings[_SUCCESS_THRESHOLD]
    radius, stop_on_collision = settings[_REGION_RADIUS], settings[_TERMINATE] > 0
    max_steps, pairwise = settings[_MAX_STEPS], nodes <= settings[_PAIRWISE_LIMIT]
    terms, total = block[0:weights.shape[0]], block[block.shape[0] - 1]
    metrics = block[metrics_row:metrics_row + N_METRICS]
    step_metrics(node_position, node_offset, agent_position, agent_velocity, agent_offset,
                 reference_position, reference_velocity, receivers, senders, link_weights,
                 agent_nodes, pairwise, metrics)
    if nodes < 2:
        metrics[SEPARATION] = np.inf
    elif not pairwise:
        nearest_grid(node_position, agent_nodes, metrics[SEPARATION])
    reward_terms(metrics, actions, weights, collision_distance, near_miss, success, terms, total)
    ended = False
    for b in range(worlds):
        lost, collided = False, False
        for a in range(agents):
            hit = metrics[SEPARATION, b, a] < collision_distance
            collision[b, a] = hit
            collided = collided or hit
            lost = lost or metrics[TO_LEADER, b, a] > radius
        collided = collided and stop_on_collision
        terminated[b] = lost or collided
        truncated[b] = ticks[b] >= max_steps and not terminated[b]
        ended = ended or terminated[b] or truncated[b]
    return ended


#: The constants the kernels above were compiled with (:func:`.layouts.guard`).
LAYOUT_DIGEST = digest(_METRICS, TERMS, SETTINGS)



guard(LAYOUT_DIGEST, step_metrics, reward_terms, nearest_grid, outcome)
