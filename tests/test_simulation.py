"""Tests of nnverify.loop.simulation: event-driven Krasovskii solutions (exact and float), sliding
modes, arrival in Psi, Lyapunov monotonicity, sampled-data convergence, validation."""

from __future__ import annotations

import math

import flint
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import nnverify.strategies.core as nst
from nnverify.errors import InvalidInput
from nnverify.loop.graphs import complete_graph, cycle_graph, henneberg_graph, path_graph
from nnverify.loop.simulation import batch_arrays, simulate, simulate_sampled_batch
from nnverify.loop.system import make_system

Q = flint.fmpq
CROSS = [[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]]


def _tri(delta: float, theta: float) -> np.ndarray:
    """The paper's triangle action set delta R(theta){0, (sin 0, cos 0), ...} (section IV)."""
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    P = np.array([[0.0, 0.0]] + [[math.sin(a), math.cos(a)] for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)])
    return delta * (R @ P.T).T


def _paper_system(N: int, seed: int, *, formation: bool = False):
    rng = np.random.default_rng(seed)
    G = henneberg_graph(N, rng=rng)
    d = rng.dirichlet(np.ones(N))
    circ = np.array([[math.cos(2 * math.pi * i / N), math.sin(2 * math.pi * i / N)] for i in range(N)])
    kw = {}
    if formation:
        kw["distances"] = [float(np.linalg.norm(circ[p] - circ[q])) for p, q in G.edges]
    S = make_system(G, agent_actions=[_tri(d[i], rng.uniform(0, 2 * math.pi)) for i in range(N)], **kw)
    return S, circ + 0.3 * rng.standard_normal((N, 2))


def _eta_exact(S, x):
    """-(L (x) I) x exactly, from the edge list."""
    eta = [[Q(0)] * S.dimension for _ in range(S.n_agents)]
    for p, q in S.graph.edges:
        for c in range(S.dimension):
            z = x[p][c] - x[q][c]
            eta[p][c] -= z
            eta[q][c] += z
    return eta


def _zero_is_nearest(U, eta) -> bool:
    """0 minimises ||v - eta|| over U exactly: ||v||^2 - 2 <v, eta> >= 0 for all v in U."""
    for v in U.exact_rational_points():
        if sum(c * c for c in v) - 2 * sum(a * b for a, b in zip(v, eta)) < 0:
            return False
    return True


def _assert_krasovskii_exact(S, r):
    """Every action used on an interval is a nearest action of eta_i at both of its ends."""
    xs = r.exact_states
    for k in range(len(xs) - 1):
        for end in (xs[k], xs[k + 1]):
            eta = _eta_exact(S, end)
            for i in range(S.n_agents):
                pts = S.action_sets[i].exact_rational_points()
                g = [sum(c * c for c in v) - 2 * sum(a * b for a, b in zip(v, eta[i])) for v in pts]
                assert all(g[a] == min(g) for a in r.supports[k][i]), (k, i, r.supports[k][i])


# --- hand-computed cases ---------------------------------------------------------------------
def test_two_agents_on_a_line_exact_times():
    # eta_1 = x_2 - x_1 = 3 - 2t reaches the bisector 1/2 of {0, 1} at t = 5/4 (both agents)
    S = make_system(path_graph(2), [[0], [1], [-1]])
    r = simulate(S, [[0], [3]], exact=True)
    assert r.status == "psi" and r.reached_psi
    assert r.exact_times == [0, Q(5, 4)]
    assert r.exact_states[-1] == [[Q(5, 4)], [Q(7, 4)]]
    assert r.switches == 2 and r.sliding_intervals == 0
    assert r.switching_times().tolist() == [1.25] and r.switching_times(1).tolist() == [1.25]
    with pytest.raises(InvalidInput):
        r.switching_times(2)
    assert r.actions.tolist() == [[1, 2]]
    f = simulate(S, [[0], [3]])
    assert f.t_reached == pytest.approx(1.25, rel=1e-15)
    assert f.final_error == pytest.approx(0.5)


