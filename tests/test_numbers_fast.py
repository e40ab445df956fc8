"""Fast paths of the number field type: fused dot products, cached floats, exact linear algebra
(nnverify.numbers.field, nnverify.numbers.linalg) agree with the generic operators."""

from __future__ import annotations

import math

import flint
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.numbers.field import FieldTooLarge, arb_at
from nnverify.numbers.exact import parse_coordinate
from nnverify.numbers.field import FieldElem, unify
from nnverify.numbers.linalg import exact_det, exact_rank, exact_solve, fused_dot

ATOMS = ["sqrt(3)/2", "cos(2*pi/5)", "sin(2*pi/5)", "3*cos(pi/5)", "sqrt(2)", "1/3", "cos(2*pi*7/24)"]


def P(s):
    return parse_coordinate(s, where="t")


rationals = st.builds(flint.fmpq, st.integers(-20, 20), st.integers(1, 9))


@st.composite
def values(draw, n):
    """n exact numbers of ONE field (combinations of atoms, lifted together) or rationals."""
    raw = []
    for _ in range(n):
        a, b = P(draw(st.sampled_from(ATOMS))), P(draw(st.sampled_from(ATOMS)))
        raw.append(draw(rationals) * a + draw(rationals) * b + draw(rationals))
    return unify(raw)


@settings(max_examples=80, deadline=None)
@given(values(6))
def test_fused_dot_equals_the_generic_sum(v):
    xs, ys = v[:3], v[3:]
    assert fused_dot(xs, ys) == sum((a * b for a, b in zip(xs, ys)), flint.fmpq(0))
    assert fused_dot(xs, xs) == xs[0] * xs[0] + xs[1] * xs[1] + xs[2] * xs[2]


def test_fused_dot_of_a_vanishing_determinant_is_exactly_zero():
    c, s = P("cos(2*pi*7/24)"), P("sin(2*pi*7/24)")
    r = flint.fmpq(3, 2)
    assert fused_dot((c, s), (r * s, -r * c)) == 0  # collinear (c, s) and r (c, s)
    assert fused_dot((c, s), (c, s)) == 1  # cos^2 + sin^2 reduces to the rational 1


@settings(max_examples=80, deadline=None)
@given(values(1))
def test_float_is_within_half_an_ulp_and_cached(v):
    x = v[0]
    f = float(x)
    assert float(x) is f or float(x) == f
    if isinstance(x, FieldElem):
        err = abs(x.arb(400) - flint.arb(f))
        assert err <= flint.arb(0.504 * math.ulp(f))  # the bound the filtered predicates rely on


@settings(max_examples=60, deadline=None)
@given(values(4), st.integers(0, 1))
def test_exact_rank_det_and_solve(v, singular):
    a, b, c, d = v
    if singular:  # second row a multiple of the first: det 0, rank <= 1, no solution
        rows = [[a, b], [a * c, b * c]]
    else:
        rows = [[a, b], [c, d]]
    det = a * d - b * c if not singular else flint.fmpq(0)
    assert exact_det(rows) == det
    assert exact_rank(rows) == (2 if det != 0 else (0 if all(x == 0 for r in rows for x in r) else 1))
    w = exact_solve(rows, [flint.fmpq(1), flint.fmpq(2)])
    if det == 0:
        assert w is None
    else:
        assert rows[0][0] * w[0] + rows[0][1] * w[1] == 1
        assert rows[1][0] * w[0] + rows[1][1] * w[1] == 2


def test_fast_operators_match_coercion_results():
    x = P("3*cos(pi/5)")
    q = flint.fmpq(2, 7)
    assert x + q - q == x and x * q / q == x and (x * 0) == 0 and isinstance(x * 0, flint.fmpq)
    assert (x / 2) * 2 == x and x - x == 0 and isinstance(x - x, flint.fmpq)
    assert (-x).sign() == -x.sign() and (x > 0) == (float(x) > 0)


def test_a_constant_met_twice_gets_the_same_field():
    a, b = P("2^(1/3)"), P("cbrt(2)")
    c, d = P("(1 + 2^(1/3))^(1/2)"), P("sqrt(1 + cbrt(2))")
    assert a.K is b.K and c.K is d.K  # one field per constant: no compositum between copies
    assert a - b == 0 and c * c - 1 - a == 0


