"""Lemma 2 (lem:phi_bndIneq): for u_j in phi(-y), -||u_j|| ||y|| <= <u_j, y> <= -||u_j||^2 / 2.

Formalisation: for every finite U containing 0 and every y, every minimiser u_j of ||v + y||
over U satisfies both inequalities. Symbolic part (sympy): ||u + y||^2 - ||0 + y||^2 =
||u||^2 + 2<u, y>, so minimality against 0 gives the right inequality; the left one is
Cauchy-Schwarz, proven by Lagrange's identity ||u||^2||y||^2 - <u,y>^2 = sum_{k<l}
(u_k y_l - u_l y_k)^2 (m = 2, 3, 4). Computational part: Hypothesis over rational action sets
(with and without (A1)) and rational y, including y placed on cell boundaries (ties), with phi
decided exactly (:func:`nnverify.geometry.nearest.phi`) and both inequalities checked exactly (the left
one in squared form, valid since both sides' signs are known).
"""

from __future__ import annotations

import flint

from nnverify.geometry import phi
from nnverify.strategies import action_sets

from ._framework import Context, Obligation, Verdict

STATEMENT = ("Lemma 2: for phi_i of (phi_eq), U_i satisfying (A1) and fixed y, every u_j in phi_i(-y) "
             "satisfies -||u_j|| ||y|| <= <u_j, y> <= -||u_j||^2 / 2.")


def _symbolic() -> dict:
    import sympy as sp

    out = {}
    for m in (2, 3, 4):
        u = sp.symbols(f"u0:{m}")
        y = sp.symbols(f"y0:{m}")
        dot = sum(a * b for a, b in zip(u, y))
        nu = sum(a * a for a in u)
        ny = sum(b * b for b in y)
        out[f"expansion_m{m}"] = sp.expand(sum((a + b) ** 2 for a, b in zip(u, y)) - ny - (nu + 2 * dot)) == 0
        lag = sum((u[k] * y[l] - u[l] * y[k]) ** 2 for k in range(m) for l in range(k + 1, m))
        out[f"lagrange_m{m}"] = sp.expand(nu * ny - dot ** 2 - lag) == 0
    return out


def _strategy():
    from hypothesis import strategies as st

    def build(t):
        m, a1 = t
        U = action_sets(dimension=m, satisfies_a1=a1, exact=True, max_size=7)
        coord = st.integers(-40, 40).map(lambda k: flint.fmpq(k, 8))
        return st.tuples(U, st.lists(coord, min_size=m, max_size=m), st.integers(0, 6), st.booleans())

    return st.tuples(st.integers(1, 3), st.sampled_from([True, None])).flatmap(build)


def _violates(t) -> bool:
    U, y, k, on_boundary = t
    pts = U.exact_rational_points()
    m = U.dimension
    if on_boundary and U.size > 1:
        # y = -(midpoint of 0 and u_k): -y is equidistant from 0 and u_k (a tie)
        u = pts[1 + k % (U.size - 1)]
        y = [-c / 2 for c in u]
    eta = [-c for c in y]
    ny = sum((c * c for c in y), flint.fmpq(0))
    for j in phi(U, eta):
        u = pts[j]
        dot = sum((a * b for a, b in zip(u, y)), flint.fmpq(0))
        nu = sum((a * a for a in u), flint.fmpq(0))
        if not dot <= -nu / 2:
            return True
        # -||u|| ||y|| <= dot  <=>  dot >= 0 or dot^2 <= ||u||^2 ||y||^2
        if dot < 0 and dot * dot > nu * ny:
            return True
    return False


def decide_lemma2(ctx: Context) -> Verdict:
    from ._search import hypothesis_find

    sym = _symbolic()
    n = 40 if ctx.quick else 150
    found = hypothesis_find(_strategy(), _violates, seed=ctx.seed, max_examples=n)
    if found is not None:
        U, y, _, _ = found
        return Verdict("lemma2", STATEMENT, "fails", method="Hypothesis search, exact phi",
                       counterexample={"actions": [[str(c) for c in r] for r in U.exact_rational_points()],
                                       "y": [str(c) for c in y]}, details={"symbolic": sym})
    if not all(sym.values()):
        raise RuntimeError(f"lemma2: symbolic step failed: {sym}")
    return Verdict("lemma2", STATEMENT, "holds", method=(
        "sympy: ||u+y||^2 - ||y||^2 = ||u||^2 + 2<u,y> (minimality against 0) and Lagrange's identity "
        "(Cauchy-Schwarz), m = 2..4; Hypothesis over rational sets and y incl. ties, phi decided exactly"),
        details={"symbolic": sym, "examples": n})


OBLIGATIONS = [Obligation("lemma2", STATEMENT, decide_lemma2, paper_result=True)]
