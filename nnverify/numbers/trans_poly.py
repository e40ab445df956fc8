"""Polynomial form of transcendental constants: quotients of polynomials over Q in atoms.

A transcendental constant such as ``sin(1/2) - sqrt(3)/2 * pi`` is held as a quotient
``num / den`` of two python-flint ``fmpq_mpoly`` in variables ``g0, g1, ...``, the *atoms*:

* algebraic atoms: the generator theta_K of a real number field K of
  :mod:`nnverify.numbers.field` (a field element p(theta_K) is the polynomial p(g));
* transcendental atoms: ``pi``, ``exp(r)``, ``log(p)``, ``sin(r)``, ``cos(r)`` for rationals r and
  primes p, or any other real subexpression (named once per process);

each with a certified ball at every precision.  Arithmetic is that of the rational function
field Q(g0, g1, ...), where the gcd over Q cancels every common factor: an elimination's entries
stay as small as its minors, and an identity of the elimination is the zero polynomial.

Soundness of the zero tests: evaluation at the atoms' values is a ring homomorphism, so the zero
polynomial is the number 0 whatever relations the atoms satisfy; the same holds after mapping
every theta_K to its image in one common field L (:func:`field_zero`), where the algebraic
relations between the fields are exact.  A non-zero result may still be the number 0 (e.g.
``sin(r)^2 + cos(r)^2 - 1``): that is left to ball evaluation and the Lindemann-Weierstrass test
of :mod:`nnverify.numbers.trans`.  Cancelling a common factor g of num and den is exact because
den, hence g, is non-zero at the point.  Rewritings of atoms are identities: E = exp(1),
exp(-r) = 1/exp(r), sinh, cosh, tanh of r through exp(r), tan = sin/cos, log of a rational
through the logs of its primes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import flint

import nnverify.numbers.field as F

__all__ = ["ATOMS", "Atom", "atom_var", "ball_of", "context", "elem_poly", "field_value", "field_zero",
           "poly_to_sympy", "same_ctx"]

#: hook set by nnverify.numbers.convert: sympy subtree -> fmpq / FieldElem, or None if not algebraic
_alg_hook: list[Callable[[Any], Any]] = []


class Atom:
    """A named real constant: a key, a certified ball at any precision and a sympy form."""

    __slots__ = ("_balls", "ball_fn", "field", "key", "sym_fn")

    def __init__(self, key: tuple, ball_fn: Callable[[int], flint.arb], sym_fn: Callable[[], Any],
                 field: F.NumberField | None = None) -> None:
        self.key = key
        self.ball_fn = ball_fn
        self.sym_fn = sym_fn
        self.field = field
        self._balls: dict[int, flint.arb | None] = {}

    def ball(self, prec: int) -> flint.arb | None:
        """A ball containing the atom at ``prec`` bits, or None when it cannot be evaluated there."""
        if prec not in self._balls:
            old = flint.ctx.prec
            flint.ctx.prec = prec
            try:
                v = self.ball_fn(prec)
                self._balls[prec] = v if v.is_finite() else None
            except (ArithmeticError, ValueError):
                self._balls[prec] = None
            finally:
                flint.ctx.prec = old
        return self._balls[prec]

    def label(self) -> str:
        k = self.key
        if k[0] == "pi":
            return "pi"
        if k[0] in ("exp", "log", "sin", "cos"):
            return f"{k[0]}({k[1]})"
        if k[0] == "sym":
            s = str(k[1])
            return s if len(s) <= 30 else s[:27] + "..."
        if k[0] == "alg":
            return f"theta(degree {self.field.degree})" if self.field is not None else "theta"
        return f"{k[0]}#{k[1]}"


ATOMS: list[Atom] = []
_INDEX: dict[tuple, int] = {}
_CTX: dict[int, flint.fmpq_mpoly_ctx] = {}


def context(n: int | None = None) -> flint.fmpq_mpoly_ctx:
    """The polynomial ring Q[g0, ..., g_{n-1}] (n = the number of atoms so far by default)."""
    if n is None:
        n = len(ATOMS)
    n = max(n, 1)
    hit = _CTX.get(n)
    if hit is None:
        hit = flint.fmpq_mpoly_ctx.get(tuple(f"g{i}" for i in range(n)))
        _CTX[n] = hit
    return hit


def atom_var(key: tuple, ball_fn: Callable[[int], flint.arb], sym_fn: Callable[[], Any],
             field: F.NumberField | None = None) -> flint.fmpq_mpoly:
    """The variable of the atom ``key`` (registered on first use) in the current context."""
    i = _INDEX.get(key)
    if i is None:
        i = len(ATOMS)
        ATOMS.append(Atom(key, ball_fn, sym_fn, field))
        _INDEX[key] = i
    return context().gen(i)


def same_ctx(*ps: flint.fmpq_mpoly) -> list[flint.fmpq_mpoly]:
    """The polynomials in one (the largest) context."""
    ctx = max((p.context() for p in ps), key=lambda c: c.nvars())
    return [p if p.context() is ctx else p.project_to_context(ctx) for p in ps]


def field_var(K: F.NumberField) -> flint.fmpq_mpoly:
    """The algebraic atom theta_K."""
    return atom_var(("alg", K.key), K.theta, K.theta_sympy, K)


def elem_poly(x: Any) -> flint.fmpq_mpoly:
    """A rational, or a field element p(theta_K) as the polynomial p(g_K)."""
    if isinstance(x, F.FieldElem):
        v = field_var(x.K)
        ctx = v.context()
        acc = ctx.constant(0)
        pw = ctx.constant(1)
        for c in x.p.coeffs():
            if c != 0:
                acc += pw * c
            pw = pw * v
        return acc
    return context().constant(flint.fmpq(x) if not isinstance(x, flint.fmpq) else x)


# ---- the algebraic atoms in one field ------------------------------------------------------------

_FIELDS: dict[tuple, Any] = {}


def _common_field(idx: tuple[int, ...]):
    """(L, {atom index: image of theta in L}) for the fields of the algebraic atoms idx, or None."""
    hit = _FIELDS.get(idx)
    if hit is None and idx not in _FIELDS:
        try:
            L = ATOMS[idx[0]].field
            images: dict[int, Any] = {idx[0]: L.gen()}
            for i in idx[1:]:
                K = ATOMS[i].field
                L2, e1, e2 = F._common(L, K)
                if L2 is not L:
                    images = {j: F._embed(im, L2, e1) if isinstance(im, F.FieldElem) else im
                              for j, im in images.items()}
                images[i] = e2
                L = L2
            hit = (L, images)
        except (F.FieldTooLarge, ArithmeticError):
            hit = None
        _FIELDS[idx] = hit
    return hit


def field_value(p: flint.fmpq_mpoly):
    """p with every algebraic atom replaced by its value: {transcendental monomial: coefficient in
    a common field L}; None when the fields have no common field within the limits."""
    degs = p.degrees()
    alg = tuple(i for i, e in enumerate(degs) if e and ATOMS[i].key[0] == "alg")
    out: dict[tuple, Any] = {}
    if not alg:
        for mono, c in p.terms():
            out[mono] = c
        return out
    hit = _common_field(alg)
    if hit is None:
        return None
    _, images = hit
    pows: dict[tuple[int, int], Any] = {}
    for mono, c in p.terms():
        t: Any = c
        rest = list(mono)
        for i in alg:
            e = mono[i]
            if e:
                v = pows.get((i, e))
                if v is None:
                    v = images[i] ** int(e)
                    pows[(i, e)] = v
                t = t * v
                rest[i] = 0
        key = tuple(rest)
        out[key] = out.get(key, flint.fmpq(0)) + t
    return {k: v for k, v in out.items() if v != 0}


def field_zero(p: flint.fmpq_mpoly) -> bool:
    """True when p is 0 after its algebraic atoms are replaced by their values (exact)."""
    v = field_value(p)
    return v is not None and not v


# ---- balls ---------------------------------------------------------------------------------------


def ball_of(p: flint.fmpq_mpoly, prec: int) -> flint.arb | None:
    """A ball containing the value of p at the atoms, at ``prec`` bits; None if unavailable."""
    used = p.degrees()
    old = flint.ctx.prec
    flint.ctx.prec = prec
    try:
        pts: list[flint.arb | None] = [ATOMS[i].ball(prec) if e else None for i, e in enumerate(used)]
        if any(pts[i] is None and e > 0 for i, e in enumerate(used)):
            return None
        pows: dict[tuple[int, int], flint.arb] = {}
        acc = flint.arb(0)
        for mono, c in p.terms():
            t = flint.arb(c)
            for i, e in enumerate(mono):
                if e:
                    v = pows.get((i, e))
                    if v is None:
                        v = pts[i] ** e
                        pows[(i, e)] = v
                    t *= v
            acc += t
        return acc if acc.is_finite() else None
    finally:
        flint.ctx.prec = old


# ---- sympy --------------------------------------------------------------------------------------


def poly_to_sympy(p: flint.fmpq_mpoly):
    """The polynomial as a sympy expression in the atoms' sympy forms."""
    import sympy as sp

    used = p.degrees()
    syms = [ATOMS[i].sym_fn() if e else None for i, e in enumerate(used)]
    terms = []
    for mono, c in p.terms():
        t = sp.Rational(int(c.p), int(c.q))
        for i, e in enumerate(mono):
            if e:
                t = t * syms[i] ** int(e)
        terms.append(t)
    return sp.Add(*terms)
