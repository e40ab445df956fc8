"""Lower bounds for max ||z|| over Psi: ascent of the convex objective over the polytope P.

f(v) = v^T Q v is convex, so f(v') >= f(v) + 2 <Q v, v' - v> and the LP step
v' = argmax_{v' in P} <Q v, v'> never decreases f (the classical successive-linearisation ascent
for convex maximisation); it stops at a vertex satisfying the first-order condition. Restarts
from random and spectral directions explore different vertices.
"""

from __future__ import annotations

import numpy as np

from ..errors import SolverFailure
from .wc_problem import PsiProblem


def _lp_argmax(problem: PsiProblem, c: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray | None:
    """argmax c^T v over P (and the extra rows g = E [1; v] >= 0); None if infeasible."""
    from scipy.optimize import linprog

    G = problem.G if extra is None or len(extra) == 0 else np.vstack([problem.G, extra])
    res = linprog(-c, A_ub=-G[:, 1:], b_ub=G[:, 0], bounds=[(None, None)] * problem.n, method="highs")
    if res.status == 2:
        return None
    if res.status != 0:
        raise SolverFailure(f"LP step of the Psi ascent failed: {res.message}", status=str(res.status))
    return np.asarray(res.x, dtype=float)


def ascend(problem: PsiProblem, v: np.ndarray, *, max_iter: int = 30, extra: np.ndarray | None = None,
           rtol: float = 1e-12) -> tuple[np.ndarray, float]:
    """Successive-linearisation ascent from ``v``; returns (vertex, f(vertex))."""
    Q = problem.Q
    fv = problem.objective(v)
    for _ in range(max_iter):
        g = Q @ v
        if not np.any(g):
            g = np.ones_like(v)
        nv = _lp_argmax(problem, g, extra)
        if nv is None:
            break
        fn = problem.objective(nv)
        if fn <= fv * (1 + rtol) + 1e-300 and np.allclose(nv, v, atol=1e-12):
            v, fv = nv, max(fn, fv)
            break
        if fn < fv * (1 - 1e-9):
            break
        v, fv = nv, fn
    return v, fv


def start_directions(problem: PsiProblem, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """Spectral starts (top eigenvectors of Lhat^{-1} times axis directions) then random ones."""
    N, m = problem.n_agents, problem.dimension
    Linv = problem.Q[::m, ::m]
    evals, evecs = np.linalg.eigh(Linv)
    dirs: list[np.ndarray] = []
    for k in range(min(2, N - 1)):
        vec = evecs[:, -1 - k]
        for ax in range(m):
            for sgn in (1.0, -1.0):
                e = np.zeros(m)
                e[ax] = sgn
                dirs.append(np.kron(vec, e))
    while len(dirs) < count:
        dirs.append(rng.standard_normal(problem.n))
    return dirs[:count]


def local_search(problem: PsiProblem, *, restarts: int = 8, rng: np.random.Generator | None = None,
                 extra: np.ndarray | None = None, seeds: list[np.ndarray] | None = None
                 ) -> tuple[np.ndarray, float]:
    """Best vertex found by ascent from several starts; returns (v, f(v))."""
    rng = np.random.default_rng(0) if rng is None else rng
    best_v, best_f = np.zeros(problem.n), 0.0
    starts = list(seeds or [])
    for d in start_directions(problem, rng, restarts):
        v0 = _lp_argmax(problem, d, extra)
        if v0 is not None:
            starts.append(v0)
    for v0 in starts:
        v, fv = ascend(problem, np.asarray(v0, dtype=float), extra=extra)
        if fv > best_f:
            best_v, best_f = v, fv
    return best_v, best_f
