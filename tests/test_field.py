"""The exact real number field type (nnverify.numbers.field) and the parser limits."""

from __future__ import annotations

import json

import flint
import mpmath
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput, Undecided
from nnverify.geometry.actionset import load_action_set, parse_action_set
from nnverify.numbers.convert import from_sympy
from nnverify.numbers.exact import JsonDecimal, parse_coordinate
from nnverify.numbers.field import FieldElem
from nnverify.numbers.sign import exact_sign
from nnverify.numbers.trans import TransReal

ATOMS = ["sqrt(2)", "sqrt(3)", "sqrt(5)", "sin(2*pi/5)", "cos(pi/12)", "1/3"]  # fields of degree <= 16


def P(s):
    return parse_coordinate(s, where="t")


@st.composite
def elems(draw):
    a = P(draw(st.sampled_from(ATOMS)))
    b = P(draw(st.sampled_from(ATOMS)))
    p, q, r = (flint.fmpq(draw(st.integers(-9, 9)), draw(st.integers(1, 5))) for _ in range(3))
    return p * a + q * b + r * a * b, sp.sympify(0)


def _val(x, digits=60):
    return x.arb(400) if isinstance(x, (FieldElem, TransReal)) else flint.arb(x)


@settings(max_examples=60, deadline=None)
@given(elems(), elems(), elems())
def test_field_axioms(a, b, c):
    a, b, c = a[0], b[0], c[0]
    assert (a + b) + c == a + (b + c)
    assert a * (b + c) == a * b + a * c
    assert (a * b) * c == a * (b * c)
    assert a - a == 0
    if a != 0:
        assert (b / a) * a == b
    # sign agrees with a 400-bit certified evaluation whenever that evaluation decides
    for x in (a, b, a * b - c):
        v = _val(x)
        s = exact_sign(x)
        if v > 0:
            assert s == 1
        elif v < 0:
            assert s == -1


def test_zero_is_exact_for_identities():
    s2, s3, s5 = P("sqrt(2)"), P("sqrt(3)"), P("sqrt(5)")
    assert (s2 + s3) ** 2 - 5 - 2 * s2 * s3 == 0
    assert P("cos(pi/5)") - (1 + s5) / 4 == 0
    assert P("sin(pi/7)") ** 2 + P("cos(pi/7)") ** 2 == 1
    assert P("cbrt(2)") ** 3 == 2
    assert P("sqrt(1+sqrt(2))") ** 2 - s2 == 1


def test_numbers_agreeing_to_50_digits_are_separated():
    # (sqrt(a) - sqrt(b))^k is tiny but non-zero: x = (sqrt(10001) - 100)^30 ~ 1e-129 * ...
    r = P("sqrt(10001)")
    d = (r - 100) ** 12  # about (1/200)^12 ~ 2e-28; squared: agrees with 0 to > 50 digits
    tiny = d * d
    assert tiny != 0 and exact_sign(tiny) == 1
    assert exact_sign(-tiny) == -1
    # two different algebraic numbers equal to 50 digits: u and u + tiny
    u = P("sqrt(2)")
    w = u + tiny
    assert w != u and exact_sign(w - u) == 1
    # a 40-digit evaluation cannot tell them apart (it would call the difference 0)
    diff40 = sp.N(sp.sympify(str(w.to_sympy())) - sp.sqrt(2), 40)
    assert abs(diff40) < sp.Float("1e-38")
    # a polynomial with a very close root pair: x^2 - 2(10^30+1)/10^30 x + ... roots differ by ~1e-30
    eps = flint.fmpq(1, 10**60)
    a = 1 + P("sqrt(2)") * eps
    b = 1 + P("sqrt(3)") * eps * flint.fmpq(577, 706)  # 577/706 sqrt(3) - sqrt(2) ~ 1e-7 ... non-zero
    assert exact_sign(b - a) == (1 if float(flint.fmpq(577, 706)) * 3**0.5 > 2**0.5 else -1)


def test_transcendental_lindemann_weierstrass_zero():
    x = from_sympy(sp.sympify("sin(1/2)**2 + cos(1/2)**2 - 1"))
    assert exact_sign(x) == 0
    y = from_sympy(sp.sympify("sin(1) - 2*sin(1/2)*cos(1/2)"))
    assert exact_sign(y) == 0
    z = from_sympy(sp.sympify("sin(1/3)"))
    assert exact_sign(z) == 1


