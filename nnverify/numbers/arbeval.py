"""Certified ball evaluation (python-flint ``arb``) of real sympy constants.

:func:`arb_eval` returns a ball that contains the exact value of a real constant sympy
expression (built from rationals, pi, E, +, *, powers and the elementary functions that the
parser admits), or raises :class:`Imprecise` when the working precision is too low to evaluate
it (e.g. ``sqrt`` of a ball that still contains negative numbers).  Every operation is ball
arithmetic, so the result is an enclosure by construction — never a rounded guess.
"""

from __future__ import annotations

from typing import Any

import flint

__all__ = ["Imprecise", "arb_eval", "enclosure"]


class Imprecise(ArithmeticError):
    """The ball evaluation at this precision is not meaningful (retry with more bits)."""


def _fn_table():
    import sympy as sp

    A = flint.arb
    return {
        sp.exp: A.exp, sp.sin: A.sin, sp.cos: A.cos, sp.tan: A.tan, sp.sinh: A.sinh,
        sp.cosh: A.cosh, sp.tanh: A.tanh, sp.atan: A.atan, sp.asinh: A.asinh,
    }


def _chk(v: flint.arb) -> flint.arb:
    if not v.is_finite():
        raise Imprecise("non-finite ball")
    return v


def arb_eval(e: Any, prec: int) -> flint.arb:
    """A ball containing the real constant ``e``, at ``prec`` bits of working precision."""
    old = flint.ctx.prec
    flint.ctx.prec = prec
    try:
        return _ev(e)
    finally:
        flint.ctx.prec = old


def _ev(e: Any) -> flint.arb:
    import sympy as sp

    A = flint.arb
    if e.is_Rational:
        return A(flint.fmpq(int(e.p), int(e.q)))
    if e is sp.pi:
        return A.pi()
    if e is sp.E:
        return A.const_e()
    if isinstance(e, sp.Add):
        acc = A(0)
        for a in e.args:
            acc += _ev(a)
        return _chk(acc)
    if isinstance(e, sp.Mul):
        acc = A(1)
        for a in e.args:
            acc *= _ev(a)
        return _chk(acc)
    if isinstance(e, sp.Pow):
        return _pow(e)
    if hasattr(e, "_nnv_arb"):
        return e._nnv_arb(flint.ctx.prec)
    f = type(e)
    table = _fn_table()
    if f in table:
        return _chk(table[f](_ev(e.args[0])))
    if f is sp.log:
        x = _ev(e.args[0])
        if not x > 0:
            raise Imprecise("log of a ball that is not positive")
        return _chk(x.log())
    if f in (sp.asin, sp.acos):
        x = _ev(e.args[0])
        if not (x > -1 and x < 1):
            if x.contains(1) or x.contains(-1):
                raise Imprecise("asin/acos at the end of its domain")
        return _chk(x.asin() if f is sp.asin else x.acos())
    if f is sp.atan2:
        return _chk(A.atan2(_ev(e.args[0]), _ev(e.args[1])))
    if f is sp.Abs:
        return _chk(abs(_ev(e.args[0])))
    if f in (sp.Min, sp.Max):
        vals = [_ev(a) for a in e.args]
        out = vals[0]
        for v in vals[1:]:
            out = out.min(v) if f is sp.Min else out.max(v)
        return out
    if f in (sp.floor, sp.ceiling):
        x = _ev(e.args[0])
        return _chk(x.floor() if f is sp.floor else x.ceil())
    raise Imprecise(f"no ball evaluation for {f.__name__}")


def _pow(e: Any) -> flint.arb:
    b, x = e.args
    if x.is_Integer:
        n = int(x)
        v = _ev(b)
        if n < 0:
            if v.contains(0):
                raise Imprecise("inverse of a ball containing 0")
            return _chk((1 / v) ** (-n))
        return _chk(v**n)
    if x.is_Rational:
        p, q = int(x.p), int(x.q)
        v = _ev(b)
        if v > 0:
            return _chk(v.root(q) ** p if p > 0 else 1 / (v.root(q) ** (-p)))
        if v < 0 and q % 2 == 1:
            r = -((-v).root(q))
            return _chk(r**p if p > 0 else 1 / (r ** (-p)))
        if q % 2 == 1 or (v.contains(0) and p > 0):
            # the ball touches 0: |b|^(p/q) <= |b|_max^(p/q)
            if p > 0:
                m = abs(v).upper()
                return flint.arb(0, m.root(q) ** p) if q % 2 == 1 else flint.arb(0, m.root(q) ** p)
        raise Imprecise("fractional power of a ball that is not positive")
    v = _ev(b)
    if not v > 0:
        raise Imprecise("real power of a ball that is not positive")
    return _chk((v.log() * _ev(x)).exp())


def enclosure(x: Any, prec: int = 128) -> tuple[float, float]:
    """(lower, upper) floats rounded outwards from a ball containing ``x`` (for reports)."""
    import math

    v = x if isinstance(x, flint.arb) else x
    lo, hi = float(v.lower()), float(v.upper())
    return (math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf))
