"""Tests of nnverify.loop.graphs: structure, B/L invariants, lambda_2 closed forms, rigidity, networkx."""

from __future__ import annotations

import math

import flint
import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput
from nnverify.loop.graphs import (
    Graph,
    circle_positions,
    complete_graph,
    cycle_graph,
    edges_independent,
    from_networkx,
    henneberg_graph,
    incidence,
    incidence_sparse,
    is_infinitesimally_rigid,
    is_rigid,
    lambda2,
    laplacian,
    laplacian_sparse,
    path_graph,
    rigidity_matrix,
    rigidity_rank,
    star_graph,
    to_networkx,
    triangle_strip_graph,
)


@st.composite
def any_graphs(draw, min_n=2, max_n=9, connected=None):
    """Random simple graphs (possibly disconnected), edges randomly oriented."""
    n = draw(st.integers(min_n, max_n))
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    chosen = draw(st.lists(st.sampled_from(pairs), unique=True, max_size=len(pairs)))
    flips = draw(st.lists(st.booleans(), min_size=len(chosen), max_size=len(chosen)))
    edges = [(j, i) if f else (i, j) for (i, j), f in zip(chosen, flips)]
    G = Graph(n, edges, require_connected=False)
    if connected is not None:
        from hypothesis import assume

        assume(G.is_connected == connected)
    return G


def _nx_connected(G: Graph) -> bool:
    H = nx.Graph()
    H.add_nodes_from(range(G.n_agents))
    H.add_edges_from(G.edges)
    return nx.is_connected(H)


# --- structure and matrices ---------------------------------------------------------------------
def test_orientation_matches_spec():
    G = Graph(3, [(0, 1), (2, 1)])
    B = incidence(G)
    assert B.tolist() == [[1, 0], [-1, -1], [0, 1]]
    x = np.array([[1.0, 2.0], [10.0, 20.0], [100.0, 200.0]])
    z = (np.kron(B.T, np.eye(2)) @ x.ravel()).reshape(-1, 2)
    assert z.tolist() == [(x[0] - x[1]).tolist(), (x[2] - x[1]).tolist()]


@given(any_graphs())
def test_laplacian_invariants(G):
    B, L = incidence(G), laplacian(G)
    assert np.array_equal(L, B @ B.T)
    assert np.array_equal(L @ np.ones(G.n_agents), np.zeros(G.n_agents))
    assert np.array_equal(np.diag(L), G.degrees())
    assert np.allclose(L, L.T)
    assert np.array_equal(incidence_sparse(G).toarray(), B)
    assert np.array_equal(laplacian_sparse(G).toarray(), L)
    assert np.all(np.abs(B).sum(axis=0) == 2) and np.all(B.sum(axis=0) == 0)
    assert not B.flags.writeable and not L.flags.writeable


@given(any_graphs())
def test_lambda2_positive_iff_connected(G):
    lam = lambda2(G)
    conn = _nx_connected(G)
    assert G.is_connected == conn
    assert (lam > 1e-9) == conn
    # L is PSD and lambda2 is the second smallest eigenvalue
    w = np.linalg.eigvalsh(laplacian(G))
    assert w[0] > -1e-9 and abs(w[1] - lam) < 1e-9


@pytest.mark.parametrize(
    "make, closed_form, nmin",
    [
        (path_graph, lambda n: 2 * (1 - math.cos(math.pi / n)), 2),
        (cycle_graph, lambda n: 2 * (1 - math.cos(2 * math.pi / n)), 3),
        (star_graph, lambda n: 1.0, 3),
        (complete_graph, lambda n: float(n), 2),
    ],
)
def test_lambda2_closed_forms(make, closed_form, nmin):
    for n in range(nmin, 40):
        assert lambda2(make(n)) == pytest.approx(closed_form(n), rel=1e-10, abs=1e-12)
    for n in range(nmin, 9):
        ex = lambda2(make(n), exact=True)
        assert abs(float(ex.evalf(30)) - closed_form(n)) < 1e-13


