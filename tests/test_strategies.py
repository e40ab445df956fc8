"""The public Hypothesis strategies produce what they claim."""

from __future__ import annotations

import itertools
from pathlib import Path

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify.strategies.core as nst
from nnverify.geometry.actionset import ActionSet
from nnverify.errors import InvalidInput
from nnverify.loop.graphs import Graph, is_rigid, path_graph
from nnverify.loop.system import System, formation_error, make_system


def a1_exact(U: ActionSet) -> bool:
    """Independent exact oracle for (A1): 0 in int conv(U) iff U lies in no closed half-space.

    If the cone C = {c : <c, u> <= 0 for all u in U} has a nonzero element and U spans R^m,
    C is pointed and has an extreme ray, orthogonal to m - 1 linearly independent points of U;
    so it suffices to test +-c for the generalised cross products c of (m-1)-subsets.
    """
    pts = [list(r) for r in U.exact_rational_points()]
    m = U.dimension
    if flint.fmpq_mat(pts).rank() < m:
        return False
    nz = [p for p in pts if any(x != 0 for x in p)]
    if m == 1:
        return any(p[0] > 0 for p in nz) and any(p[0] < 0 for p in nz)
    for sub in itertools.combinations(nz, m - 1):
        # c_t = (-1)^t det(sub with column t deleted): orthogonal to every row of sub
        c = []
        for t in range(m):
            minor = [[r[s] for s in range(m) if s != t] for r in sub]
            c.append((-1) ** t * flint.fmpq_mat(minor).det())
        if all(x == 0 for x in c):
            continue
        for sign in (1, -1):
            if all(sign * sum((ci * pi for ci, pi in zip(c, p)), flint.fmpq(0)) <= 0 for p in pts):
                return False
    return True


def test_oracle_on_known_sets():
    from nnverify.geometry.actionset import action_set

    assert a1_exact(action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]))
    assert not a1_exact(action_set([[0, 0], [1, 0], [-1, 0], [0, 1]]))  # all in y >= 0
    assert a1_exact(action_set([[0, 0], [1, 0], [-1, 1], [-1, -1]]))
    assert not a1_exact(action_set([[0, 0], [1, 1], [2, 2], [-1, -1]]))  # rank 1
    assert a1_exact(action_set([[0], [1], [-2]])) and not a1_exact(action_set([[0], [1], [2]]))
    assert a1_exact(action_set([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1]]))
    assert not a1_exact(action_set([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, 0]]))


# --- action sets ---------------------------------------------------------------------------
@settings(max_examples=80)
@given(st.data())
def test_action_sets_claims(data):
    m = data.draw(st.integers(1, 3))
    a1 = data.draw(st.sampled_from([True, False, None]))
    exact = data.draw(st.booleans())
    lo = data.draw(st.integers(1, 4))
    hi = data.draw(st.integers(max(lo, m + 2), 9))
    U = data.draw(nst.action_sets(dimension=m, min_size=lo, max_size=hi, satisfies_a1=a1, exact=exact))
    assert isinstance(U, ActionSet) and U.dimension == m
    assert lo <= U.size <= hi
    assert np.all(U.points[0] == 0)
    assert U.arithmetic == ("rational" if exact else "float")
    if exact:  # the float view is the exact value (dyadic rationals)
        assert all(float(int(c.p)) / int(c.q) == f for r, fr in zip(U.exact_points, U.points) for c, f in zip(r, fr))
    if a1 is not None:
        assert a1_exact(U) == a1


@settings(max_examples=30)
@given(nst.action_sets(dimension=2, satisfies_a1=st.booleans(), exact=True, max_size=7))
def test_a1_agrees_with_voronoi_boundedness(U):
    """(A1) iff V_U(0) is bounded (Lemma 1 and its converse), cross-checked with core-B."""
    voronoi = pytest.importorskip("nnverify.geometry.voronoi")
    try:
        res = voronoi.delta(U, exact=False)
        bounded = np.isfinite(res.value)
    except InvalidInput:
        bounded = False
    assert bounded == a1_exact(U)


