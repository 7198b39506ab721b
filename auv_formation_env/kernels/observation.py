"""The observation builder (:func:`auv_formation_env.task.observation.build_observation`),
compiled: one pass over ``(world, agent, slot)`` writing each vector once. Bit for bit the
reference (copies and one subtraction per relative entry); into a float32 ``out`` (the VecEnv's),
each value is clipped to ``limit`` and rounded once, as the reference's
:func:`~auv_formation_env.task.observation.as_float32` does."""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def _clip(value, limit):
    """``value`` within ``[-limit, limit]``; NaN stays NaN (as ``np.clip``)."""
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    return value

#: Own block: velocity 3, depth 1, attitude 6, offset 3, reference velocity 3 and acceleration 3.
OWN_SIZE = 19
SLOT_SIZE = 22


@njit(cache=True, error_model="numpy")
def build(position, velocity, attitude, offset, reference_velocity, reference_acceleration,
          valid, age, weight, content, own_at_send, node_offset, slot_links, slot_present,
          slot_senders, slot_leader, limit, out):
    """Fill ``out`` ``(worlds, agents, 19 + 22 K)`` (see the reference for every field), every
    value clipped to ``[-limit, limit]`` (inf for a float64 ``out``)."""
    worlds, agents, k_slots = slot_links.shape
    for b in range(worlds):
        for a in range(agents):
            px, py, pz = position[b, a, 0], position[b, a, 1], position[b, a, 2]
            for i in range(3):
                out[b, a, i] = _clip(velocity[b, a, i], limit)
            out[b, a, 3] = _clip(pz, limit)
            for i in range(6):
                out[b, a, 4 + i] = _clip(attitude[b, a, i], limit)
            for i in range(3):
                out[b, a, 10 + i] = _clip(offset[b, a, i], limit)
                out[b, a, 13 + i] = _clip(reference_velocity[b, i], limit)
                out[b, a, 16 + i] = _clip(reference_acceleration[b, i], limit)
            for k in range(k_slots):
                base = OWN_SIZE + k * SLOT_SIZE
                link = slot_links[b, a, k]
                if not (valid[b, link] and slot_present[b, a, k]):
                    for i in range(SLOT_SIZE):
                        out[b, a, base + i] = 0.0
                    continue
                sender = slot_senders[b, a, k]
                out[b, a, base] = 1.0
                out[b, a, base + 1] = _clip(age[b, link], limit)
                out[b, a, base + 2] = 1.0 if slot_leader[b, a, k] else 0.0
                out[b, a, base + 3] = _clip(weight[b, link], limit)
                out[b, a, base + 4] = _clip(content[b, link, 0] - px, limit)
                out[b, a, base + 5] = _clip(content[b, link, 1] - py, limit)
                out[b, a, base + 6] = _clip(content[b, link, 2] - pz, limit)
                out[b, a, base + 13] = _clip(own_at_send[b, link, 0] - px, limit)
                out[b, a, base + 14] = _clip(own_at_send[b, link, 1] - py, limit)
                out[b, a, base + 15] = _clip(own_at_send[b, link, 2] - pz, limit)
                for i in range(3):
                    out[b, a, base + 7 + i] = _clip(content[b, link, 3 + i], limit)
                    out[b, a, base + 10 + i] = _clip(node_offset[b, sender, i], limit)
                    out[b, a, base + 16 + i] = _clip(own_at_send[b, link, 3 + i], limit)
                    out[b, a, base + 19 + i] = _clip(content[b, link, 6 + i], limit)
