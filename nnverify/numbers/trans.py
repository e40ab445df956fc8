"""Transcendental real constants (e.g. ``sin(1/2)``, ``log(2)``, ``pi``): sound signs or Undecided.

A :class:`TransReal` is a quotient ``num / den`` of polynomials over a real number field K in
named transcendental atoms (:mod:`nnverify.numbers.trans_poly`: python-flint ``fmpq_mpoly``, no
sympy trees).  Arithmetic is polynomial arithmetic modulo the minimal polynomial of K.  Its sign
is decided

1. exactly 0 when the numerator is the zero polynomial (an identity: sound whatever relations the
   atoms satisfy), e.g. ``sin(1/2) - sin(1/2)`` or a pivot that cancels in elimination;
2. otherwise by certified ball evaluation of num and den at doubling precision up to the bit
   budget :data:`PREC_BUDGET` (a count, not a time): a ball that excludes 0 proves the sign;
3. when the ball still contains 0, by the Lindemann–Weierstrass theorem where it applies:
   if every transcendental atom is ``sin``, ``cos``, ``tan``, ``exp``, ``sinh``, ``cosh`` or
   ``tanh`` of a *rational* argument, write them with z = e^{i/L} and w = e^{1/L} (L the common
   denominator).  Since 1/L and i/L are algebraic and linearly independent over Q, z and w are
   algebraically independent over the algebraic numbers (Lindemann–Weierstrass), so the number is
   0 iff the numerator of the resulting rational function in (z, w) is the zero polynomial, i.e.
   iff each of its (algebraic) coefficients is 0 — decided exactly in the number field.  A
   non-zero number then gets its sign from evaluation without a budget (it terminates);
4. otherwise :class:`nnverify.errors.Undecided` is raised with the enclosure.

Size budgets are counts: a polynomial of more than :data:`MAX_TERMS` terms is frozen into a new
atom (its value, with its ball; exact identities through it are then no longer seen, which can
only turn a decision into Undecided), and the Lindemann reduction has its own budgets.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import flint

import nnverify.numbers.field as F
import nnverify.numbers.trans_poly as P
from nnverify.errors import Undecided
from nnverify.numbers.arbeval import Imprecise, enclosure
from nnverify.numbers.field import FieldElem
from nnverify.numbers.trans_lw import lindemann_zero

__all__ = ["EXACT_BUDGET", "MAX_TERMS", "PREC_BUDGET", "TransReal", "trans_value"]

PREC_BUDGET = 1 << 14  # bits; a count, so decisions do not depend on the machine's speed
#: terms of a numerator or denominator beyond which the value is frozen into an atom (a count)
MAX_TERMS = 2000

# set by nnverify.numbers.convert (conversion sympy -> exact number)
_from_sympy: list[Callable[[Any], Any]] = []
# set by nnverify.numbers.trans_parse (sympy tree -> polynomial form)
_parse: list[Callable[[Any], Any]] = []


class TransReal:
    """A real constant num/den, polynomials over Q in atoms; exact-or-Undecided sign.

    A result of arithmetic on operands that are not both small is a *lazy* node (the operation
    and its operands): its sign is first read from certified balls of the expression DAG, and the
    exact polynomials are built only when the ball cannot decide (module docstring).
    """

    __slots__ = ("_args", "_balls", "_den", "_expr", "_num", "_op", "_sign")

    def __init__(self, expr: Any) -> None:
        v = _as_trans(trans_value(expr))
        self._num, self._den = v.num, v.den
        self._op = self._args = None
        self._balls: dict[int, Any] = {}
        self._sign: int | None = None
        self._expr = expr

    @classmethod
    def _make(cls, num, den) -> TransReal:
        self = object.__new__(cls)
        self._num, self._den = num, den
        self._op = self._args = None
        self._balls = {}
        self._sign = None
        self._expr = None
        return self

    @classmethod
    def _lazy(cls, op: str, a: Any, b: Any) -> TransReal:
        self = cls._make(None, None)
        self._op, self._args = op, (a, b)
        return self

    @property
    def num(self):
        if self._num is None:
            _force(self)
        return self._num

    @property
    def den(self):
        if self._den is None:
            _force(self)
        return self._den

    # ---- arithmetic ----------------------------------------------------------------------------

    def _bin(self, o, op: str, rev: bool = False):
        if isinstance(o, bool) or not isinstance(o, (TransReal, int, flint.fmpq, FieldElem)):
            return NotImplemented
        a, b = (o, self) if rev else (self, o)
        if op == "/" and _sign_any(b) == 0:
            raise ZeroDivisionError("division by zero")
        if _small(a) and _small(b):
            return _exact_op(op, a, b)
        return TransReal._lazy(op, a, b)

    def __add__(self, o):
        return self._bin(o, "+")

    __radd__ = __add__

    def __sub__(self, o):
        return self._bin(o, "-")

    def __rsub__(self, o):
        return self._bin(o, "-", True)

    def __mul__(self, o):
        return self._bin(o, "*")

    __rmul__ = __mul__

    def __truediv__(self, o):
        return self._bin(o, "/")

    def __rtruediv__(self, o):
        return self._bin(o, "/", True)

    def __neg__(self):
        if self._num is not None:
            out = TransReal._make(-self._num, self._den)
        else:
            out = TransReal._lazy("*", self, flint.fmpq(-1))
        if self._sign is not None:
            out._sign = -self._sign
        return out

    def __pos__(self):
        return self

    def __pow__(self, n):
        if not isinstance(n, int) or isinstance(n, bool):
            return NotImplemented
        if n < 0:
            return (1 / self) ** (-n)
        acc: Any = flint.fmpq(1)
        base: Any = self
        while n:
            if n & 1:
                acc = base * acc
            n >>= 1
            if n:
                base = base * base
        return acc

    def __abs__(self):
        return -self if self.sign() < 0 else self

    # ---- comparisons ---------------------------------------------------------------------------

    def _cmp(self, other) -> int:
        if (type(other) is flint.fmpq or type(other) is int) and other == 0:
            return self.sign()
        d = self - other
        if d is NotImplemented:
            raise TypeError(f"cannot compare a TransReal with {type(other).__name__}")
        return _sign_any(d)

    def __eq__(self, other):
        if isinstance(other, bool) or not isinstance(other, (TransReal, int, flint.fmpq, FieldElem)):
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

    # ---- evaluation ----------------------------------------------------------------------------

    def arb(self, prec: int = 64) -> flint.arb:
        """A ball containing the value at ``prec`` bits (Imprecise when it cannot be evaluated)."""
        v = _ball(self, prec)
        if v is None:
            raise Imprecise("no ball at this precision")
        return v

    def __float__(self) -> float:
        prec = 64
        while prec <= PREC_BUDGET:
            try:
                v = self.arb(prec)
                if v.rad() <= abs(v.mid()) * 2.0**-60 or (v.rad() < 2.0**-1100):
                    return float(v.mid())
            except Imprecise:
                pass
            prec *= 2
        if self.sign() == 0:  # exactly 0 (Undecided if not decided)
            return 0.0
        raise Undecided(f"cannot evaluate {self.describe()} to float accuracy", enclosures=[])

    @property
    def expr(self):
        """The value as a sympy expression (printing, the Lindemann reduction)."""
        if self._expr is None:
            self._expr = P.poly_to_sympy(self.num) / P.poly_to_sympy(self.den)
        return self._expr

    def _sympy_(self):
        """sympy's conversion hook: ``sympify(x)`` is the exact expression, never a float."""
        return self.to_sympy()

    def to_sympy(self):
        return self.expr

    def __reduce__(self):
        return (TransReal, (self.to_sympy(),))

    def __str__(self) -> str:
        return str(self.expr)

    def describe(self) -> str:
        """A short description (no sympy printing: a large expression prints slowly)."""
        used = [i for i, e in enumerate(self.num.degrees()) if e] + [
            i for i, e in enumerate(self.den.degrees()) if e]
        names = ", ".join(sorted({P.ATOMS[i].label() for i in used}))
        if len(self.num) + len(self.den) <= 6 and all(P.ATOMS[i].key[0] != "node" for i in used):
            s = str(self.expr)
            if len(s) <= 120:
                return s
        return f"a quotient of polynomials with {len(self.num)} + {len(self.den)} terms in {names or 'no atoms'}"

    def __repr__(self) -> str:
        return f"TransReal({self.describe()})" if self._num is not None else "TransReal(<lazy>)"

    def sign(self) -> int:
        if self._sign is None:
            self._sign = _decide(self)
        return self._sign


