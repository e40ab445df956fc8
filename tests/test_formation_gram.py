"""Tests of the whole-sublevel-set formation bounds: formation_gram, formation_balance, the component search."""

from __future__ import annotations

import itertools
from dataclasses import replace

import flint
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import nnverify.bounds.formation_balance as fb_balance
import nnverify.bounds.formation_exact as fb_exact
import nnverify.bounds.formation_geom as fb_geom
import nnverify.bounds.formation_gram as fb_gram
import nnverify.bounds.formation_witness as fb_witness
from nnverify.bounds.formation import formation_bounds
from nnverify.bounds.wc_cells import cell_data
from nnverify.errors import NotCertified
from nnverify.geometry.actionset import action_set
from nnverify.loop.graphs import Graph, complete_graph, path_graph, triangle_strip_graph
from nnverify.loop.system import make_system
from nnverify.study.design import circle_points, triangle_actions


def _fdata(G: Graph, d2=None) -> fb_geom.FormationData:
    B = np.zeros((G.n_agents, G.n_edges))
    for k, (a, b) in enumerate(zip(G.tails, G.heads)):
        B[a, k], B[b, k] = 1.0, -1.0
    return fb_geom.FormationData(n=G.n_agents, m=2, tails=np.asarray(G.tails), heads=np.asarray(G.heads), B=B,
                                 d2=np.ones(G.n_edges) if d2 is None else np.asarray(d2, float))


def _triangle_system(scale: float, noise: float, seed: int):
    rng = np.random.default_rng(seed)
    G = complete_graph(3)
    shape = circle_points(3)
    d = np.linalg.norm(shape[np.array(G.tails)] - shape[np.array(G.heads)], axis=1)
    deltas = scale * rng.dirichlet(np.ones(3))
    acts = [triangle_actions(float(dl), rng.uniform(0, 2 * np.pi)) for dl in deltas]
    return make_system(G, agent_actions=acts, distances=d, x0=shape + noise * rng.standard_normal((3, 2)))


def _cert_inputs(S):
    F = fb_geom.FormationData(n=S.n_agents, m=2, tails=np.asarray(S.graph.tails), heads=np.asarray(S.graph.heads),
                              B=np.asarray(S.incidence, float), d2=np.asarray(S.distances) ** 2)
    d2 = [fb_exact.exact_num(v) for v in S.distances_squared_exact]
    cells = [cell_data(U, where="t") for U in S.action_sets]
    return F, d2, cells


# --- the Gram identity and the Weyl step ------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-2, 2, allow_nan=False), min_size=8, max_size=8), st.sampled_from([3, 4]))
def test_gram_is_a_linear_function_of_the_squared_lengths(coords, n):
    """R R^T = sum_j l_j L(E_j) at every state (the property the bound rests on)."""
    F = _fdata(complete_graph(n))
    x = np.asarray(coords[: 2 * n])
    z = fb_geom.edge_vectors(F, x)
    R = fb_geom.rigidity_matrix(F, z)
    closing, reason = fb_gram.triangle_closure(F)
    assert reason is None
    pencil = fb_gram._pencil(F, closing)
    ell = [fb_exact.fmpq_from_float(float(v)) for v in np.einsum("km,km->k", z, z)]
    G = np.array([[float(v) for v in row] for row in fb_gram._combine(pencil, ell)])
    assert np.allclose(G, R @ R.T, atol=1e-9 * (1 + np.abs(G).max()))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_weyl_step_lambda_min_at_every_state(seed):
    """lambda_min(R R^T)(x) >= s0^2 - kappa ||e(x)|| for states of both orientations and far from p~."""
    S = _triangle_system(0.3, 0.2, seed % 50)
    F, d2, _ = _cert_inputs(S)
    cert, _ = fb_gram.gram_certificate(F, flint.fmpq(1, 10**6), flint.fmpq(1), d2_exact=d2)
    assert cert is not None
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(6)
    z = fb_geom.edge_vectors(F, x)
    e = fb_geom.error(F, x)
    lam = np.linalg.eigvalsh(fb_geom.rigidity_matrix(F, z) @ fb_geom.rigidity_matrix(F, z).T)[0]
    assert lam >= float(cert.s0_sq) - float(cert.kappa_sq) ** 0.5 * np.linalg.norm(e) - 1e-9


def test_triangle_closure_rejects_graphs_with_open_angles():
    for G in (path_graph(3), triangle_strip_graph(4)):
        closing, reason = fb_gram.triangle_closure(_fdata(G))
        assert closing is None and "close a triangle" in reason


