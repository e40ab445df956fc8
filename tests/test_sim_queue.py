"""The event-queue engine (engine="queue") against the sparse engine it must reproduce.

Event for event: the same number of events and status, the same supports on every interval,
times, states and weights equal to rounding.  With ``sim_queue.CHECK_FULL`` every event's
maintained nearest-action sets are also compared with a full scan of all agents, so an agent
whose set changed without being re-evaluated is caught where it happens.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_sim_sparse import CROSS, LINE_SETS, _same_run, _system

from nnverify.errors import InvalidInput
from nnverify.loop import sim_api, sim_queue
from nnverify.loop.graphs import (
    complete_graph,
    cycle_graph,
    path_graph,
    star_graph,
    triangle_strip_graph,
)
from nnverify.loop.simulation import simulate
from nnverify.loop.system import make_system
from nnverify.study.design import triangle_actions

FAMILIES = ("path", "cycle", "star", "complete", "strip", "henneberg")


@pytest.fixture
def checked(monkeypatch):
    """Full-scan check of the nearest sets at every event; collects the queue engine's stats."""
    monkeypatch.setattr(sim_queue, "CHECK_FULL", True)
    stats: list[dict] = []

    def spy(*a, **k):
        tr = sim_queue.run_queue(*a, **k)
        stats.append(tr.stats)
        return tr

    monkeypatch.setattr(sim_api, "run_queue", spy)
    return stats


def _pair(S, seed, t_end=math.inf, **kw):
    return (simulate(S, rng=seed, t_end=t_end, engine="sparse", **kw),
            simulate(S, rng=seed, t_end=t_end, engine="queue", **kw))


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("seed", range(3))
def test_queue_engine_matches_the_sparse_engine_event_for_event(family, seed, checked):
    N = 5 if family == "complete" else 14
    S = _system(family, N, seed)
    a, b = _pair(S, seed)
    assert a.n_events > 0
    _same_run(a, b)
    np.testing.assert_allclose(b.final_state, a.final_state, rtol=0, atol=1e-12 * (1 + np.abs(a.final_state).max()))
    assert checked[-1]["queue_events"] > 0, "the local path was not exercised"


@pytest.mark.parametrize("N,seed", [(30, 0), (50, 1), (50, 2)])
def test_long_strips_with_equal_radii_match_event_for_event(N, seed, checked):
    """The benchmark's systems (many separate sliding groups, then one giant group)."""
    S = make_system(triangle_strip_graph(N), agent_actions=[triangle_actions(1.0 / N, 0.0)] * N)
    a, b = _pair(S, seed)
    _same_run(a, b, rtol=1e-8)
    st_ = checked[-1]
    assert st_["queue_events"] > st_["full_events"]


@pytest.mark.parametrize("family,actions", [("path", "cross"), ("cycle", "cross"), ("strip", "cross"),
                                            ("henneberg", "cross"), ("strip", "equal")])
def test_degenerate_ties_match(family, actions, checked):
    for seed in range(3):
        S = _system(family, 10, seed, actions)
        _same_run(*_pair(S, seed))


@pytest.mark.parametrize("seed", range(3))
def test_t_end_and_max_events_cut_the_run_identically(seed, checked):
    S = _system("strip", 16, seed)
    full = simulate(S, rng=seed, t_end=math.inf, engine="sparse")
    _same_run(*_pair(S, seed, t_end=0.5 * full.t_reached))
    a, b = _pair(S, seed, max_events=max(1, full.n_events // 2))
    assert a.status == b.status == "max_events"
    _same_run(a, b)


def test_singular_and_all_tied_cases_go_through_the_full_per_event_code(checked):
    """Collinear action sets (singular systems) and a strip that gets tied everywhere (recentring):
    the queue engine hands those events to the sparse engine's full code and agrees with it."""
    S = make_system(triangle_strip_graph(20), agent_actions=[triangle_actions(1.0 / 20, 0.0)] * 20)
    _same_run(*_pair(S, 0))
    for G in (path_graph(3), cycle_graph(4), complete_graph(3), star_graph(4)):
        for U in LINE_SETS:
            S = make_system(G, U)
            for seed in range(2):
                _same_run(*_pair(S, seed))
    assert sum(s["full_events"] for s in checked) > 0, "no full event met: the test lost its purpose"


def test_exact_runs_are_the_sparse_engines():
    S = _system("strip", 7, 1)
    a = simulate(S, rng=2, t_end=math.inf, exact=True, engine="sparse")
    b = simulate(S, rng=2, t_end=math.inf, exact=True, engine="queue")
    assert a.exact_times == b.exact_times and a.exact_states == b.exact_states and a.supports == b.supports


def test_cross_actions_on_a_strip_mix_sizes_of_combinations(checked):
    N = 12
    acts = [CROSS if i % 3 == 0 else triangle_actions(0.1 + 0.05 * i, float(i)) for i in range(N)]
    S = make_system(triangle_strip_graph(N), agent_actions=acts)
    for seed in range(3):
        _same_run(*_pair(S, seed))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(family=st.sampled_from(FAMILIES), N=st.integers(3, 40), seed=st.integers(0, 10 ** 6),
       kind=st.sampled_from(("triangle", "equal", "cross")))
def test_queue_engine_equals_the_sparse_engine_property(family, N, seed, kind, checked):
    """The claims the queue engine relies on (nearest sets change only where it re-evaluates them;
    the heap proposes every agent within the margin of the next event; the correction of a local
    change is negligible outside its window): any run agrees with the full-scan engine."""
    if family == "complete":
        N = min(N, 6)
    S = _system(family, N, seed, kind)
    _same_run(*_pair(S, seed))


@pytest.mark.slow
def test_windows_stay_local_on_a_long_strip(checked, monkeypatch):
    """On a strip of 400 agents the agents re-solved per event are a fraction of the graph."""
    monkeypatch.setattr(sim_queue, "CHECK_FULL", False)
    stats = checked
    N = 400
    S = make_system(triangle_strip_graph(N), agent_actions=[triangle_actions(1.0 / N, 0.0)] * N)
    simulate(S, rng=0, t_end=math.inf, engine="queue", max_events=1500)
    s = stats[-1]
    assert s["window_agents"] / s["queue_events"] < 0.5 * N


def test_engine_argument_names_queue():
    S = _system("path", 3, 0)
    with pytest.raises(InvalidInput, match="queue"):
        simulate(S, engine="fast")
    with pytest.raises(InvalidInput, match="queue"):
        simulate(S, engine="queue", method="sampled", step=0.1)


def test_disconnected_graphs_and_isolated_agents(checked):
    """Two strips and an isolated agent: windows never cross components, groups may be whole
    components (their solution not unique), and the run is the sparse engine's."""
    from nnverify.loop._types import Graph

    edges = [(0, 1), (0, 2), (1, 2), (2, 3), (4, 5), (4, 6), (5, 6), (6, 7)]
    G = Graph(9, edges, require_connected=False)
    for seed in range(4):
        rng = np.random.default_rng(seed)
        S = make_system(G, agent_actions=[triangle_actions(0.2, float(rng.uniform(0, 6))) for _ in range(9)])
        _same_run(*_pair(S, seed))
