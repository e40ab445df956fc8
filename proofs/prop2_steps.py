"""Steps of the proof of Proposition 2 that the bound depends on (bounds-B).

* ``prop2.edot``   (eq:cl_e_cont) e' = D_z^T z'                         -- sympy + search
* ``prop2.jdot``   J' = <e, D_z^T (B^T ⊗ I) u> = <(B ⊗ I) D_z e, u>      -- sympy identity
* ``prop2.sublevel`` J non-increasing along Krasovskii solutions, so ||e(t)|| <= ||e(0)||
* ``prop2.psi``    in Psi, ||(B ⊗ I) D_z e|| <= sum_i ||(b_i ⊗ I) D_z e|| <= sum_i delta_i
* ``prop2.c2_positive`` c_2^2 = sum_k (d_k^2 - c_1) > 0
"""

from __future__ import annotations


import flint
import numpy as np

from proofs._framework import Context, Obligation, Verdict
from proofs.prop2_minimal import c2_zero_instance, check_realisable
from proofs.prop2_common import cell_rows, exact_delta_sq, triangle_set

Q = flint.fmpq


def _hyp_settings(ctx: Context, n: int = 200):
    from hypothesis import HealthCheck, settings

    return settings(max_examples=40 if ctx.quick else n, database=None, derandomize=True, deadline=None,
                    suppress_health_check=list(HealthCheck))


def _find(strategy, predicate, ctx: Context, n: int = 200):
    """hypothesis.find: the shrunk (minimal) example satisfying predicate, or None."""
    from hypothesis import find
    from hypothesis.errors import NoSuchExample

    try:
        return find(strategy, predicate, settings=_hyp_settings(ctx, n))
    except NoSuchExample:
        return None


# --- prop2.edot ---------------------------------------------------------------------------------
EDOT = "(eq:cl_e_cont): the error dynamics are e' = D_z^T z' (e_k = ||z_k||^2 - d_k^2)."


def _edot_symbolic() -> dict:
    import sympy as sp

    t = sp.Symbol("t", real=True)
    d = sp.Symbol("d", positive=True)
    z = [sp.Function(f"z{a}", real=True)(t) for a in range(2)]
    e = sum(c**2 for c in z) - d**2
    true = sp.diff(e, t)
    paper = sum(c * sp.diff(c, t) for c in z)
    return {"true_minus_2paper": sp.simplify(true - 2 * paper) == 0,
            "true_minus_paper": str(sp.simplify(true - paper))}


def _edot_recheck(ce: dict) -> bool:
    """Exact: e(z + h v) = e(z) + 2 h <z, v> + h^2 ||v||^2, so e'(0) = 2<z, v> != <z, v>."""
    z = [Q(c) for c in ce["z"]]
    v = [Q(c) for c in ce["zdot"]]
    # derivative of the polynomial h -> ||z + h v||^2 - d^2 at h = 0, computed from its coefficients
    coeffs = [sum((a * a for a in z), Q(0)), 2 * sum((a * b for a, b in zip(z, v)), Q(0)),
              sum((b * b for b in v), Q(0))]
    edot = coeffs[1]
    paper = sum((a * b for a, b in zip(z, v)), Q(0))
    return edot != paper


def decide_edot(ctx: Context) -> Verdict:
    from hypothesis import strategies as st

    sym = _edot_symbolic()
    vec = st.lists(st.integers(-5, 5), min_size=2, max_size=2)
    ex = _find(st.fixed_dictionaries({"z": vec, "zdot": vec}), _edot_recheck, ctx)
    details = {"sympy": sym, "correct_form": "e' = 2 D_z^T z'"}
    if ex is not None and _edot_recheck(ex):
        return Verdict(id="prop2.edot", statement=EDOT, verdict="fails",
                       method="sympy derivative of e_k (e' - 2 D_z^T z' == 0 identically) and a Hypothesis search "
                              "(shrunk) re-checked exactly from the polynomial e(z + h z')",
                       counterexample={"agents": 2, "edges": [[0, 1]], "state": [[str(c) for c in ex["z"]], ["0", "0"]],
                                       "z": [str(c) for c in ex["z"]], "zdot": [str(c) for c in ex["zdot"]],
                                       "d_squared": "1", "target_positions": [["0", "0"], ["1", "0"]],
                                       "distances_squared": ["1"], "edge_vector_z": ex["z"],
                                       "true_edot": 2 * sum(a * b for a, b in zip(ex["z"], ex["zdot"])),
                                       "paper_edot": sum(a * b for a, b in zip(ex["z"], ex["zdot"]))},
                       details=details)
    return Verdict(id="prop2.edot", statement=EDOT, verdict="holds", method="sympy + search", details=details)


# --- prop2.jdot ---------------------------------------------------------------------------------
JDOT = ("J' = <e, D_z^T (B^T ⊗ I_m) u> = <(B ⊗ I_m) D_z e, u> for J = ||e||^2/4 along x' = u "
        "(first two lines of the proof of Proposition 2).")


