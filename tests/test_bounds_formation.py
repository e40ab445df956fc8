"""Tests of nnverify.bounds.formation (Proposition 2 bounds) and its private helpers fb_*."""

from __future__ import annotations

import math
from dataclasses import replace

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify.bounds.formation_cert as fb_cert
import nnverify.bounds.formation_exact as fb_exact
import nnverify.bounds.formation_geom as fb_geom
import nnverify.bounds.formation_witness as fb_witness
from nnverify.study.design import circle_points, triangle_actions
from nnverify.bounds.formation import FormationBoundReport, formation_bounds
from nnverify.errors import InvalidInput, NotCertified
from nnverify.loop.graphs import (
    Graph,
    complete_graph,
    incidence,
    cycle_graph,
    path_graph,
    star_graph,
    triangle_strip_graph,
)
from nnverify.loop.system import (
    formation_error,
    formation_request,
    in_psi,
    make_system,
)

def SQUARE(a):
    """{0, ±a e_1, ±a e_2} with a an exact string or number; V_U(0) = [-a/2, a/2]^2."""
    q = flint.fmpq(*[int(t) for t in str(a).split("/")]) if isinstance(a, str) else flint.fmpq(a)
    return [[0, 0], [q, 0], [-q, 0], [0, q], [0, -q]]
SPEC_KEYS = {"problem", "agents", "edges", "dimension", "lambda2", "delta_i", "paper_bound", "corrected_bound",
             "worst_case", "witness", "paper_bound_holds"}


def _circle_system(G: Graph, *, scale=0.1, noise=0.03, seed=0, x0=True):
    rng = np.random.default_rng(seed)
    n = G.n_agents
    shape = circle_points(n)
    t, h = np.array(G.tails), np.array(G.heads)
    d = np.linalg.norm(shape[t] - shape[h], axis=1)
    acts = [triangle_actions(scale, rng.uniform(0, 2 * np.pi)) for _ in range(n)]
    return make_system(G, agent_actions=acts, distances=d,
                       x0=shape + noise * rng.standard_normal(shape.shape) if x0 else None)


def _fdata(S):
    return fb_geom.FormationData(n=S.n_agents, m=S.dimension, tails=np.asarray(S.graph.tails),
                                 heads=np.asarray(S.graph.heads), B=np.asarray(S.incidence, float),
                                 d2=np.asarray(S.distances) ** 2)


# --- float kernels against loop-A's laws and against finite differences ---------------------------
@settings(max_examples=30)
@given(seed=st.integers(0, 10**6), n=st.integers(3, 6))
def test_kernels_match_system_laws(seed, n):
    S = _circle_system(triangle_strip_graph(n), seed=seed)
    F = _fdata(S)
    x = np.random.default_rng(seed).standard_normal((n, 2))
    z, e, y = fb_geom.stress_force(F, x)
    assert np.allclose(e, formation_error(S, x))
    assert np.allclose(-y, formation_request(S, x))
    # y = R(z)^T e (the rigidity-matrix form of (B ⊗ I) D_z e)
    assert np.allclose(fb_geom.rigidity_matrix(F, z).T @ e, y.reshape(-1))


@settings(max_examples=20)
@given(seed=st.integers(0, 10**6))
def test_force_jacobian_finite_differences(seed):
    S = _circle_system(complete_graph(4), seed=seed)
    F = _fdata(S)
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(8)
    z, e, _ = fb_geom.stress_force(F, x)
    J = fb_geom.force_jacobian(F, z, e)
    h = 1e-6
    num = np.column_stack([(fb_geom.stress_force(F, x + h * v)[2] - fb_geom.stress_force(F, x - h * v)[2]).reshape(-1)
                           / (2 * h) for v in np.eye(8)])
    assert np.allclose(J, num, atol=1e-5 * (1 + np.abs(J).max()))
    # de/dx = 2 R(z): the true e' has the factor 2 that (eq:cl_e_cont) drops
    v = rng.standard_normal(8)
    de = (fb_geom.error(F, x + h * v) - fb_geom.error(F, x - h * v)) / (2 * h)
    assert np.allclose(de, 2 * fb_geom.rigidity_matrix(F, z) @ v, atol=1e-5)


