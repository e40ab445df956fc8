"""Exact arithmetic behind (A1): ranks, null vectors and a phase-I simplex over Q or Q-bar.

Everything here works over a :class:`Field` that offers ``sign`` (exact) and ``simplify``; the
rational field uses :class:`flint.fmpq`, the algebraic one the exact reals of
:mod:`nnverify.numbers.field` (signs by :func:`nnverify.numbers.sign.exact_sign`).

The simplex decides  "exists mu >= 0 with sum_j mu_j v_j = b"  exactly (Bland's rule, so it
terminates); for rational data PPL's exact MIP solver decides instead
(:func:`nnverify.geometry.ppl_lp.phase1`), the field simplex only beyond PPL's count budget.
With ``b = -sum_j v_j`` feasibility means that ``lambda = mu + 1 > 0`` is a strictly positive
combination ``sum_j lambda_j v_j = 0``; infeasibility comes with a Farkas vector y,
``<y, v_j> <= 0`` for all j and ``<y, b> > 0``, hence ``sum_j <y, v_j> < 0`` and ``y != 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import flint

import nnverify.geometry.ppl_lp as ppl_lp  # noqa: PLR0402 - a package import would be a circle
from nnverify.geometry.ppl import PplBudget
from nnverify.numbers.exact import to_exact, to_fmpq
from nnverify.numbers.field import FieldElem
from nnverify.numbers.sign import ball, exact_sign

__all__ = [
    "ALGEBRAIC",
    "RATIONAL",
    "CrossSigns",
    "Field",
    "dot",
    "null_vector",
    "phase1",
    "plane_signs_apply",
    "positive_combination",
    "rank",
    "row_basis",
    "spans",
]


class Field:
    """Exact arithmetic: zero/one constants, sign and simplification of values.

    "rational": :class:`flint.fmpq`; "algebraic": the package's exact reals (fmpq,
    :class:`nnverify.numbers.field.FieldElem`, :class:`nnverify.numbers.trans.TransReal`), whose
    arithmetic is exact and needs no simplification.
    """

    def __init__(self, name: str) -> None:
        self.name = name

    def convert(self, x: Any) -> Any:
        if type(x) is flint.fmpq:
            return x
        if self.name == "rational":
            return to_fmpq(x)
        return to_exact(x)

    def zero(self) -> Any:
        return flint.fmpq(0)

    def one(self) -> Any:
        return flint.fmpq(1)

    def sign(self, x: Any) -> int:
        if self.name == "rational":
            return int(x > 0) - int(x < 0)
        return exact_sign(x)

    def simplify(self, x: Any) -> Any:
        return x


RATIONAL = Field("rational")
ALGEBRAIC = Field("algebraic")


def dot(a: Sequence[Any], b: Sequence[Any], F: Field) -> Any:
    s = F.zero()
    for x, y in zip(a, b):
        s = s + x * y
    return F.simplify(s)


def row_basis(rows: Sequence[Sequence[Any]], m: int, F: Field, *, stop_at_full: bool = True):
    """Reduced row echelon basis of the span of ``rows`` (each of length m).

    Returns ``(basis, pivots)``: rows of the RREF (pivot entry 1) and their pivot columns.
    """
    basis: list[list[Any]] = []
    pivots: list[int] = []
    for r in rows:
        v = [F.convert(c) for c in r]
        for b, pc in zip(basis, pivots):
            f = v[pc]
            if F.sign(f) != 0:
                v = [F.simplify(x - f * y) for x, y in zip(v, b)]
        pc = next((j for j in range(m) if F.sign(v[j]) != 0), None)
        if pc is None:
            continue
        inv = F.one() / v[pc]
        v = [F.simplify(x * inv) for x in v]
        for i, b in enumerate(basis):  # keep the basis fully reduced
            f = b[pc]
            if F.sign(f) != 0:
                basis[i] = [F.simplify(x - f * y) for x, y in zip(b, v)]
        basis.append(v)
        pivots.append(pc)
        if stop_at_full and len(basis) == m:
            break
    return basis, pivots


def rank(rows: Sequence[Sequence[Any]], m: int, F: Field) -> int:
    """Exact rank of the matrix with the given rows."""
    return len(row_basis(rows, m, F)[0])


def null_vector(rows: Sequence[Sequence[Any]], m: int, F: Field) -> list[Any] | None:
    """A nonzero c with <c, r> = 0 for every row r, or None when the rows span R^m."""
    basis, pivots = row_basis(rows, m, F)
    if len(basis) == m:
        return None
    free = next(j for j in range(m) if j not in pivots)
    c = [F.zero() for _ in range(m)]
    c[free] = F.one()
    for b, pc in zip(basis, pivots):
        c[pc] = F.simplify(-b[free])
    return c


def _is_zero(x: Any) -> bool:
    """Syntactic zero (cheap); a value that is 0 only after simplification returns False."""
    return bool(x == 0)  # structural for sympy (no assumption queries), exact for fmpq


def phase1(cols: Sequence[Sequence[Any]], b: Sequence[Any], F: Field):
    """Decide exactly whether mu >= 0 with sum_j mu_j cols[j] = b exists.

    Returns ``("feasible", mu)`` or ``("infeasible", y)`` with <y, cols[j]> <= 0 for every j and
    <y, b> > 0.
    """
    m, k = len(b), len(cols)
    if F.name == "rational":  # PPL's exact MIP solver; the field simplex below beyond its budget
        try:
            return ppl_lp.phase1(cols, b)
        except PplBudget:
            pass
    flip = [F.sign(bi) < 0 for bi in b]
    # tableau rows: [a_i1 .. a_ik | e_i | b_i], all rows with b_i >= 0
    T = []
    for i in range(m):
        s = -1 if flip[i] else 1
        row = [F.convert(cols[j][i]) * s for j in range(k)]
        row += [F.one() if t == i else F.zero() for t in range(m)]
        row.append(F.convert(b[i]) * s)
        T.append(row)
    # reduced costs of min sum(artificials): r_j = -sum_i T_ij on structural columns
    r = [F.simplify(-sum((T[i][j] for i in range(m)), F.zero())) for j in range(k)]
    r += [F.zero()] * m
    r.append(F.simplify(-sum((T[i][-1] for i in range(m)), F.zero())))  # -objective
    basis = [k + i for i in range(m)]
    while True:
        in_basis = set(basis)  # basic columns have reduced cost exactly 0: no sign test
        enter = next((j for j in range(k + m) if j not in in_basis and not _is_zero(r[j]) and F.sign(r[j]) < 0),
                     None)  # Bland
        if enter is None:
            break
        best = None  # ratio test without divisions: b_i / a_i < b_j / a_j iff b_i a_j < b_j a_i (a > 0)
        for i in range(m):
            a = T[i][enter]
            if not _is_zero(a) and F.sign(a) > 0:
                if best is None:
                    best = (T[i][-1], a, basis[i], i)
                else:
                    d = F.sign(F.simplify(T[i][-1] * best[1] - best[0] * a))
                    if d < 0 or (d == 0 and basis[i] < best[2]):
                        best = (T[i][-1], a, basis[i], i)
        if best is None:  # cannot happen: phase I is bounded below by 0
            raise AssertionError("phase-I simplex unbounded")
        i = best[3]
        inv = F.one() / T[i][enter]  # one inverse per pivot
        T[i] = [F.simplify(x * inv) for x in T[i]]
        T[i][enter] = F.one()
        for t in range(m):
            if t != i:
                f = T[t][enter]
                if not _is_zero(f):  # eliminating with a hidden zero is harmless, so no sign test
                    T[t] = [F.simplify(x - f * y) for x, y in zip(T[t], T[i])]
                    T[t][enter] = F.zero()
        f = r[enter]
        r = [F.simplify(x - f * y) for x, y in zip(r, T[i])]
        r[enter] = F.zero()
        basis[i] = enter
    objective = F.simplify(-r[-1])
    if F.sign(objective) == 0:
        mu = [F.zero()] * k
        for i, bj in enumerate(basis):
            if bj < k:
                mu[bj] = T[i][-1]
        return "feasible", mu
    # y_i = 1 - (reduced cost of artificial i), undo the row flips
    y = [F.simplify((F.one() - r[k + i]) * (-1 if flip[i] else 1)) for i in range(m)]
    return "infeasible", y


def positive_combination(rows: Sequence[Sequence[Any]], m: int, F: Field):
    """Exact lambda > 0 (summing to 1) with sum_j lambda_j rows[j] = 0, or a Farkas vector.

    Returns ``("positive", lambda)`` or ``("separated", c)`` where c != 0 has <c, r> <= 0 for
    every row and < 0 for some.
    """
    b = [F.simplify(-sum((F.convert(r[i]) for r in rows), F.zero())) for i in range(m)]
    status, sol = phase1(rows, b, F)
    if status == "feasible":
        lam = [F.simplify(x + 1) for x in sol]
        inv = F.one() / F.simplify(sum(lam, F.zero()))
        return "positive", [F.simplify(x * inv) for x in lam]
    return "separated", sol


class CrossSigns:
    """Exact signs of the 2-D cross products u x v = u_0 v_1 - u_1 v_0, cached per pair of rows.

    A sign is read from 128-bit ball arithmetic when the ball excludes 0, and decided exactly
    (``F.sign`` of the exact cross product: a zero test and the field's sign) otherwise.  Rows
    are identified by object identity; the cache keeps them alive, so identities stay unique.
    """

    def __init__(self, F: Field) -> None:
        self.F = F
        self._balls: dict[int, tuple] = {}
        self._signs: dict[tuple[int, int], int] = {}

    def _ball(self, u) -> tuple | None:
        hit = self._balls.get(id(u))
        if hit is None:
            try:
                hit = (u, ball(u[0], 128), ball(u[1], 128))
            except Exception:  # noqa: BLE001 - no enclosure (an undecidable constant): exact only
                hit = (u, None, None)
            self._balls[id(u)] = hit
        return hit

    def sign(self, u, v) -> int:
        key = (id(u), id(v))
        s = self._signs.get(key)
        if s is None:
            _, u0, u1 = self._ball(u)
            _, v0, v1 = self._ball(v)
            s = 0
            if u0 is not None and v0 is not None:
                c = u0 * v1 - u1 * v0
                s = 1 if c > 0 else (-1 if c < 0 else 0)
            if s == 0:
                F = self.F
                s = F.sign(F.simplify(u[0] * v[1] - u[1] * v[0]))
            self._signs[key] = s
            self._signs[(id(v), id(u))] = -s
        return s


def plane_signs_apply(m: int, F: Field) -> bool:
    """Whether :func:`spans` decides by cross-product signs (m = 2 over the algebraic field)."""
    return m == 2 and F.name == "algebraic"


def _one_field(rows: Sequence[Sequence[Any]]) -> bool:
    """All entries rationals or elements of one number field (no transcendental, no mixed fields)."""
    K = None
    for r in rows:
        for c in r:
            if type(c) is flint.fmpq or type(c) is int:
                continue
            if type(c) is not FieldElem or (K is not None and c.K is not K):
                return False
            K = c.K
    return True


def spans(rows: Sequence[Sequence[Any]], m: int, F: Field, cross: CrossSigns | None = None) -> bool:
    """Whether 0 is in int conv(rows), i.e. the rows positively span R^m (exact).

    The same predicate as ``len(rows) > m and rank(rows) == m and positive_combination(rows)
    is "positive"``.  For m = 2 it is decided from cross-product signs alone (no division): the
    rows lie in a closed half-plane {x : <c, x> >= 0} (c != 0) iff they lie in one whose boundary
    passes through a row u (turn c until its boundary meets a row), i.e. iff for some row u
    and side s, s (u x v) >= 0 for every row v.  Only rows of rationals and elements of one
    number field take this path (their signs are always decidable); others go to the simplex.
    """
    if not plane_signs_apply(m, F) or not _one_field(rows):
        return len(rows) > m and rank(rows, m, F) == m and positive_combination(rows, m, F)[0] == "positive"
    if len(rows) <= m:
        return False
    cross = cross or CrossSigns(F)
    nonzero = [u for u in rows if any(F.sign(c) != 0 for c in u)]
    for u in nonzero:
        signs = [cross.sign(u, v) for v in nonzero if v is not u]
        if all(t >= 0 for t in signs) or all(t <= 0 for t in signs):
            return False
    return bool(nonzero)
