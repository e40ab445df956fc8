"""Tests of the fast full engine of the consensus worst case: the Clarabel conic form of the Shor+RLT
relaxation (nnverify.bounds.wc_sdp), the matrix-product residual of its certificate
(nnverify.bounds.wc_certificate) and mode "tight" (nnverify.bounds.wc_stages), used by the study."""

from __future__ import annotations

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify.bounds.wc_sdp as wc_sdp
from nnverify.bounds.wc_certificate import SdpCertificate, residual_matrix, round_certificate, verify_certificate
from nnverify.bounds.wc_enum import enumerate_max
from nnverify.bounds.wc_sdp import ball_matrices, solve_relaxation
from nnverify.bounds.worst_case import psi_problem, psi_worst_case, verify_worst_case
from nnverify.errors import InvalidInput, SolverFailure
from nnverify.loop.graphs import complete_graph, path_graph
from nnverify.loop.system import make_system
from nnverify.study.design import StudyDesign
from nnverify.study.run import DEFAULT_BOUND_EFFORT, plan
from nnverify.study.sample import build_sample


def _paper(k: int):
    return build_sample("paper", "consensus", k, 0, StudyDesign())[0]


def _cvxpy_value(P) -> float:
    """The same relaxation written independently with cvxpy (the engine's former formulation)."""
    import cvxpy as cp

    n = P.n
    rho = np.array([float(c.delta_sq_upper) for c in P.cells])
    X = cp.Variable((n + 1, n + 1), symmetric=True)
    Qt = np.zeros((n + 1, n + 1))
    Qt[1:, 1:] = P.Q
    G = P.G
    cons = [X >> 0, X[0, 0] == 1, G @ X[:, 0] >= 0, G @ X @ G.T >= 0]
    cons += [rho[i] - cp.trace(B @ X[1:, 1:]) >= 0 for i, B in enumerate(ball_matrices(P))]
    prob = cp.Problem(cp.Maximize(cp.trace(Qt @ X)), cons)
    prob.solve(solver=cp.CLARABEL)
    assert prob.status == cp.OPTIMAL
    return float(prob.value)


@pytest.mark.slow
@pytest.mark.parametrize("k", [0, 2, 4])
def test_conic_form_matches_independent_cvxpy_formulation(k):
    P = psi_problem(_paper(k))
    sol = solve_relaxation(P)
    assert sol.value == pytest.approx(_cvxpy_value(P), rel=1e-5)
    # the relaxation is an upper bound of the exact maximum, and its lifted point is (nearly) feasible
    if k != 2:  # N = 7 has too many bases for a quick exact maximum
        exact = enumerate_max(P).value_sq
        assert sol.value >= float(exact) * (1 - 1e-5)  # solver accuracy SDP_SOLVER_RTOL
        assert round_certificate(P, sol).t >= exact  # the certified bound, exactly
    assert np.linalg.eigvalsh(sol.X).min() > -1e-6 * np.abs(sol.X).max()
    assert sol.X[0, 0] == pytest.approx(1.0, abs=1e-6)
    assert np.all(P.slack(sol.X[1:, 0]) >= -1e-6)


def _form(P, cert: SdpCertificate, v: list) -> flint.fmpq:
    """t - f(v) - sum lam_p g_p - sum_{p<=q} mu_pq g_p g_q - sum_i nu_i (rho_i - ||w_i||^2), exactly."""
    N, m = P.n_agents, P.dimension
    w = [v[i * m:(i + 1) * m] for i in range(N - 1)]
    w.append([-sum((w[i][d] for i in range(N - 1)), flint.fmpq(0)) for d in range(m)])
    g = []
    for i, c in enumerate(P.cells):
        for a, b in zip(c.A_exact, c.b_exact):
            g.append(flint.fmpq(b) - sum((flint.fmpq(a[d]) * w[i][d] for d in range(m)), flint.fmpq(0)))
    Li = P.Lhat_inv_exact
    f = sum((Li[a, b] * w[a][d] * w[b][d] for a in range(N - 1) for b in range(N - 1) for d in range(m)),
            flint.fmpq(0))
    out = cert.t - f - sum((lp * gp for lp, gp in zip(cert.lam, g)), flint.fmpq(0))
    out -= sum((mu * g[p] * g[q] for (p, q), mu in cert.Mu.items()), flint.fmpq(0))
    for i, c in enumerate(P.cells):
        out -= cert.nu[i] * (c.delta_sq_upper - sum((x * x for x in w[i]), flint.fmpq(0)))
    return out


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 4))
def test_residual_matrix_is_the_quadratic_identity(seed, N):
    # [1; v]^T S [1; v] equals the certificate's quadratic identity at every rational v (exact arithmetic)
    rng = np.random.default_rng(seed)
    U = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]
    S = make_system(path_graph(N), agent_actions=[U] * N)
    P = psi_problem(S)
    K = len(P.G)

    def q():
        return flint.fmpq(int(rng.integers(0, 50)), int(rng.integers(1, 9)))

    pairs = {(int(p), int(r)) for p, r in rng.integers(0, K, size=(8, 2)) if p <= r}
    cert = SdpCertificate(t=q(), lam=[q() for _ in range(K)], Mu={pq: q() for pq in sorted(pairs)},
                          nu=[q() for _ in range(N)])
    Sm, F = residual_matrix(P, cert, exact=True)
    assert F.exact
    for _ in range(3):
        v = [flint.fmpq(int(rng.integers(-20, 21)), int(rng.integers(1, 7))) for _ in range(P.n)]
        y = [flint.fmpq(1)] + v
        quad = sum((y[j] * Sm[j][k] * y[k] for j in range(P.n + 1) for k in range(P.n + 1)), flint.fmpq(0))
        assert quad == _form(P, cert, v)
    # ball arithmetic encloses the exact matrix
    with flint.ctx.workprec(256):
        Sb, Fb = residual_matrix(P, cert, exact=False)
        assert not Fb.exact
        for j in range(P.n + 1):
            for k in range(P.n + 1):
                e = flint.arb(Sm[j][k].p) / flint.arb(Sm[j][k].q)
                assert Sb[j][k].overlaps(e) and float(Sb[j][k].rad()) < 1e-60