@settings(max_examples=30)
@given(seed=st.integers(0, 10**6))
def test_exact_matches_float(seed):
    S = _circle_system(path_graph(4), seed=seed)
    x = np.random.default_rng(seed).standard_normal((4, 2))
    d2 = [fb_exact.exact_num(v) for v in S.distances_squared_exact]
    e, y, _ = fb_exact.error_and_force(4, 2, S.graph.edges, d2, fb_exact.q_vec(x))
    assert np.allclose([float(v) for v in e], formation_error(S, x), rtol=1e-12, atol=1e-12)
    assert [float(v) for v in e] == pytest.approx([float(v) for v in formation_error(S, x.tolist(), exact=True)])
    assert np.allclose(-np.array([[float(c) for c in r] for r in y]), formation_request(S, x))


@settings(max_examples=40)
@given(st.lists(st.lists(st.fractions(-5, 5, max_denominator=7), min_size=3, max_size=3), min_size=3, max_size=3),
       st.fractions(0, 3, max_denominator=9))
def test_positive_definite_exact(rows, shift):
    A = [[flint.fmpq(c.numerator, c.denominator) for c in r] for r in rows]
    S = [[sum((A[k][i] * A[k][j] for k in range(3)), flint.fmpq(0)) for j in range(3)] for i in range(3)]
    G = [[S[i][j] + (flint.fmpq(shift.numerator, shift.denominator) if i == j else 0) for j in range(3)]
         for i in range(3)]
    ev = np.linalg.eigvalsh(np.array([[float(c) for c in r] for r in G]))
    if abs(ev[0]) > 1e-9:
        assert fb_exact.positive_definite(G) == (ev[0] > 0)


@settings(max_examples=50)
@given(st.fractions(0, 100, max_denominator=1000))
def test_sqrt_rounding(q):
    f = flint.fmpq(q.numerator, q.denominator)
    lo, hi = fb_exact.sqrt_down(f), fb_exact.sqrt_up(f)
    assert fb_exact.fmpq_from_float(lo) ** 2 <= f <= fb_exact.fmpq_from_float(hi) ** 2


# --- closed forms ------------------------------------------------------------------------------------
def _two_agent_worst(d2: float, a: float, r: float) -> float:
    """Brute force for N = 2, square cells [-a/2, a/2]^2: max |e| with |e| sqrt(d^2+e) |cos| <= a/2."""
    best = 0.0
    for e in np.linspace(-r, r, 200001):
        L = d2 + e
        if L <= 0:
            continue
        # the best direction of z for the request is the diagonal: ||z||_inf = ||z|| / sqrt(2)
        if abs(e) * math.sqrt(L) / math.sqrt(2) < a / 2:
            best = max(best, abs(e))
    return best


@pytest.mark.slow
def test_single_edge_closed_form():
    a = 0.2
    S = make_system(Graph(2, [(0, 1)]), SQUARE("1/5"), distances=[1], x0=[[0, 0], ["13/10", 0]])
    rep = formation_bounds(S)
    r = 0.69
    assert rep.initial_error == pytest.approx(r, abs=1e-12)
    brute = _two_agent_worst(1.0, a, r)
    assert rep.lower <= brute + 1e-9 <= rep.upper + 2e-9
    assert rep.lower >= 0.99 * brute
    # tree bound: lambda_2 = 2, sum delta_i^2 = 2 (a/sqrt 2)^2 = a^2, c_1 = 1
    assert rep.corrected_bound == pytest.approx(math.sqrt(a * a / (2 * (1 - r))), rel=1e-9)
    assert rep.paper_bound is None and "c_2 = 0" in rep.paper_reason
    assert rep.c2 == 0.0


