"""The physics' per-tick assembly (:meth:`auv_formation_env.core.physics.Physics._advance` up
to the channel), compiled: leader and node arrays, formation offsets rotated by the reference
heading, payloads, link lengths and the links' weights now, in one pass over the worlds.
Bit for bit the reference: the same products and sums; the heading's cosine and sine come in
from numpy."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, error_model="numpy")
def assemble(reference, leader_start, cos_h, sin_h, offsets, agent_pv, lead_agent, ticks,
             receivers, senders, table, starts, seg_graph, comm_range, scheduled,
             need_distance, range_limited, reference_position, node_offset, node_pv, payload,
             distance, weights):
    """Fill the outputs ``(worlds, ...)`` from the reference rows (displacement, velocity,
    acceleration, heading) at each world's tick and the agents' position-velocity."""
    worlds, agents = agent_pv.shape[0], agent_pv.shape[1]
    nodes, followers = node_pv.shape[1], offsets.shape[0]
    cap = receivers.shape[1]
    first = 0 if lead_agent else 1
    for b in range(worlds):
        for i in range(3):
            reference_position[b, i] = leader_start[b, i] + reference[b, i]
            node_offset[b, 0, i] = 0.0
        c, s = cos_h[b], sin_h[b]
        for n in range(followers):
            x, y = offsets[n, 0], offsets[n, 1]
            node_offset[b, n + 1, 0] = c * x - s * y
            node_offset[b, n + 1, 1] = s * x + c * y
            node_offset[b, n + 1, 2] = offsets[n, 2]
        if not lead_agent:
            for i in range(3):
                node_pv[b, 0, i] = reference_position[b, i]
                node_pv[b, 0, 3 + i] = reference[b, 3 + i]
        for a in range(agents):
            for i in range(6):
                node_pv[b, first + a, i] = agent_pv[b, a, i]
        for n in range(nodes):
            for i in range(6):
                payload[b, n, i] = node_pv[b, n, i]
            for i in range(3):
                payload[b, n, 6 + i] = reference[b, 3 + i]
        graph = 0
        if scheduled:
            segment = -1
            for k in range(starts.shape[1]):
                if starts[b, k] <= ticks[b]:
                    segment += 1
            graph = seg_graph[b, max(segment, 0)]
        for k in range(cap):
            d = 0.0
            if need_distance:
                j, i = senders[b, k], receivers[b, k]
                d0 = node_pv[b, j, 0] - node_pv[b, i, 0]
                d1 = node_pv[b, j, 1] - node_pv[b, i, 1]
                d2 = node_pv[b, j, 2] - node_pv[b, i, 2]
                d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            distance[b, k] = d
            weight = table[b, graph, k]
            if range_limited and not d <= comm_range[b]:
                weight = 0.0
            weights[b, k] = weight
