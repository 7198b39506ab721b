"""Seeded generators of communication graphs, from the paper's 5-node graph to clustered fleets.

Every random generator takes an explicit ``numpy.random.Generator``; none touches global state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ..registry import Registry
from ..validation import InputError
from .topology import Topology

#: The paper's §4 adjacency (1 leader, node 0, and 4 followers), undirected, as printed.
PAPER_ADJACENCY = np.array([
    [0, 1, 1, 0, 0],
    [1, 0, 0, 1, 1],
    [1, 0, 0, 0, 1],
    [0, 1, 0, 0, 0],
    [0, 1, 1, 0, 0],
], dtype=float)


#: Most nodes of a generated graph. The generators and :class:`Topology` hold dense (n, n)
#: float64 matrices (adjacency, Laplacian, pairwise distances), 8 n^2 bytes each: 0.75 GiB at
#: this bound, 74.5 GiB at 100,000 nodes. It admits the largest scenario (10,000 followers and
#: the leader).
MAX_NODES = 10_001


def dense_gib(n: int) -> float:
    """Memory (GiB) of one dense (n, n) float64 matrix."""
    return 8.0 * n * n / 2**30


def _check_n(n: int, minimum: int, kind: str, name: str = "n") -> None:
    ok = isinstance(n, (int, np.integer)) and not isinstance(n, (bool, np.bool_))
    if not (ok and n >= minimum):
        raise InputError(f"{name}: got {n!r}; allowed: an integer >= {minimum} for a {kind} "
                         "graph")
    if n > MAX_NODES:
        raise InputError(f"{name}: got {n} nodes; allowed: {minimum}..{MAX_NODES} for a {kind} "
                         f"graph (its dense (n, n) matrices would need {dense_gib(n):.1f} GiB "
                         "each)")


def paper() -> Topology:
    """The 5-node undirected graph of the paper's §4 (degrees 2, 3, 2, 1, 2)."""
    return Topology(PAPER_ADJACENCY, directed=False, leader=0, name="paper")


def line(n: int) -> Topology:
    _check_n(n, 2, "line")
    a = np.zeros((n, n))
    k = np.arange(n - 1)
    a[k, k + 1] = a[k + 1, k] = 1.0
    return Topology(a, leader=0, name=f"line-{n}")


def ring(n: int) -> Topology:
    _check_n(n, 3, "ring")
    a = np.zeros((n, n))
    k = np.arange(n)
    a[k, (k + 1) % n] = a[(k + 1) % n, k] = 1.0
    return Topology(a, leader=0, name=f"ring-{n}")


def star(n: int, center: int = 0) -> Topology:
    _check_n(n, 2, "star")
    if not 0 <= center < n:
        raise InputError(f"center: got {center}; allowed: 0..{n - 1}")
    a = np.zeros((n, n))
    a[center, :] = a[:, center] = 1.0
    a[center, center] = 0.0
    return Topology(a, leader=center, name=f"star-{n}")


def complete(n: int) -> Topology:
    _check_n(n, 2, "complete")
    return Topology(np.ones((n, n)) - np.eye(n), leader=0, name=f"complete-{n}")


def pairwise_distances(positions: np.ndarray) -> np.ndarray:
    """``(..., n, n)`` Euclidean distances between the rows of ``positions`` ``(..., n, d)``."""
    diff = positions[..., :, None, :] - positions[..., None, :, :]
    return np.sqrt(np.sum(diff * diff, axis=-1))


def knn(positions: np.ndarray, k: int, directed: bool = False) -> Topology:
    """k-nearest neighbours: i receives from its k nearest vehicles (symmetrised unless directed).

    Ties are broken by index, so the result is deterministic.
    """
    positions = np.asarray(positions, dtype=float)
    n = positions.shape[0]
    _check_n(n, 2, "k-nearest-neighbour")
    if not (isinstance(k, (int, np.integer)) and 1 <= k <= n - 1):
        raise InputError(f"k: got {k!r}; allowed: an integer in 1..{n - 1}")
    d = pairwise_distances(positions)
    np.fill_diagonal(d, np.inf)
    nearest = np.argsort(d, axis=1, kind="stable")[:, :k]
    a = np.zeros((n, n))
    a[np.repeat(np.arange(n), k), nearest.ravel()] = 1.0
    if not directed:
        a = np.maximum(a, a.T)
    return Topology(a, directed=directed, leader=0, name=f"knn-{k}")


