"""Tests of the minimally rigid formation bound at many agents (formation_cert, large-N steps)."""

from __future__ import annotations

import dataclasses

import flint
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import nnverify.bounds.formation_exact as X
from nnverify.bounds import formation_cert as fc
from nnverify.bounds.formation_geom import FormationData, error
from nnverify.bounds.formation_large_n import (
    rigid_certificate_sparse,
    verify_rigid_sparse,
)
from nnverify.bounds.large_n_cert import sparse_pd
from nnverify.bounds.wc_cells import cell_data
from nnverify.errors import NotCertified, SolverFailure
from nnverify.loop.graphs import path_graph, triangle_strip_graph
from nnverify.loop.lattice import lattice_patch_graph
from nnverify.loop.simulation import simulate
from nnverify.loop.system import make_system
from nnverify.study.design import triangle_actions


def _setup(N, graph=None, noise=1e-13, lattice=False, radius=None, theta=0.0, rng=None):
    if lattice:
        G, P = lattice_patch_graph(N)
    else:
        G = graph or triangle_strip_graph(N)
        P = np.array([[i / 2, (i % 2) * np.sqrt(3) / 2] for i in range(N)])
    pert = np.cos(np.arange(2 * N)).reshape(N, 2) if rng is None else rng.uniform(-1, 1, (N, 2))
    x0 = P + noise * pert
    d = [1] * G.n_edges if lattice else [float(np.linalg.norm(P[i] - P[j])) for i, j in G.edges]
    S = make_system(G, triangle_actions(radius or 1.0 / N, theta), distances=d, x0=x0)
    F = FormationData(n=N, m=2, tails=np.asarray(S.graph.tails), heads=np.asarray(S.graph.heads),
                      B=np.asarray(S.incidence, dtype=float), d2=np.asarray(S.distances, dtype=float) ** 2)
    d2 = [X.exact_num(v) for v in S.distances_squared_exact]
    x0e = X.q_vec(np.asarray(S.x0, dtype=float))
    e, _, _ = X.error_and_force(N, 2, list(zip(F.tails.tolist(), F.heads.tolist())), d2, x0e)
    dsum = cell_data(S.action_sets[0], where="test").delta_sq_upper * N
    return S, F, d2, x0e, X.sq_norm(e), dsum


@pytest.mark.parametrize("N,lattice", [(12, False), (24, False), (10, True), (30, True)])
def test_large_steps_agree_with_exact_path(N, lattice):
    """Small N: the sparse/verified-float path and the exact path give the same certificate up to
    the one back-off step of s^2, and each path's certificate is accepted by the other's checker."""
    S, F, d2, x0e, r_sq, dsum = _setup(N, lattice=lattice)
    start = np.asarray(S.x0, float)
    sp, why = fc.rigid_certificate(F, start, r_sq, dsum, d2_exact=d2, x0_exact=x0e, large=True)
    de, why_d = fc.rigid_certificate(F, start, r_sq, dsum, d2_exact=d2, x0_exact=x0e, large=False)
    assert why is None and why_d is None
    assert sp.r_sq == de.r_sq and sp.delta_sq_sum == de.delta_sq_sum
    assert abs(float(sp.lam) - float(de.lam)) <= 1e-12 * float(de.lam)  # both guess * (1 + 1e-9) + 1e-9
    assert np.max(np.abs(np.array([float(v) for v in sp.anchor]) - np.array([float(v) for v in de.anchor]))) < 1e-12
    assert sp.s_sq <= de.s_sq * (1 + flint.fmpq(1, 10**8)) and float(sp.s_sq) >= float(de.s_sq) * (1 - 2e-6)
    assert abs(sp.bound - de.bound) <= 2e-6 * de.bound
    # the float-proven certificate is also proven by exact elimination
    assert fc.verify_rigid(F, sp, d2_exact=d2, x0_exact=x0e, large=False) == sp.bound
    assert verify_rigid_sparse(F, sp, d2_exact=d2, x0_exact=x0e) == sp.bound
    # the exact path is the default below 60 agents
    assert fc.rigid_certificate(F, start, r_sq, dsum, d2_exact=d2, x0_exact=x0e)[0] == de