@settings(max_examples=30)
@given(nst.action_sets(dimension=st.integers(1, 3), satisfies_a1=st.booleans(), exact=True, max_size=8))
def test_a1_agrees_with_check_a1(U):
    assumption = pytest.importorskip("nnverify.geometry.assumption")
    assert assumption.check_a1(U).holds == a1_exact(U)


@given(nst.action_sets(exact=False, satisfies_a1=st.booleans(), denominator_bits=2), st.booleans())
def test_float_sets_are_exact_dyadics(U, _):
    """Float draws hold dyadic values k/4 exactly, so their exact binary values are the intended points."""
    assert U.arithmetic == "float"
    assert np.all(U.points * 4 == np.round(U.points * 4))
    assert np.all(np.abs(U.points) <= 2 * 2 * 4)  # free points <= 4, the simplex vertex <= 2 m 4


def test_small_space_still_meets_min_size():
    @given(nst.action_sets(dimension=1, min_size=5, max_size=5, satisfies_a1=False, max_coordinate=1, denominator_bits=0))
    def inner(U):
        assert U.size == 5 and not a1_exact(U)

    inner()


# --- graphs --------------------------------------------------------------------------------------
@given(st.integers(2, 6).flatmap(lambda lo: st.tuples(st.just(lo), st.integers(lo, 9))), st.data())
def test_connected_graphs_claims(bounds, data):
    lo, hi = bounds
    G = data.draw(nst.connected_graphs(min_agents=lo, max_agents=hi, max_extra_edges=3))
    assert isinstance(G, Graph) and G.is_connected
    assert lo <= G.n_agents <= hi
    assert G.n_agents - 1 <= G.n_edges <= G.n_agents - 1 + 3


@settings(max_examples=40)
@given(st.integers(1, 3), st.booleans(), st.data())
def test_rigid_graphs_claims(dim, minimal, data):
    G = data.draw(nst.rigid_graphs(min_agents=2, max_agents=8, dim=dim, minimal=minimal))
    n = G.n_agents
    assert is_rigid(G, dim=dim, rng=0)
    target = dim * n - dim * (dim + 1) // 2 if n >= dim + 1 else n * (n - 1) // 2
    if minimal:
        assert G.n_edges == target
        for k in range(G.n_edges):  # minimally rigid: every edge is needed
            H = Graph(n, [e for i, e in enumerate(G.edges) if i != k], require_connected=False)
            assert not is_rigid(H, dim=dim, rng=1)
    else:
        assert G.n_edges >= target


# --- systems and states ---------------------------------------------------------------------------
@settings(max_examples=30)
@given(nst.systems(problem="consensus", max_agents=5, with_x0=True))
def test_consensus_systems(S):
    assert isinstance(S, System) and S.distances is None
    assert 2 <= S.n_agents <= 5 and S.graph.is_connected
    assert all(a1_exact(U) for U in S.action_sets)
    assert S.x0 is not None and S.x0_exact is not None and S.x0.shape == (S.n_agents, 2)


@settings(max_examples=25)
@given(nst.systems(problem="formation", max_agents=5, with_x0=True, shared_actions=False))
def test_formation_systems_realizable(S):
    assert S.is_formation and len(S.distances) == S.n_edges and np.all(S.distances > 0)
    assert not S.shared_actions or S.n_agents == 1
    assert is_rigid(S.graph, rng=0)
    d2 = S.distances_squared_exact
    assert all(isinstance(v, flint.fmpq) and v > 0 for v in d2)
    # x0 is within 1 (per coordinate) of a realisation p, so |e_k| <= (d_k + 2 sqrt(2))^2 - d_k^2
    e = formation_error(S, S.x0_exact, exact=True)
    for ek, dk in zip(e, S.distances):
        assert abs(float(ek)) <= (dk + 2 * np.sqrt(2)) ** 2


@settings(max_examples=15)
@given(nst.systems(problem="formation", realizable=False, exact=False, max_agents=4))
def test_formation_systems_float(S):
    assert S.distances_exact is None and np.all(S.distances > 0)
    assert all(U.arithmetic == "float" for U in S.action_sets)


