"""Sampled-data (zero-order-hold) bounds: checked against sampled simulations over h in [1e-3, 0.5],
closed-form constants, the h -> 0 limit and bad input."""

from __future__ import annotations

from pathlib import Path

import flint
import numpy as np
import pytest

import nnverify
from nnverify.bounds.consensus import consensus_bounds
from nnverify.bounds.formation import formation_bounds
from nnverify.bounds.sampled import (
    action_norm_bounds,
    consensus_sampled_bound,
    lambda_max_upper,
    ultimate_bound_sq,
)
from nnverify.errors import InvalidInput
from nnverify.loop.graphs import complete_graph, cycle_graph, laplacian, path_graph
from nnverify.loop.system import load_system, make_system

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PERIODS = (1e-3, 5e-3, 0.02, 0.1, 0.25, 0.5)


def _tail_max(res, frac: float = 0.5) -> float:
    e = res.error_curve(res.times)
    return float(np.max(e[int(len(e) * frac):]))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper7_system", "cycle4_system", "k3"])
def test_consensus_sampled_bound_holds_on_sampled_runs(name):
    S = load_system(EXAMPLES / f"{name}.json")
    rep = consensus_bounds(S)
    rng = np.random.default_rng(3)
    scale = 1.5 * rep.corrected_bound
    for h in PERIODS:
        sd = consensus_sampled_bound(S, h, continuous_upper_sq=rep.result.upper_sq_exact)
        assert sd.upper is not None and sd.upper >= rep.worst_case["upper"] * (1 - 1e-12)
        for _ in range(3):
            x0 = rng.uniform(-scale, scale, (S.n_agents, S.dimension))
            res = nnverify.simulate(S, x0, method="sampled", step=h, t_end=min(80.0, 40000 * h))
            if sd.method == "finite-time-psi":
                # the proof: finitely many moving steps, then a point of the closed Psi
                assert res.reached_psi
                assert res.final_error <= sd.upper * (1 + 1e-9)
            assert _tail_max(res) <= sd.upper * (1 + 1e-9)


def test_consensus_bound_tends_to_continuous_and_grows_with_h():
    S = load_system(EXAMPLES / "paper7_system.json")
    rep = consensus_bounds(S, period=0.02)
    sd = rep.as_json()["sampled_data"]
    assert sd["period"] == 0.02 and sd["method"] == "finite-time-psi"
    assert sd["upper"] == rep.worst_case["upper"]  # target: <= 2x the continuous bound at h = 0.02
    tiny = consensus_sampled_bound(S, 1e-9)
    assert tiny.upper == tiny.continuous_upper
    ups = [consensus_sampled_bound(S, h).details["ultimate_upper"] for h in (0.01, 0.1, 1.0, 10.0)]
    assert ups == sorted(ups)


def test_lambda_max_upper_closed_forms():
    # lambda_max(K_n) = n, of the cycle C_4 = 4, of P_2 = 2
    for G, lam in ((complete_graph(5), 5), (cycle_graph(4), 4), (path_graph(2), 2)):
        Lam = lambda_max_upper(np.asarray(laplacian(G)))
        assert lam <= Lam and float(Lam) <= lam * (1 + 1e-6) + 1e-9


def test_action_norms_and_ultimate_formula():
    U = nnverify.action_set([[0, 0], [1, 0], [-2, 0], [0, "1/2"], [0, -1]])
    a, W = action_norm_bounds(U)
    assert (a, W) == (flint.fmpq(1, 4), flint.fmpq(4))
    q = flint.fmpq
    # C = (1 + 1)/2 + h Lam (2 + 2) / 2 = 1 + 2 h Lam; k = 4 rho / a^2 = 4
    val = ultimate_bound_sq(q(1, 10), q(2), q(1, 2), [q(1), q(1)], [q(1), q(1)], [q(2), q(2)])
    C = 1 + 2 * q(1, 10) * 2
    assert val == C * C * 4 / q(1, 2) + 2 * q(1, 10) * C


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper4_formation", "triangle_formation"])
def test_formation_sampled_bound_holds_on_sampled_runs(name):
    S = load_system(EXAMPLES / f"{name}.json")
    for h in PERIODS:
        rep = formation_bounds(S, effort="fast", period=h)
        sd = rep.as_json()["sampled_data"]
        assert sd["period"] == h
        res = nnverify.simulate(S, problem="formation", method="sampled", step=h, t_end=min(60.0, 20000 * h))
        if sd["upper"] is None:
            assert sd["reason"]
            continue
        # proven: ||e(t)|| <= r throughout, then a stop in the closed Psi
        assert res.max_error <= rep.initial_error * (1 + 1e-9)
        assert res.reached_psi
        assert res.final_error <= sd["upper"] * (1 + 1e-9)
    small = formation_bounds(S, effort="fast", period=0.02).as_json()["sampled_data"]
    assert small["upper"] is not None and small["upper"] <= 2 * small["continuous_upper"]


@pytest.mark.parametrize("h", [0, -1.0, float("nan"), float("inf"), "0.1", True])
def test_bad_period(h):
    S = make_system(path_graph(2), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    with pytest.raises(InvalidInput):
        consensus_sampled_bound(S, h)


def test_action_gain_closed_forms():
    from nnverify.bounds.sampled import action_gain

    L = np.asarray(laplacian(path_graph(2)))
    cross = nnverify.action_set([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    half = nnverify.action_set([[0, 0], ["1/2", 0], ["-1/2", 0], [0, "1/2"], [0, "-1/2"]])
    assert action_gain(L, [cross, cross]) == 2  # = lambda_max(P_2): opposite unit actions
    # (1 + 1/2)^2 / (1 + 1/4) = 9/5 < 2: the finite action sets cannot excite lambda_max fully
    assert action_gain(L, [cross, half]) == flint.fmpq(9, 5)
    hexagon = nnverify.action_set([[0, 0], [1, 0], ["1/2", "sqrt(3)/2"], [-1, 0]])
    assert action_gain(L, [hexagon, hexagon]) is None  # algebraic: Lambda is used instead
