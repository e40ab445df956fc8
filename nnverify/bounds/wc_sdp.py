"""Semidefinite upper bound for max f(v) = v^T Q v over P (Shor lifting + RLT products).

Lift X = [[1, v^T], [v, V]] >= 0 (PSD). Valid constraints on P, written through the rows G_p of
g_p(v) = G_p [1; v] >= 0:

* linear:  G X e_0 >= 0;
* RLT:     (G X G^T)_{pq} >= 0, the lifted products g_p g_q >= 0;
* ball:    rho_i - tr(E_i V E_i^T) >= 0, from V_i inside the ball of radius delta_i
  (rho_i >= delta_i^2 rational).

The dual multipliers (lambda, Mu, nu) and value t give the quadratic identity

.. math:: t - f(v) - \\sum_p \\lambda_p g_p - \\sum_{pq} M_{pq} g_p g_q
          - \\sum_i \\nu_i (\\rho_i - \\|E_i v\\|^2) = [1; v]^T S [1; v],

and S >= 0 proves f <= t on P. :mod:`.wc_certificate` rebuilds S exactly and checks it.

The relaxation is handed to Clarabel in its own conic form (the variable is svec(X)), built here
with numpy: a modelling layer (cvxpy) cost 3-5x the solve itself on these small problems.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnverify.tolerances import SDP_RESCUE_REG, SDP_SOLVER_RTOL, TINY
from nnverify.errors import SolverFailure
from nnverify.bounds.wc_problem import PsiProblem


@dataclass(frozen=True)
class SdpSolution:
    """Float solution of the relaxation (not yet a certificate)."""

    value: float
    lam: np.ndarray
    Mu: np.ndarray
    nu: np.ndarray
    X: np.ndarray
    status: str
    rlt: str


def ball_matrices(problem: PsiProblem) -> list[np.ndarray]:
    """E_i^T E_i in reduced coordinates (n x n), one per agent."""
    N, m, n = problem.n_agents, problem.dimension, problem.n
    out = []
    for i in range(N):
        if i < N - 1:
            E = np.zeros((m, n))
            E[:, i * m:(i + 1) * m] = np.eye(m)
        else:
            E = np.kron(np.ones((1, N - 1)), np.eye(m))
        out.append(E.T @ E)
    return out


def rlt_pairs(problem: PsiProblem, G: np.ndarray, mode: str) -> np.ndarray:
    """0/1 mask of the products g_p g_q kept: 'full', or 'none' (Shor + ball only)."""
    K = len(G)
    if mode == "full":
        return np.ones((K, K), dtype=bool)
    if mode == "none":
        return np.zeros((K, K), dtype=bool)
    raise ValueError(mode)


#: Clarabel settings tried in turn until the status is Solved: tolerances SDP_SOLVER_RTOL (the
#: certificate is padded by the float residual and re-verified exactly), then the same with a larger
#: static regularisation SDP_RESCUE_REG (rescues the rare step-length stalls that end in AlmostSolved).
_SETTINGS: tuple[dict, ...] = (
    {"tol_gap_abs": SDP_SOLVER_RTOL, "tol_gap_rel": SDP_SOLVER_RTOL, "tol_feas": SDP_SOLVER_RTOL},
    {"tol_gap_abs": SDP_SOLVER_RTOL, "tol_gap_rel": SDP_SOLVER_RTOL, "tol_feas": SDP_SOLVER_RTOL,
     "static_regularization_constant": SDP_RESCUE_REG},
)


def _svec_index(d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows I, columns J (I <= J) of Clarabel's svec order (upper triangle, column by column) and
    the weights (1 on the diagonal, sqrt 2 off it) with which tr(C X) = sum_k C_{I_k J_k} w_k x_k."""
    J, I = np.nonzero(np.tril(np.ones((d, d), dtype=bool)))  # column-major upper triangle = row-major lower
    w = np.where(I == J, 1.0, np.sqrt(2.0))
    return I, J, w


def _lifted_rows(Gs: np.ndarray, pairs: tuple[np.ndarray, np.ndarray], I: np.ndarray, J: np.ndarray,
                 w: np.ndarray) -> np.ndarray:
    """Rows of tr(sym(g_p g_q^T) X) in the svec variable, one per pair (p, q)."""
    P, Qi = pairs
    return 0.5 * (Gs[P][:, I] * Gs[Qi][:, J] + Gs[P][:, J] * Gs[Qi][:, I]) * w


