"""Tests of nnverify.loop.system: system files, make_system, laws, errors, Lyapunov functions."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import flint
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput
from nnverify.loop.graphs import (
    Graph,
    complete_graph,
    cycle_graph,
    henneberg_graph,
    path_graph,
    triangle_strip_graph,
)
from nnverify.loop.system import (
    System,
    consensus_request,
    continuous_consensus_velocity,
    continuous_formation_velocity,
    edge_vectors,
    formation_error,
    formation_request,
    in_psi,
    load_system,
    lyapunov_J,
    lyapunov_V,
    make_system,
    nn_actions,
    nn_consensus_velocity,
    nn_formation_velocity,
    nn_phi_exact,
    request,
    save_system,
    system_to_json,
)

REPO = Path(__file__).resolve().parents[1]
CROSS = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]
TRI = [[0, 0], [0, 1], ["sqrt(3)/2", "-1/2"], ["-sqrt(3)/2", "-1/2"]]


def _write(tmp_path: Path, obj, name: str = "sys.json") -> Path:
    p = tmp_path / name
    p.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return p


def _base(**kw):
    d = {"name": "t", "dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2], [0, 2]], "actions": CROSS}
    d.update(kw)
    return {k: v for k, v in d.items() if v is not None}


# --- loading ---------------------------------------------------------------------------------
def test_load_k3_example():
    S = load_system(REPO / "examples" / "k3.json")
    assert (S.n_agents, S.n_edges, S.dimension, S.name) == (3, 3, 2, "k3")
    assert S.graph.edges == ((0, 1), (1, 2), (0, 2))
    assert S.shared_actions and S.action_sets[0].size == 5
    assert S.x0.tolist() == [[0, 0], [3, 1], [1, 4]]
    assert S.x0_exact == ((0, 0), (3, 1), (1, 4)) and isinstance(S.x0_exact[1][0], flint.fmpq)
    assert S.distances is None and not S.is_formation
    assert np.array_equal(S.laplacian, S.incidence @ S.incidence.T)


def test_load_exact_numbers(tmp_path):
    p = _write(tmp_path, '{"agents": 2, "edges": [[1, 0]], "actions": [[0], [0.1], ["-1/3"]],'
                         ' "distances": ["sqrt(2)"], "x0": [[0.1], ["1/3"]]}')
    S = load_system(p)
    assert S.dimension == 1 and S.name == "sys"
    assert S.x0_exact[0][0] == flint.fmpq(1, 10) and S.x0_exact[1][0] == flint.fmpq(1, 3)
    assert S.distances_exact[0] == sp.sqrt(2)
    assert S.distances_squared_exact == (flint.fmpq(2),)
    assert formation_error(S, S.x0_exact, exact=True) == (flint.fmpq(7, 30) ** 2 - 2,)
    assert S.action_sets[0].source == f"{p}: actions"


def test_load_agent_actions_list_and_object(tmp_path):
    p = _write(tmp_path, _base(actions=None, agent_actions=[CROSS, {"name": "tri", "actions": TRI}, CROSS]))
    S = load_system(p)
    assert not S.shared_actions
    assert [U.size for U in S.action_sets] == [5, 4, 5]
    assert S.action_sets[1].arithmetic == "algebraic" and S.action_sets[1].name == "tri"
    assert S.action_sets[2].source.endswith("agent_actions[2]")


def test_unknown_key_warns(tmp_path, capsys):
    S = load_system(_write(tmp_path, _base(colour="red")))
    assert S.n_agents == 3
    err = capsys.readouterr().err
    assert "colour" in err and "sys.json" in err


BAD_FILES = [
    ('[1, 2]', "top level must be a JSON object"),
    ('{"agents": 3', "not valid JSON"),
    (_base(agents=None), "missing the required key 'agents'"),
    (_base(edges=None), "missing the required key 'edges'"),
    (_base(actions=None), "neither is present"),
    (_base(agent_actions=[CROSS] * 3), "both are present"),
    (_base(agents=3.0), "'agents' is 3.0, not an integer"),
    (_base(agents="3"), "'agents'"),
    (_base(agents=1), "'agents' must be >= 2"),
    (_base(dimension=0), "'dimension' must be >= 1"),
    (_base(dimension=3), "actions has points of dimension 2 but 'dimension' is 3"),
    (_base(edges=[[0, 1], [1, 2], [1, 1]]), "edges[2] = [1, 1] is a self-loop"),
    (_base(edges=[[0, 1], [1, 2], [2, 1]]), "edges[2] = [2, 1] duplicates edges[1]"),
    (_base(edges=[[0, 1], [1, 5]]), "edges[1] = [1, 5]: agent index 5 is out of range"),
    (_base(edges=[[0, 1], [1, 0.5]]), "edges[1][1] is 0.5, not an integer"),
    (_base(edges=[[0, 1], ["1", 2]]), "edges[1][0]"),
    (_base(edges=[[0, 1], [1]]), "edges[1]"),
    (_base(edges={"a": 1}), "'edges' must be a list"),
    (_base(agents=4), "not connected: agent 3"),
    (_base(actions=[[1, 0], [0, 1]]), "zero action"),
    (_base(actions=[[0, 0], [1, "x"]]), "actions[1][1]"),
    (_base(actions=[[0, 0], [1, None]]), "actions[1][1]"),
    (_base(actions=None, agent_actions=[CROSS, CROSS]), "'agent_actions' has 2 action sets but 'agents' is 3"),
    (_base(actions=None, agent_actions=[CROSS, [[1, 0]], CROSS]), "agent_actions[1]"),
    (_base(actions=None, agent_actions=[CROSS, CROSS, [[0, 0], [1, "nan"]]]), "agent_actions[2][1][1]"),
    (_base(actions=None, agent_actions=[CROSS, CROSS, [[0, 0, 0]]]), "agent_actions[2] has points of dimension 3"),
    (_base(actions=None, agent_actions=[CROSS, {"name": "x"}, CROSS]), "agent_actions[1] is an object without"),
    (_base(actions=None, agent_actions="abc"), "'agent_actions' must be a list"),
    (_base(distances=[1, 1]), "'distances' has 2 entries but there are 3 edges"),
    (_base(distances=[1, 0, 1]), "distances[1] = 0 is not > 0"),
    (_base(distances=[1, -2, 1]), "distances[1] = -2 is not > 0"),
    (_base(distances=[1, "1-sqrt(2)", 1]), "distances[1]"),
    (_base(distances=[1, "sqrt(-1)", 1]), "distances[1]"),
    (_base(distances=[1, True, 1]), "distances[1]"),
    (_base(distances=3), "'distances' must be a list"),
    (_base(x0=[[0, 0], [1, 1]]), "'x0' has 2 points but 'agents' is 3"),
    (_base(x0=[[0, 0], [1, 1], [1]]), "x0[2] has 1 coordinates but 'dimension' is 2"),
    (_base(x0=[[0, 0], [1, 1], [1, "inf"]]), "x0[2][1]"),
    (_base(x0=[[0, 0], [1, 1], 7]), "x0[2]"),
    (_base(name=5), "'name' must be a string"),
]


@pytest.mark.parametrize("content, fragment", BAD_FILES)
def test_bad_system_files(tmp_path, content, fragment):
    p = _write(tmp_path, content)
    with pytest.raises(InvalidInput) as info:
        load_system(p)
    msg = str(info.value)
    assert str(p) in msg, msg
    assert fragment in msg, msg


def test_missing_file(tmp_path):
    with pytest.raises(InvalidInput, match="no such file"):
        load_system(tmp_path / "none.json")


# --- make_system ----------------------------------------------------------------------------------
BAD_API = [
    (lambda: make_system(complete_graph(3)), "exactly one"),
    (lambda: make_system(complete_graph(3), CROSS, agent_actions=[CROSS] * 3), "exactly one"),
    (lambda: make_system("G", CROSS), "Graph"),
    (lambda: make_system(complete_graph(3), agent_actions=[CROSS] * 2), "has 2 action sets"),
    (lambda: make_system(complete_graph(3), agent_actions=[CROSS, CROSS, [[0]]]), "agent_actions[2]: has dimension 1"),
    (lambda: make_system(complete_graph(3), CROSS, distances=[1, 1]), "distances"),
    (lambda: make_system(complete_graph(3), CROSS, distances=[1.0, 0.0, 1.0]), "distances[1]"),
    (lambda: make_system(complete_graph(3), CROSS, distances=[1, -1, 1]), "distances[1]"),
    (lambda: make_system(complete_graph(3), CROSS, distances=[1.0, float("nan"), 1.0]), "distances[1]"),
    (lambda: make_system(complete_graph(3), CROSS, x0=np.zeros((3, 3))), "x0"),
    (lambda: make_system(complete_graph(3), CROSS, x0=[[0, 0], [1, 1]]), "x0"),
    (lambda: make_system(complete_graph(3), CROSS, x0=[[0, 0], [1, 1], [1.0, np.inf]]), "x0[2][1]"),
    (lambda: make_system(complete_graph(3), CROSS, name=3), "name"),
    (lambda: make_system(complete_graph(3), [[1, 0]]), "zero action"),
]


@pytest.mark.parametrize("call, fragment", BAD_API)
def test_bad_make_system(call, fragment):
    with pytest.raises(InvalidInput) as info:
        call()
    assert fragment in str(info.value)


def test_make_system_networkx_and_exactness():
    import networkx as nx

    S = make_system(nx.cycle_graph(4), CROSS, distances=[1, Fraction(1, 2), "sqrt(2)", 1.5], x0=[[0, 0]] * 4)
    assert S.n_agents == 4 and S.distances_exact is None  # a float entry: float distances
    T = make_system(cycle_graph(4), CROSS, distances=[1, Fraction(1, 2), "sqrt(2)", 2], x0=np.zeros((4, 2), dtype=int))
    assert T.distances_exact[1] == flint.fmpq(1, 2) and T.x0_exact is not None
    assert T.with_x0(np.ones((4, 2))).x0_exact is None


BAD_LAWS = [
    (lambda S: edge_vectors(S, np.zeros((2, 2))), "shape"),
    (lambda S: consensus_request(S, np.full((3, 2), np.nan)), "NaN"),
    (lambda S: formation_error(S, np.zeros((3, 2))), "no desired distances"),
    (lambda S: lyapunov_J(S, np.zeros((3, 2))), "no desired distances"),
    (lambda S: request(S, np.zeros((3, 2)), "flocking"), "problem"),
    (lambda S: consensus_request(S, [[0, 0], [1, 1]], exact=True), "N = 3"),
    (lambda S: consensus_request(S, [[0, 0], [1, 1], [1, "x"]], exact=True), "x_exact[2][1]"),
    (lambda S: consensus_request(S, [[0, 0], [1, 1], [1, None]], exact=True), "x_exact[2][1]"),
    (lambda S: edge_vectors("S", np.zeros((3, 2))), "System"),
    (lambda S: nn_actions(S, np.zeros((3, 3))), "eta"),
]


@pytest.mark.parametrize("call, fragment", BAD_LAWS)
def test_bad_law_arguments(call, fragment):
    S = make_system(complete_graph(3), CROSS)
    with pytest.raises(InvalidInput) as info:
        call(S)
    assert fragment in str(info.value)


# --- laws against direct computations -------------------------------------------------------------
@st.composite
def systems_and_states(draw, formation: bool = False, batch: int | None = None):
    n = draw(st.integers(2, 7))
    kind = draw(st.sampled_from(["path", "complete", "strip", "henneberg"]))
    G = {"path": path_graph, "complete": complete_graph, "strip": triangle_strip_graph}.get(kind)
    G = G(n) if G else henneberg_graph(n, rng=draw(st.integers(0, 100)))
    m = draw(st.integers(1, 3))
    pts = [[0] * m] + [[draw(st.integers(-3, 3)) for _ in range(m)] for _ in range(draw(st.integers(1, 6)))]
    dist = [draw(st.fractions(Fraction(1, 4), 3, max_denominator=20)) for _ in range(G.n_edges)] if formation else None
    S = make_system(G, pts, distances=dist)
    shape = (n, m) if batch is None else (batch, n, m)
    x = draw(st.lists(st.floats(-5, 5, allow_nan=False), min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
    return S, np.array(x).reshape(shape)


def _kron(S: System):
    I = np.eye(S.dimension)
    return np.kron(S.incidence, I), np.kron(S.laplacian, I)


@given(systems_and_states())
def test_consensus_quantities_match_formulas(data):
    S, x = data
    BI, LI = _kron(S)
    xv = x.ravel()
    z = edge_vectors(S, x)
    assert np.allclose(z.ravel(), BI.T @ xv)
    assert np.allclose(consensus_request(S, x).ravel(), -LI @ xv)
    assert np.allclose(continuous_consensus_velocity(S, x), consensus_request(S, x))
    assert lyapunov_V(S, x) == pytest.approx(0.5 * xv @ LI @ xv, rel=1e-9, abs=1e-9)
    assert lyapunov_V(S, x) == pytest.approx(0.5 * sum(np.sum((x[i] - x[j]) ** 2) for i, j in S.graph.edges), abs=1e-9)


@given(systems_and_states(formation=True))
def test_formation_quantities_match_formulas(data):
    S, x = data
    BI, _ = _kron(S)
    z = edge_vectors(S, x)
    e_direct = np.array([np.sum((x[i] - x[j]) ** 2) - S.distances[k] ** 2 for k, (i, j) in enumerate(S.graph.edges)])
    assert np.allclose(formation_error(S, x), e_direct)
    Dz = np.zeros((S.n_edges * S.dimension, S.n_edges))
    for k in range(S.n_edges):
        Dz[k * S.dimension:(k + 1) * S.dimension, k] = z[k]
    assert np.allclose(formation_request(S, x).ravel(), -BI @ Dz @ e_direct)
    assert np.allclose(continuous_formation_velocity(S, x), formation_request(S, x))
    assert lyapunov_J(S, x) == pytest.approx(0.25 * e_direct @ e_direct, rel=1e-9, abs=1e-9)
    # gradient identity: grad_x J = (B ⊗ I) D_z e, so the formation request is -grad J
    h = 1e-6
    k = 0
    xp, xm = x.copy(), x.copy()
    xp.flat[k] += h
    xm.flat[k] -= h
    fd = (lyapunov_J(S, xp) - lyapunov_J(S, xm)) / (2 * h)
    assert fd == pytest.approx(-formation_request(S, x).flat[k], rel=1e-4, abs=1e-4)


@given(systems_and_states(formation=True, batch=3))
def test_batch_equals_loop(data):
    S, X = data
    for f in (edge_vectors, consensus_request, formation_request, formation_error, nn_consensus_velocity,
              nn_formation_velocity):
        batched = f(S, X)
        for b in range(X.shape[0]):
            assert np.allclose(batched[b], f(S, X[b]))
    assert np.allclose(lyapunov_V(S, X), [lyapunov_V(S, X[b]) for b in range(3)])
    assert np.allclose(lyapunov_J(S, X), [lyapunov_J(S, X[b]) for b in range(3)])


@given(systems_and_states(formation=True))
def test_nn_velocity_is_a_nearest_action(data):
    S, x = data
    for req, vel in ((consensus_request, nn_consensus_velocity), (formation_request, nn_formation_velocity)):
        eta = req(S, x)
        u = vel(S, x)
        for i, U in enumerate(S.action_sets):
            d = np.sum((U.points - eta[i]) ** 2, axis=1)
            assert np.sum((u[i] - eta[i]) ** 2) <= d.min() + 1e-9 * (1 + d.max())
            assert any(np.array_equal(u[i], p) for p in U.points)


def test_nn_ties_go_to_zero_and_smallest_index():
    S = make_system(path_graph(2), [[0], [1], [-1]])
    # eta = -(L x): x = (0, 1) gives eta = (1, -1): exactly the actions 1 and -1
    assert nn_actions(S, np.array([[0.5], [-0.5]])).tolist() == [0, 0]  # tie 0 vs +-1: zero wins
    assert nn_consensus_velocity(S, np.array([[0.0], [1.0]])).tolist() == [[1.0], [-1.0]]
    T = make_system(path_graph(2), [[0, 0], [1, 0], [0, 1]])
    eta = np.array([[0.5, 0.5], [1.0, 1.0]])
    a = nn_actions(T, eta)
    assert a[1] == 1  # (1,0) and (0,1) tie at (1,1): the smaller index
    assert a[0] == 0


def test_per_agent_action_sets_used():
    S = make_system(path_graph(2), agent_actions=[[[0], [1]], [[0], [-5]]])
    u = nn_consensus_velocity(S, np.array([[0.0], [10.0]]))
    assert u.tolist() == [[1.0], [-5.0]]


# --- exact versions ----------------------------------------------------------------------------
rationals = st.fractions(-4, 4, max_denominator=12)


@settings(max_examples=40)
@given(st.data())
def test_exact_agrees_with_float(data):
    S, _ = data.draw(systems_and_states(formation=True))
    xq = [[data.draw(rationals) for _ in range(S.dimension)] for _ in range(S.n_agents)]
    xf = np.array([[float(c) for c in r] for r in xq])
    f = lambda rows: np.array([[float(int(c.p)) / int(c.q) for c in r] for r in rows])  # noqa: E731
    assert np.allclose(f(edge_vectors(S, xq, exact=True)), edge_vectors(S, xf))
    assert np.allclose(f(consensus_request(S, xq, exact=True)), consensus_request(S, xf))
    assert np.allclose(f(formation_request(S, xq, exact=True)), formation_request(S, xf), atol=1e-9)
    e = formation_error(S, xq, exact=True)
    assert all(isinstance(v, flint.fmpq) for v in e)
    assert np.allclose([float(int(v.p)) / int(v.q) for v in e], formation_error(S, xf))
    V = lyapunov_V(S, xq, exact=True)
    J = lyapunov_J(S, xq, exact=True)
    assert float(int(V.p)) / int(V.q) == pytest.approx(lyapunov_V(S, xf), rel=1e-12, abs=1e-12)
    assert float(int(J.p)) / int(J.q) == pytest.approx(lyapunov_J(S, xf), rel=1e-9, abs=1e-9)
    # exact identity: V = 1/2 x^T (L ⊗ I) x = -1/2 <x, eta>
    eta = consensus_request(S, xq, exact=True)
    ip = sum((flint.fmpq(c.numerator, c.denominator) * e for r, er in zip(xq, eta) for c, e in zip(r, er)), flint.fmpq(0))
    assert V == -ip / 2


def test_exact_algebraic_distances_use_sympy():
    S = make_system(complete_graph(3), CROSS, distances=[1, 1, "sqrt(3)"])
    assert S.distances_squared_exact == (1, 1, 3)
    U = make_system(complete_graph(3), CROSS, distances=["2^(1/4)", 1, 1])
    e = formation_error(U, [[0, 0], [1, 0], [0, 1]], exact=True)
    assert sp.simplify(e[0] - (1 - sp.sqrt(2))) == 0
    eta = formation_request(U, [[0, 0], [1, 0], [0, 1]], exact=True)
    assert np.allclose(np.array(eta, dtype=float), formation_request(U, np.array([[0, 0], [1, 0], [0, 1.0]])))
    J = lyapunov_J(U, [[0, 0], [1, 0], [0, 1]], exact=True)
    assert float(J) == pytest.approx(lyapunov_J(U, np.array([[0, 0], [1, 0], [0, 1.0]])))


def test_nn_phi_exact_sets():
    S = make_system(path_graph(2), [[0], [1], [-1]])
    eta = consensus_request(S, [[0], [Fraction(1, 2)]], exact=True)  # eta = (1/2, -1/2): ties with zero
    assert eta == ((flint.fmpq(1, 2),), (flint.fmpq(-1, 2),))
    assert nn_phi_exact(S, eta) == ((0, 1), (0, 2))
    assert nn_phi_exact(S, [[flint.fmpq(1, 3)], [-1]]) == ((0,), (2,))


# --- writing -----------------------------------------------------------------------------------
def test_save_load_round_trip(tmp_path):
    S = make_system(triangle_strip_graph(4), agent_actions=[CROSS, TRI, CROSS, TRI],
                    distances=[1, "sqrt(2)", Fraction(3, 2), 1, 2], x0=[[0, 0], [1, 0], [0, Fraction(1, 3)], [1, 1]], name="rt")
    p = tmp_path / "rt.json"
    save_system(S, p)
    T = load_system(p)
    assert T.graph == S.graph and T.name == "rt"
    assert T.distances_exact[1] == sp.sqrt(2) and T.distances_exact[2] == flint.fmpq(3, 2)
    assert T.x0_exact == S.x0_exact
    for a, b in zip(S.action_sets, T.action_sets):
        assert np.array_equal(a.points, b.points)
    assert system_to_json(T) == system_to_json(S) | {"name": "rt"}


@pytest.mark.parametrize("path", sorted((REPO / "examples").glob("*.json")))
def test_examples_load(path):
    data = json.loads(path.read_text())
    if "edges" not in data:
        pytest.skip("action-set file")
    S = load_system(path)
    assert S.n_agents == data["agents"]
    if S.x0 is not None:
        assert np.all(np.isfinite(consensus_request(S, S.x0)))


# --- Psi and large graphs ----------------------------------------------------------------------------
def test_in_psi_float_and_exact():
    S = make_system(path_graph(2), [[0], [1], [-1]])
    # eta = (x_1 - x_0, x_0 - x_1); V_U(0) = [-1/2, 1/2]
    assert in_psi(S, np.array([[0.0], [0.25]])) and in_psi(S, [[0], [Fraction(1, 4)]], exact=True)
    assert not in_psi(S, np.array([[0.0], [0.5]]))  # on the boundary: 0 ties with -1/+1
    assert not in_psi(S, [[0], [Fraction(1, 2)]], exact=True)
    assert not in_psi(S, [[0], [Fraction(3, 4)]], exact=True)
    batch = np.array([[[0.0], [0.25]], [[0.0], [0.75]]])
    assert in_psi(S, batch).tolist() == [True, False]
    T = make_system(path_graph(2), [[0], [1], [-1]], distances=[1])
    # e = x^2 - 1 at z = x_0 - x_1; eta_0 = -z e
    assert in_psi(T, [[0], [1]], problem="formation", exact=True)
    assert not in_psi(T, [[0], [2]], problem="formation", exact=True)
    with pytest.raises(InvalidInput, match="problem"):
        in_psi(T, [[0], [1]], problem="x", exact=True)


@settings(max_examples=30)
@given(st.data())
def test_in_psi_float_agrees_with_exact(data):
    S, _ = data.draw(systems_and_states())
    xq = [[data.draw(st.fractions(-1, 1, max_denominator=8)) for _ in range(S.dimension)] for _ in range(S.n_agents)]
    xf = np.array([[float(c) for c in r] for r in xq])
    exact = in_psi(S, xq, exact=True)
    if in_psi(S, xf):
        assert exact
    # the float test may only err on the safe side (ties within tolerance); off ties they agree
    eta = consensus_request(S, xf)
    margins = []
    for i, U in enumerate(S.action_sets):
        d = np.sum((U.points - eta[i]) ** 2, axis=1)
        margins.append(np.sort(d)[1] - np.sort(d)[0] if len(d) > 1 else np.inf)
    if min(margins) > 1e-6:
        assert in_psi(S, xf) == exact


def test_large_graph_scatter_path():
    S = make_system(cycle_graph(600), CROSS, distances=[1.0] * 600)
    x = np.random.default_rng(0).normal(size=(2, 600, 2))
    assert np.allclose(consensus_request(S, x), -(S.laplacian @ x))
    z = edge_vectors(S, x[0])
    e = formation_error(S, x[0])
    assert np.allclose(formation_request(S, x[0]), -(S.incidence @ (z * e[:, None])))


def test_docstring_examples():
    import doctest

    import nnverify.loop.system as mod

    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert res.attempted >= 7 and res.failed == 0


def test_pickle_round_trip():
    import pickle

    S = load_system(REPO / "examples" / "paper7_system.json")
    T = pickle.loads(pickle.dumps(S))
    assert T.graph == S.graph and T.x0_exact == S.x0_exact
    assert lyapunov_V(T, T.x0) == lyapunov_V(S, S.x0)


def test_huge_agent_count_fails_fast(tmp_path):
    p = _write(tmp_path, _base(agents=10**9))
    with pytest.raises(InvalidInput, match="agent 3 cannot be reached"):
        load_system(p)


def test_import_is_light():
    """Importing graphs/system and evaluating the laws loads no heavy module."""
    import subprocess
    import sys

    code = (
        "import sys; import nnverify.loop.graphs, nnverify.loop.system as s;"
        f"S = s.load_system({str(REPO / 'examples' / 'k3.json')!r}); s.nn_consensus_velocity(S, S.x0);"
        "s.consensus_request(S, S.x0_exact, exact=True); nnverify.loop.graphs.lambda2(S.graph);"
        "print(sorted(m for m in ('scipy', 'sympy', 'networkx', 'cvxpy', 'matplotlib', 'hypothesis') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# --- one convention: exact=True; the former *_exact twins warn -------------------------------
_TWINS = ["edge_vectors", "formation_error", "consensus_request", "formation_request", "lyapunov_V", "lyapunov_J",
          "in_psi"]


@pytest.mark.parametrize("name", _TWINS)
def test_exact_twins_are_deprecated_wrappers_of_exact_true(name):
    import nnverify.loop.system as sysmod

    S = make_system(path_graph(3), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], distances=[1, 1])
    x = [[0, 0], [Fraction(1, 3), 0], [1, Fraction(1, 5)]]
    with pytest.warns(DeprecationWarning, match=rf"{name}_exact is deprecated; use {name}\(\.\.\., exact=True\)"):
        old = getattr(sysmod, f"{name}_exact")(S, x)
    assert old == getattr(sysmod, name)(S, x, exact=True)


def test_in_psi_open_closed_exact_float_on_a_tie():
    S = make_system(path_graph(2), [[0], [1], [-1]])
    inside, tie, outside = [[0], [Fraction(1, 4)]], [[0], [Fraction(1, 2)]], [[0], [Fraction(3, 4)]]
    # eta_1 = x_0 - x_1: -1/4 (inside), -1/2 (0 ties with -1: on the boundary of V_U(0)), -3/4
    assert [in_psi(S, x, exact=True) for x in (inside, tie, outside)] == [True, False, False]
    assert [in_psi(S, x, exact=True, closed=True) for x in (inside, tie, outside)] == [True, True, False]
    assert [in_psi(S, np.array(x, dtype=float), closed=True) for x in (inside, tie, outside)] == [True, True, False]
    assert [in_psi(S, np.array(x, dtype=float)) for x in (inside, tie, outside)] == [True, False, False]
    with pytest.raises(InvalidInput, match="problem"):
        in_psi(S, inside, problem="nope", exact=True)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.fractions(-2, 2, max_denominator=8), min_size=2, max_size=2), min_size=3, max_size=3))
def test_closed_exact_in_psi_is_the_worst_case_set(x):
    """loop's in_psi(closed=True, exact=True) and the worst case's own test decide the same set;
    the open set is inside the closed one."""
    import warnings

    from nnverify.bounds.worst_case import in_psi as wc_in_psi

    U = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [Fraction(1, 2), Fraction(1, 2)]]
    S = make_system(complete_graph(3), U)
    closed = in_psi(S, x, closed=True, exact=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DeprecationWarning):
            wc_in_psi(S, x)
        warnings.simplefilter("ignore")
        assert wc_in_psi(S, x) == closed
    assert closed or not in_psi(S, x, exact=True)
