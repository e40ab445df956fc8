"""A graph argument accepts nnverify.Graph or any networkx graph; labels are kept both ways."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import nnverify as nv
from nnverify.errors import InvalidInput
from nnverify.loop.graphs import cycle_graph, incidence, lambda2_exact, laplacian

CROSS = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]


def test_lambda2_of_a_networkx_cycle():
    # lambda_2 of C_n is 2 - 2 cos(2 pi / n)
    assert nv.lambda2(nx.cycle_graph(5)) == pytest.approx(2 - 2 * np.cos(2 * np.pi / 5))
    assert nv.lambda2(nx.cycle_graph(5)) == pytest.approx(nv.lambda2(cycle_graph(5)))


def test_every_graph_function_takes_networkx():
    H = nx.path_graph(4)
    assert np.array_equal(laplacian(H), laplacian(nv.from_networkx(H)))
    assert incidence(H).shape == (4, 3)
    import sympy as sp

    # lambda_2 of the path P4 is 2 - 2 cos(pi/4) = 2 - sqrt(2), exactly
    assert sp.simplify(sp.sympify(lambda2_exact(H)) - (2 - sp.sqrt(2))) == 0
    enc = nv.lambda2_enclosure(H)
    assert float(enc.lower) <= nv.lambda2(H) <= float(enc.upper)
    S = nv.make_system(H, CROSS)
    assert S.n_agents == 4 and S.graph == nv.from_networkx(H)
    assert nv.consensus_bounds(S).as_json()["lambda2"] == pytest.approx(nv.lambda2(H))


def test_string_labels_are_kept_both_ways():
    H = nx.Graph([("north", "east"), ("east", "south"), ("south", "west"), ("west", "north")])
    G = nv.as_graph(H)
    assert G.labels == ("east", "north", "south", "west")  # sorted, so the numbering is reproducible
    assert [G.index_of(v) for v in G.labels] == [0, 1, 2, 3] and G.label_of(G.index_of("west")) == "west"
    back = nv.to_networkx(G)
    assert set(back.nodes) == set(H.nodes)
    assert {frozenset(e) for e in back.edges} == {frozenset(e) for e in H.edges}
    assert nv.from_networkx(back) == G and nv.from_networkx(back).labels == G.labels
    S = nv.make_system(H, CROSS)
    assert S.graph.labels == G.labels
    with pytest.raises(InvalidInput, match="not a node"):
        G.index_of("up")


def test_plain_graphs_have_no_labels():
    G = nv.as_graph(nx.complete_graph(3))
    assert G.labels is None and G.label_of(2) == 2 and G.index_of(1) == 1
    assert nv.as_graph(G) is G


@pytest.mark.parametrize("bad, needle", [(nx.DiGraph([(0, 1)]), "directed"),
                                         (nx.MultiGraph([(0, 1)]), "multigraph"),
                                         (nx.Graph([(0, 1), (2, 3)]), "not connected"),
                                         ("edges", "nnverify Graph or a networkx graph"),
                                         ([(0, 1)], "nnverify Graph or a networkx graph")])
def test_bad_graphs_are_named(bad, needle):
    with pytest.raises(InvalidInput, match=needle):
        nv.lambda2(bad)


@given(st.integers(3, 9), st.randoms(use_true_random=False))
def test_relabelled_graphs_have_the_same_spectrum(n, rnd):
    """lambda_2 is invariant under relabelling: any label set, any order, gives the same value."""
    H = nx.cycle_graph(n)
    names = [f"agent-{rnd.randrange(10**6)}-{k}" for k in range(n)]
    R = nx.relabel_nodes(H, dict(enumerate(names)))
    assert nv.lambda2(R) == pytest.approx(nv.lambda2(H), rel=1e-9)
    G = nv.as_graph(R)
    assert {frozenset((G.label_of(i), G.label_of(j))) for i, j in G.edges} == {frozenset(e) for e in R.edges}
