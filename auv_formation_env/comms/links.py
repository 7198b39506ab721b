"""Link processes of a batch whose worlds have different graphs: which directed links exist now,
and their weights, per world.

One world's episode fixes a :class:`LinkPlan`: its candidate links (the union of every graph it can
show: one static graph, a switching pool, or every ordered pair for range-limited proximity), a
weight table per graph, a switching schedule, and a communication range. A :class:`LinkTable` holds
the plans of all worlds as padded ``(worlds, capacity)`` arrays, so one vectorised expression gives
every world's current weights; padding links have weight 0 and never send.

Only links *into agents* are kept: the virtual leader is scripted and reads nothing, so a message
to it would never be observed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .topology import Topology


@dataclass(frozen=True)
class LinkPlan:
    """One world's link process for one episode.

    Attributes:
        receivers, senders: ``(links,)`` node indices, sorted by receiver then sender.
        table: ``(graphs, links)`` weight of each candidate link in each graph (0: absent).
        starts: ``(segments,)`` first tick of each schedule segment, increasing, ``starts[0] == 0``.
        graphs: ``(segments,)`` index into ``table`` of each segment's graph.
        comm_range: links exist only while their vehicles are within this range (m); inf: always.
        name: the graph's label (of the first segment).
    """

    receivers: np.ndarray
    senders: np.ndarray
    table: np.ndarray
    starts: np.ndarray
    graphs: np.ndarray
    comm_range: float = math.inf
    name: str = ""

    @property
    def size(self) -> int:
        return int(self.receivers.shape[0])

    @classmethod
    def from_topologies(cls, pool: tuple[Topology, ...], receivers_of_interest: np.ndarray,
                        starts: np.ndarray | None = None, graphs: np.ndarray | None = None,
                        comm_range: float = math.inf) -> LinkPlan:
        """The union of the pool's links into the given nodes, with one weight row per graph."""
        stack = np.stack([t.adjacency for t in pool])
        keep = np.zeros(stack.shape[1], dtype=bool)
        keep[receivers_of_interest] = True
        present = stack.any(axis=0) & keep[:, None]
        receivers, senders = np.nonzero(present)  # row-major: sorted by receiver, then sender
        table = stack[:, receivers, senders]
        starts = np.zeros(1, dtype=np.int64) if starts is None else starts
        graphs = np.zeros(1, dtype=np.int64) if graphs is None else graphs
        return cls(receivers.astype(np.int64), senders.astype(np.int64), table,
                   np.asarray(starts, dtype=np.int64), np.asarray(graphs, dtype=np.int64),
                   float(comm_range), pool[0].name)

    def in_degree(self, n_nodes: int) -> np.ndarray:
        return np.bincount(self.receivers, minlength=n_nodes)


class LinkTable:
    """Every world's :class:`LinkPlan` as padded arrays; see the module docstring."""

    def __init__(self, worlds: int, n_nodes: int):
        self.worlds, self.n_nodes = worlds, n_nodes
        self.capacity = 0
        self.graphs = 1
        self.segments = 1
        self._allocate(0, 1, 1)
        self.plans: list[LinkPlan | None] = [None] * worlds

    def _allocate(self, capacity: int, graphs: int, segments: int) -> None:
        w = self.worlds
        old = getattr(self, "receivers", None)
        receivers = np.zeros((w, capacity), dtype=np.int64)
        senders = np.zeros((w, capacity), dtype=np.int64)
        present = np.zeros((w, capacity), dtype=bool)
        table = np.zeros((w, graphs, capacity))
        starts = np.full((w, segments), np.iinfo(np.int64).max, dtype=np.int64)
        seg_graph = np.zeros((w, segments), dtype=np.int64)
        comm_range = np.full(w, math.inf)
        if old is not None:
            c, g, s = self.capacity, self.graphs, self.segments
            receivers[:, :c], senders[:, :c], present[:, :c] = \
                self.receivers, self.senders, self.present
            table[:, :g, :c] = self.table
            starts[:, :s], seg_graph[:, :s] = self.starts, self.seg_graph
            comm_range[:] = self.comm_range
        self.receivers, self.senders, self.present = receivers, senders, present
        self.table, self.starts, self.seg_graph = table, starts, seg_graph
        self.comm_range = comm_range
        self.capacity, self.graphs, self.segments = capacity, graphs, segments

    def load(self, world: int, plan: LinkPlan) -> bool:
        """Install ``plan`` in ``world`` (episode set-up); True if the arrays had to grow."""
        need = (max(plan.size, self.capacity), max(plan.table.shape[0], self.graphs),
                max(len(plan.starts), self.segments))
        grown = need != (self.capacity, self.graphs, self.segments)
        if grown:
            self._allocate(*need)
        n = plan.size
        self.receivers[world] = 0
        self.senders[world] = 0
        self.present[world] = False
        self.table[world] = 0.0
        self.starts[world] = np.iinfo(np.int64).max
        self.seg_graph[world] = 0
        self.receivers[world, :n], self.senders[world, :n] = plan.receivers, plan.senders
        self.present[world, :n] = True
        self.table[world, :plan.table.shape[0], :n] = plan.table
        self.starts[world, :len(plan.starts)] = plan.starts
        self.seg_graph[world, :len(plan.graphs)] = plan.graphs
        self.comm_range[world] = plan.comm_range
        self.plans[world] = plan
        return grown

    @property
    def needs_distance(self) -> bool:
        return bool(np.isfinite(self.comm_range).any())

    def weights(self, ticks: np.ndarray, distance: np.ndarray | None) -> np.ndarray:
        """``(worlds, capacity)`` weights now: the scheduled graph's, zero beyond range."""
        if self.graphs == 1:  # static graphs: no schedule to look up
            weights = self.table[:, 0]
        else:
            segment = (self.starts <= ticks[:, None]).sum(axis=1) - 1
            graph = self.seg_graph[np.arange(self.worlds), np.maximum(segment, 0)]
            weights = self.table[np.arange(self.worlds), graph]
        if distance is not None and self.needs_distance:
            weights = np.where(distance <= self.comm_range[:, None], weights, 0.0)
        return weights

    def distances(self, positions: np.ndarray) -> np.ndarray:
        """``(worlds, capacity)`` length of every link (m) from node positions
        ``(worlds, nodes, 3)``; padding links get 0."""
        worlds, nodes = positions.shape[:2]
        flat = positions.reshape(worlds * nodes, 3)
        shift = nodes * np.arange(worlds)[:, None]
        diff = flat[self.senders + shift] - flat[self.receivers + shift]
        return np.sqrt(np.sum(diff * diff, axis=-1))