def test_single_agent_slides_with_hand_computed_weights():
    # agent 1 between two anchors (U = {0}); eta_1 = x_0 + x_2 - 2 x_1 starts at (8, 6) in the cell
    # of (2, 0), moves with -2 (2, 0), meets the bisector -4 eta_x + 2 eta_y = -3 of (2,0)/(0,1) at
    # t = 17/16 and chatters; the sliding weights keep <(-2, 1), u_1> = 0: w = (1/5, 4/5).
    U1 = [[0, 0], [2, 0], [0, 1], [-1, 0], [0, -1]]
    S = make_system(path_graph(3), agent_actions=[[[0, 0]], U1, [[0, 0]]])
    r = simulate(S, [[0, 0], [0, 0], [8, 6]], exact=True)
    assert r.exact_times == [0, Q(17, 16), Q(9, 2)]
    assert r.switching_times(1).tolist() == [17 / 16, 4.5] and r.switching_times(0).size == 0
    assert r.supports[1][1] == (1, 2)
    assert r.weights[1][1] == (Q(1, 5), Q(4, 5))
    assert r.exact_states[1][1] == [Q(17, 8), 0]
    (sl,) = r.sliding
    assert (sl.agent, sl.actions, sl.t_start, sl.t_end) == (1, (1, 2), 17 / 16, 4.5)
    assert sl.weights_start == pytest.approx((0.2, 0.8))
    # sliding velocity u_1 = (2/5, 4/5): x_1 at the end
    assert r.exact_states[-1][1] == [Q(17, 8) + Q(2, 5) * Q(55, 16), Q(4, 5) * Q(55, 16)]
    f = simulate(S, [[0, 0], [0, 0], [8, 6]])
    assert f.times == pytest.approx([0, 17 / 16, 4.5], rel=1e-14)
    assert f.weights[1][1] == pytest.approx((0.2, 0.8))


def test_coupled_slide_of_two_agents():
    # both agents reach the diagonal at t = 1/2 and slide together; eta' = (-1, -1) is unique,
    # so z(t) and the arrival time t = 3 in the corner (1/2, 1/2) of V(0) are determined
    S = make_system(path_graph(2), CROSS)
    for exact in (True, False):
        r = simulate(S, [[0, 0], [4, 3]], exact=exact)
        assert r.status == "psi"
        assert float(r.times[-1]) == pytest.approx(3.0, rel=1e-14)
        z = r.final_state[0] - r.final_state[1]
        assert z == pytest.approx([-0.5, -0.5], abs=1e-14)
        zm = r.state_at(1.75)
        assert (zm[1] - zm[0]) == pytest.approx([1.75, 1.75], abs=1e-14)
        # every agent is tied, so the agent-wise product would also allow a common drift; the
        # Krasovskii set of the composite map (eta_2 = -eta_1) gives the symmetric slide:
        # both agents with weights (1/2, 1/2), x_1 = (1, 0)/2 + (1/2, 1/2) 5/2 at t = 3
        assert r.supports[1] == ((1, 2), (3, 4))
        assert [float(w) for w in r.weights[1][0] + r.weights[1][1]] == [0.5] * 4
        assert r.final_state == pytest.approx(np.array([[1.75, 1.25], [2.25, 1.75]]), abs=1e-14)
        if exact:
            assert r.exact_states[-1] == [[Q(7, 4), Q(5, 4)], [Q(9, 4), Q(7, 4)]]


def test_zeno_guard_reports_status():
    S, x0 = _paper_system(5, 3)
    r = simulate(S, x0, max_events=2)
    assert r.status == "max_events" and not r.reached_psi and r.n_events == 2
    assert "max_events" in r.message


def test_t_end_cuts_the_run_and_error_at_matches_states():
    S, x0 = _paper_system(4, 1)
    full = simulate(S, x0)
    cut = simulate(S, x0, t_end=full.times[2] * 0.5 + full.times[3] * 0.5)
    assert cut.status == "t_end" and not cut.reached_psi and cut.t_reached is None
    assert cut.final_state == pytest.approx(full.state_at(cut.t_end), abs=1e-12)
    for t in np.linspace(0, full.times[-1], 7):
        assert full.error_at(t) == pytest.approx(np.linalg.norm(
            (full.state_at(t)[[p for p, _ in S.graph.edges]] - full.state_at(t)[[q for _, q in S.graph.edges]])))
    assert full.error_curve([0.0, 1e9]) == pytest.approx([full.max_error if full.max_error == full.error_at(0) else full.error_at(0), full.final_error])