def test_paper_bound_formula_and_reasons():
    S = make_system(path_graph(3), SQUARE("1/10"), distances=[1, 2], x0=[[0, 0], ["11/10", 0], ["31/10", 0]])
    rep = formation_bounds(S, effort="fast")
    delta = 2 * 0.1 / math.sqrt(2) * 1.5  # delta_i = a/sqrt(2) per agent, three agents
    assert sum(rep.delta_i) == pytest.approx(delta)
    assert rep.c1 == 1 and rep.c2 == pytest.approx(math.sqrt(3))
    assert rep.paper_bound == pytest.approx(delta / math.sqrt(3))
    # r >= c_1: Proposition 2 does not apply
    rep2 = formation_bounds(S, initial_error=1, effort="fast")
    assert rep2.paper_bound is None and "does not apply" in rep2.paper_reason
    assert rep2.upper == pytest.approx(1.0)
    # no tree bound (r = c_1); r itself only when an exact witness shows it tight
    assert rep2.corrected_bound is None or (rep2.extra["corrected_method"] == "sublevel (tight)"
                                            and rep2.corrected_bound == rep2.upper <= 1.1 * rep2.lower)


def test_json_keys_and_values():
    S = _circle_system(triangle_strip_graph(4), noise=0.005)
    j = formation_bounds(S, effort="fast").as_json()
    assert SPEC_KEYS <= set(j) and "version" in j
    assert j["problem"] == "formation" and (j["agents"], j["edges"], j["dimension"]) == (4, 5, 2)
    assert set(j["worst_case"]) >= {"lower", "upper"}
    assert len(j["delta_i"]) == 4 and len(j["witness"]) == 4
    if j["corrected_bound"] is None:
        assert j["corrected_reason"]


# --- certified enclosures ----------------------------------------------------------------------------
def _witness_is_exact(S, rep, r_sq):
    w = np.asarray(rep.witness, dtype=float)
    wq = [[fb_exact.fmpq_from_float(float(c)) for c in row] for row in w]
    assert in_psi(S, wq, problem="formation", exact=True)
    e = formation_error(S, wq, exact=True)
    e_sq = sum((v * v for v in e), flint.fmpq(0))
    assert e_sq <= r_sq
    assert math.sqrt(float(e_sq)) >= rep.lower


@pytest.mark.parametrize("G", [path_graph(3), star_graph(4), complete_graph(3), triangle_strip_graph(5),
                               cycle_graph(4), complete_graph(4)], ids=lambda G: f"N{G.n_agents}M{G.n_edges}")
def test_enclosure_contains_sampled_equilibria(G):
    S = _circle_system(G, noise=0.01, seed=3)
    rep = formation_bounds(S, effort="fast")
    r_sq = sum((v * v for v in formation_error(S, S.x0.tolist(), exact=True)), flint.fmpq(0))
    _witness_is_exact(S, rep, r_sq)
    assert 0 <= rep.lower <= rep.upper <= rep.initial_error
    # brute force: random states near the witness; those in Psi ∩ {||e|| <= r} must not exceed upper
    F = _fdata(S)
    rng = np.random.default_rng(0)
    anchor = np.asarray(rep.witness, dtype=float).reshape(-1)
    from nnverify.bounds.wc_cells import cell_data

    cells = [cell_data(U, where="t") for U in S.action_sets]
    best = 0.0
    for scale in (1e-3, 1e-2, 3e-2):
        X = anchor + scale * rng.standard_normal((4000, anchor.size))
        for x in X:
            _, e, y = fb_geom.stress_force(F, x)
            if e @ e > rep.initial_error ** 2:
                continue
            if all(np.all(c.A @ (-y[i]) < c.b) for i, c in enumerate(cells)):
                best = max(best, float(np.sqrt(e @ e)))
    assert best <= rep.upper


def test_fast_and_full_agree_on_certified_upper():
    S = _circle_system(triangle_strip_graph(5), noise=0.005, seed=5)
    a, b = formation_bounds(S, effort="fast"), formation_bounds(S, effort="full")
    # the certified side does not depend on the effort; the witnesses of both are valid lower bounds
    assert a.upper == b.upper
    if a.extra["corrected_method"] != "sublevel (tight)":  # the tightness of r depends on the witness found
        assert a.corrected_bound == b.corrected_bound
    assert max(a.lower, b.lower) <= a.upper