def test_lambda2_exact_is_exact_for_integers():
    assert lambda2(complete_graph(5), exact=True) == 5
    assert lambda2(star_graph(6), exact=True) == 1
    assert lambda2(Graph(4, [(0, 1), (2, 3)], require_connected=False), exact=True) == 0
    import sympy as sp

    assert sp.simplify(lambda2(path_graph(3), exact=True) - 1) == 0
    assert sp.simplify(lambda2(path_graph(4), exact=True) - (2 - sp.sqrt(2))) == 0


@settings(max_examples=25)
@given(any_graphs(max_n=7, connected=True))
def test_lambda2_float_vs_exact(G):
    assert abs(float(lambda2(G, exact=True).evalf(30)) - lambda2(G)) < 1e-10


@pytest.mark.slow
def test_lambda2_sparse_agrees_with_dense():
    G = from_networkx(nx.random_regular_graph(3, 600, seed=3))
    dense = lambda2(G, method="dense")
    assert G.n_agents >= 500
    assert lambda2(G) == pytest.approx(dense, rel=1e-8)
    P = path_graph(520)  # lambda2 ~ 3.6e-5: hard for plain Lanczos, fine for shift-invert
    assert lambda2(P) == pytest.approx(2 * (1 - math.cos(math.pi / 520)), rel=1e-6)



def test_lambda2_sparse_small():
    assert lambda2(cycle_graph(7), method="sparse") == pytest.approx(2 * (1 - math.cos(2 * math.pi / 7)))
    assert lambda2(path_graph(60), method="sparse") == pytest.approx(2 * (1 - math.cos(math.pi / 60)), rel=1e-8)


def test_lambda2_agrees_with_networkx():
    H = nx.connected_watts_strogatz_graph(40, 4, 0.3, seed=1)
    assert lambda2(from_networkx(H)) == pytest.approx(nx.algebraic_connectivity(H, tol=1e-12, method="lanczos"), rel=1e-6)


# --- generators ------------------------------------------------------------------------------
@given(st.integers(2, 40))
def test_generator_sizes(n):
    assert path_graph(n).n_edges == n - 1
    assert star_graph(n).n_edges == n - 1
    assert complete_graph(n).n_edges == n * (n - 1) // 2
    assert triangle_strip_graph(n).n_edges == 2 * n - 3
    assert henneberg_graph(n, rng=n).n_edges == 2 * n - 3
    if n >= 3:
        assert cycle_graph(n).n_edges == n
    for G in (path_graph(n), star_graph(n), complete_graph(n), triangle_strip_graph(n), henneberg_graph(n, rng=1)):
        assert G.is_connected


def test_henneberg_reproducible():
    assert henneberg_graph(12, rng=5) == henneberg_graph(12, rng=5)
    assert henneberg_graph(12, rng=np.random.default_rng(5)) == henneberg_graph(12, rng=5)


# --- rigidity --------------------------------------------------------------------------------
@settings(max_examples=30)
@given(st.integers(2, 14), st.integers(0, 10**6))
def test_minimally_rigid_generators(n, seed):
    for G in (triangle_strip_graph(n), henneberg_graph(n, rng=seed)):
        assert is_rigid(G, rng=seed)
        # minimal: removing any edge destroys rigidity (2N-3 is Laman's count)
        if n >= 3:
            k = seed % G.n_edges
            H = Graph(n, [e for i, e in enumerate(G.edges) if i != k], require_connected=False)
            assert not is_rigid(H, rng=seed)


def test_rigidity_known_graphs():
    assert not is_rigid(cycle_graph(4), rng=0)
    assert is_rigid(cycle_graph(3), rng=0)
    assert is_rigid(complete_graph(6), rng=0)
    assert not is_rigid(path_graph(3), rng=0)
    assert is_rigid(path_graph(2), rng=0)
    assert is_rigid(complete_graph(4), dim=3, rng=0)
    assert not is_rigid(triangle_strip_graph(5), dim=3, rng=0)


