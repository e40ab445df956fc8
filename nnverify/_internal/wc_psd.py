"""Exact positive-definiteness tests used by the certificate verifiers.

* Rational matrices: scale to an integer matrix and run FLINT's fraction-free LU
  (``fmpz_mat.fflu``). Without row exchanges its U diagonal holds the leading principal minors,
  so the matrix is positive definite iff no exchange happened and every one is > 0 (Sylvester).
* Ball-arithmetic matrices (``arb``): LDL^T in Python with every pivot proven > 0.
"""

from __future__ import annotations

from typing import Any

import flint


def is_pd_rational(S: list[list[flint.fmpq]]) -> bool:
    """True iff the symmetric rational matrix S is positive definite (exact)."""
    n = len(S)
    if n == 0:
        return True
    den = flint.fmpz(1)
    for row in S:
        for v in row:
            q = flint.fmpq(v).q
            if den % q != 0:
                den = den * q // flint.fmpz.gcd(den, q)
    M = flint.fmpz_mat([[int((flint.fmpq(v) * den).p) for v in row] for row in S])
    P, _L, _D, U = M.fflu()
    if not P.is_one():
        return False
    return all(U[k, k] > 0 for k in range(n))


def is_pd_ldl(S: list[list[Any]]) -> bool:
    """LDL^T positivity of every pivot (for arb balls: proven positive; fmpq: exact)."""
    n = len(S)
    A = [list(row) for row in S]
    for k in range(n):
        d = A[k][k]
        if not bool(d > 0):
            return False
        rowk = A[k]
        for i in range(k + 1, n):
            if A[i][k] == 0:
                continue
            f = A[i][k] / d
            rowi = A[i]
            for j in range(k + 1, n):
                if rowk[j] != 0:
                    rowi[j] -= f * rowk[j]
    return True