def proximity(positions: np.ndarray, comm_range: float) -> Topology:
    """Range-limited links: i and j hear each other when closer than ``comm_range`` (m)."""
    if not (np.isfinite(comm_range) and comm_range > 0):
        raise InputError(f"comm_range: got {comm_range!r}; allowed: a finite range > 0 m")
    positions = np.asarray(positions, dtype=float)
    a = (pairwise_distances(positions) <= comm_range).astype(float)
    np.fill_diagonal(a, 0.0)
    return Topology(a, leader=0, name=f"proximity-{comm_range:g}m")


def random_connected(
    n: int, p: float, rng: np.random.Generator, repair: bool = False, max_tries: int = 1000
) -> Topology:
    """Erdős–Rényi G(n, p), redrawn until connected, or (``repair=True``) drawn once and repaired
    by linking each further component to a random node of the first, with one random edge."""
    _check_n(n, 2, "random")
    if not (0 < p <= 1):
        raise InputError(f"p: got {p!r}; allowed: an edge probability in (0, 1]")
    if not repair:
        _check_connectable(n, p, max_tries)
    for _ in range(1 if repair else max_tries):
        upper = np.triu(rng.random((n, n)) < p, k=1)
        a = (upper | upper.T).astype(float)
        topo = Topology(a, leader=0)
        if topo.is_connected:
            return Topology(a, leader=0, name=f"random-{n}-p{p:g}")
    if not repair:
        raise InputError(f"p: {p:g} gave no connected graph on {n} nodes in {max_tries} draws; "
                         "allowed: a larger p, or repair=True")
    labels = _components(a)
    for label in range(1, labels.max() + 1):
        i = rng.choice(np.nonzero(labels == 0)[0])
        j = rng.choice(np.nonzero(labels == label)[0])
        a[i, j] = a[j, i] = 1.0
    return Topology(a, leader=0, name=f"random-{n}-p{p:g}-repaired")


def _check_connectable(n: int, p: float, tries: int) -> None:
    """Refuse a p so small that no draw of G(n, p) can be expected to be connected, instead of
    redrawing ``tries`` times. A connected graph needs n - 1 edges; the edge count is binomial
    with mean m = p n (n - 1) / 2, and by the Chernoff bound P(edges >= n - 1) <=
    exp(-m) (e m / (n - 1))^(n - 1) when m < n - 1. Refused when ``tries`` times that is below
    1e-6."""
    need, mean = n - 1, p * n * (n - 1) / 2
    if mean >= need:
        return
    log_bound = -mean + need * (1.0 + math.log(mean / need))
    if math.log(tries) + log_bound < math.log(1e-6):
        raise InputError(f"p: got {p:g} on {n} nodes: a draw has about {mean:.0f} edges where a "
                         f"connected graph needs {need}; allowed: p well above {2 / n:.3g} "
                         "(about ln(n) / n), or repair=True")


def _components(a: np.ndarray) -> np.ndarray:
    """Component label of each node of an undirected graph, 0 for node 0's component."""
    labels = -np.ones(len(a), dtype=int)
    label = 0
    for start in range(len(a)):
        if labels[start] >= 0:
            continue
        reached = Topology(a).reachable_from(start)
        labels[reached & (labels < 0)] = label
        label += 1
    return labels


def _check_hybrid(clusters: int, cluster_size: int) -> None:
    if not (isinstance(clusters, (int, np.integer)) and not isinstance(clusters, bool)
            and clusters >= 1):
        raise InputError(f"clusters: got {clusters!r}; allowed: an integer >= 1")
    if not (isinstance(cluster_size, (int, np.integer)) and not isinstance(cluster_size, bool)
            and cluster_size >= 1):
        raise InputError(f"cluster_size: got {cluster_size!r}; allowed: an integer >= 1 "
                         "(the pilot counts)")
    _check_n(1 + clusters * cluster_size, 2, "hybrid", name="1 + clusters * cluster_size")


