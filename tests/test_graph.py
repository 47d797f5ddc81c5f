import numpy as np
import pytest

from stcpf_drake.graph import CommunicationGraph


def test_path_graph_laplacian_and_rho2():
    g = CommunicationGraph.from_edges(3, [[2, 1], [2, 3]])
    assert g.edges == ((1, 2), (2, 3))
    np.testing.assert_array_equal(g.laplacian, [[1, -1, 0], [-1, 2, -1], [0, -1, 1]])
    np.testing.assert_array_equal(g.degrees, [1, 2, 1])
    assert g.rho2 == pytest.approx(1.0)          # eigenvalues of the 3-path: 0, 1, 3
    assert g.neighbours(2) == (1, 3)


@pytest.mark.parametrize("n", [3, 5, 8])
def test_ring_rho2_closed_form(n):
    g = CommunicationGraph.from_edges(n, [[i, i % n + 1] for i in range(1, n + 1)])
    assert g.rho2 == pytest.approx(2 - 2 * np.cos(2 * np.pi / n))
    np.testing.assert_allclose(g.laplacian.sum(axis=1), 0.0)


@pytest.mark.parametrize("edges, words", [
    ([[1, 2]], "not connected"),
    ([[1, 2], [2, 3], [3, 3]], "self edge"),
    ([[1, 2], [2, 4]], "UAV 4 does not exist"),
    ([[1, 2], [2, 1], [2, 3]], "given twice"),
    ([[1, 2, 3]], "pair"),
    ([[1, 2], [2, 0]], "UAV 0 does not exist"),
])
def test_bad_edges_are_named(edges, words):
    with pytest.raises(ValueError, match=words):
        CommunicationGraph.from_edges(3, edges)
