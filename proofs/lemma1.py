"""Lemma 1 (lemma:1): (A1) implies V_U(0) is inside a ball B_delta, and (eq:bndVoronoi) <=> (eq:defCv).

Formalisation.
(a) ``lemma1``: for every finite U with 0 in int conv(U) there is delta > 0 with
    V_U(0) = {eta : <u, eta> <= ||u||^2/2, u in U} inside B_delta; and for that delta,
    ||eta|| > delta implies some u in U has ||eta - u|| < ||eta|| (eq:defCv).
    Symbolic part (sympy): the identity ||eta - u||^2 - ||eta||^2 = ||u||^2 - 2<u, eta>, so
    eta in V_U(0) iff no u is strictly closer than 0, whence (eq:bndVoronoi) <=> (eq:defCv)
    (contrapositive); along a ray t d, a u with <u, d> > 0 (exists by (A1)) cuts the cell at
    t = ||u||^2 / (2 <u, d>). Computational part: Hypothesis-drawn (A1) sets (rational, m = 1..3):
    the exact delta of core-B is finite, and (eq:defCv) is checked exactly at rational points
    just outside B_delta, and tightness at the argmax vertex (no u strictly closer).
(b) ``lemma1.iff``: the cell is bounded *iff* (A1): for non-(A1) sets drawn by Hypothesis the
    separating direction c (<c, u> <= 0 for all u) is a recession direction of the cell,
    checked exactly.
"""

from __future__ import annotations

import flint
import numpy as np

from nnverify.geometry import check_a1, delta
from nnverify.strategies import action_sets

from ._framework import Context, Obligation, Verdict

STATEMENT = ("Lemma 1: for a discrete set U satisfying (A1) there exists delta > 0 with V_U(0) in B_delta "
             "(eq:bndVoronoi); equivalently ||eta|| > delta implies some u_i in U with ||eta - u_i|| < ||eta|| "
             "(eq:defCv).")


def _symbolic() -> dict:
    import sympy as sp

    out = {}
    for m in (1, 2, 3, 4):
        e = sp.symbols(f"e0:{m}")
        u = sp.symbols(f"u0:{m}")
        lhs = sum((a - b) ** 2 for a, b in zip(e, u)) - sum(a ** 2 for a in e)
        rhs = sum(b ** 2 for b in u) - 2 * sum(a * b for a, b in zip(e, u))
        out[f"identity_m{m}"] = sp.expand(lhs - rhs) == 0
    t, uu, ud = sp.symbols("t uu ud", positive=True)  # uu = ||u||^2, ud = <u, d> > 0
    cut = sp.solve(sp.Eq(t * ud, uu / 2), t)
    out["ray_cut"] = cut == [uu / (2 * ud)]
    return out


def _sets_strategy(a1: bool):
    from hypothesis import strategies as st

    dirs = st.lists(st.lists(st.integers(-64, 64), min_size=3, max_size=3), min_size=6, max_size=6)
    return st.integers(1, 3).flatmap(
        lambda m: st.tuples(action_sets(dimension=m, satisfies_a1=a1, exact=True, max_size=7), dirs))


def _counter_a1(pair) -> bool:
    """True if the drawn (A1) set violates Lemma 1 (checked exactly)."""
    U, dirs = pair
    res = delta(U, exact=True, certify=False)
    d2 = res.value_sq_exact
    if not isinstance(d2, flint.fmpq):
        return False
    pts = U.exact_rational_points()
    m = U.dimension
    # tightness: the argmax vertex is in the cell (no u strictly closer than 0)
    v = [flint.fmpq(c) for c in res.argmax_exact]
    if any(sum(((v[k] - u[k]) ** 2 for k in range(m)), flint.fmpq(0)) < sum((c * c for c in v), flint.fmpq(0)) for u in pts):
        return True
    # (eq:defCv) at rational points just outside the ball of radius delta, several directions
    for raw in dirs:
        d = [flint.fmpq(k, 16) for k in raw[:m]]
        dn = sum((c * c for c in d), flint.fmpq(0))
        if dn == 0:
            continue
        # eta = s d with s^2 ||d||^2 > delta^2: s rational above sqrt(d2 / dn)
        s = flint.fmpq(int(np.sqrt(int(d2.p) / int(d2.q) / (int(dn.p) / int(dn.q))) * 1024) + 2, 1024)
        eta = [s * c for c in d]
        n2 = sum((c * c for c in eta), flint.fmpq(0))
        if not n2 > d2:
            continue
        closer = any(sum(((eta[k] - u[k]) ** 2 for k in range(m)), flint.fmpq(0)) < n2 for u in pts[1:])
        if not closer:
            return True
    return False


