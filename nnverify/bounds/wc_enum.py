"""Exact vertex enumeration of P = {w : w_i in V_i, sum_i w_i = 0} (small systems).

f is convex, so max f over the polytope P is attained at a vertex. In the reduced coordinates v
(n = (N-1) m unknowns) a vertex is the unique solution of n linearly independent active
constraints. Constraints of one agent act on an m-dimensional block (w_i), so at most m of them
are independent: a basis picks, for each agent, an independent subset S_i of its cell's rows with
|S_i| <= m and sum |S_i| = n. Every such basis is solved (float first, to discard systems that are
clearly infeasible by a wide margin; every survivor exactly in ``fmpq``) and every exactly
feasible solution is evaluated exactly. The largest value is max f over P, exactly.
"""

from __future__ import annotations

import itertools


import flint
import numpy as np

from nnverify import tolerances
from nnverify.errors import InvalidInput
from nnverify.bounds.wc_problem import PsiProblem
from nnverify.bounds._types import EnumerationResult


def _agent_subsets(A: np.ndarray, A_ex: list, m: int) -> list[tuple[int, ...]]:
    out: list[tuple[int, ...]] = []
    K = len(A)
    for size in range(0, m + 1):
        for sub in itertools.combinations(range(K), size):
            if size == 0:
                out.append(sub)
                continue
            M = flint.fmpq_mat([list(A_ex[k]) for k in sub])
            if M.rank() == size:
                out.append(sub)
    return out


def count_bases(problem: PsiProblem) -> int:
    """Number of candidate bases the enumeration would solve (to decide if it is affordable)."""
    m, N = problem.dimension, problem.n_agents
    counts = []
    for c in problem.cells:
        K = len(c.A)
        counts.append([sum(1 for _ in itertools.combinations(range(K), s)) for s in range(m + 1)])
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
    """Exact max of f over P by vertex enumeration.

    Returns
    -------
    EnumerationResult
        ``value_sq`` (fmpq, max ||z||^2), ``v`` (exact maximiser, list of fmpq), ``v_float``,
        ``vertices`` (number of feasible bases found), ``bases`` (number solved).

    Raises
    ------
    InvalidInput
        For algebraic cells (rational data needed) or more than ``max_bases`` bases.
    """
    if problem.arithmetic != "rational":
        raise InvalidInput("exact vertex enumeration needs rational (or float) action sets")
    N, m, n = problem.n_agents, problem.dimension, problem.n
    total = count_bases(problem)
    if total > max_bases:
        raise InvalidInput(f"vertex enumeration would solve {total} bases (> max_bases={max_bases})")
    subsets = [_agent_subsets(c.A, c.A_exact, m) for c in problem.cells]
    # exact reduced rows per agent
    offs = np.cumsum([0] + [len(c.A) for c in problem.cells])
    Gex = _exact_rows(problem)
    Gf = problem.G
    best_val, best_v, feasible, solved = flint.fmpq(0), [flint.fmpq(0)] * n, 0, 0
    Qex = problem.Lhat_inv_exact
    scale = float(np.abs(Gf).max()) or 1.0

    def rec(i: int, chosen: list[int], size: int):
        nonlocal best_val, best_v, feasible, solved
        if i == N:
            if size != n:
                return
            solved += 1
            rows = chosen
            Mf = Gf[rows, 1:]
            try:
                vf = np.linalg.solve(Mf, -Gf[rows, 0])
                cond = np.linalg.cond(Mf)
            except np.linalg.LinAlgError:
                vf, cond = None, np.inf
            if vf is not None and cond < tolerances.get("enum_prefilter_max_cond"):
                slack = Gf[:, 0] + Gf[:, 1:] @ vf
                if slack.min() < -tolerances.get("enum_prefilter_rtol") * scale * (1 + np.abs(vf).max()):
                    return
            M = flint.fmpq_mat([Gex[r][1:] for r in rows])
            if M.rank() < n:
                return
            v = M.solve(flint.fmpq_mat([[-Gex[r][0]] for r in rows]))
            vv = [v[k, 0] for k in range(n)]
            for r in Gex:
                s = r[0]
                for k in range(n):
                    if r[k + 1] != 0:
                        s += r[k + 1] * vv[k]
                if s < 0:
                    return
            feasible += 1
            val = _f_exact(Qex, vv, N, m)
            if val > best_val:
                best_val, best_v = val, vv
            return
        remaining = (N - 1 - i) * m
        for sub in subsets[i]:
            ns = size + len(sub)
            if ns > n or ns + remaining < n:
                continue
            rec(i + 1, chosen + [int(offs[i] + k) for k in sub], ns)

    rec(0, [], 0)
    return EnumerationResult(value_sq=best_val, v=best_v, v_float=np.array([(int(x.p) / int(x.q)) for x in best_v]),
                             vertices=feasible, bases=solved)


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


def _f_exact(Qex, v: list, N: int, m: int) -> flint.fmpq:
    s = flint.fmpq(0)
    for a in range(N - 1):
        for b in range(N - 1):
            q = Qex[a, b]
            if q == 0:
                continue
            for d in range(m):
                s += q * v[a * m + d] * v[b * m + d]
    return s
