"""The physics on the ``numba`` backend: :class:`~.physics.Physics` with the per-tick assembly
compiled (:mod:`auv_formation_env.kernels.physics`) around the compiled fleet and channel; the
same :class:`~.physics.Snapshot`, bit for bit for every model whose fleet is the reference's."""

from __future__ import annotations

import numpy as np

from ..kernels.physics import assemble
from .physics import Physics, Snapshot


class CompiledPhysics(Physics):
    """See the module docstring."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs, backend="numba")
        self._flags: tuple | None = None

    def start(self, rows, setups):
        self._flags = None  # links and channel models change with the episodes
        return super().start(rows, setups)

    def _advance(self, rows):
        s, links, worlds = self.scenario, self.links, self.worlds
        if self._flags is None:
            self._flags = (links.needs_distance, links.needs_distance or
                           self.channel.needs_distance)
        range_limited, need_distance = self._flags
        reference = self.reference.at(self.ticks)
        agent_pv = self.agent_pv
        nodes = s.n_nodes
        reference_position = np.empty((worlds, 3))
        node_offset = np.empty((worlds, nodes, 3))
        node_pv = agent_pv if self.lead_agent else np.empty((worlds, nodes, 6))
        payload = np.empty((worlds, nodes, 9))
        distance, weights = np.empty((worlds, links.capacity)), np.empty((worlds, links.capacity))
        assemble(reference, self.leader_start, np.cos(reference[:, 9]), np.sin(reference[:, 9]),
                 self.offsets_leader_frame, agent_pv, self.lead_agent, self.ticks,
                 links.receivers, links.senders, links.table, links.starts, links.seg_graph,
                 links.comm_range, links.graphs > 1, need_distance, range_limited,
                 reference_position, node_offset, node_pv, payload, distance, weights)
        view = self.channel.step(payload, links.receivers, links.senders, weights, distance,
                                 rows)
        self.snapshot = Snapshot(
            time=self.ticks * s.dt, ticks=self.ticks.copy(),
            agent_position=agent_pv[..., 0:3], agent_velocity=agent_pv[..., 3:6],
            agent_attitude=self.fleet.attitude(self.state, agent_pv),
            agent_offset=node_offset[:, self.agent_nodes], node_position=node_pv[..., 0:3],
            node_velocity=node_pv[..., 3:6], node_offset=node_offset,
            reference_position=reference_position, reference_velocity=reference[:, 3:6],
            reference_acceleration=reference[:, 6:9], link_receivers=links.receivers,
            link_senders=links.senders, link_weights=weights, channel=view)
        return self.snapshot
