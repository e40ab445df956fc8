"""Certificate search for (A1): spanning subsets, positive weights and Farkas directions.

Floats only *propose* (the support and separation LPs of
:mod:`nnverify.geometry.assumption_lp`); every claim that ends up in a certificate is
established in exact arithmetic by :mod:`nnverify.geometry.assumption_exact`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import flint
import numpy as np

from nnverify.tolerances import ACTIVE_RTOL, TIGHT_GUESS_RTOL, TINY
from nnverify.errors import NotCertified
from nnverify.geometry.assumption_exact import CrossSigns, Field, dot, null_vector, plane_signs_apply, positive_combination, rank, spans
from nnverify.geometry.assumption_lp import separation_lp, support_lp
from nnverify.geometry.assumption_exact import row_basis

__all__ = ["certify_holds", "exact_spanning", "float_spanning", "round_direction"]

_EXACT_GREEDY_MAX = 3000


def _float_rank(P: np.ndarray) -> int:
    return int(np.linalg.matrix_rank(P)) if P.shape[0] else 0


def float_holds(P: np.ndarray, *, solver: str) -> bool:
    """Float (A1) test of the rows of P: full rank and separation optimum < 1/2."""
    m = P.shape[1]
    if P.shape[0] <= m or _float_rank(P) < m:
        return False
    return separation_lp(P, solver=solver).says_holds


def float_spanning(P: np.ndarray, *, solver: str, greedy_above: int = 0) -> list[int]:
    """A small subset W (rows of P) with 0 in int conv(W) according to floats.

    The supports of the 2m support LPs along +-e_k have at most m + 1 points each; their union
    W contains a point s e_k (s > 0) on every half-axis, hence 0 in int conv(W).  Points are then
    removed greedily while the float test still holds -- only when W has more than
    ``greedy_above`` points (smaller W are reduced faster by the exact greedy pass).
    """
    k, m = P.shape
    W: set[int] = set()
    for axis in range(m):
        for sign in (1.0, -1.0):
            d = np.zeros(m)
            d[axis] = sign
            s, lam = support_lp(P, d, solver=solver)
            big = lam > ACTIVE_RTOL * max(1.0, float(lam.max()))
            W.update(int(j) for j in np.flatnonzero(big))
    order = sorted(W)
    if len(order) <= greedy_above:
        return order
    for j in list(order):
        trial = [i for i in order if i != j]
        if float_holds(P[trial], solver=solver):
            order = trial
    return order


def certify_holds(rows: Sequence[Sequence[Any]], V: Sequence[int], m: int, F: Field):
    """Exact certificate that 0 is in int conv(rows[V]), made inclusion-minimal.

    Returns ``(V, weights, minimality)`` with weights lambda_v > 0 (sum 1, sum lambda_v v = 0),
    and for each v a nonzero c_v with <c_v, w> <= 0 on V minus v; or None when rows[V] fails.
    """
    V = list(V)
    cross = CrossSigns(F)
    while True:
        pts = [rows[j] for j in V]
        if plane_signs_apply(m, F) and not spans(pts, m, F, cross):
            return None
        if len(V) <= m or rank(pts, m, F) < m:
            return None
        status, lam = positive_combination(pts, m, F)
        if status != "positive":
            return None
        minimality = []
        shrunk = False
        for t, v in enumerate(V):
            rest = pts[:t] + pts[t + 1:]
            c = null_vector(rest, m, F)
            if c is None:
                # rest has rank m: it works iff spans() / the simplex says "positive"
                st = None if plane_signs_apply(m, F) and not spans(rest, m, F, cross) else "?"
                if st is not None:
                    st, c = positive_combination(rest, m, F)
                if st == "positive":  # V minus v still works: not minimal, shrink and redo
                    V = V[:t] + V[t + 1:]
                    shrunk = True
                    break
                if st is None:
                    c = positive_combination(rest, m, F)[1]  # the Farkas vector of the failing rest
            minimality.append((v, tuple(c)))
        if not shrunk:
            return V, tuple(lam), tuple(minimality)


def exact_spanning(rows: Sequence[Sequence[Any]], idx: Sequence[int], m: int, F: Field) -> list[int]:
    """Exact greedy reduction (used only when the float proposal does not verify)."""
    if len(idx) > _EXACT_GREEDY_MAX:
        raise NotCertified(
            f"(A1) holds exactly, but the float search for a spanning subset failed and {len(idx)} points "
            f"are too many for the exact greedy reduction (limit {_EXACT_GREEDY_MAX})")
    V = list(idx)
    cross = CrossSigns(F)
    for j in list(V):
        trial = [i for i in V if i != j]
        if spans([rows[i] for i in trial], m, F, cross):
            V = trial
    return V


def _to_exact_vector(c: np.ndarray, F: Field) -> list[Any]:
    scale = float(np.max(np.abs(c)))
    if not np.isfinite(scale) or scale == 0.0:
        return []
    g = 1 << 40
    return [F.convert(flint.fmpq(int(round(x / scale * g)), g)) for x in c]


def _separates(c: Sequence[Any], rows: Sequence[Sequence[Any]], F: Field) -> bool:
    if not c or all(F.sign(x) == 0 for x in c):
        return False
    return all(F.sign(dot(c, r, F)) <= 0 for r in rows)


def round_direction(c_float: np.ndarray, rows: Sequence[Sequence[Any]], P: np.ndarray, m: int,
                    F: Field) -> list[Any] | None:
    """An exact c != 0 with <c, u> <= 0 on every row, rounded from the LP's float c, or None.

    First the plain rounding is tried; then c is projected exactly onto the null space of the
    rows it (nearly) annihilates, which recovers directions whose supporting hyperplane passes
    exactly through some points.
    """
    c = _to_exact_vector(c_float, F)
    if _separates(c, rows, F):
        return c
    cf = c_float / (np.linalg.norm(c_float) or 1.0)
    norms = np.linalg.norm(P, axis=1)
    tight = np.flatnonzero(P @ cf >= -TIGHT_GUESS_RTOL * np.maximum(norms, TINY))
    if tight.size == 0:
        return None
    basis_rows = [rows[j] for j in tight]
    n = _null_basis(basis_rows, m, F)
    if not n:
        return None
    # exact orthogonal projection of the rounded c onto span(n)
    G = [[dot(a, b, F) for b in n] for a in n]
    rhs = [dot(a, c, F) for a in n]
    coef = _solve(G, rhs, F)
    if coef is None:
        return None
    proj = [F.simplify(sum((coef[t] * n[t][i] for t in range(len(n))), F.zero())) for i in range(m)]
    return proj if _separates(proj, rows, F) else None


def _null_basis(rows, m, F) -> list[list[Any]]:

    basis, pivots = row_basis(rows, m, F)
    out = []
    for free in (j for j in range(m) if j not in pivots):
        c = [F.zero() for _ in range(m)]
        c[free] = F.one()
        for b, pc in zip(basis, pivots):
            c[pc] = F.simplify(-b[free])
        out.append(c)
    return out


def _solve(G, rhs, F):
    """Gauss-Jordan solve of a small nonsingular system G a = rhs (exact)."""
    n = len(G)
    A = [list(G[i]) + [rhs[i]] for i in range(n)]
    for col in range(n):
        piv = next((r for r in range(col, n) if F.sign(A[r][col]) != 0), None)
        if piv is None:
            return None
        A[col], A[piv] = A[piv], A[col]
        inv = F.one() / A[col][col]
        A[col] = [F.simplify(x * inv) for x in A[col]]
        for r in range(n):
            if r != col and F.sign(A[r][col]) != 0:
                f = A[r][col]
                A[r] = [F.simplify(x - f * y) for x, y in zip(A[r], A[col])]
    return [A[i][n] for i in range(n)]