def _graph_identity(n: int, edges: list[tuple[int, int]]) -> bool:
    import sympy as sp

    m = 2
    x = sp.Matrix(n * m, 1, lambda r, c: sp.Symbol(f"x{r}", real=True))
    u = sp.Matrix(n * m, 1, lambda r, c: sp.Symbol(f"u{r}", real=True))
    d = [sp.Symbol(f"d{k}", positive=True) for k in range(len(edges))]
    z = [sp.Matrix([x[i * m + a] - x[j * m + a] for a in range(m)]) for i, j in edges]
    e = sp.Matrix([z[k].dot(z[k]) - d[k] ** 2 for k in range(len(edges))])
    J = e.dot(e) / 4
    Jdot = sum(sp.diff(J, x[r]) * u[r] for r in range(n * m))
    # paper's expression e^T D_z^T (B^T ⊗ I) u: (B^T ⊗ I) u has blocks u_i - u_j
    zu = [sp.Matrix([u[i * m + a] - u[j * m + a] for a in range(m)]) for i, j in edges]
    paper1 = sum(e[k] * z[k].dot(zu[k]) for k in range(len(edges)))
    # <(B ⊗ I) D_z e, u>: agent i receives +e_k z_k, agent j -e_k z_k
    y = [sp.zeros(m, 1) for _ in range(n)]
    for k, (i, j) in enumerate(edges):
        y[i] += e[k] * z[k]
        y[j] -= e[k] * z[k]
    paper2 = sum(y[i].dot(sp.Matrix([u[i * m + a] for a in range(m)])) for i in range(n))
    return sp.expand(Jdot - paper1) == 0 and sp.expand(paper1 - paper2) == 0


def decide_jdot(ctx: Context) -> Verdict:
    cases = {"edge": (2, [(0, 1)]), "path3": (3, [(0, 1), (1, 2)]), "K3": (3, [(0, 1), (1, 2), (0, 2)])}
    if not ctx.quick:
        cases["K4"] = (4, [(i, j) for i in range(4) for j in range(i + 1, 4)])
    results = {name: _graph_identity(n, edges) for name, (n, edges) in cases.items()}
    ok = all(results.values())
    # J is a sum over edges of e_k^2/4, and each side of the identity is a sum over edges of the
    # same per-edge terms, so the single-edge identity proves it for every graph.
    return Verdict(id="prop2.jdot", statement=JDOT, verdict="holds" if ok else "fails",
                   method="sympy: chain rule dJ/dt = grad J . u expanded against both expressions; the "
                          "single-edge identity implies every graph (J and both sides are sums over edges)",
                   counterexample=None if ok else {"graphs_failing": [k for k, v in results.items() if not v]},
                   details={"identity_checked": results,
                            "note": "holds with the true e' = 2 D_z^T z' (the factor 2 cancels the 1/4 -> 1/2)"})


# --- prop2.sublevel -------------------------------------------------------------------------------
SUBLEVEL = ("J(e(t)) is non-increasing along Krasovskii solutions of (eq:incl_cl_z_nnc), hence "
            "||e(t)|| <= ||e(0)|| for all t >= 0.")


def _phi_exact(U: list[list[Q]], eta: list[Q]) -> list[int]:
    d = [sum(((a - b) ** 2 for a, b in zip(u, eta)), Q(0)) for u in U]
    best = min(d)
    return [k for k, v in enumerate(d) if v == best]


def decide_sublevel(ctx: Context) -> Verdict:
    import sympy as sp
    from hypothesis import strategies as st

    u = sp.Matrix(sp.symbols("u0 u1", real=True))
    y = sp.Matrix(sp.symbols("y0 y1", real=True))
    ident = sp.expand((u + y).dot(u + y) - y.dot(y) - (u.dot(u) + 2 * u.dot(y))) == 0
    # search: J' = sum_i <y_i, w_i>, w_i in conv phi_i(-y_i); a counterexample is a vertex u of
    # phi_i(-y_i) with <u, y_i> > -||u||^2/2 (then some Krasovskii velocity could increase J)
    rat = st.fractions(min_value=-3, max_value=3, max_denominator=8)
    pt = st.lists(rat, min_size=2, max_size=2)
    strat = st.fixed_dictionaries({"U": st.lists(pt, min_size=3, max_size=7), "y": pt})

    def bad(ex) -> bool:
        U = [[Q(0), Q(0)]] + [[Q(c.numerator, c.denominator) for c in p] for p in ex["U"]]
        yv = [Q(c.numerator, c.denominator) for c in ex["y"]]
        for k in _phi_exact(U, [-c for c in yv]):
            ip = sum((a * b for a, b in zip(U[k], yv)), Q(0))
            if ip > -sum((a * a for a in U[k]), Q(0)) / 2:
                return True
        return False

    ex = _find(strat, bad, ctx, n=80)
    ok = ident and ex is None
    return Verdict(id="prop2.sublevel", statement=SUBLEVEL, verdict="holds" if ok else "fails",
                   method=("sympy identity ||u+y||^2 - ||y||^2 = ||u||^2 + 2<u,y> (so u in phi(-y), compared "
                           "with 0 in U, gives <u,y> <= -||u||^2/2), the J' identity of prop2.jdot, convexity "
                           "of conv phi_i; Hypothesis search over exact action sets and requests"),
                   counterexample=None if ex is None else {"U": [[str(c) for c in p] for p in ex["U"]],
                                                            "y": [str(c) for c in ex["y"]]},
                   details={"identity": ident, "uses": ["prop2.jdot", "lemma2"],
                            "consequence": "r = ||e(x0)|| bounds ||e(t)||; it is the fallback upper bound"})


