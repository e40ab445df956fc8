"""Exact linear algebra over the package's exact reals (fmpq, FieldElem; TransReal where decidable).

Gaussian elimination with exact zero tests: over Q(theta) a pivot is zero iff its residue is
the zero polynomial, so the rank and the determinant are exact (no numerical cutoff, no
symbolic simplification).  Entries of different fields are first lifted into one common field
(:func:`nnverify.numbers.field.unify`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import flint

from nnverify.numbers.exact import to_exact
from nnverify.numbers.field import FieldElem, unify

__all__ = ["exact_det", "exact_rank", "exact_solve", "fused_dot"]


def _matrix(rows: Sequence[Sequence[Any]]) -> list[list[Any]]:
    n = len(rows[0]) if rows else 0
    flat = unify([c if isinstance(c, flint.fmpq) else to_exact(c) for r in rows for c in r])
    return [list(flat[k * n:(k + 1) * n]) for k in range(len(rows))]


def _eliminate(M: list[list[Any]], ncols: int) -> tuple[int, Any]:
    """Row-reduce M in place over its first ``ncols`` columns; (rank, product of pivots, sign-adjusted)."""
    rank, det = 0, flint.fmpq(1)
    nrows = len(M)
    for col in range(ncols):
        piv = next((r for r in range(rank, nrows) if M[r][col] != 0), None)
        if piv is None:
            det = flint.fmpq(0)
            continue
        if piv != rank:
            M[rank], M[piv] = M[piv], M[rank]
            det = -det
        pr = M[rank]
        det = det * pr[col]
        inv = 1 / pr[col]
        for r in range(nrows):
            if r == rank:
                continue
            f = M[r][col]
            if f == 0:
                continue
            f = f * inv
            row = M[r]
            for c in range(col, len(row)):
                row[c] = row[c] - f * pr[c]
        rank += 1
    return rank, det


def exact_rank(rows: Sequence[Sequence[Any]]) -> int:
    """The rank of the matrix with these rows, decided exactly."""
    if not rows:
        return 0
    M = _matrix(rows)
    return _eliminate(M, len(M[0]))[0]


def exact_det(rows: Sequence[Sequence[Any]]) -> Any:
    """det of a square matrix (fmpq or FieldElem), exactly."""
    M = _matrix(rows)
    if any(len(r) != len(M) for r in M):
        raise ValueError("exact_det: the matrix is not square")
    rank, det = _eliminate(M, len(M))
    return det if rank == len(M) else flint.fmpq(0)


def exact_solve(A: Sequence[Sequence[Any]], b: Sequence[Any]) -> list[Any] | None:
    """The solution w of the square system A w = b, or None when A is singular (exact)."""
    n = len(b)
    M = _matrix([list(A[r]) + [b[r]] for r in range(n)])
    rank, _ = _eliminate(M, n)
    if rank < n:
        return None
    return [M[r][n] / M[r][r] for r in range(n)]


def fused_dot(xs: Any, ys: Any) -> Any:
    """sum_i xs[i] * ys[i] exactly, reduced modulo the minimal polynomial ONCE.

    Entries are rationals (fmpq, int) and elements of one field; then the products are summed
    as polynomials and reduced at the end (deg < 2 deg f before the reduction).  Entries of
    several fields fall back on the generic operators.
    """
    K = None
    acc: Any = 0
    for a, b in zip(xs, ys):
        if type(a) is FieldElem:
            if K is None:
                K = a.K
            elif a.K is not K:
                return sum((u * v for u, v in zip(xs, ys)), flint.fmpq(0))
            a = a.p
        if type(b) is FieldElem:
            if K is None:
                K = b.K
            elif b.K is not K:
                return sum((u * v for u, v in zip(xs, ys)), flint.fmpq(0))
            b = b.p
        acc = acc + a * b
    if K is None:
        return flint.fmpq(acc)
    if type(acc) is not flint.fmpq_poly:
        return flint.fmpq(acc)
    d = acc.degree()
    if d >= K.degree:
        acc = acc % K.modulus
        d = acc.degree()
    if d <= 0:
        return acc[0] if d == 0 else flint.fmpq(0)
    return FieldElem(K, acc)
