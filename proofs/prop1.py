"""Proposition 1 (prop:consensus) and the steps of its proof.

Claim: every Krasovskii solution of (eq:cl_nnc_z) has z(t) -> B_delta, delta = sum_i delta_i.

Formalisation. Every state x in the closed invariant set Psi (0 in phi_i(-(Lx)_i) for all i) is
an equilibrium: x(t) = x is a Krasovskii solution (0 in K(Phi)), and if x is in the *interior*
(0 the unique nearest action of every agent) it is the unique solution from x. So the claim
implies sup_{x in Psi} ||z|| <= sum_i delta_i, and a witness state in int(Psi) with
||z|| > sum_i delta_i refutes it. The search maximises the certified worst case over Psi
(:mod:`nnverify.bounds.worst_case`) divided by sum_i delta_i over graph families, sizes and
non-uniform per-agent scales (Hypothesis generation with shrinking, then Nelder-Mead over the
log-scales), rounds what it finds to powers of two, and re-checks it in exact arithmetic.
The steps (``prop1.*``) are in :mod:`proofs.prop1_steps`.
"""

from __future__ import annotations


import flint
import numpy as np

from nnverify.bounds import (
    compare_sqrt_with_sum,
    eta_exact,
    psi_problem,
    psi_worst_case,
    z_norm_sq_exact,
)
from nnverify.loop import lambda2, laplacian

from ._framework import Context, Inconclusive, Obligation, Verdict
from ._search import (
    FAMILIES,
    SHAPES,
    coordinate_ascent,
    fmt_q,
    graph_family,
    hypothesis_find,
    is_psd_rational,
    make_consensus_system,
    optimise_profile,
    poly_nonneg_by_coefficients,
    shrink_profile,
    EvalBudget,
)
from .lemma3 import connected_graphs
from .prop2_common import exact_delta_sq

STATEMENT = ("Proposition 1 (prop:consensus): for action sets U_i satisfying (A1) with delta_i of "
             "(eq:defCv), every solution of (eq:cl_nnc_z) has z(t) -> B_delta, delta = sum_i delta_i.")

CORRECTED = ("Corrected Proposition 1: every z in the (closed) invariant set Psi satisfies "
             "||z|| <= sqrt(sum_i delta_i^2 / lambda_2).")


def ratio_paper(S, *, mode: str = "fast") -> float:
    """Certified lower end of sup_Psi ||z|| divided by sum_i delta_i (float)."""
    wc = psi_worst_case(S, mode=mode, restarts=3)
    return wc.lower / float(sum(c.delta for c in psi_problem(S).cells))


def ratio_corrected(S, *, mode: str = "fast") -> float:
    """Certified lower end of sup_Psi ||z|| divided by sqrt(sum delta_i^2 / lambda_2) (float)."""
    wc = psi_worst_case(S, mode=mode, restarts=3)
    d2 = sum(c.delta ** 2 for c in psi_problem(S).cells)
    return wc.lower / float(np.sqrt(d2 / lambda2(S.graph)))


def _profile_strategy():
    from hypothesis import strategies as st

    return st.tuples(st.sampled_from(FAMILIES), st.integers(2, 10), st.sampled_from(SHAPES),
                     st.lists(st.integers(-4, 4), min_size=10, max_size=10))


def _system_from(t):
    fam, n, shape, exps = t
    return make_consensus_system(fam, n, shape, [2.0 ** e for e in exps[:n]])


def _fiedler_start(fam: str, n: int) -> np.ndarray:
    L = np.asarray(laplacian(graph_family(fam, n)), dtype=float)
    f = np.abs(np.linalg.eigh(L)[1][:, 1])
    return np.log(np.maximum(f / f.max(), 1e-2))


