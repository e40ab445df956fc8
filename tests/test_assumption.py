"""Tests of nnverify.geometry.assumption: (A1) exactly, certificates, margin, solvers, peer cases."""

from __future__ import annotations

import dataclasses
import itertools
import json
from fractions import Fraction

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify import InvalidInput, NotCertified, action_set, load_action_set
from nnverify.geometry.assumption_lp import separation_lp
from nnverify.geometry.assumption_run import EXACT_ONLY_MAX
from nnverify.geometry.assumption import A1Result, check_a1, verify_a1

q = flint.fmpq


def cross(m, a=1):
    pts = [[0] * m]
    for i in range(m):
        for s in (a, -a):
            e = [0] * m
            e[i] = s
            pts.append(e)
    return action_set(pts)


# ---------------------------------------------------------------- independent reference
def _det(M):
    M = [list(r) for r in M]
    n = len(M)
    d = Fraction(1)
    for c in range(n):
        p = next((r for r in range(c, n) if M[r][c] != 0), None)
        if p is None:
            return Fraction(0)
        if p != c:
            M[c], M[p] = M[p], M[c]
            d = -d
        d *= M[c][c]
        for r in range(c + 1, n):
            f = M[r][c] / M[c][c]
            M[r] = [x - f * y for x, y in zip(M[r], M[c])]
    return d


def _rank(rows, m):
    return max((k for k in range(m + 1) for sub in itertools.combinations(rows, k)
                if k == 0 or any(_det([[r[j] for j in cols] for r in sub]) != 0
                                 for cols in itertools.combinations(range(m), k))), default=0)


def reference_a1(rows, m):
    """(A1) by enumeration: fails iff rank < m or an extreme ray of {c : <c, u> <= 0} exists;
    extreme rays are orthogonal to m - 1 independent points (generalised cross product)."""
    rows = [[Fraction(x) for x in r] for r in rows if any(x != 0 for x in r)]
    if _rank(rows, m) < m:
        return False
    for sub in itertools.combinations(rows, m - 1):
        # c_j = (-1)^j det(sub without column j): orthogonal to every row of sub
        c = [(-1) ** j * _det([[r[t] for t in range(m) if t != j] for r in sub]) for j in range(m)]
        if all(x == 0 for x in c):
            continue
        for s in (1, -1):
            if all(s * sum(a * b for a, b in zip(c, r)) <= 0 for r in rows):
                return False
    return True


small = st.integers(-4, 4)


@st.composite
def integer_sets(draw, m=None, min_size=1, max_size=9):
    m = draw(st.integers(1, 3)) if m is None else m
    pts = draw(st.lists(st.lists(small, min_size=m, max_size=m), min_size=min_size, max_size=max_size))
    return m, [[0] * m] + pts


# ---------------------------------------------------------------- closed forms
@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_cross_closed_form(m):
    import sympy as sp

    r = check_a1(cross(m, 3))
    assert r.holds and r.exact
    assert sp.simplify(r.margin_exact - 3 / sp.sqrt(m)) == 0
    assert r.margin == pytest.approx(3 / np.sqrt(m))
    assert len(r.spanning_subset) == 2 * m  # the cross needs every point
    assert verify_a1(cross(m, 3), r)


def test_paper_triangle_set():
    import sympy as sp

    U = load_action_set("examples/triangle.json")
    r = check_a1(U)
    assert r.holds and r.margin_exact == sp.Rational(1, 2)
    assert sorted(r.spanning_subset_input) == [1, 2, 3]
    assert verify_a1(U, r)


def test_square_and_simplex():
    r = check_a1(action_set([[0, 0], [1, 1], [1, -1], [-1, 1], [-1, -1]]))
    assert r.holds and r.margin_exact == 1 and len(r.spanning_subset) == 4  # 0 is on every diagonal
    # regular-ish simplex in R^3: margin of {e1, e2, e3, -(1,1,1)}
    U = action_set([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1]])
    r = check_a1(U)
    import sympy as sp

    # facet through e1, e2, -(1,1,1): normal (1, 1, -3)/.. ; distance 1/sqrt(11)
    assert r.holds and sp.simplify(r.margin_exact - 1 / sp.sqrt(11)) == 0
    assert verify_a1(U, r)


