"""Exact rational LPs and cones through PPL (pplpy ``MIP_Problem`` and double description).

:func:`phase1` decides whether mu >= 0 with sum_j mu_j c_j = b exists, and otherwise returns
a Farkas vector y (<y, c_j> <= 0 for every j, <y, b> > 0), which exists by Farkas' lemma.
:func:`cone_direction`, :func:`positive_weights`, :func:`minimal_spanning` and
:func:`spanning_candidates` are the (A1) decision and its spanning subset.  For RATIONAL data;
the exact field code of :mod:`nnverify.geometry.assumption_exact` serves algebraic numbers
and whatever is beyond the count budget (:func:`nnverify.geometry.ppl.within_budget`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import flint

from nnverify.geometry.ppl import PplBudget, _generators, _lcm_den, _ppl, within_budget

__all__ = ["cone_direction", "minimal_spanning", "phase1", "positive_weights", "spanning_candidates"]


def _q(x: Any) -> flint.fmpq:
    return x if isinstance(x, flint.fmpq) else flint.fmpq(x)


def _scaled(vals: list[flint.fmpq]) -> list[int]:
    den = 1
    for c in vals:
        den = math.lcm(den, int(c.q))
    return [int(c.p) * (den // int(c.q)) for c in vals]


def phase1(cols: Sequence[Sequence[Any]], b: Sequence[Any]):
    """``("feasible", mu)`` (fmpq, mu >= 0, sum mu_j cols[j] = b) or ``("infeasible", y)``.

    Raises
    ------
    PplBudget
        No column, or beyond the count budget (never handed to PPL).
    """
    k, m = len(cols), len(b)
    if not k or not m or not within_budget(k + 1, m):
        raise PplBudget(f"{k} columns in dimension {m}: not handed to PPL")
    ppl = _ppl()
    C = [[_q(c) for c in col] for col in cols]
    bq = [_q(x) for x in b]
    mip = ppl.MIP_Problem(k)
    for i in range(m):  # row i scaled to integers: sum_j mu_j C[j][i] = b_i
        r = _scaled([C[j][i] for j in range(k)] + [bq[i]])
        mip.add_constraint(ppl.Linear_Expression(r[:k], -r[k]) == 0)
    for j in range(k):
        mip.add_constraint(ppl.Variable(j) >= 0)
    if mip.solve()["status"] == "optimized":
        pt = mip.optimizing_point()
        d = int(pt.divisor())
        return "feasible", [flint.fmpq(int(c), d) for c in pt.coefficients()]
    far = ppl.MIP_Problem(m)  # Farkas: <y, c_j> <= 0 for all j, <y, b> >= 1
    for j in range(k):
        r = _scaled(C[j])
        if any(r):
            far.add_constraint(ppl.Linear_Expression(r, 0) <= 0)
    r = _scaled(bq + [flint.fmpq(1)])
    far.add_constraint(ppl.Linear_Expression(r[:m], -r[m]) >= 0)
    if far.solve()["status"] != "optimized":  # pragma: no cover - Farkas' lemma
        raise PplBudget("neither a solution nor a Farkas vector (PPL)")
    pt = far.optimizing_point()
    d = int(pt.divisor())
    return "infeasible", [flint.fmpq(int(c), d) for c in pt.coefficients()]


def cone_direction(rows: Sequence[Sequence[Any]], m: int):
    """Exact c != 0 with <c, u_j> <= 0 for every row (a ray or line of the cone {c : U c <= 0}),
    or None when that cone is {0}, i.e. 0 is in int conv(U) (cone(U) = R^m).

    Raises
    ------
    PplBudget
        Beyond :func:`within_budget` or no rows.
    """
    n = len(rows)
    if not within_budget(n, m):
        raise PplBudget(f"{n} constraints in dimension {m} exceed the PPL budget")
    A = []
    for r in rows:
        den = _lcm_den(r)
        a = [int(c.p) * (den // int(c.q)) for c in r]
        if any(a):
            A.append(a)
    if not A:
        return tuple(flint.fmpq(int(k == 0)) for k in range(m))
    for g in _generators(A, [0] * len(A), m):
        if g.is_ray() or g.is_line():
            return tuple(flint.fmpq(int(c)) for c in g.coefficients())
    return None


def positive_weights(rows: Sequence[Sequence[Any]], m: int):
    """Exact lambda > 0 summing to 1 with sum lambda_j rows[j] = 0 (PPL's exact MIP solver:
    lambda_j >= 1, then normalised), or None when there is none.

    Raises
    ------
    PplBudget
        No rows or beyond the budget.
    """
    n = len(rows)
    if not within_budget(n, m):
        raise PplBudget(f"{n} variables in dimension {m} exceed the PPL budget")
    ppl = _ppl()
    ints, dens = [], []
    for r in rows:  # row j scaled by den_j: weight lambda_j of the scaled row is lambda_j den_j of r_j
        den = _lcm_den(r)
        dens.append(den)
        ints.append([int(c.p) * (den // int(c.q)) for c in r])
    mip = ppl.MIP_Problem(n)
    for i in range(m):
        mip.add_constraint(ppl.Linear_Expression([a[i] for a in ints], 0) == 0)
    for j in range(n):
        mip.add_constraint(ppl.Variable(j) >= 1)
    if mip.solve()["status"] != "optimized":
        return None
    pt = mip.optimizing_point()
    lam = [flint.fmpq(int(c) * dj, int(pt.divisor())) for c, dj in zip(pt.coefficients(), dens)]
    tot = sum(lam, flint.fmpq(0))
    return [x / tot for x in lam]


def minimal_spanning(rows: Sequence[Sequence[Any]], W: Sequence[int], m: int):
    """Inclusion-minimal V (subset of W) with 0 in int conv(rows[V]), its weights and for each v
    a direction c_v != 0 with <c_v, w> <= 0 on V minus v; None when rows[W] do not span.

    Greedy: drop w while the cone {c : <c, u> <= 0, u in V minus w} stays {0} (PPL).
    """
    V = list(W)
    if cone_direction([rows[j] for j in V], m) is not None:
        return None
    for w in list(V):
        trial = [j for j in V if j != w]
        if len(trial) > m and cone_direction([rows[j] for j in trial], m) is None:
            V = trial
    lam = positive_weights([rows[j] for j in V], m)
    if lam is None:  # pragma: no cover - cone(V) = R^m implies positive weights
        return None
    mini = []
    for t, v in enumerate(V):
        c = cone_direction([rows[j] for j in V if j != v], m)
        if c is None:  # pragma: no cover - V is minimal by construction
            return None
        mini.append((v, c))
    return V, tuple(lam), tuple(mini)


def _basic_support(ints: list[list[int]], target: list[int], m: int) -> list[int] | None:
    """Support of a basic solution lambda >= 0 of sum lambda_j ints[j] = target (PPL's exact
    simplex), or None when infeasible."""
    ppl = _ppl()
    n = len(ints)
    mip = ppl.MIP_Problem(n)
    for i in range(m):
        mip.add_constraint(ppl.Linear_Expression([a[i] for a in ints], -target[i]) == 0)
    for j in range(n):
        mip.add_constraint(ppl.Variable(j) >= 0)
    if mip.solve()["status"] != "optimized":
        return None
    return [j for j, c in enumerate(mip.optimizing_point().coefficients()) if c != 0]


def spanning_candidates(rows: Sequence[Sequence[Any]], W: Sequence[int], m: int) -> list[int] | None:
    """A small V (subset of W) with 0 in int conv(rows[V]), or None (then W may not span).

    Positive dependencies are collected until they span R^m: for a row w outside the span so
    far, a basic solution of sum lambda_j u_j = -w over W (lambda >= 0, at most m non-zeros)
    gives {w} and its support with 0 = w + sum lambda_j u_j, all weights positive.  The sum of
    these dependencies is a positive combination of V equal to 0, and V spans R^m, so cone(V)
    = R^m.  At most m exact LPs on |W| variables.
    """
    W = list(W)
    if not within_budget(len(W), m):
        raise PplBudget(f"{len(W)} variables in dimension {m} exceed the PPL budget")
    ints = []
    for j in W:
        r = rows[j]
        den = _lcm_den(r)
        ints.append([int(c.p) * (den // int(c.q)) for c in r])
    V: list[int] = []
    span = 0
    for t in range(len(W)):
        if span == m:
            break
        a = ints[t]
        if not any(a) or (V and _rank_int([ints[i] for i in V] + [a], m) == span):
            continue
        S = _basic_support(ints, [-x for x in a], m)
        if S is None:
            return None
        V = sorted(set(V) | {t} | set(S))
        span = _rank_int([ints[i] for i in V], m)
    if span < m:
        return None
    return [W[i] for i in V]


def _rank_int(rows: list[list[int]], m: int) -> int:
    return int(flint.fmpz_mat(len(rows), m, [x for r in rows for x in r]).rank())
