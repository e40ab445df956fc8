"""The sign of an exact real number (-1, 0, 1), decided rigorously (never by a numerical cutoff)."""

from __future__ import annotations

from typing import Any

import flint

from nnverify.numbers.exact import to_exact
from nnverify.numbers.field import FieldElem
from nnverify.numbers.trans import TransReal

__all__ = ["ball", "exact_sign"]


def exact_sign(expr: Any) -> int:
    """Return the sign (-1, 0, 1) of a real constant, decided rigorously.

    Rationals are decided directly; a :class:`~nnverify.numbers.field.FieldElem` is 0 exactly
    when its residue is the zero polynomial and otherwise gets its sign from ball evaluation at
    increasing precision; a :class:`~nnverify.numbers.trans.TransReal` by certified enclosures
    and the Lindemann–Weierstrass zero test.  sympy expressions are converted first.

    Raises
    ------
    nnverify.errors.Undecided
        If a transcendental number's sign cannot be certified (its enclosure contains 0 at the
        precision budget and no theorem settles the zero test).
    """
    x = expr if isinstance(expr, (flint.fmpq, FieldElem, TransReal)) else to_exact(expr)
    if isinstance(x, (FieldElem, TransReal)):
        return x.sign()
    return int(x > 0) - int(x < 0)


def ball(x: Any, prec: int = 256) -> flint.arb:
    """A ball (python-flint ``arb``) that provably contains the exact real ``x``.

    ``x`` is an fmpq, int, :class:`~nnverify.numbers.field.FieldElem`,
    :class:`~nnverify.numbers.trans.TransReal` or a sympy constant (converted first). The radius
    comes from interval arithmetic at ``prec`` bits (the minimal polynomial's isolating interval
    for field elements, arb's rigorous functions for transcendental constants), never from a
    number of decimal digits.

    Raises
    ------
    nnverify.errors.Undecided
        If a transcendental constant cannot be enclosed at the precision budget.
    """
    v = x if isinstance(x, (flint.fmpq, FieldElem, TransReal)) else to_exact(x)
    if isinstance(v, (FieldElem, TransReal)):
        return v.arb(prec)
    with flint.ctx.workprec(prec):
        return flint.arb(v.p) / flint.arb(v.q)
