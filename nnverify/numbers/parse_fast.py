"""A sympy-free parser for the common algebraic coordinate strings (the fast path of SPEC section 1).

The paper's inputs are strings such as ``"3*cos(pi/5)"``, ``"sqrt(3)/2"`` or
``"(1/7)*sin(2*pi/3 - pi/5)"``: rationals combined by ``+ - * /``, rational powers, ``sqrt`` and
``cos / sin / tan`` of rational multiples of pi.  :func:`parse_fast` reads exactly that subset
with a recursive-descent parser and evaluates it directly in the package's exact types (fmpq,
:class:`~nnverify.numbers.field.FieldElem`), with the same constructions as
:mod:`nnverify.numbers.convert` (so the values are identical to the sympy path's).  Anything else
— other names, ``pi`` outside a trigonometric argument, exponent notation, large exponents,
deep nesting, any arithmetic error — returns None and the caller takes the general (sympy) path,
which also produces every error message.  Its own limits are far inside the general path's, so
no string accepted here would be rejected there.  Importing sympy (about half a second) is thus
needed only for strings outside this subset.
"""

from __future__ import annotations

import re
from typing import Any

import flint

import nnverify.numbers.convert as C
import nnverify.numbers.field as F

__all__ = ["parse_fast"]

_TOKEN = re.compile(r"\s*(?:(\d+\.?\d*|\.\d+)|(\*\*|[-+*/^()])|([A-Za-z_]\w*))")
_FUNCS = {"sqrt", "cos", "sin", "tan"}
_MAX_TOKENS = 200
_MAX_DEPTH = 30
_MAX_POW = 32        # |p| of x^(p/q)
_MAX_ROOT = 16       # q of x^(p/q)
_MAX_BITS = 4096     # estimated size of an intermediate (the general path allows 2^16)
_MAX_LITERAL = 60    # digits of a literal
_CACHE: dict[str, Any] = {}


class _Fallback(Exception):
    """Not in the fast subset: the caller uses the general parser."""


class _Pi:
    """r * pi (r rational): allowed only inside a trigonometric argument."""

    __slots__ = ("r",)

    def __init__(self, r: flint.fmpq) -> None:
        self.r = r


def parse_fast(text: str) -> Any:
    """The exact value of ``text`` (fmpq or FieldElem), or None when it is outside the subset."""
    hit = _CACHE.get(text)
    if hit is not None:
        return hit
    try:
        toks = _tokens(text)
        p = _Parser(toks)
        v, _ = p.expr(0)
        if p.i != len(toks) or isinstance(v, _Pi):
            return None
    except (_Fallback, ArithmeticError, ValueError, ZeroDivisionError, RecursionError):
        return None
    if isinstance(v, (flint.fmpq, F.FieldElem)):
        if len(_CACHE) < 50_000:
            _CACHE[text] = v
        return v
    return None


def _tokens(text: str) -> list[tuple[str, str]]:
    out, i, n = [], 0, len(text)
    while i < n:
        if text[i].isspace():
            i += 1
            continue
        m = _TOKEN.match(text, i)
        if m is None:
            raise _Fallback
        i = m.end()
        if m.group(1) is not None:
            lit = m.group(1)
            if len(lit) > _MAX_LITERAL:
                raise _Fallback
            out.append(("num", lit))
        elif m.group(2) is not None:
            out.append(("op", "^" if m.group(2) == "**" else m.group(2)))
        else:
            name = m.group(3)
            if name not in _FUNCS and name != "pi":
                raise _Fallback
            out.append(("name", name))
        if len(out) > _MAX_TOKENS:
            raise _Fallback
    return out


def _literal(lit: str) -> flint.fmpq:
    if "." in lit:
        ip, fp = lit.split(".")
        return flint.fmpq(int((ip or "0") + fp), 10 ** len(fp)) if fp else flint.fmpq(int(ip))
    return flint.fmpq(int(lit))


def _bits(v: Any) -> int:
    if isinstance(v, flint.fmpq):
        return int(v.p).bit_length() + int(v.q).bit_length()
    return 64 * (v.K.degree if isinstance(v, F.FieldElem) else 1)


