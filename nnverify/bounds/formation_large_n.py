"""The minimally rigid formation bound for many agents: sparse construction, exact banded tests.

Same certificate and chain as :func:`nnverify.bounds.formation_cert.rigid_certificate` (proof:
``proofs/prop2_corrected.py``): a rational near-realisation p~ of the distances, s^2 <= lambda_min of
the Gram matrix R(p~) R(p~)^T, Lam >= lambda_max(L), eps = ||e(p~)||, and the ball-arithmetic
chain giving sigma_min(R) >= s_lo on the certified neighbourhood, hence
||e|| <= sqrt(sum_i delta_i^2) / s_lo. The dense version builds the M x M Gram matrix and the
N x N Laplacian as full exact matrices and decides positive definiteness by a dense rational
LDL^T (O(M^3) operations on growing rationals); here both are sparse (edges meet only at shared
agents), the realisation is found by Gauss-Newton with a sparse solve of R R^T, and the two
exact tests G - s^2 I > 0 and Lam I - L > 0 run as fraction-free banded eliminations
(:func:`nnverify.bounds.large_n_cert.sparse_pd`).

On long strips the certificate is valid but weak: sigma_min(R) of a triangle strip falls like
N^-2 (s ~ 4e-5 at N = 1000), so the neighbourhood needs ||e(x0)|| below ~1e-10 and the bound
is large; the point of this module is that it is computable at all at that size.
"""

from __future__ import annotations

from typing import Any

import flint
import numpy as np

import nnverify.bounds.formation_exact as X
from nnverify.bounds.formation_cert import PREC, RigidCertificate, _rigid_chain
from nnverify.bounds.formation_geom import (
    FormationData,
    edge_vectors,
    gauss_newton_realisation,
)
from nnverify.bounds.large_n_cert import sparse_pd
from nnverify.numbers.exact import fmpq_from_float, to_float
from nnverify.tolerances import EIG_BACKOFF, NEWTON_RTOL, REALISATION_RTOL

__all__ = ["SPARSE_RIGID_MIN_AGENTS", "rigid_certificate_sparse", "verify_rigid_sparse"]

#: :func:`nnverify.bounds.formation.formation_bounds` uses this construction from this many agents.
SPARSE_RIGID_MIN_AGENTS = 60


def _rigidity_sparse(F: FormationData, z: np.ndarray):
    import scipy.sparse as sps

    M, m = F.n_edges, F.m
    rows = np.repeat(np.arange(M), 2 * m)
    ar = np.arange(m)
    cols = np.hstack([F.tails[:, None] * m + ar, F.heads[:, None] * m + ar]).ravel()
    vals = np.hstack([z, -z]).ravel()
    return sps.csr_matrix((vals, (rows, cols)), shape=(M, F.n * m))


def _realise(F: FormationData, x0: np.ndarray, iters: int = 60) -> tuple[np.ndarray, float]:
    """Minimum-norm Gauss-Newton steps 2 R dx = -e with a sparse solve of R R^T (damped)."""
    import scipy.sparse.linalg as spla

    def sparse_step(x: np.ndarray, e: np.ndarray) -> np.ndarray | None:
        R = _rigidity_sparse(F, edge_vectors(F, x))
        try:
            return R.T @ spla.splu((R @ R.T).tocsc()).solve(-e / 2.0)
        except RuntimeError:  # singular Gram matrix: not infinitesimally rigid here
            return None

    return gauss_newton_realisation(F, x0, iters=iters, tol=NEWTON_RTOL, step=sparse_step)


def _gram_rows(F: FormationData, anchor: list) -> list[dict[int, Any]]:
    """R(p) R(p)^T exactly, sparse: (k, l) = (B^T B)_{kl} <z_k, z_l> for edges sharing an agent."""
    m = F.m
    z = [[anchor[i * m + a] - anchor[j * m + a] for a in range(m)] for i, j in zip(F.tails.tolist(), F.heads.tolist())]
    at: dict[int, list[tuple[int, int]]] = {}
    for k, (i, j) in enumerate(zip(F.tails.tolist(), F.heads.tolist())):
        at.setdefault(i, []).append((k, 1))
        at.setdefault(j, []).append((k, -1))
    rows: list[dict[int, Any]] = [{} for _ in range(F.n_edges)]
    for inc in at.values():
        for k, sk in inc:
            for l, sl in inc:
                v = sum((z[k][a] * z[l][a] for a in range(m)), flint.fmpq(0)) * (sk * sl)
                rows[k][l] = rows[k].get(l, flint.fmpq(0)) + v
    return rows


