"""Tests of nnverify.geometry.polar.max_norm_polar: max ||x|| over {x : <q_j, x> <= 1}."""

from __future__ import annotations

import flint
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput
from nnverify.geometry.polar import max_norm_polar
from nnverify.geometry.voronoi import UnboundedCell


def cross(m, a=1):
    return [[s * a if k == i else 0 for k in range(m)] for i in range(m) for s in (1, -1)]


@pytest.mark.parametrize("m", [1, 2, 3, 4, 5])
def test_cross_polar_is_cube(m):
    # polar of the cross-polytope of radius a is the cube [-1/a, 1/a]^m: max norm sqrt(m)/a
    a = flint.fmpq(5, 2)
    r = max_norm_polar(cross(m, a), exact=True)
    assert sp.simplify(r.exact - sp.sqrt(m) * sp.Rational(2, 5)) == 0
    assert len(r.vertices) == 2**m
    assert max_norm_polar(np.array(cross(m, 2.5)), exact=False).value == pytest.approx(float(r.exact), rel=1e-12)


def test_margin_relation_square():
    # conv(U) = square [-1,1]^2: inradius (A1 margin) 1, so max_norm_polar(U) = 1
    U = [[0, 0], [1, 1], [1, -1], [-1, 1], [-1, -1]]
    r = max_norm_polar(U, exact=True)
    assert r.exact == 1
    assert sorted(r.active) == [1, 2, 3, 4]
    assert r.value == 1.0


def test_zero_rows_ignored_and_unbounded():
    with pytest.raises(UnboundedCell, match=r"\(A1\) fails"):
        max_norm_polar([[0, 0], [1, 0], [0, 1]], exact=True)
    with pytest.raises(UnboundedCell):
        max_norm_polar(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), exact=False)
    with pytest.raises(UnboundedCell):
        max_norm_polar([[0, 0]], exact=True)


def test_algebraic_points():
    h = sp.sqrt(3) / 2
    Q = [[0, 1], [h, -sp.Rational(1, 2)], [-h, -sp.Rational(1, 2)]]
    r = max_norm_polar(Q, exact=True)
    assert sp.simplify(r.exact - 2) == 0  # polar of a triangle of circumradius 1: circumradius 2


@pytest.mark.parametrize(
    "call",
    [
        lambda: max_norm_polar([[1, 0]], exact="no"),
        lambda: max_norm_polar([], exact=True),
        lambda: max_norm_polar([[1, 0], [1]], exact=True),
        lambda: max_norm_polar(np.array([[np.inf, 0.0]]), exact=False),
        lambda: max_norm_polar(np.array([[np.inf, 0.0]]), exact=True),
        lambda: max_norm_polar([["x", 0]], exact=True),
        lambda: max_norm_polar(cross(2), exact=False, atol=float("nan")),
    ],
)
def test_bad_input(call):
    with pytest.raises(InvalidInput):
        call()


@settings(max_examples=30)
@given(st.integers(2, 4), st.integers(0, 10**6))
def test_vertices_are_feasible_and_tight(m, seed):
    rng = np.random.default_rng(seed)
    Q = rng.integers(-6, 7, size=(4 * m, m)).tolist() + cross(m, 7)
    r = max_norm_polar(Q, exact=True, certify=False)
    Qe = [[flint.fmpq(c) for c in row] for row in Q]
    for v, T in zip(r.vertices_exact, r.facets):
        vals = [sum((a * b for a, b in zip(q, v)), flint.fmpq(0)) for q in Qe]
        assert all(x <= 1 for x in vals)
        assert tuple(j for j, x in enumerate(vals) if x == 1) == T
    f = max_norm_polar(np.array(Q, dtype=float), exact=False)
    assert f.value == pytest.approx(r.value, rel=1e-9)
