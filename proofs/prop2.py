"""Proposition 2 (prop:formation), with the bound of its proof: ||e|| <= delta / c_2 in Psi.

Claim (as the proof states it): for sets U_i satisfying (A1) and an initial condition with
||e(0)|| < c_1 = min_k d_k^2, every Krasovskii solution of (eq:incl_cl_z_nnc) ends in Psi,
where ||e|| <= delta / c_2, delta = sum_i delta_i, c_2 = sqrt(sum_k (d_k^2 - c_1)).

Predicate: an instance (graph, d, U_i, x) with x in Psi (every request strictly inside its
Voronoi cell, so x is an equilibrium and the constant solution x(t) = x is the only Krasovskii
solution from x), ||e(x)|| < c_1, c_2 > 0 and ||e(x)|| > delta / c_2 is a counterexample.

Decision: a search over graph families (trees, cycles, minimally rigid strips, over-braced K_n
and braced strips; N = 3..7), desired shapes (circle, random), action-set scales and non-uniform
delta_i. For each system it maximises ||e|| over Psi ∩ {||e|| <= c_1/2} with SLSQP
(:mod:`nnverify.bounds.formation_witness`), and for graphs with more than 2N - 3 edges it also
searches over the distances: at a configuration x* with a self-stress w (R(x*)^T w = 0) the
distances d_k^2 = ||z_k*||^2 - t w_k make x* an equilibrium with e = t w for *any* action sets.
Each candidate is rounded to rationals and re-checked exactly (:func:`recheck`), then shrunk
(fewest agents/edges first, then the smallest denominators that still fail).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import flint
import numpy as np

from proofs._framework import Context, Obligation, Verdict
from proofs.prop2_common import (
    Instance,
    arb_sqrt_sum,
    edge_arrays,
    exact_delta_sq,
    exact_quantities,
    graph_families,
    in_psi,
    incidence,
    q_of_float,
    random_shape,
    triangle_set,
)

STATEMENT = (
    "Proposition 2: for ||e(0)|| < c_1 = min_k d_k^2, e(t) converges to the ball of radius "
    "delta/c_2 (delta = sum_i delta_i, c_2 = sqrt(sum_k (d_k^2 - c_1))): ||e|| <= delta/c_2 in Psi."
)


def recheck(ce: dict[str, Any]) -> dict[str, Any]:
    """Exact re-check of a counterexample dict; returns the exact facts (raises if not a counterexample)."""
    inst = Instance.from_json(ce)
    q = exact_quantities(inst)
    deltas_sq = [exact_delta_sq(U) for U in inst.actions]
    facts = {
        "in_psi": in_psi(inst, q["y"]),
        "e_below_c1": q["e_sq"] < q["c1"] * q["c1"],
        "c2_positive": q["c2_sq"] > 0,
    }
    with flint.ctx.workprec(256):
        delta = arb_sqrt_sum(deltas_sq)
        lhs = flint.arb(q["e_sq"]) * flint.arb(q["c2_sq"])
        facts["exceeds_paper_bound"] = bool(lhs > delta * delta)
        ratio = (flint.arb(q["e_sq"]).sqrt() * flint.arb(q["c2_sq"]).sqrt()) / delta if facts["c2_positive"] else None
    facts["ratio"] = None if ratio is None else float(ratio.mid())
    facts["norm_e"] = float(flint.arb(q["e_sq"]).sqrt().mid())
    facts["paper_bound"] = float((delta / flint.arb(q["c2_sq"]).sqrt()).mid()) if facts["c2_positive"] else None
    if not all(facts[k] for k in ("in_psi", "e_below_c1", "c2_positive", "exceeds_paper_bound")):
        raise AssertionError(f"not a counterexample: {facts}")
    return facts


def _is_counterexample(inst: Instance) -> bool:
    try:
        recheck(inst.as_json())
    except (AssertionError, ValueError):
        return False
    return True


def _cells(actions: list[list[list[flint.fmpq]]]) -> list[SimpleNamespace]:
    out = []
    for U in actions:
        A = np.array([[float(c) for c in u] for u in U[1:]])
        out.append(SimpleNamespace(A=A, b=0.5 * np.einsum("ij,ij->i", A, A)))
    return out


def _instance(n, edges, d2q, actions, x: np.ndarray) -> Instance:
    X = np.asarray(x, dtype=float).reshape(n, 2)
    return Instance(n=n, edges=list(edges), d2=list(d2q), actions=actions,
                    x=[[q_of_float(v) for v in row] for row in X])


def _optimised(n, edges, d2q, actions, r, rng, starts, maxiter, shape, polish=True):
    from nnverify.bounds.formation_geom import FormationData, gauss_newton_realisation
    from nnverify.bounds.formation_witness import (
        lp_candidates,
        optimise,
        ray_candidates,
        starts_near,
    )

    t, h = edge_arrays(edges)
    F = FormationData(n=n, m=2, tails=t, heads=h, B=incidence(n, edges), d2=np.array([float(v) for v in d2q]))
    cells = _cells(actions)
    p, res = gauss_newton_realisation(F, np.asarray(shape, dtype=float).reshape(-1))
    if res > 1e-8:
        return []
    # cheap candidates first: vertices of the linearised worst case and far feasible ray points
    cands = lp_candidates(F, cells, p, r, 2 + 2 * starts, rng, margin=1e-3) + ray_candidates(F, cells, p, r, 2, rng)
    if polish:
        st = starts_near(F, cells, p, r, max(starts, 1), rng)
        cands += optimise(F, cells, r, st, margin=1e-3, maxiter=maxiter, centre=p, stages=(0.05, 0.25, 1.0))
    cands.sort(key=lambda x: -float(np.sum(_err(F, x) ** 2)))
    return cands


def _err(F, x):
    from nnverify.bounds.formation_geom import error

    return error(F, x)


def _self_stress_systems(n, edges, shape, rng, tries):
    """(d2q, x*) with x* an equilibrium e = t w(x*) for every action set (over-braced graphs)."""
    from nnverify.bounds.formation_geom import FormationData, edge_vectors, rigidity_matrix

    t_, h_ = edge_arrays(edges)
    out = []
    for _ in range(tries):
        x = shape + 0.05 * rng.standard_normal(shape.shape)
        F = FormationData(n=n, m=2, tails=t_, heads=h_, B=incidence(n, edges), d2=np.zeros(len(edges)))
        z = edge_vectors(F, x)
        R = rigidity_matrix(F, z)
        U_, s, Vt = np.linalg.svd(R.T, full_matrices=True)
        w = Vt[-1]  # R^T w ~ 0 when M > rank R
        if np.linalg.norm(R.T @ w) > 1e-9:
            continue
        L2 = np.einsum("km,km->k", z, z)
        frac = rng.uniform(0.2, 0.8)
        # choose t with t ||w|| = frac * c_1(d(t)), d_k^2 = L2_k - t w_k (fixed point in t)
        tt = frac * L2.min() / np.linalg.norm(w)
        for _ in range(50):
            tt = frac * np.min(L2 - tt * w) / np.linalg.norm(w)
        d2 = L2 - tt * w
        if np.any(d2 <= 0):
            continue
        d2q = [q_of_float(v, 10**12) for v in d2]
        out.append((d2q, x))
    return out


def _shrink(inst: Instance) -> Instance:
    """Smallest denominators (state and d^2) for which the instance still fails exactly."""
    best = inst
    for den in (10, 100, 1000, 10**4, 10**5, 10**6):
        cand = Instance(n=inst.n, edges=inst.edges,
                        d2=[q_of_float(float(v), den) for v in inst.d2],
                        actions=[[[q_of_float(float(c), den) for c in u] for u in U] for U in inst.actions],
                        x=[[q_of_float(float(c), den) for c in row] for row in inst.x])
        if _is_counterexample(cand):
            return cand
    return best


def decide(ctx: Context) -> Verdict:
    rng = ctx.rng(2)
    searched, failures = 0, []
    per_family: dict[str, dict[str, Any]] = {}
    max_systems = 40 if ctx.quick else 300  # a count of systems, never seconds
    # breadth first: a cheap round over every family (small sizes first), then deeper rounds
    rounds = [{"fams": graph_families(True), "scales": (0.1,), "trials": 1, "starts": 1, "maxiter": 60,
               "stress": 1, "optimise_stress": False, "polish": False}]
    if not ctx.quick:
        rounds.append({"fams": graph_families(False), "scales": (1.0, 0.1, 0.01), "trials": 2, "starts": 2,
                       "maxiter": 200, "stress": 2, "optimise_stress": True, "polish": True})
    for rd in rounds:
        for name, n, edges in rd["fams"]:
            if searched >= max_systems:
                break
            stats = per_family.setdefault(name, {"systems": 0, "failures": 0, "max_ratio": 0.0})
            for trial in range(rd["trials"]):
                shape = random_shape(n, rng, "circle" if trial % 2 == 0 else "random")
                base_d2 = [q_of_float(float(np.sum((shape[i] - shape[j]) ** 2)), 10**6) for i, j in edges]
                systems = [(base_d2, None)]
                if len(edges) > 2 * n - 3:
                    systems += _self_stress_systems(n, edges, shape, rng, rd["stress"])
                for scale in rd["scales"]:
                    deltas = scale * rng.dirichlet(np.ones(n))
                    actions = [triangle_set(float(dl), float(th))
                               for dl, th in zip(deltas, rng.uniform(0, 2 * np.pi, n))]
                    for d2q, xstar in systems:
                        searched += 1
                        stats["systems"] += 1
                        c1 = float(min(d2q))
                        cands = [xstar.reshape(-1)] if xstar is not None else []
                        if xstar is None or rd["optimise_stress"]:
                            cands += _optimised(n, edges, d2q, actions, 0.5 * c1, rng, rd["starts"], rd["maxiter"],
                                                shape if xstar is None else xstar, polish=rd["polish"])
                        for x in cands[:3]:
                            inst = _instance(n, edges, d2q, actions, x)
                            if _is_counterexample(inst):
                                facts = recheck(inst.as_json())
                                stats["failures"] += 1
                                stats["max_ratio"] = max(stats["max_ratio"], facts["ratio"])
                                failures.append((n, len(edges), name, inst, facts))
                                break
    details = {"systems_searched": searched, "per_family": per_family,
               "max_systems": max_systems, "quick": ctx.quick}
    if not failures:
        return Verdict(id="prop2", statement=STATEMENT, verdict="holds",
                       method="optimisation search over Psi found no counterexample (not a proof)", details=details)
    failures.sort(key=lambda f: (f[0], f[1]))
    n, M, name, inst, _ = failures[0]
    small = _shrink(inst)
    facts = recheck(small.as_json())
    ce = small.as_json()
    ce["family"] = name
    ce["facts"] = facts
    details["failing_families"] = sorted({f[2] for f in failures})
    return Verdict(id="prop2", statement=STATEMENT, verdict="fails",
                   method=("SLSQP maximisation of ||e|| over equilibria in Psi and self-stress construction over d, "
                           "across graph families; exact rational re-check (cells, c_1, delta_i^2 by vertex "
                           "enumeration) and shrinking"),
                   counterexample=ce, details=details)


OBLIGATIONS = [Obligation(id="prop2", statement=STATEMENT, decide=decide, paper_result=True)]