def test_sparse_rejects_tampering():
    S, F, d2, x0e, r_sq, dsum = _setup(16)
    c, _ = rigid_certificate_sparse(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    lam_true = float(np.linalg.eigvalsh(F.B @ F.B.T)[-1])
    bad = [{"s_sq": c.s_sq * 2}, {"lam": flint.fmpq(*float(lam_true * 0.999).as_integer_ratio())},
           {"bound": c.bound / 2}, {"s_lo": c.s_lo * 1.01}, {"eps_sq": c.eps_sq + flint.fmpq(1, 10**30)},
           {"anchor": c.anchor[:-1]}]
    for change in bad:
        with pytest.raises(NotCertified):
            verify_rigid_sparse(F, dataclasses.replace(c, **change), d2_exact=d2, x0_exact=x0e)


def test_reasons():
    S, F, d2, x0e, r_sq, dsum = _setup(10, noise=1e-2)
    c, why = rigid_certificate_sparse(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    assert c is None and "too large" in why
    S, F, d2, x0e, r_sq, dsum = _setup(10, graph=path_graph(10))
    c, why = rigid_certificate_sparse(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    assert c is None and "minimally rigid" in why


@settings(max_examples=12, deadline=None)
@given(st.integers(4, 8), st.integers(0, 10**6), st.booleans())
def test_bound_holds_above_simulated_end_states(N, seed, large):
    """The rigid bound is an upper bound on ||e|| at every end state in Psi that a closed-loop run
    from x0 reaches without leaving {||e|| <= r} (such a run stays in the certified neighbourhood)."""
    rng = np.random.default_rng(seed)
    # actions of size 4e-4: well above the simulator's absolute tie tolerances (geometry_atol 1e-9 on
    # squared gaps), so its end states in Psi are end states of the exact closed loop
    S, F, d2, x0e, r_sq, dsum = _setup(N, lattice=True, noise=1e-3, radius=4e-4, theta=float(rng.uniform(0, 2)),
                                       rng=rng)
    c, why = fc.rigid_certificate(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e, large=large)
    assert why is None
    r = float(r_sq) ** 0.5
    assert c.bound < r  # not vacuous: the bound says more than ||e|| <= r
    try:
        res = simulate(S, problem="formation", method="event", t_end=60.0)
    except SolverFailure:  # too degenerate a sliding state for the simulator: no end state to test
        assume(False)
    errs = [float(np.linalg.norm(error(F, x.reshape(-1)))) for x in res.states]
    assume(res.reached_psi and max(errs) <= r * (1 + 1e-9))
    assert res.final_error <= c.bound * (1 + 1e-9)


@pytest.mark.slow
def test_lattice_patch_1000_agents():
    S, F, d2, x0e, r_sq, dsum = _setup(1000, lattice=True, noise=1e-10)
    c, why = fc.rigid_certificate(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e)
    assert why is None
    assert 2.3e-3 < c.s_lo < 2.5e-3 and c.bound < 15
    assert fc.verify_rigid(F, c, d2_exact=d2, x0_exact=x0e) == c.bound
    with pytest.raises(NotCertified):
        fc.verify_rigid(F, dataclasses.replace(c, s_sq=c.s_sq * (1 + flint.fmpq(1, 1000))), d2_exact=d2, x0_exact=x0e)


@pytest.mark.parametrize("n", [1, 5, 12])
def test_sparse_pd_matches_eigenvalues(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        A = np.zeros((n, n))
        for i in range(n):
            for j in range(i, min(n, i + 3)):
                A[i, j] = A[j, i] = int(rng.integers(-3, 4))
        A += np.eye(n) * int(rng.integers(0, 8))
        rows = [{j: flint.fmpq(int(A[i, j])) for j in range(n) if A[i, j] != 0} for i in range(n)]
        ev = np.linalg.eigvalsh(A)
        got = sparse_pd(n, rows)
        if abs(ev.min()) > 1e-9:  # PD => every leading minor in any order is > 0, so always proven
            assert got == bool(ev.min() > 0)
        elif got:
            assert ev.min() > 0
