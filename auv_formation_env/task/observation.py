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
  weight                       1     the link's weight a_ij at the send time, carried by the
                                     message (never the link's weight now)
  relative_position            3     sender's position at send time minus own current position
  velocity                     3     sender's velocity at send time
  offset                       3     sender's formation offset rotated by the *current*
                                     reference heading, as own_offset (zero for the leader):
                                     design data every vehicle holds, not sent state, so on a
                                     turning path it is the sender's slot now, not at send time
  own_relative_position_at_send 3    own position at the send time minus own current position
  own_velocity_at_send         3     own velocity at the send time (the paper's v_i(t - tau_ij))
  reference_velocity_at_send   3     f at the send time (the paper's f(t - tau_ij))
=============================  ====  ===========================================================

A scenario's ``observation_blocks`` (registered parts, :mod:`.observation_blocks`; none by
default) are appended after the slots, in the order named.

Empty slots (fewer neighbours than K, or nothing received yet) are all zeros with valid = 0:
nothing in a slot, not even whether its link exists, is known before a message arrives. Slots are
filled in increasing sender index, the leader (node 0) first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dynamics.layout import Layout
from ..validation import InputError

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
_NED = {"north": "m/s", "east": "m/s", "down": "m/s"}
#: What a fleet reports per vehicle (``Fleet.position_velocity``): position and NED velocity.
POSITION_VELOCITY = Layout(
    fields=("x", "y", "z", "v_north", "v_east", "v_down"),
    groups={"position": ("x", "y", "z"), "velocity": ("v_north", "v_east", "v_down")},
    units={"x": "m", "y": "m", "z": "m", "v_north": "m/s", "v_east": "m/s", "v_down": "m/s"},
)
#: What each vehicle broadcasts: its position and velocity, and the reference velocity f.
PAYLOAD = Layout(
    fields=(*POSITION_VELOCITY.fields, "f_north", "f_east", "f_down"),
    groups={**POSITION_VELOCITY.groups, "reference_velocity": ("f_north", "f_east", "f_down")},
    units={**POSITION_VELOCITY.units, "f_north": "m/s", "f_east": "m/s", "f_down": "m/s"},
)
PAYLOAD_DIM = PAYLOAD.size
#: ``Fleet.attitude``: the heading as a unit vector, pitch, surge speed, yaw and pitch rates
#: (the observation's own-vehicle block, ATTITUDE_FIELDS, in this order).
ATTITUDE = Layout(
    fields=("cos_heading", "sin_heading", "pitch", "surge", "yaw_rate", "pitch_rate"),
    groups={"heading": ("cos_heading", "sin_heading")},
    units={"pitch": "rad", "surge": "m/s", "yaw_rate": "rad/s", "pitch_rate": "rad/s"},
)

_POSITION, _VELOCITY = PAYLOAD.slice("position"), PAYLOAD.slice("velocity")
_REFERENCE_VELOCITY = PAYLOAD.slice("reference_velocity")


_OWN_SIZE = sum(size for _, size in OWN_FIELDS)
_SLOT_SIZE = sum(size for _, size in SLOT_FIELDS)


def _offsets(spec) -> dict[str, slice]:
    out, start = {}, 0
    for name, size in spec:
        out[name] = slice(start, start + size)
        start += size
    return out


@dataclass(frozen=True)
class ObservationLayout:
    """Named slices of the observation vector for ``slots`` neighbour slots and the registered
    observation ``blocks`` appended after them (:mod:`.observation_blocks`; none by default)."""

    slots: int
    blocks: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """The sizes, once (the per-step path reads them): the blocks' from their registry."""
        from .observation_blocks import OBSERVATION_BLOCKS

        object.__setattr__(self, "blocks", tuple(self.blocks))
        sizes = tuple(OBSERVATION_BLOCKS.get(name).size for name in self.blocks)
        base = _OWN_SIZE + self.slots * _SLOT_SIZE
        object.__setattr__(self, "_sizes", (base, sizes, base + sum(sizes)))

    @property
    def own_size(self) -> int:
        return _OWN_SIZE

    @property
    def slot_size(self) -> int:
        return _SLOT_SIZE

    @property
    def base_size(self) -> int:
        """The own block and the slots: the entries every observation has."""
        return self._sizes[0]

    @property
    def size(self) -> int:
        return self._sizes[2]

    @property
    def block_sizes(self) -> tuple[int, ...]:
        return self._sizes[1]

    @property
    def extra(self) -> dict[str, slice]:
        """The appended blocks' slices, by block name."""
        out, start = {}, self.base_size
        for name, size in zip(self.blocks, self.block_sizes, strict=True):
            out[name] = slice(start, start + size)
            start += size
        return out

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
            blocks = f", blocks {', '.join(self.blocks)}" if self.blocks else ""
            raise InputError(f"observation: got length {obs.shape[-1]}; allowed: {self.size} "
                             f"(K = {self.slots}{blocks}; a scenario's observation_blocks "
                             "must be in the layout that decodes it)")
        fields = {name: obs[..., sl] if sl.stop - sl.start > 1 else obs[..., sl.start]
                  for name, sl in {**self.own, **self.extra}.items()}
        slots = obs[..., self.own_size:self.base_size].reshape(*obs.shape[:-1], self.slots,
                                                                 self.slot_size)
        for name, sl in self.slot.items():
            value = slots[..., sl]
            fields[name] = value[..., 0] if sl.stop - sl.start == 1 else value
        return fields


#: float32's largest finite value: observations cast to float32 are clipped to it, so a state
#: beyond float32's range gives the largest float32, never inf.
FLOAT32_MAX = float(np.finfo(np.float32).max)


def as_float32(observation: np.ndarray) -> np.ndarray:
    """``observation`` clipped to float32's range and cast (one rounding per value; NaN stays)."""
    with np.errstate(over="ignore"):  # an overflow is found on the next line
        cast = observation.astype(np.float32)
    if not np.isfinite(cast).all():  # only a state beyond float32's range gets here
        cast = np.clip(observation, -FLOAT32_MAX, FLOAT32_MAX).astype(np.float32)
    return cast


def build_observation(layout: ObservationLayout, snapshot, slots: SlotMap) -> np.ndarray:
    """Observations ``(worlds, agents, size)`` from a physics snapshot; vectorised, no loops.

    The own block is the agent's current state; every slot field comes from the message held on
    the slot's link (content, send time, the link's weight at the send time) and is zero until a
    message has arrived, so nothing in a slot is current information about another vehicle or
    about the graph now.
    """
    own_position, own_velocity = snapshot.agent_position, snapshot.agent_velocity
    worlds, agents = own_position.shape[:2]
    k = layout.slots
    out = np.zeros((worlds, agents, layout.size))
    own = layout.own
    out[..., own["own_velocity"]] = own_velocity
    out[..., own["own_depth"]] = own_position[..., 2:3]
    out[..., layout.attitude] = snapshot.agent_attitude
    out[..., own["own_offset"]] = snapshot.agent_offset
    out[..., own["reference_velocity"]] = snapshot.reference_velocity[:, None, :]
    out[..., own["reference_acceleration"]] = snapshot.reference_acceleration[:, None, :]

    view = snapshot.channel
    capacity = view.valid.shape[1]
    # One flat index per slot into the (worlds x links) message arrays: cheaper than per-world
    # take_along_axis, and the same numbers.
    flat = slots.links + capacity * np.arange(worlds)[:, None, None]
    valid = view.valid.reshape(-1)[flat] & slots.present
    mask = valid[..., None]
    content = view.content.reshape(-1, view.content.shape[-1])[flat]
    own_then = view.own_at_send.reshape(-1, view.own_at_send.shape[-1])[flat]
    here = own_position[:, :, None, :]
    nodes = snapshot.node_offset.shape[1]
    sender_offset = snapshot.node_offset.reshape(-1, 3)[
        slots.senders + nodes * np.arange(worlds)[:, None, None]]
    fields = {
        "valid": valid[..., None].astype(float),
        "age": view.age.reshape(-1)[flat][..., None],
        "is_leader": slots.from_leader[..., None].astype(float),
        "weight": view.weight.reshape(-1)[flat][..., None],
        "relative_position": content[..., _POSITION] - here,
        "velocity": content[..., _VELOCITY],
        "offset": sender_offset,
        "own_relative_position_at_send": own_then[..., _POSITION] - here,
        "own_velocity_at_send": own_then[..., _VELOCITY],
        "reference_velocity_at_send": content[..., _REFERENCE_VELOCITY],
    }
    # Every slot field in one block, in the layout's order, masked once: fewer passes over
    # (worlds, agents, K) than one masked write per field.
    block = np.concatenate([fields[name] for name, _ in SLOT_FIELDS], axis=-1)
    # A slot is all zeros until a message arrives.
    out[..., layout.own_size:layout.base_size] = np.where(mask, block, 0.0).reshape(
        worlds, agents, k * layout.slot_size)
    return out


def fill_blocks(out: np.ndarray, layout: ObservationLayout, blocks, snapshot) -> None:
    """Write the appended observation ``blocks`` (built parts, in ``layout.blocks`` order) into
    ``out``, clipped to float32's range where ``out`` is float32."""
    for block, where in zip(blocks, layout.extra.values(), strict=True):
        values = block(snapshot)
        out[..., where] = as_float32(values) if out.dtype == np.float32 else values


@dataclass
class SlotMap:
    """Which link fills each neighbour slot, per world: agent i's slots hold its in-links in
    increasing sender order (the leader, node 0, first).

    Attributes:
        links: ``(worlds, agents, K)`` link index in the world's link table (0 where empty).
        present: ``(worlds, agents, K)`` the slot has a link this episode.
        senders: ``(worlds, agents, K)`` sending node (0 where empty).
        from_leader: ``(worlds, agents, K)`` the sender is node 0.
    """

    links: np.ndarray
    present: np.ndarray
    senders: np.ndarray
    from_leader: np.ndarray

    @classmethod
    def empty(cls, worlds: int, agents: int, slots: int) -> SlotMap:
        shape = (worlds, agents, slots)
        return cls(np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=bool),
                   np.zeros(shape, dtype=np.int64), np.zeros(shape, dtype=bool))

    def fill(self, world: int, receivers: np.ndarray, senders: np.ndarray,
             agent_nodes: np.ndarray) -> None:
        """Map one world's links (sorted by receiver, then sender) onto its agents' slots."""
        n_nodes = max(int(receivers.max(initial=0)), int(agent_nodes.max(initial=0))) + 1
        agent_of_node = np.full(n_nodes, -1, dtype=np.int64)
        agent_of_node[agent_nodes] = np.arange(len(agent_nodes))
        agent = agent_of_node[receivers]
        first = np.searchsorted(receivers, receivers, side="left")
        rank = np.arange(len(receivers)) - first
        keep = agent >= 0
        for array in (self.links, self.present, self.senders, self.from_leader):
            array[world] = 0
        self.links[world, agent[keep], rank[keep]] = np.nonzero(keep)[0]
        self.present[world, agent[keep], rank[keep]] = True
        self.senders[world, agent[keep], rank[keep]] = senders[keep]
        self.from_leader[world, agent[keep], rank[keep]] = senders[keep] == 0