def test_lindemann_zero_test_with_huge_rational_arguments_is_sparse():
    # cos(10^400) puts z^(10^400) into the reduction; a dense polynomial of that degree exhausted
    # memory (found by the fuzz benchmark on a 3-D set). The sparse collection decides it exactly.
    x = from_sympy(sp.sympify("cos(10^400)**2 + sin(10^400)**2 - 1"))
    assert exact_sign(x) == 0
    y = from_sympy(sp.sympify("2*cos(10^400)**2 - 1 - cos(2*10^400)"))
    assert exact_sign(y) == 0
    w = from_sympy(sp.sympify("(3*sqrt(3)/2 - cos(10^400)) - (1 + sqrt(2 + sqrt(3)))"))
    with mpmath.workdps(500):  # 10^400 mod 2 pi needs ~400 digits
        ref = 3 * mpmath.sqrt(3) / 2 - mpmath.cos(mpmath.mpf(10) ** 400) - 1 - mpmath.sqrt(2 + mpmath.sqrt(3))
    assert exact_sign(w) == (1 if ref > 0 else -1)


def test_undecided_transcendental_tie():
    # pi E - E pi and log 6 - log 2 - log 3 are identities of the polynomial form (logs of a rational
    # are written through the logs of its primes): exactly 0
    x = TransReal(sp.pi * sp.E - sp.E * sp.pi + sp.Rational(0))
    assert exact_sign(x) == 0
    t = TransReal(sp.log(2) * sp.log(3) - sp.log(3) * sp.log(2) + (sp.log(6) - sp.log(2) - sp.log(3)))
    assert exact_sign(t) == 0
    # Machin-type identity atan(1/2) + atan(1/3) = pi/4: true, but no theorem of nnverify proves it
    u = TransReal(sp.atan(sp.Rational(1, 2)) + sp.atan(sp.Rational(1, 3)) - sp.pi / 4)
    with pytest.raises(Undecided) as exc:
        exact_sign(u)
    assert exc.value.enclosures and exc.value.enclosures[0]["lower"] <= 0 <= exc.value.enclosures[0]["upper"]


HOSTILE = [JsonDecimal("1e999999999"), "9^9^9", "2^(2^30)", "exp(exp(exp(100)))", "1/3^(10^7)",
           "exp(-10^10)", JsonDecimal("7" * 4400), "7" * 4400, "-" * 100000 + "1", "+".join(["1"] * 200000)]


@pytest.mark.parametrize("value", HOSTILE, ids=[str(v)[:20] for v in HOSTILE])
def test_hostile_inputs_are_rejected_with_a_short_message(value, tmp_path):
    lit = str(value) if isinstance(value, JsonDecimal) else json.dumps(value)
    f = tmp_path / "hostile.json"
    f.write_text('{"actions": [[0, 0], [' + lit + ', 1]]}')
    with pytest.raises(InvalidInput) as exc:
        load_action_set(str(f))
    msg = str(exc.value)
    assert len(msg) <= 300 and "hostile.json" in msg and "actions[1][0]" in msg
    assert "limit" in msg or "magnitude" in msg or "cannot parse" in msg


@pytest.mark.parametrize("text", ["cos(10^400)", "sin(1/2)", "sinh(1)", "log(2)"])
def test_transcendental_inputs_are_accepted(text):
    v = P(text)
    assert isinstance(v, TransReal) and exact_sign(v) != 0


def test_paper_style_strings_are_field_elements():
    for s in ["(1/7)*sin(2*pi/3 - pi/5)", "sqrt(3)/2", "cos(2*pi/5)", "3*cos(pi/7 + 2*pi/3)"]:
        v = P(s)
        assert isinstance(v, FieldElem)
        assert abs(float(v) - float(sp.N(sp.sympify(s), 30))) < 1e-15


def test_floor_division_of_huge_powers_is_rejected_before_evaluation():
    """sympy evaluates // eagerly even with evaluate=False: 9^9^9//9^9^9 would compute 9^(9^9)."""
    from nnverify.errors import InvalidInput
    from nnverify.numbers.exact import parse_coordinate

    with pytest.raises(InvalidInput, match="//"):
        parse_coordinate("9^9^9//9^9^9", where="t")


