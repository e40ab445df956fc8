"""Closed forms sqrt(r) of exact rationals, made without importing sympy unless they are used.

delta = sqrt(delta^2) and the (A1) margin 1 / sqrt(max ||x||^2) are reported as sympy
expressions (``DeltaResult.exact``, ``A1Result.margin_exact``).  Importing sympy costs about
half a second, more than the whole exact computation on most inputs, and ``nnverify check``
needs only the TEXT of those expressions.  So the result fields hold a :class:`Deferred` (the
rational and the recipe), turned into the very same sympy expression on first access by the
:class:`DeferredField` descriptor, and :func:`exact_text` prints one without sympy when
:func:`sqrt_text` can prove what sympy would print.

sympy writes sqrt(p / q) (p, q > 0 coprime) as ``c * sqrt(s)`` with c rational and s square-free,
when its trial division (primes below 2^15, the cofactor kept as one factor) factors p and q;
:func:`sqrt_text` reproduces that form only when p and q are completely factored by primes below
2^15 (or leave one prime cofactor below 2^30), and answers None otherwise (the caller then asks
sympy).  The agreement with sympy is a tested property (tests/test_surd.py).
"""

from __future__ import annotations

import math
from typing import Any

import flint

from nnverify.numbers.exact import to_sympy

__all__ = ["Deferred", "DeferredField", "exact_text", "raw_field", "sqrt_text"]

_LIMIT = 1 << 15


def _primes_below(n: int) -> tuple[int, ...]:
    sieve = bytearray([1]) * n
    sieve[0:2] = b"\x00\x00"
    for i in range(2, math.isqrt(n) + 1):
        if sieve[i]:
            sieve[i * i::i] = bytearray(len(sieve[i * i::i]))
    return tuple(i for i in range(n) if sieve[i])


_PRIMES: tuple[int, ...] | None = None


def _square_split(n: int) -> tuple[int, int] | None:
    """(a, s) with n = a^2 s, s square-free (n >= 1), or None when n may have a square factor
    this trial division cannot see (a cofactor >= 2^30 without a prime factor below 2^15)."""
    global _PRIMES
    if _PRIMES is None:
        _PRIMES = _primes_below(_LIMIT)
    a = s = 1
    for p in _PRIMES:
        if p * p > n:
            break
        if n % p == 0:
            e = 0
            while n % p == 0:
                n //= p
                e += 1
            a *= p ** (e // 2)
            if e % 2:
                s *= p
    else:
        if n >= _LIMIT * _LIMIT:  # no prime factor below 2^15 and not provably prime
            return None
    return a, s * n  # n = 1 or a prime


def sqrt_text(r: Any) -> str | None:
    """sympy's text of ``sqrt(r)`` for a rational r >= 0 (fmpq or int), or None when undecided.

    Examples
    --------
    >>> sqrt_text(flint.fmpq(4, 3)), sqrt_text(flint.fmpq(1, 2)), sqrt_text(12), sqrt_text(flint.fmpq(9, 4))
    ('2*sqrt(3)/3', 'sqrt(2)/2', '2*sqrt(3)', '3/2')
    """
    r = flint.fmpq(r)
    p, q = int(r.p), int(r.q)
    if p < 0:
        return None
    if p == 0:
        return "0"
    sp_, sq = _square_split(p), _square_split(q)
    if sp_ is None or sq is None:
        return None
    (a1, s1), (a2, s2) = sp_, sq
    # sqrt(p / q) = a1 sqrt(s1) / (a2 sqrt(s2)) = a1 sqrt(s1 s2) / (a2 s2), s1 s2 square-free
    num, den, rad = a1, a2 * s2, s1 * s2
    g = math.gcd(num, den)
    num, den = num // g, den // g
    if rad == 1:
        return str(num) if den == 1 else f"{num}/{den}"
    core = f"sqrt({rad})" if num == 1 else f"{num}*sqrt({rad})"
    return core if den == 1 else f"{core}/{den}"


class Deferred:
    """A closed form not yet built: ``sqrt(value)`` ("sqrt") or the (A1) margin ``1 / sqrt(value)``
    rationalised ("inv_sqrt"), value a rational > 0 (fmpq).  :meth:`sympy` builds exactly the
    expression the eager code built."""

    __slots__ = ("kind", "value")

    def __init__(self, kind: str, value: Any) -> None:
        if kind not in ("sqrt", "inv_sqrt"):
            raise ValueError(f"unknown closed form {kind!r}")
        self.kind, self.value = kind, flint.fmpq(value)

    def __reduce__(self):
        return (_deferred, (self.kind, int(self.value.p), int(self.value.q)))

    def sympy(self):
        import sympy as sp  # heavy: only when the expression itself is asked for

        root = sp.sqrt(sp.Rational(int(self.value.p), int(self.value.q)))
        if self.kind == "sqrt":
            return root
        return sp.radsimp(1 / root) if root.is_Pow and root.base.is_Rational else 1 / root

    def square(self) -> Any:
        """The exact square of the closed form (an fmpq): value, or 1 / value."""
        return self.value if self.kind == "sqrt" else 1 / self.value

    def to_float(self) -> float:
        """A float within a few ulps of the closed form (ball arithmetic, no sympy)."""
        x = flint.arb(self.value)
        return float((x.sqrt() if self.kind == "sqrt" else x.rsqrt()).mid())

    def text(self) -> str:
        """``str(self.sympy())``, without sympy when :func:`sqrt_text` decides it."""
        if self.kind == "sqrt":
            t = sqrt_text(self.value)
        else:
            t = sqrt_text(1 / self.value) if self.value > 0 else None
        return t if t is not None else str(self.sympy())


def _deferred(kind: str, p: int, q: int) -> Deferred:
    return Deferred(kind, flint.fmpq(p, q))


class DeferredField:
    """Dataclass field descriptor: stores a :class:`Deferred` as given and returns its sympy
    expression on first access (then cached); any other value is stored and returned as is.
    A field without default (``__get__`` on the class raises AttributeError)."""

    def __set_name__(self, owner, name: str) -> None:
        self._key = "_deferred_" + name
        self._name = name

    def __get__(self, obj, objtype=None):
        if obj is None:
            raise AttributeError(self._name)  # no default value for the dataclass
        v = obj.__dict__[self._key]
        if isinstance(v, Deferred):
            v = v.sympy()
            obj.__dict__[self._key] = v
        return v

    def __set__(self, obj, value) -> None:
        obj.__dict__[self._key] = value

    def raw(self, obj):
        """The stored value: a :class:`Deferred` not yet built, or the value itself."""
        return obj.__dict__[self._key]


def raw_field(obj: Any, name: str) -> Any:
    """Field ``name`` of ``obj`` as stored: a :class:`Deferred` not yet built, else the value."""
    for klass in type(obj).__mro__:
        desc = klass.__dict__.get(name)
        if desc is not None:
            return desc.raw(obj) if isinstance(desc, DeferredField) else getattr(obj, name)
    return getattr(obj, name)


def exact_text(obj: Any, name: str) -> str | None:
    """``str`` of the sympy form of field ``name`` of ``obj`` (None for None), without building
    a deferred closed form when its text is decidable directly."""
    raw = raw_field(obj, name)
    if isinstance(raw, Deferred):
        return raw.text()
    v = getattr(obj, name)
    if v is None:
        return None
    return str(to_sympy(v))
