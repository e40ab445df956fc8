"""Certified corrected bounds for the formation problem (bounds-B), with independent checkers.

Two proven bounds on ||e|| over Psi ∩ {||e|| <= r} (proofs: ``proofs/prop2_corrected.py``):

* **Tree** (M = N - 1, Ker B = {0}): with ell <= lambda_2 (certified: B^T B - ell I is positive
  definite exactly) and r < c_1 = min_k d_k^2,
  ``||e|| <= sqrt(sum_i delta_i^2 / (ell (c_1 - r)))``; the refinement iterates
  beta <- sqrt(sum delta_i^2 / (ell (c_1 - beta))) from beta = r (each iterate is a bound).
* **Minimally rigid** (N m - M = m(m+1)/2 and R(p~) of full row rank at a rational
  near-realisation p~ of d): with s^2 <= lambda_min(R R^T)(p~) and Lam >= lambda_max(L)
  (both certified exactly), eps = ||e(p~)||, r' = r + eps, every x with ||e(x)|| <= r lies at
  distance F(x) <= rho_- or >= rho_+ from the orbit of p~ under rigid motions, where rho_-+ are
  the roots of Lam rho^2 - 2 s rho + r' = 0; on {F <= rho_-} the smallest singular value of
  R(x) is >= s_lo = s - sqrt(2 Lam) rho_- (||R(h)||_2 <= ||R(h)||_F = sqrt(2 h^T (L ⊗ I) h)),
  hence ``||e|| <= sqrt(sum_i delta_i^2) / s_lo``. Only m <= 2, where the trivial motions
  span m(m+1)/2 dimensions at every configuration with two distinct points.

Every inequality of the final chain is evaluated in ``flint.arb`` ball arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import flint
import numpy as np

from nnverify.tolerances import EIG_BACKOFF, EIG_RTOL, REALISATION_RTOL
from nnverify.numbers.exact import fmpq_from_float
import nnverify.bounds.formation_exact as X
from nnverify.bounds.formation_geom import (
    FormationData,
    edge_vectors,
    gauss_newton_realisation,
    rigidity_matrix,
)

PREC = 256


@dataclass(frozen=True)
class TreeCertificate:
    """Data of the tree bound; re-checked by :func:`verify_tree`."""

    ell: flint.fmpq  # certified lower bound of lambda_2 = lambda_min(B^T B)
    c1: Any  # min_k d_k^2 (exact)
    r_sq: Any  # r^2 (exact)
    delta_sq_sum: flint.fmpq  # >= sum_i delta_i^2
    bound: float  # closed form sqrt(sum delta^2 / (ell (c1 - r))), rounded up
    refined: float  # after the beta iteration, rounded up


@dataclass(frozen=True)
class RigidCertificate:
    """Data of the minimally-rigid bound; re-checked by :func:`verify_rigid`."""

    anchor: tuple[flint.fmpq, ...]  # p~ (flat, N m)
    s_sq: flint.fmpq  # <= lambda_min(R(p~) R(p~)^T)
    lam: flint.fmpq  # >= lambda_max(L)
    eps_sq: flint.fmpq  # ||e(p~)||^2
    r_sq: Any
    delta_sq_sum: flint.fmpq
    rho_minus: float  # upper bound of rho_-
    rho_plus: float  # lower bound of rho_+
    s_lo: float  # lower bound of the smallest singular value of R on the neighbourhood
    bound: float  # sqrt(delta_sq_sum) / s_lo, rounded up
    x0_distance: float | None  # upper bound of ||x0 - p~|| when x0 was checked


def _btb(B: np.ndarray) -> list[list[flint.fmpq]]:
    G = np.rint(B.T @ B).astype(np.int64)
    return [[flint.fmpq(int(v)) for v in row] for row in G]


def _shifted(A: list[list[flint.fmpq]], shift: flint.fmpq, sign: int) -> list[list[flint.fmpq]]:
    """sign*A - shift*I (sign=+1) or shift*I - A (sign=-1)."""
    n = len(A)
    return [[(A[i][j] if sign > 0 else -A[i][j]) - (shift if (i == j and sign > 0) else 0)
             + (shift if (i == j and sign < 0) else 0) for j in range(n)] for i in range(n)]


def certified_lower_eig(A: list[list[flint.fmpq]], guess: float) -> flint.fmpq | None:
    """A rational ell <= lambda_min(A) with A - ell I positive definite exactly, or None."""
    for shrink in EIG_BACKOFF:
        ell = fmpq_from_float(guess * (1 - shrink) if guess > 0 else guess - shrink)
        if ell <= 0:
            return None
        if X.positive_definite(_shifted(A, ell, +1)):
            return ell
    return None


def certified_upper_eig(A: list[list[flint.fmpq]], guess: float) -> flint.fmpq:
    """A rational Lam >= lambda_max(A) with Lam I - A positive definite exactly."""
    for grow in (*EIG_BACKOFF, 1.0):
        lam = fmpq_from_float(guess * (1 + grow) + grow)
        if X.positive_definite(_shifted(A, lam, -1)):
            return lam
    # Gershgorin: lambda_max <= max row sum of |a_ij| (always valid), plus one
    return max(sum((abs(v) for v in row), flint.fmpq(0)) for row in A) + 1


def _beta_chain(ell: flint.arb, c1: flint.arb, r: flint.arb, dsum: flint.arb) -> tuple[flint.arb, flint.arb]:
    closed = (dsum / (ell * (c1 - r))).sqrt()
    beta = r
    for _ in range(30):
        nb = (dsum / (ell * (c1 - beta))).sqrt()
        if not (nb.upper() < beta.upper()):
            break
        beta = flint.arb(nb.upper())
        if not (c1 > beta):
            break
    return closed, beta


def tree_certificate(F: FormationData, lambda2: float, c1: Any, r_sq: Any,
                     delta_sq_sum: flint.fmpq) -> tuple[TreeCertificate | None, str | None]:
    """Compute the tree bound, or (None, reason)."""
    if F.n_edges != F.n - 1:
        return None, f"not a tree (M = {F.n_edges} edges, N - 1 = {F.n - 1})"
    with flint.ctx.workprec(PREC):
        c1a, ra = X.arb_of(c1), X.arb_of(r_sq).sqrt()
        if not (ra < c1a):
            return None, "the initial error r is not < c_1 = min_k d_k^2 (the tree bound needs r < c_1)"
        ell = certified_lower_eig(_btb(F.B), lambda2)
        if ell is None:
            return None, "could not certify lambda_2 > 0 exactly"
        closed, beta = _beta_chain(flint.arb(ell), c1a, ra, flint.arb(delta_sq_sum))
        cert = TreeCertificate(ell=ell, c1=c1, r_sq=r_sq, delta_sq_sum=delta_sq_sum,
                               bound=X.float_up(closed), refined=X.float_up(beta))
    verify_tree(F, cert)
    return cert, None


def verify_tree(F: FormationData, cert: TreeCertificate) -> float:
    """Independent re-check of a :class:`TreeCertificate`; returns the refined bound.

    Raises
    ------
    NotCertified
        If any condition fails.
    """
    X.require(F.n_edges == F.n - 1, "tree certificate: the graph is not a tree")
    A = _btb(F.B)
    X.require(cert.ell > 0 and X.positive_definite(_shifted(A, cert.ell, +1)),
              "tree certificate: B^T B - ell I is not positive definite")
    with flint.ctx.workprec(PREC):
        c1a, ra = X.arb_of(cert.c1), X.arb_of(cert.r_sq).sqrt()
        X.require(bool(ra < c1a), "tree certificate: r < c_1 fails")
        closed, beta = _beta_chain(flint.arb(cert.ell), c1a, ra, flint.arb(cert.delta_sq_sum))
        X.require(bool(closed <= cert.bound) and bool(beta <= cert.refined),
                  "tree certificate: the stated bounds are not upper bounds")
    return cert.refined


def _exact_gram(F: FormationData, anchor: list[flint.fmpq]) -> list[list[flint.fmpq]]:
    """R(p) R(p)^T exactly: (B^T B)_{kl} <z_k, z_l>."""
    m = F.m
    z = []
    for i, j in zip(F.tails.tolist(), F.heads.tolist()):
        z.append([anchor[i * m + a] - anchor[j * m + a] for a in range(m)])
    G = np.rint(F.B.T @ F.B).astype(np.int64)
    M = F.n_edges
    out = [[flint.fmpq(0)] * M for _ in range(M)]
    for k in range(M):
        for l in range(k, M):
            if G[k, l] == 0:
                continue
            v = sum((z[k][a] * z[l][a] for a in range(m)), flint.fmpq(0)) * int(G[k, l])
            out[k][l] = v
            out[l][k] = v
    return out


def _laplacian_q(F: FormationData) -> list[list[flint.fmpq]]:
    L = np.rint(F.B @ F.B.T).astype(np.int64)
    return [[flint.fmpq(int(v)) for v in row] for row in L]


def _rigid_chain(cert_s_sq, lam, eps_sq, r_sq, dsum, x0_dist_sq):
    s = flint.arb(cert_s_sq).sqrt()
    rp = X.arb_of(r_sq).sqrt() + flint.arb(eps_sq).sqrt()
    lam_a = flint.arb(lam)
    disc = flint.arb(cert_s_sq) - lam_a * rp
    if not (disc > 0):
        return None
    sq = disc.sqrt()
    rho_minus = rp / (s + sq)
    rho_plus = (s + sq) / lam_a
    s_lo = s - (2 * lam_a).sqrt() * rho_minus  # ||R(h)||_2 <= ||R(h)||_F = sqrt(2 h^T (L⊗I) h)
    if not (s_lo > 0):
        return None
    x0_dist = None
    if x0_dist_sq is not None:
        x0_dist = X.arb_of(x0_dist_sq).sqrt()
        if not (x0_dist < rho_plus):
            return None
    bound = flint.arb(dsum).sqrt() / s_lo
    return rho_minus, rho_plus, s_lo, bound, x0_dist


def rigid_certificate(F: FormationData, start: np.ndarray, r_sq: Any, delta_sq_sum: flint.fmpq, *,
                      d2_exact: list[Any], x0_exact: list[Any] | None) -> tuple[RigidCertificate | None, str | None]:
    """Compute the minimally-rigid bound anchored at the realisation nearest ``start``."""
    n, m, M = F.n, F.m, F.n_edges
    trivial = m * (m + 1) // 2
    if m > 2:
        return None, "the rigid bound is implemented for m <= 2 (trivial motions must span m(m+1)/2 dimensions)"
    if n < m + 1 or n * m - M != trivial:
        return None, (f"not minimally rigid: M = {M} edges but N m - m(m+1)/2 = {n * m - trivial} "
                      "(the rigid bound needs independent edges that make the framework rigid)")
    if not all(isinstance(v, flint.fmpq) for v in d2_exact):
        return None, "the rigid bound needs rational d_k^2"
    p, res = gauss_newton_realisation(F, start)
    if not np.isfinite(res) or res > REALISATION_RTOL * (1.0 + float(np.max(F.d2))):
        return None, f"no realisation of the distances d found near the initial state (residual {res:.3g})"
    R = rigidity_matrix(F, edge_vectors(F, p))
    ev = np.linalg.eigvalsh(R @ R.T)
    if ev[0] <= EIG_RTOL * max(1.0, ev[-1]):
        return None, "the framework is not infinitesimally rigid at the realisation found (R R^T singular)"
    anchor = X.q_vec(p)
    s_sq = certified_lower_eig(_exact_gram(F, anchor), float(ev[0]))
    if s_sq is None:
        return None, "could not certify the smallest singular value of R at the realisation exactly"
    Lq = _laplacian_q(F)
    lam = certified_upper_eig(Lq, float(np.linalg.eigvalsh(F.B @ F.B.T)[-1]))
    e, _, _ = X.error_and_force(n, m, list(zip(F.tails.tolist(), F.heads.tolist())), d2_exact, anchor)
    eps_sq = X.sq_norm(e)
    x0_dist_sq = None
    if x0_exact is not None:
        diff = [X.exact_num(a) - b for a, b in zip(x0_exact, anchor)]
        x0_dist_sq = X.sq_norm(diff)
    with flint.ctx.workprec(PREC):
        out = _rigid_chain(s_sq, lam, eps_sq, r_sq, delta_sq_sum, x0_dist_sq)
        if out is None:
            return None, ("the initial error r is too large for the certified rigidity neighbourhood "
                          "(needs s^2 > Lam (r + eps), sigma_min(R) > 0 on it and x0 inside it)")
        rho_minus, rho_plus, s_lo, bound, x0_dist = out
        cert = RigidCertificate(anchor=tuple(anchor), s_sq=s_sq, lam=lam, eps_sq=eps_sq, r_sq=r_sq,
                                delta_sq_sum=delta_sq_sum, rho_minus=X.float_up(rho_minus),
                                rho_plus=X.float_down(rho_plus), s_lo=X.float_down(s_lo),
                                bound=X.float_up(bound),
                                x0_distance=None if x0_dist is None else X.float_up(x0_dist))
    verify_rigid(F, cert, d2_exact=d2_exact, x0_exact=x0_exact)
    return cert, None


def verify_rigid(F: FormationData, cert: RigidCertificate, *, d2_exact: list[Any],
                 x0_exact: list[Any] | None) -> float:
    """Independent re-check of a :class:`RigidCertificate`; returns its bound.

    Raises
    ------
    NotCertified
        If any condition fails.
    """
    n, m, M = F.n, F.m, F.n_edges
    X.require(n * m - M == m * (m + 1) // 2 and n >= m + 1, "rigid certificate: wrong edge count")
    anchor = list(cert.anchor)
    G = _exact_gram(F, anchor)
    X.require(cert.s_sq > 0 and X.positive_definite(_shifted(G, cert.s_sq, +1)),
              "rigid certificate: R R^T - s^2 I is not positive definite at the anchor")
    X.require(X.positive_definite(_shifted(_laplacian_q(F), cert.lam, -1)),
              "rigid certificate: Lam I - L is not positive definite")
    e, _, _ = X.error_and_force(n, m, list(zip(F.tails.tolist(), F.heads.tolist())), d2_exact, anchor)
    X.require(X.sq_norm(e) == cert.eps_sq, "rigid certificate: ||e(anchor)||^2 differs")
    x0_dist_sq = None
    if x0_exact is not None:
        x0_dist_sq = X.sq_norm([X.exact_num(a) - b for a, b in zip(x0_exact, anchor)])
    with flint.ctx.workprec(PREC):
        out = _rigid_chain(cert.s_sq, cert.lam, cert.eps_sq, cert.r_sq, cert.delta_sq_sum, x0_dist_sq)
        X.require(out is not None, "rigid certificate: the neighbourhood conditions fail")
        rho_minus, rho_plus, s_lo, bound, _ = out
        X.require(bool(rho_minus <= cert.rho_minus) and bool(rho_plus >= cert.rho_plus)
                  and bool(s_lo >= cert.s_lo) and bool(bound <= cert.bound),
                  "rigid certificate: stated radii/bounds are not implied")
    return cert.bound
