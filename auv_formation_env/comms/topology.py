"""Communication graphs: weighted adjacency, degree, Laplacian, spectrum and connectivity checks.

Convention (the paper's §2.1 and Eq. 35): ``adjacency[i, j] = a_ij > 0`` means vehicle ``i``
receives vehicle ``j``'s messages, with weight ``a_ij``; information flows from ``j`` to ``i``.
The Laplacian is ``L = D - A`` with ``D = diag(sum_j a_ij)`` (Eq. 3, in-degree). An undirected graph
has a symmetric adjacency.

The paper's Lemma 5 is stated backwards (PAPER-NOTES.md): a connected undirected graph has the
eigenvalue 0 of L with multiplicity exactly one; :attr:`Topology.is_connected` uses a graph search,
not the spectrum, and the tests check both agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..validation import InputError


@dataclass(frozen=True)
class LinkSet:
    """The directed links of a graph as flat arrays, the channel's unit of work.

    Attributes:
        receivers: ``(links,)`` index of the receiving vehicle i.
        senders: ``(links,)`` index of the sending vehicle j.
        weights: ``(links,)`` a_ij > 0.
        n_nodes: number of vehicles.
    """

    receivers: np.ndarray
    senders: np.ndarray
    weights: np.ndarray
    n_nodes: int

    @property
    def size(self) -> int:
        return int(self.receivers.shape[0])

    def index_of(self, receiver: int, sender: int) -> int:
        hits = np.nonzero((self.receivers == receiver) & (self.senders == sender))[0]
        if len(hits) == 0:
            raise KeyError(f"no link {sender} -> {receiver}")
        return int(hits[0])


@dataclass(frozen=True)
class Topology:
    """A validated communication graph.

    Attributes:
        adjacency: ``(n, n)`` weights, ``a_ij > 0`` when i receives from j; finite, >= 0, zero
            diagonal, symmetric unless ``directed``.
        directed: whether links may be one-way.
        leader: index of the (virtual) leader, if the graph has one; directed graphs are checked
            for a spanning tree rooted there.
        name: a label for reports.
    """

    adjacency: np.ndarray
    directed: bool = False
    leader: int | None = None
    name: str = ""

    def __post_init__(self) -> None:
        a = np.array(self.adjacency, dtype=float)
        validate_adjacency(a, directed=self.directed)
        a.flags.writeable = False
        object.__setattr__(self, "adjacency", a)
        if self.leader is not None and not (
            isinstance(self.leader, (int, np.integer)) and 0 <= self.leader < len(a)
        ):
            raise InputError(f"leader: got {self.leader!r}; allowed: a node index 0..{len(a) - 1}")

    @property
    def n(self) -> int:
        return int(self.adjacency.shape[0])

    @property
    def degree(self) -> np.ndarray:
        """In-degree d_i = sum_j a_ij (the paper's degree matrix, printed as "B" in §4)."""
        return self.adjacency.sum(axis=1)

    @property
    def laplacian(self) -> np.ndarray:
        return np.diag(self.degree) - self.adjacency

    @cached_property
    def eigenvalues(self) -> np.ndarray:
        """Laplacian eigenvalues sorted by real part (real for undirected graphs)."""
        lap = self.laplacian
        if self.directed and not np.array_equal(lap, lap.T):
            values = np.linalg.eigvals(lap)
            return values[np.lexsort((values.imag, values.real))]
        return np.linalg.eigvalsh(lap)

    @property
    def algebraic_connectivity(self) -> float:
        """Second-smallest Laplacian eigenvalue (its real part for a directed graph); 0 if n < 2."""
        return float(np.real(self.eigenvalues[1])) if self.n > 1 else 0.0

    @property
    def edges(self) -> list[tuple[int, int, float]]:
        """``(receiver, sender, weight)`` of every directed link, sorted."""
        i, j = np.nonzero(self.adjacency)
        return [(int(a), int(b), float(self.adjacency[a, b])) for a, b in zip(i, j, strict=True)]

    def links(self) -> LinkSet:
        i, j = np.nonzero(self.adjacency)
        return LinkSet(receivers=i, senders=j, weights=self.adjacency[i, j].copy(), n_nodes=self.n)

    def reachable_from(self, root: int) -> np.ndarray:
        """Boolean mask of nodes that ``root``'s information reaches along the links."""
        reached = np.zeros(self.n, dtype=bool)
        reached[root] = True
        frontier = reached.copy()
        flows = self.adjacency > 0  # flows[i, j]: j -> i
        while frontier.any():
            nxt = flows[:, frontier].any(axis=1) & ~reached
            reached |= nxt
            frontier = nxt
        return reached

    @property
    def is_connected(self) -> bool:
        """Undirected: connected. Directed: weakly connected (roots: :meth:`cut_off_from`)."""
        if self.n == 0:
            return False
        sym = Topology((self.adjacency + self.adjacency.T) > 0, directed=False)
        return bool(sym.reachable_from(0).all())

    def cut_off_from(self, root: int) -> list[int]:
        """Nodes that ``root``'s information never reaches (empty: a spanning tree rooted there)."""
        return [int(k) for k in np.nonzero(~self.reachable_from(root))[0]]

    def cut_off(self) -> tuple[int, list[int]]:
        """The root the graph must reach from (the leader, else node 0) and the nodes it does not:
        directed graphs, and any graph with a leader, need a spanning tree rooted there;
        undirected ones only need to be connected."""
        root = 0 if self.leader is None else self.leader
        if self.directed or self.leader is not None or not self.is_connected:
            return root, self.cut_off_from(root)
        return root, []

    def summary(self) -> dict:
        """A JSON-ready description: nodes, links, connectivity, Laplacian spectrum (rounded to
        12 digits so the text is stable across platforms)."""
        eig = self.eigenvalues
        if np.all(np.abs(np.imag(eig)) < 1e-9):
            eigenvalues = [round(float(v), 12) + 0.0 for v in np.real(eig)]
        else:
            eigenvalues = [[round(float(v.real), 12), round(float(v.imag), 12)] for v in eig]
        _, cut = self.cut_off()
        return {
            "name": self.name,
            "nodes": self.n,
            "directed": self.directed,
            "leader": self.leader,
            "edges": [[i, j, w] for i, j, w in self.edges],
            "connected": self.is_connected if not self.directed else not cut,
            "cut_off": cut,
            "eigenvalues": eigenvalues,
            "algebraic_connectivity": round(self.algebraic_connectivity, 12),
        }

    def require_connected(self) -> Topology:
        """Raise ``ValueError`` naming the cut-off nodes unless :meth:`cut_off` finds none."""
        root, cut = self.cut_off()
        rooted = self.directed or self.leader is not None
        what = f"rooted at the leader {root}" if rooted else "connected"
        if cut:
            raise InputError(
                f"topology{f' {self.name!r}' if self.name else ''}: not {what}; nodes {cut} "
                f"are cut off from node {root}; allowed: a graph in which every node is reached"
            )
        return self


def validate_adjacency(a: np.ndarray, directed: bool = False) -> None:
    """Raise ``ValueError`` naming the problem: shape, non-finite, negative, diagonal, symmetry."""
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise InputError(f"adjacency: got shape {a.shape}; allowed: a square (n, n) array")
    if a.shape[0] == 0:
        raise InputError("adjacency: got an empty matrix; allowed: at least one node")
    bad = np.argwhere(~np.isfinite(a))
    if len(bad):
        i, j = bad[0]
        raise InputError(f"adjacency: non-finite weight {a[i, j]} at ({i}, {j}); allowed: finite")
    bad = np.argwhere(a < 0)
    if len(bad):
        i, j = bad[0]
        raise InputError(f"adjacency: negative weight {a[i, j]:g} at ({i}, {j}); allowed: >= 0")
    diag = np.nonzero(np.diag(a))[0]
    if len(diag):
        k = diag[0]
        raise InputError(f"adjacency: self-loop weight {a[k, k]:g} at ({k}, {k}); allowed: a "
                         "zero diagonal")
    if not directed:
        bad = np.argwhere(a != a.T)
        if len(bad):
            i, j = bad[0]
            raise InputError(f"adjacency: a[{i}, {j}] = {a[i, j]:g} but a[{j}, {i}] = "
                             f"{a[j, i]:g}; allowed: a symmetric matrix for an undirected graph "
                             "(pass directed=True for one-way links)")
