"""Deferred closed forms sqrt(r) (nnverify.numbers.surd): the same sympy expression, the same text."""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass, replace

import flint
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.numbers.surd import Deferred, DeferredField, exact_text, raw_field, sqrt_text

# numerators / denominators mixing small primes, squares, primes just below / above 2^15 and 2^30,
# and products of two large primes (where the trial division cannot decide and sympy is asked)
_SPECIAL = [1, 2, 3, 4, 12, 32749, 32771, 1073741789, 1073741827, 32771 * 1073741827, 32771 ** 2, 1073741827 ** 2]
_ints = st.one_of(st.integers(1, 10 ** 6), st.integers(1, 2 ** 80), st.sampled_from(_SPECIAL),
                  st.builds(lambda a, b: a * b * b, st.integers(1, 10 ** 4), st.integers(1, 10 ** 5)))


@settings(max_examples=400, deadline=None)
@given(_ints, _ints)
def test_sqrt_text_is_sympys_text(p, q):
    r = flint.fmpq(p, q)
    t = sqrt_text(r)
    root = sp.sqrt(sp.Rational(p, q))
    if t is not None:
        assert t == str(root)
    # the margin form 1 / sqrt(r), rationalised as the (A1) code did
    for kind, expect in [("sqrt", root), ("inv_sqrt", sp.radsimp(1 / root) if root.is_Pow and root.base.is_Rational else 1 / root)]:
        d = Deferred(kind, r)
        assert d.sympy() == expect and d.text() == str(expect)
        assert d.square() == (r if kind == "sqrt" else 1 / r)
        assert math.isclose(d.to_float(), float(expect), rel_tol=1e-14)


def test_sqrt_text_closed_cases():
    assert sqrt_text(flint.fmpq(4, 3)) == "2*sqrt(3)/3"
    assert sqrt_text(flint.fmpq(9, 4)) == "3/2"
    assert sqrt_text(0) == "0"
    assert sqrt_text(12) == "2*sqrt(3)"
    assert sqrt_text(32771 ** 2) is None and sqrt_text(32771 * 1073741827) is None  # cofactors beyond 2^30
    assert sqrt_text(-1) is None
    assert Deferred("sqrt", 0).sympy() == sp.Integer(0) and Deferred("sqrt", 0).text() == "0"


@dataclass(frozen=True)
class _R:
    a: int
    x: object = DeferredField()
    b: int = 0


def test_deferred_field_builds_once_and_compares():
    r = _R(1, Deferred("sqrt", flint.fmpq(1, 2)), 2)
    assert isinstance(raw_field(r, "x"), Deferred)
    assert exact_text(r, "x") == "sqrt(2)/2" and isinstance(raw_field(r, "x"), Deferred)  # text: not built
    assert r.x == sp.sqrt(2) / 2 and not isinstance(raw_field(r, "x"), Deferred)  # built on access, cached
    assert r == _R(1, sp.sqrt(2) / 2, 2) and replace(r, b=3).x == r.x
    assert pickle.loads(pickle.dumps(_R(1, Deferred("inv_sqrt", 3)))).x == sp.sqrt(3) / 3
    assert exact_text(_R(1, None), "x") is None and exact_text(_R(1, flint.fmpq(1, 3)), "x") == "1/3"
    with pytest.raises(TypeError):
        _R(1)  # the field has no default
