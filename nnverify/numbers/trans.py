"""Transcendental real constants (e.g. ``sin(1/2)``, ``log(2)``, ``pi``): sound signs or Undecided.

A :class:`TransReal` wraps a real constant sympy expression that is not (known to be)
algebraic.  Its sign is decided

1. by certified ball evaluation (:func:`nnverify.numbers.arbeval.arb_eval`) at doubling
   precision up to a bit budget (a count, not a time): a ball that excludes 0 proves the sign;
2. when the ball still contains 0, by the Lindemann–Weierstrass theorem where it applies:
   if every transcendental atom is ``sin``, ``cos``, ``tan``, ``exp``, ``sinh``, ``cosh`` or
   ``tanh`` of a *rational* argument, write them with z = e^{i/L} and w = e^{1/L} (L the common
   denominator).  Since 1/L and i/L are algebraic and linearly independent over Q, z and w are
   algebraically independent over the algebraic numbers (Lindemann–Weierstrass), so the number is
   0 iff the numerator of the resulting rational function in (z, w) is the zero polynomial, i.e.
   iff each of its (algebraic) coefficients is 0 — decided exactly in the number field.  A
   non-zero number then gets its sign from evaluation without a budget (it terminates);
3. otherwise :class:`nnverify.errors.Undecided` is raised with the enclosure.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import flint

from nnverify.errors import Undecided
import nnverify.numbers.field as F
from nnverify.numbers.arbeval import Imprecise, arb_eval, enclosure
from nnverify.numbers.field import FieldElem

__all__ = ["PREC_BUDGET", "TransReal"]

PREC_BUDGET = 1 << 14  # bits; a count, so decisions do not depend on the machine's speed
#: Size budgets (counts) of the Lindemann-Weierstrass reduction; beyond them the sign is undecided.
LINDEMANN_MAX_OPS = 400
LINDEMANN_MAX_TERMS = 5000

# set by nnverify.numbers.convert (conversion sympy -> exact number)
_from_sympy: list[Callable[[Any], Any]] = []


def _sym(x: Any):
    import sympy as sp

    if isinstance(x, TransReal):
        return x.expr
    if isinstance(x, FieldElem):
        return x.to_sympy()
    if isinstance(x, flint.fmpq):
        return sp.Rational(int(x.p), int(x.q))
    if isinstance(x, int) and not isinstance(x, bool):
        return sp.Integer(x)
    return None


def _wrap(e: Any):
    if e.is_Rational:
        return flint.fmpq(int(e.p), int(e.q))
    return TransReal(e)


class TransReal:
    """A real constant not known to be algebraic; exact-or-Undecided sign (module docstring)."""

    __slots__ = ("_sign", "expr")

    def __init__(self, expr: Any) -> None:
        self.expr = expr
        self._sign: int | None = None

    def _op(self, other, f):
        o = _sym(other)
        if o is None:
            return NotImplemented
        return _wrap(f(self.expr, o))

    def __add__(self, o):
        return self._op(o, lambda a, b: a + b)

    __radd__ = __add__

    def __sub__(self, o):
        return self._op(o, lambda a, b: a - b)

    def __rsub__(self, o):
        return self._op(o, lambda a, b: b - a)

    def __mul__(self, o):
        return self._op(o, lambda a, b: a * b)

    __rmul__ = __mul__

    def __truediv__(self, o):
        if _sign_any(o) == 0:
            raise ZeroDivisionError("division by zero")
        return self._op(o, lambda a, b: a / b)

    def __rtruediv__(self, o):
        if self.sign() == 0:
            raise ZeroDivisionError("division by zero")
        return self._op(o, lambda a, b: b / a)

    def __neg__(self):
        return TransReal(-self.expr)

    def __pow__(self, n):
        if not isinstance(n, int):
            return NotImplemented
        return _wrap(self.expr**n)

    def __abs__(self):
        return -self if self.sign() < 0 else self

    def _cmp(self, other) -> int:
        d = self - other
        return _sign_any(d)

    def __eq__(self, other):
        if _sym(other) is None:
            return NotImplemented
        return self._cmp(other) == 0

    def __ne__(self, other):
        r = self.__eq__(other)
        return r if r is NotImplemented else not r

    def __lt__(self, o):
        return self._cmp(o) < 0

    def __le__(self, o):
        return self._cmp(o) <= 0

    def __gt__(self, o):
        return self._cmp(o) > 0

    def __ge__(self, o):
        return self._cmp(o) >= 0

    def __hash__(self) -> int:
        return 0x5EED

    def __bool__(self) -> bool:
        return self.sign() != 0

    def __float__(self) -> float:
        prec = 64
        while prec <= PREC_BUDGET:
            try:
                v = arb_eval(self.expr, prec)
                if v.rad() <= abs(v.mid()) * 2.0**-60 or (v.rad() < 2.0**-1100):
                    return float(v.mid())
            except Imprecise:
                pass
            prec *= 2
        raise Undecided(f"cannot evaluate {_short(self.expr)} to float accuracy", enclosures=[])

    def _sympy_(self):
        """sympy's conversion hook: ``sympify(x)`` is the exact expression, never a float."""
        return self.to_sympy()

    def to_sympy(self):
        return self.expr

    def __reduce__(self):
        return (TransReal, (self.expr,))

    def __str__(self) -> str:
        return str(self.expr)

    def __repr__(self) -> str:
        return f"TransReal({_short(self.expr)})"

    def arb(self, prec: int = 64) -> flint.arb:
        return arb_eval(self.expr, prec)

    def sign(self) -> int:
        if self._sign is None:
            self._sign = _decide(self.expr)
        return self._sign


