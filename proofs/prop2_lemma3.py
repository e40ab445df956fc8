"""Steps of the proof of Proposition 2 around Lemma 3 and the lower bound on ||D_z e|| (bounds-B).

* ``prop2.lemma3_use``: "D_z e in Im(B^T ⊗ I_m)" (needed to apply Lemma 3 to D_z e in Psi).
  Im(B^T ⊗ I) is the orthogonal complement of Ker(B ⊗ I) = Ker(B) ⊗ R^m, so D_z e is in it iff
  sum_k c_k e_k z_k = 0 for every cycle vector c of the graph; trees (Ker B = {0}) always
  satisfy it, graphs with cycles need not.
* ``prop2.dze_lower``: ||D_z e|| >= c_2 ||e|| whenever ||e|| < c_1.
* ``prop2.dze_lower_corrected``: ||D_z e||^2 >= (c_1 - ||e||) ||e||^2 whenever ||e|| < c_1.
"""

from __future__ import annotations

import flint

from proofs._framework import Context, Obligation, Verdict
from proofs.prop2_common import Instance, exact_quantities, in_psi, qstr
from proofs.prop2_minimal import check_realisable, minimal_dze, minimal_lemma3_use
from proofs.prop2_steps import _find

Q = flint.fmpq

LEMMA3_USE = ("In the proof of Proposition 2: for states in Psi, D_z e in Im(B^T ⊗ I_m), so that Lemma 3 "
              "turns ||(B ⊗ I) D_z e|| <= delta into ||D_z e|| <= delta.")
DZE = "||D_z e|| = sqrt(e^T D_z~ e) >= c_2 ||e|| for ||e(0)|| < c_1 (proof of Proposition 2)."
DZE_OK = ("Corrected step: ||D_z e||^2 >= min_k ||z_k||^2 ||e||^2 >= (c_1 - ||e||) ||e||^2 whenever "
          "||e|| < c_1.")


def cycle_vectors(n: int, edges: list[tuple[int, int]]) -> list[list[int]]:
    """A basis of Ker B (integer cycle vectors) from a spanning tree and the chords."""
    import networkx as nx

    G = nx.Graph()
    G.add_nodes_from(range(n))
    index = {}
    for k, (i, j) in enumerate(edges):
        G.add_edge(i, j)
        index[(i, j)] = (k, 1)
        index[(j, i)] = (k, -1)
    T = nx.minimum_spanning_tree(G)
    out = []
    for k, (i, j) in enumerate(edges):
        if T.has_edge(i, j):
            continue
        path = nx.shortest_path(T, j, i)  # j -> ... -> i, closing i -> j
        c = [0] * len(edges)
        c[k] = 1
        for a, b in zip(path[:-1], path[1:]):
            kk, s = index[(a, b)]
            c[kk] += s
        out.append(c)
    return out


_CYCLES: dict = {}


def in_image(inst: Instance, q: dict) -> bool:
    """Exact: D_z e in Im(B^T ⊗ I) iff sum_k c_k e_k z_k = 0 for each cycle vector c."""
    m = len(inst.x[0])
    key = (inst.n, tuple(inst.edges))
    if key not in _CYCLES:
        _CYCLES[key] = cycle_vectors(inst.n, inst.edges)
    for c in _CYCLES[key]:
        for a in range(m):
            if sum((c[k] * q["e"][k] * q["z"][k][a] for k in range(len(c))), Q(0)) != 0:
                return False
    return True


def _instance_from(ex: dict, scale_actions: bool) -> Instance:
    n = 3
    edges = [(0, 1), (1, 2), (0, 2)]
    x = [[Q(v) for v in row] for row in ex["x"]]
    d2 = [Q(v) for v in ex["d2"]]
    inst = Instance(n=n, edges=edges, d2=d2, actions=[], x=x)
    q = exact_quantities(inst)
    # action sets {0, ±s e_1, ±s e_2} with s > 2 max ||y_i||_inf contain every request in int V
    s = Q(1)
    for row in q["y"]:
        for c in row:
            s = max(s, 2 * abs(c) + 1)
    U = [[Q(0), Q(0)], [s, Q(0)], [-s, Q(0)], [Q(0), s], [Q(0), -s]]
    inst.actions = [U] * n
    return inst


def _lemma3_bad(ex) -> bool:
    inst = _instance_from(ex, True)
    q = exact_quantities(inst)
    return q["e_sq"] < q["c1"] * q["c1"] and in_psi(inst, q["y"]) and not in_image(inst, q)


def _strategy():
    """Integer triangle states x and small target errors e; d_k^2 = ||z_k||^2 - e_k (kept > 0)."""
    from hypothesis import strategies as st

    def build(t):
        x = [[t[0], t[1]], [t[2], t[3]], [t[4], t[5]]]
        d2 = []
        for (i, j), ek in zip([(0, 1), (1, 2), (0, 2)], t[6:]):
            z2 = (x[i][0] - x[j][0]) ** 2 + (x[i][1] - x[j][1]) ** 2
            d2.append(Q(z2) - Q(ek, 4))
        return {"x": x, "d2": d2}

    c, e = st.integers(-3, 3), st.integers(-4, 4)
    raw = st.tuples(c, c, c, c, c, c, e, e, e)
    return raw.map(build).filter(lambda ex: all(v > 0 for v in ex["d2"]))