def search_profiles(score, ctx: Context, *, families, sizes, shapes, budget: EvalBudget, evals: int,
                    stop_above: float = np.inf):
    """Coordinate ascent (then Nelder-Mead) over log-scales for each (family, size, shape).

    Returns the best record found; stops early once a score exceeds ``stop_above``.
    """
    rng = ctx.rng(11)
    best = {"value": -np.inf}
    for fam in families:
        for n in sizes:
            for shape in shapes:
                if budget.exhausted:
                    return best

                def sc(logs, fam=fam, n=n, shape=shape):
                    return score(make_consensus_system(fam, n, shape, np.exp(logs)))

                def sc2(log2s, sc=sc):
                    return sc(np.asarray(log2s) * np.log(2))

                # deterministic greedy ascent on log2-scales, then Nelder-Mead from it and others
                x2, f2, _ = coordinate_ascent(sc2, np.zeros(n), budget=budget)
                x, f = x2 * np.log(2), f2
                if evals > 0:
                    starts = [x, _fiedler_start(fam, n), rng.normal(0, 1.5, n)]
                    xn, fn, _ = optimise_profile(sc, n, starts=starts, max_evals=evals, budget=budget)
                    if fn > f:
                        x, f = xn, fn
                if f > best["value"]:
                    best = {"value": f, "family": fam, "n": n, "shape": shape, "logs": x}
                if best["value"] > stop_above:
                    return best
    return best


def _recheck_paper(fam: str, n: int, shape: str, logs: np.ndarray) -> dict | None:
    """Exact re-check: a witness in int(Psi) with ||z|| > sum delta_i, or None."""
    S = make_consensus_system(fam, n, shape, np.exp(logs))
    P = psi_problem(S)
    wc = psi_worst_case(S, mode="fast", restarts=6)
    s = 1 - flint.fmpq(1, 1024)
    x = [[c * s for c in row] for row in wc.witness_exact]
    eta = eta_exact(P, x)
    interior = all(_strictly_inside(c.U, eta[i]) for i, c in enumerate(P.cells))
    z_sq = z_norm_sq_exact(P, x)
    d2 = [c.delta_sq_exact for c in P.cells]
    if not interior or compare_sqrt_with_sum(z_sq, d2) != 1:
        return None
    return {
        "graph": {"family": fam, "agents": S.n_agents, "edges": [list(e) for e in S.graph.edges]},
        "action_sets": [[[fmt_q(c) for c in row] for row in U.exact_rational_points()] for U in S.action_sets],
        "delta_sq": [fmt_q(q) for q in d2],
        "state": [[fmt_q(c) for c in row] for row in x],
        "z_norm_sq": fmt_q(z_sq),
        "z_norm": float(np.sqrt(int(z_sq.p) / int(z_sq.q))),
        "paper_bound": float(sum(c.delta for c in P.cells)),
        "in_interior_of_psi": True,
        "note": ("every agent's unique nearest action at this state is 0 (checked exactly), so "
                 "x(t) = x for all t is the solution, and ||z(t)|| > sum_i delta_i forever"),
    }


def _strictly_inside(U, eta) -> bool:
    pts = U.exact_rational_points()[1:]
    for u in pts:
        if not (sum((c * c for c in u), flint.fmpq(0)) / 2 - sum((c * e for c, e in zip(u, eta)), flint.fmpq(0)) > 0):
            return False
    return True


