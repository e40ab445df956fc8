"""Exact event-driven consensus simulation on algebraic data (nnverify.loop.sim_api exact mode).

The actions sqrt(3)/2 (Q(sqrt 3)) and cos(2 pi k/5) (Q(cos 2pi/5)) and an algebraic x0 are
lifted into one number field; states and event times are field elements, ties exact.
"""

from __future__ import annotations

import math

import flint
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnverify.geometry.actionset import action_set
from nnverify.loop.graphs import path_graph, triangle_strip_graph
from nnverify.loop.simulation import simulate
from nnverify.loop.system import in_psi, make_system
from nnverify.numbers.field import FieldElem

TRI = [[0, 0], [0, 1], ["sqrt(3)/2", "-1/2"], ["-sqrt(3)/2", "-1/2"]]
PENT = [[0, 0]] + [[f"cos(2*pi*{k}/5)", f"sin(2*pi*{k}/5)"] for k in range(5)]


def _system(n: int = 5):
    tri, pent = action_set(TRI), action_set(PENT)
    return make_system(triangle_strip_graph(n), agent_actions=[tri if i % 2 == 0 else pent for i in range(n)])


def _one_field(values) -> bool:
    fields = {v.K.key for v in values if isinstance(v, FieldElem)}
    return len(fields) <= 1 and all(isinstance(v, (int, flint.fmpq, FieldElem)) for v in values)


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 10_000))
def test_exact_run_agrees_with_float_run(seed):
    S = _system()
    e = simulate(S, rng=seed, exact=True, t_end=math.inf)
    f = simulate(S, rng=seed, t_end=math.inf)
    assert e.rationalised is False
    assert e.status == f.status == "psi"
    np.testing.assert_allclose(e.final_state, f.final_state, rtol=1e-9, atol=1e-12)
    if e.n_events == f.n_events:  # (float runs merge events closer than their time tolerance)
        assert [m for m in e.supports] == [m for m in f.supports]
        np.testing.assert_allclose(e.times, f.times, rtol=1e-9, atol=1e-12)
    # knots are exact numbers of ONE field, and the end state is exactly in the closed Psi
    flat = [t for t in e.exact_times] + [c for x in e.exact_states for row in x for c in row]
    assert _one_field(flat)
    assert any(isinstance(v, FieldElem) for v in flat)  # irrational knots really are kept exactly
    assert in_psi(S, [list(r) for r in e.exact_states[-1]], closed=True, exact=True)


def test_sparse_engine_is_identical_on_field_data():
    S = _system()
    a = simulate(S, rng=3, exact=True, t_end=math.inf, engine="dense")
    b = simulate(S, rng=3, exact=True, t_end=math.inf, engine="sparse")
    assert a.rationalised is False and b.rationalised is False
    assert a.exact_times == b.exact_times
    assert a.exact_states == b.exact_states


def test_algebraic_x0_and_exact_final_time():
    S = _system()
    x0 = [["sqrt(3)", 1], [0, "cos(2*pi/5)"], [-1, "1/3"], [2, "-sqrt(3)/2"], ["1/5", 0]]
    e = simulate(S, x0, exact=True, t_end=math.inf)
    assert e.rationalised is False
    assert isinstance(e.exact_states[0][0][0], FieldElem)
    assert e.exact_states[0][0][0] ** 2 == 3  # x0 kept exactly, not rounded
    x0f = np.array([[math.sqrt(3), 1], [0, math.cos(2 * math.pi / 5)], [-1, 1 / 3], [2, -math.sqrt(3) / 2],
                    [0.2, 0]])
    f = simulate(S, x0f, t_end=math.inf)
    assert e.n_events == f.n_events
    np.testing.assert_allclose(e.final_state, f.final_state, rtol=1e-9, atol=1e-12)
    h = simulate(S, x0, exact=True, t_end=flint.fmpq(1, 7))
    assert h.exact_times[-1] == flint.fmpq(1, 7)


def _pair(scale):
    """Two agents, U = the triangle; x_1 - x_2 = -scale * (sqrt(3)/4, -1/4)."""
    U = action_set(TRI)
    S = make_system(path_graph(2), actions=U)
    s3 = U.exact_points[2][0] * 2  # sqrt(3) in U's field
    return S, [[-scale * s3 / 4, scale / 4], [0, 0]]


def test_exact_tie_on_an_irrational_bisector():
    # eta_1 = (sqrt 3/4, -1/4) is exactly on the bisector of 0 and (sqrt 3/2, -1/2): 0 is a nearest
    # action of both agents, the state is in the closed Psi and the exact run stops at t = 0
    S, x0 = _pair(flint.fmpq(1))
    r = simulate(S, x0, exact=True, t_end=math.inf)
    assert r.status == "psi" and r.n_events == 0 and r.exact_times == [0]
    # 10^-30 beyond the bisector (invisible in binary64): 0 is no longer nearest, the agents move
    S, x0 = _pair(1 + flint.fmpq(1, 10**30))
    r = simulate(S, x0, exact=True, t_end=math.inf)
    assert r.rationalised is False
    assert r.exact_times[-1] > 0 and r.status == "psi"
    tau = r.exact_times[-1]
    assert isinstance(tau, (flint.fmpq, FieldElem)) and tau < flint.fmpq(1, 10**29)


def test_transcendental_data_is_still_flagged():
    U = action_set([[0, 0], ["sin(1)", 0], [-1, 1], [-1, -1]])
    S = make_system(path_graph(2), actions=U)
    r = simulate(S, [[0, 0], [3, 1]], exact=True, t_end=math.inf)
    assert r.rationalised is True


@pytest.mark.parametrize("problem", ["formation"])
def test_exact_formation_on_algebraic_data_is_flagged(problem):
    S = make_system(path_graph(2), actions=action_set(TRI), distances=[1])
    r = simulate(S, [[0, 0], [3, 1]], exact=True, problem=problem, t_end=2.0)
    assert r.rationalised is True


def test_phi_on_number_field_queries_is_exact():
    # eta on the irrational bisector of 0 and (sqrt 3/2, -1/2), then 10^-30 beyond it: field-element
    # queries are decided exactly (they were taken for float queries with a tolerance before)
    from nnverify.geometry.nearest import phi

    U = action_set(TRI)
    s3 = U.exact_points[2][0] * 2
    q = flint.fmpq(1, 4)
    assert phi(U, [s3 * q, -q]) == (0, 2)
    eps = 1 + flint.fmpq(1, 10**30)
    assert phi(U, [s3 * q * eps, -q * eps]) == (2,)


def test_system_x0_of_field_elements_is_kept_exactly():
    U = action_set(TRI)
    s3 = U.exact_points[2][0] * 2
    S = make_system(path_graph(2), actions=U, x0=[[s3, 1], [0, 0]])
    assert S.x0_exact is not None and S.x0_exact[0][0] == s3
    r = simulate(S, exact=True, t_end=math.inf)
    assert r.rationalised is False and r.exact_states[0][0][0] == s3
