"""The physics of a batch: vehicles, the reference path, the links and the channel.

:meth:`Physics.step` advances every world by one control step (action adapter and dynamics, the
virtual leader on its path, link weights, the channel) and returns one frozen
:class:`Snapshot`, which is all the task reads. Each world has its own clock and episode;
:meth:`Physics.start` installs new episodes in some worlds while the others keep their state.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..backend import Forms, pick
from ..comms.channel import Channel, ChannelConfig, ChannelView, ring_ticks
from ..comms.links import LinkTable
from ..task.formation import offsets_in_ned
from ..task.observation import PAYLOAD_DIM, POSITION_VELOCITY
from ..task.reference import REFERENCE_ROW, ReferencePath
from ..task.scenario import Scenario
from .episode import EpisodeSetup
from .fleet import make_fleet


@dataclass(frozen=True)
class Snapshot:
    """The true state of every world after a step; per-agent arrays are ``(worlds, agents, ...)``,
    per-node ``(worlds, nodes, ...)`` (node 0 is the leader), per-link ``(worlds, links)``.

    Arrays are shared with the physics: read them, do not keep them past the next step (on the
    numba backend the snapshot itself is one object updated in place); :meth:`copy` keeps one.
    """

    time: np.ndarray  # (worlds,) s
    ticks: np.ndarray  # (worlds,)
    agent_position: np.ndarray  # m, NED (the hand point for Eq. 11 vehicles)
    agent_velocity: np.ndarray  # m/s, NED
    agent_attitude: np.ndarray  # cos psi, sin psi, pitch, surge, yaw rate, pitch rate
    agent_offset: np.ndarray  # m, formation offsets in NED
    node_position: np.ndarray
    node_velocity: np.ndarray
    node_offset: np.ndarray
    reference_position: np.ndarray  # (worlds, 3)
    reference_velocity: np.ndarray  # (worlds, 3) f(t)
    reference_acceleration: np.ndarray  # (worlds, 3) f'(t)
    link_receivers: np.ndarray
    link_senders: np.ndarray
    link_weights: np.ndarray  # now (true; for rewards and metrics, never observations)
    channel: ChannelView

    def copy(self) -> Snapshot:
        """A copy that later steps and resets leave alone."""
        return Snapshot(**{f.name: getattr(self, f.name).copy() for f in fields(self)})


_POSITION, _VELOCITY = POSITION_VELOCITY.slice("position"), POSITION_VELOCITY.slice("velocity")
# Resolved once: the per-step path indexes with them.
_DISPLACEMENT, _REFERENCE_VELOCITY, _REFERENCE_ACCELERATION = (
    REFERENCE_ROW.slice(g) for g in ("displacement", "velocity", "acceleration"))
_HEADING = REFERENCE_ROW.index("heading")


class ReferenceTable:
    """The reference path on the tick grid, cached in blocks: worlds on different clocks read
    their own tick with one gather, and each value is the path's own evaluation at k dt."""

    block = 4096

    def __init__(self, path: ReferencePath, dt: float):
        self.path, self.dt = path, dt
        self._values = REFERENCE_ROW.zeros((0,))
        #: ``(ticks, 2)`` cos and sin of each row's heading, for the compiled assembly.
        self.trig = np.zeros((0, 2))

    @property
    def values(self) -> np.ndarray:
        """``(ticks, 10)`` the rows computed so far (:data:`REFERENCE_ROW`)."""
        return self._values

    def extend(self, ticks: np.ndarray) -> None:
        """Compute the rows up to the largest of ``ticks``, a block at a time."""
        need = int(ticks.max(initial=0)) + 1
        if need > len(self._values):
            size = -(-need // self.block) * self.block
            rows = []
            for k in range(len(self._values), size):
                p, v, a = self.path._single(float(k * self.dt))
                rows.append(np.concatenate((p, v, a, [np.arctan2(v[1], v[0])])))
            self._values = np.concatenate((self._values, np.array(rows)), axis=0)
            heading = self._values[:, _HEADING]
            self.trig = np.stack((np.cos(heading), np.sin(heading)), axis=1)

    def at(self, ticks: np.ndarray) -> np.ndarray:
        self.extend(ticks)
        return self._values[ticks]


def scenario_max_delay(scenario: Scenario) -> float:
    """The largest delay any episode of the scenario can draw (s)."""
    bound = scenario.delay.max_delay
    r = scenario.randomisation
    if r.delay_kinds:
        bound = max(bound, r.tau_range[1])
    return bound


#: The channel's two forms (:mod:`.compiled_channel`: the tick and the view compiled).
CHANNEL = Forms(Channel, "auv_formation_env.core.compiled_channel:CompiledChannel")


class Physics:
    """Fleet, reference, links and channel of ``worlds`` worlds; see the module docstring.
    ``backend`` picks the fleet's and the channel's forms; the compiled assembly of a step is
    the subclass :class:`~.compiled_physics.CompiledPhysics` (:data:`PHYSICS`)."""

    def __init__(self, scenario: Scenario, worlds: int, agent_nodes: np.ndarray,
                 lead_agent: bool, max_delay: float | None = None, backend: str = "numpy"):
        self.scenario, self.worlds, self.backend = scenario, worlds, backend
        self.agent_nodes, self.lead_agent = agent_nodes, lead_agent
        self.fleet = make_fleet(scenario, worlds, backend)
        self.reference = ReferenceTable(scenario.reference, scenario.dt)
        self.offsets_leader_frame = scenario.formation.leader_frame_offsets(
            scenario.n_followers)
        self.links = LinkTable(worlds, scenario.n_nodes)
        config = ChannelConfig(dt=scenario.dt, period=scenario.period, phase=scenario.phase)
        ring = ring_ticks(scenario_max_delay(scenario) if max_delay is None else max_delay,
                          scenario.dt, scenario.max_steps)
        self.channel = pick(CHANNEL, backend, "the channel")(
            config, worlds, scenario.n_nodes, PAYLOAD_DIM, ring, scenario.max_steps)
        self.ticks = np.zeros(worlds, dtype=np.int64)
        self.leader_start = np.zeros((worlds, 3))
        self.state: np.ndarray | None = None
        self.agent_pv: np.ndarray | None = None
        self.snapshot: Snapshot | None = None

    def start(self, rows: np.ndarray, setups: list[EpisodeSetup]) -> Snapshot:
        """Install the episodes ``setups`` in the worlds ``rows`` (indices) at their tick 0."""
        s = self.scenario
        heading = np.radians(s.reference.heading_deg)
        vehicles = np.stack([e.vehicles for e in setups])
        state = self.fleet.initial_state(vehicles, heading, s.initial_speed)
        if self.state is None:
            self.state = np.zeros((self.worlds, *state.shape[1:]))
        self.state[rows] = state
        self.leader_start[rows] = np.stack([e.leader_start for e in setups])
        self.ticks[rows] = 0
        capacity = self.links.capacity
        for world, setup in zip(rows, setups, strict=True):
            self.links.load(int(world), setup.plan)
            delay, loss = setup.scenario.delay, setup.scenario.loss
            self.channel.configure(int(world), delay.form(), loss.form(), setup.delay_key,
                                   setup.loss_key)
        if self.links.capacity > capacity:
            self.channel.grow(self.links.capacity)
        mask = np.zeros(self.worlds, dtype=bool)
        mask[rows] = True
        self.channel.restart(mask)
        self.agent_pv = self.fleet.position_velocity(self.state)
        return self._advance(mask)

    def step(self, actions: np.ndarray) -> Snapshot:
        """One control step of every world; ``actions`` ``(worlds, agents, 3)``, finite and
        clipped to [-1, 1] (:func:`~auv_formation_env.core.fleet.check_actions`)."""
        if self.state is None:
            raise RuntimeError("step() called before reset()")
        # Action adapter and dynamics: agent_pv is still that of the state being stepped.
        self.state = self.fleet.step(self.state, actions, self.agent_pv)
        self.agent_pv = self.fleet.position_velocity(self.state)  # once per step
        self.ticks += 1
        return self._advance(None)

    def _advance(self, rows: np.ndarray | None) -> Snapshot:
        """Leader, links and channel at the worlds' current ticks; the channel advances ``rows``
        (all worlds if None)."""
        s = self.scenario
        reference = self.reference.at(self.ticks)
        reference_position = self.leader_start + reference[:, _DISPLACEMENT]
        reference_velocity = reference[:, _REFERENCE_VELOCITY]
        reference_acceleration = reference[:, _REFERENCE_ACCELERATION]
        followers = offsets_in_ned(self.offsets_leader_frame, reference[:, _HEADING])
        node_offset = np.concatenate((np.zeros((self.worlds, 1, 3)), followers), axis=1)
        agent_pv = self.agent_pv
        node_pv = agent_pv if self.lead_agent else np.concatenate(
            (np.concatenate((reference_position, reference_velocity), axis=1)[:, None],
             agent_pv), axis=1)
        node_position = node_pv[..., _POSITION]
        links = self.links
        distance = links.distances(node_position) if (
            links.needs_distance or self.channel.needs_distance) else None
        weights = links.weights(self.ticks, distance)
        payload = np.concatenate(
            (node_pv, np.broadcast_to(reference_velocity[:, None, :], (*node_pv.shape[:2], 3))),
            axis=-1)
        view = self.channel.step(payload, links.receivers, links.senders, weights, distance,
                                 rows)
        self.snapshot = Snapshot(
            time=self.ticks * s.dt, ticks=self.ticks.copy(),
            agent_position=agent_pv[..., _POSITION], agent_velocity=agent_pv[..., _VELOCITY],
            agent_attitude=self.fleet.attitude(self.state, agent_pv),
            agent_offset=node_offset[:, self.agent_nodes], node_position=node_position,
            node_velocity=node_pv[..., _VELOCITY], node_offset=node_offset,
            reference_position=reference_position, reference_velocity=reference_velocity,
            reference_acceleration=reference_acceleration, link_receivers=links.receivers,
            link_senders=links.senders, link_weights=weights, channel=view)
        return self.snapshot


#: The physics' two forms (:mod:`.compiled_physics`: the per-tick assembly compiled).
PHYSICS = Forms(Physics, "auv_formation_env.core.compiled_physics:CompiledPhysics")