# --- prop2.psi ---------------------------------------------------------------------------------------
PSI = ("In Psi, ||(b_i ⊗ I) D_z e|| <= delta_i for every i, hence "
       "||(B ⊗ I) D_z e|| <= sum_i ||(b_i ⊗ I) D_z e|| <= delta = sum_i delta_i.")


def decide_psi(ctx: Context) -> Verdict:
    import sympy as sp

    a = sp.symbols("a0:5", nonnegative=True)
    # (sum a)^2 - sum a^2 = 2 sum_{i<j} a_i a_j >= 0 for a_i >= 0
    cross = sp.expand(sum(a) ** 2 - sum(t**2 for t in a) - 2 * sum(a[i] * a[j] for i in range(5) for j in range(i + 1, 5)))
    ident = cross == 0
    # exact: the vertices of each cell have norm <= delta_i (delta_i = max over vertices, Lemma 1)
    rng = ctx.rng(11)
    worst = Q(0)
    checked = 0
    for _ in range(5 if ctx.quick else 40):
        U = triangle_set(float(rng.uniform(0.1, 2)), float(rng.uniform(0, 2 * np.pi)))
        d2 = exact_delta_sq(U)
        rows = cell_rows(U)
        import itertools

        for (p, b), (c, dd) in itertools.combinations(rows, 2):
            det = p[0] * c[1] - p[1] * c[0]
            if det == 0:
                continue
            v = [(b * c[1] - p[1] * dd) / det, (p[0] * dd - b * c[0]) / det]
            if all(sum((s * t for s, t in zip(u, v)), Q(0)) <= h for u, h in rows):
                checked += 1
                worst = max(worst, (v[0] ** 2 + v[1] ** 2) - d2)
    ok = ident and worst <= 0
    return Verdict(id="prop2.psi", statement=PSI, verdict="holds" if ok else "fails",
                   method="sympy identity (sum a)^2 - sum a^2 = 2 sum a_i a_j (triangle inequality of norms of "
                          "blocks); exact vertex enumeration of V_{U_i}(0) for random cells",
                   details={"identity": ident, "vertices_checked": checked,
                            "note": "sharper: ||(B ⊗ I) D_z e|| <= sqrt(sum_i delta_i^2), used by the corrected bounds"})


# --- prop2.c2_positive -------------------------------------------------------------------------------
C2 = "c_2^2 = sum_k (d_k^2 - c_1) > 0 (the proof divides by c_2)."


def decide_c2(ctx: Context) -> Verdict:
    from hypothesis import strategies as st

    strat = st.lists(st.integers(1, 9), min_size=3, max_size=6)

    def bad(d2) -> bool:
        c1 = min(d2)
        return sum(v - c1 for v in d2) == 0

    ex = _find(strat, bad, ctx)
    if ex is not None:
        ce = c2_zero_instance()
        check_realisable(ce, "prop2.c2_positive")
        ce["note"] = ("one edge (the fewest agents): c_2^2 = d_1^2 - c_1 = 0; the same happens whenever all desired "
                      "distances are equal (e.g. a regular polygon on a cycle, the circle design of section IV): "
                      "delta/c_2 is undefined")
        ce["search_hit"] = ex
        return Verdict(id="prop2.c2_positive", statement=C2, verdict="fails",
                       method="Hypothesis search over integer d_k^2 (shrunk), exact integer arithmetic; the smallest "
                              "realisable instance (one edge) re-checked exactly",
                       counterexample=ce, details={})
    return Verdict(id="prop2.c2_positive", statement=C2, verdict="holds", method="search", details={})


OBLIGATIONS = [
    Obligation(id="prop2.edot", statement=EDOT, decide=decide_edot),
    Obligation(id="prop2.jdot", statement=JDOT, decide=decide_jdot),
    Obligation(id="prop2.sublevel", statement=SUBLEVEL, decide=decide_sublevel),
    Obligation(id="prop2.psi", statement=PSI, decide=decide_psi),
    Obligation(id="prop2.c2_positive", statement=C2, decide=decide_c2),
]