def test_infinitesimal_rigidity_at_positions():
    n = 7
    G = triangle_strip_graph(n)
    assert is_infinitesimally_rigid(G, circle_positions(n))
    assert is_infinitesimally_rigid(G, circle_positions(n, exact=True))
    assert is_rigid(G, circle_positions(n))
    collinear = [[flint.fmpq(i), flint.fmpq(0)] for i in range(n)]
    assert not is_infinitesimally_rigid(G, collinear)
    assert rigidity_rank(G, collinear) == n - 1
    # a triangle with all three vertices on a line is flexible infinitesimally
    assert not is_infinitesimally_rigid(complete_graph(3), [[0, 0], [1, 0], [2, 0]])
    assert is_infinitesimally_rigid(complete_graph(3), [[0, 0], [1, 0], [0, 1]])
    # float and exact rank agree on generic float positions
    P = np.random.default_rng(2).standard_normal((n, 2))
    assert rigidity_rank(G, P) == rigidity_rank(G, P, exact=True) == 2 * n - 3


def test_edges_independent():
    P = np.random.default_rng(0).standard_normal((5, 2))
    assert edges_independent(triangle_strip_graph(5), P)
    assert not edges_independent(complete_graph(4), P[:4])  # 6 edges > 2*4 - 3
    assert edges_independent(cycle_graph(5), P)  # independent but not rigid
    assert not is_infinitesimally_rigid(cycle_graph(5), P)


def test_rigidity_matrix_is_Dz_transpose_Bt():
    G = henneberg_graph(6, rng=3)
    P = np.random.default_rng(1).standard_normal((6, 2))
    R = rigidity_matrix(G, P)
    z = (np.kron(incidence(G).T, np.eye(2)) @ P.ravel()).reshape(-1, 2)
    Dz = np.zeros((2 * G.n_edges, G.n_edges))
    for k in range(G.n_edges):
        Dz[2 * k:2 * k + 2, k] = z[k]
    assert np.allclose(R, Dz.T @ np.kron(incidence(G).T, np.eye(2)))


@given(st.integers(1, 30), st.integers(1, 5))
def test_exact_circle_positions_on_circle(n, r):
    pts = circle_positions(n, radius=r, exact=True)
    assert all(x * x + y * y == r * r for x, y in pts)
    approx = np.array([[float(int(c.p)) / int(c.q) for c in p] for p in pts])
    assert np.allclose(approx, circle_positions(n, radius=r), atol=5e-3 * r)


# --- networkx ----------------------------------------------------------------------------------
@given(any_graphs(connected=True))
def test_networkx_round_trip(G):
    H = to_networkx(G)
    assert H.number_of_nodes() == G.n_agents and H.number_of_edges() == G.n_edges
    assert from_networkx(H) == G
    # without the attributes the edge set is preserved (orientation/order may differ)
    plain = nx.Graph(list(G.edges))
    plain.add_nodes_from(range(G.n_agents))
    G2 = from_networkx(plain)
    assert {frozenset(e) for e in G2.edges} == {frozenset(e) for e in G.edges}


def test_from_networkx_relabels():
    H = nx.Graph([("b", "a"), ("c", "b")])
    G = from_networkx(H)
    assert G.n_agents == 3 and {frozenset(e) for e in G.edges} == {frozenset((0, 1)), frozenset((1, 2))}


