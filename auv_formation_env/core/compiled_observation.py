"""The observation on the ``numba`` backend: one compiled call
(:mod:`auv_formation_env.kernels.observation_build`) returning what
:func:`.observation.build_observation` returns, bit for bit (the metrics, rewards and termination
are one compiled call too, :func:`auv_formation_env.kernels.metrics.outcome`, made by the
task)."""

from __future__ import annotations

import numpy as np

from ..kernels import observation_build as observation_kernel
from ..task.observation import FLOAT32_MAX, ObservationLayout, SlotMap


def build_observation(layout: ObservationLayout, snapshot, slots: SlotMap,
                      dtype=np.float64) -> np.ndarray:
    """:func:`~.observation.build_observation`, compiled; with ``dtype=np.float32`` it is
    :func:`~.observation.as_float32` of it, written in one pass."""
    kernel = observation_kernel
    worlds, agents = snapshot.agent_position.shape[:2]
    out = np.empty((worlds, agents, layout.size), dtype=dtype)
    limit = FLOAT32_MAX if out.dtype == np.float32 else np.inf
    view = snapshot.channel
    c = np.ascontiguousarray  # one layout whatever the batch size: one compiled signature
    kernel.build(c(snapshot.agent_position), c(snapshot.agent_velocity),
                 c(snapshot.agent_attitude), c(snapshot.agent_offset),
                 c(snapshot.reference_velocity), c(snapshot.reference_acceleration),
                 c(view.valid), c(view.age), c(view.weight), c(view.content),
                 c(view.own_at_send), c(snapshot.node_offset), slots.links, slots.present,
                 slots.senders, slots.from_leader, limit, out)
    return out
