"""Proposition 2 (prop:formation), with the bound of its proof: ||e|| <= delta / c_2 in Psi.

Claim (as the proof states it): for sets U_i satisfying (A1) and an initial condition with
||e(0)|| < c_1 = min_k d_k^2, every Krasovskii solution of (eq:incl_cl_z_nnc) ends in Psi,
where ||e|| <= delta / c_2, delta = sum_i delta_i, c_2 = sqrt(sum_k (d_k^2 - c_1)).

Predicate: an instance (graph, d, U_i, x) with x in Psi (every request strictly inside its
Voronoi cell, so x is an equilibrium and the constant solution x(t) = x is the only Krasovskii
solution from x), ||e(x)|| < c_1, c_2 > 0 and ||e(x)|| > delta / c_2 is a counterexample.

Decision: the fewest agents first. With one edge (N = 2) c_2 = 0 and the bound is infinite, so
N = 3 is the smallest possible counterexample; :func:`proofs.prop2_minimal.minimal_prop2` exhausts
small path-3 instances in order of size and returns the first that :func:`recheck` confirms
exactly. Every instance is realisable: its desired distances are derived from rational target
positions (and checked). A second search runs over graph families (trees, cycles, minimally rigid
strips, over-braced K_n and braced strips; N = 3..7), shapes (circle, random, rounded to
rationals first), action-set scales and non-uniform delta_i, maximising ||e|| over
Psi ∩ {||e|| <= c_1/2} with SLSQP (:func:`nnverify.bounds.optimise_witnesses`); its hits are
reported in ``details``. (The former self-stress construction over d is not used: it changes d
along a self-stress, which is orthogonal to the realisable distance vectors, so its d are not
realisable by any configuration.)
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import flint
import numpy as np

from nnverify.bounds import (
    FormationData,
    gauss_newton_realisation,
    lp_candidates,
    optimise_witnesses,
    ray_candidates,
    starts_near,
)
from proofs._framework import Context, Inconclusive, Obligation, Verdict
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
from proofs.prop2_minimal import check_realisable, minimal_prop2, realised_d2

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
        cands += optimise_witnesses(F, cells, r, st, margin=1e-3, maxiter=maxiter, centre=p, stages=(0.05, 0.25, 1.0))
    cands.sort(key=lambda x: -float(np.sum(_err(F, x) ** 2)))
    return cands


def _edge_vectors(F, x):
    """z_k = x_i - x_j for every edge k = (i, j) of the FormationData F (rows)."""
    X = np.asarray(x, dtype=float).reshape(F.n, F.m)
    return X[F.tails] - X[F.heads]


def _rigidity_matrix(F, z):
    """R(z) = D_z^T (B^T ⊗ I_m): row k has z_k at agent i and -z_k at agent j."""
    M = len(F.tails)
    R = np.zeros((M, F.n, F.m))
    R[np.arange(M), F.tails] = z
    R[np.arange(M), F.heads] = -z
    return R.reshape(M, F.n * F.m)


def _err(F, x):
    """e of (eq:error_vec) at x."""
    z = _edge_vectors(F, x)
    return np.einsum("km,km->k", z, z) - F.d2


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
                # realisable desired distances: d_k^2 = ||p_i - p_j||^2 exactly for rational targets p
                # (the self-stress construction over d is not used: its d are not realisable)
                shape_q = [[q_of_float(float(c), 10**6) for c in row]
                           for row in random_shape(n, rng, "circle" if trial % 2 == 0 else "random")]
                shape = np.array([[float(c) for c in row] for row in shape_q])
                base_d2 = realised_d2(edges, shape_q)
                systems = [(base_d2, None)]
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
    details["search_failures"] = [{"family": f[2], "agents": f[0], "ratio": f[4]["ratio"]} for f in failures]
    minimal = minimal_prop2(recheck)
    if minimal is None:
        if failures:
            raise Inconclusive("prop2: the search found violations but the minimal construction did not verify")
        return Verdict(id="prop2", statement=STATEMENT, verdict="holds",
                       method="optimisation search over Psi found no counterexample (not a proof)", details=details)
    ce, tried = minimal
    check_realisable(ce, "prop2")
    ce["minimality"] = ("N = 2 (one edge) cannot fail: c_2 = 0, the bound is infinite; N = 3 fails (this path); "
                        f"smallest instance of an exhaustive grid ({tried} instances tried in order of size)")
    details["minimal_instances_tried"] = tried
    if failures:
        worst = max(failures, key=lambda f: f[4]["ratio"])
        ce["second_search"] = (f"the SLSQP search over {searched} systems with realisable d also found exactly re-checked "
                               f"violations in {len({f[2] for f in failures})} graph families; largest ratio "
                               f"||e|| / (delta/c_2) = {worst[4]['ratio']:.3g} on {worst[2]}")
    return Verdict(id="prop2", statement=STATEMENT, verdict="fails",
                   method=("exhaustive search over small path-3 instances in order of size (the fewest agents: "
                           "N = 2 has c_2 = 0), exact rational re-check (Psi membership, c_1, c_2, delta_i^2 by "
                           "vertex enumeration, ball arithmetic for the square roots); SLSQP maximisation of ||e|| "
                           "over equilibria in Psi across graph families with realisable d as a second search"),
                   counterexample=ce, details=details)


OBLIGATIONS = [Obligation(id="prop2", statement=STATEMENT, decide=decide, paper_result=True)]
