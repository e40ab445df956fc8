"""From a parsed real constant (sympy expression) to nnverify's exact numbers.

:func:`from_sympy` returns

* :class:`flint.fmpq` for a rational,
* :class:`nnverify.numbers.field.FieldElem` for an algebraic number it can place in a real
  number field: rationals combined by + - * / and integer powers, ``q``-th roots of rationals
  (minimal polynomial = the irreducible factor of ``b y^q - a`` selected by the root's ball),
  ``sqrt`` of small primes and trigonometric values of rational multiples of pi (both in a
  cyclotomic real field Q(2 cos(2 pi / M)): cos(2 pi j / M) = D_j(theta) / 2, and
  sqrt(p) = sum_k (k|p) cos(2 pi k / p) for p = 1 mod 4, sum_k (k|p) sin(2 pi k / p) for
  p = 3 mod 4 — Gauss sums), roots of field elements (minimal polynomial from a resultant);
* :class:`nnverify.numbers.trans.TransReal` otherwise (pi, E, exp, log, sin(1), ...).

sympy is used only as the parser's tree here; no sympy simplification or minimal-polynomial
computation is called.
"""

from __future__ import annotations

from typing import Any

import flint

import nnverify.numbers.compositum as C
import nnverify.numbers.field as F
import nnverify.numbers.trans as T
import nnverify.numbers.trans_parse  # noqa: F401 - registers the sympy-tree parser of TransReal
import nnverify.numbers.trans_poly as P

__all__ = ["MAX_FIELD_DEGREE", "NotAlgebraic", "from_sympy", "trig_value"]

MAX_FIELD_DEGREE = 128  # larger fields (e.g. cos(pi/1000)) are handled as TransReal enclosures
# (128, not 96: sin(pi/13 + 2 pi j/11) lies in Q(zeta_572)^+ of degree 120; as enclosures, an
# 11-gon rotated by pi/13 with a vertex at 0 was undecided after 6 s, in the field 0.2 s)
_SMALL_SQRT_PRIME = 97  # sqrt(p), p <= this, goes into a cyclotomic real field (Gauss sum)


class NotAlgebraic(ArithmeticError):
    """The expression is not placed in a number field (treated as a TransReal)."""


_CACHE: dict[Any, Any] = {}


def from_sympy(e: Any):
    """The exact number (fmpq, FieldElem or TransReal) of a real constant sympy expression."""
    hit = _CACHE.get(e)
    if hit is None:
        try:
            if not _algebraic_tree(e):  # decided before any field arithmetic is done
                raise NotAlgebraic(str(e))
            hit = _alg(e)
        except (NotAlgebraic, F.FieldTooLarge):
            hit = T.trans_value(e)
        if len(_CACHE) < 100_000:
            _CACHE[e] = hit
    return hit


def _algebraic_tree(e: Any) -> bool:
    """True when the tree is built only from what :func:`_alg` places in a number field."""
    import sympy as sp

    if e.is_Rational:
        return True
    if isinstance(e, (sp.Add, sp.Mul, sp.Abs, sp.Min, sp.Max)):
        return all(_algebraic_tree(a) for a in e.args)
    if isinstance(e, sp.Pow):
        return rational_value(e.args[1]) is not None and _algebraic_tree(e.args[0])
    if isinstance(e, (sp.cos, sp.sin, sp.tan)):
        return pi_multiple(e.args[0]) is not None
    return False


def _alg(e: Any):
    import sympy as sp

    if e.is_Rational:
        return flint.fmpq(int(e.p), int(e.q))
    seen = F.SYMPY_SEEN.get(e)
    if seen is not None:  # printed by FieldElem.to_sympy: that exact element
        return seen
    if isinstance(e, sp.Add):
        acc: Any = flint.fmpq(0)
        for a in e.args:
            acc = acc + _alg(a)
        return acc
    if isinstance(e, sp.Mul):
        acc = flint.fmpq(1)
        for a in e.args:
            acc = acc * _alg(a)
        return acc
    if isinstance(e, sp.Pow):
        return _power(e)
    if isinstance(e, (sp.cos, sp.sin, sp.tan)):
        r = pi_multiple(e.args[0])
        if r is None:
            raise NotAlgebraic(str(e))
        return trig_value(type(e).__name__, r)
    if isinstance(e, sp.Abs):
        return abs(_alg(e.args[0]))
    if isinstance(e, (sp.Min, sp.Max)):
        vals = [_alg(a) for a in e.args]
        return min(vals) if isinstance(e, sp.Min) else max(vals)
    raise NotAlgebraic(str(e))


