"""Exact real algebraic numbers: elements of a real number field Q(theta).

The one exact number type of nnverify for non-rational coordinates.  A field ``K = Q(theta)``
is given by the minimal polynomial ``f`` of ``theta`` (monic, rational coefficients,
irreducible over Q) and by a certified enclosure of ``theta`` at any working precision
(an :class:`flint.arb` ball that contains ``theta``, shrinking as the precision grows).  An
element is an :class:`flint.fmpq_poly` ``p`` of degree < deg f standing for ``p(theta)``:

* ``+ - * /`` are polynomial operations modulo ``f`` (division by a verified multi-modular
  inverse, :mod:`nnverify.numbers.modinv`; ``f`` irreducible makes every non-zero residue
  invertible);
* **zero is decided exactly**: ``p(theta) = 0`` iff ``p = 0`` as a polynomial (``f`` is the
  minimal polynomial and deg p < deg f);
* the sign of a non-zero element is read from ``arb`` ball evaluation of ``p`` at the enclosure
  of ``theta`` with doubling precision; the loop terminates because ``p(theta) != 0`` and the
  balls shrink to the point ``p(theta)``.

Results of degree 0 are returned as :class:`flint.fmpq`, so rationals stay on the fast
rational type.  Elements of two different fields are combined in a common field (the larger
cyclotomic field for trigonometric constants, otherwise a compositum computed by
:mod:`nnverify.numbers.compositum`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import flint

from nnverify.numbers.modinv import poly_inverse

__all__ = ["CosField", "FieldElem", "GenField", "NumberField", "arb_at", "exact_sign_of", "is_field_elem"]

Rational = flint.fmpq
_PREC0 = 64


class NumberField:
    """A real number field Q(theta) (see the module docstring).

    Attributes
    ----------
    modulus : flint.fmpq_poly
        Monic minimal polynomial f of theta.
    degree : int
        deg f = [K : Q] (>= 2; degree-1 fields are never built, rationals are fmpq).
    key : tuple
        Identity used to cache embeddings.
    """

    modulus: flint.fmpq_poly
    degree: int
    key: tuple

    def __init__(self) -> None:
        self._theta: dict[int, flint.arb] = {}
        self._numer = None

    def _enclose(self, prec: int) -> flint.arb:  # pragma: no cover - abstract
        raise NotImplementedError

    def theta(self, prec: int) -> flint.arb:
        """A ball containing theta, computed at ``prec`` bits (cached)."""
        hit = self._theta.get(prec)
        if hit is None:
            old = flint.ctx.prec
            flint.ctx.prec = prec
            try:
                hit = self._enclose(prec)
            finally:
                flint.ctx.prec = old
            self._theta[prec] = hit
        return hit

    def theta_sympy(self):  # pragma: no cover - abstract
        """theta as a sympy expression (printing only)."""
        raise NotImplementedError

    def element(self, p: flint.fmpq_poly) -> Rational | FieldElem:
        """The number ``p(theta)``, reduced (a rational when it has degree 0)."""
        if p.degree() >= self.degree:
            p = p % self.modulus
        if p.degree() <= 0:
            return p[0] if p.degree() == 0 else Rational(0)
        return FieldElem(self, p)

    def gen(self) -> FieldElem:
        return FieldElem(self, flint.fmpq_poly([0, 1]))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(degree={self.degree}, key={self.key!r})"


def _dickson(n: int) -> list[flint.fmpq_poly]:
    """D_0..D_n with D_k(z + 1/z) = z^k + z^-k (D_0 = 2, D_1 = x)."""
    x = flint.fmpq_poly([0, 1])
    out = [flint.fmpq_poly([2]), x]
    for _ in range(2, n + 1):
        out.append(x * out[-1] - out[-2])
    return out[: n + 1]


class CosField(NumberField):
    """Q(2 cos(2 pi / M)), the maximal real subfield of the M-th cyclotomic field.

    Its minimal polynomial comes from the reciprocal cyclotomic polynomial:
    Phi_M(z) / z^d = a_d + sum_k a_{d+k} (z^k + z^-k) = a_d + sum_k a_{d+k} D_k(x) with
    x = z + 1/z (D_k the Dickson polynomials), d = phi(M) / 2.
    """

    def __init__(self, M: int) -> None:
        super().__init__()
        self.M = M
        phi = flint.fmpz_poly.cyclotomic(M)
        coeffs = [int(c) for c in phi.coeffs()]
        d = (len(coeffs) - 1) // 2
        D = _dickson(d)
        f = flint.fmpq_poly([coeffs[d]])
        for k in range(1, d + 1):
            f += coeffs[d + k] * D[k]
        self.modulus = f
        self.degree = d
        self.key = ("cos", M)
        self._cos: dict[int, Any] = {}

    def _enclose(self, prec: int) -> flint.arb:
        return 2 * flint.arb.cos_pi_fmpq(flint.fmpq(2, self.M))

    def theta_sympy(self):
        import sympy as sp

        return 2 * sp.cos(2 * sp.pi / self.M)

    def cos2pi(self, j: int):
        """cos(2 pi j / M) as an element of this field: D_j(theta) / 2 reduced mod f."""
        j %= self.M
        hit = self._cos.get(j)
        if hit is None:
            x = flint.fmpq_poly([0, 1])
            a, b = flint.fmpq_poly([2]), x  # D_0, D_1 (reduced as we go)
            if j == 0:
                p = a
            else:
                for _ in range(j - 1):
                    a, b = b, (x * b - a) % self.modulus
                p = b
            hit = self.element(p / 2)
            self._cos[j] = hit
        return hit


class GenField(NumberField):
    """Q(theta) for a general real algebraic theta: minimal polynomial + enclosure function."""

    _count = 0

    def __init__(self, modulus: flint.fmpq_poly, enclose: Callable[[int], flint.arb], sym: Callable[[], Any]) -> None:
        super().__init__()
        lead = modulus[modulus.degree()]
        self.modulus = modulus / lead
        self.degree = modulus.degree()
        GenField._count += 1
        self.key = ("gen", GenField._count)
        self._enc = enclose
        self._sym = sym

    def _enclose(self, prec: int) -> flint.arb:
        return self._enc(prec)

    def theta_sympy(self):
        return self._sym()


_COS_FIELDS: dict[int, CosField] = {}


def cos_field(M: int) -> CosField:
    """The (cached) field Q(2 cos(2 pi / M))."""
    K = _COS_FIELDS.get(M)
    if K is None:
        K = CosField(M)
        _COS_FIELDS[M] = K
    return K


def _poly_at(p: flint.fmpq_poly, K: NumberField, prec: int) -> flint.arb:
    """A ball containing p(theta) (p's numerator at the theta ball, divided by its denominator)."""
    old = flint.ctx.prec
    flint.ctx.prec = prec
    try:
        return flint.arb_poly(p.numer())(K.theta(prec)) / int(p.denom())
    finally:
        flint.ctx.prec = old


# ---- combining fields -------------------------------------------------------------------------

_EMBED: dict[tuple, tuple] = {}
_NO_COMMON: set[tuple] = set()  # pairs shown to have no common field (each answer cost an LLL search)
# sympy expressions printed by FieldElem.to_sympy -> the element (an exact inverse of the printing:
# a sympy value converted back, e.g. by a checker, needs no field arithmetic on nested radicals)
SYMPY_SEEN: dict[Any, FieldElem] = {}
_from_sympy_hook: list[Callable] = []  # set by nnverify.numbers.convert
# hook set by nnverify.numbers.compositum (kept out of this module to stay small)
_compositum: list[Callable] = []
_subfield: list[Callable] = []  # nnverify.numbers.compositum.subfield_image


def _common(K1: NumberField, K2: NumberField):
    """(L, e1, e2): a field containing both and the images e_i in L of theta_i (L-elements)."""
    key = (K1.key, K2.key)
    hit = _EMBED.get(key)
    if hit is not None:
        return hit
    if isinstance(K1, CosField) and isinstance(K2, CosField) and _cos_degree(math.lcm(K1.M, K2.M)) <= _MAX_COS_DEGREE:
        N = math.lcm(K1.M, K2.M)
        L = cos_field(N)
        hit = (L, 2 * L.cos2pi(N // K1.M), 2 * L.cos2pi(N // K2.M))
    else:
        if K1.degree * K2.degree > MAX_COMPOSITUM_DEGREE:
            hit = None if key in _NO_COMMON else _nested(K1, K2)
            if hit is None:
                _NO_COMMON.add(key)
                raise FieldTooLarge(f"compositum of degree up to {K1.degree * K2.degree} > {MAX_COMPOSITUM_DEGREE}")
        else:
            hit = _compositum[0](K1, K2)
    _EMBED[key] = hit
    return hit


def _nested(K1: NumberField, K2: NumberField):
    """(L, e1, e2) when one field contains the other (proven in compositum.subfield_image), else None."""
    if K1.degree >= K2.degree:
        img = _subfield[0](K1, K2)
        if img is not None:
            return K1, K1.gen(), img
    if K2.degree >= K1.degree:
        img = _subfield[0](K2, K1)
        if img is not None:
            return K2, img, K2.gen()
    return None


# real cyclotomic fields stay in their family up to this degree (a 7-gon of radius sqrt 2 rotated by
# pi/13: Q(zeta_728)^+, degree 144; the enclosure fallback took ~100 times as long)
_MAX_COS_DEGREE = 256
MAX_COMPOSITUM_DEGREE = 64  # [K1 K2 : Q] bound for a general compositum (dense linear algebra in it)


class FieldTooLarge(ArithmeticError):
    """Combining the two fields would exceed MAX_COMPOSITUM_DEGREE (callers fall back to enclosures)."""


def _cos_degree(M: int) -> int:
    """[Q(2 cos(2 pi / M)) : Q] = max(phi(M) / 2, 1)."""
    return max(int(flint.fmpz(M).euler_phi()) // 2, 1)


def _embed(x: FieldElem, L: NumberField, image) -> Rational | FieldElem:
    """p(theta) with theta -> image (an element of L): Horner evaluation in L."""
    acc: Any = Rational(0)
    for c in reversed(x.p.coeffs()):
        acc = acc * image + c
    return acc


def _lift(x: FieldElem, K: NumberField) -> Rational | FieldElem:
    if x.K is K:
        return x
    L, e1, _ = _common(x.K, K)
    return _embed(x, L, e1)


# ---- elements ---------------------------------------------------------------------------------


def is_field_elem(x: object) -> bool:
    return isinstance(x, FieldElem)


class FieldElem:
    """p(theta) in K = Q(theta), p of degree 1 .. deg f - 1 (so never rational)."""

    __slots__ = ("K", "_float", "_sign", "p")

    def __init__(self, K: NumberField, p: flint.fmpq_poly) -> None:
        self.K = K
        self.p = p
        self._sign: int | None = None
        self._float: float | None = None

    # coercion: returns (K, p_self, p_other) in one field
    def _pair(self, other: Any):
        if isinstance(other, FieldElem):
            if other.K is self.K:
                return self.K, self.p, other.p
            L, e1, e2 = _common(self.K, other.K)
            a = _embed(self, L, e1)
            b = _embed(other, L, e2)
            return L, _poly_of(a, L), _poly_of(b, L)
        if isinstance(other, (int, Rational)) and not isinstance(other, bool):
            return self.K, self.p, flint.fmpq_poly([other])
        from fractions import Fraction

        if isinstance(other, Fraction):
            return self.K, self.p, flint.fmpq_poly([Rational(other.numerator, other.denominator)])
        if _from_sympy_hook and hasattr(other, "is_Number") and getattr(other, "is_number", False):
            o = _from_sympy_hook[0](other)  # a sympy constant (boundary: tests, printing)
            if isinstance(o, (FieldElem, Rational)):
                return self._pair(o)
        return None

    # fast paths (same field, or a rational: no coercion, no reduction needed for + - and q*x)
    def __add__(self, other):
        if type(other) is FieldElem and other.K is self.K:
            return self.K.element(self.p + other.p)
        if type(other) is Rational or type(other) is int:
            return FieldElem(self.K, self.p + other)
        t = self._pair(other)
        if t is None:
            return NotImplemented
        K, a, b = t
        return K.element(a + b)

    __radd__ = __add__

    def __sub__(self, other):
        if type(other) is FieldElem and other.K is self.K:
            return self.K.element(self.p - other.p)
        if type(other) is Rational or type(other) is int:
            return FieldElem(self.K, self.p - other)
        t = self._pair(other)
        if t is None:
            return NotImplemented
        K, a, b = t
        return K.element(a - b)

    def __rsub__(self, other):
        t = self._pair(other)
        if t is None:
            return NotImplemented
        K, a, b = t
        return K.element(b - a)

    def __mul__(self, other):
        if type(other) is FieldElem and other.K is self.K:
            return self.K.element((self.p * other.p) % self.K.modulus)
        if type(other) is Rational or type(other) is int:
            return FieldElem(self.K, self.p * other) if other != 0 else Rational(0)
        t = self._pair(other)
        if t is None:
            return NotImplemented
        K, a, b = t
        return K.element((a * b) % K.modulus)

    __rmul__ = __mul__

    def __truediv__(self, other):
        if (type(other) is Rational or type(other) is int) and other != 0:
            return FieldElem(self.K, self.p / other)
        if type(other) is FieldElem and other.K is self.K:
            return self.K.element((self.p * _inverse(other.p, self.K)) % self.K.modulus)
        t = self._pair(other)
        if t is None:
            return NotImplemented
        K, a, b = t
        return K.element((a * _inverse(b, K)) % K.modulus)

    def __rtruediv__(self, other):
        t = self._pair(other)
        if t is None:
            return NotImplemented
        K, a, b = t
        return K.element((b * _inverse(a, K)) % K.modulus)

    def __neg__(self):
        out = FieldElem(self.K, -self.p)
        if self._sign is not None:
            out._sign = -self._sign
        return out

    def __pos__(self):
        return self

    def __abs__(self):
        return -self if self.sign() < 0 else self

    def __pow__(self, n):
        if not isinstance(n, int) or isinstance(n, bool):
            return NotImplemented
        if n < 0:
            return (1 / self) ** (-n)
        K = self.K
        result = flint.fmpq_poly([1])
        base = self.p
        while n:
            if n & 1:
                result = (result * base) % K.modulus
            n >>= 1
            if n:
                base = (base * base) % K.modulus
        return K.element(result)

    def inverse(self):
        return 1 / self

    # exact comparisons
    def __eq__(self, other):
        t = self._pair(other)
        if t is None:
            return NotImplemented
        _, a, b = t
        return a == b  # both reduced mod the minimal polynomial

    def __ne__(self, other):
        r = self.__eq__(other)
        return r if r is NotImplemented else not r

    def __hash__(self) -> int:
        # equal numbers may be represented in different fields: one hash for all of them
        return 0x5EED

    def _cmp(self, other) -> int | None:
        if (type(other) is Rational or type(other) is int) and other == 0:
            return self.sign()
        d = self - other
        if d is NotImplemented:
            return None
        return exact_sign_of(d)

    def __lt__(self, other):
        s = self._cmp(other)
        return NotImplemented if s is None else s < 0

    def __le__(self, other):
        s = self._cmp(other)
        return NotImplemented if s is None else s <= 0

    def __gt__(self, other):
        s = self._cmp(other)
        return NotImplemented if s is None else s > 0

    def __ge__(self, other):
        s = self._cmp(other)
        return NotImplemented if s is None else s >= 0

    def __bool__(self) -> bool:
        return True  # a FieldElem is never 0 (degree >= 1 residue)

    def sign(self) -> int:
        """The sign of p(theta) (-1 or 1; never 0): arb evaluation at doubling precision."""
        if self._sign is None:
            prec = _PREC0
            while True:
                v = _poly_at(self.p, self.K, prec)
                if v > 0:
                    self._sign = 1
                    break
                if v < 0:
                    self._sign = -1
                    break
                prec *= 2
        return self._sign

    def arb(self, prec: int = _PREC0) -> flint.arb:
        """A ball containing the value, computed at ``prec`` bits."""
        return _poly_at(self.p, self.K, prec)

    def __float__(self) -> float:
        if self._float is None:
            prec = 2 * _PREC0
            while True:
                v = _poly_at(self.p, self.K, prec)
                if v.rad() < abs(v.mid()) * 2.0**-60 or prec > 4096:
                    self._float = float(v.mid())
                    break
                prec *= 2
        return self._float

    def _sympy_(self):
        """sympy's conversion hook: ``sympify(x)`` is the exact expression, never a float."""
        return self.to_sympy()

    def to_sympy(self):
        """p(theta) as a sympy expression (for printing)."""
        import sympy as sp

        t = self.K.theta_sympy()
        e = sp.Add(*[sp.Rational(int(c.p), int(c.q)) * t**k for k, c in enumerate(self.p.coeffs()) if c != 0])
        if len(SYMPY_SEEN) < 20_000:
            SYMPY_SEEN[e] = self  # read back by convert.from_sympy without re-deriving the field
        return e

    def __str__(self) -> str:
        return str(self.to_sympy())

    def __reduce__(self):
        coeffs = tuple((int(c.p), int(c.q)) for c in self.p.coeffs())
        if isinstance(self.K, CosField):
            return (_cos_element, (self.K.M, coeffs))
        return (_from_sympy_hook[0], (self.to_sympy(),))  # a general field: rebuilt from its value

    def __repr__(self) -> str:
        return f"FieldElem({self.p}, {self.K!r}) ~ {float(self):.17g}"


def _cos_element(M: int, coeffs: tuple):
    """Unpickle an element of Q(2 cos(2 pi / M))."""
    return cos_field(M).element(flint.fmpq_poly([flint.fmpq(p, q) for p, q in coeffs]))


def _poly_of(x: Any, K: NumberField) -> flint.fmpq_poly:
    if isinstance(x, FieldElem):
        if x.K is not K:
            x = _lift(x, K)
            if not isinstance(x, FieldElem):
                return flint.fmpq_poly([x])
        return x.p
    return flint.fmpq_poly([x])


def _inverse(b: flint.fmpq_poly, K: NumberField) -> flint.fmpq_poly:
    if b.is_zero():
        raise ZeroDivisionError("division by zero in a number field")
    return poly_inverse(b, K.modulus)  # multi-modular, verified exactly (b s = 1 mod f)


def exact_sign_of(x: Any) -> int:
    """Sign of a rational or of a field element (exact)."""
    if isinstance(x, FieldElem):
        return x.sign()
    return int(x > 0) - int(x < 0)


def arb_at(x: Any, prec: int = _PREC0) -> flint.arb:
    """A ball containing the rational or field element ``x``."""
    if isinstance(x, FieldElem):
        return x.arb(prec)
    old = flint.ctx.prec
    flint.ctx.prec = prec
    try:
        return flint.arb(Rational(x) if not isinstance(x, Rational) else x)
    finally:
        flint.ctx.prec = old


def exact_key(x: Any) -> tuple:
    """A hashable key of an exact number, equal for equal numbers of one field (or rationals)."""
    if isinstance(x, FieldElem):
        return ("f", x.K.key) + tuple((int(c.p), int(c.q)) for c in x.p.coeffs())
    if isinstance(x, Rational):
        return (int(x.p), int(x.q))
    if isinstance(x, int):
        return (x, 1)
    return ("x", x)


def unify(values: list) -> list:
    """The same numbers, every field element lifted into one common field (rationals unchanged).

    After unification equal numbers have equal :func:`exact_key` (a rational is an fmpq, an
    irrational a residue modulo one minimal polynomial).
    """
    fields: list[NumberField] = []
    for v in values:
        if isinstance(v, FieldElem) and all(v.K is not K for K in fields):
            fields.append(v.K)
    if len(fields) <= 1:
        return list(values)
    try:
        return _unify(values, fields)
    except FieldTooLarge:
        # no common field within the limit: certified enclosures instead (sound, maybe Undecided)
        return [_hook_trans[0](v.to_sympy()) if isinstance(v, FieldElem) else v for v in values]


_hook_trans: list[Callable] = []  # TransReal constructor, set by nnverify.numbers.trans


def _unify(values: list, fields: list) -> list:
    L = fields[0]
    images: dict[tuple, Any] = {L.key: L.gen()}
    for K in fields[1:]:
        if K.key in images:
            continue
        L2, e1, e2 = _common(L, K)
        if L2 is not L:
            images = {k: (_embed(im, L2, e1) if isinstance(im, FieldElem) else im) for k, im in images.items()}
            images[L.key] = e1
        images[K.key] = e2
        L = L2
    out = []
    for v in values:
        if isinstance(v, FieldElem) and v.K is not L:
            out.append(_embed(v, L, images[v.K.key]))
        else:
            out.append(v)
    return out
