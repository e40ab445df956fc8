"""Tests of nnverify.bounds.formation_stress: collinear self-stressed equilibria as witnesses."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import nnverify.bounds.formation_exact as fb_exact
import nnverify.bounds.formation_geom as fb_geom
import nnverify.bounds.formation_stress as fb_stress
import nnverify.bounds.formation_witness as fb_witness
from nnverify.bounds.formation import formation_bounds
from nnverify.bounds.wc_cells import cell_data
from nnverify.loop.graphs import path_graph, triangle_strip_graph
from nnverify.loop.simulation import simulate
from nnverify.loop.system import make_system
from nnverify.study.design import circle_points, triangle_actions


def _strip_system(n: int, seed: int, x0=None):
    rng = np.random.default_rng(seed)
    G = triangle_strip_graph(n)
    shape = circle_points(n)
    d = np.linalg.norm(shape[np.array(G.tails)] - shape[np.array(G.heads)], axis=1)
    deltas = rng.dirichlet(np.ones(n))
    acts = [triangle_actions(float(dl), rng.uniform(0, 2 * np.pi)) for dl in deltas]
    start = shape + 0.05 * rng.standard_normal((n, 2)) if x0 is None else np.asarray(x0).reshape(n, 2)
    S = make_system(G, agent_actions=acts, distances=d, x0=start)
    F = fb_geom.FormationData(n=n, m=2, tails=np.asarray(G.tails), heads=np.asarray(G.heads),
                              B=np.asarray(S.incidence, float), d2=d ** 2)
    return S, F


# --- the lambda equation ----------------------------------------------------------------------------
def test_symmetric_root_closed_form():
    """A = C: lambda = 1/2 and t = (P/4 - A) / (1/2 * 9/8) (the middle agent at the midpoint)."""
    for A, P in ((1.0, 3.0), (2.0, 4.0), (1.382, 3.618)):
        roots = fb_stress.collinear_stress_roots(A, A, P)
        assert any(abs(l - 0.5) < 1e-12 and abs(t - (P / 4 - A) / (0.5 * 1.125)) < 1e-12 for l, t in roots)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.2, 3.0), st.floats(0.2, 3.0), st.floats(0.2, 3.0))
def test_collinear_root_is_a_self_stressed_equilibrium(a, c, p):
    """At every root, the collinear points p=0, q=lambda L, s=L have e = t w and R^T e = 0."""
    A, C, P = a * a, c * c, p * p
    F = fb_geom.FormationData(n=3, m=2, tails=np.array([0, 1, 0]), heads=np.array([1, 2, 2]),
                              B=np.array([[1, 0, 1], [-1, 1, 0], [0, -1, -1.0]]), d2=np.array([A, C, P]))
    for lam, t in fb_stress.collinear_stress_roots(A, C, P):
        assert 0 < lam < 1
        L = np.sqrt(P - t * lam * (1 - lam))
        x = np.array([[0.0, 0.0], [lam * L, 0.0], [L, 0.0]])
        _z, e, y = fb_geom.stress_force(F, x.reshape(-1))
        w = np.array([1 - lam, lam, -lam * (1 - lam)])
        scale = 1.0 + abs(t) + A + C + P
        assert np.allclose(e, t * w, atol=1e-9 * scale)
        assert np.max(np.abs(y)) <= 1e-8 * scale * (1 + L)


# --- realised states: in Psi for any action sets -----------------------------------------------------
@settings(max_examples=25, deadline=None)
@given(st.integers(3, 7), st.integers(0, 10_000), st.floats(0.05, 3.0))
def test_stress_points_pass_the_exact_psi_check(n, seed, r):
    """Every realised stress point has e = e_target, ||e|| <= r and passes the exact Psi check
    whatever the action sets (y ~ 0 lies inside every cell V_{U_i}(0) by (A1))."""
    S, F = _strip_system(n, seed)
    pts = fb_stress.stress_points(F, r, x0=np.asarray(S.x0))
    cells = [cell_data(U, where="t") for U in S.action_sets]
    d2 = [fb_exact.exact_num(v) for v in S.distances_squared_exact]
    r_sq = fb_exact.fmpq_from_float(r) ** 2
    for p in pts:
        assert np.allclose(fb_geom.error(F, p.x), p.e_target, atol=1e-7)
        assert float(p.e_target @ p.e_target) <= r * r
        w = fb_witness.exact_check(F, cells, d2, r_sq, p.x)
        assert w is not None
        assert abs(w.lower - float(np.linalg.norm(p.e_target))) <= 1e-6


def test_no_triangles_no_points():
    G = path_graph(4)
    F = fb_geom.FormationData(n=4, m=2, tails=np.asarray(G.tails), heads=np.asarray(G.heads),
                              B=np.zeros((4, 3)), d2=np.ones(3))
    assert fb_stress.stress_points(F, 10.0) == []


def test_pentagon_strip_point_and_union():
    """N = 5 on the unit circle: one collapsed triangle has ||e|| = 0.63661..., two vertex-sharing
    (edge-disjoint) ones sqrt(2) times that; both appear once r allows them."""
    _S, F = _strip_system(5, 0)
    one = fb_stress.stress_points(F, 0.7)
    assert one and all(abs(np.linalg.norm(p.e_target) - 0.636610) < 1e-5 for p in one)
    two = fb_stress.stress_points(F, 1.0)
    assert abs(np.linalg.norm(two[0].e_target) - 0.636610 * np.sqrt(2)) < 1e-5
    assert len(two[0].triangles) == 2


# --- the witness of formation_bounds -------------------------------------------------------------------
@pytest.mark.slow
def test_formation_bounds_finds_the_stressed_equilibrium():
    """The exactly verified lower end reaches the designed critical point (the random component search
    alone stalled near the desired shape on this system)."""
    S, _F = _strip_system(5, 3)
    rep = formation_bounds(S, initial_error="0.85", effort="fast", rng=0)
    assert rep.lower >= 0.6366
    assert rep.lower <= rep.upper


# --- against the closed loop --------------------------------------------------------------------------
@settings(max_examples=15, deadline=None)
@given(st.integers(4, 7), st.integers(0, 10_000))
def test_stress_point_is_a_rest_point_of_the_closed_loop(n, seed):
    """Started at a stress point, the simulated closed loop (eq:cl_z_nnc) stays there: limsup ||e|| is
    the designed value, so sup ||e|| over Psi ∩ {J <= J(x0)} is at least that for every r above it."""
    S, F = _strip_system(n, seed)
    pts = fb_stress.stress_points(F, 2.0, x0=np.asarray(S.x0))
    assume(pts)
    p = pts[0]
    res = simulate(S, p.x.reshape(n, 2), problem="formation", t_end=5.0)
    assert res.reached_psi
    assert abs(res.final_error - float(np.linalg.norm(p.e_target))) <= 1e-8


@pytest.mark.slow
@settings(max_examples=6, deadline=None)
@given(st.integers(4, 6), st.integers(0, 10_000), st.floats(1e-3, 5e-2))
def test_simulated_limit_from_kicked_stress_points_lies_below_the_upper_end(n, seed, kick):
    """From a kicked stress point (r = ||e(x0)||), the simulated end state's ||e|| lies below the proven
    upper end, and the witness below that too (the end state is a point of Psi ∩ {J <= J(x0)})."""
    _S, F = _strip_system(n, seed)
    pts = fb_stress.stress_points(F, 2.0)
    assume(pts)
    x0 = pts[0].x + kick * np.random.default_rng(seed).standard_normal(pts[0].x.size)
    S, _F = _strip_system(n, seed, x0=x0)
    res = simulate(S, problem="formation", t_end=200.0)
    assume(res.reached_psi)
    rep = formation_bounds(S, effort="fast", rng=0)
    assert res.final_error <= rep.upper * (1 + 1e-9)
    assert rep.lower <= rep.upper
