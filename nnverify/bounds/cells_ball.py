"""Ball-arithmetic (arb, 256 bits) cell data for algebraic action sets: (A1) and an enclosure of delta^2.

Exact sympy arithmetic on the paper's algebraic inputs (cos(2 pi k/5), sqrt(3)/2, ...) decides
every sign symbolically and took minutes for a pentagon set. The bounds need less: a *proof*
that (A1) holds and rationals lo <= delta_i^2 <= hi. Both follow from strict sign decisions that
ball arithmetic makes whenever the data are not degenerate; where a ball contains 0 the caller
falls back on the exact path.

* (A1): positive weights lambda_j > 0 with sum_j lambda_j u_j = 0 over a spanning set prove
  0 in int conv(U). The weights come from an LP (float); all but a basis B are fixed to positive
  rationals, the basis weights are solved in ball arithmetic and proven > 0, det(U_B) != 0.
* delta^2 = max ||eta||^2 over the vertices of V_U(0) = {eta : <u, eta> <= ||u||^2/2}. Every vertex
  solves m linearly independent rows; every m-subset is solved in ball arithmetic; subsets
  proven infeasible (some slack < 0) are dropped; the rest enclose every vertex, so
  hi = max of their upper ends >= delta^2, and lo = max of the lower ends over candidates proven
  feasible (a point of the cell) <= delta^2. A subset whose determinant ball contains 0 must be
  proven singular exactly (exact elimination in the number field) or the path gives up.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import flint
import numpy as np

from nnverify.numbers.exact import fmpq_from_float
from nnverify.tolerances import OUTWARD_ROUND_RTOL, UNDERFLOW_GUARD
from nnverify.numbers.field import FieldElem
from nnverify.numbers.linalg import exact_rank
from nnverify.numbers.sign import ball
from nnverify.numbers.trans import TransReal

__all__ = ["a1_holds_ball", "delta_sq_ball"]

PREC = 256
MAX_SUBSETS = 20000


def _arb(c: Any) -> flint.arb:
    if isinstance(c, flint.fmpq):
        return flint.arb(c)
    if isinstance(c, int):
        return flint.arb(c)
    if isinstance(c, (FieldElem, TransReal)):
        return ball(c, 330)
    import sympy as sp

    v = sp.sympify(c)
    if v.is_Rational:
        return flint.arb(flint.fmpq(int(v.p), int(v.q)))
    return ball(v, 330)


def _rows_arb(rows: list[list[Any]]) -> list[list[flint.arb]]:
    return [[_arb(c) for c in r] for r in rows]


def _det(M: list[list[flint.arb]]) -> flint.arb:
    return flint.arb_mat(M).det()


def _proven_singular(rows_exact: list[list[Any]]) -> bool:
    """det = 0 decided exactly in the rows' number field (exact Gaussian elimination)."""
    return exact_rank(rows_exact) < len(rows_exact)


def a1_holds_ball(points_exact: list[list[Any]], points_float: np.ndarray) -> bool:
    """True when (A1) (0 in int conv(U)) is proven in ball arithmetic; False means 'not proven here'."""
    from scipy.optimize import linprog

    P = np.asarray(points_float, dtype=float)
    nz = [k for k in range(len(P)) if np.any(P[k] != 0)]
    m = P.shape[1]
    if len(nz) < m + 1:
        return False
    V = P[nz]
    K = len(nz)
    # maximise t: sum lambda_j v_j = 0, sum lambda_j = 1, lambda_j >= t
    c = np.zeros(K + 1)
    c[-1] = -1.0
    A_eq = np.zeros((m + 1, K + 1))
    A_eq[:m, :K] = V.T
    A_eq[m, :K] = 1.0
    b_eq = np.zeros(m + 1)
    b_eq[m] = 1.0
    A_ub = np.hstack([-np.eye(K), np.ones((K, 1))])
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(K), A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * K + [(None, None)],
                  method="highs")
    if res.status != 0 or -res.fun <= 0:
        return False
    lam = np.asarray(res.x[:K])
    # basis: greedy on the float rows (largest |det| subset among the first few candidates)
    best, basis = 0.0, None
    for sub in itertools.islice(itertools.combinations(range(K), m), 2000):
        d = abs(float(np.linalg.det(V[list(sub)])))
        if d > best:
            best, basis = d, sub
    if basis is None:
        return False
    with flint.ctx.workprec(PREC):
        rows = _rows_arb([points_exact[nz[k]] for k in range(K)])
        MB = [[rows[k][d] for k in basis] for d in range(m)]  # columns = basis vectors
        if _det(MB).contains(0):
            return False
        rhs = [flint.arb(0)] * m
        for k in range(K):
            if k in basis:
                continue
            w = fmpq_from_float(float(lam[k]))
            if not w > 0:
                return False
            for d in range(m):
                rhs[d] -= flint.arb(w) * rows[k][d]
        sol = flint.arb_mat(MB).solve(flint.arb_mat([[v] for v in rhs]))
        return all(sol[i, 0] > 0 for i in range(m))


def delta_sq_ball(A_exact: list[list[Any]], b_exact: list[Any]) -> tuple[flint.fmpq, flint.fmpq, tuple | None] | None:
    """(lo, hi, argmax subset) with lo <= delta^2 <= hi for the cell {A eta <= b}, or None (undecided).

    The cell must be bounded ((A1) proven by the caller).
    """
    K, m = len(A_exact), len(A_exact[0])
    if math.comb(K, m) > MAX_SUBSETS:
        return None
    with flint.ctx.workprec(PREC):
        A = _rows_arb(A_exact)
        b = [_arb(v) for v in b_exact]
        hi, lo, arg = None, None, None
        for sub in itertools.combinations(range(K), m):
            M = [A[k] for k in sub]
            if _det(M).contains(0):
                if _proven_singular([A_exact[k] for k in sub]):
                    continue
                return None
            x = flint.arb_mat(M).solve(flint.arb_mat([[b[k]] for k in sub]))
            xs = [x[i, 0] for i in range(m)]
            slacks = [b[r] - sum((A[r][i] * xs[i] for i in range(m)), flint.arb(0)) for r in range(K) if r not in sub]
            if any(s < 0 for s in slacks):
                continue  # proven outside the cell
            n2 = sum((v * v for v in xs), flint.arb(0))
            up = n2.upper()
            if hi is None or up > hi:
                hi = up
            if all(s >= 0 for s in slacks):
                lw = n2.lower()
                if lo is None or lw > lo:
                    lo, arg = lw, sub
        if hi is None or lo is None:
            return None
        return _q_down(lo), _q_up(hi), arg


def _q_up(a: flint.arb) -> flint.fmpq:
    """A short rational >= a (a an arb upper end)."""
    f = float(a.mid()) + float(a.rad())
    q = fmpq_from_float(math.nextafter(f * (1 + OUTWARD_ROUND_RTOL), math.inf) + UNDERFLOW_GUARD)
    while flint.arb(q) < a:  # pragma: no cover - the padding above exceeds the ball
        q = q * (1 + flint.fmpq(1, 10**12))
    if not flint.arb(q) >= a:  # pragma: no cover
        q = q * (1 + flint.fmpq(1, 10**9))
    return q


def _q_down(a: flint.arb) -> flint.fmpq:
    f = float(a.mid()) - float(a.rad())
    q = fmpq_from_float(max(math.nextafter(f * (1 - OUTWARD_ROUND_RTOL), -math.inf), 0.0))
    return q