@pytest.mark.parametrize("pts,direction", [
    ([[0, 0], [1, 0], [0, 1]], None),
    ([[0, 0], [1, 0], [-1, 0]], (0, 1)),          # rank 1: the null vector
    ([[0, 0]], None),                              # only the zero action
    ([[0], [1], [2]], (-1,)),
    ([[0, 0], [1, 0], [-1, 0], [0, 1]], (0, -1)),  # 0 on an edge of conv U
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, 0]], None),
])
def test_failures_with_exact_direction(pts, direction):
    U = action_set(pts)
    r = check_a1(U)
    assert not r.holds and r.margin == 0.0 and r.spanning_subset is None
    c = r.separating_direction_exact
    assert any(x != 0 for x in c)
    for u in U.exact_points:
        assert sum(a * b for a, b in zip(c, u)) <= 0
    assert np.linalg.norm(r.separating_direction) == pytest.approx(1.0)
    if direction is not None:
        assert np.allclose(r.separating_direction, np.array(direction) / np.linalg.norm(direction))
    assert verify_a1(U, r)


# ---------------------------------------------------------------- near the boundary
EPS = q(1, 10**12)


@pytest.mark.parametrize("eps_sign,expect", [(1, True), (-1, False), (0, False)])
def test_point_1e12_off_the_boundary_exact(eps_sign, expect):
    # 0 is on the segment [(-1, 0), (1, 0)] iff eps = 0; the other points sit at y = +1
    U = action_set([[0, 0], [1, 0], [-1, -eps_sign * EPS], [0, 1], [q(1, 2), 1]])
    r = check_a1(U)
    assert r.holds is expect
    assert verify_a1(U, r, raise_on_failure=True)
    if expect:
        assert r.margin_exact > 0 and r.margin < 1e-11


def _ring(n, radius=1):
    pts = [[0, 0]]
    for k in range(n):
        t = 2 * np.pi * k / n
        pts.append([q(round(radius * np.cos(t) * 1000), 1000), q(round(radius * np.sin(t) * 1000), 1000)])
    return pts