F._hook_trans.append(TransReal)


#: term products of one exact operation beyond which the sign is Undecided (a count, not a time)
EXACT_BUDGET = 40_000
#: operands with at most this many terms (num + den) are combined exactly at once (a count)
SMALL_TERMS = 24


def _small(x: Any) -> bool:
    if isinstance(x, TransReal):
        return x._num is not None and len(x._num) + len(x._den) <= SMALL_TERMS
    return True


def _pd(x: Any):
    if isinstance(x, TransReal):
        return x.num, x.den
    n = P.elem_poly(x)
    return n, n.context().constant(1)


def _exact_op(op: str, a: Any, b: Any):
    """a op b on the exact polynomial forms (operands forced)."""
    n1, d1, n2, d2 = P.same_ctx(*_pd(a), *_pd(b))
    size = (len(n1) + len(d1)) * (len(n2) + len(d2))
    if size > EXACT_BUDGET and size > SMALL_TERMS**2:  # small operands are always combined
        raise Undecided(f"the exact form of a transcendental number exceeds the budget EXACT_BUDGET = "
                        f"{EXACT_BUDGET} term products ({len(n1)} + {len(d1)} by {len(n2)} + {len(d2)} terms)",
                        enclosures=[])
    if op == "*":
        return _norm(n1 * n2, d1 * d2)
    if op == "/":
        return _norm(n1 * d2, d1 * n2)
    sg = 1 if op == "+" else -1
    if d1 == d2:
        return _norm(n1 + sg * n2, d1)
    return _norm(n1 * d2 + sg * n2 * d1, d1 * d2)


