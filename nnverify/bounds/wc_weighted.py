"""Weighted spectral bound: the dual of the Shor relaxation with the ball constraints only.

For weights nu_i >= 0 with  M(nu) = diag(nu_1..nu_{N-1}) + nu_N 11^T - Lhat^{-1} >= 0
(an (N-1) x (N-1) matrix; the m coordinates decouple), every v in P satisfies

.. math:: f(v) = v^T (\\hat L^{-1}\\otimes I) v \\le \\sum_i \\nu_i \\|w_i\\|^2 \\le \\sum_i \\nu_i \\rho_i,

since w_i = E_i v lies in V_i, inside the ball of radius delta_i (rho_i >= delta_i^2). With all
nu_i = 1/lambda_2 this is the corrected (spectral) bound; optimising nu (a small SDP, Clarabel in
its conic form, status Solved only) adapts the bound to non-uniform delta_i. The rounded nu is re-verified:
nu >= 0 exactly and M(nu) > 0 by exact minors (N <= ``EXACT_MINORS_MAX_N`` of
:mod:`nnverify.bounds.wc_problem`) or the factor test of :mod:`nnverify.numbers.psd` (ball
arithmetic).
"""

from __future__ import annotations

import flint
import numpy as np

from nnverify.tolerances import WEIGHTED_PAD_RTOL
from nnverify.bounds.wc_problem import EXACT_MINORS_MAX_N
from nnverify.errors import NotCertified, SolverFailure
from nnverify.bounds.wc_problem import PsiProblem
from nnverify.numbers.psd import is_pd_by_factor, is_pd_rational


def _M_exact(problem: PsiProblem, nu: list[flint.fmpq]) -> list[list[flint.fmpq]]:
    N = problem.n_agents
    Li = problem.Lhat_inv_exact
    return [[(nu[a] if a == b else flint.fmpq(0)) + nu[N - 1] - Li[a, b] for b in range(N - 1)]
            for a in range(N - 1)]


def verify_weighted(problem: PsiProblem, nu: list) -> flint.fmpq:
    """Re-verify weights nu; returns the certified bound sum_i nu_i rho_i on max ||z||^2.

    Raises
    ------
    NotCertified
        If a weight is negative or not rational, or M(nu) is not proven positive definite.
    """
    N = problem.n_agents
    if len(nu) != N or any(not isinstance(x, flint.fmpq) or x < 0 for x in nu):
        raise NotCertified("weighted bound: need N nonnegative rational weights")
    M = _M_exact(problem, nu)
    ok = is_pd_rational(M) if N <= EXACT_MINORS_MAX_N else is_pd_by_factor(M)
    if not ok:
        raise NotCertified("weighted bound: diag(nu) + nu_N 11^T - Lhat^{-1} is not proven positive definite")
    return sum((x * c.delta_sq_upper for x, c in zip(nu, problem.cells)), flint.fmpq(0))


def weighted_bound(problem: PsiProblem, *, max_iter: int = 200, attempts: int = 5
                   ) -> tuple[flint.fmpq, list[flint.fmpq]]:
    """Optimise the weights with Clarabel and certify them; (bound on max ||z||^2, weights).

    Raises
    ------
    SolverFailure
        Solver status not OPTIMAL.
    NotCertified
        No padding of the weights passed :func:`verify_weighted`.
    """
    import clarabel
    import scipy.sparse as sps

    N = problem.n_agents
    Li = problem.Q[:: problem.dimension, :: problem.dimension]
    rho = np.array([int(c.delta_sq_upper.p) / int(c.delta_sq_upper.q) for c in problem.cells])
    scale = float(rho.max()) or 1.0
    # Clarabel's conic form: s = b - A nu with s = svec(M(nu)) in the PSD triangle cone (upper
    # triangle column by column, off-diagonal entries times sqrt 2) and s = nu >= 0
    d = N - 1
    J, I = np.nonzero(np.tril(np.ones((d, d), dtype=bool)))
    w = np.where(I == J, 1.0, np.sqrt(2.0))
    T = len(I)
    A_psd = np.zeros((T, N))
    A_psd[I == J, I[I == J]] = -1.0  # diag(nu_1..nu_{N-1})
    A_psd[:, N - 1] = -w  # nu_N 11^T
    b_psd = -Li[I, J] * w
    A = np.vstack([-np.eye(N), A_psd])
    b = np.concatenate([np.zeros(N), b_psd])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = int(max_iter)  # an iteration count, never seconds
    settings.max_threads = 1
    sol = clarabel.DefaultSolver(sps.csc_matrix((N, N)), rho / scale, sps.csc_matrix(A), b,
                                 [clarabel.NonnegativeConeT(N), clarabel.PSDTriangleConeT(d)], settings).solve()
    if str(sol.status) != "Solved":
        raise SolverFailure(f"weighted spectral bound: Clarabel status {sol.status}, not Solved",
                            status=str(sol.status))
    v = np.maximum(np.asarray(sol.x, dtype=float), 0.0)
    Mf = np.diag(v[:-1]) + v[-1] - Li
    eps = max(-float(np.linalg.eigvalsh(Mf)[0]) * 2.0, WEIGHTED_PAD_RTOL * float(np.abs(Li).max()))
    last = None
    for _ in range(attempts):
        q = [flint.fmpq(int(np.ceil((x + eps) * (1 << 40))), 1 << 40) for x in v]
        try:
            return verify_weighted(problem, q), q
        except NotCertified as exc:
            last = exc
            eps *= 10.0
    raise NotCertified(f"weighted spectral bound could not be certified: {last}")