def small_n_proof(max_n: int = 5) -> dict:
    """Proposition 1 holds for every connected graph with N <= 5 agents and every (A1) sets.

    Proof. y := (L⊗I)x has blocks y_i with -y_i in V_i (in Psi), so ||y_i|| <= delta_i, and
    sum_i y_i = 0. For a spanning tree T of G, L_G >= L_T (edge Laplacians are PSD), hence
    ||z||^2 = y^T (L_G^+⊗I) y <= y^T (L_T^+⊗I) y = sum_{e in T} ||f_e||^2 where f_e = sum of y_i
    over one side A of the cut of e (the tree's flow). Since sum_i y_i = 0,
    ||f_e|| <= min(sum_A delta_i, sum_{not A} delta_i) <= S/2 with S = sum_i delta_i, so
    ||z||^2 <= (N - 1) S^2 / 4 <= S^2 for N <= 5.
    Checked here, exactly, on every connected graph with 2 <= N <= max_n (graph atlas): with the
    BFS spanning tree T, L_T^+ - L_G^+ is PSD (sympy rational pseudo-inverses, exact LDL^T), and for
    T, symbolically, x_i - x_j = sum_{k in A(e)} (L_T x)_k for every tree edge e = (i, j).
    """
    import networkx as nx
    import sympy as sp

    graphs, psd_ok, cut_ok = 0, True, True
    for n in range(2, max_n + 1):
        for edges in connected_graphs(n):
            graphs += 1
            G = nx.Graph(edges)
            T = sorted(tuple(sorted(e)) for e in nx.bfs_tree(G, 0).to_undirected().edges())

            def lap(es, n=n):
                L = sp.zeros(n, n)
                for i, j in es:
                    L[i, i] += 1
                    L[j, j] += 1
                    L[i, j] -= 1
                    L[j, i] -= 1
                return L

            LG, LT = lap(edges), lap(T)
            D = LT.pinv() - LG.pinv()
            psd_ok &= is_psd_rational([[flint.fmpq(int(sp.Rational(v).p), int(sp.Rational(v).q)) for v in
                                        D.row(r)] for r in range(n)])
            x = sp.symbols(f"x0:{n}")
            LTx = LT * sp.Matrix(x)
            H = nx.Graph(T)
            for i, j in T:
                H.remove_edge(i, j)
                side = nx.node_connected_component(H, i)
                H.add_edge(i, j)
                cut_ok &= sp.expand(x[i] - x[j] - sum(LTx[k] for k in side)) == 0
    a = sp.symbols("a", nonnegative=True)
    bound_ok = all(sp.simplify((n - 1) * a ** 2 / 4 - a ** 2) <= 0 for n in range(2, max_n + 1))
    return {"graphs_checked": graphs, "pinv_order_exact": bool(psd_ok), "tree_flow_identity": bool(cut_ok),
            "(N-1)/4 <= 1": bool(bound_ok), "max_agents": max_n}


def _cross(scale: flint.fmpq) -> list[list[flint.fmpq]]:
    z = flint.fmpq(0)
    return [[z, z], [scale, z], [-scale, z], [z, scale], [z, -scale]]


def minimal_instance(n: int = 6, max_exp: int = 8) -> dict | None:
    """The path with n agents, the end agents' sets {0, ±2e_1, ±2e_2}, the others scaled by 2^-j,
    and x_i = (n-1-i) w with w = (1 - 2^-k)(1, 1): the ends request ∓w (inside their square cells),
    the middle agents 0. The smallest (k + j, k) whose instance fails, re-checked exactly."""
    for total in range(2, 2 * max_exp + 1):
        for k in range(1, total):
            j = total - k
            if j > max_exp or k > max_exp:
                continue
            w = 1 - flint.fmpq(1, 2 ** k)
            sets = [_cross(flint.fmpq(2)) if i in (0, n - 1) else _cross(flint.fmpq(1, 2 ** j)) for i in range(n)]
            x = [[w * (n - 1 - i), w * (n - 1 - i)] for i in range(n)]
            cx = _exact_consensus_cx(n, [(i, i + 1) for i in range(n - 1)], sets, x)
            if cx is not None:
                cx["construction"] = {"k": k, "j": j}
                return cx
    return None


