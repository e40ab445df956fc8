"""Certified corrected bounds for the formation problem (bounds-B), with independent checkers.

Two proven bounds on ||e|| over Psi ∩ {||e|| <= r} (proofs: ``proofs/prop2_corrected.py``):

* **Tree** (M = N - 1, Ker B = {0}): with ell <= lambda_2 (certified: B^T B - ell I is positive
  definite exactly) and r < c_1 = min_k d_k^2,
  ``||e|| <= sqrt(sum_i delta_i^2 / (ell (c_1 - r)))``; the refinement iterates
  beta <- sqrt(sum delta_i^2 / (ell (c_1 - beta))) from beta = r (each iterate is a bound).
* **Minimally rigid** (N m - M = m(m+1)/2 and R(p~) of full row rank at a rational
  near-realisation p~ of d): with s^2 <= lambda_min(R R^T)(p~) and Lam >= lambda_max(L)
  (both proven: exact elimination over Q below 60 agents, the verified float Cholesky of
  :mod:`nnverify.certify.spd` from 60 on), eps = ||e(p~)||, r' = r + eps, every x with ||e(x)|| <= r lies at
  distance F(x) <= rho_- or >= rho_+ from the orbit of p~ under rigid motions, where rho_-+ are
  the roots of Lam rho^2 - 2 s rho + r' = 0; on {F <= rho_-} the smallest singular value of
  R(x) is >= s_lo = s - sqrt(2 Lam) rho_- (||R(h)||_2 <= ||R(h)||_F = sqrt(2 h^T (L ⊗ I) h)),
  hence ``||e|| <= sqrt(sum_i delta_i^2) / s_lo``. Only m <= 2, where the trivial motions
  span m(m+1)/2 dimensions at every configuration with two distinct points.

Every inequality of the final chain is evaluated in ``flint.arb`` ball arithmetic. One
construction and one checker serve every size (:func:`rigid_certificate`, :func:`verify_rigid`,
``large=`` picks the steps); :mod:`nnverify.bounds.formation_large_n` is its large-N face.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import flint
import numpy as np

import nnverify.bounds.formation_exact as X
from nnverify.bounds._determinism import single_threaded
from nnverify.bounds.formation_geom import (
    FormationData,
    edge_vectors,
    gauss_newton_realisation,
    rigidity_matrix,
)
from nnverify.bounds.large_n_cert import sparse_pd
from nnverify.certify.spd import verified_pd
from nnverify.numbers.exact import fmpq_from_float
from nnverify.tolerances import EIG_BACKOFF, EIG_RTOL, REALISATION_RTOL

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


# --- the minimally rigid bound: one construction and one checker for every size ------------------
#
# Both sizes build the exact Gram matrix R(p~) R(p~)^T and the Laplacian as sparse rational rows
# (edges meet only at shared agents). Below SPARSE_RIGID_MIN_AGENTS agents the realisation is a
# dense least-squares Gauss-Newton, the eigenvalue guesses are dense, and positive definiteness is
# decided exactly (fraction-free banded elimination, large_n_cert.sparse_pd). From that size on the
# steps are sparse (a sparse solve of R R^T, shift-invert Lanczos) and positive definiteness is
# proven by the verified float Cholesky of nnverify.certify.spd (an a-posteriori residual bound,
# decided over Q), whose cost does not grow with the size of the rationals.

#: From this many agents the rigid bound uses sparse steps and the verified float PD test.
SPARSE_RIGID_MIN_AGENTS = 60


def _is_large(F: FormationData, large: bool | None) -> bool:
    return F.n >= SPARSE_RIGID_MIN_AGENTS if large is None else bool(large)


def _rigidity_sparse(F: FormationData, z: np.ndarray):
    import scipy.sparse as sps

    M, m = F.n_edges, F.m
    rows = np.repeat(np.arange(M), 2 * m)
    ar = np.arange(m)
    cols = np.hstack([F.tails[:, None] * m + ar, F.heads[:, None] * m + ar]).ravel()
    vals = np.hstack([z, -z]).ravel()
    return sps.csr_matrix((vals, (rows, cols)), shape=(M, F.n * m))


def _sparse_step(F: FormationData):
    """The minimum-norm Gauss-Newton step 2 R dx = -e by a sparse LU of R R^T (None: singular)."""
    import scipy.sparse.linalg as spla

    def step(x: np.ndarray, e: np.ndarray) -> np.ndarray | None:
        R = _rigidity_sparse(F, edge_vectors(F, x))
        try:
            return R.T @ spla.splu((R @ R.T).tocsc()).solve(-e / 2.0)
        except RuntimeError:  # singular Gram matrix: not infinitesimally rigid here
            return None

    return step


def _gram_rows(F: FormationData, anchor: list) -> list[dict[int, Any]]:
    """R(p) R(p)^T exactly, sparse: (k, l) = (B^T B)_{kl} <z_k, z_l> for edges sharing an agent."""
    m = F.m
    ends = list(zip(F.tails.tolist(), F.heads.tolist()))
    z = [[anchor[i * m + a] - anchor[j * m + a] for a in range(m)] for i, j in ends]
    at: dict[int, list[tuple[int, int]]] = {}
    for k, (i, j) in enumerate(ends):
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


def _pd_shifted(rows: list[dict[int, Any]], t: Any, sign: int, large: bool) -> bool:
    """Proof that A - t I (sign = +1) or t I - A (sign = -1) is positive definite."""
    if large:
        return verified_pd(rows if sign > 0 else [{j: -v for j, v in r.items()} for r in rows], t * sign)
    shifted = []
    for i, r in enumerate(rows):
        nr = {j: (v if sign > 0 else -v) for j, v in r.items()}
        nr[i] = nr.get(i, flint.fmpq(0)) - t * sign
        shifted.append(nr)
    return sparse_pd(len(rows), shifted)


def _eig_guesses(F: FormationData, p: np.ndarray, large: bool) -> tuple[float, float, float]:
    """Float (lambda_min, lambda_max) of R(p) R(p)^T and lambda_max(L): starting guesses only."""
    if not large:
        R = rigidity_matrix(F, edge_vectors(F, p))
        ev = np.linalg.eigvalsh(R @ R.T)
        return float(ev[0]), float(ev[-1]), float(np.linalg.eigvalsh(F.B @ F.B.T)[-1])
    import scipy.sparse as sps
    import scipy.sparse.linalg as spla

    R = _rigidity_sparse(F, edge_vectors(F, p))
    G = (R @ R.T).tocsc()
    n = G.shape[0]
    v0 = np.cos(0.3 * np.arange(n)) + 0.2
    try:
        lo = float(spla.eigsh(G, k=1, sigma=0.0, which="LM", v0=v0)[0][0])
    except RuntimeError:  # exactly singular factorisation
        lo = 0.0
    hi = float(np.max(np.asarray(abs(G).sum(axis=1))))  # Gershgorin: lambda_max <= max row sum
    Bs = sps.csr_matrix(F.B)
    Lf = (Bs @ Bs.T).tocsc()
    try:
        lmax = float(spla.eigsh(Lf, k=1, which="LA", v0=np.cos(0.7 * np.arange(F.n)) + 0.2)[0][0])
    except RuntimeError:  # no convergence: Gershgorin (2 max degree), certified like any guess
        lmax = float(np.max(np.asarray(abs(Lf).sum(axis=1))))
    return lo, hi, lmax


def _lower_s_sq(G: list[dict[int, Any]], guess: float, large: bool) -> flint.fmpq | None:
    """A rational s^2 <= lambda_min(G) with G - s^2 I proven positive definite, or None."""
    for shrink in EIG_BACKOFF:
        ell = fmpq_from_float(guess * (1 - shrink))
        if ell > 0 and _pd_shifted(G, ell, +1, large):
            return ell
    return None


def _upper_lam(Lr: list[dict[int, Any]], guess: float, large: bool) -> flint.fmpq:
    """A rational Lam >= lambda_max(L) with Lam I - L proven positive definite."""
    for grow in (*EIG_BACKOFF, 1.0):
        lam = fmpq_from_float(guess * (1 + grow) + grow)
        if _pd_shifted(Lr, lam, -1, large):
            return lam
    return max(sum((abs(v) for v in r.values()), flint.fmpq(0)) for r in Lr) + 1  # Gershgorin


def _exact_errors(F: FormationData, anchor: list, d2_exact: list[Any], x0_exact: list[Any] | None) -> tuple[Any, Any]:
    """(||e(p~)||^2, ||x0 - p~||^2 or None), exactly."""
    e, _, _ = X.error_and_force(F.n, F.m, list(zip(F.tails.tolist(), F.heads.tolist())), d2_exact, anchor)
    x0_dist_sq = None
    if x0_exact is not None:
        x0_dist_sq = X.sq_norm([X.exact_num(a) - b for a, b in zip(x0_exact, anchor)])
    return X.sq_norm(e), x0_dist_sq


@single_threaded
def rigid_certificate(F: FormationData, start: np.ndarray, r_sq: Any, delta_sq_sum: flint.fmpq, *,
                      d2_exact: list[Any], x0_exact: list[Any] | None, large: bool | None = None
                      ) -> tuple[RigidCertificate | None, str | None]:
    """The minimally-rigid bound anchored at the realisation nearest ``start``, or (None, reason).

    ``large`` selects the sparse steps and the verified float PD test (default: from
    :data:`SPARSE_RIGID_MIN_AGENTS` agents on); the certificate is re-checked by
    :func:`verify_rigid` with the same test before it is returned.
    """
    n, m, M = F.n, F.m, F.n_edges
    trivial = m * (m + 1) // 2
    big = _is_large(F, large)
    if m > 2:
        return None, "the rigid bound is implemented for m <= 2 (trivial motions must span m(m+1)/2 dimensions)"
    if n < m + 1 or n * m - M != trivial:
        return None, (f"not minimally rigid: M = {M} edges but N m - m(m+1)/2 = {n * m - trivial} "
                      "(the rigid bound needs independent edges that make the framework rigid)")
    if not all(isinstance(v, flint.fmpq) for v in d2_exact):
        return None, "the rigid bound needs rational d_k^2"
    p, res = gauss_newton_realisation(F, start, step=_sparse_step(F) if big else None)
    if not np.isfinite(res) or res > REALISATION_RTOL * (1.0 + float(np.max(F.d2))):
        return None, f"no realisation of the distances d found near the initial state (residual {res:.3g})"
    lo, hi, lmax = _eig_guesses(F, p, big)
    if lo <= EIG_RTOL * max(1.0, hi):
        return None, "the framework is not infinitesimally rigid at the realisation found (R R^T singular)"
    anchor = X.q_vec(p)
    s_sq = _lower_s_sq(_gram_rows(F, anchor), lo, big)
    if s_sq is None:
        return None, "could not certify the smallest singular value of R at the realisation exactly"
    lam = _upper_lam(_laplacian_rows(F), lmax, big)
    eps_sq, x0_dist_sq = _exact_errors(F, anchor, d2_exact, x0_exact)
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
    verify_rigid(F, cert, d2_exact=d2_exact, x0_exact=x0_exact, large=big)
    return cert, None


@single_threaded
def verify_rigid(F: FormationData, cert: RigidCertificate, *, d2_exact: list[Any],
                 x0_exact: list[Any] | None, large: bool | None = None) -> float:
    """Independent re-check of a :class:`RigidCertificate`; returns its bound.

    The two matrix inequalities are proven exactly (small systems) or by the verified float
    Cholesky of :func:`nnverify.certify.spd.verified_pd` (``large``, default from
    :data:`SPARSE_RIGID_MIN_AGENTS` agents); e(p~) and ||x0 - p~|| are exact, the chain is in
    ball arithmetic.

    Raises
    ------
    NotCertified
        If any condition fails.
    """
    n, m, M = F.n, F.m, F.n_edges
    big = _is_large(F, large)
    X.require(n * m - M == m * (m + 1) // 2 and n >= m + 1, "rigid certificate: wrong edge count")
    anchor = list(cert.anchor)
    X.require(len(anchor) == n * m, "rigid certificate: the anchor has the wrong length")
    X.require(cert.s_sq > 0 and _pd_shifted(_gram_rows(F, anchor), cert.s_sq, +1, big),
              "rigid certificate: R R^T - s^2 I is not proven positive definite at the anchor")
    X.require(_pd_shifted(_laplacian_rows(F), cert.lam, -1, big),
              "rigid certificate: Lam I - L is not proven positive definite")
    eps_sq, x0_dist_sq = _exact_errors(F, anchor, d2_exact, x0_exact)
    X.require(eps_sq == cert.eps_sq, "rigid certificate: ||e(anchor)||^2 differs")
    with flint.ctx.workprec(PREC):
        out = _rigid_chain(cert.s_sq, cert.lam, cert.eps_sq, cert.r_sq, cert.delta_sq_sum, x0_dist_sq)
        X.require(out is not None, "rigid certificate: the neighbourhood conditions fail")
        rho_minus, rho_plus, s_lo, bound, _ = out
        X.require(bool(rho_minus <= cert.rho_minus) and bool(rho_plus >= cert.rho_plus)
                  and bool(s_lo >= cert.s_lo) and bool(bound <= cert.bound),
                  "rigid certificate: stated radii/bounds are not implied")
    return cert.bound