class _Parser:
    """expr := term (+|- term)*; term := unary (*|/ unary)*; unary := (+|-) unary | power;
    power := atom [^ unary]; atom := number | pi | name(expr) | (expr).  Values carry a bit-size
    estimate (as the general path's limits check)."""

    def __init__(self, toks: list[tuple[str, str]]) -> None:
        self.t = toks
        self.i = 0

    def peek(self) -> tuple[str, str] | None:
        return self.t[self.i] if self.i < len(self.t) else None

    def take(self, kind: str, val: str | None = None) -> str:
        tok = self.peek()
        if tok is None or tok[0] != kind or (val is not None and tok[1] != val):
            raise _Fallback
        self.i += 1
        return tok[1]

    def expr(self, d: int) -> tuple[Any, int]:
        if d > _MAX_DEPTH:
            raise _Fallback
        v, b = self.term(d)
        while (tok := self.peek()) in (("op", "+"), ("op", "-")):
            self.i += 1
            w, c = self.term(d)
            v, b = _add(v, w, tok[1] == "-"), _check(b + c + 1)
        return v, b

    def term(self, d: int) -> tuple[Any, int]:
        v, b = self.unary(d)
        while (tok := self.peek()) in (("op", "*"), ("op", "/")):
            self.i += 1
            w, c = self.unary(d)
            v, b = _mul(v, w, tok[1] == "/"), _check(b + c + 1)
        return v, b

    def unary(self, d: int) -> tuple[Any, int]:
        if d > _MAX_DEPTH:
            raise _Fallback
        tok = self.peek()
        if tok in (("op", "+"), ("op", "-")):
            self.i += 1
            v, b = self.unary(d + 1)
            return (v if tok[1] == "+" else _neg(v)), b
        return self.power(d)

    def power(self, d: int) -> tuple[Any, int]:
        v, b = self.atom(d)
        if self.peek() == ("op", "^"):
            self.i += 1
            x, _ = self.unary(d + 1)
            if not isinstance(x, flint.fmpq) or isinstance(v, _Pi):
                raise _Fallback  # irrational exponents and powers of pi: general path
            p, q = int(x.p), int(x.q)
            if abs(p) > _MAX_POW or q > _MAX_ROOT:
                raise _Fallback
            b = _check(abs(p) * max(b, 1))
            v = _pow(v, p, q)
        return v, b

    def atom(self, d: int) -> tuple[Any, int]:
        tok = self.peek()
        if tok is None:
            raise _Fallback
        kind, val = tok
        self.i += 1
        if kind == "num":
            v = _literal(val)
            return v, _bits(v)
        if kind == "op" and val == "(":
            v, b = self.expr(d + 1)
            self.take("op", ")")
            return v, b
        if kind == "name":
            if val == "pi":
                return _Pi(flint.fmpq(1)), 2
            self.take("op", "(")
            a, b = self.expr(d + 1)
            self.take("op", ")")
            return _call(val, a), b + 64
        raise _Fallback


def _check(bits: int) -> int:
    if bits > _MAX_BITS:
        raise _Fallback
    return bits


def _as_pi(a: Any) -> Any:
    """The rational 0 as 0 * pi (so that ``0 + 2*pi/5`` and ``cos(0)`` stay on the fast path)."""
    return _Pi(flint.fmpq(0)) if type(a) is flint.fmpq and a == 0 else a


def _add(a: Any, b: Any, minus: bool) -> Any:
    if isinstance(a, _Pi) or isinstance(b, _Pi):
        a, b = _as_pi(a), _as_pi(b)
    if isinstance(a, _Pi) and isinstance(b, _Pi):
        return _Pi(a.r - b.r if minus else a.r + b.r)
    if isinstance(a, _Pi) or isinstance(b, _Pi):
        raise _Fallback  # q + r pi is transcendental
    return a - b if minus else a + b


def _mul(a: Any, b: Any, div: bool) -> Any:
    if isinstance(a, _Pi) and isinstance(b, flint.fmpq):
        return _Pi(a.r / b if div else a.r * b)
    if isinstance(b, _Pi) and isinstance(a, flint.fmpq) and not div:
        return _Pi(a * b.r)
    if isinstance(a, _Pi) or isinstance(b, _Pi):
        raise _Fallback
    return a / b if div else a * b


def _neg(a: Any) -> Any:
    return _Pi(-a.r) if isinstance(a, _Pi) else -a


def _pow(v: Any, p: int, q: int) -> Any:
    if q == 1:
        if p < 0 and v == 0:
            raise ZeroDivisionError("0 to a negative power")
        return v**p
    r = C.rational_root(v, q) if isinstance(v, flint.fmpq) else C._elem_root(v, q)
    return r**p


def _call(name: str, a: Any) -> Any:
    if name == "sqrt":
        if isinstance(a, _Pi):
            raise _Fallback
        return _pow(a, 1, 2)
    a = _as_pi(a)
    if not isinstance(a, _Pi) or abs(a.r) > (1 << 64):
        raise _Fallback  # trigonometric values of non-multiples of pi are transcendental
    return C.trig_value(name, a.r)