@given(st.data())
def test_initial_states(data):
    S = make_system(path_graph(3), [[0], [1], [-1]])
    x = data.draw(nst.initial_states(S, max_magnitude=2))
    assert isinstance(x, np.ndarray) and x.shape == (3, 1) and np.all(np.abs(x) <= 2)
    xe = data.draw(nst.initial_states(S, exact=True, center=[[1], [2], [3]], radius=flint.fmpq(1, 2)))
    assert all(isinstance(c, flint.fmpq) for r in xe for c in r)
    assert all(abs(r[0] - (i + 1)) <= flint.fmpq(1, 2) for i, r in enumerate(xe))


# --- eager argument validation -------------------------------------------------------------------
BAD = [
    (lambda: nst.action_sets(dimension=0), "dimension must be >= 1"),
    (lambda: nst.action_sets(dimension=1.5), "dimension must be an integer"),
    (lambda: nst.action_sets(min_size=0), "min_size must be >= 1"),
    (lambda: nst.action_sets(min_size=5, max_size=3), "min_size=5 must be <= max_size=3"),
    (lambda: nst.action_sets(dimension=3, max_size=4), "max_size=4 is too small"),
    (lambda: nst.action_sets(satisfies_a1="yes"), "satisfies_a1"),
    (lambda: nst.action_sets(exact=1), "exact"),
    (lambda: nst.action_sets(max_coordinate=0), "max_coordinate"),
    (lambda: nst.action_sets(denominator_bits=-1), "denominator_bits"),
    (lambda: nst.connected_graphs(min_agents=1), "min_agents must be >= 2"),
    (lambda: nst.connected_graphs(min_agents=4, max_agents=3), "min_agents=4 must be <= max_agents=3"),
    (lambda: nst.connected_graphs(max_extra_edges=-1), "max_extra_edges"),
    (lambda: nst.connected_graphs(random_orientation=None), "random_orientation"),
    (lambda: nst.rigid_graphs(dim=0), "dim must be >= 1"),
    (lambda: nst.rigid_graphs(minimal="no"), "minimal"),
    (lambda: nst.systems(problem="flocking"), "problem"),
    (lambda: nst.systems(max_agents=1), "max_agents must be >= 2"),
    (lambda: nst.systems(shared_actions=2), "shared_actions"),
    (lambda: nst.systems(graphs=path_graph(3)), "graphs must be a Hypothesis strategy"),
    (lambda: nst.systems(exact="yes"), "exact"),
    (lambda: nst.initial_states("S"), "System"),
    (lambda: nst.initial_states(make_system(path_graph(2), [[0], [1]]), center=[[0], [0]]), "radius is required"),
    (lambda: nst.initial_states(make_system(path_graph(2), [[0], [1]]), radius=1), "only meaningful with center"),
    (lambda: nst.initial_states(make_system(path_graph(2), [[0], [1]]), center=[[0]], radius=1), "shape"),
    (lambda: nst.initial_states(make_system(path_graph(2), [[0], [1]]), center=[[0], [0]], radius=-1), "radius must be > 0"),
    (lambda: nst.initial_states(make_system(path_graph(2), [[0], [1]]), max_magnitude=0), "max_magnitude"),
]


@pytest.mark.parametrize("call, fragment", BAD)
def test_bad_arguments_raise_eagerly(call, fragment):
    with pytest.raises(InvalidInput) as info:
        call()
    assert fragment in str(info.value)


def test_strategy_valued_dimension_checked_at_draw():
    @given(nst.action_sets(dimension=st.just(0)))
    def inner(U):
        pass

    with pytest.raises(InvalidInput, match="dimension drew 0"):
        inner()


def test_docs_example_runs():
    """The copy-paste example of docs/strategies.md is real code that passes."""
    import re
    from pathlib import Path

    doc = Path(__file__).resolve().parents[1] / "docs" / "strategies.md"
    blocks = re.findall(r"```python\n(.*?)```", doc.read_text(), flags=re.S)
    assert blocks, "no python example in docs/strategies.md"
    namespace: dict = {}
    exec(compile(blocks[0], str(doc), "exec"), namespace)
    tests = [f for name, f in namespace.items() if name.startswith("test_") and callable(f)]
    assert len(tests) == 2
    for f in tests:
        settings(max_examples=20)(f)()