def _laplacian_rows(F: FormationData) -> list[dict[int, Any]]:
    rows: list[dict[int, Any]] = [{} for _ in range(F.n)]
    for i, j in zip(F.tails.tolist(), F.heads.tolist()):
        for a, b in ((i, j), (j, i)):
            rows[a][a] = rows[a].get(a, flint.fmpq(0)) + 1
            rows[a][b] = rows[a].get(b, flint.fmpq(0)) - 1
    return rows


def _shift(rows: list[dict[int, Any]], t: Any, sign: int) -> list[dict[int, Any]]:
    """sign * A - t I (sign = +1) or t I - A (sign = -1), as new sparse rows."""
    out = []
    for i, r in enumerate(rows):
        nr = {j: (v if sign > 0 else -v) for j, v in r.items()}
        nr[i] = nr.get(i, flint.fmpq(0)) - t * sign
        out.append(nr)
    return out


def _extreme_eig(rows: list[dict[int, Any]], smallest: bool) -> float:
    import scipy.sparse as sps
    import scipy.sparse.linalg as spla

    n = len(rows)
    r = [i for i in range(n) for _ in rows[i]]
    c = [j for i in range(n) for j in rows[i]]
    v = [to_float(rows[i][j]) for i in range(n) for j in rows[i]]
    A = sps.csc_matrix((v, (r, c)), shape=(n, n))
    if n <= 300:
        ev = np.linalg.eigvalsh(A.toarray())
        return float(ev[0] if smallest else ev[-1])
    v0 = np.cos(0.3 * np.arange(n)) + 0.2
    if smallest:
        return float(spla.eigsh(A, k=1, sigma=0.0, which="LM", v0=v0)[0][0])
    return float(spla.eigsh(A, k=1, which="LA", v0=v0)[0][0])