F._hook_trans.append(TransReal)


def _sign_any(x: Any) -> int:
    if isinstance(x, (TransReal, FieldElem)):
        return x.sign()
    return int(x > 0) - int(x < 0)


def _short(e: Any, n: int = 120) -> str:
    s = str(e)
    return s if len(s) <= n else s[: n - 3] + "..."


def _ball_sign(expr: Any, limit: int | None) -> tuple[int | None, Any]:
    prec, last = 64, None
    while limit is None or prec <= limit:
        try:
            v = arb_eval(expr, prec)
            last = v
            if v > 0:
                return 1, v
            if v < 0:
                return -1, v
            if v.is_exact() and v.is_zero():
                return 0, v
        except Imprecise:
            pass
        prec *= 2
    return None, last


def _decide(expr: Any) -> int:
    s, ball = _ball_sign(expr, PREC_BUDGET)
    if s is not None:
        return s
    z = lindemann_zero(expr)
    if z is True:
        return 0
    if z is False:
        s, _ = _ball_sign(expr, None)  # non-zero: terminates
        return s  # type: ignore[return-value]
    enc = []
    if ball is not None:
        lo, hi = enclosure(ball)
        enc.append({"what": _short(expr), "lower": lo, "upper": hi})
    raise Undecided(
        f"the sign of the transcendental number {_short(expr)} is not decided: its certified "
        f"enclosure contains 0 at {PREC_BUDGET} bits and no theorem of nnverify reduces its zero "
        "test to an identity",
        enclosures=enc,
    )


def lindemann_zero(expr: Any) -> bool | None:
    """True / False: ``expr`` is / is not 0, by Lindemann–Weierstrass; None: not applicable."""
    import sympy as sp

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
    if other or expr.has(sp.E):
        return None
    if expr.has(sp.pi):
        # pi only inside algebraic trigonometric atoms is fine; pi elsewhere is not covered
        bare = expr.subs({a: sp.Dummy() for a in atoms if a.has(sp.pi)})
        if bare.has(sp.pi):
            return None
    if not args:
        return None
    Lden = 1
    for r in args:
        Lden = Lden * int(r.q) // __import__("math").gcd(Lden, int(r.q))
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
    conv = _from_sympy[0]
    for c in coeffs.values():
        re, im = sp.expand_complex(c).as_real_imag()
        for part in (re, im):
            try:
                v = conv(part)
            except (ArithmeticError, ValueError, TypeError):  # not placed in a field: no decision
                return None
            if isinstance(v, TransReal):
                return None
            if v != 0:
                return False
    return True