# --- bad input ---------------------------------------------------------------------------------
BAD = [
    (lambda: Graph(1, []), "agents must be >= 2"),
    (lambda: Graph(3, [(0, 1), (1, 1)]), "edges[1] = [1, 1] is a self-loop"),
    (lambda: Graph(3, [(0, 1), (1, 2), (1, 0)]), "edges[2] = [1, 0] duplicates edges[0]"),
    (lambda: Graph(3, [(0, 1), (1, 3)]), "edges[1] = [1, 3]: agent index 3 is out of range"),
    (lambda: Graph(3, [(0, 1), (-1, 2)]), "agent index -1 is out of range"),
    (lambda: Graph(3, [(0, 1), (1.5, 2)]), "edges[1][0]"),
    (lambda: Graph(3, [(0, 1), (True, 2)]), "edges[1][0]"),
    (lambda: Graph(3, [(0, 1), ("1", 2)]), "edges[1][0]"),
    (lambda: Graph(3, [(0, 1), (1, 2, 0)]), "edges[1]"),
    (lambda: Graph(4, [(0, 1), (2, 3)]), "not connected: agent 2"),
    (lambda: Graph(3, "01"), "edges must be a list"),
    (lambda: Graph("3", [(0, 1)]), "number of agents"),
    (lambda: Graph(3, [(0, 1), (1, 2)], where="sys.json").__class__(3, [(0, 0)], where="sys.json"), "sys.json: edges[0]"),
    (lambda: path_graph(1), "path_graph"),
    (lambda: cycle_graph(2), "cycle_graph"),
    (lambda: complete_graph(0), "complete_graph"),
    (lambda: henneberg_graph(1), "henneberg_graph"),
    (lambda: lambda2(path_graph(3), method="qr"), "method"),
    (lambda: lambda2("G"), "Graph"),
    (lambda: incidence([[1]]), "Graph"),
    (lambda: rigidity_rank(path_graph(3), [[0, 0], [1, 0]]), "3 agents"),
    (lambda: rigidity_rank(path_graph(2), [[0, 0], [1]]), "positions[1]"),
    (lambda: rigidity_rank(path_graph(2), [[0, 0], [1, float("nan")]]), "positions[1][1]"),
    (lambda: is_rigid(path_graph(2), dim=0), "dim"),
    (lambda: is_rigid(path_graph(2), trials=0), "trials"),
    (lambda: circle_positions(0), "n_agents"),
    (lambda: circle_positions(3, radius=-1), "radius"),
    (lambda: circle_positions(3, radius=0, exact=True), "radius"),
    (lambda: from_networkx(nx.DiGraph([(0, 1)])), "directed"),
    (lambda: from_networkx(nx.Graph([(0, 0), (0, 1)])), "self-loop"),
    (lambda: from_networkx("x"), "networkx Graph"),
    (lambda: path_graph(3).neighbors(5), "out of range"),
]


@pytest.mark.parametrize("call, fragment", BAD)
def test_bad_input(call, fragment):
    with pytest.raises(InvalidInput) as info:
        call()
    assert fragment in str(info.value)


def test_neighbors_and_components():
    G = Graph(5, [(0, 1), (3, 4)], require_connected=False)
    assert G.components() == [(0, 1), (2,), (3, 4)]
    assert G.neighbors(0) == (1,) and G.neighbors(2) == ()
    assert lambda2(G) == 0.0
    assert star_graph(4).neighbors(0) == (1, 2, 3)


# --- certified enclosure of lambda_2 ------------------------------------------------------------------
@settings(max_examples=20)
@given(any_graphs(max_n=7, connected=True))
def test_lambda2_enclosure_contains_exact_value(G):
    import sympy as sp

    from nnverify.loop.graphs import lambda2_enclosure

    E = lambda2_enclosure(G)
    ex = lambda2(G, exact=True)
    lo = sp.Rational(int(E.lower.p), int(E.lower.q))
    up = sp.Rational(int(E.upper.p), int(E.upper.q))
    assert bool(lo <= ex) and bool(ex <= up)
    assert E.method.startswith("sylvester")
    assert float(E.upper - E.lower) <= 1e-6 * float(E.upper)


def test_lambda2_enclosure_closed_forms_and_edge_cases():
    import sympy as sp

    from nnverify.loop.graphs import lambda2_enclosure

    for n in (3, 10, 60):
        E = lambda2_enclosure(path_graph(n))
        exact = 2 * (1 - sp.cos(sp.pi / n))
        assert bool(sp.Rational(int(E.lower.p), int(E.lower.q)) <= exact <= sp.Rational(int(E.upper.p), int(E.upper.q)))
    E = lambda2_enclosure(Graph(4, [(0, 1), (2, 3)], require_connected=False))
    assert E.lower == E.upper == 0
    assert lambda2_enclosure(complete_graph(5)).upper == 5  # Rayleigh quotient of any v ⊥ 1 is exactly 5
    with pytest.raises(InvalidInput, match="max_agents"):
        lambda2_enclosure(path_graph(20), max_agents=10)
    with pytest.raises(InvalidInput, match="Graph"):
        lambda2_enclosure("G")


