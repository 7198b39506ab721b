"""The observation: one fixed-length vector per agent, with one documented, named layout.

What an agent sees is what a real vehicle could know: its own current velocity and depth, its own
formation offset, the reference velocity f(t) and its derivative (the paper assumes both known),
and for each of K neighbour slots the newest message that actually arrived over the channel, with
its age. Positions of others are given relative to the agent's own *current* position, so the
vector is translation invariant. Baselines read it through :meth:`ObservationLayout.decode` only.

Per agent (all NED, SI units):

=============================  ====  ===========================================================
field                          size  meaning
=============================  ====  ===========================================================
own_velocity                   3     the agent's current velocity (hand point for Eq. 11 vehicles)
own_depth                      1     its current depth z (m, down)
own_heading                    2     (cos psi, sin psi) of its heading; the course of its velocity
                                     for the point models (double integrator, Eq. 29)
own_pitch                      1     pitch theta (rad, nose up); 0 for models without pitch
own_surge                      1     body-axis forward speed (m/s); the horizontal speed for the
                                     point models
own_yaw_rate                   1     r (rad/s); 0 for the point models
own_pitch_rate                 1     q (rad/s); 0 for models without pitch
own_offset                     3     its formation offset, rotated by the reference heading
reference_velocity             3     f(t)
reference_acceleration         3     f'(t)
slot k (K times, 22 each):
  valid                        1     1 once a message has arrived on the link, else 0
  age                          1     now minus the message's send time (s); 0 when not valid
  is_leader                    1     1 if the sender is the (virtual) leader
  weight                       1     the link's current weight a_ij(t) (0: the link is down now)
  relative_position            3     sender's position at send time minus own current position
  velocity                     3     sender's velocity at send time
  offset                       3     sender's formation offset (zero for the leader)
  own_relative_position_at_send 3    own position at the send time minus own current position
  own_velocity_at_send         3     own velocity at the send time (the paper's v_i(t - tau_ij))
  reference_velocity_at_send   3     f at the send time (the paper's f(t - tau_ij))
=============================  ====  ===========================================================

Empty slots (fewer neighbours than K, or nothing received yet) are all zeros with valid = 0.
Slots are filled in increasing sender index, the leader (node 0) first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

OWN_FIELDS = (
    ("own_velocity", 3),
    ("own_depth", 1),
    ("own_heading", 2),
    ("own_pitch", 1),
    ("own_surge", 1),
    ("own_yaw_rate", 1),
    ("own_pitch_rate", 1),
    ("own_offset", 3),
    ("reference_velocity", 3),
    ("reference_acceleration", 3),
)
SLOT_FIELDS = (
    ("valid", 1),
    ("age", 1),
    ("is_leader", 1),
    ("weight", 1),
    ("relative_position", 3),
    ("velocity", 3),
    ("offset", 3),
    ("own_relative_position_at_send", 3),
    ("own_velocity_at_send", 3),
    ("reference_velocity_at_send", 3),
)
#: The own-vehicle block that the fleets report (Fleet.attitude), contiguous and in this order.
ATTITUDE_FIELDS = ("own_heading", "own_pitch", "own_surge", "own_yaw_rate", "own_pitch_rate")
#: Payload each vehicle broadcasts: position (3), velocity (3), reference velocity f (3).
PAYLOAD_DIM = 9


def _offsets(spec) -> dict[str, slice]:
    out, start = {}, 0
    for name, size in spec:
        out[name] = slice(start, start + size)
        start += size
    return out


@dataclass(frozen=True)
class ObservationLayout:
    """Named slices of the observation vector for ``slots`` neighbour slots."""

    slots: int

    @property
    def own_size(self) -> int:
        return sum(size for _, size in OWN_FIELDS)

    @property
    def slot_size(self) -> int:
        return sum(size for _, size in SLOT_FIELDS)

    @property
    def size(self) -> int:
        return self.own_size + self.slots * self.slot_size

    @property
    def own(self) -> dict[str, slice]:
        return _offsets(OWN_FIELDS)

    @property
    def attitude(self) -> slice:
        """The own-vehicle block, ``ATTITUDE_FIELDS`` end to end."""
        own = self.own
        return slice(own[ATTITUDE_FIELDS[0]].start, own[ATTITUDE_FIELDS[-1]].stop)

    @property
    def slot(self) -> dict[str, slice]:
        return _offsets(SLOT_FIELDS)

    def decode(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        """Split observations ``(..., size)`` into named fields; slot fields are ``(..., K, n)``
        (``valid``, ``age``, ``is_leader`` and ``weight`` are ``(..., K)``); fields of size one
        lose their last axis."""
        obs = np.asarray(observation)
        if obs.shape[-1] != self.size:
            raise ValueError(f"observation: got length {obs.shape[-1]}; allowed: {self.size} "
                             f"(K = {self.slots})")
        fields = {name: obs[..., sl] if sl.stop - sl.start > 1 else obs[..., sl.start]
                  for name, sl in self.own.items()}
        slots = obs[..., self.own_size:].reshape(*obs.shape[:-1], self.slots, self.slot_size)
        for name, sl in self.slot.items():
            value = slots[..., sl]
            fields[name] = value[..., 0] if sl.stop - sl.start == 1 else value
        return fields


def build_observation(
    layout: ObservationLayout,
    own_pv: np.ndarray,
    own_attitude: np.ndarray,
    own_offset: np.ndarray,
    ref_velocity: np.ndarray,
    ref_acceleration: np.ndarray,
    slot_links: np.ndarray,
    slot_is_leader: np.ndarray,
    node_offsets: np.ndarray,
    link_senders: np.ndarray,
    view,
    weights: np.ndarray,
) -> np.ndarray:
    """Observations ``(batch, agents, size)`` from the channel's view; vectorised, no loops.

    Args:
        own_pv: ``(batch, agents, 6)`` true current position and velocity of each agent.
        own_attitude: ``(batch, agents, 6)``: cos psi, sin psi, theta, surge, r, q.
        own_offset: ``(batch, agents, 3)`` NED offsets of the agents.
        ref_velocity, ref_acceleration: ``(batch, 3)``.
        slot_links: ``(agents, K)`` link index per slot, -1 for an empty slot.
        slot_is_leader: ``(agents, K)``.
        node_offsets: ``(batch, nodes, 3)`` NED offsets of every node (leader first, zero).
        link_senders: ``(links,)`` sender node of each link.
        view: the channel's :class:`ChannelView`.
        weights: ``(batch, links)`` current link weights.
    """
    batch, agents = own_pv.shape[:2]
    k = layout.slots
    out = np.zeros((batch, agents, layout.size))
    own = layout.own
    out[..., own["own_velocity"]] = own_pv[..., 3:6]
    out[..., own["own_depth"]] = own_pv[..., 2:3]
    out[..., layout.attitude] = own_attitude
    out[..., own["own_offset"]] = own_offset
    out[..., own["reference_velocity"]] = ref_velocity[:, None, :]
    out[..., own["reference_acceleration"]] = ref_acceleration[:, None, :]

    present = slot_links >= 0
    links = np.where(present, slot_links, 0)
    valid = view.valid[:, links] & present  # (batch, agents, K)
    content = view.content[:, links]  # (batch, agents, K, payload)
    own_then = view.own_at_send[:, links]
    here = own_pv[:, :, None, 0:3]
    # The slot fields are written straight into ``out`` (a view), not into a second buffer.
    slot = out[..., layout.own_size:].reshape(batch, agents, k, layout.slot_size)
    sl = layout.slot
    slot[..., sl["valid"]] = valid[..., None]
    slot[..., sl["age"]] = np.where(valid, view.age[:, links], 0.0)[..., None]
    slot[..., sl["is_leader"]] = np.broadcast_to(slot_is_leader, valid.shape)[..., None]
    slot[..., sl["weight"]] = np.where(present, weights[:, links], 0.0)[..., None]
    mask = valid[..., None]
    slot[..., sl["relative_position"]] = np.where(mask, content[..., 0:3] - here, 0.0)
    slot[..., sl["velocity"]] = np.where(mask, content[..., 3:6], 0.0)
    senders = link_senders[links]  # (agents, K)
    sender_offset = np.take_along_axis(
        node_offsets, np.broadcast_to(senders.reshape(1, -1, 1), (batch, senders.size, 3)), 1
    ).reshape(batch, agents, k, 3)
    slot[..., sl["offset"]] = np.where(present[None, ..., None], sender_offset, 0.0)
    slot[..., sl["own_relative_position_at_send"]] = np.where(mask, own_then[..., 0:3] - here,
                                                              0.0)
    slot[..., sl["own_velocity_at_send"]] = np.where(mask, own_then[..., 3:6], 0.0)
    slot[..., sl["reference_velocity_at_send"]] = np.where(mask, content[..., 6:9], 0.0)
    return out