def hybrid(
    clusters: int,
    cluster_size: int,
    member_links: str = "none",
    positions: np.ndarray | None = None,
    comm_range: float | None = None,
    pilot_links: bool = False,
) -> Topology:
    """The paper's hybrid clustered topology (§2.3), directed.

    Node 0 is the virtual leader l0. Cluster ``c`` (0-based) holds ``cluster_size`` vehicles, its
    pilot ``l_{c+1}`` first: nodes ``1 + c * cluster_size`` (pilot) to ``(c + 1) * cluster_size``.
    Links: l0 -> every pilot (one-way: the virtual leader listens to nobody); pilot <-> each member
    of its cluster; optionally members among themselves: ``member_links="all"``, or ``"range"``
    (within ``comm_range`` metres at ``positions``); optionally ``pilot_links`` between pilots
    (a ring), the inter-group exchange the paper also mentions. The leader reaches every node.
    """
    _check_hybrid(clusters, cluster_size)
    if member_links not in ("none", "all", "range"):
        raise InputError(f"member_links: got {member_links!r}; allowed: none, all, range")
    n = 1 + clusters * cluster_size
    a = np.zeros((n, n))
    pilots = 1 + cluster_size * np.arange(clusters)
    a[pilots, 0] = 1.0  # pilots receive from l0
    for pilot in pilots:
        members = np.arange(pilot + 1, pilot + cluster_size)
        a[members, pilot] = a[pilot, members] = 1.0
        if member_links == "all":
            block = np.ix_(members, members)
            a[block] = 1.0 - np.eye(len(members))
        elif member_links == "range":
            if positions is None or comm_range is None:
                raise InputError("member_links='range' needs positions and comm_range")
            pos = np.asarray(positions, dtype=float)
            if pos.shape[0] != n:
                raise InputError(f"positions: got {pos.shape[0]} rows; allowed: {n}")
            close = pairwise_distances(pos[members]) <= comm_range
            np.fill_diagonal(close, False)
            a[np.ix_(members, members)] = close
    if pilot_links and clusters > 1:
        for c in range(clusters):
            nxt = pilots[(c + 1) % clusters]
            a[pilots[c], nxt] = a[nxt, pilots[c]] = 1.0
    return Topology(a, directed=True, leader=0, name=f"hybrid-{clusters}x{cluster_size}")


def clustered_positions(
    clusters: int, cluster_size: int, area: float, rng: np.random.Generator
) -> np.ndarray:
    """Plan positions for a hybrid fleet: l0 at the centre of an ``area`` square, cluster centres on
    a circle of radius area / 3, each cluster's vehicles uniform within area / 10 of its centre."""
    if clusters < 1 or cluster_size < 1:
        return np.zeros((1, 2))
    centre = np.full(2, area / 2)
    angle = 2 * np.pi * np.arange(clusters) / clusters
    centres = centre + area / 3 * np.stack((np.cos(angle), np.sin(angle)), axis=-1)
    spread = rng.uniform(-area / 10, area / 10, size=(clusters, cluster_size, 2))
    return np.concatenate((centre[None], (centres[:, None] + spread).reshape(-1, 2)))


def circle_layout(n: int, radius: float = 1.0) -> np.ndarray:
    """Node positions evenly on a circle, for drawing graphs without positions."""
    angle = 2 * np.pi * np.arange(n) / max(n, 1)
    return radius * np.stack((np.cos(angle), np.sin(angle)), axis=-1)


# --- the registry of graph kinds (TopologySpec.kind) --------------------------------------

@runtime_checkable
class GraphGenerator(Protocol):
    """Builds a graph of ``n`` nodes (node 0 the leader) and the node positions it used (m)."""

    draws: bool  # whether it draws from rng (else the scenario alone fixes the graph)

    def __call__(self, n: int, rng: np.random.Generator, **options) -> tuple[Topology,
                                                                          np.ndarray]: ...


@dataclass(frozen=True)
class GraphKind:
    """A registered generator: ``build(n, rng, **options)``; options are TopologySpec's k, p,
    comm_range, clusters, cluster_size, member_links and the placement ``area`` (m)."""

    build: Callable[..., tuple[Topology, np.ndarray]]
    draws: bool = False

    def __call__(self, n: int, rng: np.random.Generator, **options):
        return self.build(n, rng, **options)


#: Graph generators by kind.
KINDS: Registry[GraphKind] = Registry("kind", GraphGenerator)


def register_graph(name: str, build: Callable, draws: bool = False,
                   example: dict | None = None) -> GraphKind:
    """Register a graph generator ``build(n, rng, **options) -> (Topology, positions)``;
    ``example``: the ``[topology]`` settings it runs with where its defaults do not suffice
    (``n_followers`` among them if it needs a particular team)."""
    return KINDS.register(name, GraphKind(build, draws), example=example)