# --- properties --------------------------------------------------------------------------------
_small_rational_systems = nst.systems(problem="consensus", min_agents=2, max_agents=4, exact=True, with_x0=True)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(_small_rational_systems)
def test_exact_run_ends_in_psi_and_V_never_increases(S):
    r = simulate(S, exact=True, t_end=math.inf, max_events=400)
    assume(r.status == "psi")
    xs = r.exact_states
    # V is convex on each affine piece, so V' <= 0 at the right end of every piece suffices:
    # V' = -<eta(x_{k+1}), u_k> must be <= 0 exactly
    for k in range(len(xs) - 1):
        eta = _eta_exact(S, xs[k + 1])
        u = r.velocities[k]
        uk = [[Q(0) + (xs[k + 1][i][c] - xs[k][i][c]) / (r.exact_times[k + 1] - r.exact_times[k])
               for c in range(S.dimension)] for i in range(S.n_agents)]
        assert np.allclose(np.array([[float(int(v.p)) / int(v.q) for v in row] for row in uk]), u)
        assert sum(sum(a * b for a, b in zip(eta[i], uk[i])) for i in range(S.n_agents)) >= 0
    # the run is a Krasovskii solution, checked exactly: on every interval each action with
    # positive weight is a nearest action of eta_i at both ends, hence (cells are convex and
    # eta is affine) throughout the interval: u_i(t) in conv(phi_i(eta_i(t)))
    _assert_krasovskii_exact(S, r)
    # the final state lies in Psi, checked exactly
    eta = _eta_exact(S, xs[-1])
    assert all(_zero_is_nearest(S.action_sets[i], eta[i]) for i in range(S.n_agents))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_small_rational_systems)
def test_float_mode_agrees_with_exact_mode(S):
    e = simulate(S, exact=True, t_end=math.inf, max_events=400)
    f = simulate(S, t_end=math.inf, max_events=400)
    assume(e.status == "psi")
    assert f.status == "psi"
    assert f.t_reached == pytest.approx(e.t_reached, rel=1e-9, abs=1e-9)
    # z is determined uniquely (eta' is unique for consensus); x up to common translations
    B = S.incidence
    assert (B.T @ f.final_state) == pytest.approx(B.T @ e.final_state, abs=1e-9)
    assert f.final_error == pytest.approx(e.final_error, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("N,seed", [(3, 0), (5, 1), (7, 2), (7, 5)])
def test_paper_systems_float_vs_exact(N, seed):
    S, x0 = _paper_system(N, seed)
    f = simulate(S, x0, t_end=math.inf)
    e = simulate(S, x0, exact=True, t_end=math.inf)
    assert f.status == e.status == "psi"
    assert f.t_reached == pytest.approx(e.t_reached, rel=1e-10)
    assert f.final_state == pytest.approx(e.final_state, abs=1e-10)
    assert f.n_events == e.n_events and f.sliding_intervals == e.sliding_intervals
    _assert_krasovskii_exact(S, e)
    # exact Psi check of the exact final state
    eta = _eta_exact(S, e.exact_states[-1])
    for i in range(N):
        pts = S.action_sets[i].exact_rational_points()
        assert all(sum(c * c for c in v) - 2 * sum(a * b for a, b in zip(v, eta[i])) >= 0 for v in pts)


@pytest.mark.slow
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(3, 5), st.integers(0, 10_000))
def test_J_never_increases_along_formation_runs(N, seed):
    S, x0 = _paper_system(N, seed, formation=True)
    circ = np.array([[math.cos(2 * math.pi * i / N), math.sin(2 * math.pi * i / N)] for i in range(N)])
    x0 = circ + 0.15 * np.random.default_rng(seed).standard_normal((N, 2))
    r = simulate(S, x0, problem="formation", t_end=20.0)
    P, Qh = [p for p, _ in S.graph.edges], [q for _, q in S.graph.edges]
    d2 = np.asarray(S.distances) ** 2
    J = [0.25 * np.sum((np.sum((x[P] - x[Qh]) ** 2, axis=1) - d2) ** 2) for x in r.states]
    assert np.all(np.diff(J) <= 1e-9 * (1 + J[0]))
    if r.reached_psi:  # every agent's nearest action is 0 at the end (float check)
        from nnverify.loop.system import formation_request

        eta = formation_request(S, r.final_state)
        for i in range(N):
            U = S.action_sets[i].points
            g = np.sum(U * U, axis=1) - 2 * U @ eta[i]
            assert g.min() >= -1e-8