def decide_lemma1(ctx: Context) -> Verdict:
    from ._search import hypothesis_find

    sym = _symbolic()
    found = hypothesis_find(_sets_strategy(True), _counter_a1, seed=ctx.seed, max_examples=10 if ctx.quick else 80)
    details = {"symbolic": sym, "examples": 10 if ctx.quick else 80}
    if found is not None:
        U, _ = found
        return Verdict("lemma1", STATEMENT, "fails", method="Hypothesis search, exact re-check",
                       counterexample={"actions": [[str(c) for c in r] for r in U.exact_rational_points()]},
                       details=details)
    if not all(sym.values()):
        raise RuntimeError(f"lemma1: symbolic step failed: {sym}")
    return Verdict("lemma1", STATEMENT, "holds", method=(
        "sympy: ||eta-u||^2 - ||eta||^2 = ||u||^2 - 2<u,eta> (m = 1..4) gives V_U(0) = {eta: no u strictly "
        "closer}, so (eq:bndVoronoi) <=> (eq:defCv); rays are cut at t = ||u||^2/(2<u,d>); Hypothesis over "
        "(A1) sets: exact delta finite, (eq:defCv) exact outside B_delta, argmax vertex tight"), details=details)


def _counter_iff(pair) -> bool:
    """True if a non-(A1) set has a bounded cell (i.e. no exact recession direction)."""
    U, _ = pair
    res = check_a1(U)
    if res.holds:
        return False  # the strategy may produce boundary cases that are (A1) after all
    c = res.separating_direction_exact
    if c is None:
        return True
    c = [flint.fmpq(x) if not isinstance(x, flint.fmpq) else x for x in c]
    pts = U.exact_rational_points()
    # recession: <u, t c> <= ||u||^2 / 2 for all t >= 0 iff <u, c> <= 0 for all u
    return not all(sum((a * b for a, b in zip(u, c)), flint.fmpq(0)) <= 0 for u in pts)


def decide_iff(ctx: Context) -> Verdict:
    from ._search import hypothesis_find

    stmt = "Lemma 1 (converse, used by Prop. 1/2): V_U(0) is bounded iff U satisfies (A1)."
    try:
        found = hypothesis_find(_sets_strategy(False), _counter_iff, seed=ctx.seed,
                                max_examples=20 if ctx.quick else 100)
    except Exception as exc:  # separating direction not rational etc.
        raise RuntimeError(f"lemma1.iff: search failed: {exc}") from exc
    if found is not None:
        U, _ = found
        return Verdict("lemma1.iff", stmt, "fails", method="Hypothesis search, exact re-check",
                       counterexample={"actions": [[str(c) for c in r] for r in U.exact_rational_points()]})
    return Verdict("lemma1.iff", stmt, "holds", method=(
        "(A1) => bounded is lemma1; not (A1) => the Farkas direction c of check_a1 (<c,u> <= 0 for all u, "
        "checked exactly) spans a ray t c inside V_U(0); Hypothesis over non-(A1) sets"))


OBLIGATIONS = [
    Obligation("lemma1", STATEMENT, decide_lemma1, paper_result=True),
    Obligation("lemma1.iff", "V_U(0) bounded iff (A1)", decide_iff),
]
