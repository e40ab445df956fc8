"""From a parsed sympy tree to the polynomial form of :mod:`nnverify.numbers.trans`.

Algebraic subtrees become field elements (:mod:`nnverify.numbers.convert`); + - * and integer
powers are TransReal arithmetic; the remaining leaves are atoms of
:mod:`nnverify.numbers.trans_poly`, rewritten by identities first: ``E = exp(1)``,
``exp(p/q) = exp(1/q)^p``, ``sinh, cosh, tanh`` of r through exp(r), ``tan = sin / cos``,
``sin(-r) = -sin(r)``, ``log`` of a rational through the logs of its primes, ``log(exp(r)) = r``.
Anything else is a generic atom with the certified ball of :func:`nnverify.numbers.arbeval.arb_eval`.
"""

from __future__ import annotations

from typing import Any

import flint

import nnverify.numbers.field as F
import nnverify.numbers.trans as T
import nnverify.numbers.trans_poly as P
from nnverify.errors import Undecided
from nnverify.numbers.arbeval import Imprecise, arb_eval
from nnverify.numbers.compositum import real_root_field
from nnverify.numbers.field import FieldElem
from nnverify.numbers.trans import TransReal, _as_trans, _sign_any

__all__ = ["parse_value"]


def parse_value(e: Any):
    """The exact number (fmpq, FieldElem or TransReal) of a real constant sympy expression."""
    import sympy as sp

    if isinstance(e, (TransReal, FieldElem, flint.fmpq)):
        return e
    alg = P._alg_hook[0](e) if P._alg_hook else None
    if alg is not None:
        return alg
    if isinstance(e, (sp.Add, sp.Mul)):
        add = isinstance(e, sp.Add)
        acc: Any = flint.fmpq(0 if add else 1)
        for a in e.args:
            v = parse_value(a)
            if isinstance(acc, FieldElem) and isinstance(v, FieldElem) and acc.K is not v.K:
                acc = _as_trans(acc)  # no compositum here: the fields meet only in a zero test
            try:
                acc = acc + v if add else acc * v
            except F.FieldTooLarge:  # no common field: one generator becomes an atom
                acc = _as_trans(acc)
                acc = acc + v if add else acc * v
        return acc
    n = _q(e.args[1]) if isinstance(e, sp.Pow) else None
    if n is not None and n.q == 1 and abs(int(n.p)) <= 1 << 16:
        n = int(n.p)
        b = parse_value(e.args[0])
        if n >= 0:
            return b**n
        try:
            if _sign_any(b) != 0:
                return (1 / b) ** (-n)
        except Undecided:
            pass
        return _generic(e)
    if n is not None and n.q > 1:
        r = _rational_root(e.args[0], n)
        if r is not None:
            return r
    return _atom(e)


def _rational_root(base: Any, x: flint.fmpq):
    """b^(p/q) for a rational b > 0 outside the cyclotomic fields: alpha^p in Q(alpha), alpha^q = b."""
    import sympy as sp

    b = _q(base)
    q, p = int(x.q), int(x.p)
    if b is None or b <= 0 or q > 64 or abs(p) > 64:
        return None
    poly = flint.fmpz_poly([-int(b.p)] + [0] * (q - 1) + [int(b.q)])
    try:
        _, alpha = real_root_field(poly, lambda prec: flint.arb(b).root(q),
                                   lambda: sp.root(sp.Rational(int(b.p), int(b.q)), q))
    except ArithmeticError:
        return None
    return alpha**p


def _var(key: tuple, ball_fn, sym_fn) -> TransReal:
    v = P.atom_var(key, ball_fn, sym_fn)
    return TransReal._make(v, v.context().constant(1))


def _q(x: Any) -> flint.fmpq | None:
    """The rational value of an (unevaluated) sympy tree, else None."""
    if getattr(x, "is_Rational", False):
        return flint.fmpq(int(x.p), int(x.q))
    v = P._alg_hook[0](x) if P._alg_hook else None
    return v if isinstance(v, flint.fmpq) else None


def _exp(r: flint.fmpq):
    """exp(r) = exp(1/q)^p for r = p/q: one atom per denominator (so exp(2) = E^2 exactly)."""
    import sympy as sp

    if r == 0:
        return flint.fmpq(1)
    a = flint.fmpq(1, int(r.q))
    x = _var(("exp", a), lambda prec: flint.arb(a).exp(), lambda: sp.exp(sp.Rational(1, int(a.q))))
    return x ** int(r.p) if abs(int(r.p)) <= 1 << 12 else _generic(sp.exp(sp.Rational(int(r.p), int(r.q))))


def _atom(e: Any):
    """An atom (pi, exp/log/sin/cos of a rational, rewritten by identities), else a generic one."""
    import sympy as sp

    if e is sp.pi:
        return _var(("pi",), lambda prec: flint.arb.pi(), lambda: sp.pi)
    if e is sp.E:
        return _exp(flint.fmpq(1))
    if not isinstance(e, sp.Function) or len(e.args) != 1:
        return _generic(e)
    if isinstance(e, sp.log) and (e.args[0] is sp.E or isinstance(e.args[0], sp.exp)):
        r = flint.fmpq(1) if e.args[0] is sp.E else _q(e.args[0].args[0])
        if r is not None:
            return r  # log(exp(r)) = r
    r = _q(e.args[0])
    if r is None:
        return _generic(e)
    if isinstance(e, sp.exp):
        return _exp(r)
    if isinstance(e, (sp.sinh, sp.cosh, sp.tanh)) and r != 0:
        w = _exp(r)
        s, c = (w - 1 / w) / 2, (w + 1 / w) / 2
        return s if isinstance(e, sp.sinh) else c if isinstance(e, sp.cosh) else s / c
    if isinstance(e, sp.log) and r > 0:
        return _log(r)
    if isinstance(e, (sp.sin, sp.cos, sp.tan)) and r != 0:
        a = abs(r)
        sy = sp.Rational(int(a.p), int(a.q))
        s = _var(("sin", a), lambda prec: flint.arb(a).sin(), lambda: sp.sin(sy))
        c = _var(("cos", a), lambda prec: flint.arb(a).cos(), lambda: sp.cos(sy))
        if isinstance(e, sp.cos):
            return c
        sgn = 1 if r > 0 else -1
        return sgn * s if isinstance(e, sp.sin) else sgn * s / c
    return _generic(e)


def _log(r: flint.fmpq):
    """log(r), r > 0 rational: sum of e_p log(p) over its prime factors (when they are small)."""
    import sympy as sp

    if r == 1:
        return flint.fmpq(0)
    p, q = int(r.p), int(r.q)
    if max(p, q).bit_length() > 64:
        return _generic(sp.log(sp.Rational(p, q)))
    acc: Any = flint.fmpq(0)
    for n, sgn in ((p, 1), (q, -1)):
        if n > 1:
            for pr, ex in flint.fmpz(n).factor():
                pr = int(pr)
                acc = acc + sgn * int(ex) * _var(("log", pr), lambda prec, pr=pr: flint.arb(pr).log(),
                                                 lambda pr=pr: sp.log(pr))
    return acc


def _generic(e: Any) -> TransReal:
    """Any other real subexpression: an atom with arb_eval's certified ball."""

    def ball(prec, e=e):
        try:
            return arb_eval(e, prec)
        except Imprecise:
            return flint.arb("nan")

    return _var(("sym", e), ball, lambda: e)


T._parse.append(parse_value)