@settings(max_examples=20)
@given(nst.paper_action_sets(min_delta=0.1, max_delta=0.9))
def test_paper_action_sets_float(U):
    """The paper's rotated triangles: |u_j| = delta_i and delta of (eq:defCv) equals it."""
    norms = np.linalg.norm(U.points[1:], axis=1)
    assert U.size == 4 and np.allclose(norms, norms[0]) and 0.1 * (1 - 1e-12) <= norms[0] <= 0.9 * (1 + 1e-12)
    voronoi = pytest.importorskip("nnverify.geometry.voronoi")
    assert voronoi.delta(U).value == pytest.approx(norms[0], rel=1e-9)


@settings(max_examples=4)
@given(nst.paper_action_sets(min_delta=0.1, max_delta=0.9, exact=True))
def test_paper_action_sets_exact(U):
    import sympy as sp

    assert U.arithmetic in ("algebraic", "rational") and U.size == 4
    r2 = [sp.nsimplify(sum(sp.sympify(c) ** 2 for c in p)) for p in U.sympy_points()[1:]]
    assert r2[0] == r2[1] == r2[2] and a1_exact_float(U)
    voronoi = pytest.importorskip("nnverify.geometry.voronoi")
    res = voronoi.delta(U, exact=True)
    assert sp.simplify(res.exact ** 2 - r2[0]) == 0


def a1_exact_float(U):
    """(A1) for the triangles by angles: the three directions are 120 degrees apart."""
    P = U.points[1:]
    ang = np.sort(np.mod(np.arctan2(P[:, 1], P[:, 0]), 2 * np.pi))
    gaps = np.diff(np.concatenate([ang, [ang[0] + 2 * np.pi]]))
    return bool(np.allclose(gaps, 2 * np.pi / 3))


def test_paper_action_sets_bad_arguments():
    for kw, frag in (({"min_delta": 0}, "0 < min_delta"), ({"min_delta": 2, "max_delta": 1}, "min_delta <= max_delta"),
                     ({"exact": "y"}, "exact"), ({"min_delta": 0.001, "max_delta": 0.002, "exact": True}, "dyadic"),
                     ({"max_delta": "x"}, "numbers")):
        with pytest.raises(InvalidInput, match=frag):
            nst.paper_action_sets(**kw)


# --- states in the invariant set Psi ------------------------------------------------------------------
@settings(max_examples=25)
@given(st.data())
def test_consensus_psi_states_are_in_psi(data):
    from nnverify.loop.system import in_psi

    S = data.draw(nst.systems(problem="consensus", max_agents=5))
    x = data.draw(nst.consensus_psi_states(S))
    assert all(isinstance(c, flint.fmpq) for r in x for c in r)
    assert in_psi(S, x, exact=True)
    xf = data.draw(nst.consensus_psi_states(S, exact=False, boundary_bias=False))
    assert isinstance(xf, np.ndarray) and xf.shape == (S.n_agents, S.dimension)
    assert in_psi(S, xf)


def test_psi_ray_limit_is_the_exact_boundary():
    """eta = s* a leaves the open set Psi, (1 - 2^-40) s* a does not: s* is the exit point."""
    from nnverify.strategies.psi import state_in_psi
    from nnverify.loop.system import in_psi, load_system

    S = load_system(Path(__file__).resolve().parents[1] / "examples" / "cycle4_system.json")
    rng = np.random.default_rng(4)
    for _ in range(10):
        a = [[flint.fmpq(int(v)) for v in row] for row in rng.integers(-5, 6, size=(4, 2))]
        if all(c == 0 for r in a for c in r):
            continue
        zero = [flint.fmpq(0)] * 2
        inside = state_in_psi(S, a, 1 - flint.fmpq(1, 2**40), zero, cap=flint.fmpq(100))
        on = state_in_psi(S, a, flint.fmpq(1), zero, cap=flint.fmpq(100))
        assert in_psi(S, inside, exact=True)
        if sum(abs(c) for r in a for c in r) and any(a[i] != a[0] for i in range(4)):
            assert not in_psi(S, on, exact=True)