def test_formation_event_times_are_cubic_roots():
    # no sliding: the crossing time solves the cubic f_c(t) = 0 along x + t u
    S = make_system(path_graph(2), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], distances=[1])
    r = simulate(S, [[0, 0], [3, 0]], problem="formation", exact=True)
    # e = z^2 - 1 with z = 3 - 2t; eta_1 = e z (x-component); the bisector 1/2 of {0,(1,0)}:
    # (z^2 - 1) z = 1/2 at the first t
    t1 = r.times[1]
    z = 3 - 2 * t1
    assert (z * z - 1) * z == pytest.approx(0.5, abs=1e-12)
    assert r.reached_psi


# --- sampled data ------------------------------------------------------------------------------
@pytest.mark.slow
def test_sampled_converges_to_event_driven_with_order_one():
    S, x0 = _paper_system(5, 4)
    ev = simulate(S, x0, t_end=math.inf)
    T = 0.6 * ev.t_reached
    hs = np.array([0.04, 0.02, 0.01, 0.005, 0.0025])
    errs = []
    for h in hs:
        s = simulate(S, x0, method="sampled", step=h, t_end=T)
        errs.append(max(np.abs(s.states[k] - ev.state_at(t)).max() for k, t in enumerate(s.times)))
    errs = np.array(errs)
    assert np.all(np.diff(errs) < 0)
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 0.7 <= order <= 1.4, (order, errs)