@pytest.mark.parametrize("eps_sign,expect", [(1, True), (-1, False), (0, False)])
def test_near_boundary_large_set_uses_lp_and_exact_arbiter(eps_sign, expect):
    """More than EXACT_ONLY_MAX points, all in the half plane y >= 0 except one point 1e-12
    below/above/at the line: the float LP cannot see the difference, the exact path can."""
    n = EXACT_ONLY_MAX + 20
    pts = [[0, 0], [1, 0], [-1, -eps_sign * EPS]]
    pts += [[q(k - n // 2, n), q(1 + k % 3, 2)] for k in range(n)]
    U = action_set(pts)
    for solver in ("highs", "cvxpy"):
        r = check_a1(U, solver=solver, margin=False)
        assert r.holds is expect, solver
        assert verify_a1(U, r, raise_on_failure=True)


def test_large_ring_float_guided():
    U = action_set(_ring(400))
    r = check_a1(U)
    assert r.holds and r.certificate.method.startswith("float-guided")
    assert 3 <= len(r.spanning_subset) <= 4
    assert verify_a1(U, r)
    assert r.margin == pytest.approx(np.cos(np.pi / 400), abs=1.5e-3)  # coordinates rounded to 1e-3


# ---------------------------------------------------------------- properties
@settings(max_examples=80)
@given(integer_sets())
def test_verdict_matches_enumeration_reference(ms):
    m, pts = ms
    U = action_set(pts)
    r = check_a1(U, margin=False)
    assert r.holds == reference_a1(pts, m)
    assert verify_a1(U, r, raise_on_failure=True)
    if r.holds:
        # Steinitz: an inclusion-minimal V with 0 in int conv V has m + 1 .. 2m points
        assert m + 1 <= len(r.spanning_subset) <= 2 * m
        # and every input position points to that action
        for k, pos in zip(r.spanning_subset, r.spanning_subset_input):
            assert [q(c) for c in pts[pos]] == list(U.exact_points[k])


@settings(max_examples=25)
@given(integer_sets(m=2, min_size=3), st.integers(1, 5))
def test_margin_scales_and_float_agrees(ms, factor):
    m, pts = ms
    U = action_set(pts)
    r = check_a1(U)
    r2 = check_a1(U.scaled(factor))
    assert r.holds == r2.holds
    if r.holds:
        assert r2.margin_exact == factor * r.margin_exact or abs(r2.margin - factor * r.margin) < 1e-12
        assert r.margin > 0
        rf = check_a1(action_set(np.array(pts, dtype=float), exact=False))
        assert rf.holds and rf.margin == pytest.approx(r.margin, rel=1e-9)


@settings(max_examples=8)
@given(st.integers(0, 2**32 - 1), st.integers(2, 4))
def test_cvxpy_and_highs_agree(seed, m):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(EXACT_ONLY_MAX + 1, 60))
    P = rng.integers(-9, 10, size=(n, m))
    if rng.random() < 0.5:  # half the time confine to a half space through 0
        P[:, 0] = np.abs(P[:, 0])
    pts = np.vstack([np.zeros((1, m), dtype=int), P])
    U = action_set(pts.tolist())
    a, b = check_a1(U, solver="highs", margin=False), check_a1(U, solver="cvxpy", margin=False)
    assert a.holds == b.holds
    assert verify_a1(U, a) and verify_a1(U, b)
    nz = U.points[1:]
    la, lb = separation_lp(nz, solver="highs"), separation_lp(nz, solver="cvxpy")
    assert la.says_holds == lb.says_holds == a.holds
    if la.says_holds:
        assert abs(la.value) < 1e-7 and abs(lb.value) < 1e-7
    else:
        assert la.value == pytest.approx(lb.value, rel=1e-6)


def test_float_sets_exact_and_float_paths():
    P = np.array([[0.0, 0.0], [0.1, 0.0], [-0.3, 0.2], [0.0, -0.7], [-0.1, -0.1]])
    Uf = action_set(P, exact=False)
    assert Uf.arithmetic == "float"
    rf = check_a1(Uf)
    re = check_a1(Uf, exact=True)
    assert rf.holds and re.holds and rf.certificate is None and not rf.exact
    assert rf.margin == pytest.approx(re.margin, rel=1e-9)
    assert verify_a1(Uf, re) and not verify_a1(Uf, rf)
    # float path: 0 on the boundary (within a1_margin_atol) is a failure
    Ub = action_set(np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, -1e-14], [0.0, 1.0]]), exact=False)
    rb = check_a1(Ub)
    assert not rb.holds and rb.separating_direction[1] < -0.99
    assert check_a1(Ub, exact=True).holds  # exactly, 1e-14 is inside


# ---------------------------------------------------------------- tampering is detected
def test_verifier_rejects_tampered_certificates():
    U = cross(2)
    r = check_a1(U)
    cert = r.certificate
    bad_weights = dataclasses.replace(cert, weights=(q(1, 2),) + cert.weights[1:])
    assert not verify_a1(U, dataclasses.replace(r, certificate=bad_weights))
    neg = dataclasses.replace(cert, weights=tuple(-w for w in cert.weights))
    assert not verify_a1(U, dataclasses.replace(r, certificate=neg))
    mini = dict(cert.minimality)
    v0 = cert.spanning_subset[0]
    mini[v0] = tuple(-x for x in mini[v0])
    bad_min = dataclasses.replace(cert, minimality=tuple(mini.items()))
    assert not verify_a1(U, dataclasses.replace(r, certificate=bad_min))
    assert not verify_a1(U, dataclasses.replace(r, spanning_subset_input=(0, 1, 2, 3)))
    with pytest.raises(NotCertified):
        verify_a1(U, dataclasses.replace(r, certificate=bad_weights), raise_on_failure=True)
    # the margin is re-checked through the polar-hull certificate
    assert r.margin_certificate is not None
    assert not verify_a1(U, dataclasses.replace(r, margin_exact=2 * r.margin_exact, margin=2 * r.margin))
    assert not verify_a1(U, dataclasses.replace(r, margin=r.margin * (1 + 1e-6)))
    F = action_set([[0, 0], [1, 0], [0, 1]])
    rf = check_a1(F)
    flipped = dataclasses.replace(rf.certificate, direction=tuple(-x for x in rf.certificate.direction))
    assert not verify_a1(F, dataclasses.replace(rf, certificate=flipped,
                                                separating_direction_exact=flipped.direction))
    assert not verify_a1(F, dataclasses.replace(rf, separating_direction=np.array([1.0, 0.0])))
    assert not verify_a1(F, dataclasses.replace(rf, margin=0.1))