def _force(x: TransReal) -> None:
    """Build the exact form of a lazy node (iteratively: a DAG may be deep)."""
    stack = [x]
    while stack:
        y = stack[-1]
        if y._num is not None:
            stack.pop()
            continue
        pending = [a for a in y._args if isinstance(a, TransReal) and a._num is None]
        if pending:
            stack.extend(pending)
            continue
        r = _exact_op(y._op, *y._args)
        stack.pop()
        if isinstance(r, TransReal):
            y._num, y._den = r.num, r.den
        else:
            y._num, y._den = _pd(r)
        y._op = y._args = None


def _leaf_ball(x: Any, prec: int):
    if isinstance(x, TransReal):
        n, d = P.ball_of(x._num, prec), P.ball_of(x._den, prec)
        if n is None or d is None:
            return None
        if x._num.is_zero():
            return flint.arb(0)
        if d.contains(0):
            return None
        with flint.ctx.workprec(prec):
            return n / d
    if isinstance(x, FieldElem):
        return x.arb(prec)
    with flint.ctx.workprec(prec):
        return flint.arb(x)


def _ball(x: TransReal, prec: int):
    """A ball of x at ``prec`` bits from its DAG (cached per node), or None."""
    stack = [x]
    while stack:
        y = stack[-1]
        if prec in y._balls:
            stack.pop()
            continue
        if y._num is not None:
            y._balls[prec] = _leaf_ball(y, prec)
            stack.pop()
            continue
        pending = [a for a in y._args if isinstance(a, TransReal) and prec not in a._balls]
        if pending:
            stack.extend(pending)
            continue
        vals = [a._balls[prec] if isinstance(a, TransReal) else _leaf_ball(a, prec) for a in y._args]
        stack.pop()
        if any(v is None for v in vals):
            y._balls[prec] = None
            continue
        u, w = vals
        with flint.ctx.workprec(prec):
            if y._op == "+":
                r = u + w
            elif y._op == "-":
                r = u - w
            elif y._op == "*":
                r = u * w
            else:
                r = None if w.contains(0) else u / w
        y._balls[prec] = r if r is not None and r.is_finite() else None
    return x._balls[prec]


def _norm(num, den):
    """num/den with the common factor cancelled (a rational as fmpq; algebraic values stay TransReal,
    so that exact keys of one problem stay in one common field)."""
    if num.is_zero():
        return flint.fmpq(0)
    if not den.is_constant():
        g = num.gcd(den)
        if not g.is_constant():
            num, den = num / g, den / g
    lc = den.leading_coefficient()
    if lc != 1:
        num, den = num / lc, den / lc
    if den.is_one() and num.is_constant():
        return num.leading_coefficient()
    used = [i for i, e in enumerate(num.degrees()) if e] + [i for i, e in enumerate(den.degrees()) if e]
    if used and all(P.ATOMS[i].key[0] == "alg" for i in used):  # algebraic: rational if it is one
        vn, vd = P.field_value(num), P.field_value(den)
        if vn is not None and vd is not None and len(vd) == 1 and len(vn) <= 1:
            a, b = (next(iter(vn.values())) if vn else flint.fmpq(0)), next(iter(vd.values()))
            q = None
            # coefficients in two different fields are left alone: meeting them costs a subfield
            # search per call, and the value then simply stays a TransReal (never unsound)
            if not (isinstance(a, FieldElem) and isinstance(b, FieldElem) and a.K is not b.K):
                try:
                    q = a / b
                except F.FieldTooLarge:
                    q = None
            if isinstance(q, flint.fmpq):
                return q
    if len(num) > MAX_TERMS or len(den) > MAX_TERMS:
        return _freeze(TransReal._make(num, den))
    return TransReal._make(num, den)


