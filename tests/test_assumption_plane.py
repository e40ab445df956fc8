"""The division-free 2-D (A1) predicate (cross-product signs) agrees with the exact simplex."""

from __future__ import annotations

import flint
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.geometry.actionset import action_set
from nnverify.geometry.assumption_exact import (
    ALGEBRAIC,
    CrossSigns,
    positive_combination,
    rank,
    spans,
)
from nnverify.numbers.exact import parse_coordinate

RADII = ["1", "1/7", "sqrt(2)", "sqrt(3)/2"]


def P(s):
    return parse_coordinate(s, where="t")


@st.composite
def plane_sets(draw):
    """Points r_k (cos, sin)(2 pi j_k / N): on few directions, so antipodal and collinear pairs,
    repeated directions and half-planes through points are frequent; plus zero rows."""
    N = draw(st.sampled_from([4, 6, 8, 10, 12]))
    rot = draw(st.sampled_from(["0", "pi/7", "3*pi/11"]))
    pts = [[0, 0]]
    for _ in range(draw(st.integers(0, 7))):
        j = draw(st.integers(0, N - 1))
        r = draw(st.sampled_from(RADII))
        ang = f"{rot} + 2*pi*{j}/{N}"
        pts.append([f"({r})*cos({ang})", f"({r})*sin({ang})"])
    rows = list(action_set(pts).exact_points[1:])  # one field, as every action set is read
    zero = (flint.fmpq(0), flint.fmpq(0))
    for _ in range(draw(st.integers(0, 1))):
        rows.insert(draw(st.integers(0, len(rows))), zero)
    return rows


def _simplex_predicate(rows):
    return len(rows) > 2 and rank(rows, 2, ALGEBRAIC) == 2 and positive_combination(rows, 2, ALGEBRAIC)[0] == "positive"


@settings(max_examples=150, deadline=None)
@given(plane_sets())
def test_cross_sign_predicate_is_the_simplex_predicate(rows):
    assert spans(rows, 2, ALGEBRAIC) == _simplex_predicate(rows)


@settings(max_examples=40, deadline=None)
@given(plane_sets())
def test_cross_signs_are_exact(rows):
    cs = CrossSigns(ALGEBRAIC)
    for u in rows:
        for v in rows:
            c = u[0] * v[1] - u[1] * v[0]
            want = (c > 0) - (c < 0)
            assert cs.sign(u, v) == want
            assert cs.sign(v, u) == -want


def test_closed_form_cases():
    one, zero = flint.fmpq(1), flint.fmpq(0)
    s3 = P("sqrt(3)/2")
    tri = [(zero, one), (s3, -one / 2), (-s3, -one / 2)]
    assert spans(tri, 2, ALGEBRAIC)
    assert not spans(tri[:2], 2, ALGEBRAIC)
    # 0 on an edge: (1, 0), (-1, 0), (0, 1) lie in the closed upper half-plane
    assert not spans([(one, zero), (-one, zero), (zero, one)], 2, ALGEBRAIC)
    assert spans([(one, zero), (-one, zero), (zero, one), (zero, -one)], 2, ALGEBRAIC)
    assert not spans([(zero, zero)] * 3, 2, ALGEBRAIC)
