"""Graphs: golden spectra, generator edge sets, connectivity checks and bad input."""

from fractions import Fraction

import numpy as np
import pytest

from auv_formation_env.comms import Topology
from auv_formation_env.comms import generators as gen
from auv_formation_env.comms.links import LinkPlan, LinkTable


def characteristic_polynomial(matrix) -> list[Fraction]:
    """Exact coefficients of det(x I - M), highest power first (Faddeev-LeVerrier, rationals)."""
    n = len(matrix)
    m = [[Fraction(int(v)) for v in row] for row in matrix]
    coeffs = [Fraction(1)]
    ak = [[Fraction(0)] * n for _ in range(n)]
    for k in range(1, n + 1):
        # ak = M (a_{k-1} + c_{k-1} I)
        prev = [[ak[i][j] + (coeffs[-1] if i == j else 0) for j in range(n)] for i in range(n)]
        ak = [[sum(m[i][t] * prev[t][j] for t in range(n)) for j in range(n)] for i in range(n)]
        coeffs.append(-sum(ak[i][i] for i in range(n)) / k)
    return coeffs


def test_paper_graph_degrees_and_spectrum_against_an_exact_calculation():
    topo = gen.paper()
    np.testing.assert_array_equal(topo.degree, [2, 3, 2, 1, 2])  # the paper's "B"
    coeffs = characteristic_polynomial(topo.laplacian)
    # Independent facts: -c1 = trace L = sum of degrees = 10; c2 = (10^2 - trace L^2) / 2 with
    # trace L^2 = sum d_i^2 + sum d_i = 22 + 10; c4 = n * (spanning trees) = 5 * 4 by the
    # matrix-tree theorem (the graph is one 4-cycle 0-1-4-2 plus the pendant node 3); c5 = 0.
    assert coeffs[:3] == [1, -10, 34]
    assert coeffs[4] == 20 and coeffs[5] == 0
    exact_roots = np.sort(np.roots([float(c) for c in coeffs]).real)
    np.testing.assert_allclose(topo.eigenvalues, exact_roots, atol=1e-9)
    assert 2.0 in np.round(topo.eigenvalues, 12)  # (x - 2) divides the quartic
    assert topo.algebraic_connectivity == pytest.approx(exact_roots[1])
    assert topo.is_connected


@pytest.mark.parametrize("clusters, size", [(1, 1), (2, 3), (4, 12), (10, 25)])
def test_hybrid_has_exactly_the_expected_edges(clusters, size):
    topo = gen.hybrid(clusters, size)
    expected = set()
    for c in range(clusters):
        pilot = 1 + c * size
        expected.add((pilot, 0))  # pilot receives from l0; l0 receives from nobody
        for member in range(pilot + 1, pilot + size):
            expected |= {(member, pilot), (pilot, member)}
    assert {(i, j) for i, j, _ in topo.edges} == expected
    assert topo.n == 1 + clusters * size
    assert topo.cut_off_from(0) == []
    assert topo.adjacency[0].sum() == 0


def test_hybrid_member_links_by_range():
    positions = np.zeros((7, 2))
    positions[2:4] = [[0, 0], [50, 0]]  # members of cluster 0 (pilot is node 1)
    positions[5:7] = [[0, 0], [500, 0]]  # members of cluster 1 (pilot is node 4)
    topo = gen.hybrid(2, 3, member_links="range", positions=positions, comm_range=100)
    assert topo.adjacency[2, 3] == topo.adjacency[3, 2] == 1
    assert topo.adjacency[5, 6] == topo.adjacency[6, 5] == 0


def test_star_ring_line_complete_shapes():
    assert len(gen.line(5).edges) == 8
    assert len(gen.ring(5).edges) == 10
    assert len(gen.star(5).edges) == 8
    assert len(gen.complete(5).edges) == 20
    # Ring spectrum: 2 - 2 cos(2 pi k / n).
    expected = np.sort(2 - 2 * np.cos(2 * np.pi * np.arange(6) / 6))
    np.testing.assert_allclose(gen.ring(6).eigenvalues, expected, atol=1e-12)


def test_zero_eigenvalue_multiplicity_equals_components():
    # Lemma 5 stated correctly: one zero eigenvalue per connected component.
    a = np.zeros((6, 6))
    a[0, 1] = a[1, 0] = a[2, 3] = a[3, 2] = a[3, 4] = a[4, 3] = 1
    topo = Topology(a)
    assert int(np.sum(np.abs(topo.eigenvalues) < 1e-9)) == 3
    assert not topo.is_connected
    with pytest.raises(ValueError, match=r"nodes \[2, 3, 4, 5\] are cut off"):
        topo.require_connected()


def test_random_connected_is_seeded_and_connected():
    a = gen.random_connected(30, 0.1, np.random.default_rng(3))
    b = gen.random_connected(30, 0.1, np.random.default_rng(3))
    c = gen.random_connected(30, 0.1, np.random.default_rng(4))
    assert a.is_connected and np.array_equal(a.adjacency, b.adjacency)
    assert not np.array_equal(a.adjacency, c.adjacency)
    repaired = gen.random_connected(40, 0.02, np.random.default_rng(0), repair=True)
    assert repaired.is_connected


def test_knn_is_symmetric_and_each_node_has_k_neighbours(rng):
    positions = rng.uniform(0, 100, size=(20, 2))
    topo = gen.knn(positions, 3)
    assert np.all(topo.degree >= 3)
    np.testing.assert_array_equal(topo.adjacency, topo.adjacency.T)


def test_proximity_links_appear_and_disappear_at_the_range():
    table = LinkTable(1, 2)
    table.load(0, LinkPlan.from_topologies((gen.complete(2),), np.arange(2), comm_range=100.0))
    for separation, expected in ((99.999, True), (100.0, True), (100.001, False), (50, True)):
        positions = np.array([[[0.0, 0.0, 0.0], [separation, 0.0, 0.0]]])
        weights = table.weights(np.zeros(1, dtype=np.int64), table.distances(positions))
        assert (weights > 0).all() == expected and (weights > 0).any() == expected
    topo = gen.proximity(np.array([[0.0, 0.0], [100.0, 0.0], [200.1, 0.0]]), 100.0)
    assert {(i, j) for i, j, _ in topo.edges} == {(0, 1), (1, 0)}


def test_directed_graph_rooted_at_leader():
    a = np.zeros((4, 4))
    a[1, 0] = a[2, 1] = 1  # 0 -> 1 -> 2; node 3 hears nobody
    topo = Topology(a, directed=True, leader=0)
    assert topo.cut_off_from(0) == [3]
    with pytest.raises(ValueError, match=r"rooted at the leader 0; nodes \[3\]"):
        topo.require_connected()


@pytest.mark.parametrize(
    "adjacency, fragment",
    [
        (np.ones((2, 3)), "square"),
        ([[0, -1], [-1, 0]], "negative"),
        ([[0, np.nan], [np.nan, 0]], "non-finite"),
        ([[0, np.inf], [np.inf, 0]], "non-finite"),
        ([[1, 1], [1, 0]], "self-loop"),
        ([[0, 1], [0, 0]], "symmetric"),
    ],
)
def test_bad_adjacency_raises_naming_the_field(adjacency, fragment):
    with pytest.raises(ValueError, match="adjacency") as info:
        Topology(np.asarray(adjacency, dtype=float))
    assert fragment in str(info.value)
