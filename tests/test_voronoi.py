"""Tests of nnverify.geometry.voronoi: V_U(0), its vertices and delta of (eq:bndVoronoi)/(eq:defCv)."""

from __future__ import annotations

import json
import math

import flint
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.geometry.actionset import action_set, load_action_set
from nnverify.errors import InvalidInput
from nnverify.geometry.voronoi import UnboundedCell, cell_halfspaces, cell_vertices, delta


def cross(m: int, a=1) -> list[list]:
    pts = [[0] * m]
    for i in range(m):
        for s in (1, -1):
            pts.append([s * a if k == i else 0 for k in range(m)])
    return pts


def triangle(r) -> list[list]:
    return [
        [0, 0],
        [0, r],
        [r * sp.sqrt(3) / 2, -r * sp.Rational(1, 2)],
        [-r * sp.sqrt(3) / 2, -r * sp.Rational(1, 2)],
    ]


def exact_sq(res):
    return sp.nsimplify(res.exact**2) if res.exact is not None else None


# ---- closed forms -------------------------------------------------------------------------


@pytest.mark.parametrize("r", [1, sp.Rational(3, 7), 5])
def test_triangle_delta_is_radius(r):
    U = action_set(triangle(r))
    res = delta(U, exact=True)
    assert sp.simplify(res.exact - r) == 0
    assert res.value == pytest.approx(float(r), rel=1e-12)
    assert delta(U).value == pytest.approx(float(r), rel=1e-12)


@pytest.mark.parametrize("m", [1, 2, 3, 4, 5, 6])
@pytest.mark.parametrize("a", [1, flint.fmpq(3, 2)])
def test_cross_delta(m, a):
    U = action_set(cross(m, a))
    res = delta(U, exact=True)
    expected = sp.Rational(int(flint.fmpq(a).p), int(flint.fmpq(a).q)) * sp.sqrt(m) / 2
    assert sp.simplify(res.exact - expected) == 0
    assert len(res.vertices) == 2**m
    assert delta(U).value == pytest.approx(float(expected), rel=1e-12)


