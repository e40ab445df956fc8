"""Steps of the proof of Proposition 1: the case split for V', the invariant set, the triangle step.

With eta_i = -(Lx)_i (= -(b_i⊗I)z) and W_i = phi_i(eta_i), the Krasovskii derivative of
V = 1/2 ||z||^2 is V' in sum_i <-eta_i, conv W_i>. For u in W_i, Lemma 2 gives
<-eta_i, u> <= -||u||^2/2, with equality exactly when u ties with 0 (||eta_i - u|| = ||eta_i||).

* ``prop1.vdot``: the paper's case split (0 not in W_i, or W_i = {0}) concludes V' < 0 whenever
  some eta_i is not in int V_i. It misses 0 in W_i != {0} (eta_i on the boundary of V_i): then
  V' = 0 is attained with w_i = 0. Decided by a search for such states in Psi (worst-case
  vertices of Psi lie on cell boundaries) and an exact check.
* ``prop1.psi``: the set where V' can vanish is int-Psi as the paper writes it. Refuted by the
  same kind of state: an equilibrium (x(t) = x is a Krasovskii solution) outside int-Psi.
* ``prop1.psi_closed``: V' < 0 for every Krasovskii velocity outside the closed Psi, and
  0 in K(Phi) on it; decided exactly on drawn states (max of V' is a sum of per-agent maxima
  over the vertices of conv W_i).
* ``prop1.triangle``: ||(B⊗I)z|| <= sum_i ||(b_i⊗I)z|| <= sum_i delta_i on Psi: sympy
  ((sum a_i)^2 - sum a_i^2 has nonnegative coefficients) plus exact checks on Psi points.
"""

from __future__ import annotations

import flint

from nnverify.bounds import eta_exact, psi_problem, psi_worst_case
from nnverify.geometry import phi

from ._framework import Context, Obligation, Verdict
from ._search import (
    FAMILIES,
    SHAPES,
    fmt_q,
    hypothesis_find,
    make_consensus_system,
    poly_nonneg_by_coefficients,
)


def _phi_exact(U, eta):
    return phi(U, list(eta))


def _small_strategy():
    from hypothesis import strategies as st

    return st.tuples(st.sampled_from(FAMILIES), st.integers(2, 5), st.sampled_from(SHAPES),
                     st.lists(st.integers(-2, 2), min_size=5, max_size=5))


def _boundary_equilibrium(t):
    """A worst-case vertex witness of Psi where some agent ties 0 with a nonzero action."""
    fam, n, shape, exps = t
    S = make_consensus_system(fam, n, shape, [2.0 ** e for e in exps[:n]])
    P = psi_problem(S)
    wc = psi_worst_case(S, mode="fast")  # LP-ascent vertices lie on cell boundaries
    x = [list(r) for r in wc.witness_exact]
    eta = eta_exact(P, x)
    for i, c in enumerate(P.cells):
        W = _phi_exact(c.U, eta[i])
        if 0 not in W:
            return None
    for i, c in enumerate(P.cells):
        W = _phi_exact(c.U, eta[i])
        if len(W) > 1:
            return S, P, x, eta, i, W
    return None


_FOUND: dict = {}


def _find_boundary(ctx: Context):
    key = (ctx.seed, ctx.quick)
    if key not in _FOUND:
        _FOUND[key] = _search_boundary(ctx)
    return _FOUND[key]


def _search_boundary(ctx: Context):
    hit = {}

    def pred(t):
        r = _boundary_equilibrium(t)
        if r is not None:
            hit[repr(t)] = r
        return r is not None

    found = hypothesis_find(_small_strategy(), pred, seed=ctx.seed, max_examples=10 if ctx.quick else 40)
    if found is None:
        return None
    return found, hit.get(repr(found)) or _boundary_equilibrium(found)


def _cx_json(S, P, x, eta, i, W):
    U = P.cells[i].U
    pts = U.exact_rational_points()
    terms = []
    for k in W:
        u = pts[k]
        terms.append(fmt_q(sum((-e * c for e, c in zip(eta[i], u)), flint.fmpq(0))))
    return {
        "graph": {"agents": S.n_agents, "edges": [list(e) for e in S.graph.edges]},
        "action_sets": [[[fmt_q(c) for c in row] for row in V.exact_rational_points()] for V in S.action_sets],
        "state": [[fmt_q(c) for c in row] for row in x],
        "agent": i,
        "eta_i": [fmt_q(c) for c in eta[i]],
        "W_i": [[fmt_q(c) for c in pts[k]] for k in W],
        "inner_products_<-eta_i,u>": terms,
        "note": ("0 is in W_i together with a nonzero action, so eta_i is on the boundary of V_i (not in "
                 "int V_i) while every agent can take u = 0: V' = 0 is attained and x(t) = x is a "
                 "Krasovskii solution"),
    }


def decide_vdot(ctx: Context) -> Verdict:
    st = ("Proof of Prop. 1: for each i, either 0 not in W_i (term in [-||u_max|| ||b_i z||, -||u_min||^2/2]) "
          "or W_i = {0} (term 0); hence V' < 0 whenever -(b_i⊗I)z is not in int V_i for some i.")
    r = _find_boundary(ctx)
    if r is not None:
        found, (S, P, x, eta, i, W) = r
        return Verdict("prop1.vdot", st, "fails", method=(
            "Hypothesis search over systems (family, size, shape, scales) for certified worst-case "
            "vertices of Psi where 0 ties with a nonzero action; phi and inner products re-checked exactly"),
            counterexample=_cx_json(S, P, x, eta, i, W), details={"recipe": list(map(str, found))})
    return Verdict("prop1.vdot", st, "holds", method="search found no boundary equilibrium")


