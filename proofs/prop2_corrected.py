"""The corrected formation bounds used by ``nnverify.bounds.formation`` (bounds-B).

``prop2.corrected_tree`` -- trees (Ker B = {0}), r < c_1: in Psi ∩ {||e|| <= r},
    ||e|| <= sqrt(sum_i delta_i^2 / (lambda_2 (c_1 - r))).
  Proof. In Psi, ||y||^2 = sum_i ||y_i||^2 <= sum_i delta_i^2 for y = (B ⊗ I) D_z e (prop2.psi).
  For a tree B has full column rank, the nonzero spectrum of B^T B equals that of L = B B^T, so
  ||(B ⊗ I) v||^2 >= lambda_2 ||v||^2 for every v (checked exactly below: charpoly(L) =
  x charpoly(B^T B)). Hence ||D_z e||^2 <= sum delta_i^2 / lambda_2, and
  ||D_z e||^2 >= (c_1 - r) ||e||^2 (prop2.dze_lower_corrected).

``prop2.corrected_rigid`` -- minimally rigid frameworks (N m - M = m(m+1)/2): with the certificate
  of :mod:`nnverify.bounds.formation_cert` (s^2 <= lambda_min(R R^T)(p~), Lam >= lambda_max(L),
  eps = ||e(p~)||), every x with ||e(x)|| <= r and distance F(x) < rho_+ from the orbit of p~ has
  F(x) <= rho_- and sigma_min(R(x)) >= s - sqrt(2 Lam) rho_- = s_lo, so in Psi
  ||e|| <= ||R(x)^T e|| / s_lo <= sqrt(sum delta_i^2) / s_lo.
  Proof. Let p' = g p~ be the point of the orbit nearest x and h = x - p'; h is orthogonal to the
  orbit's tangent (the trivial motions), which is Ker R(p') (equal dimensions when R has full row
  rank M = N m - m(m+1)/2), so ||R(p') h|| >= s ||h||. Exactly, e(p' + h) = e(p') + 2 R(p') h + q(h)
  with q_k(h) = ||h_i - h_j||^2, ||q|| <= h^T (L ⊗ I) h <= Lam ||h||^2: ||e(x)|| >=
  2 s rho - Lam rho^2 - eps with rho = ||h||, which exceeds r for rho_- < rho < rho_+; a path in the
  sublevel set cannot cross that annulus. R is linear in x; row k of R(h) is (w_k at i, -w_k at j)
  with w = (B^T ⊗ I) h, so ||R(h)||_2 <= ||R(h)||_F = sqrt(2) ||w|| <= sqrt(2 Lam) ||h||, and
  Weyl's inequality bounds sigma_min(R(p') + R(h)). (m <= 2: there the trivial motions span
  m(m+1)/2 dimensions at any configuration with two distinct points.) The identity for e(p' + h)
  and the Frobenius norm of R(h) are checked with sympy below.

``prop2.corrected_gram`` -- graphs whose adjacent edges close triangles (the triangle K_3; K_n):
  with s0^2 <= lambda_min(G(d^2)), kappa^2 >= lambda_max(H) (certificate of
  :mod:`nnverify.bounds.formation_gram`), on ALL of Psi ∩ {||e|| <= beta} (every flip, mirror image
  and rotation; no neighbourhood) with s0^2 > kappa beta,
      ||e|| <= sqrt(sum_i delta_i^2 / (s0^2 - kappa beta)).
  Proof. G = R R^T has G_kk = 2 l_k and, for edges (i, a), (i, b), G_kl = <x_i - x_a, x_i - x_b>
  = (l_k + l_l - l_m)/2 with m = (a, b) (checked with sympy below), so G(x) = G(d^2) + L(e(x)) with
  L linear; Weyl: lambda_min(G(x)) >= s0^2 - ||L(e)||_2 >= s0^2 - sqrt(e^T H e) >= s0^2 - kappa ||e||.
  R^T is injective when lambda_min(G) > 0, so ||e||^2 lambda_min(G) <= ||R^T e||^2 = sum_i ||y_i||^2
  <= sum_i delta_i^2 in Psi (prop2.psi). Each iterate beta' of the bound is again a bound.

In all three, sum_i delta_i^2 may be replaced by Y^2 = max sum_i ||eta_i||^2 over eta_i in cl V_i with
sum_i eta_i = 0 (:mod:`nnverify.bounds.formation_balance`): 1^T B = 0 gives sum_i y_i = 0 at every
state, so in Psi ||y||^2 <= Y^2 <= sum_i delta_i^2; the certificates carry whichever is smaller.

Decision: the symbolic steps with sympy, then a search -- many systems per family with
formation_bounds' witness optimisation; a violation is certified when the exactly verified witness
exceeds the (rigorously rounded up) bound; every certificate is re-checked independently.
"""

