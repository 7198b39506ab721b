"""Topologies that change during an episode: a fixed schedule, a random switching process drawn per
episode, and range-limited proximity recomputed from positions.

Each is a *link process*: it fixes a set of candidate directed links once (the union of every graph
it can produce) and, per tick, returns which of them exist now and their weights, as
``(batch, links)`` arrays. The channel sends only on existing links; a message already in flight
still arrives after its link disappears.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .topology import LinkSet, Topology


def union_links(topologies: Sequence[Topology]) -> tuple[LinkSet, np.ndarray]:
    """Links present in any of the graphs, and each graph's weights on them ``(graphs, links)``."""
    n = {t.n for t in topologies}
    if len(n) != 1:
        raise ValueError(f"topologies: node counts {sorted(n)} differ; allowed: one node count")
    stack = np.stack([t.adjacency for t in topologies])
    receivers, senders = np.nonzero(stack.any(axis=0))
    weights = stack[:, receivers, senders]
    links = LinkSet(receivers, senders, weights.max(axis=0), n_nodes=n.pop())
    return links, weights


class StaticLinks:
    """A graph that never changes."""

    def __init__(self, topology: Topology):
        self.topology = topology
        self.links = topology.links()

    def reset(self, rng: np.random.Generator, batch: int, horizon_ticks: int, dt: float) -> None:
        self._batch = batch

    def active(self, tick: int, positions: np.ndarray | None = None):
        shape = (self._batch, self.links.size)
        return np.ones(shape, dtype=bool), np.broadcast_to(self.links.weights, shape)


@dataclass(frozen=True)
class SwitchingSchedule:
    """Graph ``topologies[k]`` holds from ``times[k]`` (s) to the next time; ``times[0] == 0``."""

    times: tuple[float, ...]
    topologies: tuple[Topology, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.topologies) or not self.times:
            raise ValueError(f"times, topologies: got {len(self.times)} and "
                             f"{len(self.topologies)}; allowed: equal, non-zero lengths")
        t = np.asarray(self.times, dtype=float)
        if t[0] != 0 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
            raise ValueError(f"times: got {self.times}; allowed: increasing, starting at 0")

    def topology_at(self, time: float) -> Topology:
        return self.topologies[int(np.searchsorted(self.times, time, side="right")) - 1]


@dataclass(frozen=True)
class RandomSwitching:
    """A per-episode random switching process: dwell times ~ Exp(mean ``mean_dwell`` s), each new
    graph drawn uniformly from ``pool`` (different from the current one when the pool allows)."""

    pool: tuple[Topology, ...]
    mean_dwell: float

    def __post_init__(self) -> None:
        if len(self.pool) < 1:
            raise ValueError("pool: got no graphs; allowed: at least one Topology")
        if not (math.isfinite(self.mean_dwell) and self.mean_dwell > 0):
            raise ValueError(f"mean_dwell: got {self.mean_dwell!r}; allowed: a finite time > 0 s")


class SwitchingLinks:
    """Link process of a :class:`SwitchingSchedule` (all worlds alike) or a
    :class:`RandomSwitching` (each world draws its own schedule at reset)."""

    def __init__(self, process: SwitchingSchedule | RandomSwitching):
        self.process = process
        pool = process.topologies if isinstance(process, SwitchingSchedule) else process.pool
        self.links, self._weights = union_links(pool)
        self._masks = self._weights > 0

    def reset(self, rng: np.random.Generator, batch: int, horizon_ticks: int, dt: float) -> None:
        """Fix each world's schedule as (start tick, graph index) arrays ``(batch, segments)``."""
        if isinstance(self.process, SwitchingSchedule):
            starts = np.ceil(np.asarray(self.process.times) / dt - 1e-9).astype(np.int64)
            self._starts = np.broadcast_to(starts, (batch, len(starts)))
            self._index = np.broadcast_to(np.arange(len(starts)), (batch, len(starts)))
            return
        p = len(self.process.pool)
        segments = math.ceil(4 * horizon_ticks * dt / self.process.mean_dwell) + 8
        dwell = rng.exponential(self.process.mean_dwell, size=(batch, segments))
        starts = np.concatenate((np.zeros((batch, 1)), np.cumsum(dwell, axis=1)[:, :-1]), axis=1)
        self._starts = np.ceil(starts / dt - 1e-9).astype(np.int64)
        if p == 1:
            self._index = np.zeros((batch, segments), dtype=np.int64)
        else:  # a random walk on the pool that never stays put: steps of 1..p-1 modulo p
            first = rng.integers(0, p, size=(batch, 1))
            steps = rng.integers(1, p, size=(batch, segments - 1))
            self._index = np.concatenate((first, first + np.cumsum(steps, axis=1)), axis=1) % p

    def segment(self, tick: int) -> np.ndarray:
        """Index into the pool of each world's graph at ``tick``, ``(batch,)``."""
        seg = (self._starts <= tick).sum(axis=1) - 1
        return self._index[np.arange(len(seg)), seg]

    def active(self, tick: int, positions: np.ndarray | None = None):
        graph = self.segment(tick)
        return self._masks[graph], self._weights[graph]


class ProximityLinks:
    """Range-limited links, recomputed from positions every tick: every ordered pair is a
    candidate, and a link exists while its two vehicles are within ``comm_range`` metres.

    Candidates grow as n (n - 1); meant for groups up to a few hundred vehicles.
    """

    def __init__(self, n: int, comm_range: float, weight: float = 1.0):
        if not (math.isfinite(comm_range) and comm_range > 0):
            raise ValueError(f"comm_range: got {comm_range!r}; allowed: a finite range > 0 m")
        receivers, senders = np.nonzero(~np.eye(n, dtype=bool))
        self.links = LinkSet(receivers, senders, np.full(len(receivers), float(weight)), n)
        self.comm_range = float(comm_range)

    def reset(self, rng: np.random.Generator, batch: int, horizon_ticks: int, dt: float) -> None:
        self._batch = batch

    def active(self, tick: int, positions: np.ndarray | None = None):
        if positions is None:
            raise ValueError("positions: proximity links need vehicle positions (batch, n, 3)")
        diff = positions[:, self.links.senders] - positions[:, self.links.receivers]
        mask = np.sum(diff * diff, axis=-1) <= self.comm_range**2
        return mask, np.where(mask, self.links.weights, 0.0)
