"""Tests of nnverify.design and ``nnverify design``: the proven lower bound against the regular
designs, exact re-verification of every returned set, never worse than the known designs, kept
actions and symmetry, per-agent budgets that pass ``bound`` below the target, Pareto curves."""

from __future__ import annotations

import itertools
import json
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import nnverify as nv
from nnverify.cli.main import main
from nnverify.design import (
    design_action_set,
    design_budgets,
    improvement_section,
    lower_bound_ratio,
    pareto_budget,
    pareto_ratio,
    plot_pareto,
    ratio_table,
)
from nnverify.design.known import cross_polytope, polygon, simplex, snap_rows
from nnverify.design.optimize import float_ratio
from nnverify.errors import InvalidInput

REPO = Path(__file__).resolve().parents[1]
EX = REPO / "examples"
FAST = {"starts": 2, "iterations": 60}


def exact_ratio_sq(rows):
    """delta^2 / margin^2 of {0} + rows with the exact engines (independent of the design code)."""
    m = len(rows[0])
    U = nv.action_set([[0] * m] + [[str(c) for c in r] for r in rows])
    a1 = nv.check_a1(U)
    nv.verify_a1(U, a1, raise_on_failure=True)
    d = nv.delta(U, exact=True)
    nv.verify_delta_certificate(U, d.certificate)
    return sp.sympify(d.value_sq_exact) / a1.margin_exact**2


def recheck(result):
    """Re-verify a DesignResult from its printed actions only; returns the exact ratio^2."""
    U = nv.action_set(result.actions)
    a1 = nv.check_a1(U)
    assert nv.verify_a1(U, a1)
    d = nv.delta(U, exact=True)
    nv.verify_delta_certificate(U, d.certificate)
    assert sp.simplify(d.exact - result.delta_exact) == 0
    assert sp.simplify(a1.margin_exact - result.margin_exact) == 0
    return sp.radsimp(sp.sympify(d.value_sq_exact) / a1.margin_exact**2)


# --- the lower bound ---------------------------------------------------------------------------
@pytest.mark.parametrize("p", [3, 4, 6, 8])
def test_lower_bound_is_attained_by_the_regular_polygon(p):
    rows, _ = polygon(p, 1)
    lb = lower_bound_ratio(2, p)
    assert sp.simplify(exact_ratio_sq(rows) - lb.exact**2) == 0
    assert lb.method == "arc-length"


@pytest.mark.parametrize("m", [3, pytest.param(4, marks=pytest.mark.slow)])
def test_lower_bound_is_attained_by_the_simplex(m):
    rows, _ = simplex(m, 1)
    lb = lower_bound_ratio(m, m + 1)
    assert lb.exact == sp.Rational(m * m, 2) and lb.method == "simplex"
    assert sp.simplify(exact_ratio_sq(rows) - lb.exact**2) == 0


@pytest.mark.parametrize("m", [2, 3, 4, 5])
def test_cross_polytope_ratio_is_m_over_2_and_above_the_bound(m):
    rows, _ = cross_polytope(m, 1)
    assert exact_ratio_sq(rows) == sp.Rational(m * m, 4)
    assert lower_bound_ratio(m, 2 * m).value <= m / 2


def test_cap_area_root_matches_closed_form_in_4d():
    """m = 4: sigma(alpha) = (alpha - sin alpha cos alpha) / pi; the root must agree."""
    from scipy.optimize import brentq

    import flint

    for p in (6, 8, 12, 24):
        a = brentq(lambda x, p=p: (x - math.sin(x) * math.cos(x)) / math.pi - 1 / p, 1e-9, math.pi / 2)
        c = lower_bound_ratio(4, p).cos_alpha
        assert abs(c - math.cos(a)) <= 1e-11 * math.cos(a)  # the root, to float accuracy
        # and a valid bound, checked in ball arithmetic with the closed form: arccos(c) <= alpha*,
        # i.e. sigma(arccos c) <= 1/p (the ball must not lie above 1/p)
        with flint.ctx.workprec(200):
            x = flint.arb(c).acos()
            sigma = (x - x.sin() * x.cos()) / flint.arb.pi()
            assert not bool(sigma > flint.arb(1) / p)