# ---------------------------------------------------------------- peer cases (cddlib)
HEAVY_MARGIN = {"cdd_cross8", "cdd_cross10", "cdd_cross12", "cdd_cube10", "cdd_cube12", "cdd_samplelp3_120cell",
                "cdd_cross6", "cdd_kkd38_6", "cdd_kkd27_5", "cdd_dodeca", "cdd_icododeca", "cdd_rhomtria",
                "cdd_hexocta", "cdd_grcubocta", "cdd_project1", "cdd_reg24", "cdd_cube8"}


def _peer_files(peer_cases):
    return sorted(peer_cases.glob("*.json"))


def test_peer_cases_verdicts(peer_cases):
    files = _peer_files(peer_cases)
    assert len(files) >= 25
    for f in files:
        name = json.loads(f.read_text())["name"]
        if name in {"cdd_cross10", "cdd_cross12", "cdd_cube12", "cdd_samplelp3_120cell"}:
            continue  # in the slow test below
        U = load_action_set(f)
        r = check_a1(U, margin=name not in HEAVY_MARGIN)
        assert r.holds is (not name.startswith("cdd_fail_")), name
        assert verify_a1(U, r, raise_on_failure=True), name


@pytest.mark.slow
def test_peer_cases_large(peer_cases):
    for name in ("cdd_cross10", "cdd_cross12", "cdd_cube12", "cdd_samplelp3_120cell"):
        U = load_action_set(peer_cases / f"{name}.json")
        r = check_a1(U, margin=False)
        assert r.holds, name
        assert verify_a1(U, r, raise_on_failure=True)


# ---------------------------------------------------------------- bad input
BAD = [
    (lambda: check_a1(cross(2), solver="gurobi"), "solver"),
    (lambda: check_a1(cross(2), exact="yes"), "exact"),
    (lambda: check_a1(cross(2), margin=1), "margin"),
    (lambda: check_a1([[1, 0], [0, 1]]), "zero action"),
    (lambda: check_a1([]), "empty"),
    (lambda: check_a1([[0, 0], [1]]), "coordinates"),
    (lambda: check_a1(np.array([[0.0, 0.0], [np.nan, 1.0]])), "finite"),
    (lambda: check_a1(cross(2), exact=False, atol=-1.0), "a1_margin_atol"),
    (lambda: verify_a1(cross(2), "not a result"), "A1Result"),
]


@pytest.mark.parametrize("call,needle", BAD)
def test_bad_input(call, needle):
    with pytest.raises(InvalidInput) as exc:
        call()
    assert needle in str(exc.value)


def test_result_type():
    assert isinstance(check_a1(cross(1)), A1Result)


# ---------------------------------------------------------------- Lemma 1 (eq:bndVoronoi): cross-module
@settings(max_examples=30)
@given(integer_sets(m=2, min_size=2, max_size=7))
def test_lemma1_cell_bounded_iff_a1(ms):
    """V_U(0) is bounded (delta exists) exactly when (A1) holds; when it fails, the ray t c
    along the separating direction stays in V_U(0) (<u, t c> <= 0 <= ||u||^2 / 2)."""
    from nnverify.geometry.voronoi import UnboundedCell, delta

    m, pts = ms
    U = action_set(pts)
    r = check_a1(U, margin=False)
    try:
        d = delta(U, exact=True)
        bounded = True
    except UnboundedCell:
        bounded = False
    assert bounded == r.holds
    if r.holds:
        # (eq:defCv): a point just outside B_delta is strictly closer to some action than to 0
        x = np.asarray(d.argmax) * (1 + 1e-6)
        assert np.min(np.linalg.norm(U.points[1:] - x, axis=1)) < np.linalg.norm(x)
    else:
        c = r.separating_direction_exact
        for t in (1, 10**6):
            x = [t * ci for ci in c]
            for u in U.exact_points:
                assert sum(a * b for a, b in zip(u, x)) <= sum(a * a for a in u) / 2


def test_exact_margin_without_its_certificate_is_rejected():
    import dataclasses

    from nnverify import action_set, check_a1, verify_a1

    U = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    res = check_a1(U)
    assert verify_a1(U, res)
    assert not verify_a1(U, dataclasses.replace(res, margin_certificate=None))