def decide_lemma3_use(ctx: Context) -> Verdict:
    # trees: Ker B = {0}, so Im(B^T ⊗ I) is all of R^{Mm}: no cycle vectors exist
    tree_ok = all(cycle_vectors(n, [(i, i + 1) for i in range(n - 1)]) == [] for n in range(2, 8))
    details = {"holds_for_trees": tree_ok,
               "reason": "Ker(B ⊗ I) = Ker(B) ⊗ R^m is nonzero when the graph has a cycle; D_z e can have "
                         "components there (e.g. self-stresses, where (B ⊗ I) D_z e = 0 but D_z e != 0)"}
    found = minimal_lemma3_use(in_image)
    if found is not None:
        ce, tried = found
        check_realisable(ce, "prop2.lemma3_use")
        inst = Instance.from_json(ce)
        q = exact_quantities(inst)
        ce["cycle_sums"] = [[qstr(sum((c[k] * q["e"][k] * q["z"][k][a] for k in range(3)), Q(0))) for a in range(2)]
                            for c in cycle_vectors(3, inst.edges)]
        ce["minimality"] = ("graphs with N <= 2 are trees, where the step holds (Im(B^T ⊗ I) is everything); "
                            f"N = 3 (a triangle) fails: first hit of an exhaustive search ({tried} instances)")
        details["instances_tried"] = tried
        return Verdict(id="prop2.lemma3_use", statement=LEMMA3_USE, verdict="fails",
                       method="exhaustive search over small triangle instances with realisable targets, in order of "
                              "size; exact test against the cycle space Ker B, exact Psi membership and ||e|| < c_1",
                       counterexample=ce, details=details)
    return Verdict(id="prop2.lemma3_use", statement=LEMMA3_USE, verdict="holds", method="search", details=details)


def _dze_bad(ex) -> bool:
    inst = Instance(n=3, edges=[(0, 1), (1, 2), (0, 2)], d2=[Q(v) for v in ex["d2"]], actions=[],
                    x=[[Q(v) for v in row] for row in ex["x"]])
    q = exact_quantities(inst)
    return q["e_sq"] < q["c1"] * q["c1"] and q["dze_sq"] < q["c2_sq"] * q["e_sq"]


def decide_dze(ctx: Context) -> Verdict:
    found = minimal_dze()
    if found is not None:
        ce, tried = found
        check_realisable(ce, "prop2.dze_lower")
        ce["minimality"] = ("N = 2 cannot fail (one edge: c_2 = 0); N = 3 (a path) fails: first hit of an "
                            f"exhaustive search ({tried} instances in order of size)")
        return Verdict(id="prop2.dze_lower", statement=DZE, verdict="fails",
                       method="exhaustive search over small path-3 instances with realisable targets and ||e|| < c_1, "
                              "exact rational arithmetic",
                       counterexample=ce,
                       details={"why": "c_2^2 = sum_k (d_k^2 - c_1) bounds sum_k ||z_k||^2 from below, not "
                                       "min_k ||z_k||^2; see prop2.dze_lower_corrected", "instances_tried": tried})
    return Verdict(id="prop2.dze_lower", statement=DZE, verdict="holds", method="search", details={})


def decide_dze_corrected(ctx: Context) -> Verdict:
    import sympy as sp

    M = 4
    e = sp.symbols(f"e0:{M}", real=True)
    d2 = sp.symbols(f"D0:{M}", positive=True)
    c1, rho = sp.symbols("c1 rho", real=True)
    # ||z_k||^2 = d_k^2 + e_k; the difference is a sum of e_k^2 times (d_k^2 - c_1) + (e_k + rho)
    diff = sum((d2[k] + e[k]) * e[k] ** 2 for k in range(M)) - (c1 - rho) * sum(t**2 for t in e)
    form = sum(((d2[k] - c1) + (e[k] + rho)) * e[k] ** 2 for k in range(M))
    ident = sp.expand(diff - form) == 0
    # each factor is >= 0: d_k^2 >= c_1 = min d^2, and e_k + rho >= 0 since |e_k| <= ||e|| = rho

    def bad(ex) -> bool:
        inst = Instance(n=3, edges=[(0, 1), (1, 2), (0, 2)], d2=[Q(v) for v in ex["d2"]], actions=[],
                        x=[[Q(v) for v in row] for row in ex["x"]])
        q = exact_quantities(inst)
        if not q["e_sq"] < q["c1"] * q["c1"]:
            return False
        # dze_sq < (c1 - ||e||) ||e||^2  <=>  c1 e_sq - dze_sq > ||e|| e_sq; both sides compared squared
        lhs = q["c1"] * q["e_sq"] - q["dze_sq"]
        return lhs > 0 and lhs * lhs > q["e_sq"] * q["e_sq"] * q["e_sq"]

    ex = _find(_strategy(), bad, ctx)
    ok = ident and ex is None
    return Verdict(id="prop2.dze_lower_corrected", statement=DZE_OK, verdict="holds" if ok else "fails",
                   method="sympy: ||D_z e||^2 - (c_1 - rho)||e||^2 = sum_k (d_k^2 - c_1 + e_k + rho) e_k^2 with "
                          "nonnegative factors (rho = ||e|| >= |e_k|); Hypothesis search for counterexamples",
                   counterexample=None if ex is None else {"state": ex["x"],
                                                            "distances_squared": [qstr(v) for v in ex["d2"]]},
                   details={"identity": ident})


OBLIGATIONS = [
    Obligation(id="prop2.lemma3_use", statement=LEMMA3_USE, decide=decide_lemma3_use),
    Obligation(id="prop2.dze_lower", statement=DZE, decide=decide_dze),
    Obligation(id="prop2.dze_lower_corrected", statement=DZE_OK, decide=decide_dze_corrected),
]