def test_sampled_batch_matches_single_runs_and_reaches_psi():
    systems = [_paper_system(4, s)[0] for s in range(3)]
    X0 = np.stack([_paper_system(4, s)[1] for s in range(3)])
    arrs = batch_arrays(systems)
    b = simulate_sampled_batch(arrs["incidence"], arrs["actions"], X0, step=0.02, t_end=30.0, record_every=10)
    assert b.errors.shape == (3, b.times.size) and b.states.shape[:2] == (3, b.times.size // 10 + 1)
    for k, S in enumerate(systems):
        s = simulate(S, X0[k], method="sampled", step=0.02, t_end=30.0)
        assert s.final_state == pytest.approx(b.final_state[k], abs=1e-12)
        assert s.switches == b.switches[k]
        assert s.reached_psi == b.reached_psi[k]
    # one explicit ZOH step by hand
    one = simulate_sampled_batch(arrs["incidence"][:1], arrs["actions"][:1], X0[:1], step=0.5, t_end=0.5)
    from nnverify.loop.system import nn_consensus_velocity

    assert one.final_state[0] == pytest.approx(X0[0] + 0.5 * nn_consensus_velocity(systems[0], X0[0]))


def test_sampled_formation_batch_runs():
    systems = [_paper_system(4, s, formation=True)[0] for s in range(2)]
    X0 = np.stack([_paper_system(4, s, formation=True)[1] for s in range(2)])
    arrs = batch_arrays(systems, problem="formation")
    b = simulate_sampled_batch(arrs["incidence"], arrs["actions"], X0, step=0.01, t_end=5.0,
                               problem="formation", distances=arrs["distances"])
    assert np.all(np.isfinite(b.errors)) and b.errors[:, -1].max() <= b.errors[:, 0].max()


# --- validation --------------------------------------------------------------------------------
S2 = make_system(path_graph(2), [[0], [1], [-1]])
BAD_CALLS = [
    (simulate, ("not a system",), {}),
    (simulate, (S2, [[0], [1]]), {"problem": "rendezvous"}),
    (simulate, (S2, [[0], [1]]), {"problem": "formation"}),
    (simulate, (S2, [[0], [1]]), {"method": "rk45"}),
    (simulate, (S2, [[0], [1]]), {"t_end": -1.0}),
    (simulate, (S2, [[0], [1]]), {"t_end": float("nan")}),
    (simulate, (S2, [[0], [1]]), {"method": "sampled"}),
    (simulate, (S2, [[0], [1]]), {"method": "sampled", "step": 0.0}),
    (simulate, (S2, [[0], [1]]), {"method": "sampled", "step": 0.1, "t_end": math.inf}),
    (simulate, (S2, [[0], [1]]), {"step": 0.1}),
    (simulate, (S2, [[0], [1], [2]]), {}),
    (simulate, (S2, [[0], [float("nan")]]), {}),
    (simulate, (S2, [[0], [1]]), {"max_events": 0}),
    (simulate, (S2,), {"rng": "seed"}),
    (simulate_sampled_batch, (np.ones((2, 1)), np.zeros((2, 3, 1)), np.zeros((1, 3, 1))), {"step": 0.1, "t_end": 1.0}),
    (simulate_sampled_batch, (np.ones((2, 1)), np.ones((2, 3, 1)), np.zeros((1, 2, 1))), {"step": 0.1, "t_end": 1.0}),
    (simulate_sampled_batch, (np.ones((2, 1)), np.zeros((2, 3, 1)), np.zeros((1, 2, 1))), {"step": 0.1, "t_end": 1.0,
                                                                                             "problem": "formation"}),
    (simulate_sampled_batch, (np.ones((2, 1)), np.zeros((2, 3, 1)), np.full((1, 2, 1), np.inf)), {"step": 0.1, "t_end": 1.0}),
    (simulate_sampled_batch, (np.ones((2, 1)), np.zeros((2, 3, 1)), np.zeros((1, 2, 1))), {"step": -0.1, "t_end": 1.0}),
    (batch_arrays, ([],), {}),
    (batch_arrays, ([S2, make_system(path_graph(3), [[0], [1], [-1]])],), {}),
]


@pytest.mark.parametrize("fn,args,kwargs", BAD_CALLS)
def test_bad_input_raises_invalid_input(fn, args, kwargs):
    with pytest.raises(InvalidInput):
        fn(*args, **kwargs)


def test_default_random_initial_state_is_seeded():
    S = make_system(cycle_graph(4), CROSS)
    a, b = simulate(S), simulate(S, rng=0)
    assert a.seed == 0 and np.array_equal(a.states[0], b.states[0])
    assert not np.array_equal(simulate(S, rng=1).states[0], a.states[0])
    assert simulate(S, [[0, 0], [1, 1], [2, 0], [5, 5]]).seed is None


def test_as_json_has_exactly_the_spec_keys():
    S = make_system(complete_graph(3), CROSS)
    j = simulate(S, rng=2).as_json()
    assert list(j) == ["problem", "method", "seed", "version", "final_state", "final_error", "max_error",
                       "switches", "sliding_intervals", "reached_psi", "t_reached", "t_end"]


@pytest.mark.parametrize("N,seed", [(3, 1), (4, 2)])
def test_formation_exact_mode_agrees_with_float(N, seed):
    S, x0 = _paper_system(N, seed, formation=True)
    f = simulate(S, x0, problem="formation", t_end=20.0)
    e = simulate(S, x0, problem="formation", t_end=20.0, exact=True)
    assert f.status == e.status
    assert f.n_events == e.n_events and f.switches == e.switches
    assert f.final_state == pytest.approx(e.final_state, abs=1e-9)
    # sliding arcs are integrated numerically: such runs are flagged as not certified
    assert e.certified == (e.sliding_intervals == 0)


def test_docstring_example_runs():
    import doctest

    import nnverify.loop.simulation as mod

    assert doctest.testmod(mod).failed == 0


def test_slide_on_the_intersection_of_two_surfaces_freezes_eta_exactly():
    # in the plane, three tied actions give two independent surface normals: the sliding weights
    # make eta_i' = 0, so eta_i stays exactly at the Voronoi vertex while the neighbours move
    found = 0
    for seed in range(12):
        S, x0 = _paper_system(7, seed)
        r = simulate(S, x0, exact=True, t_end=math.inf)
        for k, sup in enumerate(r.supports):
            for i, s in enumerate(sup):
                if len(s) == 3:
                    e0 = _eta_exact(S, r.exact_states[k])[i]
                    e1 = _eta_exact(S, r.exact_states[k + 1])[i]
                    assert e0 == e1
                    assert sum(r.weights[k][i]) == 1 and all(w > 0 for w in r.weights[k][i])
                    found += 1
        if found >= 3:
            break
    assert found >= 1


@pytest.mark.slow
def test_sampled_formation_converges_to_event_driven():
    S, x0 = _paper_system(3, 7, formation=True)
    ev = simulate(S, x0, problem="formation", t_end=30.0)
    T = 0.6 * (ev.t_reached if ev.reached_psi else 30.0)
    hs = np.array([0.02, 0.01, 0.005, 0.0025])
    errs = []
    for h in hs:
        s = simulate(S, x0, problem="formation", method="sampled", step=h, t_end=T)
        errs.append(max(np.abs(s.states[k] - ev.state_at(t)).max() for k, t in enumerate(s.times)))
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert errs[-1] < errs[0] and 0.6 <= order <= 1.5, (order, errs)