def _hybrid(n, rng, *, comm_range, area, clusters, cluster_size, member_links, **_):
    _check_hybrid(clusters, cluster_size)  # before the positions are drawn
    positions = clustered_positions(clusters, cluster_size, area, rng)
    topo = hybrid(clusters, cluster_size, member_links=member_links, positions=positions,
                  comm_range=comm_range)
    return topo, positions


def _placed(kind: str):
    """knn or proximity over positions drawn uniformly in an area x area square (m)."""
    def build(n, rng, *, k, comm_range, area, **_):
        _check_n(n, 2, kind)
        positions = rng.uniform(0, area, size=(n, 2))
        topo = knn(positions, k) if kind == "knn" else proximity(positions, comm_range)
        return topo, positions
    return build


def given(adjacency, n: int | None = None) -> Topology:
    """The graph of an explicit weighted adjacency (``a_ij``: the weight with which i hears j;
    row i, column 0 is the pinning gain g_i of follower i), directed unless it is symmetric;
    ``n``, when given, is the number of nodes it must have."""
    a = np.asarray(adjacency, dtype=float) if _numeric(adjacency) else None
    if a is None or a.ndim != 2 or a.size == 0:
        raise InputError(f"adjacency: got {adjacency!r}; allowed: an (n, n) table of weights "
                         "(a list of rows of numbers)")
    if n is not None and a.shape != (n, n):
        raise InputError(f"adjacency: got shape {a.shape}; allowed: ({n}, {n}), one row and "
                         "column per node (the leader first)")
    _check_n(len(a), 2, "adjacency", "adjacency nodes")
    return Topology(a, directed=not np.array_equal(a, a.T), name="adjacency")


def _numeric(value) -> bool:
    """A rectangular table of real numbers (bools and strings are not)."""
    try:
        rows = [list(row) for row in value]
    except TypeError:
        return False
    return len({len(r) for r in rows}) <= 1 and all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool,
                                                                                    np.bool_))
        for r in rows for v in r)


def _given(n, rng, *, adjacency=(), **_):
    if not len(adjacency):
        raise InputError("adjacency: kind 'adjacency' was given no matrix; allowed: the "
                         "scenario's topology.adjacency, or --adjacency FILE on the command line")
    return given(adjacency, n), circle_layout(n)


def _fixed(make: Callable[[int], Topology]):
    return lambda n, rng, **_: (make(n), circle_layout(n))


register_graph("paper", lambda n, rng, **_: (paper(), circle_layout(5)))
register_graph("line", _fixed(line))
register_graph("ring", _fixed(ring))
register_graph("star", _fixed(star))
register_graph("complete", _fixed(complete))
register_graph("knn", _placed("knn"), draws=True)
register_graph("random", lambda n, rng, *, p, **_: (random_connected(n, p, rng),
                                                    circle_layout(n)), draws=True)
register_graph("proximity", _placed("proximity"), draws=True)
register_graph("hybrid", _hybrid, example={"clusters": 2, "cluster_size": 2})
#: A weighted, directed 5-node graph (leader 0 and 4 followers): the example the adjacency kind
#: runs with in the agreement tests (weights other than 1, so a law that ignores them shows).
_WEIGHTED = [[0, 0, 0, 0, 0], [2.0, 0, 0.5, 0, 0], [0, 1.5, 0, 0.75, 0], [0, 0, 3.0, 0, 1.25],
             [0.5, 0, 0, 2.5, 0]]
register_graph("adjacency", _given, example={"adjacency": _WEIGHTED})


def from_kind(
    kind: str,
    n: int = 5,
    rng: np.random.Generator | None = None,
    k: int = 2,
    p: float = 0.3,
    comm_range: float = 400.0,
    area: float = 1000.0,
    clusters: int = 4,
    cluster_size: int = 12,
    member_links: str = "none",
    adjacency=(),
) -> tuple[Topology, np.ndarray]:
    """Build a graph by name; returns it and the node positions used (or a circle layout).

    Random kinds draw positions uniformly in an ``area`` x ``area`` square (m) from ``rng``;
    kind "adjacency" is the given weighted ``adjacency`` (:func:`given`).
    """
    generator = KINDS.get(kind)
    rng = rng if rng is not None else np.random.default_rng(0)
    return generator(n, rng, k=k, p=p, comm_range=comm_range, area=area, clusters=clusters,
                     cluster_size=cluster_size, member_links=member_links, adjacency=adjacency)
