"""Tests of nnverify.numbers.exact: exact number semantics of SPEC section 1."""

from __future__ import annotations

from nnverify.numbers.field import FieldElem
from nnverify.numbers.trans import TransReal
import math
from fractions import Fraction

import flint
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from nnverify import InvalidInput
from nnverify.geometry.actionset import loads_json
from nnverify.numbers.exact import (
    JsonDecimal,
    fmpq_from_float,
    is_rational,
    parse_coordinate,
    to_float,
    to_fmpq,
    to_sympy,
)

W = "test.json: actions[0][0]"


def P(v):
    return parse_coordinate(v, where=W)


@pytest.mark.parametrize("text,expected", [
    ("0.1", flint.fmpq(1, 10)),
    ("1e-9", flint.fmpq(1, 10**9)),
    ("-2.5E+3", flint.fmpq(-2500)),
    ("0.30000000000000004", flint.fmpq(30000000000000004, 10**17)),
    ("1e70", flint.fmpq(10**70)),
    ("-0", flint.fmpq(0)),
    ("123456789012345678901234567890", flint.fmpq(123456789012345678901234567890)),
])
def test_json_numbers_are_exact_decimals(text, expected):
    assert P(JsonDecimal(text)) == expected
    # and through the JSON reader
    (v,) = loads_json(f"[{text}]", where="x")
    assert isinstance(v, JsonDecimal) and P(v) == expected


@pytest.mark.parametrize("text,expected", [
    ("1/3", flint.fmpq(1, 3)),
    (" 2^3 ", flint.fmpq(8)),
    ("sqrt(4)", flint.fmpq(2)),
    ("cos(2*pi/3)", flint.fmpq(-1, 2)),
    ("0.1", flint.fmpq(1, 10)),
    ("Rational(3, 7)", flint.fmpq(3, 7)),
    ("-1/2 + 3/4", flint.fmpq(1, 4)),
    ("log(E)", flint.fmpq(1)),
])
def test_rational_strings_become_fmpq(text, expected):
    v = P(text)
    assert isinstance(v, flint.fmpq) and v == expected


@pytest.mark.parametrize("text,value", [
    ("sqrt(3)/2", math.sqrt(3) / 2),
    ("cos(2*pi/5)", math.cos(2 * math.pi / 5)),
    ("pi", math.pi),
    ("E", math.e),
    ("exp(1) - 2", math.e - 2),
    ("sqrt(2) + sqrt(3)", math.sqrt(2) + math.sqrt(3)),
    ("atan2(1, 1)", math.pi / 4),
])
def test_algebraic_and_transcendental_strings(text, value):
    v = P(text)
    assert not is_rational(v) and isinstance(v, (FieldElem, TransReal))
    assert to_float(v) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("bad,needle", [
    (True, "boolean"), (False, "boolean"), (None, "null"),
    (float("nan"), "finite"), (float("inf"), "finite"),
    ("nan", "finite"), ("-inf", "finite"), ("oo", "finite"), ("zoo", "finite"), ("Infinity", "finite"),
    ("", "empty"), ("   ", "empty"),
    ("1/", "cannot parse"), ("((1)", "cannot parse"), ("1 2", "cannot parse"),
    ("x", "not a real constant"), ("foo(1)", "unknown name"),
    ("__import__('os')", "unexpected characters"), ("1; 2", "unexpected characters"),
    ("sqrt(-1)", "not real"), ("log(-1)", "not real"), ("1/0", "finite"), ("0/0", "finite"),
    ([1], "list"), ({"a": 1}, "object"), (b"1", "not a number"), (1j, "not a number"),
])
def test_bad_coordinates(bad, needle):
    with pytest.raises(InvalidInput) as exc:
        P(bad)
    msg = str(exc.value)
    assert msg.startswith(W) and needle in msg


def test_ints_floats_fmpq_sympy_pass_through():
    assert P(7) == 7 and isinstance(P(7), flint.fmpq)
    assert P(0.1) == fmpq_from_float(0.1) != flint.fmpq(1, 10)  # a Python float is its binary value
    assert P(flint.fmpq(2, 3)) == flint.fmpq(2, 3)
    assert P(sp.Rational(5, 4)) == flint.fmpq(5, 4)
    assert P(sp.sqrt(2)) == sp.sqrt(2)
    with pytest.raises(InvalidInput):
        P(sp.I)
    with pytest.raises(InvalidInput):
        P(sp.Symbol("y"))


@given(st.fractions(min_value=-10**30, max_value=10**30, max_denominator=10**6))
def test_fraction_strings_roundtrip(x):
    assert P(f"{x.numerator}/{x.denominator}") == flint.fmpq(x.numerator, x.denominator)


@given(st.decimals(min_value=-10**30, max_value=10**30, allow_nan=False, allow_infinity=False, places=12))
def test_decimal_literals_exact(d):
    fr = Fraction(d)
    assert P(JsonDecimal(str(d))) == flint.fmpq(fr.numerator, fr.denominator)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_fmpq_from_float_is_exact(x):
    q = fmpq_from_float(x)
    assert Fraction(int(q.p), int(q.q)) == Fraction(x)
    assert to_float(q) == x


def test_conversions():
    assert to_fmpq(Fraction(3, 4)) == flint.fmpq(3, 4)
    assert to_fmpq(sp.Rational(-1, 3)) == flint.fmpq(-1, 3)
    assert to_fmpq(2) == 2
    with pytest.raises(InvalidInput):
        to_fmpq(sp.sqrt(2))
    with pytest.raises(InvalidInput):
        to_fmpq(True)
    assert to_sympy(flint.fmpq(1, 3)) == sp.Rational(1, 3)
    assert to_sympy(0.5) == sp.Rational(1, 2)
    assert to_float(sp.sqrt(2)) == pytest.approx(math.sqrt(2), rel=1e-16)
    assert is_rational(Fraction(1, 2)) and is_rational(3) and not is_rational(True) and not is_rational(0.5)
    assert np.isclose(to_float(flint.fmpq(10**400 + 1, 10**400)), 1.0)


def test_loads_json_rejects_constants_and_keeps_text():
    with pytest.raises(InvalidInput, match="NaN"):
        loads_json("[NaN]", where="f.json")
    with pytest.raises(InvalidInput, match="f.json: not valid JSON"):
        loads_json("[1,", where="f.json")
    v = loads_json('{"a": [0.10, 2]}', where="f.json")
    assert v["a"][0] == "0.10" and isinstance(v["a"][1], JsonDecimal)
    with pytest.raises(InvalidInput, match="nested too deeply"):
        loads_json("[" * 100000 + "]" * 100000, where="f.json")


@pytest.mark.parametrize("text", ["1e400", "-1e400", "1e-400", "2e-310", "1e78", "1e-78"])
def test_magnitudes_outside_float_guides_are_rejected(text):
    from nnverify.numbers.exact import JsonDecimal, parse_coordinate

    with pytest.raises(InvalidInput, match=r"f\.json: actions\[1\]\[0\].*magnitude"):
        parse_coordinate(JsonDecimal(text), where="f.json: actions[1][0]")


@pytest.mark.parametrize("text, expected", [("1e5", flint.fmpq(100000)), ("2.5E-1", flint.fmpq(1, 4)),
                                            (".5e1", flint.fmpq(5))])
def test_scientific_strings_are_exact(text, expected):
    from nnverify.numbers.exact import parse_coordinate

    assert parse_coordinate(text, where="w") == expected
