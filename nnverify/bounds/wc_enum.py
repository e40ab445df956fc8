"""Exact vertex enumeration of P = {w : w_i in V_i, sum_i w_i = 0} (small systems).

f is convex, so max f over the polytope P is attained at a vertex. In the reduced coordinates v
(n = (N-1) m unknowns) P = {v : g_p(v) = G_p [1; v] >= 0}; its vertices come from PPL's double
description (exact GMP integers, :func:`nnverify.geometry.ppl.bounded_vertices`) and f is
evaluated at every one of them in exact integers. The largest value is max f over P, exactly.

PPL cannot be interrupted, so the call is budgeted by a count first: the number of candidate
bases (for each agent an independent subset S_i of its cell's rows, |S_i| <= m, sum |S_i| = n),
an upper bound on the number of vertices (:func:`count_bases`).
"""

from __future__ import annotations

import math

import flint
import numpy as np

from nnverify.bounds._types import EnumerationResult
from nnverify.bounds.wc_problem import PsiProblem
from nnverify.errors import InvalidInput, SolverFailure
from nnverify.geometry.ppl import PplBudget, bounded_vertices


def count_bases(problem: PsiProblem) -> int:
    """Number of candidate bases the enumeration would solve (to decide if it is affordable)."""
    m, N = problem.dimension, problem.n_agents
    counts = []
    for c in problem.cells:
        K = len(c.A)
        counts.append([math.comb(K, s) for s in range(m + 1)])
    # dynamic programming over agents on the total size
    n = (N - 1) * m
    ways = {0: 1}
    for cnt in counts:
        nw: dict[int, int] = {}
        for tot, w in ways.items():
            for s, c in enumerate(cnt):
                if tot + s <= n:
                    nw[tot + s] = nw.get(tot + s, 0) + w * c
        ways = nw
    return ways.get(n, 0)


def enumerate_max(problem: PsiProblem, *, max_bases: int = 200_000) -> EnumerationResult:
    """Exact max of f over P by vertex enumeration (PPL's double description).

    Returns
    -------
    EnumerationResult
        ``value_sq`` (fmpq, max ||z||^2), ``v`` (exact maximiser, list of fmpq), ``v_float``,
        ``vertices`` (number of vertices of P), ``bases`` (the candidate-basis count that
        budgeted the call).

    Raises
    ------
    InvalidInput
        For algebraic cells (rational data needed) or more than ``max_bases`` bases.
    SolverFailure
        PPL reports P empty or unbounded (impossible for bounded cells containing 0).
    """
    if problem.arithmetic != "rational":
        raise InvalidInput("exact vertex enumeration needs rational (or float) action sets")
    N, m, n = problem.n_agents, problem.dimension, problem.n
    total = count_bases(problem)
    if total > max_bases:
        raise InvalidInput(f"vertex enumeration would solve {total} bases (> max_bases={max_bases})")
    A, b = _int_system(_exact_rows(problem))
    try:
        E, d = bounded_vertices(A, b, n)
    except PplBudget as exc:
        raise SolverFailure(f"vertex enumeration of the consensus polytope: {exc}", status="ppl") from None
    vals = _f_numerators(problem.Lhat_inv_exact, E, N, m)
    qden = _lhat_den(problem.Lhat_inv_exact)
    best_k, best_val = 0, None
    for k, (num, dk) in enumerate(zip(vals, d)):
        val = flint.fmpq(num, qden * dk * dk)
        if best_val is None or val > best_val:
            best_k, best_val = k, val
    v = [flint.fmpq(x, d[best_k]) for x in E[best_k]]
    return EnumerationResult(value_sq=best_val, v=v, v_float=np.array([(int(x.p) / int(x.q)) for x in v]),
                             vertices=len(E), bases=total)


def _int_system(rows: list[list[flint.fmpq]]) -> tuple[list[list[int]], list[int]]:
    """Integer rows (a, beta) with a . v <= beta iff r[0] + r[1:] . v >= 0."""
    A, b = [], []
    for r in rows:
        den = 1
        for c in r:
            den = math.lcm(den, int(c.q))
        ints = [int(c.p) * (den // int(c.q)) for c in r]
        A.append([-x for x in ints[1:]])
        b.append(ints[0])
    return A, b


def _lhat_den(Q) -> int:
    den = 1
    for i in range(Q.nrows()):
        for j in range(Q.ncols()):
            den = math.lcm(den, int(Q[i, j].q))
    return den


def _f_numerators(Q, E: list[tuple[int, ...]], N: int, m: int) -> list[int]:
    """For each vertex e / d: den(Q) d^2 f(e / d) = sum_{a,b} (den Q)_{ab} <e_a, e_b>, as integers."""
    k = N - 1
    den = _lhat_den(Q)
    Qi = flint.fmpz_mat(k, k, [int(Q[i, j] * den) for i in range(k) for j in range(k)])
    F = len(E)
    out = [0] * F
    for dd in range(m):  # coordinate dd of every block: Y (F x k), contribution rowsum(Y Qi * Y)
        Y = flint.fmpz_mat(F, k, [e[a * m + dd] for e in E for a in range(k)])
        Z = (Y * Qi).entries()
        Ye = Y.entries()
        for t in range(F):
            out[t] += sum(int(Z[t * k + a]) * int(Ye[t * k + a]) for a in range(k))
    return out


def _exact_rows(problem: PsiProblem) -> list[list[flint.fmpq]]:
    N, m, n = problem.n_agents, problem.dimension, problem.n
    rows = []
    for i, c in enumerate(problem.cells):
        for a, b in zip(c.A_exact, c.b_exact):
            r = [flint.fmpq(0)] * (n + 1)
            r[0] = flint.fmpq(b)
            for k in range(N - 1):
                if i < N - 1 and k != i:
                    continue
                for d in range(m):
                    r[1 + k * m + d] = -flint.fmpq(a[d]) if i < N - 1 else flint.fmpq(a[d])
            rows.append(r)
    return rows