def rational_value(x: Any) -> flint.fmpq | None:
    """The exact value of a tree of rationals combined by + * and small integer powers, else None."""
    import sympy as sp

    if x.is_Rational:
        return flint.fmpq(int(x.p), int(x.q))
    if isinstance(x, (sp.Add, sp.Mul)):
        vals = [rational_value(a) for a in x.args]
        if any(v is None for v in vals):
            return None
        acc = flint.fmpq(0) if isinstance(x, sp.Add) else flint.fmpq(1)
        for v in vals:
            acc = acc + v if isinstance(x, sp.Add) else acc * v
        return acc
    if isinstance(x, sp.Pow):
        b, n = rational_value(x.args[0]), rational_value(x.args[1])
        if b is None or n is None or n.q != 1 or abs(int(n.p)) > 64 or (b == 0 and n < 0):
            return None
        return b ** int(n.p)
    return None


def pi_multiple(x: Any) -> flint.fmpq | None:
    """r with x = r pi exactly (x a tree of rationals and pi), else None."""
    import sympy as sp

    if x is sp.pi:
        return flint.fmpq(1)
    if isinstance(x, sp.Add):
        acc = flint.fmpq(0)
        for a in x.args:
            r = pi_multiple(a)
            if r is None:
                return None
            acc += r
        return acc
    if isinstance(x, sp.Mul):
        rs = [(pi_multiple(a), rational_value(a)) for a in x.args]
        k = [i for i, (r, q) in enumerate(rs) if q is None]
        if len(k) != 1 or rs[k[0]][0] is None:
            return None
        acc = rs[k[0]][0]
        for i, (_, q) in enumerate(rs):
            if i != k[0]:
                acc = acc * q
        return acc
    return None


def _power(e: Any):
    b, x = e.args
    xr = rational_value(x)
    if xr is not None and xr.q == 1:
        v = _alg(b)
        n = int(xr.p)
        if n < 0 and v == 0:
            raise ZeroDivisionError("0 to a negative power")
        return v**n
    if xr is None:
        raise NotAlgebraic(str(e))
    p, q = int(xr.p), int(xr.q)
    v = _alg(b)
    if isinstance(v, flint.fmpq):
        r = rational_root(v, q)
    else:
        if v.K.degree * q > MAX_FIELD_DEGREE:
            # the root's field may have degree deg K * q: beyond the limit it is an enclosure, and
            # the resultant of degree deg K * q (seconds at degree 240) is not computed
            raise NotAlgebraic(f"a {q}-th root in a field of degree {v.K.degree}")
        r = _elem_root(v, q)
    return r**p


def _iroot(n: int, q: int) -> int | None:
    r = int(flint.fmpz(n).root(q))
    return r if r**q == n else None


def rational_root(v: flint.fmpq, q: int):
    """The real q-th root of a rational (the positive one for even q; ValueError if v < 0, q even)."""
    if v == 0:
        return flint.fmpq(0)
    if v < 0:
        if q % 2 == 0:
            raise ValueError("even root of a negative number is not real")
        return -rational_root(-v, q)
    a, b = int(v.p), int(v.q)
    ra, rb = _iroot(a, q), _iroot(b, q)
    if ra is not None and rb is not None:
        return flint.fmpq(ra, rb)
    if q == 2:
        return _sqrt_rational(a, b)
    return _generic_root([-a] + [0] * (q - 1) + [b], lambda prec: flint.arb(v).root(q), lambda: _sp_root(v, q))


def _sp_root(v, q):
    import sympy as sp

    return sp.root(sp.Rational(int(v.p), int(v.q)), q)


def _generic_root(coeffs: list[int], enclose, sym):
    _, alpha = C.real_root_field(flint.fmpz_poly(coeffs), enclose, sym)
    return alpha


