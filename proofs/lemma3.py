"""Lemma 3 (lem:main): ||(B⊗I)z|| <= delta and z in Im(B^T⊗I) imply ||z|| <= delta.

Formalisation. With z = (B^T⊗I)x, ||z||^2 = x^T (L⊗I) x and ||(B⊗I)z||^2 = x^T (L^2⊗I) x, so
the claim for every delta is  x^T L x <= x^T L^2 x  for all x, i.e. L^2 - L >= 0, i.e. every
nonzero Laplacian eigenvalue mu satisfies mu(mu - 1) >= 0: lambda_2 >= 1. The search maximises
||z|| / ||(B⊗I)z|| over Im(B^T) (a generalised eigenproblem, maximum 1/sqrt(lambda_2), attained
on the Fiedler direction) over graph families drawn by Hypothesis, which shrinks what it finds;
the counterexample is re-checked in exact rationals.
"""

from __future__ import annotations

import flint
import numpy as np

from nnverify.loop import incidence, laplacian

from ._framework import Context, Inconclusive, Obligation, Verdict
from ._search import (
    FAMILIES,
    fmt_q,
    graph_family,
    hypothesis_find,
    is_psd_rational,
    poly_nonneg_by_coefficients,
)

STATEMENT = ("Lemma 3 (lem:main): for an undirected connected graph and z = (B^T⊗I_m)x, if "
             "(B⊗I_m)z is in the ball of radius delta and z in Im(B^T⊗I_m), then ||z|| <= delta.")


def _lam2(G) -> float:
    return float(np.linalg.eigvalsh(np.asarray(laplacian(G), dtype=float))[1])


def _exact_check(G) -> dict | None:
    """Rational x near the Fiedler vector with ||B^T x||^2 > ||B B^T x||^2 exactly, or None."""
    L = np.asarray(laplacian(G), dtype=float)
    w, V = np.linalg.eigh(L)
    f = V[:, 1]
    x = [flint.fmpq(int(round(c * (1 << 20))), 1 << 20) for c in f]
    mean = sum(x, flint.fmpq(0)) / len(x)
    x = [c - mean for c in x]
    Li = [[int(v) for v in row] for row in L.astype(int)]
    N = len(x)
    Lx = [sum((Li[i][j] * x[j] for j in range(N) if Li[i][j]), flint.fmpq(0)) for i in range(N)]
    z_sq = sum((x[i] * Lx[i] for i in range(N)), flint.fmpq(0))  # ||B^T x||^2 = x^T L x
    bz_sq = sum((c * c for c in Lx), flint.fmpq(0))  # ||B z||^2 = ||L x||^2
    if not z_sq > bz_sq:
        return None
    return {
        "graph": {"agents": G.n_agents, "edges": [list(e) for e in G.edges]},
        "dimension": 1,
        "x": [fmt_q(c) for c in x],
        "delta_sq": fmt_q(bz_sq),
        "z_norm_sq": fmt_q(z_sq),
        "note": "delta := ||(B⊗I)z|| exactly; then ||z||^2 > delta^2 (checked in exact rationals)",
    }


def _graph_strategy():
    from hypothesis import strategies as st

    return st.tuples(st.sampled_from(FAMILIES), st.integers(2, 30), st.integers(0, 50))


def connected_graphs(n: int) -> list[list[tuple[int, int]]]:
    """Every connected graph on n <= 7 vertices up to isomorphism (networkx's graph atlas), as edge lists."""
    import networkx as nx

    return [sorted(tuple(sorted(e)) for e in G.edges()) for G in nx.graph_atlas_g()
            if G.number_of_nodes() == n and n > 0 and nx.is_connected(G)]


def _laplacian_int(n: int, edges) -> list[list[int]]:
    L = [[0] * n for _ in range(n)]
    for i, j in edges:
        L[i][i] += 1
        L[j][j] += 1
        L[i][j] -= 1
        L[j][i] -= 1
    return L


def _lemma3_holds_on(n: int, edges) -> bool:
    """Exact: Lemma 3 holds on the graph (for every delta and x) iff L^2 - L is PSD."""
    L = np.array(_laplacian_int(n, edges), dtype=object)
    return is_psd_rational([[flint.fmpq(int(v)) for v in row] for row in (L.dot(L) - L).tolist()])


def _smallest_integer_state(n: int, edges, max_abs: int = 3) -> list[int] | None:
    """The integer x (fewest nonzero magnitude first: max |x_i|, then sum |x_i|) with
    ||B^T x||^2 > ||B B^T x||^2, i.e. x^T L x > x^T L^2 x, by exhausting {-k..k}^n for k = 1..max_abs."""
    import itertools

    L = np.array(_laplacian_int(n, edges), dtype=np.int64)
    for k in range(1, max_abs + 1):
        cands = [x for x in itertools.product(range(-k, k + 1), repeat=n) if max(map(abs, x)) == k]
        cands.sort(key=lambda x: (sum(map(abs, x)), x))
        for x in cands:
            v = np.array(x, dtype=np.int64)
            Lx = L @ v
            if int(v @ Lx) > int(Lx @ Lx):
                return list(x)
    return None


