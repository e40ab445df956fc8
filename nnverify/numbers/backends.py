"""Exact number back-ends for the polar-hull code: rationals (flint.fmpq) and real algebraic numbers.

Private helper of :mod:`nnverify.geometry.polar`.  Both back-ends expose the same few operations
(sign, float image, linear solve, rank, a null-space vector); numbers themselves are used with
Python's operators.  The algebraic back-end works with :class:`nnverify.numbers.field.FieldElem`
(exact zero test, sign by ball evaluation) and :class:`nnverify.numbers.trans.TransReal`
(certified enclosures, Lindemann–Weierstrass zero test, else ``Undecided``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import flint

from nnverify.numbers.exact import to_exact, to_fmpq
from nnverify.numbers.sign import exact_sign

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
    """Real algebraic (and transcendental) numbers: fmpq, FieldElem, TransReal.

    Zero is decided exactly (field elements) or by the Lindemann–Weierstrass identity test;
    an undecidable transcendental sign raises :class:`nnverify.errors.Undecided` — no decision is
    ever made by a numerical cutoff, so ``numeric_decisions`` is always False.
    """

    kind = "algebraic"
    numeric_decisions = False

    @staticmethod
    def convert(x: Any):
        return to_exact(x)

    @staticmethod
    def sign(x: Any) -> int:
        return exact_sign(x)

    @staticmethod
    def to_float(x: Any) -> float:
        return float(x)

    def _eliminate(self, rows: Sequence[Sequence[Any]], ncol: int):
        """Reduced row echelon form by Gauss-Jordan elimination with exact pivot tests."""
        M = [[to_exact(c) for c in r] for r in rows]
        piv: list[int] = []
        r = 0
        for c in range(ncol):
            p = next((i for i in range(r, len(M)) if exact_sign(M[i][c]) != 0), None)
            if p is None:
                continue
            M[r], M[p] = M[p], M[r]
            inv = 1 / M[r][c]
            M[r] = [v * inv for v in M[r]]
            for i in range(len(M)):
                if i != r and exact_sign(M[i][c]) != 0:
                    f = M[i][c]
                    M[i] = [M[i][k] - f * M[r][k] for k in range(ncol)]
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
        if not rows:
            return [tuple(flint.fmpq(int(i == k)) for i in range(ncol)) for k in range(ncol)]
        M, piv = self._eliminate(rows, ncol)
        free = [c for c in range(ncol) if c not in piv]
        basis = []
        for f in free:
            w: list[Any] = [flint.fmpq(0)] * ncol
            w[f] = flint.fmpq(1)
            for i, c in enumerate(piv):
                w[c] = -M[i][f]
            basis.append(tuple(w))
        return basis


def make_arith(kind: str):
    """Back-end for ``kind`` in {"rational", "algebraic"}."""
    if kind == "rational":
        return RationalArith()
    if kind == "algebraic":
        return AlgebraicArith()
    raise ValueError(kind)
