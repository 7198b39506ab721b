"""The physics' per-tick assembly (:meth:`auv_formation_env.core.physics.Physics._advance` up
to the channel), compiled: the reference rows at each world's tick, leader and node arrays,
formation offsets rotated by the reference heading, payloads, link lengths and the links'
weights now, in one pass over the worlds, written into buffers the caller keeps.

Bit for bit the reference: the same products and sums; the heading's cosine and sine are
numpy's, tabulated with the reference rows (numpy's cos and sin give each element the same value
whatever the array around it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..task.observation import ATTITUDE, PAYLOAD, POSITION_VELOCITY
from ..task.reference import REFERENCE_ROW
from .layouts import digest, guard

# Offsets from the reference's layouts (compile-time constants; kernels/layouts.py).
R_DISPLACEMENT, R_VELOCITY, R_ACCELERATION = (REFERENCE_ROW.slice(g).start for g in (
    "displacement", "velocity", "acceleration"))
PV_POSITION, PV_VELOCITY = (POSITION_VELOCITY.slice(g).start for g in ("position", "velocity"))
PV_SIZE = POSITION_VELOCITY.size
P_REFERENCE_VELOCITY = PAYLOAD.slice("reference_velocity").start


class Assembly(NamedTuple):
    """The assembly's outputs, per world: buffers the caller keeps and the snapshot views."""

    time: np.ndarray  # (worlds,) s
    ticks: np.ndarray  # (worlds,)
    reference_position: np.ndarray  # (worlds, 3) m
    reference_velocity: np.ndarray  # (worlds, 3) m/s
    reference_acceleration: np.ndarray  # (worlds, 3) m/s^2
    node_offset: np.ndarray  # (worlds, nodes, 3) m
    node_pv: np.ndarray  # (worlds, nodes, POSITION_VELOCITY)
    attitude: np.ndarray  # (worlds, agents, 6)
    payload: np.ndarray  # (worlds, nodes, PAYLOAD)
    distance: np.ndarray  # (worlds, links) m
    weights: np.ndarray  # (worlds, links)

    @classmethod
    def empty(cls, worlds: int, nodes: int, agents: int, links: int) -> Assembly:
        return cls(np.empty(worlds), np.empty(worlds, dtype=np.int64), np.empty((worlds, 3)),
                   np.empty((worlds, 3)), np.empty((worlds, 3)), np.empty((worlds, nodes, 3)),
                   np.empty((worlds, nodes, PV_SIZE)), np.empty((worlds, agents, ATTITUDE.size)),
                   np.empty((worlds, nodes, PAYLOAD.size)), np.empty((worlds, links)),
                   np.empty((worlds, links)))


@njit(cache=True, error_model="numpy")
def advance(table, trig, leader_start, offsets, agent_pv, agent_attitude, lead_agent, ticks, dt,
            receivers, senders, weight_table, starts, seg_graph, comm_range, scheduled,
            need_distance, range_limited, time, ticks_out, reference_position,
            reference_velocity, reference_acceleration, node_offset, node_pv, attitude, payload,
            distance, weights):
    """The entry of :func:`assemble`: the :class:`Assembly` fields as positional arguments
    (callers pass ``*out``), because numba's dispatcher types a NamedTuple argument about
    1.4 us slower per call than its fields (measured); inside compiled code it costs nothing."""
    return assemble(table, trig, leader_start, offsets, agent_pv, agent_attitude, lead_agent,
                    ticks, dt, receivers, senders, weight_table, starts, seg_graph, comm_range,
                    scheduled, need_distance, range_limited,
                    Assembly(time, ticks_out, reference_position, reference_velocity,
                             reference_acceleration, node_offset, node_pv, attitude, payload,
                             distance, weights))


@njit(cache=True, error_model="numpy")
def assemble(table, trig, leader_start, offsets, agent_pv, agent_attitude, lead_agent, ticks,
             dt, receivers, senders, weight_table, starts, seg_graph, comm_range, scheduled,
             need_distance, range_limited, out):
    """Fill the outputs ``(worlds, ...)`` from the reference ``table`` rows (displacement,
    velocity, acceleration, heading; ``trig``: cos and sin of the heading) at each world's tick
    and the agents' position-velocity and attitude, into ``out`` (an :class:`Assembly`).
    Returns False, writing nothing, when a world's tick is beyond the table (the caller extends
    it and calls again)."""
    (time, ticks_out, reference_position, reference_velocity, reference_acceleration,
     node_offset, node_pv, attitude, payload, distance, weights) = out
    worlds, agents = agent_pv.shape[0], agent_pv.shape[1]
    nodes, followers = node_pv.shape[1], offsets.shape[0]
    cap = receivers.shape[1]
    first = 0 if lead_agent else 1
    for b in range(worlds):
        if ticks[b] >= table.shape[0]:
            return False
    for b in range(worlds):
        t = ticks[b]
        ticks_out[b] = t
        time[b] = t * dt
        for i in range(3):
            reference_position[b, i] = leader_start[b, i] + table[t, R_DISPLACEMENT + i]
            reference_velocity[b, i] = table[t, R_VELOCITY + i]
            reference_acceleration[b, i] = table[t, R_ACCELERATION + i]
            node_offset[b, 0, i] = 0.0
        c, s = trig[t, 0], trig[t, 1]
        for n in range(followers):
            x, y = offsets[n, 0], offsets[n, 1]
            node_offset[b, n + 1, 0] = c * x - s * y
            node_offset[b, n + 1, 1] = s * x + c * y
            node_offset[b, n + 1, 2] = offsets[n, 2]
        if not lead_agent:
            for i in range(3):
                node_pv[b, 0, PV_POSITION + i] = reference_position[b, i]
                node_pv[b, 0, PV_VELOCITY + i] = table[t, R_VELOCITY + i]
        for a in range(agents):
            for i in range(PV_SIZE):
                node_pv[b, first + a, i] = agent_pv[b, a, i]
            for i in range(attitude.shape[2]):
                attitude[b, a, i] = agent_attitude[b, a, i]
        for n in range(nodes):
            for i in range(PV_SIZE):  # the payload starts with the position-velocity
                payload[b, n, i] = node_pv[b, n, i]
            for i in range(3):
                payload[b, n, P_REFERENCE_VELOCITY + i] = table[t, R_VELOCITY + i]
        graph = 0
        if scheduled:
            segment = -1
            for k in range(starts.shape[1]):
                if starts[b, k] <= t:
                    segment += 1
            graph = seg_graph[b, max(segment, 0)]
        for k in range(cap):
            d = 0.0
            if need_distance:
                j, i = senders[b, k], receivers[b, k]
                d0 = node_pv[b, j, PV_POSITION] - node_pv[b, i, PV_POSITION]
                d1 = node_pv[b, j, PV_POSITION + 1] - node_pv[b, i, PV_POSITION + 1]
                d2 = node_pv[b, j, PV_POSITION + 2] - node_pv[b, i, PV_POSITION + 2]
                d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            distance[b, k] = d
            weight = weight_table[b, graph, k]
            if range_limited and not d <= comm_range[b]:
                weight = 0.0
            weights[b, k] = weight
    return True



#: The constants the kernel above was compiled with (:func:`.layouts.guard`).
LAYOUT_DIGEST = digest(R_DISPLACEMENT, R_VELOCITY, R_ACCELERATION, PV_POSITION, PV_VELOCITY,
                       PV_SIZE, P_REFERENCE_VELOCITY)



guard(LAYOUT_DIGEST, advance, assemble)