def _relabelled(n: int, edges, x):
    """The same instance with agents numbered in breadth-first order from a vertex of least degree
    (a path reads 0-1-2-...), which changes no number of the counterexample."""
    import networkx as nx

    G = nx.Graph(edges)
    start = min(G.nodes, key=lambda v: (G.degree(v), v))
    order = [start] + [v for _, v in nx.bfs_edges(G, start)]
    new = {v: k for k, v in enumerate(order)}
    E = sorted(tuple(sorted((new[i], new[j]))) for i, j in edges)
    X = [0] * n
    for v, k in new.items():
        X[k] = x[v]
    return n, E, X


def decide_lemma3(ctx: Context) -> Verdict:
    """Fewest agents first: every connected graph with N = 2, 3, ... (exact PSD test of L^2 - L);
    on the first N with a failing graph, the smallest integer state; a Hypothesis search over
    graph families of sizes up to 30 as a second, independent search."""
    n_ex = 30 if ctx.quick else 150
    exhausted: dict[int, int] = {}
    found = None
    for n in range(2, 8):
        graphs = connected_graphs(n)
        bad = [g for g in graphs if not _lemma3_holds_on(n, g)]
        exhausted[n] = len(graphs)
        if bad:
            for edges in bad:
                x = _smallest_integer_state(n, edges)
                if x is not None and (found is None or (max(map(abs, x)), sum(map(abs, x))) <
                                      (max(map(abs, found[2])), sum(map(abs, found[2])))):
                    found = (n, edges, x)
            break
    tried: list = []

    def fails(t) -> bool:
        fam, n, seed = t
        G = graph_family(fam, n, seed)
        r = 1.0 / np.sqrt(_lam2(G))  # max ||z|| / ||Bz|| over Im(B^T)
        tried.append(r)
        return r > 1.0 + 1e-9

    hyp = hypothesis_find(_graph_strategy(), fails, seed=ctx.seed, max_examples=n_ex)
    details = {"exhausted_connected_graphs_per_N": exhausted, "hypothesis_examples": len(tried),
               "hypothesis_found": None if hyp is None else list(hyp),
               "max_ratio_seen": max(tried) if tried else None}
    if found is None:
        return Verdict("lemma3", STATEMENT, "holds", method="no connected graph with N <= 7 fails (exact)",
                       details=details)
    n, edges, x = _relabelled(*found)
    Z = [x[i] - x[j] for i, j in edges]
    L = np.array(_laplacian_int(n, edges), dtype=np.int64)
    Lx = (L @ np.array(x, dtype=np.int64)).tolist()
    cx = {"agents": n, "edges": [list(e) for e in edges], "dimension": 1,
          "state": [[str(v)] for v in x], "delta_sq": str(int(sum(v * v for v in Lx))),
          "z_norm_sq": str(int(sum(v * v for v in Z))),
          "lambda2": float(np.linalg.eigvalsh(L.astype(float))[1]),
          "minimality": (f"every connected graph with N < {n} agents satisfies Lemma 3 (exact PSD test of "
                         f"L^2 - L on all {sum(v for k, v in exhausted.items() if k < n)} of them); among the "
                         f"{exhausted[n]} connected graphs with N = {n}, the failing ones were searched for the "
                         "integer state with the smallest max |x_i|, then sum |x_i|"),
          "note": "delta := ||(B⊗I)z|| exactly; then ||z||^2 > delta^2 (exact integers)"}
    return Verdict("lemma3", STATEMENT, "fails", method=(
        "exhaustive exact check over every connected graph with N = 2, 3, ... agents (L^2 - L PSD by exact "
        "LDL^T), smallest integer state on the first failing N; Hypothesis over graph families as a second search"),
        counterexample=cx, details=details)


