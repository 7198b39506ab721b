"""Link processes: how an episode's graph changes over time (``TopologySpec.switching``).

A process turns the episode's graph (and, for a switching pool, a builder of the pool's graphs)
into the :class:`.links.LinkPlan` the channel runs. Proximity graphs, whose links follow the
positions, are planned by the episode set-up before any process is asked.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..registry import Registry
from .channel import TICK_CAP
from .links import LinkPlan
from .topology import Topology


@runtime_checkable
class LinkProcess(Protocol):
    """``process(spec, topology, build, rng, horizon_ticks, dt, agent_nodes) -> LinkPlan``:
    ``spec`` the scenario's TopologySpec, ``topology`` the graph at t = 0, ``build(kind)`` a
    graph of another kind over the same nodes, ``dt`` the tick (s)."""

    def __call__(self, spec: Any, topology: Topology, build: Callable[[str], Topology],
                 rng: np.random.Generator, horizon_ticks: int, dt: float,
                 agent_nodes: np.ndarray) -> LinkPlan: ...


def switching_schedule(rng: np.random.Generator, pool_size: int, mean_dwell: float,
                       horizon_ticks: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A random switching process: dwell times ~ Exp(mean_dwell) (s), each new graph a random
    other member of the pool. Returns (start ticks, graph index) of enough segments to cover the
    episode with margin."""
    segments = math.ceil(4 * horizon_ticks * dt / mean_dwell) + 8
    dwell = rng.exponential(mean_dwell, size=(1, segments))
    starts = np.concatenate((np.zeros((1, 1)), np.cumsum(dwell, axis=1)[:, :-1]), axis=1)
    raw = starts / dt - 1e-9  # a start past TICK_CAP (a dwell of 1e300 s) never comes
    starts = np.ceil(np.where(raw <= TICK_CAP, raw, TICK_CAP)).astype(np.int64)[0]
    if pool_size == 1:
        return starts, np.zeros(segments, dtype=np.int64)
    first = rng.integers(0, pool_size, size=(1, 1))  # a walk that never stays put
    steps = rng.integers(1, pool_size, size=(1, segments - 1))
    index = (np.concatenate((first, first + np.cumsum(steps, axis=1)), axis=1) % pool_size)[0]
    return starts, index.astype(np.int64)


def static(spec, topology, build, rng, horizon_ticks, dt, agent_nodes) -> LinkPlan:
    """One graph for the whole episode."""
    return LinkPlan.from_topologies((topology,), agent_nodes)


def random_switching(spec, topology, build, rng, horizon_ticks, dt, agent_nodes) -> LinkPlan:
    """Switch among ``spec.switching_pool`` (or the spec's own kind) after exponential dwell
    times of mean ``spec.mean_dwell`` (s)."""
    pool = tuple(build(kind) for kind in spec.switching_pool or (spec.kind,))
    starts, graphs = switching_schedule(rng, len(pool), spec.mean_dwell, horizon_ticks, dt)
    return LinkPlan.from_topologies(pool, agent_nodes, starts, graphs)


#: Link processes by name (``TopologySpec.switching``).
SWITCHING: Registry[LinkProcess] = Registry("topology.switching", LinkProcess)


def register_link_process(name: str, process: LinkProcess) -> LinkProcess:
    """Register a link process under ``name``."""
    return SWITCHING.register(name, process)


register_link_process("none", static)
register_link_process("random", random_switching)