def decide_psi(ctx: Context) -> Verdict:
    st = ("Proof of Prop. 1: V' = 0 only on Psi = {z : -(b_i⊗I)z in int(V_{U_i}(0)) for all i}, the "
          "invariant set the solutions converge to (and where they are stationary).")
    r = _find_boundary(ctx)
    if r is not None:
        found, (S, P, x, eta, i, W) = r
        cx = _cx_json(S, P, x, eta, i, W)
        cx["note"] = ("an equilibrium (x(t) = x solves the Krasovskii inclusion, 0 in K(Phi)(x)) that is not in "
                      "int-Psi: the invariant set is the closed Psi = {0 in phi_i(-(Lx)_i) for all i}")
        return Verdict("prop1.psi", st, "fails", method="same search as prop1.vdot; exact phi",
                       counterexample=cx, details={"recipe": list(map(str, found))})
    return Verdict("prop1.psi", st, "holds", method="search found no boundary equilibrium")


def _max_vdot(P, x):
    """Exact max of V' over K(Phi)(x) = prod conv phi_i(eta_i), and whether 0 in every phi_i."""
    eta = eta_exact(P, x)
    total, zero_everywhere = flint.fmpq(0), True
    for i, c in enumerate(P.cells):
        W = _phi_exact(c.U, eta[i])
        pts = c.U.exact_rational_points()
        zero_everywhere &= 0 in W
        total += max(sum((-e * u for e, u in zip(eta[i], pts[k])), flint.fmpq(0)) for k in W)
    return total, zero_everywhere


def decide_psi_closed(ctx: Context) -> Verdict:
    from hypothesis import strategies as st

    stmt = ("Corrected invariant set: V' < 0 for every Krasovskii velocity outside the closed "
            "Psi = {x : 0 in phi_i(-(Lx)_i) for all i}, and 0 in K(Phi)(x) on Psi.")
    bad = []
    checked = {"outside": 0, "inside": 0}

    def pred(t):
        fam, n, shape, exps, k = t
        S = make_consensus_system(fam, n, shape, [2.0 ** e for e in exps[:n]])
        P = psi_problem(S)
        wc = psi_worst_case(S, mode="fast")
        base = [list(r) for r in wc.witness_exact]
        for num in (1, 1025 + k, 2 * 1024, 3 * 1024 + k):
            f = flint.fmpq(num, 1024)
            x = [[c * f for c in row] for row in base]
            vmax, zero = _max_vdot(P, x)
            checked["inside" if zero else "outside"] += 1
            if (zero and vmax < 0) or (not zero and not vmax < 0):
                bad.append((t, num))
                return True
        return False

    strat = st.tuples(st.sampled_from(FAMILIES), st.integers(2, 6), st.sampled_from(SHAPES),
                      st.lists(st.integers(-2, 2), min_size=6, max_size=6), st.integers(0, 500))
    found = hypothesis_find(strat, pred, seed=ctx.seed, max_examples=10 if ctx.quick else 50)
    if found is not None:
        return Verdict("prop1.psi_closed", stmt, "fails", method="exact max V' on drawn states",
                       counterexample={"recipe": list(map(str, found))}, details=checked)
    return Verdict("prop1.psi_closed", stmt, "holds", method=(
        "Lemma 2 gives <-eta_i, u> <= -||u||^2/2 for u in W_i, so V' < 0 unless 0 in every W_i; "
        "checked exactly (max V' over the vertices of K(Phi)) on Hypothesis-drawn systems at "
        "states on, inside and outside the boundary of Psi"), details=checked)


def decide_triangle(ctx: Context) -> Verdict:
    import sympy as sp

    stmt = "Proof of Prop. 1: on Psi, ||(B⊗I)z|| <= sum_i ||(b_i⊗I)z|| <= sum_i delta_i."
    a = sp.symbols("a0:5", nonnegative=True)
    sym = poly_nonneg_by_coefficients(sum(a) ** 2 - sum(x ** 2 for x in a), list(a))
    rng = ctx.rng(21)
    ok, count = True, 0
    for k in range(4 if ctx.quick else 15):
        fam = FAMILIES[k % len(FAMILIES)]
        n = int(rng.integers(2, 7))
        S = make_consensus_system(fam, n, SHAPES[k % len(SHAPES)], 2.0 ** rng.integers(-2, 3, n))
        P = psi_problem(S)
        wc = psi_worst_case(S, mode="fast")
        eta = eta_exact(P, [list(r) for r in wc.witness_exact])
        for i, c in enumerate(P.cells):
            count += 1
            ok &= sum((e * e for e in eta[i]), flint.fmpq(0)) <= c.delta_sq_exact
    if sym and ok:
        return Verdict("prop1.triangle", stmt, "holds", method=(
            "sympy: (sum a_i)^2 - sum a_i^2 has nonnegative coefficients (so ||y|| <= sum ||y_i||); "
            "||y_i|| <= delta_i from V_i in B_delta_i (Lemma 1), checked exactly on worst-case witnesses"),
            details={"blocks_checked": count})
    raise RuntimeError(f"prop1.triangle: internal inconsistency (symbolic {sym}, blocks {ok})")


OBLIGATIONS = [
    Obligation("prop1.vdot", "case split of V' in the proof of Prop. 1", decide_vdot),
    Obligation("prop1.psi", "invariant set Psi with int(V_i)", decide_psi),
    Obligation("prop1.psi_closed", "closed invariant set Psi", decide_psi_closed),
    Obligation("prop1.triangle", "triangle-inequality step", decide_triangle),
]
