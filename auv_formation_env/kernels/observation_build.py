"""The observation builder (:func:`auv_formation_env.task.observation.build_observation`),
compiled: one pass over ``(world, agent, slot)`` writing each vector once. Bit for bit the
reference (copies and one subtraction per relative entry); into a float32 ``out`` (the VecEnv's),
each value is clipped to ``limit`` and rounded once, as the reference's
:func:`~auv_formation_env.task.observation.as_float32` does."""

from __future__ import annotations

from numba import njit

from ..task.observation import PAYLOAD, ObservationLayout
from .layouts import digest, guard

# Every offset below is a compile-time constant read from the reference's layouts
# (task.observation): the own block's and a slot's field starts, and the payload's entries.
_LAYOUT = ObservationLayout(0)
_OWN, _SLOT = _LAYOUT.own, _LAYOUT.slot
OWN_SIZE, SLOT_SIZE = _LAYOUT.own_size, _LAYOUT.slot_size
O_VELOCITY, O_DEPTH = _OWN["own_velocity"].start, _OWN["own_depth"].start
O_ATTITUDE, O_OFFSET = _LAYOUT.attitude.start, _OWN["own_offset"].start
O_REF_VELOCITY = _OWN["reference_velocity"].start
O_REF_ACCELERATION = _OWN["reference_acceleration"].start
ATTITUDE_SIZE = _LAYOUT.attitude.stop - _LAYOUT.attitude.start
S_VALID, S_AGE, S_LEADER, S_WEIGHT = (_SLOT[f].start for f in ("valid", "age", "is_leader",
                                                                "weight"))
S_POSITION, S_VELOCITY, S_OFFSET = (_SLOT[f].start for f in ("relative_position", "velocity",
                                                              "offset"))
S_OWN_POSITION = _SLOT["own_relative_position_at_send"].start
S_OWN_VELOCITY = _SLOT["own_velocity_at_send"].start
S_REF_VELOCITY = _SLOT["reference_velocity_at_send"].start
P_POSITION, P_VELOCITY = PAYLOAD.slice("position").start, PAYLOAD.slice("velocity").start
P_REF_VELOCITY = PAYLOAD.slice("reference_velocity").start


@njit(cache=True, error_model="numpy", inline="always")
def _clip(value, limit):
    """``value`` within ``[-limit, limit]``; NaN stays NaN (as ``np.clip``)."""
    if value > limit:
        return limit
    if value < -limit:
        return -limit
    return value


@njit(cache=True, error_model="numpy")
def build(position, velocity, attitude, offset, reference_velocity, reference_acceleration,
          valid, age, weight, content, own_at_send, node_offset, slot_links, slot_present,
          slot_senders, slot_leader, limit, out):
    """Fill ``out`` ``(worlds, agents, OWN_SIZE + SLOT_SIZE K)`` (the reference's layout), every
    value clipped to ``[-limit, limit]`` (inf for a float64 ``out``)."""
    worlds, agents, k_slots = slot_links.shape
    for b in range(worlds):
        for a in range(agents):
            px, py, pz = position[b, a, 0], position[b, a, 1], position[b, a, 2]
            for i in range(3):
                out[b, a, O_VELOCITY + i] = _clip(velocity[b, a, i], limit)
            out[b, a, O_DEPTH] = _clip(pz, limit)
            for i in range(ATTITUDE_SIZE):
                out[b, a, O_ATTITUDE + i] = _clip(attitude[b, a, i], limit)
            for i in range(3):
                out[b, a, O_OFFSET + i] = _clip(offset[b, a, i], limit)
                out[b, a, O_REF_VELOCITY + i] = _clip(reference_velocity[b, i], limit)
                out[b, a, O_REF_ACCELERATION + i] = _clip(reference_acceleration[b, i], limit)
            for k in range(k_slots):
                base = OWN_SIZE + k * SLOT_SIZE
                link = slot_links[b, a, k]
                if not (valid[b, link] and slot_present[b, a, k]):
                    for i in range(SLOT_SIZE):
                        out[b, a, base + i] = 0.0
                    continue
                sender = slot_senders[b, a, k]
                out[b, a, base + S_VALID] = 1.0
                out[b, a, base + S_AGE] = _clip(age[b, link], limit)
                out[b, a, base + S_LEADER] = 1.0 if slot_leader[b, a, k] else 0.0
                out[b, a, base + S_WEIGHT] = _clip(weight[b, link], limit)
                out[b, a, base + S_POSITION] = _clip(content[b, link, P_POSITION] - px, limit)
                out[b, a, base + S_POSITION + 1] = _clip(content[b, link, P_POSITION + 1] - py,
                                                         limit)
                out[b, a, base + S_POSITION + 2] = _clip(content[b, link, P_POSITION + 2] - pz,
                                                         limit)
                out[b, a, base + S_OWN_POSITION] = _clip(own_at_send[b, link, P_POSITION] - px,
                                                          limit)
                out[b, a, base + S_OWN_POSITION + 1] = _clip(
                    own_at_send[b, link, P_POSITION + 1] - py, limit)
                out[b, a, base + S_OWN_POSITION + 2] = _clip(
                    own_at_send[b, link, P_POSITION + 2] - pz, limit)
                for i in range(3):
                    sent, own_sent = content[b, link], own_at_send[b, link]
                    out[b, a, base + S_VELOCITY + i] = _clip(sent[P_VELOCITY + i], limit)
                    out[b, a, base + S_OFFSET + i] = _clip(node_offset[b, sender, i], limit)
                    out[b, a, base + S_OWN_VELOCITY + i] = _clip(own_sent[P_VELOCITY + i], limit)
                    out[b, a, base + S_REF_VELOCITY + i] = _clip(sent[P_REF_VELOCITY + i], limit)


#: The constants the kernels above were compiled with (:func:`.layouts.guard`).
LAYOUT_DIGEST = digest(OWN_SIZE, SLOT_SIZE, O_VELOCITY, O_DEPTH, O_ATTITUDE, O_OFFSET,
                       O_REF_VELOCITY, O_REF_ACCELERATION, ATTITUDE_SIZE, S_VALID, S_AGE,
                       S_LEADER, S_WEIGHT, S_POSITION, S_VELOCITY, S_OFFSET, S_OWN_POSITION,
                       S_OWN_VELOCITY, S_REF_VELOCITY, P_POSITION, P_VELOCITY, P_REF_VELOCITY)



guard(LAYOUT_DIGEST, build)