def test_lambda2_sparse_failure_raises_solver_failure(monkeypatch):
    import scipy.sparse.linalg as sla

    from nnverify.errors import SolverFailure

    def no_convergence(*args, **kwargs):
        raise sla.ArpackNoConvergence("no convergence", np.zeros(0), np.zeros((0, 0)))

    monkeypatch.setattr(sla, "eigsh", no_convergence)
    with pytest.raises(SolverFailure) as info:
        lambda2(cycle_graph(9), method="sparse")
    assert info.value.status == "ARPACK_NO_CONVERGENCE"

    def wrong(A, k, **kwargs):  # eigenpairs that fail the residual check
        n = A.shape[0]
        return np.array([0.0, 0.5]), np.eye(n)[:, :2]

    monkeypatch.setattr(sla, "eigsh", wrong)
    with pytest.raises(SolverFailure):
        lambda2(cycle_graph(10), method="sparse")


def test_docstring_examples():
    import doctest

    import nnverify.loop._types as types
    import nnverify.loop.graphs as mod
    import nnverify.loop.rigidity as rig

    attempted = 0
    for m in (mod, rig, types):
        res = doctest.testmod(m)
        assert res.failed == 0
        attempted += res.attempted if m is not rig else 0
    assert attempted >= 5


def test_chord_distances_match_circle_positions():
    import sympy as sp

    from nnverify.loop.graphs import chord_distances

    for n in (3, 5, 7):
        G = triangle_strip_graph(n)
        P = circle_positions(n, radius=2)
        d = chord_distances(G, radius=2)
        assert np.allclose(d, [np.linalg.norm(P[i] - P[j]) for i, j in G.edges])
        ex = chord_distances(G, radius=2, exact=True)
        assert np.allclose([float(v) for v in ex], d)
    assert chord_distances(complete_graph(4), exact=True)[0] == sp.sqrt(2)
    with pytest.raises(InvalidInput, match="radius"):
        chord_distances(complete_graph(3), radius=0)
    with pytest.raises(InvalidInput, match="radius"):
        chord_distances(complete_graph(3), radius="-1", exact=True)


def test_k33_on_a_circle_is_infinitesimally_flexible():
    """Generic rigidity does not give infinitesimal rigidity at the paper's circle positions.

    K_{3,3} (sides alternating around the circle) is minimally rigid (9 = 2*6 - 3 edges), but
    six points on a conic make it infinitesimally flexible: rank R(p) = 8 exactly.
    """
    G = Graph(6, [(i, j) for i in (0, 2, 4) for j in (1, 3, 5)])
    assert G.n_edges == 9 and is_rigid(G, rng=0)
    P = circle_positions(6, exact=True)
    assert all(x * x + y * y == 1 for x, y in P)
    assert rigidity_rank(G, P) == 8
    assert not is_infinitesimally_rigid(G, P) and not edges_independent(G, P)
    assert rigidity_rank(G, circle_positions(6)) == 8  # float SVD agrees
    off = [list(p) for p in P]
    off[0][0] += flint.fmpq(1, 7)  # moving one point off the conic restores rigidity
    assert is_infinitesimally_rigid(G, off)


@pytest.mark.parametrize("name", ["laplacian", "lambda2"])
def test_exact_twins_of_graphs_are_deprecated_wrappers(name):
    import nnverify.loop.graphs as graphs

    G = path_graph(4)
    with pytest.warns(DeprecationWarning, match=rf"{name}_exact is deprecated; use {name}\(\.\.\., exact=True\)"):
        old = getattr(graphs, f"{name}_exact")(G)
    assert old == getattr(graphs, name)(G, exact=True)


def test_exact_laplacian_is_the_float_one_in_ints():
    G = cycle_graph(5)
    L = laplacian(G, exact=True)
    assert all(type(v) is int for row in L for v in row)
    assert np.array_equal(np.array(L, dtype=float), laplacian(G))