def _sqrt_rational(a: int, b: int):
    """sqrt(a/b) = sqrt(a b) / b, the square part of a b extracted exactly."""
    n = a * b
    if n.bit_length() <= 64:
        sq, free = 1, 1
        for pr, ex in flint.fmpz(n).factor():
            pr = int(pr)
            sq *= pr ** (ex // 2)
            if ex % 2:
                free *= pr
        primes = [int(pr) for pr, ex in flint.fmpz(free).factor()] if free > 1 else []
        if primes and max(primes) <= _SMALL_SQRT_PRIME:
            val: Any = flint.fmpq(sq, b)
            for pr in primes:
                val = val * sqrt_prime(pr)
            return val
        if free == 1:
            return flint.fmpq(sq, b)
        return flint.fmpq(sq, b) * _generic_root([-free, 0, 1], lambda prec: flint.arb(free).sqrt(),
                                                 lambda: _sp_root(flint.fmpq(free), 2))
    return _generic_root([-a, 0, b], lambda prec: flint.arb(flint.fmpq(a, b)).sqrt(),
                         lambda: _sp_root(flint.fmpq(a, b), 2))


def sqrt_prime(p: int):
    """sqrt(p) for a prime p in a cyclotomic real field (Gauss sums; sqrt 2 = 2 cos(pi/4))."""
    if p == 2:
        return 2 * trig_value("cos", flint.fmpq(1, 4))
    acc: Any = flint.fmpq(0)
    kind = "cos" if p % 4 == 1 else "sin"
    for k in range(1, p):
        leg = 1 if pow(k, (p - 1) // 2, p) == 1 else -1
        acc = acc + leg * trig_value(kind, flint.fmpq(2 * k, p))
    return acc


_RATIONAL_COS = {
    1: [1], 2: [1, -1], 3: [1, flint.fmpq(-1, 2), flint.fmpq(-1, 2)], 4: [1, 0, -1, 0],
    6: [1, flint.fmpq(1, 2), flint.fmpq(-1, 2), -1, flint.fmpq(-1, 2), flint.fmpq(1, 2)],
}


def _cos_turns(t: flint.fmpq):
    """cos(2 pi t) for rational t."""
    M, j = int(t.q), int(t.p) % int(t.q)
    if M in _RATIONAL_COS:
        return flint.fmpq(_RATIONAL_COS[M][j])
    if F._cos_degree(M) > MAX_FIELD_DEGREE:
        raise NotAlgebraic(f"cos(2*pi*{t}) lies in a field of degree {F._cos_degree(M)} > {MAX_FIELD_DEGREE}")
    return F.cos_field(M).cos2pi(j)


def trig_value(kind: str, r: flint.fmpq):
    """cos / sin / tan of pi r (r rational), exactly."""
    if kind == "cos":
        return _cos_turns(r / 2)
    if kind == "sin":
        return _cos_turns((flint.fmpq(1, 2) - r) / 2)
    c = _cos_turns(r / 2)
    if c == 0:
        raise ZeroDivisionError("tan is not defined at pi/2 + k pi")
    return _cos_turns((flint.fmpq(1, 2) - r) / 2) / c


def _elem_root(v: F.FieldElem, q: int):
    """The real q-th root of a field element (minimal polynomial via a resultant)."""
    s = v.sign()
    if s < 0 and q % 2 == 0:
        raise ValueError("even root of a negative number is not real")
    K = v.K
    ctx = flint.fmpz_mpoly_ctx.get(("x", "y"))
    x, y = ctx.gens()
    f = [int(c) for c in K.modulus.numer().coeffs()]
    num = [int(c) for c in v.p.numer().coeffs()]
    den = int(v.p.denom())

    def poly_y(coeffs):
        acc = ctx.from_dict({(0, 0): 0})
        for c in reversed(coeffs):
            acc = acc * y + c
        return acc

    R = poly_y(f).resultant(den * x**q - poly_y(num), "y").to_dict()
    deg = max(k[0] for k in R)
    Rp = flint.fmpz_poly([int(R.get((i, 0), 0)) for i in range(deg + 1)])

    def enclose(prec):
        b = v.arb(prec)
        if s > 0:
            return b.root(q) if b > 0 else flint.arb(0, abs(b).upper().root(q))
        return -((-b).root(q)) if b < 0 else flint.arb(0, abs(b).upper().root(q))

    def sym():
        import sympy as sp

        return sp.root(v.to_sympy(), q) if s > 0 else -sp.root(-v.to_sympy(), q)

    _, alpha = C.real_root_field(Rp, enclose, sym)
    return alpha


T._from_sympy.append(from_sympy)


def algebraic_value(e: Any):
    """The fmpq / FieldElem of an algebraic subtree, or None (the atoms of a TransReal)."""
    try:
        if not _algebraic_tree(e):
            return None
        return _alg(e)
    except (NotAlgebraic, F.FieldTooLarge):
        return None


P._alg_hook.append(algebraic_value)
F._from_sympy_hook.append(from_sympy)