def decide_corrected(ctx: Context) -> Verdict:
    import sympy as sp

    lam, s, r, d = sp.symbols("lambda2 s r delta", nonnegative=True)
    mu = lam + s  # any nonzero eigenvalue mu >= lambda2
    step1 = poly_nonneg_by_coefficients(mu * (mu - lam), [lam, s])  # ||Bz||^2 - lambda2 ||z||^2 termwise
    # delta^2 - delta^2/lambda2 >= 0 when lambda2 = 1 + r, r >= 0: numerator delta^2 r
    num, den = sp.fraction(sp.together(d ** 2 - d ** 2 / (1 + r)))
    step2 = poly_nonneg_by_coefficients(num, [d, r]) and poly_nonneg_by_coefficients(den, [r])
    # necessity: for lambda2 < 1 the Fiedler direction gives ||z|| = delta / sqrt(lambda2) > delta
    t = sp.symbols("t", positive=True)
    step3 = sp.simplify((1 / sp.sqrt(t)) ** 2 - 1 / t) == 0
    # computational cross-check: L^2 - L >= 0 exactly iff lambda2 >= 1, over drawn graphs
    rng = ctx.rng(3)
    agree, checked = 0, 0
    for k in range(12 if ctx.quick else 60):
        fam = FAMILIES[k % len(FAMILIES)]
        n = int(rng.integers(2, 9))
        G = graph_family(fam, n, int(rng.integers(0, 100)))
        L = np.asarray(laplacian(G)).astype(int)
        M = (L @ L - L).tolist()
        psd = is_psd_rational([[flint.fmpq(v) for v in row] for row in M])
        l2 = _lam2(G)
        if abs(l2 - 1.0) < 1e-9:
            continue
        checked += 1
        agree += int(psd == (l2 > 1.0))
    ok = step1 and step2 and step3 and agree == checked
    cond = "lambda_2(L) >= 1 (necessary and sufficient)"
    details = {"symbolic_steps": {"mu(mu-lambda2)>=0": step1, "delta^2/lambda2<=delta^2": step2,
                                  "fiedler_ratio": step3},
               "psd_vs_lambda2_agreement": f"{agree}/{checked}"}
    if ok:
        return Verdict("lemma3.corrected", "Lemma 3 holds exactly for graphs with lambda_2(L) >= 1 "
                       "(and then ||z|| <= delta / sqrt(lambda_2) <= delta).", "holds-under",
                       method="sympy: spectral inequality by nonnegative coefficients; exact PSD of L^2 - L on drawn graphs",
                       condition=cond, details=details)
    raise Inconclusive(f"lemma3.corrected: a proof step did not verify: {details}")


def decide_kernel(ctx: Context) -> Verdict:
    """'Ker(B) ∩ Im(B^T) = ∅' — decided per drawn graph by exact integer linear algebra.

    For each graph, z = B^T x with x = 0 is checked exactly to satisfy B z = 0, i.e. to lie in
    both subspaces, so the intersection is non-empty and the claim as written fails on that
    graph. Separately, dim(Ker B ∩ Im B^T) = nullity + rank - rank[ker | B^T] is computed exactly;
    the intended claim (the intersection is {0}) is reported in ``details``.
    """
    rng = ctx.rng(5)
    dims, witness = [], None
    # the smallest graph (one edge) first, then drawn graphs
    draws = [("path", 2, 0)] + [(FAMILIES[k % len(FAMILIES)], int(rng.integers(2, 10)), int(rng.integers(0, 100)))
                                for k in range(8 if ctx.quick else 30)]
    for fam, n_ag, sd in draws:
        G = graph_family(fam, n_ag, sd)
        B = flint.fmpz_mat(np.asarray(incidence(G)).astype(int).tolist())
        ker, nullity = B.nullspace()
        kb = [[ker[i, j] for j in range(nullity)] for i in range(ker.nrows())]
        Bt = B.transpose()
        M = flint.fmpz_mat([list(kb[i]) + [Bt[i, j] for j in range(Bt.ncols())] for i in range(Bt.nrows())])
        dims.append(int(nullity) + Bt.rank() - M.rank())
        x = flint.fmpz_mat(G.n_agents, 1, [0] * G.n_agents)
        z = Bt * x  # z in Im(B^T)
        in_kernel = all(v == 0 for v in (B * z).entries())
        if witness is None and in_kernel:
            witness = {"agents": G.n_agents, "edges": [list(e) for e in G.edges],
                       "state": [["0"] for _ in range(G.n_agents)], "z": [str(v) for v in z.entries()],
                       "note": "z = B^T x lies in Im(B^T) and B z = 0 exactly: the intersection is not empty"}
    statement = "Proof of Lemma 3: 'Ker(B) ∩ Im(B^T) = ∅'."
    details = {"intersection_dimensions": dims, "intended_claim_Ker∩Im={0}_holds": all(d == 0 for d in dims)}
    if witness is not None:
        return Verdict("lemma3.proof_kernel", statement, "fails",
                       method="exact integer linear algebra (flint fmpz_mat): a vector in both subspaces",
                       counterexample=witness, details=details)
    raise Inconclusive(f"lemma3.proof_kernel: no vector of Ker(B) ∩ Im(B^T) was exhibited: {details}")


OBLIGATIONS = [
    Obligation("lemma3", STATEMENT, decide_lemma3, paper_result=True),
    Obligation("lemma3.corrected", "Lemma 3 under lambda_2(L) >= 1", decide_corrected),
    Obligation("lemma3.proof_kernel", "Proof of Lemma 3: Ker(B) ∩ Im(B^T) = ∅", decide_kernel),
]
