"""The closed loop of the consensus law in error coordinates: the matrix M of either loop
(the followers' grounded Laplacian with the leader exact, or the whole graph's Laplacian), its
checks, and stability at zero delay. See ``analysis.margins`` for the two loops and forms.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..validation import InputError

FORMS = ("eq16", "symmetric")
LEADERS = ("exact", "node")

#: progress(done, total) during a sweep.
Progress = Callable[[int, int], None]


#: Largest gain gamma and link weight a_ij the margin analysis takes: far beyond any design
#: (the paper's gamma is 2, its weights 1), and small enough that gamma (1 + lambda) stays finite
#: on the largest graph (10,001 nodes).
MAX_GAIN = 1e3
MAX_WEIGHT = 1e6


def check_arguments(gamma: float, form: str, leader: str = "exact") -> None:
    if not (isinstance(gamma, (int, float, np.floating)) and not isinstance(gamma, bool)
            and math.isfinite(gamma) and 0 < gamma <= MAX_GAIN):
        raise InputError(f"gamma: got {gamma!r}; allowed: a finite gain in (0, {MAX_GAIN:g}]")
    if form not in FORMS:
        raise InputError(f"form: got {form!r}; allowed: {', '.join(FORMS)}")
    if leader not in LEADERS:
        raise InputError(f"leader: got {leader!r}; allowed: {', '.join(LEADERS)}")


# --- the closed loop ------------------------------------------------------------------------


@dataclass(frozen=True)
class Loop:
    """The nodes that run the law and their coupling.

    Attributes:
        degree: ``(n,)`` in-degrees d_i over the whole graph (the leader's weights included).
        adjacency: ``(n, n)`` weights among the running nodes.
        nodes: ``(n,)`` their indices in the graph.
        leader: "exact" or "node".
    """

    degree: np.ndarray
    adjacency: np.ndarray
    nodes: np.ndarray
    leader: str

    @property
    def n(self) -> int:
        return len(self.degree)

    @property
    def laplacian(self) -> np.ndarray:
        """M: the grounded Laplacian (exact) or the Laplacian (node)."""
        return np.diag(self.degree) - self.adjacency

    @property
    def symmetric(self) -> bool:
        return bool(np.array_equal(self.adjacency, self.adjacency.T))

    @property
    def regular(self) -> bool:
        """Every running node has the same in-degree (Eq. 16 then diagonalises)."""
        return bool(np.ptp(self.degree) <= 1e-12 * max(1.0, float(np.max(self.degree))))

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of M, sorted by real part (real for undirected graphs)."""
        m = self.laplacian
        values = (np.linalg.eigvalsh(m).astype(complex) if self.symmetric else
                  np.linalg.eigvals(m))
        tiny = 1e-12 * max(1.0, float(np.abs(values).max()))
        real = np.where(np.abs(values.real) < tiny, 0.0, values.real)
        imag = np.where(np.abs(values.imag) < tiny, 0.0, values.imag)
        order = np.lexsort((imag, real))
        return (real + 1j * imag)[order]


def _reached(flows: np.ndarray, root: int) -> np.ndarray:
    """Mask of the nodes that ``root``'s information reaches; ``flows[i, j]``: j -> i."""
    reached = np.zeros(len(flows), dtype=bool)
    reached[root] = True
    frontier = reached.copy()
    while frontier.any():
        nxt = flows[:, frontier].any(axis=1) & ~reached
        reached |= nxt
        frontier = nxt
    return reached


def closed_loop(adjacency: np.ndarray, leader: str = "exact") -> Loop:
    """The loop of ``leader`` (see the module docstring) of the graph ``adjacency``
    (``a_ij > 0``: i receives from j; node 0 is the leader).

    Raises ``ValueError`` (one line, naming the nodes cut off) for a graph not connected from
    the leader (exact) or disconnected (node), and for a malformed adjacency.
    """
    from ..comms.topology import validate_adjacency

    if leader not in LEADERS:
        raise InputError(f"leader: got {leader!r}; allowed: {', '.join(LEADERS)}")
    a = np.array(adjacency, dtype=float)
    validate_adjacency(a, directed=True)
    if a.max(initial=0.0) > MAX_WEIGHT:
        i, j = np.unravel_index(np.argmax(a), a.shape)
        raise InputError(f"adjacency: weight {a[i, j]:g} at ({i}, {j}); allowed: weights in "
                         f"[0, {MAX_WEIGHT:g}] for the margin analysis")
    n = len(a)
    degree = a.sum(axis=1)
    flows = a > 0
    if leader == "exact":
        if n < 2:
            raise InputError("adjacency: got 1 node, the leader alone; allowed: a leader "
                             "(node 0) and at least one follower for --leader exact")
        cut = np.nonzero(~_reached(flows, 0))[0]
        if len(cut):
            raise InputError(f"adjacency: nodes {cut.tolist()} are cut off from the leader "
                             "(node 0), so the simulated loop has no delay margin; allowed: a "
                             "graph in which the leader reaches every node")
        return Loop(degree[1:], a[1:, 1:], np.arange(1, n), leader)
    undirected = flows | flows.T
    if not _reached(undirected, 0).all():
        cut = np.nonzero(~_reached(undirected, 0))[0]
        raise InputError(f"adjacency: the graph is disconnected, nodes {cut.tolist()} are cut "
                         "off from node 0; allowed: a connected graph for --leader node")
    if not any(_reached(flows, r).all() for r in range(n)):
        cut = np.nonzero(~_reached(flows, 0))[0]
        raise InputError(f"adjacency: no node reaches every other along the directed links "
                         f"(nodes {cut.tolist()} are cut off from node 0); allowed: a graph with "
                         "a directed spanning tree for --leader node")
    return Loop(degree, a, np.arange(n), leader)


def stable_at_zero_delay(loop: Loop, gamma: float) -> bool:
    """tau = 0: s^2 I + gamma s (I + M) + M (both forms), the node loop's s = 0 excluded."""
    n = loop.n
    m = loop.laplacian
    companion = np.block([[np.zeros((n, n)), np.eye(n)], [-m, -gamma * (np.eye(n) + m)]])
    roots = np.linalg.eigvals(companion)
    if loop.leader == "node":
        roots = np.delete(roots, np.argmin(np.abs(roots)))
    return bool(np.all(roots.real < -1e-12))