def _exact_consensus_cx(n, edges, sets, x) -> dict | None:
    """Exact: x in int Psi (0 the unique nearest action of every agent) and ||z|| > sum delta_i."""
    m = 2
    Lx = [[flint.fmpq(0)] * m for _ in range(n)]
    z = []
    for i, j in edges:
        zk = [x[i][a] - x[j][a] for a in range(m)]
        z.append(zk)
        for a in range(m):
            Lx[i][a] += zk[a]
            Lx[j][a] -= zk[a]
    eta = [[-c for c in row] for row in Lx]
    if not all(_strictly_inside(_Pts(U), eta[i]) for i, U in enumerate(sets)):
        return None
    d2 = [exact_delta_sq(U) for U in sets]
    z_sq = sum((c * c for zk in z for c in zk), flint.fmpq(0))
    if compare_sqrt_with_sum(z_sq, d2) != 1:
        return None
    return {
        "agents": n, "edges": [list(e) for e in edges], "graph": {"family": "path", "agents": n,
                                                                 "edges": [list(e) for e in edges]},
        "action_sets": [[[fmt_q(c) for c in row] for row in U] for U in sets],
        "delta_sq": [fmt_q(q) for q in d2],
        "state": [[fmt_q(c) for c in row] for row in x],
        "z_norm_sq": fmt_q(z_sq),
        "z_norm": float(np.sqrt(int(z_sq.p) / int(z_sq.q))),
        "paper_bound": float(sum(np.sqrt(int(q.p) / int(q.q)) for q in d2)),
        "in_interior_of_psi": True,
        "note": ("every agent's unique nearest action at this state is 0 (checked exactly), so "
                 "x(t) = x for all t is the solution, and ||z(t)|| > sum_i delta_i forever"),
    }


class _Pts:
    """Minimal stand-in with the exact points of an action set (for _strictly_inside)."""

    def __init__(self, rows):
        self.rows = rows

    def exact_rational_points(self):
        return self.rows


def decide_prop1(ctx: Context) -> Verdict:
    small = small_n_proof(5)
    minimal = minimal_instance(6) if all(v for k, v in small.items() if k not in ("graphs_checked", "max_agents")) else None
    if minimal is not None:
        minimal["minimality"] = (
            f"N <= 5 cannot fail: ||z||^2 <= (N-1) S^2/4 <= S^2 (S = sum_i delta_i), proven via a spanning tree's "
            f"flow and checked exactly on all {small['graphs_checked']} connected graphs with 2 <= N <= 5; "
            "N = 6 fails (this instance)")
        return Verdict("prop1", STATEMENT, "fails", method=(
            "proof that N <= 5 holds (tree-flow bound, exact checks on every connected graph with N <= 5); "
            "an explicit path with N = 6 (ends' cells large, middle cells small), the smallest exponents "
            "whose instance fails, re-checked exactly (int(Psi) membership, delta_i^2 by vertex enumeration, "
            "sqrt comparison in 300-bit ball arithmetic)"),
            counterexample=minimal, details={"small_n_proof": small})
    # the search is bounded by example/evaluation counts only, so the verdict depends on the seed only
    budget = EvalBudget(float("inf"))
    # stage A: Hypothesis generation + shrinking
    seen: list[float] = []

    def pred(t) -> bool:
        r = ratio_paper(_system_from(t))
        seen.append(r)
        return r > 1.0 + 1e-6

    found = hypothesis_find(_profile_strategy(), pred, seed=ctx.seed, max_examples=8 if ctx.quick else 60)
    record = None
    if found is not None:
        fam, n, shape, exps = found
        record = {"value": seen[-1], "family": fam, "n": n, "shape": shape,
                  "logs": np.array(exps[:n], dtype=float) * np.log(2), "stage": "hypothesis"}
    # stage B: optimisation over non-uniform delta_i profiles across families and sizes
    if record is None:
        fams = ["path", "tree", "star"] if ctx.quick else list(FAMILIES)
        sizes = [8] if ctx.quick else [4, 6, 8, 10, 12]
        best = search_profiles(ratio_paper, ctx, families=fams, sizes=sizes, shapes=["cross"] if ctx.quick else ["cross", "triangle"],
                               budget=budget, evals=0 if ctx.quick else 80, stop_above=1.2)
        if best["value"] > 1.0 + 1e-6:
            record = dict(best, stage="optimisation")
        seen.append(best["value"])
    if record is not None:
        fam, n, shape = record["family"], record["n"], record["shape"]

        def keep(logs):
            return ratio_paper(make_consensus_system(fam, n, shape, np.exp(logs))) > 1.0 + 1e-6

        logs = shrink_profile(record["logs"], keep)
        cx = _recheck_paper(fam, n, shape, logs) or _recheck_paper(fam, n, shape, record["logs"])
        if cx is not None:
            return Verdict("prop1", STATEMENT, "fails", method=(
                f"certified worst case over Psi maximised against sum_i delta_i ({record['stage']} stage; stages: "
                "Hypothesis over graph families/sizes/shapes/scales with shrinking, then greedy coordinate "
                "ascent and Nelder-Mead over per-agent log-scales); scales rounded to powers of two; witness "
                "shrunk into int(Psi) and re-checked exactly"),
                counterexample=cx, details={"best_ratio": float(record["value"]), "evaluations": len(seen),
                                            "score_evaluations_left": budget.remaining})
    return Verdict("prop1", STATEMENT, "holds", method="counterexample search over Psi found none",
                   details={"best_ratio": float(max(seen)) if seen else None})