def test_same_field_from_two_routes_is_merged_exactly():
    # the fast parser and the sympy route build Q(2^(1/3), sqrt 2, sqrt 3) (degree 12) with different
    # primitive elements; combining them needs the proven subfield embedding, not a degree-144 compositum
    import nnverify.numbers.exact as E

    text = "(((1)+(2^(1/3)))+((sqrt(2))+(sqrt(3))))^2"
    fast = P(text)
    saved = E.parse_fast
    E.parse_fast = lambda s: None
    try:
        general = E._parse_string(text, where="t")
    finally:
        E.parse_fast = saved
    assert isinstance(fast, FieldElem) and isinstance(general, FieldElem) and fast.K is not general.K
    assert exact_sign(fast - general) == 0 and fast == general
    assert exact_sign(fast - general + P("sqrt(2)") * flint.fmpq(1, 10**60)) == 1


def test_subfield_image_is_proven_or_refused():
    from nnverify.numbers.compositum import subfield_image

    big = P("2^(1/3) + sqrt(2) + sqrt(3)").K
    assert big.degree == 12
    s2 = P("sqrt(2)")
    img = subfield_image(big, s2.K)
    assert img is not None and exact_sign(img * img - 2) == 0 and float(img) > 0
    assert subfield_image(big, P("sqrt(5)").K) is None  # sqrt 5 is not in the field


def test_regular_11_gon_of_radius_sqrt2_rotated_by_8pi_9_is_decided_exactly():
    # Q(zeta_792)^+ (degree 120): refused before as a 'too large' compositum, hence undecided (exit 3)
    pts = [[0, 0]] + [[f"sqrt(2)*cos(8*pi/9 + 2*pi*{j}/11)", f"sqrt(2)*sin(8*pi/9 + 2*pi*{j}/11)"] for j in range(11)]
    from nnverify.geometry.assumption import check_a1

    U = parse_action_set(pts, where="t")
    res = check_a1(U, exact=True)
    assert res.holds


def test_regular_7_gon_of_radius_sqrt2_rotated_by_pi_13_stays_in_the_cyclotomic_field():
    # Q(zeta_728)^+ (degree 144 > the former cyclotomic limit 128): was unified as enclosures
    # (TransReal, ~25 s); now exact field elements, and (A1) and delta are decided exactly
    from nnverify.geometry.assumption import check_a1
    from nnverify.geometry.voronoi import delta

    pts = [[0, 0]] + [[f"(sqrt(2))*cos(1*pi/13 + 2*pi*{j}/7)", f"(sqrt(2))*sin(1*pi/13 + 2*pi*{j}/7)"]
                      for j in range(7)]
    U = parse_action_set(pts, where="t")
    assert all(isinstance(c, FieldElem) and c.K.degree == 144 for r in U.exact_points[1:] for c in r)
    assert check_a1(U, exact=True).holds
    d = delta(U, exact=True)
    # V_U(0) of a regular p-gon of circumradius r around 0: a regular p-gon of inradius r / 2, so
    # delta = r / (2 cos(pi / p))
    want = mpmath.sqrt(2) / 2 / mpmath.cos(mpmath.pi / 7)
    assert abs(float(d.value) - float(want)) < 1e-12


def test_sines_of_degree_120_are_field_elements_and_a_vertex_at_0_is_decided():
    # sin(pi/13 + 2 pi j/11) = cos(2 pi (1/4 - 1/26 - j/11)) lies in Q(zeta_572)^+, degree 120: a
    # field element (it was an enclosure, and (A1) with 0 on the hull's boundary was undecided)
    from nnverify.geometry.assumption import check_a1

    r = "sqrt(3)/2"
    pts = [[0, 0]] + [[f"({r})*cos(pi/13 + 2*pi*{j}/11) - ({r})*cos(pi/13)",
                       f"({r})*sin(pi/13 + 2*pi*{j}/11) - ({r})*sin(pi/13)"] for j in range(1, 11)]
    U = parse_action_set(pts, where="t")
    assert all(isinstance(c, FieldElem) for row in U.exact_points[1:] for c in row)
    res = check_a1(U, exact=True)
    assert not res.holds  # 0 is a vertex of conv(U)
    c = res.separating_direction_exact
    assert all(exact_sign(c[0] * u[0] + c[1] * u[1]) <= 0 for u in U.exact_points)
