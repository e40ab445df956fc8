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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnverify.tolerances import TINY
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


def solve_relaxation(problem: PsiProblem, *, extra: np.ndarray | None = None, rlt: str = "full",
                     rho: np.ndarray | None = None) -> SdpSolution:
    """Solve the Shor+RLT relaxation with cvxpy + Clarabel; only OPTIMAL is accepted.

    Raises
    ------
    SolverFailure
        If the solver status is not OPTIMAL (e.g. infeasible branch, inaccurate solution).
    """
    import cvxpy as cp

    n = problem.n
    G = problem.G if extra is None or len(extra) == 0 else np.vstack([problem.G, extra])
    if rho is None:
        rho = np.array([(int(c.delta_sq_upper.p) / int(c.delta_sq_upper.q)) for c in problem.cells])
    # scale so that the data are O(1): v = scale * u
    scale = float(max(np.sqrt(rho.max()), TINY))
    Gs = G.copy()
    Gs[:, 0] = G[:, 0] / scale
    Qt = np.zeros((n + 1, n + 1))
    Qt[1:, 1:] = problem.Q
    X = cp.Variable((n + 1, n + 1), symmetric=True)
    balls = ball_matrices(problem)
    cons = [X >> 0, X[0, 0] == 1, Gs @ X[:, 0] >= 0]
    mask = rlt_pairs(problem, G, rlt)
    rlt_con = None
    if mask.any():
        rlt_con = Gs @ X @ Gs.T >= 0
        cons.append(rlt_con)
    ball_cons = [rho[i] / scale ** 2 - cp.trace(balls[i] @ X[1:, 1:]) >= 0 for i in range(problem.n_agents)]
    cons.extend(ball_cons)
    prob = cp.Problem(cp.Maximize(cp.trace(Qt @ X)), cons)
    import warnings

    try:
        with warnings.catch_warnings():  # an inaccurate solve is rejected below by its status
            warnings.simplefilter("ignore")
            prob.solve(solver=cp.CLARABEL, max_iter=150)  # an iteration count, never seconds
    except cp.error.SolverError as exc:
        raise SolverFailure(f"Clarabel failed on the Psi relaxation: {exc}", status="SOLVER_ERROR") from None
    if prob.status != cp.OPTIMAL:
        raise SolverFailure(f"Psi relaxation: solver status {prob.status}, not OPTIMAL", status=str(prob.status))
    K = len(G)
    # multipliers in the unscaled problem: g_p scaled = g_p / scale (linear), products / scale^2
    lam = np.maximum(np.asarray(cons[2].dual_value, dtype=float).ravel(), 0.0) * scale
    Mu = np.zeros((K, K))
    if rlt_con is not None:
        Md = np.maximum(np.asarray(rlt_con.dual_value, dtype=float), 0.0)
        Mu = 0.5 * (Md + Md.T)
    nu = np.array([max(float(c.dual_value), 0.0) for c in ball_cons])
    Xv = np.asarray(X.value, dtype=float)
    Xu = Xv.copy()
    Xu[0, 1:] *= scale
    Xu[1:, 0] *= scale
    Xu[1:, 1:] *= scale ** 2
    return SdpSolution(value=float(prob.value) * scale ** 2, lam=lam, Mu=Mu, nu=nu, X=Xu,
                       status=str(prob.status), rlt=rlt)
