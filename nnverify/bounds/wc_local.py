"""Lower bounds for max ||z|| over Psi: ascent of the convex objective over the polytope P.

f(v) = v^T Q v is convex, so f(v') >= f(v) + 2 <Q v, v' - v> and the LP step
v' = argmax_{v' in P} <Q v, v'> never decreases f (the classical successive-linearisation ascent
for convex maximisation); it stops at a vertex satisfying the first-order condition. Restarts
from random and spectral directions explore different vertices.
"""

from __future__ import annotations

import numpy as np

from nnverify.tolerances import FLOAT_EQ_RTOL, IMPROVE_RTOL, TINY
from nnverify.errors import SolverFailure
from nnverify.bounds.wc_problem import PsiProblem


_HIGHS = None


def quiet_highs():
    """A fresh HiGHS instance with its output off (the constructor prints a banner on fd 1)."""
    import os
    import sys

    import highspy

    sys.stdout.flush()
    saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
    h.setOptionValue("output_flag", False)
    return h


def _highs():
    """One quiet HiGHS instance per process."""
    global _HIGHS
    if _HIGHS is None:
        _HIGHS = quiet_highs()
    return _HIGHS


class _LP:
    """max c^T v over {v : G [1; v] >= 0}, the model kept loaded so that only c changes."""

    _current: object = None

    def __init__(self, G: np.ndarray):
        self.G = G
        self.n = G.shape[1] - 1

    def _load(self) -> None:
        import highspy
        import scipy.sparse as sps

        h = _highs()
        inf = highspy.kHighsInf
        K, n = len(self.G), self.n
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = n, K
        lp.col_cost_ = np.zeros(n)
        lp.col_lower_ = np.full(n, -inf)
        lp.col_upper_ = np.full(n, inf)
        lp.row_lower_ = -self.G[:, 0]
        lp.row_upper_ = np.full(K, inf)
        M = sps.csc_matrix(self.G[:, 1:])
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = M.indptr
        lp.a_matrix_.index_ = M.indices
        lp.a_matrix_.value_ = M.data
        lp.sense_ = highspy.ObjSense.kMaximize
        h.clearModel()
        h.passModel(lp)
        _LP._current = self

    def argmax(self, c: np.ndarray) -> np.ndarray | None:
        import highspy

        if _LP._current is not self:
            self._load()
        h = _highs()
        h.changeColsCost(self.n, np.arange(self.n, dtype=np.int32), np.asarray(c, dtype=float))
        h.run()
        st = h.getModelStatus()
        if st == highspy.HighsModelStatus.kInfeasible:
            return None
        if st != highspy.HighsModelStatus.kOptimal:
            raise SolverFailure(f"LP step of the Psi ascent: HiGHS status {h.modelStatusToString(st)}",
                                status=h.modelStatusToString(st))
        return np.array(h.getSolution().col_value, dtype=float)


def cold_start() -> None:
    """Forget the loaded LP, so that the next LP step reloads its model and solves from scratch.

    HiGHS warm-starts from the basis of its previous solve; on degenerate LPs that basis picks
    the optimal vertex, so without a cold start at the beginning of a computation its result
    would depend on what the process solved before (a repeated call on the same system).
    """
    _LP._current = None


def _lp_for(problem: PsiProblem, extra: np.ndarray | None) -> _LP:
    if extra is None or len(extra) == 0:
        lp = problem._cache.get("lp")
        if lp is None:
            lp = problem._cache["lp"] = _LP(problem.G)
        return lp
    return _LP(np.vstack([problem.G, extra]))


def _lp_argmax(problem: PsiProblem, c: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray | None:
    """argmax c^T v over P (and the extra rows g = E [1; v] >= 0); None if infeasible."""
    return _lp_for(problem, extra).argmax(c)


def ascend(problem: PsiProblem, v: np.ndarray, *, max_iter: int = 30, extra: np.ndarray | None = None,
           rtol: float = FLOAT_EQ_RTOL) -> tuple[np.ndarray, float]:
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
        if fn <= fv * (1 + rtol) + TINY and np.allclose(nv, v, atol=FLOAT_EQ_RTOL):
            v, fv = nv, max(fn, fv)
            break
        if fn < fv * (1 - IMPROVE_RTOL):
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