def test_gram_certificate_verifies_and_tampering_fails():
    S = _triangle_system(1.0, 0.1, 3)
    F, d2, cells = _cert_inputs(S)
    r_sq = flint.fmpq(1, 4)
    dsum = sum((c.delta_sq_upper for c in cells), flint.fmpq(0))
    cert, reason = fb_gram.gram_certificate(F, r_sq, dsum, d2_exact=d2)
    assert reason is None and cert.refined <= cert.bound and cert.refined <= 0.5 + 1e-12
    assert fb_gram.verify_gram(F, cert, d2_exact=d2) == cert.refined
    for bad in (replace(cert, s0_sq=cert.s0_sq * 4), replace(cert, kappa_sq=cert.kappa_sq / 4),
                replace(cert, refined=cert.refined / 2), replace(cert, bound=cert.bound / 2)):
        with pytest.raises(NotCertified):
            fb_gram.verify_gram(F, bad, d2_exact=d2)


def test_gram_certificate_reasons():
    S = _triangle_system(1.0, 0.1, 3)
    F, d2, _ = _cert_inputs(S)
    cert, reason = fb_gram.gram_certificate(F, flint.fmpq(100), flint.fmpq(1), d2_exact=d2)
    assert cert is None and "too large" in reason
    # over-braced K_4 realised in the plane: R R^T is singular at the realisation
    G4 = complete_graph(4)
    P = circle_points(4)
    d2 = [fb_exact.fmpq_from_float(float(v)) for v in ((P[np.array(G4.tails)] - P[np.array(G4.heads)]) ** 2).sum(1)]
    F4 = _fdata(G4, d2=[float(v) for v in d2])
    cert, reason = fb_gram.gram_certificate(F4, flint.fmpq(1, 100), flint.fmpq(1), d2_exact=d2)
    assert cert is None and ("singular" in reason or "could not certify" in reason)
    # all d_k = 1 on K_4 is not realisable in the plane: the certificate exists and the set is empty
    # (a state with ||e|| <= r would have R R^T of rank 6 > 2N - 3), so the bound holds vacuously
    cert, reason = fb_gram.gram_certificate(_fdata(G4), flint.fmpq(1, 100), flint.fmpq(1), d2_exact=[flint.fmpq(1)] * 6)
    assert cert is not None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gram_bound_holds_on_every_component(seed):
    """Brute force over states of BOTH orientations (and far from the realisation): none in Psi ∩
    {||e|| <= r} exceeds the whole-set upper end; the report says the set is the whole one."""
    S = _triangle_system(1.0, 0.15, seed)
    rep = formation_bounds(S, effort="fast", rng=seed)
    assert rep.extra["corrected_method"] in ("gram", "sublevel (tight)")
    assert rep.extra["set"] == "Psi ∩ {||e|| <= r}"
    F, _, cells = _cert_inputs(S)
    rng = np.random.default_rng(seed)
    shape = circle_points(3).reshape(-1)
    mirror = (circle_points(3) * np.array([1.0, -1.0])).reshape(-1)
    best, seen = 0.0, 0
    for base in (shape, mirror):
        for scale in (0.02, 0.1, 0.3):
            X = base + scale * rng.standard_normal((3000, 6))
            for x in X:
                _, e, y = fb_geom.stress_force(F, x)
                if e @ e > rep.initial_error ** 2:
                    continue
                if all(np.all(c.A @ (-y[i]) < c.b) for i, c in enumerate(cells)):
                    seen += 1
                    best = max(best, float(np.sqrt(e @ e)))
    assert seen > 0 and best <= rep.upper
    assert rep.lower <= rep.upper


# --- the force balance ------------------------------------------------------------------------------
def _float_balanced_max(cells, m=2):
    n = len(cells)
    A = np.zeros((sum(len(c.b) for c in cells), n * m))
    b = np.concatenate([c.b for c in cells])
    row = 0
    for i, c in enumerate(cells):
        A[row:row + len(c.b), i * m:(i + 1) * m] = c.A
        row += len(c.b)
    E = np.hstack([np.eye(m)] * n)
    best = 0.0
    for act in itertools.combinations(range(len(b)), n * m - m):
        M = np.vstack([A[list(act)], E])
        if abs(np.linalg.det(M)) < 1e-12:
            continue
        x = np.linalg.solve(M, np.concatenate([b[list(act)], np.zeros(m)]))
        if np.all(A @ x <= b + 1e-9):
            best = max(best, float(x @ x))
    return best


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000))
def test_balanced_force_bound_exact_and_below_delta_sum(seed):
    rng = np.random.default_rng(seed)
    cells = [cell_data(action_set(triangle_actions(float(dl), float(th))), where="t")
             for dl, th in zip(rng.dirichlet(np.ones(3)), rng.uniform(0, 2 * np.pi, 3))]
    Y = fb_balance.balanced_force_sq(cells, 2)
    assert Y is not None and Y <= sum((c.delta_sq_upper for c in cells), flint.fmpq(0))
    assert float(Y) == pytest.approx(_float_balanced_max(cells), rel=1e-9, abs=1e-12)
    # every balanced point of the cells (random, float) stays below Y^2
    eta = [rng.uniform(-1, 1, (4000, 2)) * c.delta for c in cells[:2]]
    last = -(eta[0] + eta[1])
    ok = np.all(eta[0] @ cells[0].A.T <= cells[0].b, axis=1) & np.all(eta[1] @ cells[1].A.T <= cells[1].b, axis=1) \
        & np.all(last @ cells[2].A.T <= cells[2].b, axis=1)
    vals = (eta[0] ** 2).sum(1) + (eta[1] ** 2).sum(1) + (last ** 2).sum(1)
    assert not ok.any() or vals[ok].max() <= float(Y) * (1 + 1e-12)


