"""Exact number back-ends for the polar-hull code: rationals (flint.fmpq) and sympy reals.

Private helper of :mod:`nnverify.geometry.polar`.  Both back-ends expose the same few operations
(sign, float image, linear solve, rank, a null-space vector); numbers themselves are used with
Python's operators.  The sympy back-end decides signs exactly for algebraic numbers (zero test
through the minimal polynomial, then evaluation at increasing precision until the sign is
clear); for non-algebraic constants (e.g. ``cos(1)``) a zero test is impossible in general, so
such decisions are made by evaluation at 60 then 200 digits and recorded in
``numeric_decisions`` (certificates built that way are flagged).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import flint
from nnverify.numbers.exact import to_fmpq
from nnverify.numbers.exact import to_sympy

__all__ = ["AlgebraicArith", "RationalArith", "make_arith"]


class RationalArith:
    """Exact rationals (flint.fmpq)."""

    kind = "rational"
    numeric_decisions = False

    @staticmethod
    def convert(x: Any) -> flint.fmpq:

        return to_fmpq(x)

    @staticmethod
    def sign(x: flint.fmpq) -> int:
        return (x > 0) - (x < 0)

    @staticmethod
    def to_float(x: flint.fmpq) -> float:
        return int(x.p) / int(x.q)

    @staticmethod
    def solve(rows: Sequence[Sequence[flint.fmpq]], rhs: Sequence[flint.fmpq]) -> tuple | None:
        """Solution of the square system ``rows @ a = rhs``, or None if singular."""
        n = len(rows)
        M = flint.fmpq_mat(n, n, [c for r in rows for c in r])
        try:
            sol = M.solve(flint.fmpq_mat(n, 1, list(rhs)))
        except ZeroDivisionError:
            return None
        return tuple(sol[i, 0] for i in range(n))

    @staticmethod
    def rank(rows: Sequence[Sequence[flint.fmpq]]) -> int:
        if not rows:
            return 0
        return flint.fmpq_mat(len(rows), len(rows[0]), [c for r in rows for c in r]).rank()

    @staticmethod
    def rref_pivots(rows: Sequence[Sequence[flint.fmpq]]) -> list[int]:
        """Pivot columns of the reduced row echelon form of ``rows``."""
        if not rows:
            return []
        ncol = len(rows[0])
        R, rk = flint.fmpq_mat(len(rows), ncol, [c for r in rows for c in r]).rref()
        piv = []
        for i in range(rk):
            for j in range(ncol):
                if R[i, j] != 0:
                    piv.append(j)
                    break
        return piv

    @staticmethod
    def nullspace(rows: Sequence[Sequence[flint.fmpq]], ncol: int) -> list[tuple]:
        """A basis of {w : rows @ w = 0} (rational vectors)."""
        if not rows:
            return [tuple(flint.fmpq(int(i == k)) for i in range(ncol)) for k in range(ncol)]
        ints = []
        for r in rows:
            den = 1
            for c in r:
                den = den * int(c.q) // _gcd(den, int(c.q))
            ints.append([int(c.p) * (den // int(c.q)) for c in r])
        Z = flint.fmpz_mat(len(ints), ncol, [c for r in ints for c in r])
        N, k = Z.nullspace()
        return [tuple(flint.fmpq(N[i, j]) for i in range(ncol)) for j in range(k)]


def _gcd(a: int, b: int) -> int:
    import math

    return math.gcd(a, b)


class AlgebraicArith:
    """sympy reals: exact sign decisions for algebraic numbers, flagged numerics otherwise."""

    kind = "algebraic"

    def __init__(self) -> None:
        self.numeric_decisions = False
        self._cache: dict[Any, int] = {}

    @staticmethod
    def convert(x: Any):

        return to_sympy(x)

    def sign(self, x: Any) -> int:
        import sympy as sp

        x = sp.sympify(x)
        if x.is_Rational:
            return int(bool(x > 0)) - int(bool(x < 0))
        hit = self._cache.get(x)
        if hit is not None:
            return hit
        s = self._sign_uncached(x)
        self._cache[x] = s
        return s

    def _sign_uncached(self, x: Any) -> int:
        import sympy as sp

        v = x.evalf(30)
        if v.is_Number and abs(v) > sp.Float("1e-20"):
            if not _is_algebraic_expr(x):
                self.numeric_decisions = True
            return 1 if v > 0 else -1
        try:
            t = sp.Dummy("t")
            mp = sp.minimal_polynomial(x, t)
            if sp.Poly(mp, t).degree() == 1 and sp.Poly(mp, t).nth(0) == 0:
                return 0
            algebraic = True
        except (NotImplementedError, sp.polys.polyerrors.NotAlgebraic, ValueError, TypeError):
            algebraic = False
        for digits in (60, 200, 1000):
            v = x.evalf(digits)
            if v.is_Number and abs(v) > sp.Float(10) ** (-(digits - 10)):
                if not algebraic:
                    self.numeric_decisions = True
                return 1 if v > 0 else -1
        if algebraic:  # non-zero algebraic number smaller than 1e-990: keep refining
            digits = 2000
            while True:
                v = x.evalf(digits)
                if v.is_Number and abs(v) > sp.Float(10) ** (-(digits - 10)):
                    return 1 if v > 0 else -1
                digits *= 2
        self.numeric_decisions = True
        return 0

    @staticmethod
    def to_float(x: Any) -> float:
        return float(x.evalf(20))

    def _simp(self, x: Any):
        import sympy as sp

        x = sp.nsimplify(x) if x.is_Float else x
        return sp.radsimp(sp.expand(x))

    def _eliminate(self, rows: Sequence[Sequence[Any]], ncol: int):
        """Row echelon form by Gaussian elimination with exact pivot tests."""
        import sympy as sp

        M = [[sp.sympify(c) for c in r] for r in rows]
        piv: list[int] = []
        r = 0
        for c in range(ncol):
            p = next((i for i in range(r, len(M)) if self.sign(M[i][c]) != 0), None)
            if p is None:
                continue
            M[r], M[p] = M[p], M[r]
            inv = 1 / M[r][c]
            M[r] = [self._simp(v * inv) for v in M[r]]
            for i in range(len(M)):
                if i != r and self.sign(M[i][c]) != 0:
                    f = M[i][c]
                    M[i] = [self._simp(M[i][k] - f * M[r][k]) for k in range(ncol)]
            piv.append(c)
            r += 1
            if r == len(M):
                break
        return M, piv

    def solve(self, rows, rhs):
        n = len(rows)
        aug = [list(rows[i]) + [rhs[i]] for i in range(n)]
        M, piv = self._eliminate(aug, n + 1)
        if piv != list(range(n)):
            return None
        return tuple(M[i][n] for i in range(n))

    def rank(self, rows) -> int:
        if not rows:
            return 0
        return len(self._eliminate(rows, len(rows[0]))[1])

    def rref_pivots(self, rows) -> list[int]:
        if not rows:
            return []
        return self._eliminate(rows, len(rows[0]))[1]

    def nullspace(self, rows, ncol: int) -> list[tuple]:
        import sympy as sp

        if not rows:
            return [tuple(sp.Integer(int(i == k)) for i in range(ncol)) for k in range(ncol)]
        M, piv = self._eliminate(rows, ncol)
        free = [c for c in range(ncol) if c not in piv]
        basis = []
        for f in free:
            w = [sp.Integer(0)] * ncol
            w[f] = sp.Integer(1)
            for i, c in enumerate(piv):
                w[c] = self._simp(-M[i][f])
            basis.append(tuple(w))
        return basis


def _is_algebraic_expr(x: Any) -> bool:
    """True if ``x`` is built from rationals by +, *, and rational powers (so algebraic)."""
    import sympy as sp

    if x.is_Rational or isinstance(x, sp.AlgebraicNumber):
        return True
    if isinstance(x, (sp.Add, sp.Mul)):
        return all(_is_algebraic_expr(a) for a in x.args)
    if isinstance(x, sp.Pow):
        return x.exp.is_Rational and _is_algebraic_expr(x.base)
    return False


def make_arith(kind: str):
    """Back-end for ``kind`` in {"rational", "algebraic"}."""
    if kind == "rational":
        return RationalArith()
    if kind == "algebraic":
        return AlgebraicArith()
    raise ValueError(kind)
