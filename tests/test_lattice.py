"""Tests of nnverify.loop.lattice: the minimally rigid triangular-lattice patch."""

from __future__ import annotations

import numpy as np
import pytest

from nnverify.errors import InvalidInput
from nnverify.loop.graphs import is_infinitesimally_rigid, triangle_strip_graph
from nnverify.loop.lattice import lattice_patch_graph


def _sigma_min(G, P):
    t = np.array([k[0] for k in G.edges])
    h = np.array([k[1] for k in G.edges])
    z = P[t] - P[h]
    R = np.zeros((G.n_edges, G.n_agents, 2))
    R[np.arange(G.n_edges), t] = z
    R[np.arange(G.n_edges), h] = -z
    return float(np.linalg.svd(R.reshape(G.n_edges, -1), compute_uv=False)[-1])


@pytest.mark.parametrize("n", [2, 3, 7, 19, 50])
def test_minimally_and_infinitesimally_rigid_unit_edges(n):
    G, P = lattice_patch_graph(n)
    assert G.n_agents == n and G.n_edges == 2 * n - 3
    assert len(set(G.edges)) == G.n_edges and all(i < j for i, j in G.edges)
    lengths = np.array([np.linalg.norm(P[i] - P[j]) for i, j in G.edges])
    assert np.allclose(lengths, 1.0, atol=1e-15)
    assert np.allclose(P[0], 0) and len({tuple(np.round(p, 9)) for p in P}) == n
    if n >= 3:  # full row rank 2N - 3 at the lattice positions (the strip with the same positions is too)
        assert is_infinitesimally_rigid(G, [list(p) for p in P])
        assert _sigma_min(G, P) > 0.1 / n


def test_smallest_singular_value_decays_slower_than_the_strip():
    G, P = lattice_patch_graph(150)
    S = triangle_strip_graph(150)
    Ps = np.array([[i / 2, (i % 2) * np.sqrt(3) / 2] for i in range(150)])
    assert _sigma_min(G, P) > 10 * _sigma_min(S, Ps)


def test_bad_n():
    with pytest.raises(InvalidInput):
        lattice_patch_graph(1)
    with pytest.raises(InvalidInput):
        lattice_patch_graph("x")
