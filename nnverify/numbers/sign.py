"""The sign of an exact real number (-1, 0, 1), decided rigorously (never by a numerical cutoff)."""

from __future__ import annotations

from typing import Any
from nnverify.errors import NotCertified
from nnverify.numbers.exact import is_rational, to_fmpq, to_sympy



def exact_sign(expr: Any) -> int:
    """Return the sign (-1, 0, 1) of a real constant, decided rigorously.

    Rationals are decided directly.  Other sympy constants are evaluated with sympy's strict
    evaluation (which raises instead of returning digits it cannot guarantee); a guaranteed
    nonzero value decides the sign.
    Otherwise equality with 0 is decided by ``equals`` / the minimal polynomial (for algebraic
    numbers the minimal polynomial is ``x`` exactly when the number is 0).

    Raises
    ------
    NotCertified
        If the sign cannot be decided (a transcendental constant indistinguishable from 0).
    """
    if is_rational(expr):
        q = to_fmpq(expr)
        return int(q > 0) - int(q < 0)
    import sympy as sp

    e = to_sympy(expr)
    if e.is_Rational:
        return int(bool(e > 0)) - int(bool(e < 0))
    v = _strict_eval(e, 600)
    if v is not None and v != 0:
        return 1 if v > 0 else -1
    if e.equals(0) is True:
        return 0
    try:
        x = sp.Symbol("x")
        mp = sp.Poly(sp.minimal_polynomial(e, x), x)
    except (NotImplementedError, ValueError, TypeError, sp.polys.polyerrors.PolynomialError,
            sp.polys.polyerrors.NotAlgebraic):
        mp = None
    if mp is not None:
        if mp.degree() == 1 and mp.eval(0) == 0:
            return 0
        v = _strict_eval(e, 20000)  # algebraic and nonzero: enough digits separate it from 0
        if v is not None and v != 0:
            return 1 if v > 0 else -1
    raise NotCertified(f"cannot decide the sign of {e} exactly (indistinguishable from 0 numerically, not provably 0)")


def _strict_eval(e: Any, maxn: int):
    """sympy value with a guaranteed 30 correct digits, or None when precision runs out."""
    from sympy.core.evalf import PrecisionExhausted

    try:
        v = e.evalf(30, strict=True, maxn=maxn)
    except PrecisionExhausted:
        return None
    return v if v.is_Number else None