def test_lower_bound_closed_forms_and_monotone():
    assert lower_bound_ratio(3, 6).exact == sp.Rational(9, 8)  # cap area: cos alpha <= 1 - 2/p
    for m in (2, 3, 4):
        vals = [lower_bound_ratio(m, p).value for p in range(m + 1, m + 12)]
        assert all(a >= b for a, b in itertools.pairwise(vals))
        assert all(v > 0.5 for v in vals)  # 1 / (2 cos^2 alpha) > 1/2


@settings(max_examples=40)
@given(st.lists(st.floats(0, 2 * math.pi, allow_nan=False), min_size=3, max_size=9, unique=True))
def test_equal_norm_identity_and_bound_in_2d(angles):
    """delta / margin = 1 / (2 cos^2 alpha), alpha = half the largest angular gap, >= the bound."""
    a = np.sort(np.mod(angles, 2 * math.pi))
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * math.pi]]))
    if gaps.max() >= math.pi * (1 - 1e-6) or gaps.min() < 1e-6:
        return  # (A1) fails or near-duplicate directions
    P = np.c_[np.cos(a), np.sin(a)]
    U = nv.action_set(np.vstack([[0, 0], P]))
    r = nv.delta(U).value / nv.check_a1(U, exact=False).margin
    alpha = gaps.max() / 2
    assert r == pytest.approx(1 / (2 * math.cos(alpha) ** 2), rel=1e-7)
    assert r >= lower_bound_ratio(2, len(a)).value * (1 - 1e-9)


@settings(max_examples=25)
@given(st.integers(3, 4).flatmap(lambda m: st.tuples(st.just(m), st.integers(m + 1, 2 * m + 3),
                                                        st.integers(0, 2**31 - 1))))
def test_random_equal_norm_sets_respect_the_bound(args):
    m, p, seed = args
    W = np.random.default_rng(seed).normal(size=(p, m))
    r = float_ratio(W / np.linalg.norm(W, axis=1)[:, None])
    if math.isfinite(r):
        assert r >= lower_bound_ratio(m, p).value * (1 - 1e-9)


def test_snap_rows_is_exactly_on_the_sphere():
    V = np.random.default_rng(1).normal(size=(5, 4))
    for row in snap_rows(V, Fraction(3, 2), 1000):
        assert sum(c * c for c in row) == Fraction(9, 4)


# --- single sets -------------------------------------------------------------------------------
@pytest.mark.parametrize("p", [3, 4, 5, 6, 7, 8, 10])
def test_2d_designs_are_regular_and_certified(p):
    r = design_action_set(2, p, **FAST)
    assert r.certified and len(r.actions) == p + 1
    rsq = recheck(r)
    reg = 1 / (2 * sp.cos(sp.pi / p) ** 2)
    assert float(sp.sqrt(rsq)) <= float(reg) * (1 + 1e-9)  # never worse than the regular polygon
    assert r.ratio >= r.lower_bound.value
    assert r.optimal == (p in (3, 4, 6, 8))
    if r.optimal:
        assert sp.simplify(rsq - reg**2) == 0


@pytest.mark.parametrize("m,p", [(3, 4), (3, 5), (3, 6), (3, 7), (3, 8), (4, 8), (4, 9)])
def test_higher_dimensional_designs_never_worse_than_known(m, p):
    r = design_action_set(m, p, **FAST)
    rsq = recheck(r)
    known = sp.Rational(m * m, 2) if p == m + 1 else sp.Rational(m, 2) if p >= 2 * m else sp.Rational(m * m, 2)
    assert sp.sqrt(rsq) <= known
    assert r.ratio >= r.lower_bound.value
    if p == m + 1:
        assert r.optimal and r.source == "simplex"
    norms = {sum(float(sp.sympify(c)) ** 2 for c in a) for a in r.actions[1:]}
    assert max(norms) == pytest.approx(1.0) and min(norms) == pytest.approx(1.0)


@pytest.mark.slow
def test_4d_simplex_is_optimal():
    r = design_action_set(4, 5, **FAST)
    assert r.optimal and r.ratio_exact == 8