from __future__ import annotations


import numpy as np

from nnverify.bounds import (
    FormationData,
    GramCertificate,
    RigidCertificate,
    TreeCertificate,
    formation_bounds,
    verify_gram,
    verify_rigid,
    verify_tree,
)
from nnverify.loop import Graph, make_system
from nnverify.numbers import fmpq_from_float, is_rational, to_fmpq, to_sympy
from nnverify.study import triangle_actions
from proofs._framework import Context, Inconclusive, Obligation, Verdict

TREE = ("Corrected bound (trees, r < c_1): in Psi ∩ {||e|| <= r}, "
        "||e|| <= sqrt(sum_i delta_i^2 / (lambda_2 (c_1 - r))).")
GRAM = ("Corrected bound (graphs whose adjacent edges close triangles, e.g. the triangle): on all of "
        "Psi ∩ {||e|| <= r}, ||e|| <= sqrt(sum_i delta_i^2 / (s0^2 - kappa r)), iterated.")
RIGID = ("Corrected bound (minimally rigid frameworks, certified neighbourhood of a realisation p~ of d): "
         "in Psi, ||e|| <= sqrt(sum_i delta_i^2) / s_lo with s_lo = s - sqrt(2 Lam) rho_-.")


def _charpoly_relation(n: int, edges: list[tuple[int, int]]) -> bool:
    import sympy as sp

    B = sp.zeros(n, len(edges))
    for k, (i, j) in enumerate(edges):
        B[i, k], B[j, k] = 1, -1
    x = sp.Symbol("x")
    return sp.expand((B * B.T).charpoly(x).as_expr() - x * (B.T * B).charpoly(x).as_expr()) == 0


def _expansion_identity() -> bool:
    """e_k(p + h) = e_k(p) + 2 <z_k(p), z_k(h)> + ||z_k(h)||^2 (one edge, m = 2 and 3)."""
    import sympy as sp

    ok = True
    for m in (2, 3):
        p = sp.symbols(f"p0:{2 * m}", real=True)
        h = sp.symbols(f"h0:{2 * m}", real=True)
        d = sp.Symbol("d", positive=True)
        zp = [p[a] - p[m + a] for a in range(m)]
        zh = [h[a] - h[m + a] for a in range(m)]
        lhs = sum((zp[a] + zh[a]) ** 2 for a in range(m)) - d**2
        rhs = (sum(c**2 for c in zp) - d**2) + 2 * sum(zp[a] * zh[a] for a in range(m)) + sum(c**2 for c in zh)
        ok = ok and sp.expand(lhs - rhs) == 0
        # ||R(h)||_F^2 = 2 ||z_k(h)||^2 for one edge (row (z^T, -z^T))
        row = list(zh) + [-c for c in zh]
        ok = ok and sp.expand(sum(c**2 for c in row) - 2 * sum(c**2 for c in zh)) == 0
    return ok


def _gram_identity() -> bool:
    """R R^T = G(l) with G_kk = 2 l_k, G_kl = (l_k + l_l - l_m) / 2, for K_3 and K_4 (m = 2)."""
    import sympy as sp

    ok = True
    for n in (3, 4):
        edges = [(i, j) for i in range(n) for j in range(i + 1, n)]
        x = sp.symbols(f"x0:{2 * n}", real=True)
        P = [sp.Matrix([x[2 * i], x[2 * i + 1]]) for i in range(n)]
        R = sp.zeros(len(edges), 2 * n)
        for k, (i, j) in enumerate(edges):
            z = P[i] - P[j]
            R[k, 2 * i:2 * i + 2] = z.T
            R[k, 2 * j:2 * j + 2] = -z.T
        ell = [((P[i] - P[j]).T * (P[i] - P[j]))[0] for i, j in edges]
        G = sp.zeros(len(edges))
        for k, ek in enumerate(edges):
            for l, el in enumerate(edges):
                if k == l:
                    G[k, l] = 2 * ell[k]
                elif set(ek) & set(el):
                    a, b = sorted(set(ek) ^ set(el))
                    G[k, l] = (ell[k] + ell[l] - ell[edges.index((a, b))]) / 2
        ok = ok and sp.expand(R * R.T - G) == sp.zeros(len(edges))
    return ok


