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

__all__ = ["Imprecise", "apply_node", "arb_eval", "enclosure"]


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

    if e.is_Rational or e is sp.pi or e is sp.E or not e.args:
        return apply_node(e, [])
    if hasattr(e, "_nnv_arb"):
        return e._nnv_arb(flint.ctx.prec)
    return apply_node(e, [_ev(a) for a in e.args])


def apply_node(e: Any, vals: list) -> flint.arb:
    """The ball of node ``e`` from the balls ``vals`` of its arguments (current precision)."""
    import sympy as sp

    A = flint.arb
    if e.is_Rational:
        return A(flint.fmpq(int(e.p), int(e.q)))
    if e is sp.pi:
        return A.pi()
    if e is sp.E:
        return A.const_e()
    if not e.args:
        raise Imprecise(f"no ball evaluation for {e}")
    if isinstance(e, sp.Add):
        acc = A(0)
        for v in vals:
            acc += v
        return _chk(acc)
    if isinstance(e, sp.Mul):
        acc = A(1)
        for v in vals:
            acc *= v
        return _chk(acc)
    if isinstance(e, sp.Pow):
        return _pow(e, vals[0], vals[1])
    f = type(e)
    table = _fn_table()
    x = vals[0]
    if f in table:
        return _chk(table[f](x))
    if f is sp.log:
        if not x > 0:
            raise Imprecise("log of a ball that is not positive")
        return _chk(x.log())
    if f in (sp.asin, sp.acos):
        if not (x > -1 and x < 1):
            raise Imprecise("asin/acos at the end of its domain")
        return _chk(x.asin() if f is sp.asin else x.acos())
    if f is sp.atan2:
        return _chk(A.atan2(vals[0], vals[1]))
    if f is sp.Abs:
        return _chk(abs(x))
    if f in (sp.Min, sp.Max):
        out = vals[0]
        for v in vals[1:]:
            out = out.min(v) if f is sp.Min else out.max(v)
        return out
    if f in (sp.floor, sp.ceiling):
        return _chk(x.floor() if f is sp.floor else x.ceil())
    raise Imprecise(f"no ball evaluation for {f.__name__}")


def _pow(e: Any, v: flint.arb, xv: flint.arb) -> flint.arb:
    x = e.args[1]
    if x.is_Integer:
        n = int(x)
        if n < 0:
            if v.contains(0):
                raise Imprecise("inverse of a ball containing 0")
            return _chk((1 / v) ** (-n))
        return _chk(v**n)
    if x.is_Rational:
        p, q = int(x.p), int(x.q)
        if v > 0:
            r = v.root(q)
        elif v < 0 and q % 2 == 1:
            r = -((-v).root(q))
        elif p > 0 and v.contains(0):
            r = flint.arb(0, abs(v).upper().root(q))  # |b^(1/q)| <= |b|_max^(1/q)
        else:
            raise Imprecise("fractional power of a ball that is not positive")
        if p < 0:
            if r.contains(0):
                raise Imprecise("inverse of a ball containing 0")
            return _chk(1 / (r ** (-p)))
        return _chk(r**p)
    if not v > 0:
        raise Imprecise("real power of a ball that is not positive")
    return _chk((v.log() * xv).exp())


def enclosure(x: Any, prec: int = 128) -> tuple[float, float]:
    """(lower, upper) floats rounded outwards from a ball containing ``x`` (for reports)."""
    import math

    v = x
    lo, hi = float(v.lower()), float(v.upper())
    return (math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf))