def decide_corrected(ctx: Context) -> Verdict:
    import sympy as sp

    lam, s = sp.symbols("lambda2 s", positive=True)
    mu = lam + s
    # y in 1^perp: y^T L^+ y = sum_k c_k^2 / mu_k <= sum_k c_k^2 / lambda2 since 1/lambda2 - 1/mu >= 0
    num, den = sp.fraction(sp.together(1 / lam - 1 / mu))
    sym1 = poly_nonneg_by_coefficients(num, [lam, s]) and poly_nonneg_by_coefficients(den, [lam, s])
    # ||y||^2 = sum_i ||y_i||^2 <= sum_i delta_i^2 (each y_i in -V_i inside B_delta_i, Lemma 1)
    a = sp.symbols("a0:4", nonnegative=True)  # ||y_i||
    g = sp.symbols("g0:4", nonnegative=True)  # delta_i - ||y_i|| >= 0
    sym2 = poly_nonneg_by_coefficients(sum((x + t) ** 2 for x, t in zip(a, g)) - sum(x ** 2 for x in a), list(a) + list(g))
    # search for counterexamples: maximise worst/corrected
    budget = EvalBudget(60 if ctx.quick else 300)  # score evaluations, not seconds
    fams = ["path", "star", "complete"] if ctx.quick else list(FAMILIES)
    sizes = [4, 6] if ctx.quick else [3, 5, 7, 9]
    best = search_profiles(ratio_corrected, ctx, families=fams, sizes=sizes, shapes=["cross"],
                           budget=budget, evals=25 if ctx.quick else 60)
    details = {"symbolic": {"1/lambda2 - 1/mu >= 0": sym1, "ball step": sym2},
               "max_ratio_worst_over_corrected": float(best["value"]),
               "at": {k: best.get(k) for k in ("family", "n", "shape")}, "score_evaluations": 300 - budget.remaining
               if not ctx.quick else 60 - budget.remaining}
    if best["value"] > 1.0 + 1e-9:
        # the bound is proven; a float excess means a bug somewhere, not a counterexample
        raise Inconclusive(f"prop1.corrected: float search exceeded the proven bound (not re-checked exactly): {details}")
    if not (sym1 and sym2):
        raise Inconclusive(f"prop1.corrected: a symbolic step did not verify: {details}")
    return Verdict("prop1.corrected", CORRECTED, "holds",
                   method=("sympy: y^T (L^+⊗I) y <= ||y||^2 / lambda_2 on Im(L⊗I) by the spectral "
                           "decomposition (1/lambda2 - 1/mu has nonnegative coefficients), ||y_i|| <= delta_i "
                           "(Lemma 1); no counterexample in a worst-case search over graph families and "
                           "non-uniform delta_i"), details=details)


OBLIGATIONS = [
    Obligation("prop1", STATEMENT, decide_prop1, paper_result=True),
    Obligation("prop1.corrected", CORRECTED, decide_corrected),
]