def test_regular_simplices():
    # m = 1: {-1, 1}; m = 3: the tetrahedron (1,1,1), ...: circumradius R, delta = m R / 2
    assert delta([[0], [1], [-1]], exact=True).exact == sp.Rational(1, 2)
    tet = [[0, 0, 0], [1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]
    assert sp.simplify(delta(tet, exact=True).exact - 3 * sp.sqrt(3) / 2) == 0
    # m = 2 is the triangle (algebraic)
    assert sp.simplify(delta(triangle(2), exact=True).exact - 2) == 0


def test_hexagon_algebraic():
    h = sp.sqrt(3) / 2
    U = [[0, 0], [1, 0], [-1, 0], [sp.Rational(1, 2), h], [-sp.Rational(1, 2), h],
         [sp.Rational(1, 2), -h], [-sp.Rational(1, 2), -h]]
    res = delta(U, exact=True)
    assert sp.simplify(res.exact - sp.sqrt(3) / 3) == 0
    assert len(res.vertices) == 6


def test_interval_m1():
    res = delta([[0], [2], [-1], [5]], exact=True)
    assert res.exact == 1  # cell [-1/2, 1]
    assert sorted(res.vertices[:, 0].tolist()) == [-0.5, 1.0]
    assert res.action_indices == (1, 2)  # rows of U.points: 2 and -1
    assert delta([[0], [2], [-1], [5]]).value == 1.0


def test_ccw_order_m2():
    rng = np.random.default_rng(1)
    X = np.vstack([[0, 0], rng.normal(size=(200, 2))])
    for exact in (False, True):
        V = np.asarray(cell_vertices(X, exact=exact), dtype=float) if not exact else np.array(
            [[float(c.p) / float(c.q) for c in v] for v in cell_vertices(X, exact=True)])
        W = np.roll(V, -1, axis=0)
        assert np.all(V[:, 0] * W[:, 1] - V[:, 1] * W[:, 0] > 0)
        ang = np.unwrap(np.arctan2(V[:, 1], V[:, 0]))
        assert ang[-1] - ang[0] < 2 * np.pi


def test_halfspaces_irredundant():
    # (3, 0) gives x <= 4.5, redundant next to x <= 1/2; (1, 1) gives x + y <= 1, which only
    # touches the corner (1/2, 1/2) (weakly redundant); (4/5, 4/5) cuts that corner off
    f = flint.fmpq(4, 5)
    U = cross(2) + [[3, 0], [1, 1], [f, f]]
    H = cell_halfspaces(U, exact=True)
    Uset = action_set(U)
    used = {tuple(Uset.exact_points[j]) for j in H.action_indices}
    assert used == {(1, 0), (-1, 0), (0, 1), (0, -1), (f, f)}
    H2 = cell_halfspaces(cross(2) + [[3, 0], [1, 1]], exact=True)
    assert len(H2.action_indices) == 4
    assert H.b_exact == tuple(sum((flint.fmpq(c) ** 2 for c in r), flint.fmpq(0)) / 2 for r in H.A_exact)
    Hf = cell_halfspaces(U)
    assert Hf.action_indices == H.action_indices
    np.testing.assert_allclose(Hf.b, 0.5 * (Hf.A**2).sum(axis=1))


def test_unbounded_messages():
    for bad in ([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [-1, 0]], [[0, 0]], [[0], [1], [2]]):
        for exact in (False, True):
            with pytest.raises(UnboundedCell, match=r"\(A1\) fails"):
                delta(bad, exact=exact)
    # 0 exactly on the boundary, 1e-12 off: exact decides
    eps = flint.fmpq(1, 10**12)
    edge = [[0, 0], [1, 0], [-1, 0], [0, 1]]
    with pytest.raises(UnboundedCell):
        delta(edge, exact=True)
    ok = delta(edge + [[0, -eps]], exact=True)
    assert ok.value_sq_exact > 0


@pytest.mark.parametrize(
    "call",
    [
        lambda: delta("abc"),
        lambda: delta([[1, 1], [2, 2]]),
        lambda: delta([[0, 0], [1]]),
        lambda: delta([[0, 0], [float("nan"), 1]]),
        lambda: delta(cross(2), exact="yes"),
        lambda: delta(cross(2), atol=-1.0),
        lambda: cell_vertices([], exact=True),
        lambda: cell_halfspaces(np.zeros((2, 2, 2))),
    ],
)
def test_bad_input(call):
    with pytest.raises(InvalidInput):
        call()


# ---- properties ---------------------------------------------------------------------------


@st.composite
def rational_sets(draw, m=None, max_extra=8):
    m = draw(st.integers(2, 3)) if m is None else m
    n = draw(st.integers(0, max_extra))
    extra = draw(st.lists(st.tuples(*[st.integers(-6, 6)] * m), min_size=n, max_size=n))
    frame = [[flint.fmpq(draw(st.integers(3, 9)), draw(st.integers(1, 3))) * s if k == i else 0
              for k in range(m)] for i in range(m) for s in (1, -1)]
    return [[0] * m] + frame + [list(p) for p in extra]


def to_q(x):
    return flint.fmpq(int(x.p), int(x.q)) if isinstance(x, sp.Rational) else flint.fmpq(x)


@settings(max_examples=30)
@given(rational_sets(), st.integers(1, 7), st.integers(1, 5))
def test_scaling_exact(pts, num, den):
    c = flint.fmpq(num, den)
    U = action_set(pts)
    d1 = delta(U, exact=True, certify=False).value_sq_exact
    d2 = delta(U.scaled(c), exact=True, certify=False).value_sq_exact
    assert d2 == c * c * d1


@settings(max_examples=30)
@given(rational_sets(m=2))
def test_rotation_exact_pythagorean(pts):
    R = [[flint.fmpq(3, 5), flint.fmpq(-4, 5)], [flint.fmpq(4, 5), flint.fmpq(3, 5)]]
    rot = [[sum((R[i][k] * flint.fmpq(p[k]) for k in range(2)), flint.fmpq(0)) for i in range(2)] for p in pts]
    assert delta(pts, exact=True, certify=False).value_sq_exact == delta(rot, exact=True, certify=False).value_sq_exact


@settings(max_examples=20)
@given(rational_sets(m=3))
def test_rotation_exact_3d(pts):
    # a rational rotation in R^3 (Cayley transform of an integer skew matrix, here (2,3,6)/7)
    R = [[flint.fmpq(2, 7), flint.fmpq(3, 7), flint.fmpq(6, 7)],
         [flint.fmpq(3, 7), flint.fmpq(-6, 7), flint.fmpq(2, 7)],
         [flint.fmpq(6, 7), flint.fmpq(2, 7), flint.fmpq(-3, 7)]]
    rot = [[sum((R[i][k] * flint.fmpq(p[k]) for k in range(3)), flint.fmpq(0)) for i in range(3)] for p in pts]
    assert delta(pts, exact=True, certify=False).value_sq_exact == delta(rot, exact=True, certify=False).value_sq_exact


@settings(max_examples=30)
@given(st.integers(2, 4), st.floats(0, 2 * math.pi), st.integers(0, 10**6))
def test_rotation_float(m, theta, seed):
    rng = np.random.default_rng(seed)
    X = np.vstack([np.zeros(m), rng.normal(size=(6 * m, m))])
    Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
    c, s = math.cos(theta), math.sin(theta)
    Q[:, :2] = Q[:, :2] @ np.array([[c, -s], [s, c]])
    try:
        d0 = delta(X).value
    except UnboundedCell:
        return
    assert delta(X @ Q.T).value == pytest.approx(d0, rel=1e-9)


@settings(max_examples=30)
@given(rational_sets(), st.data())
def test_adding_a_point_never_increases_delta(pts, data):
    m = len(pts[0])
    p = data.draw(st.tuples(*[st.integers(-8, 8)] * m))
    before = delta(pts, exact=True, certify=False).value_sq_exact
    after = delta(pts + [list(p)], exact=True, certify=False).value_sq_exact
    assert after <= before


@settings(max_examples=30)
@given(rational_sets())
def test_vertices_satisfy_constraints_exactly(pts):
    U = action_set(pts)
    res = delta(U, exact=True, certify=False)
    m = U.dimension
    for v, T in zip(res.vertices_exact, res.facets):
        tight = []
        for j in range(1, U.size):
            u = U.exact_points[j]
            lhs = sum((a * b for a, b in zip(u, v)), flint.fmpq(0))
            rhs = sum((a * a for a in u), flint.fmpq(0)) / 2
            assert lhs <= rhs
            if lhs == rhs:
                tight.append(j)
        assert tuple(tight) == T and len(T) >= m
    assert max(sum((c * c for c in v), flint.fmpq(0)) for v in res.vertices_exact) == res.value_sq_exact


@settings(max_examples=30)
@given(st.integers(2, 5), st.integers(0, 10**6))
def test_float_and_exact_agree(m, seed):
    rng = np.random.default_rng(seed)
    X = np.vstack([np.zeros(m), rng.uniform(-1, 1, size=(8 * m, m))])
    try:
        f = delta(X)
    except UnboundedCell:
        with pytest.raises(UnboundedCell):
            delta(X, exact=True)
        return
    e = delta(X, exact=True, certify=False)
    assert f.value == pytest.approx(e.value, rel=1e-9)
    assert len(f.vertices) == len(e.vertices)


# ---- peer cases ---------------------------------------------------------------------------

BIG = {"cdd_cross8.json", "cdd_cross10.json", "cdd_cross12.json", "cdd_cube12.json", "cdd_cube10.json"}


def _peer_files(peer_dir):
    return sorted(p for p in peer_dir.glob("*.json") if p.name not in BIG)


@pytest.mark.slow
def test_peer_cases_float_vs_exact(peer_cases):
    from nnverify.geometry.voronoi import verify_delta_certificate

    report = {}
    for path in _peer_files(peer_cases):
        U = load_action_set(path)
        if path.name.startswith("cdd_fail"):
            with pytest.raises(UnboundedCell):
                delta(U, exact=True)
            continue
        e = delta(U, exact=True)
        assert verify_delta_certificate(U, e.certificate) == e.value_sq_exact
        f = delta(U)
        report[path.name] = f.method
        # on the kkd sets Qhull fails ("initial simplex is flat"): the float path then decides
        # the float data exactly instead of misreporting (A1)
        assert f.value == pytest.approx(e.value, rel=1e-9), path.name
        assert len(f.vertices) == len(e.vertices), path.name
    for name in ("cdd_kkd18_4.json", "cdd_kkd27_5.json", "cdd_kkd38_6.json"):
        assert "Qhull failed" in report[name]


@pytest.mark.slow
@pytest.mark.parametrize("name,expected", [("cdd_cube10.json", sp.sqrt(10)), ("cdd_cube12.json", 2 * sp.sqrt(3))])
def test_peer_cubes(peer_cases, name, expected):
    from nnverify.geometry.voronoi import verify_delta_certificate

    U = load_action_set(peer_cases / name)
    e = delta(U, exact=True)
    assert sp.simplify(e.exact - expected) == 0
    assert len(e.vertices) == 2 ** U.dimension
    assert verify_delta_certificate(U, e.certificate) == e.value_sq_exact


def test_peer_case_json_values(peer_cases):
    # delta of the cube [-1,1]^m cells: the files give U = {0, +-2 e_i}; delta = sqrt(m)
    U = load_action_set(peer_cases / "cdd_cube6.json")
    assert delta(U, exact=True).exact == sp.sqrt(6)
    assert json.loads((peer_cases / "cdd_cube6.json").read_text())["actions"][0] == [0] * 6


def test_non_algebraic_input_is_decided_soundly():
    # cos(1), sin(1) are transcendental: every sign is proved by a certified ball enclosure
    # (or the Lindemann-Weierstrass zero test), never by a cutoff, so nothing is flagged
    from nnverify.geometry.voronoi import verify_delta_certificate

    U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], ["cos(1)", "sin(1)"]])
    res = delta(U, exact=True)
    assert not res.numeric_decisions and not res.certificate.numeric_decisions
    assert res.value == pytest.approx(delta(U).value, rel=1e-12)
    assert sp.N(res.exact - sp.sqrt(res.value_sq_exact), 30) == 0
    from nnverify.numbers.exact import to_sympy

    assert sp.N(to_sympy(verify_delta_certificate(U, res.certificate)) - to_sympy(res.value_sq_exact), 30) == 0
    # a purely algebraic set is not flagged
    A = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], ["sqrt(2)/3", "sqrt(3)/3"]])
    ra = delta(A, exact=True)
    assert not ra.numeric_decisions and not ra.certificate.numeric_decisions
    assert sp.simplify(to_sympy(verify_delta_certificate(A, ra.certificate)) - to_sympy(ra.value_sq_exact)) == 0


