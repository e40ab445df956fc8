"""The Lindemann–Weierstrass zero test of :mod:`nnverify.numbers.trans` (on a sympy expression).

If every transcendental atom of the expression is ``sin``, ``cos``, ``tan``, ``exp``, ``sinh``,
``cosh`` or ``tanh`` of a rational argument (``E`` = exp(1) included), write them with
z = e^{i/L} and w = e^{1/L} (L the common denominator).  z and w are algebraically independent
over the algebraic numbers, so the number is 0 iff every (algebraic) coefficient of the numerator
of the resulting rational function in (z, w) is 0 — decided exactly in a number field.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import flint

from nnverify.numbers.field import FieldElem

__all__ = ["LINDEMANN_MAX_OPS", "LINDEMANN_MAX_TERMS", "lindemann_zero"]

#: Size budgets (counts) of the Lindemann-Weierstrass reduction; beyond them the sign is undecided.
LINDEMANN_MAX_OPS = 400
LINDEMANN_MAX_TERMS = 5000


def lindemann_zero(expr: Any, conv: Callable[[Any], Any]) -> bool | None:
    """True / False: ``expr`` is / is not 0, by Lindemann–Weierstrass; None: not applicable."""
    import sympy as sp

    if expr == 0:  # sympy's automatic evaluation found an identity (e.g. exp(1/2)**2 - E)
        return True
    trig = (sp.sin, sp.cos, sp.tan, sp.exp, sp.sinh, sp.cosh, sp.tanh)
    atoms = [a for a in expr.atoms(sp.Function) if isinstance(a, trig)]
    if expr.has(sp.pi) and any(not (a.args[0] / sp.pi).is_Rational for a in atoms if a.has(sp.pi)):
        return None
    args = []
    for a in atoms:
        r = a.args[0]
        if r.has(sp.pi) and (r / sp.pi).is_Rational and isinstance(a, (sp.sin, sp.cos, sp.tan)):
            continue  # algebraic atom
        if not r.is_Rational:
            return None
        args.append(r)
    other = [a for a in expr.atoms(sp.Function) if not isinstance(a, trig)]
    if other:
        return None
    has_e = expr.has(sp.E)  # E = exp(1)
    if has_e:
        args.append(sp.Integer(1))
    if expr.has(sp.pi):
        # pi only inside algebraic trigonometric atoms is fine; pi elsewhere is not covered
        bare = expr.subs({a: sp.Dummy() for a in atoms if a.has(sp.pi)})
        if bare.has(sp.pi):
            return None
    if not args:
        return None
    Lden = 1
    for r in args:
        Lden = Lden * int(r.q) // math.gcd(Lden, int(r.q))
    z, w = sp.symbols("z w")
    I = sp.I
    rep = {}
    for a in atoms:
        r = a.args[0]
        if not r.is_Rational:
            continue
        k = int(r * Lden)
        Z, W = z**k, w**k
        if isinstance(a, sp.sin):
            rep[a] = (Z - 1 / Z) / (2 * I)
        elif isinstance(a, sp.cos):
            rep[a] = (Z + 1 / Z) / 2
        elif isinstance(a, sp.tan):
            rep[a] = (Z - 1 / Z) / (I * (Z + 1 / Z))
        elif isinstance(a, sp.exp):
            rep[a] = W
        elif isinstance(a, sp.sinh):
            rep[a] = (W - 1 / W) / 2
        elif isinstance(a, sp.cosh):
            rep[a] = (W + 1 / W) / 2
        else:
            rep[a] = (W - 1 / W) / (W + 1 / W)
    if has_e:
        rep[sp.E] = w**Lden
    if sp.count_ops(expr) > LINDEMANN_MAX_OPS:
        return None  # the expansion below could grow combinatorially: no decision, never a hang
    num, _ = sp.together(expr.xreplace(rep)).as_numer_denom()
    # Sparse coefficient collection, not sp.Poly: a dense polynomial of degree 10^400 (from
    # cos(10^400)) would exhaust memory, while its sparse form has a handful of terms.
    terms = sp.Add.make_args(sp.expand(num))
    if len(terms) > LINDEMANN_MAX_TERMS:
        return None
    coeffs: dict[tuple[Any, Any], Any] = {}
    for t in terms:
        if t == 0:
            continue
        c, mono = t.as_independent(z, w, as_Add=False)
        powers = dict(mono.as_powers_dict())
        key = (powers.pop(z, 0), powers.pop(w, 0))
        if powers and powers != {sp.Integer(1): 1}:
            return None  # not a monomial in z, w: outside the theorem's reduction
        if not all(getattr(e, "is_Integer", isinstance(e, int)) for e in key):
            return None
        coeffs[key] = coeffs.get(key, 0) + c
    for c in coeffs.values():
        re, im = sp.expand_complex(c).as_real_imag()
        for part in (re, im):
            try:
                v = conv(part)
            except (ArithmeticError, ValueError, TypeError):  # not placed in a field: no decision
                return None
            if not isinstance(v, (flint.fmpq, FieldElem)):
                return None
            if v != 0:
                return False
    return True