@settings(max_examples=5)
@given(st.data())
def test_consensus_psi_states_algebraic_sets(data):
    from nnverify.loop.system import in_psi, load_system

    S = load_system(Path(__file__).resolve().parents[1] / "examples" / "paper7_system.json")
    assert S.action_sets[0].arithmetic == "algebraic"
    assert in_psi(S, data.draw(nst.consensus_psi_states(S)), exact=True)


@settings(max_examples=40)
@given(st.data())
def test_psi_states_respect_certified_worst_case(data):
    """Cross-check with bounds-A: ||z|| at any drawn x in Psi is <= the certified upper bound."""
    bc = pytest.importorskip("nnverify.bounds.consensus")
    from nnverify.loop.system import lyapunov_V

    S = _k3_system()
    upper = _k3_upper(bc, S)
    x = data.draw(nst.consensus_psi_states(S))
    z2 = 2 * lyapunov_V(S, x, exact=True)
    assert float(z2) <= upper**2 * (1 + 1e-12)


_CACHE: dict = {}


def _k3_system():
    from nnverify.loop.system import load_system

    if "S" not in _CACHE:
        _CACHE["S"] = load_system(Path(__file__).resolve().parents[1] / "examples" / "k3.json")
    return _CACHE["S"]


def _k3_upper(bc, S):
    if "upper" not in _CACHE:
        _CACHE["upper"] = bc.consensus_bounds(S).worst_case["upper"]
    return _CACHE["upper"]


def test_consensus_psi_states_bad_arguments():
    S = make_system(path_graph(2), [[0], [1], [-1]])
    for kw, frag in (({"exact": 1}, "exact"), ({"boundary_bias": None}, "boundary_bias"), ({"max_magnitude": 0}, "max_magnitude")):
        with pytest.raises(InvalidInput, match=frag):
            nst.consensus_psi_states(S, **kw)
    with pytest.raises(InvalidInput, match="System"):
        nst.consensus_psi_states("S")


@settings(max_examples=20)
@given(nst.systems(problem="formation", max_agents=6, rigid_shape=True, with_x0="shape"))
def test_formation_systems_rigid_shape(S):
    """x0 = the drawn realisation: e(x0) = 0 exactly and (G, x0) infinitesimally rigid."""
    from nnverify.loop.graphs import is_infinitesimally_rigid

    assert all(v == 0 for v in formation_error(S, S.x0_exact, exact=True))
    assert is_infinitesimally_rigid(S.graph, [list(r) for r in S.x0_exact])


def test_with_x0_shape_arguments():
    with pytest.raises(InvalidInput, match="with_x0"):
        nst.systems(with_x0="near")
    with pytest.raises(InvalidInput, match="realizable"):
        nst.systems(problem="consensus", with_x0="shape")


@settings(max_examples=20)
@given(st.data())
def test_rigid_shape_configurations(data):
    from nnverify.loop.graphs import is_infinitesimally_rigid
    from nnverify.strategies.core import _configuration

    G = data.draw(nst.rigid_graphs(max_agents=6))
    P = data.draw(_configuration(G, 2, True))
    assert is_infinitesimally_rigid(G, [list(p) for p in P])


@settings(max_examples=25)
@given(st.data())
def test_psi_construction_reaches_every_state(data):
    """Surjectivity of the ray construction: x in Psi is rebuilt from a = eta(x), f = 1/s*(a)."""
    from nnverify.strategies.psi import ray_limit, state_in_psi
    from nnverify.loop.system import consensus_request

    S = data.draw(nst.systems(problem="consensus", max_agents=5, exact=True))
    x = data.draw(nst.consensus_psi_states(S, boundary_bias=False))
    eta = [list(r) for r in consensus_request(S, x, exact=True)]
    if all(c == 0 for r in eta for c in r):
        return
    s = ray_limit(S, eta)
    assert s is not None and s > 1  # eta(x) lies strictly inside the cells
    rebuilt = state_in_psi(S, eta, 1 / s, list(x[0]), cap=flint.fmpq(10**9))
    assert tuple(tuple(r) for r in rebuilt) == tuple(tuple(r) for r in x)