def test_rigid_certificate_applies_near_shape_and_verifies():
    S = _circle_system(triangle_strip_graph(5), noise=0.003, seed=1)
    rep = formation_bounds(S)
    cert = rep.neighbourhood_certificate
    assert isinstance(cert, fb_cert.RigidCertificate)
    # the rigid bound covers one realisation's neighbourhood only: it is not the whole-set bound
    assert rep.certificate is None and rep.extra["neighbourhood_bound"] == cert.bound
    assert "only near the realisation" in (rep.corrected_reason or "") or rep.extra["corrected_method"] == "sublevel (tight)"
    assert rep.lower <= rep.upper
    F = _fdata(S)
    d2 = [fb_exact.exact_num(v) for v in S.distances_squared_exact]
    x0 = [fb_exact.fmpq_from_float(float(c)) for c in S.x0.reshape(-1)]
    assert fb_cert.verify_rigid(F, cert, d2_exact=d2, x0_exact=x0) == cert.bound
    with pytest.raises(NotCertified):
        fb_cert.verify_rigid(F, replace(cert, s_sq=cert.s_sq * 4), d2_exact=d2, x0_exact=x0)
    with pytest.raises(NotCertified):
        fb_cert.verify_rigid(F, replace(cert, bound=cert.bound / 2), d2_exact=d2, x0_exact=x0)


def test_tree_certificate_tamper():
    S = _circle_system(path_graph(4), noise=0.02, seed=2)
    rep = formation_bounds(S, effort="fast")
    cert = rep.certificate
    assert isinstance(cert, fb_cert.TreeCertificate)
    F = _fdata(S)
    assert fb_cert.verify_tree(F, cert) == cert.refined
    with pytest.raises(NotCertified):
        fb_cert.verify_tree(F, replace(cert, ell=cert.ell * 10))
    with pytest.raises(NotCertified):
        fb_cert.verify_tree(F, replace(cert, refined=cert.refined / 3))


def test_over_braced_self_stress_equilibrium():
    """K4 with d built from a self-stress: x* is an equilibrium with ||e|| independent of the cells."""
    rng = np.random.default_rng(7)
    G = complete_graph(4)
    x = circle_points(4) + 0.1 * rng.standard_normal((4, 2))
    F = fb_geom.FormationData(n=4, m=2, tails=np.asarray(G.tails), heads=np.asarray(G.heads),
                              B=np.asarray(incidence(G), float),
                              d2=np.zeros(6))
    z = fb_geom.edge_vectors(F, x)
    R = fb_geom.rigidity_matrix(F, z)
    w = np.linalg.svd(R.T)[2][-1]
    L2 = np.einsum("km,km->k", z, z)
    t = 0.3 * L2.min() / np.linalg.norm(w)
    d = np.sqrt(L2 - t * w)
    for a in ("1/10", "1/1000"):
        S = make_system(G, SQUARE(a), distances=d, x0=x)
        rep = formation_bounds(S, effort="fast")
        assert rep.lower >= 0.999 * rep.initial_error  # the witness is x* itself (or better)
        # no bound decreasing with delta_i: the corrected bound is r itself, shown tight by the witness
        assert rep.corrected_bound == rep.initial_error and rep.extra["corrected_method"] == "sublevel (tight)"
        if rep.paper_bound is not None and rep.paper_bound < rep.lower:
            assert rep.paper_bound_holds is False


@pytest.mark.slow
def test_simulated_final_error_below_upper():
    from nnverify.loop.simulation import simulate

    for G, seed in ((path_graph(3), 0), (complete_graph(3), 1), (triangle_strip_graph(4), 2)):
        S = _circle_system(G, scale=0.2, noise=0.05, seed=seed)
        rep = formation_bounds(S, effort="fast")
        res = simulate(S, problem="formation", method="event", t_end=20.0)
        assert res.final_error <= rep.upper + 1e-9
        if rep.corrected_bound is not None and res.reached_psi:
            assert res.final_error <= rep.corrected_bound + 1e-9


# --- bad input table -----------------------------------------------------------------------------------
def _consensus_system():
    return make_system(path_graph(3), SQUARE(1))