def test_max_norm_scales_delta_and_margin_not_the_ratio():
    a, b = design_action_set(2, 6, **FAST), design_action_set(2, 6, max_norm="5/2", **FAST)
    assert sp.simplify(b.delta_exact - sp.Rational(5, 2) * a.delta_exact) == 0
    assert sp.simplify(b.ratio_exact - a.ratio_exact) == 0


def test_cli_max_norm_is_an_exact_decimal(capsys):
    assert main(["design", "--dimension", "2", "--cardinality", "4", "--max-norm", "2.5", "--json",
                 "--starts", "0", "--iterations", "5"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["max_norm"] == "5/2" and sp.sympify(d["margin_exact"]) == sp.Rational(5, 2) / sp.sqrt(2)


def test_unreachable_budget_is_undecided_exit_3(capsys, monkeypatch):
    from nnverify.design import budget

    # an engine whose certified upper end never gets below the target
    monkeypatch.setattr(budget, "upper_end", lambda S, problem, initial_error=None, period=None: (1e9, nv.consensus_bounds(S)))
    code = main(["design", "--system", str(EX / "k3.json"), "--target-error", "0.5", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 3 and d["certified"] is False and "no scaling" in d["reason"]


def test_kept_actions_are_kept(tmp_path):
    f = tmp_path / "hw.json"
    f.write_text(json.dumps({"actions": [[0, 0], [1, 0], ["3/5", "4/5"]]}))
    r = design_action_set(2, 5, include=str(f), **FAST)
    got = {tuple(sp.sympify(c) for c in a) for a in r.actions}
    assert {(1, 0), (sp.Rational(3, 5), sp.Rational(4, 5))} <= got and r.kept == 2
    recheck(r)
    assert r.lower_bound is not None and r.ratio >= r.lower_bound.value


def test_kept_arcs_bound_is_met_by_the_example():
    """Kept (1,0), (0,1): the free four split the 270 degree arc, max sub-arc 3 pi / 8."""
    r = design_action_set(2, 6, include=str(EX / "thrusters_kept.json"), **FAST)
    assert r.lower_bound.method == "kept-arcs"
    assert r.lower_bound.value == pytest.approx(1 / (2 * math.cos(3 * math.pi / 16) ** 2), rel=1e-11)
    assert r.lower_bound.value <= r.ratio <= r.lower_bound.value * (1 + 1e-9)


@settings(max_examples=30)
@given(st.lists(st.floats(0, 2 * math.pi), min_size=1, max_size=3, unique=True),
       st.lists(st.floats(0, 2 * math.pi), min_size=1, max_size=5, unique=True))
def test_kept_arcs_bound_holds_for_any_completion(kept, free):
    """Any completion of the kept directions has delta / margin >= the kept-arcs bound."""
    from nnverify.design.lower import lower_bound_kept_2d

    K = np.c_[np.cos(kept), np.sin(kept)]
    F = np.c_[np.cos(free), np.sin(free)]
    P = np.vstack([K, F])
    if len(np.unique(np.round(P, 9), axis=0)) < len(P):
        return
    lb = lower_bound_kept_2d(K, len(P))
    r = float_ratio(P)
    if lb is not None and math.isfinite(r):
        assert r >= lb.value * (1 - 1e-9)


def test_kept_actions_of_another_norm_have_no_bound(tmp_path):
    f = tmp_path / "hw.json"
    f.write_text(json.dumps({"actions": [[0, 0], ["1/2", 0]]}))
    r = design_action_set(2, 4, include=str(f), max_norm=1, **FAST)
    assert r.lower_bound is None and not r.optimal
    recheck(r)


@pytest.mark.parametrize("m,p", [(2, 6), (3, 6), (3, 8)])
def test_symmetric_designs_are_symmetric(m, p):
    r = design_action_set(m, p, symmetric=True, **FAST)
    pts = {tuple(sp.sympify(c) for c in a) for a in r.actions}
    assert all(tuple(-c for c in a) in pts for a in pts)
    recheck(r)


def test_deterministic_for_a_seed():
    a = design_action_set(3, 7, seed=3, **FAST)
    b = design_action_set(3, 7, seed=3, **FAST)
    assert a.actions == b.actions


BAD = [
    ({"dimension": 0, "cardinality": 2}, "dimension"),
    ({"dimension": 2, "cardinality": 2}, "cardinality"),
    ({"dimension": 2, "cardinality": 4, "max_norm": -1}, "max-norm"),
    ({"dimension": 2, "cardinality": 4, "max_norm": "sqrt(2)"}, "max-norm"),
    ({"dimension": 2, "cardinality": 5, "symmetric": True}, "even"),
    ({"dimension": 1, "cardinality": 3}, "dimension 1"),
    ({"dimension": 2, "cardinality": 4, "include": [[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1], [1, 1]]}, "exceed"),
    ({"dimension": 2, "cardinality": 4, "include": [[0, 0], [2, 0]], "max_norm": 1}, "norm"),
    ({"dimension": 3, "cardinality": 4, "include": [[0, 0], [1, 0]]}, "dimension"),
    ({"dimension": 2, "cardinality": 4, "starts": -1}, "starts"),
]


@pytest.mark.parametrize("kwargs,word", BAD)
def test_bad_input(kwargs, word):
    m, p = kwargs.pop("dimension"), kwargs.pop("cardinality")
    with pytest.raises(InvalidInput, match=word):
        design_action_set(m, p, **kwargs)


# --- the command -------------------------------------------------------------------------------
def test_cli_single_json(capsys):
    code = main(["design", "--dimension", "2", "--cardinality", "4", "--json", "--starts", "1",
                 "--iterations", "20"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0
    for k in ("actions", "delta", "margin", "ratio", "certified", "lower_bound", "optimal"):
        assert k in d
    assert d["certified"] and d["optimal"] and d["ratio"] == pytest.approx(1.0)


@pytest.mark.parametrize("argv", [["design"], ["design", "--dimension", "2"],
                                  ["design", "--dimension", "2", "--cardinality", "1"],
                                  ["design", "--system", "nope.json", "--target-error", "1"],
                                  ["design", "--system", str(EX / "k3.json")]])
def test_cli_bad_input_exit_2(argv, capsys):
    assert main(argv) == 2
    assert "Traceback" not in capsys.readouterr().err


# --- budgets -----------------------------------------------------------------------------------
def test_consensus_budget_passes_bound_below_target(tmp_path, capsys):
    code = main(["design", "--system", str(EX / "k3.json"), "--target-error", "0.5", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["holds"] and d["certified_upper"] <= 0.5
    f = tmp_path / "designed.json"
    f.write_text(json.dumps(d["system"]))
    assert main(["bound", str(f), "--json"]) in (0, 1)
    b = json.loads(capsys.readouterr().out)
    assert b["worst_case"]["upper"] <= 0.5
    # the convex start is the corrected-bound optimum: sqrt(sum delta_i^2 / lambda2) = eps
    lam = nv.lambda2(nv.load_system(str(EX / "k3.json")).graph)
    assert math.sqrt(sum(x * x for x in d["convex_start"]) / lam) == pytest.approx(0.5, rel=1e-6)


def test_sampled_data_budget_passes_bound_period_below_target(tmp_path, capsys):
    """--period h: the designed system's sampled-data bound (bound --period h) is below the target."""
    h = 0.02
    code = main(["design", "--system", str(EX / "k3.json"), "--target-error", "0.5", "--period", str(h), "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["holds"] and d["certified_upper"] <= 0.5
    f = tmp_path / "designed.json"
    f.write_text(json.dumps(d["system"]))
    assert main(["bound", str(f), "--period", str(h), "--json"]) in (0, 1)
    b = json.loads(capsys.readouterr().out)
    assert b["sampled_data"]["period"] == h and b["sampled_data"]["upper"] <= 0.5
    with pytest.raises(InvalidInput):
        design_budgets(nv.load_system(str(EX / "k3.json")), 0.5, period=-1.0)


def test_budget_uses_the_engine_slack(tmp_path):
    S = nv.load_system(str(EX / "k3.json"))
    r = design_budgets(S, 0.3)
    assert r.certified_upper <= 0.3
    assert all(Fraction(str(s)) > 0 for s in r.scales)
    assert min(r.delta_i) >= max(r.convex_start) * (1 - 1e-6)  # never finer than the convex start
    f = tmp_path / "s.json"
    f.write_text(json.dumps(r.system_json))
    assert nv.consensus_bounds(nv.load_system(str(f))).worst_case["upper"] <= 0.3


@pytest.mark.slow
def test_formation_budget_passes_bound_below_target(tmp_path, capsys):
    code = main(["design", "--system", str(EX / "triangle_formation.json"), "--problem", "formation",
                 "--target-error", "0.05", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["certified_upper"] <= 0.05
    f = tmp_path / "designed.json"
    f.write_text(json.dumps(d["system"]))
    main(["bound", str(f), "--problem", "formation", "--json"])
    assert json.loads(capsys.readouterr().out)["worst_case"]["upper"] <= 0.05


def test_weighted_convex_start_is_the_kkt_point():
    """Closed forms against a direct convex solve (scipy SLSQP) of both weighted costs."""
    from scipy.optimize import minimize

    from nnverify.design.budget import convex_start

    w, eps, lam = np.array([1.0, 2.0, 5.0, 0.5]), 0.3, 1.7
    cons = {"type": "ineq", "fun": lambda d: eps**2 * lam - np.sum(d * d)}
    for cost, f in (("sum", lambda d: np.sum(w / d)), ("max", lambda d: np.max(w / d))):
        d = convex_start(eps, lam, w, cost)
        assert math.sqrt(np.sum(d * d) / lam) == pytest.approx(eps)
        num = minimize(f, np.full(4, 0.1), constraints=[cons], method="SLSQP", bounds=[(1e-6, None)] * 4)
        assert f(d) <= num.fun * (1 + 1e-4)


def test_weighted_budget_gives_cheap_agents_finer_actions(capsys):
    code = main(["design", "--system", str(EX / "k3.json"), "--target-error", "0.5", "--weights", "1,1,8",
                 "--json"])
    d = json.loads(capsys.readouterr().out)
    assert code == 0 and d["certified_upper"] <= 0.5
    assert d["delta_i"][2] == pytest.approx(2 * d["delta_i"][0], rel=1e-5)  # w^(1/3) = 2


def test_budget_bad_input():
    S = nv.load_system(str(EX / "k3.json"))
    for kw in ({"target_error": 0}, {"target_error": float("nan")}, {"target_error": 1, "cost": "avg"},
               {"target_error": 1, "problem": "flocking"}):
        with pytest.raises(InvalidInput):
            design_budgets(S, **kw)


# --- trade-off curves --------------------------------------------------------------------------
def test_pareto_ratio_figure_and_table(tmp_path):
    c = pareto_ratio(2, max_p=8, starts=1, iterations=20)
    assert [r["p"] for r in c.rows] == list(range(3, 9))
    ratios = [r["ratio"] for r in c.rows]
    assert all(a > b for a, b in itertools.pairwise(ratios))
    assert all(r["ratio"] >= r["lower_bound"] for r in c.rows)
    plot_pareto(c, path=tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 1000
    assert ratio_table(c).count("\n") == len(c.rows) + 1


def test_pareto_budget_frontier(tmp_path):
    S = nv.load_system(str(EX / "k3.json"))
    c = pareto_budget(S, factors=(0.5, 1.0))
    assert all(r["certified_upper"] <= r["target"] for r in c.rows)
    assert c.rows[0]["cost_sum"] > c.rows[1]["cost_sum"]  # a smaller error costs finer actions
    plot_pareto(c, path=tmp_path / "b.png")


def test_improvement_section(tmp_path):
    S = nv.load_system(str(EX / "triangle_formation.json"))
    text = improvement_section(S, starts=1, iterations=20, figure=tmp_path / "imp.png", max_p=5)
    assert text.startswith("## How to improve this design")
    assert "already as good" in text  # the paper's triangle is the regular 3-gon
    assert (tmp_path / "imp.png").exists()


@pytest.mark.slow
@pytest.mark.parametrize("p,alpha_deg", [(7, 51.0265), (9, 45.8788)])
def test_search_reaches_the_best_known_3d_coverings(p, alpha_deg):
    """Best known coverings of S^2 by p caps (angular radius alpha): the default search gets
    within 0.05 % of 1 / (2 cos^2 alpha), and never below the proven bound."""
    r = design_action_set(3, p)
    best = 1 / (2 * math.cos(math.radians(alpha_deg)) ** 2)
    assert r.ratio <= best * 1.0005
    assert r.ratio >= r.lower_bound.value
