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


def is_pd_by_factor(S: list[list[flint.fmpq]], *, prec: int = 128) -> bool:
    """Rigorous PD test for larger rational matrices (C-level ball arithmetic).

    With tau > 0 and any float matrix R (here the float Cholesky factor of S - tau I), the
    residual E = S - tau I - R^T R is enclosed in ``arb`` balls; since R^T R >= 0,
    S >= (tau - ||E||_F) I, so ||E||_F < tau (decided on the enclosure) proves S > 0. False
    means "not proven" (the float factorisation failed or the margin was too small).
    """
    import numpy as np

    n = len(S)
    if n == 0:
        return True
    Sf = np.array([[int(v.p) / int(v.q) for v in row] for row in S], dtype=float)
    try:
        lam_min = float(np.linalg.eigvalsh(Sf)[0])
    except np.linalg.LinAlgError:
        return False
    if not lam_min > 0:
        return False
    tau = lam_min / 2
    try:
        R = np.linalg.cholesky(Sf - tau * np.eye(n)).T
    except np.linalg.LinAlgError:
        return False
    prev = flint.ctx.prec
    flint.ctx.prec = prec
    try:
        A = flint.arb_mat([[flint.arb(v.p) / flint.arb(v.q) for v in row] for row in S])
        Ra = flint.arb_mat(R.tolist())
        E = A - Ra.transpose() * Ra
        t = flint.arb(tau)
        fro2 = flint.arb(0)
        for i in range(n):
            for j in range(n):
                e = E[i, j] - t if i == j else E[i, j]
                fro2 += e * e
        return bool(fro2 < t * t)
    finally:
        flint.ctx.prec = prev


def is_psd_rational(M: list[list[Any]]) -> bool:
    """Exact positive-SEMIdefiniteness of a symmetric rational matrix: symmetric LDL^T over Q,
    where a zero pivot is admissible only with a zero remaining column (then the row and column
    can be dropped; any other zero pivot hides a negative 2x2 minor)."""
    n = len(M)
    A = [[flint.fmpq(v) for v in row] for row in M]
    for k in range(n):
        d = A[k][k]
        if d < 0:
            return False
        if d == 0:
            if any(A[i][k] != 0 for i in range(k + 1, n)):
                return False
            continue
        for i in range(k + 1, n):
            if A[i][k] == 0:
                continue
            f = A[i][k] / d
            for j in range(k + 1, n):
                A[i][j] -= f * A[k][j]
    return True
