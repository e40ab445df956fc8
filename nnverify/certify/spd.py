"""Rigorous test that a large sparse symmetric rational matrix minus a shift is positive definite.

The test proves A - c I > 0 for an exact symmetric A (sparse rows of rationals) and an exact c
without exact elimination: a floating-point Cholesky factor is only a *candidate*, and the proof is
an a-posteriori bound on its residual. With any float lower-triangular L (here the banded LAPACK
factor of fl(A) - tau I in reverse Cuthill-McKee order) and the exact symmetric residual
E = A - tau I - L L^T,

.. math:: A - cI = L L^T + (\\tau - c) I + E \\succeq (\\tau - c - \\|E\\|_2)\\, I, \\qquad
          \\|E\\|_2 \\le \\|E\\|_\\infty = \\max_i \\textstyle\\sum_j |E_{ij}|,

so A - c I > 0 once a rigorous upper bound rho of ||E||_inf is < tau - c (decided over Q). rho is
assembled from quantities computed in IEEE double arithmetic (round to nearest, unit roundoff
u = 2^-53), with the standard error model fl(x op y) = (x op y)(1 + d), |d| <= u, and the inner
product bound |fl(x^T y) - x^T y| <= gamma_k |x|^T |y| (any summation order, with or without fused
multiply-adds; gamma_k = k u / (1 - k u)) plus k 2^-1074 for underflow:

* |A - fl(A)| entrywise, computed exactly over Q (fl(A) is any float rounding of A);
* |fl(fl(A)_ii - tau) - (fl(A)_ii - tau)| <= 2 u |T_ii| (T = fl(A) - tau I as computed);
* |T - C| <= (1 + 2u) |fl(T - C)| with C = fl(L L^T);
* |C - L L^T| <= 2.5 k u fl(|L| |L|^T) + 2 k 2^-1074 (k = bandwidth + 1 terms per product);
* each float row sum of the nonnegative bounds, and the final multiplications, rounded, are
  covered by the factor 1 + 4 (3 n + 8) u and the additive n (bw + 2) 8 2^-1074.

Every quantity that enters the final comparison is finite-checked; the comparison itself is exact.
The cost is that of a banded float Cholesky and two sparse products, O(n bw^2) flops, against
O(n bw^2) operations on rationals of growing size for an exact elimination. False means "not
proven" (not positive definite, too close to singular for double precision, or not symmetric).
"""

from __future__ import annotations

import math
from typing import Any

import flint
import numpy as np

from nnverify.numbers.exact import fmpq_from_float
from nnverify.tolerances import SPD_MARGIN_FLOOR, SPD_OVERFLOW_GUARD

__all__ = ["verified_pd"]

U = 2.0 ** -53
_TINY = flint.fmpq(1, 2 ** 1074)


def _up(d: flint.fmpq) -> float:
    """A float >= the nonnegative rational d."""
    f = float(d)
    while fmpq_from_float(f) < d:
        f = math.nextafter(f, math.inf)
    return f


def _entries(rows: list[dict[int, Any]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(rows, cols, float values, float upper bounds of |exact - float|), or None if not symmetric."""
    n = len(rows)
    r, c, v, err = [], [], [], []
    for i, row in enumerate(rows):
        for j, q in row.items():
            q = flint.fmpq(q)
            if not (isinstance(j, (int, np.integer)) and 0 <= j < n) or rows[j].get(i) != q:
                return None
            f = float(q)
            if not math.isfinite(f) or abs(f) > SPD_OVERFLOW_GUARD:
                return None
            r.append(i)
            c.append(j)
            v.append(f)
            err.append(_up(abs(q - fmpq_from_float(f))))
    return np.array(r, dtype=np.int64), np.array(c, dtype=np.int64), np.array(v), np.array(err)


def verified_pd(rows: list[dict[int, Any]], shift: Any = 0) -> bool:
    """Rigorous test that A - shift I is positive definite (A exact, sparse, symmetric).

    Parameters
    ----------
    rows : list of dict
        ``rows[i]`` maps column j to the exact rational entry A[i, j] (fmpq or int); both
        triangles must be given (symmetry is checked exactly).
    shift : fmpq or int
        The exact c of A - c I.

    Returns
    -------
    bool
        True only if A - c I > 0 is proven by the residual bound of the module docstring.
    """
    import scipy.linalg as sla
    import scipy.sparse as sps
    import scipy.sparse.csgraph as csg

    n = len(rows)
    if n == 0:
        return True
    c_ex = flint.fmpq(shift)
    got = _entries(rows)
    if got is None:
        return False
    r, c, v, err = got
    pat = sps.csr_matrix((np.ones(len(r)), (r, c)), shape=(n, n))
    perm = np.asarray(csg.reverse_cuthill_mckee(pat, symmetric_mode=True), dtype=np.int64)
    pos = np.empty(n, dtype=np.int64)
    pos[perm] = np.arange(n)
    pr, pc = pos[r], pos[c]
    bw = int(np.max(np.abs(pr - pc))) if len(pr) else 0
    diag = np.zeros(n)
    dmask = pr == pc
    diag[pr[dmask]] = v[dmask]
    # tau = c + g, g twice an a-priori bound of the residual (|L||L|^T)_ij <= sqrt(a_ii a_jj)
    dmax = float(np.max(np.abs(diag - float(c_ex)))) + SPD_MARGIN_FLOOR
    eA_row = np.bincount(pr, weights=err, minlength=n)
    g = 16.0 * U * ((bw + 3) * (2 * bw + 3) * dmax + abs(float(c_ex))) + 2.0 * float(np.max(eA_row)) + SPD_MARGIN_FLOOR
    tau = float(c_ex) + g
    gap = fmpq_from_float(tau) - c_ex
    if not gap > 0:
        return False
    off = ~dmask  # T = fl(A) - tau I with one rounding per diagonal entry (patterns disjoint: exact sum)
    T = (sps.csr_matrix((v[off], (pr[off], pc[off])), shape=(n, n)) + sps.diags(diag - tau)).tocsr()
    ab = np.zeros((bw + 1, n))
    lo = sps.tril(T).tocoo()
    ab[lo.row - lo.col, lo.col] = lo.data
    try:
        cb = sla.cholesky_banded(ab, lower=True, check_finite=True)
    except (np.linalg.LinAlgError, ValueError):
        return False
    lr = np.concatenate([np.arange(d, n) for d in range(bw + 1)])
    lc = np.concatenate([np.arange(0, n - d) for d in range(bw + 1)])
    lv = np.concatenate([cb[d, : n - d] for d in range(bw + 1)])
    if not np.all(np.isfinite(lv)):
        return False
    L = sps.csr_matrix((lv, (lr, lc)), shape=(n, n))
    La = abs(L)
    C = (L @ L.T).tocsr()
    Ca = (La @ La.T).tocsr()
    D = (T - C).tocsr()
    k = bw + 1
    row = (np.asarray(abs(D).sum(axis=1)).ravel() * (1.0 + 2.0 * U) + eA_row
           + (2.5 * k * U) * np.asarray(Ca.sum(axis=1)).ravel() + 2.0 * U * np.abs(T.diagonal()))
    if not np.all(np.isfinite(row)):
        return False
    rho = fmpq_from_float(float(np.max(row))) * (1 + flint.fmpq(4 * (3 * n + 8), 2 ** 53)) \
        + _TINY * (n * (bw + 2) * 8)
    return bool(rho < gap)