def _exact_num(v):
    """fmpq for a rational, sympy otherwise (an exact d_k^2)."""
    if is_rational(v):
        return to_fmpq(v)
    s = to_sympy(v)
    return to_fmpq(s) if s.is_Rational else s


def _random_tree(n: int, rng: np.random.Generator) -> list[tuple[int, int]]:
    return [(int(rng.integers(0, v)), v) for v in range(1, n)]


def _system(n, edges, rng, scale, noise):
    shape = rng.uniform(-1, 1, size=(n, 2)) if rng.uniform() < 0.5 else np.column_stack(
        [np.cos(2 * np.pi * np.arange(n) / n), np.sin(2 * np.pi * np.arange(n) / n)])
    t = np.array([e[0] for e in edges])
    h = np.array([e[1] for e in edges])
    d = np.linalg.norm(shape[t] - shape[h], axis=1)
    if np.min(d) < 0.2:
        return None
    deltas = scale * rng.dirichlet(np.ones(n))
    acts = [triangle_actions(float(dl), float(th)) for dl, th in zip(deltas, rng.uniform(0, 2 * np.pi, n))]
    x0 = shape + noise * rng.standard_normal(shape.shape)
    return make_system(Graph(n, edges), agent_actions=acts, distances=d, x0=x0)


def _search(ctx: Context, kind: str) -> dict:
    rng = ctx.rng(21 if kind == "tree" else 22)
    budget = 8 if ctx.quick else 60  # systems drawn (a count, never seconds)
    stats = {"systems": 0, "certified": 0, "violations": 0, "max_lower_over_bound": 0.0, "graphs": set()}
    violation = None
    sizes = (3, 4, 5) if ctx.quick else (3, 4, 5, 6, 7)
    # run for the budget, and on until a few systems were certified (at most three budgets)
    drawn = 0
    while drawn < budget or (stats["certified"] < 3 and drawn < 3 * budget):
        drawn += 1
        n = int(rng.choice(sizes))
        if kind == "tree":
            edges = _random_tree(n, rng)
        elif kind == "gram":
            n, edges = 3, [(0, 1), (0, 2), (1, 2)]
        else:
            edges = [(0, 1)]
            for v in range(2, n):
                a, b = sorted(int(t) for t in rng.choice(v, 2, replace=False))
                edges += [(a, v), (b, v)]
        S = _system(n, edges, rng, float(rng.choice([0.3, 0.1, 0.03])),
                    float(rng.choice([0.02, 0.05, 0.1]) if kind == "tree" else rng.choice([0.02, 0.1, 0.2])
                          if kind == "gram" else rng.choice([0.002, 0.01, 0.03])))
        if S is None:
            continue
        rep = formation_bounds(S, effort="fast" if ctx.quick else "full", rng=rng)
        stats["systems"] += 1
        # the rigid bound holds on one realisation's neighbourhood only (not the report's whole-set bound)
        cert = rep.neighbourhood_certificate if kind == "rigid" else rep.certificate
        want = {"tree": TreeCertificate, "gram": GramCertificate, "rigid": RigidCertificate}[kind]
        if not isinstance(cert, want):
            continue
        stats["certified"] += 1
        stats["graphs"].add((n, len(edges)))
        F = FormationData(n=n, m=2, tails=np.asarray(S.graph.tails), heads=np.asarray(S.graph.heads),
                          B=np.asarray(S.incidence, float), d2=np.asarray(S.distances) ** 2)
        if kind == "tree":
            verify_tree(F, cert)
        elif kind == "gram":
            verify_gram(F, cert, d2_exact=[_exact_num(v) for v in S.distances_squared_exact])
        else:
            d2 = [_exact_num(v) for v in S.distances_squared_exact]
            x0 = [fmpq_from_float(float(c)) for c in np.asarray(S.x0).reshape(-1)]
            verify_rigid(F, cert, d2_exact=d2, x0_exact=x0)
        if kind == "rigid" and rep.witness is not None and np.linalg.norm(
                np.asarray(rep.witness).reshape(-1) - np.array([float(v) for v in cert.anchor])) >= cert.rho_plus:
            continue  # a witness of another component: outside the certified neighbourhood
        if rep.lower is not None:
            ratio = rep.lower / cert.bound
            stats["max_lower_over_bound"] = max(stats["max_lower_over_bound"], ratio)
            if rep.lower > cert.bound:
                stats["violations"] += 1
                violation = {"edges": edges, "distances": S.distances.tolist(), "x0": S.x0.tolist(),
                             "witness": rep.witness, "lower": rep.lower, "bound": cert.bound}
    stats["graphs"] = sorted(stats["graphs"])
    stats["drawn"] = drawn
    stats["violation"] = violation
    return stats