def test_balanced_force_bound_count_limit():
    cells = [cell_data(action_set(triangle_actions(0.2, 0.1 * i)), where="t") for i in range(5)]
    assert fb_balance.balanced_force_sq(cells, 2) is None  # C(15, 8) active sets > the limit
    assert fb_balance.balanced_force_sq(cells, 2, max_subsets=10**5) is not None


# --- the component search ---------------------------------------------------------------------------
def test_component_starts_are_counted_and_seeded():
    F = _fdata(triangle_strip_graph(5), d2=np.ones(7))
    a = list(fb_witness.component_starts(F, 4, np.random.default_rng(1)))
    b = list(fb_witness.component_starts(F, 4, np.random.default_rng(1)))
    assert len(a) == 4 and all(np.array_equal(u, v) for u, v in zip(a, b))
    assert fb_witness.graph_triangles(F) == [(0, 1, 2), (1, 2, 3), (2, 3, 4)]
    # each start has one collapsed (collinear) triangle
    for x in a:
        P = x.reshape(5, 2)
        areas = [abs((P[j] - P[i])[0] * (P[k] - P[i])[1] - (P[j] - P[i])[1] * (P[k] - P[i])[0])
                 for i, j, k in fb_witness.graph_triangles(F)]
        assert min(areas) < 1e-9


def test_witness_hint_outside_psi_is_polished_into_it():
    """A state just outside Psi (a sampled-data end state) still yields a witness near its ||e||."""
    G = triangle_strip_graph(5)
    rng = np.random.default_rng(4)
    shape = circle_points(5)
    d = np.linalg.norm(shape[np.array(G.tails)] - shape[np.array(G.heads)], axis=1)
    acts = [triangle_actions(float(dl), rng.uniform(0, 2 * np.pi)) for dl in rng.dirichlet(np.ones(5))]
    S = make_system(G, agent_actions=acts, distances=d, x0=shape + 0.1 * rng.standard_normal((5, 2)))
    rep = formation_bounds(S, effort="fast", rng=0)
    w = np.asarray(rep.witness)
    F = fb_geom.FormationData(n=5, m=2, tails=np.asarray(G.tails), heads=np.asarray(G.heads),
                              B=np.asarray(S.incidence, float), d2=d ** 2)
    _, e, _ = fb_geom.stress_force(F, w)
    hint = w * (1 + 1e-3)  # scaled: off Psi or off the sublevel set in general
    rep2 = formation_bounds(S, effort="fast", rng=0, witness_hint=hint)
    assert rep2.lower >= 0.95 * np.sqrt(e @ e) and rep2.lower <= rep2.upper


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([1e-4, 1e-3, 1e-2]))
def test_pull_requests_in_scales_the_request(seed, shrink):
    """Newton steps reach y(x') = (1 - shrink) y(x) near a realisation (where the validated end states are)."""
    G = triangle_strip_graph(5)
    P = circle_points(5)
    d2 = ((P[np.array(G.tails)] - P[np.array(G.heads)]) ** 2).sum(1)
    F = _fdata(G, d2=d2)
    rng = np.random.default_rng(seed)
    x = P.reshape(-1) + 0.05 * rng.standard_normal(10)
    z, e, y = fb_geom.stress_force(F, x)
    sing = np.linalg.svd(fb_geom.force_jacobian(F, z, e), compute_uv=False)
    # Newton's quadratic convergence needs dy/dx regular off the trivial motions; about 1 in 150
    # draws is near-singular (3rd smallest singular value ~1e-3) and converges too slowly in 8 steps
    # (the caller's exact Psi check then rejects the iterate, which is the designed fallback)
    assume(sing[-3] > 1e-2)
    xp = fb_witness.pull_requests_in(F, x, shrink)
    _, _, yp = fb_geom.stress_force(F, xp)
    assert np.allclose(yp, (1 - shrink) * y, atol=1e-9 * (1 + np.abs(y).max()))