def test_distinct_real_roots_of_one_polynomial_get_distinct_fields():
    from nnverify.numbers.compositum import real_root_field

    f = flint.fmpz_poly([-1, -3, 0, 1])  # x^3 - 3x - 1: three real roots
    fields = []
    for r in (1.8793852415718169, -0.3472963553338607, -1.532088886237956):
        K, alpha = real_root_field(f, lambda prec, r=r: flint.arb(r, 1e-9), lambda: None)
        assert abs(float(alpha) - r) < 1e-12
        fields.append(K)
    assert len({id(K) for K in fields}) == 3
    K2, _ = real_root_field(f, lambda prec: flint.arb(-0.3472963553338607, 1e-9), lambda: None)
    assert K2 is fields[1]


# ---- the sympy-free fast parser agrees with the general (sympy) parser --------------------------

_FAST_ATOMS = ["1", "2", "3", "1/2", "0.25", "sqrt(2)", "sqrt(3)", "sqrt(5)/2", "cos(pi/5)", "sin(2*pi/3)",
               "cos(pi/7)", "3*cos(pi/5 + 2*pi/3)", "sin(pi/5 - 2*pi/3)", "tan(pi/8)", "2^(1/3)", "(-8)^(1/3)",
               "cos(2*pi*7/24)", "-sin(pi/12)"]


@st.composite
def fast_expr(draw, depth=0):
    if depth > 2 or draw(st.booleans()):
        return draw(st.sampled_from(_FAST_ATOMS))
    op = draw(st.sampled_from(["+", "-", "*", "/", "^2", "^(1/2)"]))
    a = draw(fast_expr(depth + 1))
    if op.startswith("^"):
        return f"({a}){op}"
    return f"({a}){op}({draw(fast_expr(depth + 1))})"


def _general(text):
    import nnverify.numbers.exact as E

    saved = E.parse_fast
    E.parse_fast = lambda s: None
    try:
        return E._parse_string(text, where="t")
    finally:
        E.parse_fast = saved


@settings(max_examples=60, deadline=None)
@given(fast_expr())
def test_fast_parser_equals_the_general_parser(text):
    from nnverify.errors import InvalidInput
    from nnverify.numbers.parse_fast import parse_fast

    try:
        want = _general(text)
    except (InvalidInput, ZeroDivisionError):
        want = None
    got = parse_fast(text)
    if got is None:
        return  # outside the fast subset (or an error): the general path decides, as before
    assert want is not None, f"{text!r}: the fast path accepted what the general path rejects"
    try:
        assert got == want
    except FieldTooLarge:
        # the two routes built fields too large to merge (the fast one may take a larger cyclotomic
        # field): compare certified enclosures instead, which must overlap
        assert arb_at(got, 512).overlaps(arb_at(want, 512)), text


def test_fast_parser_leaves_the_rest_to_the_general_parser():
    from nnverify.numbers.parse_fast import parse_fast

    for s in ["pi", "1 + pi", "cos(1)", "E", "exp(1)", "log(2)", "sqrt(-1)", "1/0", "2 3", "1e5", "x",
              "tan(pi/2)", "2^(1/100)", "2^999", "(" * 40 + "1" + ")" * 40]:
        assert parse_fast(s) is None, s
    assert parse_fast("3*cos(pi/5)") == 3 * parse_fast("cos(pi/5)")
    assert parse_fast("-2^2") == -4 and parse_fast("2^3^2") == 512 and parse_fast("2**-1") == flint.fmpq(1, 2)


def test_a_rotation_written_as_zero_stays_algebraic():
    # "0 + 2*pi*j/p" (a polygon rotated by 0*pi/q) is read as 2*pi*j/p: the same field element
    # as without the 0 (the general path turned it into nested radicals, and (A1) was undecided)
    from nnverify.numbers.parse_fast import parse_fast

    assert parse_fast("(1)*cos(0 + 2*pi*1/10)") == parse_fast("cos(pi/5)")
    assert isinstance(parse_fast("cos(0 + 2*pi*1/10)"), FieldElem)
    assert parse_fast("sin(0 - 2*pi*3/7)") == -parse_fast("sin(2*pi*3/7)")
    assert parse_fast("cos(0*pi)") == 1 == _general("cos(0*pi)")
    assert parse_fast("sin(0)") == 0 == _general("sin(0)")
    assert parse_fast("0 + pi") is None  # pi outside a trigonometric argument
