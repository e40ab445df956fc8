"""Multi-modular inverses in Q[x]/(f) (nnverify.numbers.modinv): equal to the Euclidean ones."""

from __future__ import annotations

import flint
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.numbers import modinv
from nnverify.numbers.field import cos_field
from nnverify.numbers.modinv import poly_inverse

# real cyclotomic fields of degree 2 .. 120 (below and above the multi-modular threshold)
MS = [5, 12, 35, 60, 77, 99, 154, 792]


def _xgcd_inverse(b, f):
    g, s, _ = b.xgcd(f)
    return s / g[0]


@st.composite
def elements(draw):
    K = cos_field(draw(st.sampled_from(MS)))
    n = K.degree
    terms = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(-10**6, 10**6), st.integers(1, 10**4)),
                          min_size=1, max_size=6))
    p = flint.fmpq_poly([0])
    for k, a, q in terms:
        p += flint.fmpq_poly([0] * k + [flint.fmpq(a, q)])
    power = draw(st.integers(1, 3))  # powers raise the heights of the element and its inverse
    e = K.element(p)
    if not isinstance(e, flint.fmpq):
        e = e ** power
    return K, e


@settings(max_examples=80, deadline=None)
@given(elements())
def test_modular_inverse_is_the_inverse(Ke):
    K, e = Ke
    if isinstance(e, flint.fmpq):
        return
    s = poly_inverse(e.p, K.modulus)
    assert (e.p * s) % K.modulus == 1
    assert s == _xgcd_inverse(e.p, K.modulus)
    assert s.degree() < K.degree


def test_high_heights_fall_back_to_the_euclidean_algorithm(monkeypatch):
    # with a budget of 2 primes (~124 bits) the reconstruction cannot verify: xgcd decides
    K = cos_field(99)
    x = K.gen()
    e = (x ** 7 + flint.fmpq(3, 7) * x ** 3 - 5) ** 9
    assert max(c.height_bits() for c in _xgcd_inverse(e.p, K.modulus).coeffs()) > 124
    monkeypatch.setattr(modinv, "_MAX_PRIMES", 2)
    assert poly_inverse(e.p, K.modulus) == _xgcd_inverse(e.p, K.modulus)


def test_rational_reconstruction():
    N = modinv._prime(0) * modinv._prime(1)
    B = 10**15
    for u, v in [(3, 7), (-123456789, 98765), (0, 1), (B, 1), (-1, B)]:
        a = u * pow(v, -1, N) % N
        assert modinv._ratrec(a, N, B) == (u, v)


@pytest.mark.parametrize("M", [99, 792])
def test_field_division_uses_exact_inverses(M):
    K = cos_field(M)
    x = K.gen()
    a = x ** 5 - flint.fmpq(2, 3) * x + 1
    b = (a * a + x) / a
    assert b * a == a * a + x
    assert (1 / a) * a == 1