def solve_relaxation(problem: PsiProblem, *, extra: np.ndarray | None = None, rlt: str = "full",
                     rho: np.ndarray | None = None, max_iter: int = 150) -> SdpSolution:
    """Solve the Shor+RLT relaxation with Clarabel (conic form built here); only status Solved is accepted.

    The variable is svec(X) (Clarabel's scaled upper triangle), constraints in the order: X_00 = 1
    (zero cone), linear rows, RLT products g_p g_q (p <= q), ball rows (nonnegative cone), X >= 0
    (PSD triangle cone). The multipliers of the nonnegative rows are Clarabel's dual z.
    ``max_iter`` is an iteration count, never seconds.

    Raises
    ------
    SolverFailure
        If the solver status is not Solved (e.g. infeasible branch, inaccurate solution).
    """
    import clarabel
    import scipy.sparse as sps

    n = problem.n
    d = n + 1
    G = problem.G if extra is None or len(extra) == 0 else np.vstack([problem.G, extra])
    if rho is None:
        rho = np.array([(int(c.delta_sq_upper.p) / int(c.delta_sq_upper.q)) for c in problem.cells])
    # scale so that the data are O(1): v = scale * u
    scale = float(max(np.sqrt(rho.max()), TINY))
    Gs = G.copy()
    Gs[:, 0] = G[:, 0] / scale
    K = len(G)
    I, J, w = _svec_index(d)
    T = len(I)
    Qt = np.zeros((d, d))
    Qt[1:, 1:] = problem.Q
    cost = -Qt[I, J] * w  # minimise -tr(Qt X)
    e0 = np.zeros(T)
    e0[(I == 0) & (J == 0)] = 1.0
    e0v = np.zeros((1, d))
    e0v[0, 0] = 1.0
    GE = np.vstack([Gs, e0v])
    lin = _lifted_rows(GE, (np.arange(K), np.full(K, K)), I, J, w)  # (Gs X e0)_p = tr(sym(g_p e0^T) X)
    mask = rlt_pairs(problem, G, rlt)
    # the squares g_p^2 >= 0 are implied by X >= 0 (g_p^T X g_p >= 0): only the products p < q
    pairs = np.nonzero(np.triu(mask, 1))
    rlt_rows = _lifted_rows(Gs, pairs, I, J, w) if len(pairs[0]) else np.zeros((0, T))
    balls = ball_matrices(problem)
    Bfull = np.zeros((problem.n_agents, T))
    sel = (I > 0) & (J > 0)
    for i, B in enumerate(balls):
        Bfull[i, sel] = B[I[sel] - 1, J[sel] - 1] * w[sel]
    # rows of A x + s = b: s = b - A x in the cone
    A = np.vstack([e0[None, :], -lin, -rlt_rows, Bfull, -np.eye(T)])
    b = np.concatenate([[1.0], np.zeros(K), np.zeros(len(rlt_rows)), rho / scale ** 2, np.zeros(T)])
    cones = [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(K + len(rlt_rows) + problem.n_agents),
             clarabel.PSDTriangleConeT(d)]
    sol = None
    for attempt in _SETTINGS:  # a fixed sequence of settings (counts and constants, never seconds)
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.max_iter = int(max_iter)
        settings.max_threads = 1
        for key, val in attempt.items():
            setattr(settings, key, val)
        sol = clarabel.DefaultSolver(sps.csc_matrix((T, T)), cost, sps.csc_matrix(A), b, cones, settings).solve()
        if str(sol.status) == "Solved":
            break
    status = str(sol.status)
    if status != "Solved":
        raise SolverFailure(f"Psi relaxation: Clarabel status {status}, not Solved", status=status)
    z = np.asarray(sol.z, dtype=float)
    x = np.asarray(sol.x, dtype=float)
    # multipliers in the unscaled problem: g_p scaled = g_p / scale (linear), products / scale^2
    lam = np.maximum(z[1:1 + K], 0.0) * scale
    zr = np.maximum(z[1 + K:1 + K + len(rlt_rows)], 0.0)
    Mu = np.zeros((K, K))
    Mu[pairs] = zr
    Mu = np.where(np.eye(K, dtype=bool), Mu, 0.5 * (Mu + Mu.T))
    nu = np.maximum(z[1 + K + len(rlt_rows):1 + K + len(rlt_rows) + problem.n_agents], 0.0)
    Xv = np.zeros((d, d))
    Xv[I, J] = x / w
    Xv = Xv + np.triu(Xv, 1).T
    Xu = Xv.copy()
    Xu[0, 1:] *= scale
    Xu[1:, 0] *= scale
    Xu[1:, 1:] *= scale ** 2
    return SdpSolution(value=-float(sol.obj_val) * scale ** 2, lam=lam, Mu=Mu, nu=nu, X=Xu,
                       status=status, rlt=rlt)