def test_rescue_attempt_after_a_failed_status(monkeypatch):
    P = psi_problem(_paper(1))
    ref = solve_relaxation(P)
    # a first attempt that cannot finish (1 iteration, a count) is followed by the next setting
    monkeypatch.setattr(wc_sdp, "_SETTINGS", ({"max_iter": 1},) + wc_sdp._SETTINGS)
    sol = solve_relaxation(P)
    assert sol.status == "Solved" and sol.value == pytest.approx(ref.value, rel=1e-9)
    verify_certificate(P, round_certificate(P, sol))
    monkeypatch.setattr(wc_sdp, "_SETTINGS", ({"max_iter": 1},))
    with pytest.raises(SolverFailure):
        solve_relaxation(P)


@pytest.mark.slow
def test_tight_mode_reaches_the_target_on_paper_samples_and_verifies():
    for k in range(12):
        S = _paper(k)
        r = psi_worst_case(S, mode="tight", rng=k)
        assert r.gap <= 1.05, (k, r.gap, r.upper_method)
        assert verify_worst_case(S, r) == r.upper_sq_exact
        again = psi_worst_case(S, mode="tight", rng=k)  # a function of the input and the seed
        assert (again.lower_sq_exact, again.upper_sq_exact, again.nodes) == (r.lower_sq_exact, r.upper_sq_exact,
                                                                             r.nodes)


def test_tight_mode_encloses_the_exact_maximum_and_respects_the_target():
    for k in (0, 4, 5):  # N = 3, 4, 4: exact enumeration is affordable
        S = _paper(k)
        P = psi_problem(S)
        exact = enumerate_max(P).value_sq
        for target in (1.0, 1.05, 1.5):
            r = psi_worst_case(S, mode="tight", gap_target=target)
            assert r.lower_sq_exact <= exact <= r.upper_sq_exact
            assert r.gap <= target * (1 + 1e-9)
            verify_worst_case(S, r)
        # target 1: only the exact stage can meet it, and it is run on what is left
        assert psi_worst_case(S, mode="tight", gap_target=1.0).upper_sq_exact == exact


def test_tight_mode_stops_at_the_spectral_bound_when_it_already_meets_the_target():
    # K_N with cross cells: the spectral bound is exact (test_worst_case closed form)
    S = make_system(complete_graph(4), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    r = psi_worst_case(S, mode="tight")
    assert r.upper_method == "spectral" and "sdp" not in r.timings
    assert r.lower_sq_exact <= flint.fmpq(1, 2) <= r.upper_sq_exact and r.gap <= 1.05
    verify_worst_case(S, r)


def test_study_effort_default_is_full_for_consensus_and_validated():
    assert DEFAULT_BOUND_EFFORT["consensus"] == "full"
    cfg = plan("consensus", samples=2).tasks[0][-1]
    assert cfg.bound_effort == "full"
    assert plan("formation", samples=2).tasks[0][-1].bound_effort == DEFAULT_BOUND_EFFORT["formation"]
    assert plan("consensus", samples=2, bound_effort="fast").tasks[0][-1].bound_effort == "fast"
    with pytest.raises(InvalidInput, match="bound_effort"):
        plan("consensus", samples=2, bound_effort="slow")