def _freeze(x: TransReal) -> TransReal:
    """x as a new atom (its ball from x; exact identities through it are no longer seen)."""
    key = ("node", next(_NODE_IDS))
    var = P.atom_var(key, lambda prec: x.arb(prec), lambda: x.expr)
    return TransReal._make(var, var.context().constant(1))


_NODE_IDS = itertools.count()


def _sign_any(x: Any) -> int:
    if isinstance(x, (TransReal, FieldElem)):
        return x.sign()
    return int(x > 0) - int(x < 0)


def _ball_sign(p, limit: int | None, start: int = 64) -> tuple[int | None, Any]:
    prec, last = start, None
    while limit is None or prec <= limit:
        v = P.ball_of(p, prec)
        if v is not None:
            last = v
            if v > 0:
                return 1, v
            if v < 0:
                return -1, v
        prec *= 2
    return None, last


#: bits x terms of one ball evaluation of a zero candidate (a count): large polynomials stop earlier
BALL_WORK = 1 << 18


def _prec_limit(p) -> int:
    """The precision budget for p: PREC_BUDGET bits, fewer for polynomials with many terms (and
    frozen atoms, each counted at MAX_TERMS)."""
    size = len(p) + sum(MAX_TERMS for i, e in enumerate(p.degrees()) if e and P.ATOMS[i].key[0] == "node")
    return max(256, min(PREC_BUDGET, BALL_WORK // max(size, 1)))


def _lw_atoms_only(p) -> bool:
    """Every atom of p is exp / sin / cos of a rational, algebraic, or a parsed subexpression."""
    return all(P.ATOMS[i].key[0] in ("exp", "sin", "cos", "alg", "sym") for i, e in enumerate(p.degrees()) if e)


def _decide(x: TransReal) -> int:
    if x._num is None:  # a lazy node: balls of the DAG first, the exact form only if they cannot decide
        for prec in (64, 128):
            v = _ball(x, prec)
            if v is not None and (v > 0 or v < 0):
                return 1 if v > 0 else -1
    num = x.num
    if num.is_zero():
        return 0
    sd, _ = _ball_sign(x.den, 4 * PREC_BUDGET)  # den != 0 (built from non-zero divisors)
    if sd is None:
        raise Undecided(f"the sign of the denominator of {x.describe()} is not decided", enclosures=[])
    s, ball = _ball_sign(num, 128)
    if s is not None:
        return s * sd
    if P.field_zero(num):  # 0 once the algebraic atoms are placed in one field (exact)
        return 0
    s, ball = _ball_sign(num, _prec_limit(num), 256)
    if s is not None:
        return s * sd
    z = lindemann_zero(P.poly_to_sympy(num), _from_sympy[0]) if _lw_atoms_only(num) else None
    if z is True:
        return 0
    if z is False:
        s, _ = _ball_sign(num, None)  # non-zero: terminates
        return s * sd  # type: ignore[operator]
    enc = []
    if ball is not None:
        lo, hi = enclosure(ball * sd)
        enc.append({"what": x.describe()[:120], "lower": lo, "upper": hi})
    raise Undecided(
        f"the sign of the transcendental number {x.describe()} is not decided: its certified "
        f"enclosure contains 0 at {_prec_limit(num)} bits and no theorem of nnverify reduces its zero "
        "test to an identity",
        enclosures=enc,
    )


def _as_trans(x: Any) -> TransReal:
    """A rational or field element as a TransReal (a constant polynomial)."""
    if isinstance(x, TransReal):
        return x
    n = P.elem_poly(x)
    return TransReal._make(n, n.context().constant(1))


def trans_value(e: Any):
    """The exact number (fmpq, FieldElem or TransReal) of a real constant sympy expression
    (:mod:`nnverify.numbers.trans_parse`)."""
    return _parse[0](e)