def rigid_certificate_sparse(F: FormationData, start: np.ndarray, r_sq: Any, delta_sq_sum: flint.fmpq, *,
                             d2_exact: list[Any], x0_exact: list[Any] | None
                             ) -> tuple[RigidCertificate | None, str | None]:
    """The minimally-rigid bound anchored at the realisation nearest ``start`` (sparse, exact tests).

    Returns (certificate, None) or (None, reason), like
    :func:`nnverify.bounds.formation_cert.rigid_certificate`; the certificate is re-checked by
    :func:`verify_rigid_sparse` before it is returned.
    """
    n, m, M = F.n, F.m, F.n_edges
    if m > 2:
        return None, "the rigid bound is implemented for m <= 2 (trivial motions must span m(m+1)/2 dimensions)"
    if n < m + 1 or n * m - M != m * (m + 1) // 2:
        return None, f"not minimally rigid: M = {M} edges but N m - m(m+1)/2 = {n * m - m * (m + 1) // 2}"
    if not all(isinstance(v, flint.fmpq) for v in d2_exact):
        return None, "the rigid bound needs rational d_k^2"
    p, res = _realise(F, start)
    if not np.isfinite(res) or res > REALISATION_RTOL * (1.0 + float(np.max(F.d2))):
        return None, f"no realisation of the distances d found near the initial state (residual {res:.3g})"
    anchor = X.q_vec(p)
    G = _gram_rows(F, anchor)
    guess = _extreme_eig(G, smallest=True)
    if not guess > 0:
        return None, "the framework is not infinitesimally rigid at the realisation found (R R^T singular)"
    s_sq = None
    for shrink in EIG_BACKOFF:
        ell = fmpq_from_float(guess * (1 - shrink))
        if ell > 0 and sparse_pd(M, _shift(G, ell, +1)):
            s_sq = ell
            break
    if s_sq is None:
        return None, "could not certify the smallest singular value of R at the realisation exactly"
    Lr = _laplacian_rows(F)
    lmax = _extreme_eig(Lr, smallest=False)
    lam = None
    for grow in (*EIG_BACKOFF, 1.0):
        t = fmpq_from_float(lmax * (1 + grow) + grow)
        if sparse_pd(n, _shift(Lr, t, -1)):
            lam = t
            break
    if lam is None:  # Gershgorin: lambda_max(L) <= 2 max degree
        lam = 2 * max(r[i] for i, r in enumerate(Lr)) + 1
    e, _, _ = X.error_and_force(n, m, list(zip(F.tails.tolist(), F.heads.tolist())), d2_exact, anchor)
    eps_sq = X.sq_norm(e)
    x0_dist_sq = None if x0_exact is None else X.sq_norm([X.exact_num(a) - b for a, b in zip(x0_exact, anchor)])
    with flint.ctx.workprec(PREC):
        out = _rigid_chain(s_sq, lam, eps_sq, r_sq, delta_sq_sum, x0_dist_sq)
        if out is None:
            return None, ("the initial error r is too large for the certified rigidity neighbourhood "
                          "(needs s^2 > Lam (r + eps), sigma_min(R) > 0 on it and x0 inside it)")
        rho_minus, rho_plus, s_lo, bound, x0_dist = out
        cert = RigidCertificate(anchor=tuple(anchor), s_sq=s_sq, lam=lam, eps_sq=eps_sq, r_sq=r_sq,
                                delta_sq_sum=delta_sq_sum, rho_minus=X.float_up(rho_minus),
                                rho_plus=X.float_down(rho_plus), s_lo=X.float_down(s_lo), bound=X.float_up(bound),
                                x0_distance=None if x0_dist is None else X.float_up(x0_dist))
    verify_rigid_sparse(F, cert, d2_exact=d2_exact, x0_exact=x0_exact)
    return cert, None


def verify_rigid_sparse(F: FormationData, cert: RigidCertificate, *, d2_exact: list[Any],
                        x0_exact: list[Any] | None) -> float:
    """Re-check a :class:`RigidCertificate` with the sparse exact tests; returns its bound.

    Raises
    ------
    NotCertified
        If any condition fails.
    """
    n, m, M = F.n, F.m, F.n_edges
    X.require(n * m - M == m * (m + 1) // 2 and n >= m + 1, "rigid certificate: wrong edge count")
    anchor = list(cert.anchor)
    X.require(cert.s_sq > 0 and sparse_pd(M, _shift(_gram_rows(F, anchor), cert.s_sq, +1)),
              "rigid certificate: R R^T - s^2 I is not proven positive definite at the anchor")
    X.require(sparse_pd(n, _shift(_laplacian_rows(F), cert.lam, -1)),
              "rigid certificate: Lam I - L is not proven positive definite")
    e, _, _ = X.error_and_force(n, m, list(zip(F.tails.tolist(), F.heads.tolist())), d2_exact, anchor)
    X.require(X.sq_norm(e) == cert.eps_sq, "rigid certificate: ||e(anchor)||^2 differs")
    x0_dist_sq = None if x0_exact is None else X.sq_norm([X.exact_num(a) - b for a, b in zip(x0_exact, anchor)])
    with flint.ctx.workprec(PREC):
        out = _rigid_chain(cert.s_sq, cert.lam, cert.eps_sq, cert.r_sq, cert.delta_sq_sum, x0_dist_sq)
        X.require(out is not None, "rigid certificate: the neighbourhood conditions fail")
        rho_minus, rho_plus, s_lo, bound, _ = out
        X.require(bool(rho_minus <= cert.rho_minus) and bool(rho_plus >= cert.rho_plus)
                  and bool(s_lo >= cert.s_lo) and bool(bound <= cert.bound),
                  "rigid certificate: stated radii/bounds are not implied")
    return cert.bound
