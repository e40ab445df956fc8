"""Field constructions for :mod:`nnverify.numbers.field`: compositum and simple extensions.

* :func:`compositum` (K1, K2) -> (L, theta1 in L, theta2 in L): a primitive element
  gamma = theta2 + t theta1 of K1 K2 (t = 1, -1, 2, ...).  The minimal polynomial of gamma is
  the irreducible factor of R(x) = Res_y(f1(y), f2(x - t y)) that vanishes at gamma (selected by
  ball evaluation: distinct irreducible factors have no common root, so all but one exclude 0 at
  a fine enough ball).  theta1 is the common root of f1(y) and f2(gamma - t y) in L[y]; when
  their gcd over L is linear, gamma is primitive and theta1 = -g0/g1 (checked exactly:
  f1(theta1) = 0 and f2(theta2) = 0 in L).
* :func:`real_root_field` builds Q(alpha) for a real root alpha of an integer polynomial, the
  factor selected by an enclosure of alpha.
"""

from __future__ import annotations

from typing import Any, Callable

import flint

from nnverify.numbers import field as F

__all__ = ["compositum", "real_root_field", "select_factor"]

_PREC_MAX = 1 << 16


def select_factor(poly: flint.fmpz_poly, enclose: Callable[[int], flint.arb]) -> flint.fmpz_poly:
    """The irreducible factor of ``poly`` that vanishes at the number enclosed by ``enclose``."""
    _, facs = poly.factor()
    cands = [f for f, _ in facs if f.degree() >= 1]
    prec = 64
    while len(cands) > 1:
        old = flint.ctx.prec
        flint.ctx.prec = prec
        try:
            z = enclose(prec)
            cands = [f for f in cands if flint.arb_poly([int(c) for c in f.coeffs()])(z).contains(0)]
        finally:
            flint.ctx.prec = old
        prec *= 2
        if prec > _PREC_MAX:
            raise ArithmeticError("cannot isolate the root (enclosure too wide)")
    if not cands:
        raise ArithmeticError("no factor vanishes at the enclosed number")
    return cands[0]


def real_root_field(poly: flint.fmpz_poly, enclose: Callable[[int], flint.arb], sym: Callable[[], Any]):
    """(K or None, alpha): the field Q(alpha) and alpha in it (a rational when deg 1)."""
    h = select_factor(poly, enclose)
    if h.degree() == 1:
        c = h.coeffs()
        return None, flint.fmpq(-int(c[0]), int(c[1]))
    K = F.GenField(flint.fmpq_poly([int(c) for c in h.coeffs()]), enclose, sym)
    return K, K.gen()


def _to_zpoly(p: flint.fmpq_poly) -> list[int]:
    return [int(c) for c in p.numer().coeffs()]


def _poly_gcd(a: list, b: list) -> list:
    """gcd over a field of two coefficient lists (constant term first), made monic."""

    def trim(p):
        while p and p[-1] == 0:
            p.pop()
        return p

    a, b = trim(list(a)), trim(list(b))
    while b:
        # a mod b
        inv = 1 / b[-1]
        while len(a) >= len(b):
            q = a[-1] * inv
            shift = len(a) - len(b)
            for i, c in enumerate(b):
                a[shift + i] = a[shift + i] - q * c
            a.pop()
            trim(a)
        a, b = b, a
    inv = 1 / a[-1]
    return [c * inv for c in a]


def _eval_poly(coeffs: list, x: Any, zero: Any = None) -> Any:
    acc: Any = flint.fmpq(0) if zero is None else zero
    for c in reversed(coeffs):
        acc = acc * x + c
    return acc


def compositum(K1: F.NumberField, K2: F.NumberField):
    """(L, theta1, theta2) with L = K1 K2 and theta_i the images of the generators in L."""
    ctx = flint.fmpz_mpoly_ctx.get(("x", "y"))
    x, y = ctx.gens()
    f1 = _to_zpoly(K1.modulus)
    f2 = _to_zpoly(K2.modulus)
    zero = ctx.from_dict({(0, 0): 0})
    F1 = _eval_poly(f1, y, zero)
    for t in (1, -1, 2, -2, 3, -3, 5, 7, 11, 13):
        F2 = _eval_poly(f2, x - t * y, zero)
        R = F1.resultant(F2, "y")
        d = R.to_dict()
        deg = max(k[0] for k in d)
        Rp = flint.fmpz_poly([int(d.get((i, 0), 0)) for i in range(deg + 1)])

        def enclose(prec, t=t):
            return K2.theta(prec) + t * K1.theta(prec)

        def sym(t=t):
            return K2.theta_sympy() + t * K1.theta_sympy()

        L, gamma = real_root_field(Rp, enclose, sym)
        if L is None:  # pragma: no cover - impossible: deg >= 2 fields
            continue
        # f1(Y) and f2(gamma - t Y) over L
        A = [flint.fmpq(c) for c in f1]
        # expand f2(gamma - t Y) as a polynomial in Y with L coefficients
        B: list = [flint.fmpq(0)]
        lin = [gamma, flint.fmpq(-t)]
        for c in reversed(f2):
            B = _pmul(B, lin)
            B[0] = B[0] + c
        g = _poly_gcd(A, B)
        if len(g) != 2:
            continue
        th1 = -g[0]
        th2 = gamma - t * th1
        if _eval_poly(list(K1.modulus.coeffs()), th1) != 0 or _eval_poly(list(K2.modulus.coeffs()), th2) != 0:
            continue  # pragma: no cover - defensive
        return L, th1, th2
    raise ArithmeticError("no primitive element found for the compositum")


def _pmul(a: list, b: list) -> list:
    out: list = [flint.fmpq(0)] * (len(a) + len(b) - 1)
    for i, u in enumerate(a):
        for j, v in enumerate(b):
            out[i + j] = out[i + j] + u * v
    return out


F._compositum.append(compositum)