BAD = [
    (lambda: formation_bounds("not a system"), "expected an nnverify System"),
    (lambda: formation_bounds(_consensus_system()), "distances"),
    (lambda: formation_bounds(make_system(path_graph(3), SQUARE(1), distances=[1, 1])), "x0"),
    (lambda: formation_bounds(make_system(path_graph(3), SQUARE(1), distances=[1, 1]), initial_error=-1), ">= 0"),
    (lambda: formation_bounds(make_system(path_graph(3), SQUARE(1), distances=[1, 1]), initial_error=float("nan")),
     "initial_error"),
    (lambda: formation_bounds(make_system(path_graph(3), SQUARE(1), distances=[1, 1]), initial_error=[1]),
     "initial_error"),
    (lambda: formation_bounds(make_system(path_graph(3), SQUARE(1), distances=[1, 1]), initial_error=0.1,
                              effort="slow"), "effort"),
    (lambda: formation_bounds(make_system(path_graph(3), SQUARE(1), distances=[1, 1]), initial_error=0.1,
                              rng="seed"), "rng"),
    (lambda: formation_bounds(make_system(path_graph(3), [[0, 0], [1, 0], [0, 1]], distances=[1, 1]),
                              initial_error=0.1), "A1"),
]


@pytest.mark.parametrize("call,needle", BAD, ids=[str(i) for i in range(len(BAD))])
def test_bad_input(call, needle):
    with pytest.raises(InvalidInput) as info:
        call()
    assert needle.lower() in str(info.value).lower()


def test_report_type_and_gap():
    S = _circle_system(path_graph(3), noise=0.02)
    rep = formation_bounds(S, initial_error="1/10", effort="fast")
    assert isinstance(rep, FormationBoundReport)
    assert rep.initial_error == pytest.approx(0.1)
    assert rep.gap is None or rep.gap >= 1.0


@settings(max_examples=40)
@given(seed=st.integers(0, 10**6))
def test_rigidity_perturbation_facts(seed):
    """The facts the rigid certificate uses: e(p + h) = e(p) + 2 R(p) h + q(h), ||q(h)|| <= h^T(L⊗I)h,
    and ||R(h)||_2 <= sqrt(2 lambda_max(L)) ||h|| (R is linear in the state)."""
    rng = np.random.default_rng(seed)
    G = triangle_strip_graph(int(rng.integers(3, 8)))
    S = _circle_system(G, seed=seed)
    F = _fdata(S)
    p = rng.standard_normal(F.n * 2)
    h = rng.standard_normal(F.n * 2) * rng.uniform(1e-3, 1.0)
    zp, zh = fb_geom.edge_vectors(F, p), fb_geom.edge_vectors(F, h)
    q = np.einsum("km,km->k", zh, zh)
    assert np.allclose(fb_geom.error(F, p + h), fb_geom.error(F, p) + 2 * fb_geom.rigidity_matrix(F, zp) @ h + q)
    L = F.B @ F.B.T
    assert np.linalg.norm(q) <= h @ np.kron(L, np.eye(2)) @ h + 1e-12
    lam = np.linalg.eigvalsh(L)[-1]
    Rh = fb_geom.rigidity_matrix(F, zh)
    assert np.linalg.norm(Rh, 2) <= np.sqrt(2 * lam) * np.linalg.norm(h) * (1 + 1e-12)
    assert np.allclose(fb_geom.rigidity_matrix(F, zp) + Rh, fb_geom.rigidity_matrix(F, zp + zh))


def test_exact_algebraic_x0_at_the_desired_shape_is_a_witness(tmp_path):
    """Review finding: with x0 exactly the desired triangle (sqrt(3)/2 entries), r = 0 and no
    float candidate stays in the sublevel set; x0 itself, checked exactly, is the witness."""
    import json

    from nnverify import formation_bounds, load_system

    p = tmp_path / "equi.json"
    p.write_text(json.dumps({"dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2], [0, 2]],
                             "actions": [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], "distances": [1, 1, 1],
                             "x0": [[0, 0], [1, 0], ["1/2", "sqrt(3)/2"]]}))
    rep = formation_bounds(load_system(p)).as_json()
    assert rep["worst_case"]["lower"] == 0.0 and rep["worst_case"]["upper"] == 0.0
    assert rep["witness"] is not None
