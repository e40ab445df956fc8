"""The sparse event-driven consensus engine against the scalar reference (engine="dense").

Event for event: the same number of events and status, the same supports (hence action
indices and sliding intervals) on every interval, and times, states and weights equal to
rounding (float), resp. identical (exact).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput
from nnverify.loop.graphs import (
    complete_graph,
    cycle_graph,
    henneberg_graph,
    path_graph,
    star_graph,
    triangle_strip_graph,
)
from nnverify.loop.sim_sparse import WeightRow
from nnverify.loop.simulation import simulate
from nnverify.loop.system import make_system
from nnverify.study.design import triangle_actions

CROSS = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]
FAMILIES = ("path", "cycle", "star", "complete", "strip", "henneberg")


def _graph(family: str, N: int, seed: int):
    return {"path": path_graph, "cycle": cycle_graph, "star": star_graph, "complete": complete_graph,
            "strip": triangle_strip_graph}.get(family, lambda n: henneberg_graph(n, rng=seed))(N)


def _system(family: str, N: int, seed: int, actions: str = "triangle"):
    rng = np.random.default_rng(seed)
    G = _graph(family, N, seed)
    if actions == "cross":
        return make_system(G, CROSS)
    d = rng.dirichlet(np.ones(N)) if actions == "triangle" else np.full(N, 1.0 / N)
    return make_system(G, agent_actions=[triangle_actions(float(d[i]), float(rng.uniform(0, 2 * math.pi)))
                                         for i in range(N)])


def _same_run(a, b, *, rtol: float = 1e-9) -> None:
    assert (a.n_events, a.status, a.reached_psi) == (b.n_events, b.status, b.reached_psi)
    assert a.supports == b.supports
    assert np.array_equal(a.actions, b.actions)
    assert a.switches == b.switches and a.sliding_intervals == b.sliding_intervals
    assert [(e.agent, e.actions) for e in a.sliding] == [(e.agent, e.actions) for e in b.sliding]
    scale = 1.0 + float(np.abs(a.times).max())
    np.testing.assert_allclose(b.times, a.times, rtol=0, atol=rtol * scale)
    np.testing.assert_allclose(b.states, a.states, rtol=0, atol=rtol * scale)
    np.testing.assert_allclose(b.velocities, a.velocities, rtol=0, atol=1e-12)
    for wa, wb in zip(a.weights, b.weights):
        for x, y in zip(wa, wb):
            np.testing.assert_allclose(np.array(y, float), np.array(x, float), rtol=0, atol=1e-9)
    np.testing.assert_allclose([e.t_end for e in b.sliding], [e.t_end for e in a.sliding], rtol=0, atol=rtol * scale)
    assert abs(a.final_error - b.final_error) <= 1e-12 * (1 + a.max_error)


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("seed", range(4))
def test_float_runs_match_the_dense_engine_event_for_event(family, seed):
    N = 4 if family == "complete" else 9
    S = _system(family, N, seed)
    a = simulate(S, rng=seed, t_end=math.inf, engine="dense")
    b = simulate(S, rng=seed, t_end=math.inf, engine="sparse")
    assert a.n_events > 0
    _same_run(a, b)
    np.testing.assert_allclose(b.final_state, a.final_state, rtol=0, atol=1e-12 * (1 + np.abs(a.final_state).max()))


@pytest.mark.parametrize("family,actions", [("path", "cross"), ("cycle", "cross"), ("strip", "cross"),
                                            ("henneberg", "cross"), ("strip", "equal")])
def test_degenerate_ties_match_the_dense_engine(family, actions):
    """Five actions in the plane (card A_i > m + 1 possible) and equal radii: the groups that may
    not be reused (non-unique weights) are solved again, and the results agree."""
    for seed in range(3):
        S = _system(family, 8, seed, actions)
        a = simulate(S, rng=seed, t_end=math.inf, engine="dense")
        b = simulate(S, rng=seed, t_end=math.inf, engine="sparse")
        _same_run(a, b)


@pytest.mark.parametrize("seed", range(3))
def test_t_end_and_max_events_cut_the_run_identically(seed):
    S = _system("strip", 12, seed)
    full = simulate(S, rng=seed, t_end=math.inf, engine="dense")
    T = 0.5 * full.t_reached
    _same_run(simulate(S, rng=seed, t_end=T, engine="dense"), simulate(S, rng=seed, t_end=T, engine="sparse"))
    k = max(1, full.n_events // 2)
    a = simulate(S, rng=seed, t_end=math.inf, max_events=k, engine="dense")
    b = simulate(S, rng=seed, t_end=math.inf, max_events=k, engine="sparse")
    assert a.status == b.status == "max_events"
    _same_run(a, b)


@pytest.mark.parametrize("family", ("path", "strip", "henneberg", "cycle"))
def test_exact_runs_are_identical_to_the_dense_engine(family):
    S = _system(family, 7, 1)
    a = simulate(S, rng=2, t_end=math.inf, exact=True, engine="dense")
    b = simulate(S, rng=2, t_end=math.inf, exact=True, engine="sparse")
    assert a.exact_times == b.exact_times and a.exact_states == b.exact_states
    assert a.supports == b.supports and a.weights == b.weights and a.status == b.status
    assert a.n_events > 0


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(family=st.sampled_from(FAMILIES), N=st.integers(3, 10), seed=st.integers(0, 10 ** 6))
def test_sparse_engine_equals_dense_engine_property(family, N, seed):
    """The reuse of a group's solution relies on its uniqueness (L_GG positive definite for a
    proper subset of a connected graph): any run must agree with the engine that re-solves all."""
    if family == "complete":
        N = min(N, 5)
    S = _system(family, N, seed)
    _same_run(simulate(S, rng=seed, t_end=math.inf, engine="dense"),
              simulate(S, rng=seed, t_end=math.inf, engine="sparse"))


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(2))
def test_triangle_strip_50_matches_the_dense_engine(seed):
    S = _system("strip", 50, seed, "equal")
    _same_run(simulate(S, rng=seed, t_end=math.inf, engine="dense"),
              simulate(S, rng=seed, t_end=math.inf, engine="sparse"), rtol=1e-8)


def test_weight_row_behaves_like_the_tuple_it_replaces():
    W = np.array([[1.0, 0.0, 0.0], [0.25, 0.75, 0.0]])
    sup = np.array([[True, False, False], [True, True, False]])
    row = WeightRow(W, sup, False)
    assert len(row) == 2 and row[0] == (1,) and row[1] == (0.25, 0.75)
    assert row == ((1,), (0.25, 0.75)) and list(row) == [(1,), (0.25, 0.75)]
    assert row[:1] == ((1,),) and row != ((1,), (0.5, 0.5))


def test_engine_argument_is_validated():
    S = _system("path", 3, 0)
    with pytest.raises(InvalidInput, match="engine"):
        simulate(S, engine="fast")
    with pytest.raises(InvalidInput, match="sparse"):
        simulate(S, engine="sparse", method="sampled", step=0.1)


LINE_SETS = ([[0], [1], [-1]], [[0], [1], [-1], [0.5]], [[0, 0], [1, 0], [-1, 0]],
             [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [-1, -1]])


def test_singular_sliding_systems_fall_back_to_the_scalar_least_norm_solution(monkeypatch):
    """Collinear action sets: when every agent is tied the sliding equations are singular (a
    common translation); the sparse engine then takes the scalar least-norm solution."""
    import nnverify.loop.sim_sparse_mode as smm

    calls = []
    orig = smm._scalar_evaluate
    monkeypatch.setattr(smm, "_scalar_evaluate", lambda *a, **k: calls.append(1) or orig(*a, **k))
    for G in (path_graph(2), path_graph(3), cycle_graph(4), complete_graph(3), star_graph(4)):
        for U in LINE_SETS:
            S = make_system(G, U)
            for seed in range(3):
                _same_run(simulate(S, rng=seed, t_end=math.inf, engine="dense"),
                          simulate(S, rng=seed, t_end=math.inf, engine="sparse"))
    assert calls, "no singular sliding system met: the test lost its purpose"


@pytest.mark.parametrize("family,N", [("strip", 12), ("henneberg", 9), ("cycle", 7), ("path", 5)])
def test_sampled_sparse_incidence_gives_the_same_samples(family, N):
    """Zero-order hold with the incidence applied by indexing / a sparse product: the same action
    at every sample and the same states to rounding as the dense matmul."""
    from nnverify.loop.sim_sampled import sampled_batch, stack_systems

    S = _system(family, N, 5)
    arrs = stack_systems([S, S], problem="consensus")
    x0 = np.random.default_rng(1).standard_normal((2, N, 2))
    kw = {"step": 0.01, "t_end": 40.0, "problem": "consensus", "distances": None, "record_every": 1, "atol": 1e-12,
              "keep_actions": True}
    a = sampled_batch(arrs["incidence"], arrs["actions"], x0, sparse=False, **kw)
    b = sampled_batch(arrs["incidence"], arrs["actions"], x0, sparse=True, **kw)
    assert np.array_equal(a.actions, b.actions)
    assert np.array_equal(a.switches, b.switches) and np.array_equal(a.chatter, b.chatter)
    np.testing.assert_allclose(b.states, a.states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.errors, a.errors, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(a.t_reached, b.t_reached)


def test_sampled_sparse_needs_one_shared_incidence():
    from nnverify.loop.sim_sampled import sampled_batch, stack_systems

    arrs = stack_systems([_system("path", 4, 0), _system("star", 4, 0)], problem="consensus")
    with pytest.raises(InvalidInput, match="incidence"):
        sampled_batch(arrs["incidence"], arrs["actions"], np.zeros((2, 4, 2)), step=0.1, t_end=1.0,
                      problem="consensus", distances=None, record_every=None, atol=1e-12, sparse=True)


def test_action_sets_of_different_sizes_are_padded_and_masked():
    rng = np.random.default_rng(4)
    N = 8
    acts = [CROSS if i % 3 == 0 else triangle_actions(0.1 + 0.05 * i, float(rng.uniform(0, 6))) for i in range(N)]
    S = make_system(triangle_strip_graph(N), agent_actions=acts)
    for seed in range(3):
        a = simulate(S, rng=seed, t_end=math.inf, engine="dense")
        b = simulate(S, rng=seed, t_end=math.inf, engine="sparse")
        _same_run(a, b)
        assert max(max(s) for sup in b.supports for s in sup) < 5


def test_disconnected_graph_groups_without_boundary_are_not_reused():
    """Two strips with no edge between them: a group may be a whole component (L_GG singular,
    its solution not unique), and the engines still agree."""
    from nnverify.loop._types import Graph

    edges = [(0, 1), (0, 2), (1, 2), (2, 3), (4, 5), (4, 6), (5, 6), (6, 7)]
    G = Graph(8, edges, require_connected=False)
    for seed in range(4):
        rng = np.random.default_rng(seed)
        S = make_system(G, agent_actions=[triangle_actions(0.2, float(rng.uniform(0, 6))) for _ in range(8)])
        _same_run(simulate(S, rng=seed, t_end=math.inf, engine="dense"),
                  simulate(S, rng=seed, t_end=math.inf, engine="sparse"))
