"""Float linear programs behind :func:`nnverify.geometry.assumption.check_a1`, via HiGHS or cvxpy+Clarabel.

Two programs, both always feasible and bounded, so only an OPTIMAL status is accepted:

* the *separation LP*  ``max -<c, sum_j u_j>  s.t. <c, u_j> <= 0 for all j,  -1 <= c <= 1``
  (m variables, one row per action).  Its optimum is 0 iff no c has <c, u_j> <= 0 for all j with
  one strict, i.e. (for rank U = m) iff (A1) holds; otherwise c is a separating direction.
  (Its LP dual yields y >= 0 with sum (y_j + 1) u_j = 0: strictly positive weights.)
* the *support LP* ``max s  s.t. sum_j lambda_j u_j = s d, sum_j lambda_j = 1, lambda >= 0``:
  the farthest point of conv(U) along d; a vertex solution uses at most m + 1 points.

Both are solved on U scaled to max |entry| = 1 (the answers are scale-invariant).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnverify.tolerances import SEPARATION_THRESHOLD
from nnverify.errors import InvalidInput, SolverFailure

__all__ = ["SEPARATION_THRESHOLD", "SOLVERS", "SeparationLP", "separation_lp", "support_lp"]

SOLVERS = ("highs", "cvxpy")
# SEPARATION_THRESHOLD (named in nnverify.tolerances): separation optimum, relative to
# sum_j ||u_j||_1 (U scaled to max |entry| = 1, c in the unit box), above which the float verdict
# is "(A1) fails"; the exact path re-decides either way


@dataclass(frozen=True)
class SeparationLP:
    """Result of the separation LP: optimum, direction c, and the solver name."""

    value: float
    c: np.ndarray
    solver: str
    scale: float = 1.0

    @property
    def says_holds(self) -> bool:
        """Float verdict: the optimum is (numerically) 0, so no separating direction."""
        return self.value <= SEPARATION_THRESHOLD * max(1.0, self.scale)


def _check_solver(solver: str) -> None:
    if solver not in SOLVERS:
        raise InvalidInput(f"solver must be one of {SOLVERS + ('auto',)}, got {solver!r}")


def separation_lp(points: np.ndarray, *, solver: str) -> SeparationLP:
    """Solve the separation LP for the rows of ``points`` (nonzero actions), shape (k, m)."""
    _check_solver(solver)
    k, m = points.shape
    scale = float(np.max(np.abs(points))) or 1.0
    P = points / scale  # the LP is invariant under positive scaling of U
    total = P.sum(axis=0)
    obj_scale = float(np.abs(P).sum())
    if solver == "highs":
        from scipy.optimize import linprog

        res = linprog(total, A_ub=P, b_ub=np.zeros(k), bounds=[(-1.0, 1.0)] * m, method="highs")
        if res.status != 0:
            raise SolverFailure(f"HiGHS separation LP: {res.message}", status=str(res.status))
        return SeparationLP(value=-float(res.fun), c=np.asarray(res.x, dtype=float), solver="highs", scale=obj_scale)
    import cvxpy as cp

    c = cp.Variable(m)
    prob = cp.Problem(cp.Maximize(-(total @ c)), [P @ c <= 0, c >= -1, c <= 1])
    _solve_cvxpy(prob, "separation LP")
    return SeparationLP(value=float(prob.value), c=np.asarray(c.value, dtype=float), solver="cvxpy", scale=obj_scale)


def support_lp(points: np.ndarray, d: np.ndarray, *, solver: str) -> tuple[float, np.ndarray]:
    """Farthest point of conv(rows) along ``d``: returns (s, lambda)."""
    _check_solver(solver)
    k, m = points.shape
    scale = float(np.max(np.abs(points))) or 1.0
    P = points / scale
    if solver == "highs":
        import scipy.sparse as sps
        from scipy.optimize import linprog

        cost = np.concatenate([np.zeros(k), [-1.0]])
        A_eq = sps.csc_matrix(np.vstack([np.hstack([P.T, -d.reshape(m, 1)]), np.concatenate([np.ones(k), [0.0]])]))
        b_eq = np.concatenate([np.zeros(m), [1.0]])
        bounds = np.array([[0.0, np.inf]] * k + [[-np.inf, np.inf]])
        res = linprog(cost, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs-ds")
        if res.status != 0:
            raise SolverFailure(f"HiGHS support LP: {res.message}", status=str(res.status))
        return -float(res.fun) * scale, np.asarray(res.x[:k])
    import cvxpy as cp

    lam = cp.Variable(k)
    s = cp.Variable()
    prob = cp.Problem(cp.Maximize(s), [P.T @ lam == s * d, cp.sum(lam) == 1, lam >= 0])
    _solve_cvxpy(prob, "support LP")
    return float(s.value) * scale, np.asarray(lam.value, dtype=float)


def _solve_cvxpy(prob, what: str) -> None:
    import cvxpy as cp

    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise SolverFailure(f"Clarabel {what}: {exc}", status="solver_error") from None
    if prob.status != cp.OPTIMAL:
        raise SolverFailure(f"Clarabel {what}: status {prob.status}", status=str(prob.status))