def _brute_force_delta_sq(pts):
    """Reference: every vertex of V_U(0) solves m tight constraints; enumerate all m-subsets."""
    import itertools

    U = action_set(pts)
    rows = [tuple(flint.fmpq(c) for c in r) for r in U.exact_points[1:]]
    h = [sum((c * c for c in r), flint.fmpq(0)) / 2 for r in rows]
    m = U.dimension
    best = None
    for S in itertools.combinations(range(len(rows)), m):
        M = flint.fmpq_mat(m, m, [c for j in S for c in rows[j]])
        try:
            x = M.solve(flint.fmpq_mat(m, 1, [h[j] for j in S]))
        except ZeroDivisionError:
            continue
        x = [x[i, 0] for i in range(m)]
        if all(sum((a * b for a, b in zip(r, x)), flint.fmpq(0)) <= hj for r, hj in zip(rows, h)):
            v = sum((c * c for c in x), flint.fmpq(0))
            best = v if best is None or v > best else best
    return best


@settings(max_examples=25)
@given(st.integers(2, 3), st.data())
def test_exact_matches_brute_force_on_degenerate_lattice_sets(m, data):
    # small integer points: many coplanar / collinear points, non-simplicial facets and
    # weakly redundant constraints
    n = data.draw(st.integers(0, 9 if m == 3 else 12))
    extra = data.draw(st.lists(st.tuples(*[st.integers(-2, 2)] * m), min_size=n, max_size=n))
    pts = cross(m, 2) + [list(p) for p in extra]
    ref = _brute_force_delta_sq(pts)
    res = delta(pts, exact=True)
    assert res.value_sq_exact == ref
    from nnverify.geometry.voronoi import verify_delta_certificate

    assert verify_delta_certificate(pts, res.certificate) == ref
    assert delta(pts).value == pytest.approx(math.sqrt(int(ref.p) / int(ref.q)), rel=1e-12)
