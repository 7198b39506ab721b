"""The observation builder (:func:`auv_formation_env.task.observation.build_observation`),
compiled: one pass over ``(world, agent, slot)`` writing each vector once. Bit for bit the
reference (copies and one subtraction per relative entry)."""

from __future__ import annotations

from numba import njit

#: Own block: velocity 3, depth 1, attitude 6, offset 3, reference velocity 3 and acceleration 3.
OWN_SIZE = 19
SLOT_SIZE = 22


@njit(cache=True, error_model="numpy")
def build(position, velocity, attitude, offset, reference_velocity, reference_acceleration,
          valid, age, weight, content, own_at_send, node_offset, slot_links, slot_present,
          slot_senders, slot_leader, out):
    """Fill ``out`` ``(worlds, agents, 19 + 22 K)`` (see the reference for every field)."""
    worlds, agents, k_slots = slot_links.shape
    for b in range(worlds):
        for a in range(agents):
            o = out[b, a]
            for i in range(3):
                o[i] = velocity[b, a, i]
            o[3] = position[b, a, 2]
            for i in range(6):
                o[4 + i] = attitude[b, a, i]
            for i in range(3):
                o[10 + i] = offset[b, a, i]
                o[13 + i] = reference_velocity[b, i]
                o[16 + i] = reference_acceleration[b, i]
            for k in range(k_slots):
                base = OWN_SIZE + k * SLOT_SIZE
                link = slot_links[b, a, k]
                if not (valid[b, link] and slot_present[b, a, k]):
                    for i in range(SLOT_SIZE):
                        o[base + i] = 0.0
                    continue
                sender = slot_senders[b, a, k]
                o[base] = 1.0
                o[base + 1] = age[b, link]
                o[base + 2] = 1.0 if slot_leader[b, a, k] else 0.0
                o[base + 3] = weight[b, link]
                for i in range(3):
                    o[base + 4 + i] = content[b, link, i] - position[b, a, i]
                    o[base + 7 + i] = content[b, link, 3 + i]
                    o[base + 10 + i] = node_offset[b, sender, i]
                    o[base + 13 + i] = own_at_send[b, link, i] - position[b, a, i]
                    o[base + 16 + i] = own_at_send[b, link, 3 + i]
                    o[base + 19 + i] = content[b, link, 6 + i]
