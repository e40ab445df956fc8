"""Exact certificates for the SDP upper bound, and their independent re-verification.

A certificate is rational data (t, lambda >= 0, Mu >= 0 symmetric, nu >= 0, cuts) with which
S = t e0 e0^T - Qtilde - sym(G^T lambda e0^T) - G^T Mu G - sum_i nu_i (rho_i e0 e0^T - Etilde_i)
is positive definite; then f(v) <= t for every v in P (intersected with the cuts), see
:mod:`.wc_sdp`. The verifier recomputes S from the *problem's* exact data (cell inequalities,
Lhat^{-1}, rho_i) and the certificate's multipliers only, and checks S > 0 by an LDL^T
factorisation with every pivot proven positive: in exact rationals (``fmpq``) for small rational
problems (n <= EXACT_MAX_N); otherwise in ball arithmetic (``arb``, 256 bits; algebraic inputs enclosed from 80-digit sympy
evaluations with a 1e-70 radius) for algebraic cells.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import flint
import numpy as np

from nnverify.tolerances import DROP_RTOL, SDP_PAD_RTOL
from nnverify.errors import NotCertified
from nnverify.bounds.wc_problem import PsiProblem
from nnverify.numbers.psd import is_pd_ldl, is_pd_rational
from nnverify.bounds.wc_sdp import SdpSolution, ball_matrices
from nnverify.numbers.sign import ball


@dataclass(frozen=True)
class SdpCertificate:
    """Rational multipliers proving f(v) <= t on P ∩ {cuts}.

    Attributes
    ----------
    t : flint.fmpq
        The certified bound on ||z||^2.
    lam : list of fmpq
        One per constraint row (cells first, then cuts).
    Mu : dict[(p, q), fmpq]
        Nonzero RLT multipliers, p <= q (the symmetric matrix's upper triangle, off-diagonal
        entries counted twice).
    nu : list of fmpq
        Ball multipliers, one per agent.
    cuts : list of (agent, c, s)
        Extra constraints s - <c, w_agent> >= 0 with rational c, s (branch-and-bound).
    """

    t: Any
    lam: list
    Mu: dict
    nu: list
    cuts: tuple = ()
    meta: dict = field(default_factory=dict)


def _q(x: float, bits: int = 36) -> flint.fmpq:
    return flint.fmpq(int(round(x * (1 << bits))), 1 << bits)


def cut_row_float(problem: PsiProblem, agent: int, c, s) -> np.ndarray:
    """The G row of the cut s - <c, w_agent> >= 0 (float)."""
    N, m, n = problem.n_agents, problem.dimension, problem.n
    cf = np.array([(int(ci.p) / int(ci.q)) for ci in c])
    r = np.zeros(n + 1)
    r[0] = (int(s.p) / int(s.q))
    if agent < N - 1:
        r[1 + agent * m: 1 + (agent + 1) * m] = -cf
    else:
        for k in range(N - 1):
            r[1 + k * m: 1 + (k + 1) * m] = cf
    return r


#: Largest reduced dimension n whose certificates are checked in exact rationals by default;
#: larger ones use 256-bit ball arithmetic (rigorous enclosures; exact rationals grow too long).
EXACT_MAX_N = 10


class _Field:
    """Exact (fmpq) or ball (arb) arithmetic for the verifier."""

    def __init__(self, problem: PsiProblem, exact: bool | None = None):
        rational = problem.arithmetic == "rational"
        if exact is None:
            exact = rational and problem.n <= EXACT_MAX_N
        self.exact = bool(exact) and rational

    def num(self, x):
        if self.exact:
            return x if isinstance(x, flint.fmpq) else flint.fmpq(int(x))
        if isinstance(x, flint.fmpq):
            return flint.arb(x.p) / flint.arb(x.q)
        if isinstance(x, int):
            return flint.arb(x)
        return ball(x, 300)

    def zero(self):
        return flint.fmpq(0) if self.exact else flint.arb(0)

    def positive(self, x) -> bool:
        return bool(x > 0)


def _exact_G(problem: PsiProblem, F: _Field, cuts) -> list[list[Any]]:
    N, m, n = problem.n_agents, problem.dimension, problem.n
    rows = []
    entries = []
    for i, cell in enumerate(problem.cells):
        for a, b in zip(cell.A_exact, cell.b_exact):
            entries.append((i, [F.num(c) for c in a], F.num(b)))
    for agent, c, s in cuts:
        entries.append((int(agent), [F.num(ci) for ci in c], F.num(s)))
    for i, a, b in entries:
        r = [F.zero() for _ in range(n + 1)]
        r[0] = b
        for k in range(N - 1):
            if i < N - 1 and k != i:
                continue
            for d in range(m):
                r[1 + k * m + d] = -a[d] if i < N - 1 else a[d]
        rows.append(r)
    return rows


def residual_matrix(problem: PsiProblem, cert: SdpCertificate, exact: bool | None = None
                    ) -> tuple[list[list[Any]], _Field]:
    """S of the module docstring, computed exactly (fmpq) or in ball arithmetic (arb)."""
    F = _Field(problem, exact)
    N, m, n = problem.n_agents, problem.dimension, problem.n
    G = _exact_G(problem, F, cert.cuts)
    K = len(G)
    if len(cert.lam) != K or len(cert.nu) != N:
        raise NotCertified(f"certificate has {len(cert.lam)} linear / {len(cert.nu)} ball multipliers, "
                           f"the problem needs {K} / {N}")
    for val in list(cert.lam) + list(cert.nu) + list(cert.Mu.values()):
        if not isinstance(val, flint.fmpq) or val < 0:
            raise NotCertified(f"certificate multiplier {val!r} is not a nonnegative rational")
    d = n + 1
    Mat = flint.fmpq_mat if F.exact else flint.arb_mat
    Gm = Mat(G) if K else None
    # the RLT term sum_{p<=q} mu_pq g_p g_q as G^T Mu G with the symmetric Mu (off-diagonal halves)
    Msym = [[F.zero() for _ in range(K)] for _ in range(K)]
    for (p, q), mu in cert.Mu.items():
        if not (0 <= p <= q < K):
            raise NotCertified(f"certificate RLT index ({p}, {q}) out of range")
        w = F.num(mu)
        if p == q:
            Msym[p][p] += w
        else:
            Msym[p][q] += w / 2
            Msym[q][p] += w / 2
    GMG = (Gm.transpose() * Mat(Msym) * Gm) if K else None
    lamG = (Mat([[F.num(x) for x in cert.lam]]) * Gm) if K else None
    S = [[(-GMG[j, k] if K else F.zero()) for k in range(d)] for j in range(d)]
    S[0][0] += F.num(cert.t)
    Li = problem.Lhat_inv_exact
    for a in range(N - 1):
        for b in range(N - 1):
            q = F.num(Li[a, b])
            if q == 0:
                continue
            for dd in range(m):
                S[1 + a * m + dd][1 + b * m + dd] -= q
    if K:
        for j in range(d):
            S[0][j] -= lamG[0, j] / 2
            S[j][0] -= lamG[0, j] / 2
    for i, c in enumerate(problem.cells):
        nui = F.num(cert.nu[i])
        if nui == 0:
            continue
        S[0][0] -= nui * F.num(c.delta_sq_upper)
        if i < N - 1:
            for d in range(m):
                S[1 + i * m + d][1 + i * m + d] += nui
        else:
            for a in range(N - 1):
                for b in range(N - 1):
                    for d in range(m):
                        S[1 + a * m + d][1 + b * m + d] += nui
    return S, F


def is_positive_definite(S: list[list[Any]], F: _Field) -> bool:
    """S > 0: fraction-free LU minors for fmpq (exact), LDL^T in ball arithmetic for arb."""
    return is_pd_rational(S) if F.exact else is_pd_ldl(S)


def verify_certificate(problem: PsiProblem, cert: SdpCertificate, *, exact: bool | None = None) -> flint.fmpq:
    """Independent re-verification; returns t (an upper bound on ||z||^2 over P ∩ cuts).

    ``exact``: True = fmpq LDL (rational cells only), False = 256-bit ball arithmetic, None =
    exact when the problem is rational and n <= EXACT_MAX_N.

    Raises
    ------
    NotCertified
        If a multiplier is negative or not rational, or S is not proven positive definite.
    """
    if not isinstance(cert, SdpCertificate):
        raise NotCertified(f"expected an SdpCertificate, got {type(cert).__name__}")
    if not isinstance(cert.t, flint.fmpq):
        raise NotCertified("certificate bound t is not a rational")
    prev = flint.ctx.prec
    flint.ctx.prec = 256
    try:
        S, F = residual_matrix(problem, cert, exact)
        ok = is_positive_definite(S, F)
    finally:
        flint.ctx.prec = prev
    if not ok:
        raise NotCertified("the residual matrix S of the SDP certificate is not positive definite")
    return cert.t


def round_certificate(problem: PsiProblem, sol: SdpSolution, *, cuts=(), attempts: int = 6) -> SdpCertificate:
    """Rationalise the solver's multipliers and pad them until the exact check passes.

    The padding adds eps to every nu_i (eps times a PSD matrix >= eps I on the v-block) and
    eps (1 + sum rho_i) to t, which moves S by at least eps I; eps starts above the float
    residual's most negative eigenvalue and grows tenfold per failed attempt.

    Raises
    ------
    NotCertified
        If no attempt passes :func:`verify_certificate`.
    """
    K = len(sol.lam)
    lam = [_q(max(x, 0.0)) for x in sol.lam]
    Mu: dict[tuple[int, int], flint.fmpq] = {}
    thr = DROP_RTOL * max(1.0, float(np.abs(sol.Mu).max()) if sol.Mu.size else 1.0)
    for p in range(K):
        for q in range(p, K):
            val = sol.Mu[p, q] * (1 if p == q else 2)
            if val > thr:
                Mu[(p, q)] = _q(val)
    nu0 = [_q(max(x, 0.0)) for x in sol.nu]
    rho = [c.delta_sq_upper for c in problem.cells]
    t0 = _q(sol.value, 40) + flint.fmpq(1, 1 << 40)
    # float residual for the padding size
    Sf = _float_residual(problem, sol, lam, Mu, nu0, t0, cuts)
    eig = float(np.linalg.eigvalsh(Sf).min())
    eps = max(-eig * 2.0, SDP_PAD_RTOL * max(1.0, abs(sol.value)))
    sum_rho = sum(rho, flint.fmpq(0))
    last = None
    for _ in range(attempts):
        e = _q(eps, 50) + flint.fmpq(1, 1 << 50)
        cert = SdpCertificate(t=t0 + e * (1 + sum_rho), lam=lam, Mu=Mu, nu=[x + e for x in nu0],
                              cuts=tuple(cuts), meta={"eps": float(e), "rlt": sol.rlt, "solver_value": sol.value})
        try:
            verify_certificate(problem, cert)
            return cert
        except NotCertified as exc:
            last = exc
            eps *= 10.0
    raise NotCertified(f"could not certify the SDP bound after {attempts} paddings: {last}")


def _float_residual(problem, sol, lam, Mu, nu, t, cuts) -> np.ndarray:
    n = problem.n
    G = problem.G
    if cuts:
        G = np.vstack([G] + [cut_row_float(problem, a, c, s)[None, :] for a, c, s in cuts])
    lamf = np.array([(int(x.p) / int(x.q)) for x in lam])
    Muf = np.zeros((len(G), len(G)))
    for (p, q), v in Mu.items():
        fv = (int(v.p) / int(v.q))
        if p == q:
            Muf[p, p] = fv
        else:
            Muf[p, q] = Muf[q, p] = fv / 2
    S = np.zeros((n + 1, n + 1))
    S[0, 0] = (int(t.p) / int(t.q))
    S[1:, 1:] -= problem.Q
    S[0, :] -= lamf @ G / 2
    S[:, 0] -= lamf @ G / 2
    S -= G.T @ Muf @ G
    balls = ball_matrices(problem)
    for i, c in enumerate(problem.cells):
        nui = (int(nu[i].p) / int(nu[i].q))
        S[0, 0] -= nui * (int(c.delta_sq_upper.p) / int(c.delta_sq_upper.q))
        S[1:, 1:] += nui * balls[i]
    return S
