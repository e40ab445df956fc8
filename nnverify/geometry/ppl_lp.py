"""Exact rational phase-I LP through PPL's MIP solver (pplpy ``MIP_Problem``, GMP rationals).

Decides whether mu >= 0 with sum_j mu_j c_j = b exists, and otherwise returns a Farkas vector
y (<y, c_j> <= 0 for every j, <y, b> > 0), which exists by Farkas' lemma.  For RATIONAL data;
the exact field simplex of :mod:`nnverify.geometry.assumption_exact` serves algebraic numbers
and whatever is beyond the count budget (:func:`nnverify.geometry.ppl.within_budget`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import flint

from nnverify.geometry.ppl import PplBudget, _ppl, within_budget

__all__ = ["phase1"]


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