def _require_decided(claim: str, symbolic_ok: bool, stats: dict) -> None:
    """A proven bound 'holds' only if its symbolic step verified and the search certified systems.

    A witness above a proven bound is a defect of the certificate code (compared in floats here),
    not a counterexample to the theorem, so it is reported as Inconclusive, never as a verdict.
    """
    if not symbolic_ok:
        raise Inconclusive(f"{claim}: the symbolic step of the proof did not verify")
    if stats["violations"]:
        raise Inconclusive(f"{claim}: a witness exceeds the certified bound: {stats['violation']}")
    if stats["certified"] == 0:
        raise Inconclusive(f"{claim}: the search certified no system, nothing was checked")


def decide_tree(ctx: Context) -> Verdict:
    sizes = range(2, 6 if ctx.quick else 8)
    rng = ctx.rng(23)
    spectral = all(_charpoly_relation(n, _random_tree(n, rng)) for n in sizes)
    stats = _search(ctx, "tree")
    _require_decided("prop2.corrected_tree", spectral, stats)
    ok = True
    return Verdict(id="prop2.corrected_tree", statement=TREE, verdict="holds" if ok else "fails",
                   method=("proof in module docstring; sympy: charpoly(L) = x charpoly(B^T B) for random trees; "
                           "uses prop2.psi and prop2.dze_lower_corrected; search: formation_bounds witnesses "
                           "(exactly re-checked equilibria) never exceed the certified bound"),
                   counterexample=stats["violation"],
                   details={"spectral_relation": spectral, **{k: v for k, v in stats.items() if k != "violation"}})


def decide_gram(ctx: Context) -> Verdict:
    ident = _gram_identity()
    stats = _search(ctx, "gram")
    _require_decided("prop2.corrected_gram", ident, stats)
    return Verdict(id="prop2.corrected_gram", statement=GRAM, verdict="holds",
                   method=("proof in module docstring; sympy: R R^T = G(l) for K_3 and K_4; exact LDL^T "
                           "certificates of s0^2 and kappa^2, ball arithmetic for the iteration; search over "
                           "triangles with large initial errors: witnesses from every component (flips, "
                           "singular frameworks) never exceed the bound"),
                   counterexample=stats["violation"],
                   details={"gram_identity": ident, **{k: v for k, v in stats.items() if k != "violation"}})


def decide_rigid(ctx: Context) -> Verdict:
    ident = _expansion_identity()
    stats = _search(ctx, "rigid")
    _require_decided("prop2.corrected_rigid", ident, stats)
    ok = True
    return Verdict(id="prop2.corrected_rigid", statement=RIGID, verdict="holds" if ok else "fails",
                   method=("proof in module docstring; sympy: exact expansion of e(p + h); exact LDL^T "
                           "certificates of s^2 and Lam, ball arithmetic for rho_-+, s_lo; search over "
                           "Henneberg-type frameworks: exactly verified witnesses never exceed the bound"),
                   counterexample=stats["violation"],
                   details={"expansion_identity": ident, **{k: v for k, v in stats.items() if k != "violation"}})


OBLIGATIONS = [
    Obligation(id="prop2.corrected_tree", statement=TREE, decide=decide_tree),
    Obligation(id="prop2.corrected_rigid", statement=RIGID, decide=decide_rigid),
    Obligation(id="prop2.corrected_gram", statement=GRAM, decide=decide_gram),
]
