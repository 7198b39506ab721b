"""The physics on the ``numba`` backend: :class:`~.physics.Physics` with the per-tick assembly
compiled (:mod:`auv_formation_env.kernels.assembly`) around the compiled fleet and channel; the
same :class:`~.physics.Snapshot` values, bit for bit for every model whose fleet is the
reference's.

The per-step path allocates nothing: the assembly writes into buffers made once per shape, and
the snapshot over them is one object, made again only when an episode start may have changed
the link arrays. The snapshot's contract allows it: its arrays are valid until the next step.
"""

from __future__ import annotations

from ..kernels.assembly import PV_POSITION, PV_VELOCITY, Assembly, advance
from .physics import Physics, Snapshot


class CompiledPhysics(Physics):
    """See the module docstring."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._flags: tuple | None = None
        self._out = None  # the assembly's output buffers (kernels.assembly.Assembly)
        self._view = None  # the snapshot over them, with the channel view it was made with

    def __setstate__(self, state: dict) -> None:
        """Loaded (pickle, deepcopy): the snapshot's views of the buffers came back as copies,
        so the next step makes them again."""
        self.__dict__.update(state)
        self._view = None

    def start(self, rows, setups):
        self._flags = None  # links and channel models change with the episodes
        self._view = None  # and the link arrays may grow
        return super().start(rows, setups)

    def _buffers(self) -> tuple:
        w, links = self.worlds, self.links
        nodes, agents = self.scenario.n_nodes, len(self.agent_nodes)
        if self._out is None or self._out.weights.shape[1] != links.capacity:
            self._out = Assembly.empty(w, nodes, agents, links.capacity)
            self._view = None
        return self._out

    def _advance(self, rows):
        links = self.links
        if self._flags is None:
            self._flags = (links.needs_distance, links.needs_distance or
                           self.channel.needs_distance, links.graphs > 1)
        range_limited, need_distance, scheduled = self._flags
        out = self._buffers()
        agent_pv = self.agent_pv
        attitude = self.fleet.attitude(self.state, agent_pv)
        reference = self.reference
        args = (self.leader_start, self.offsets_leader_frame, agent_pv, attitude,
                self.lead_agent, self.ticks, self.scenario.dt, links.receivers, links.senders,
                links.table, links.starts, links.seg_graph, links.comm_range, scheduled,
                need_distance, range_limited, *out)
        if not advance(reference.values, reference.trig, *args):
            reference.extend(self.ticks)
            advance(reference.values, reference.trig, *args)
        view = self.channel.advance(out.payload, links.receivers, links.senders, out.weights,
                                    out.distance, rows)
        if self._view is None or self._view.channel is not view:
            self._view = self._snapshot(out, view)
        self.snapshot = self._view
        return self.snapshot

    def _snapshot(self, out, view) -> Snapshot:
        """The snapshot over the buffers (views of them; agents are the nodes from the first
        agent node on, so no gather is needed)."""
        first = int(self.agent_nodes[0])
        links, pv = self.links, out.node_pv
        position = slice(PV_POSITION, PV_POSITION + 3)
        velocity = slice(PV_VELOCITY, PV_VELOCITY + 3)
        return Snapshot(
            time=out.time, ticks=out.ticks, agent_position=pv[:, first:, position],
            agent_velocity=pv[:, first:, velocity], agent_attitude=out.attitude,
            agent_offset=out.node_offset[:, first:], node_position=pv[..., position],
            node_velocity=pv[..., velocity], node_offset=out.node_offset,
            reference_position=out.reference_position,
            reference_velocity=out.reference_velocity,
            reference_acceleration=out.reference_acceleration, link_receivers=links.receivers,
            link_senders=links.senders, link_weights=out.weights, channel=view)
