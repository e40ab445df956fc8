"""Tests of nnverify.geometry.nearest: phi of (phi_eq), the selection rule and Lemma 2 (eq:bndUpLowInnProd)."""

from __future__ import annotations

import itertools
from fractions import Fraction

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify import InvalidInput, action_set
from nnverify import tolerances
from nnverify.numbers.sign import exact_sign
from nnverify.geometry.nearest import phi, select, select_with_ties

CROSS = action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
TRIANGLE = action_set([[0, 0], [0, 1], ["sqrt(3)/2", "-1/2"], ["-sqrt(3)/2", "-1/2"]])


# ---------------------------------------------------------------- strategies
small_q = st.fractions(min_value=-4, max_value=4, max_denominator=7)


@st.composite
def rational_sets(draw, m=None, max_size=7):
    m = draw(st.integers(1, 3)) if m is None else m
    pts = draw(st.lists(st.lists(small_q, min_size=m, max_size=m), min_size=0, max_size=max_size))
    return [[Fraction(0)] * m] + pts


def _fq(x: Fraction) -> flint.fmpq:
    return flint.fmpq(x.numerator, x.denominator)


def reference_phi(rows, eta):
    """Independent reference: squared distances in Python Fractions, all minimisers."""
    d = [sum((Fraction(c) - Fraction(e)) ** 2 for c, e in zip(r, eta)) for r in rows]
    best = min(d)
    return tuple(k for k, v in enumerate(d) if v == best)


def _rows_fraction(U):
    return [[Fraction(int(c.p), int(c.q)) for c in row] for row in U.exact_rational_points()]


# ---------------------------------------------------------------- closed forms
def test_cross_closed_forms():
    assert phi(CROSS, [0, 0]) == (0,)
    assert phi(CROSS, ["1/2", 0]) == (0, 1)          # bisector of 0 and e_1
    assert phi(CROSS, ["1/2", "1/2"]) == (0, 1, 3)   # corner of V(0)
    assert phi(CROSS, [1, 1]) == (1, 3)
    assert phi(CROSS, [5, "-1/10"]) == (1,)
    assert phi(CROSS, [Fraction(-3, 5), 0]) == (2,)


def test_triangle_algebraic_ties():
    assert TRIANGLE.arithmetic == "algebraic"
    assert phi(TRIANGLE, [0, "1/2"]) == (0, 1)
    # x = (sqrt(3)/2, 1/2), a vertex of V_U(0), is at distance 1 from 0, u_1 and u_2
    assert phi(TRIANGLE, ["sqrt(3)/2", "1/2"]) == (0, 1, 2)
    assert phi(TRIANGLE, [0, "1/2 + 10**-40"]) == (1,)
    assert phi(TRIANGLE, [0, "1/2 - 10**-40"]) == (0,)


def test_select_zero_wins_its_ties():
    eta = np.array([[0.5, 0.0], [0.0, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    idx, tied = select_with_ties(CROSS, eta)
    assert idx.tolist() == [0, 0, 0, 0]
    assert tied.all()
    idx, tied = select_with_ties(CROSS, np.array([[1.0, 1.0], [-1.0, -1.0]]))
    assert idx.tolist() == [1, 2] and tied.all()  # 1 < 3 and 2 < 4


def test_exact_near_tie_decided_exactly_float_reports_tie():
    eps = flint.fmpq(1, 10**13)
    above = [flint.fmpq(1, 2) + eps, 0]
    below = [flint.fmpq(1, 2) - eps, 0]
    assert phi(CROSS, above) == (1,)
    assert phi(CROSS, below) == (0,)
    # the float path cannot separate them at the default tolerance and says "tie"
    assert phi(CROSS, [0.5 + 1e-13, 0.0]) == (0, 1)
    # with exact=True a float is its exact binary value: 0.5 + 1e-13 is a hair above 1/2
    assert phi(CROSS, np.array([0.5 + 1e-13, 0.0]), exact=True) == (1,)
    with tolerances.override(tie_atol=1e-15):
        assert phi(CROSS, [0.5 + 1e-13, 0.0]) == (1,)
    assert phi(CROSS, [0.5 + 1e-13, 0.0], atol=1e-300) == (1,)
    with pytest.raises(InvalidInput):  # a tolerance is > 0; exact decisions are exact=True
        phi(CROSS, [0.5 + 1e-13, 0.0], atol=0.0)


def test_exact_sign():
    import sympy as sp

    assert exact_sign(flint.fmpq(-1, 3)) == -1
    assert exact_sign(sp.sqrt(2) ** 2 - 2) == 0
    assert exact_sign(sp.sqrt(2) + sp.sqrt(3) - sp.sqrt(5 + 2 * sp.sqrt(6))) == 0
    assert exact_sign(sp.sqrt(2) - sp.Rational(141421356237, 10**11)) == 1
    assert exact_sign(sp.sqrt(2) - sp.Rational("1.41421356237309504880168872420970")) == -1  # 2e-32 above
    assert exact_sign(sp.sqrt(2) - sp.Rational("1.41421356237309504880168872420969")) == 1
    assert exact_sign(sp.cos(sp.pi / 3) - sp.Rational(1, 2)) == 0


def test_exact_sign_transcendental_tiny():
    import sympy as sp

    # e^(pi sqrt(163)) is within 1e-12 of an integer (Ramanujan's constant)
    r = sp.exp(sp.pi * sp.sqrt(163))
    assert exact_sign(r - 262537412640768744) == -1
    assert exact_sign(r - 262537412640768743) == 1
    assert exact_sign(r - r * (1 + sp.Rational(1, 10**300))) == -1


# ---------------------------------------------------------------- properties
@given(rational_sets(), st.data())
def test_phi_exact_matches_fraction_reference(rows, data):
    U = action_set([[_fq(c) for c in r] for r in rows])
    m = U.dimension
    eta = data.draw(st.lists(small_q, min_size=m, max_size=m))
    got = phi(U, [_fq(c) for c in eta])
    ref = reference_phi(_rows_fraction(U), eta)
    assert got == ref


@given(rational_sets(), st.data())
def test_lemma2_inequality_exact(rows, data):
    """(eq:bndUpLowInnProd): -||u_j|| ||y|| <= <u_j, y> <= -||u_j||^2 / 2 for u_j in phi(-y)."""
    U = action_set([[_fq(c) for c in r] for r in rows])
    m = U.dimension
    y = [_fq(c) for c in data.draw(st.lists(small_q, min_size=m, max_size=m))]
    P = U.exact_rational_points()
    for j in phi(U, [-c for c in y]):
        u = P[j]
        ip = sum((a * b for a, b in zip(u, y)), flint.fmpq(0))
        nu2 = sum((a * a for a in u), flint.fmpq(0))
        ny2 = sum((b * b for b in y), flint.fmpq(0))
        assert ip <= -nu2 / 2
        # -||u|| ||y|| <= <u, y>  <=>  <u, y> >= 0 or <u, y>^2 <= ||u||^2 ||y||^2
        assert ip >= 0 or ip * ip <= nu2 * ny2


# coordinates well inside the magnitude range nnverify.numbers.exact supports, or 0
coord = st.floats(-5, 5, allow_subnormal=False).filter(lambda x: x == 0 or abs(x) > 1e-6)


@given(rational_sets(m=2, max_size=10), st.lists(st.tuples(coord, coord), min_size=1, max_size=20))
def test_float_and_exact_agree_off_ties(rows, queries):
    U = action_set([[_fq(c) for c in r] for r in rows])
    Uf = action_set(U.points.astype(float), exact=False)
    eta = np.array(queries, dtype=float)
    idx, tied = select_with_ties(Uf, eta)
    for i, q in enumerate(queries):
        ex = phi(U, [flint.fmpq(*float(c).as_integer_ratio()) for c in q])
        fl = phi(Uf, np.array(q))
        if not tied[i]:
            assert ex == fl == (int(idx[i]),)
        else:
            # the float tie set contains the exact minimisers
            assert set(ex) <= set(fl) and len(fl) > 1


@settings(max_examples=30)
@given(st.integers(2, 400), st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_brute_and_tree_agree_with_ties(p, m, seed):
    rng = np.random.default_rng(seed)
    pts = rng.integers(-6, 7, size=(p, m)).astype(float)
    pts[0] = 0
    U = action_set(pts, exact=False)
    P = U.points
    # queries: random, plus exact bisector midpoints and Voronoi-like points (ties)
    a = rng.integers(0, U.size, size=200)
    b = rng.integers(0, U.size, size=200)
    eta = np.vstack([rng.uniform(-8, 8, size=(300, m)), (P[a] + P[b]) / 2, rng.integers(-6, 7, size=(100, m)) / 2])
    i1, t1 = select_with_ties(U, eta, method="brute", workers=1)
    i2, t2 = select_with_ties(U, eta, method="tree", workers=2)
    i3, t3 = select_with_ties(U, eta, method="brute", workers=2)
    assert np.array_equal(i1, i2) and np.array_equal(t1, t2)
    assert np.array_equal(i1, i3) and np.array_equal(t1, t3)
    # against the set-valued phi: the selection is its smallest element
    for k in rng.choice(eta.shape[0], size=40, replace=False):
        s = phi(U, eta[k])
        assert int(i1[k]) == s[0] and bool(t1[k]) == (len(s) > 1)


def test_batched_ties_exact_against_exact_phi():
    rng = np.random.default_rng(7)
    pts = rng.integers(-3, 4, size=(30, 2))
    pts[0] = 0
    U = action_set(pts.tolist())
    q = (rng.integers(-8, 9, size=(500, 2)) / 2.0)  # half-integers: many exact ties, exact in binary
    idx, tied = select_with_ties(U, q)
    n_ties = 0
    for i in range(q.shape[0]):
        ex = phi(U, [flint.fmpq(*float(c).as_integer_ratio()) for c in q[i]])
        assert int(idx[i]) == ex[0] and bool(tied[i]) == (len(ex) > 1)
        n_ties += len(ex) > 1
    assert n_ties > 20


def test_select_exact_rows():
    eta = [[flint.fmpq(1, 2), 0], ["1/2", "1/2"], [2, "-1/7"], [Fraction(-1, 3), 0]]
    idx, tied = select_with_ties(CROSS, eta)
    assert idx.tolist() == [0, 0, 1, 0] and tied.tolist() == [True, True, False, False]
    idx, tied = select_with_ties(TRIANGLE, [[0, "1/2"], [0, 2]])
    assert idx.tolist() == [0, 1] and tied.tolist() == [True, False]


def test_large_batch_shapes_and_chunking():
    rng = np.random.default_rng(3)
    for p in (1, 3, 200):
        pts = rng.normal(size=(p, 3))
        pts[0] = 0
        U = action_set(pts)
        eta = rng.normal(size=(70_000, 3))
        idx = select(U, eta)
        assert idx.shape == (70_000,) and idx.dtype.kind == "i"
        d = ((eta[:, None, :] - U.points[None, :, :]) ** 2).sum(-1)
        assert np.array_equal(idx, d.argmin(1))


def test_one_dimensional_and_singleton():
    U = action_set([[0], [2], [-1]])
    assert phi(U, [1]) == (0, 1)
    assert phi(U, ["-1/2"]) == (0, 2)
    assert select(U, np.array([[0.9], [1.1], [-3.0]])).tolist() == [0, 1, 2]
    Z = action_set([[0, 0]])
    assert select(Z, np.ones((5, 2))).tolist() == [0] * 5
    assert phi(Z, [3, 4]) == (0,)


def test_action_set_array_like_accepted():
    assert phi([[0, 0], [1, 0]], [1, 0]) == (1,)


BAD_CALLS = [
    (phi, (CROSS, [0.0]), "shape"),
    (phi, (CROSS, [0.0, float("nan")]), "finite"),
    (phi, (CROSS, ["1/2", "banana"]), "eta[1]"),
    (phi, (CROSS, [1, 2, 3]), "3 coordinates"),
    (phi, (CROSS, [None, 1]), "eta"),
    (phi, (CROSS, 5), "eta"),
    (select, (CROSS, np.zeros(2)), "shape"),
    (select, (CROSS, np.zeros((3, 3))), "shape"),
    (select, (CROSS, np.array([[0.0, np.inf]])), "finite"),
    (select, (CROSS, [["a", "b"]]), "eta"),
    (select_with_ties, (CROSS, np.zeros((2, 2))), None),
]


@pytest.mark.parametrize("fn,args,needle", BAD_CALLS)
def test_bad_input_raises_invalid_input(fn, args, needle):
    if needle is None:
        for kw in ({"method": "kd"}, {"workers": 0}, {"workers": 1.5}, {"atol": -1.0}, {"exact": "yes"}):
            with pytest.raises(InvalidInput):
                fn(*args, **kw)
        return
    with pytest.raises(InvalidInput) as exc:
        fn(*args)
    assert needle in str(exc.value)


@pytest.mark.parametrize("m", [2, 3])
def test_tree_escalates_on_many_way_ties(m):
    """Cell centres of an integer grid are equidistant from 2^m actions (4 in 2-D, 8 in 3-D):
    more than the k = 3 first looked at, so the tree path must escalate."""
    r = range(-3, 4)
    grid = np.array(sorted(itertools.product(r, repeat=m), key=lambda t: (any(t), t)), dtype=float)
    U = action_set(grid, exact=False)
    centres = np.array(list(itertools.product([-2.5, -0.5, 0.5, 1.5], repeat=m)))
    i_tree, t_tree = select_with_ties(U, centres, method="tree")
    i_brute, t_brute = select_with_ties(U, centres, method="brute")
    assert t_tree.all() and np.array_equal(i_tree, i_brute)
    for k, c in enumerate(centres):
        s = phi(U, [flint.fmpq(*float(x).as_integer_ratio()) for x in c])
        assert len(s) == 2**m and i_tree[k] == s[0]


@pytest.mark.parametrize("scale", [1e6, 1e13, 1e150])
def test_far_queries_are_not_tied_to_zero(scale):
    """Review finding: a tolerance growing like ||eta||^2 tied every action for ||eta|| >> ||u||,
    so zero won and far states looked like Psi. The scores' rounding error grows like ||eta||."""
    from nnverify import action_set, phi, select_with_ties

    U = action_set(np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]))
    assert phi(U, [scale, 0.0]) == (1,)
    idx, tied = select_with_ties(U, np.array([[scale, 0.0], [0.0, -scale]]))
    assert idx.tolist() == [1, 4] and not tied.any()
