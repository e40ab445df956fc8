"""Validated formation runs (nnverify.loop.taylor, nnverify.loop.sim_validate).

The enclosures are checked against an independent 50-digit reference (mpmath odefun on the
reduced sliding ODE, written here from the paper's equations), event times against the float
run, the Lyapunov function J = 1/4 ||e||^2 of Prop. 2 on the enclosures, and the
event-driven run against the zero-order hold as h -> 0.
"""

from __future__ import annotations

import flint
import mpmath
import numpy as np
import pytest
from flint import arb
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnverify.errors import InvalidInput
from nnverify.loop import sim_validate
from nnverify.loop.simulation import simulate
from nnverify.loop.taylor import ArcField, TaylorModel, Uncertified, solve
from nnverify.study.design import StudyDesign
from nnverify.study.sample import build_sample

# paper samples (seed 0) whose validated runs are certified (all of 0..39 are; these include the
# long runs with many grazing events that box enclosures once refused); re-asserted below
CERTIFIED = (2, 3, 4, 6, 12, 17, 31)


def _sample(idx: int):
    S, x0, _meta = build_sample("paper", "formation", idx, 0, StudyDesign())
    return S, x0


def _run(idx: int, **kw):
    S, x0 = _sample(idx)
    return S, x0, simulate(S, x0, problem="formation", t_end=None, validated=True, **kw)


# -- an independent reference: the reduced sliding ODE in mpmath ------------------------------
def _mp_velocity(F: ArcField, x: list) -> list:
    """u(x) of the arc with supports F.supports, in mpmath (50 digits), from the paper's equations:
    u_i = s0 + sum lam_a (a - s0); <a - s0, sum_k b_ik (e_k v_k + 2 z_k <z_k, v_k>)> = 0."""
    m = F.m
    A = [[[mpmath.mpf(float(c.mid())) for c in a] for a in U] for U in F.A]
    d2 = [mpmath.mpf(float(v.mid())) for v in F.d2]
    unk = [(i, a) for i, s in enumerate(F.supports) for a in s[1:]]

    def vel(lam):
        u = [list(A[i][s[0]]) for i, s in enumerate(F.supports)]
        for lv, (i, a) in zip(lam, unk):
            s0 = A[i][F.supports[i][0]]
            u[i] = [u[i][c] + lv * (A[i][a][c] - s0[c]) for c in range(m)]
        return u

    def residual(lam):
        u = vel(lam)
        res = []
        for i, a in unk:
            s0 = A[i][F.supports[i][0]]
            dr = [A[i][a][c] - s0[c] for c in range(m)]
            acc = mpmath.mpf(0)
            for k, (p, q) in enumerate(F.edges):
                if i not in (p, q):
                    continue
                b = 1 if i == p else -1
                z = [x[p * m + c] - x[q * m + c] for c in range(m)]
                v = [u[p][c] - u[q][c] for c in range(m)]
                e = sum(zc * zc for zc in z) - d2[k]
                zv = sum(zc * vc for zc, vc in zip(z, v))
                acc += b * sum(dr[c] * (e * v[c] + 2 * z[c] * zv) for c in range(m))
            res.append(acc)
        return res

    nl = len(unk)
    if nl:
        r0 = residual([mpmath.mpf(0)] * nl)  # the residual is affine in lam: columns by unit steps
        cols = []
        for j in range(nl):
            ej = [mpmath.mpf(0)] * nl
            ej[j] = mpmath.mpf(1)
            rj = residual(ej)
            cols.append([rj[r] - r0[r] for r in range(nl)])
        M = mpmath.matrix([[cols[j][r] for j in range(nl)] for r in range(nl)])
        lam = list(mpmath.lu_solve(M, mpmath.matrix([-v for v in r0])))
    else:
        lam = []
    return [c for v in vel(lam) for c in v]


def _exact(v) -> mpmath.mpf:
    """The exact binary value of an exact arb (a ball's midpoint or radius) as an mpmath number."""
    man, exp = v.man_exp()
    return mpmath.mpf(int(man)) * mpmath.mpf(2) ** int(exp)


def _inside(ball, ref) -> bool:
    mid, rad = _exact(ball.mid()), _exact(ball.rad())
    return abs(mid - ref) <= rad * (1 + mpmath.mpf(2) ** -40) + mpmath.mpf(10) ** -45


@pytest.mark.slow
@pytest.mark.parametrize("idx", [3, 4])
def test_sliding_enclosures_contain_a_50_digit_reference(idx):
    _S, _x0, r = _run(idx)
    sliding = [(t, tm, F) for t, tm, F in r.validation.steps if F.nl > 0]
    assert sliding, "the sample has sliding arcs"
    rng = np.random.default_rng(idx)
    checked = 0
    prec = flint.ctx.prec
    flint.ctx.prec = 128  # evaluate the models at the replay's precision (tight balls)
    with mpmath.workdps(50):
        for _t0, tm, F in sliding[:6]:
            x0 = [_exact(cs[0].mid()) for cs in tm.coef]  # a point of the start ball
            sol = mpmath.odefun(lambda _t, y, F=F: _mp_velocity(F, y), 0, x0)
            for t in sorted(rng.uniform(0.0, tm.h, size=2)) + [tm.h]:
                ref = sol(mpmath.mpf(float(t)))
                enc = tm.at(arb(float(t)))
                assert all(_inside(b, v) for b, v in zip(enc, ref)), (idx, t)
                checked += 1
    flint.ctx.prec = prec
    assert checked >= 3


@pytest.mark.slow
@pytest.mark.parametrize("idx", CERTIFIED)
def test_event_times_are_enclosed_and_match_the_float_run(idx):
    _S, _x0, r = _run(idx)
    assert r.certified, r.message
    rep = r.validation
    float_events = [t for t, k in zip(r.times[1:], range(len(r.times) - 1))]
    # the float run's knots include integration knots: every enclosed event time is near a knot
    for tau in rep.event_times:
        lo, hi = float(tau.lower()), float(tau.upper())
        assert hi - lo < 1e-3  # long runs (sample 17: t ~ 60) widen to ~3e-4
        assert min(abs(t - 0.5 * (lo + hi)) for t in float_events) < 1e-6 + (hi - lo)
    assert rep.t_reached is not None and r.t_reached is not None
    assert abs(float(rep.t_reached.mid()) - r.t_reached) < 1e-6


def _J_rate(F: ArcField, box) -> arb:
    """dJ/dt = sum_k e_k <z_k, v_k> (J = 1/4 sum e_k^2), on the box, independently of the engine."""
    u = F.velocity(box)[0]
    m = F.m
    acc = arb(0)
    for k, (p, q) in enumerate(F.edges):
        z = [box[p * m + c] - box[q * m + c] for c in range(m)]
        v = [u[p * m + c] - u[q * m + c] for c in range(m)]
        e = sum((zc * zc for zc in z), arb(0)) - F.d2[k]
        acc += e * sum((zc * vc for zc, vc in zip(z, v)), arb(0))
    return acc


def _J_nonincreasing_on(F: ArcField, tm: TaylorModel, depth: int = 10) -> bool:
    cells = [(0.0, tm.h)]
    for _ in range(2 ** depth):
        if not cells:
            return True
        a, b = cells.pop()
        if bool(_J_rate(F, tm.on(a, b)) <= 0):
            continue
        if b - a < tm.h * 2.0 ** -depth:
            return False
        cells += [(a, 0.5 * (a + b)), (0.5 * (a + b), b)]
    return not cells


@pytest.mark.slow
@pytest.mark.parametrize("idx", CERTIFIED)
def test_lyapunov_J_nonincreasing_on_every_enclosure(idx):
    _S, _x0, r = _run(idx)
    assert r.certified, r.message
    for _t0, tm, F in r.validation.steps:
        assert _J_nonincreasing_on(F, tm), (idx, _t0)


@pytest.mark.slow
@pytest.mark.parametrize("idx", [3, 4])
def test_event_driven_agrees_with_the_sampled_loop_as_h_goes_to_0(idx):
    """Mean |e|-curve difference to the certified run over [0.05, T]; least-squares order in h."""
    S, x0, r = _run(idx)
    assert r.certified
    T = min(2.0, r.t_reached)
    ts = np.linspace(0.05, T, 40)
    ref = r.error_curve(ts)
    hs = (0.008, 0.004, 0.002, 0.001, 0.0005)
    errs = []
    for h in hs:
        s = simulate(S, x0, problem="formation", method="sampled", step=h, t_end=T)
        errs.append(float(np.mean(np.abs(s.error_curve(ts) - ref))))
    order = float(np.polyfit(np.log(hs), np.log(errs), 1)[0])
    assert errs[-1] < errs[0] / 8
    assert 0.7 < order < 1.5, (errs, order)  # zero-order hold of a sliding loop: first order


def test_solve_refuses_a_singular_interval_matrix():
    with pytest.raises(Uncertified):
        solve([[arb(0, 1), arb(1)], [arb(1), arb(1)]], [arb(1), arb(2)])
    x = solve([[arb(2), arb(1)], [arb(1), arb(3)]], [arb(3), arb(5)])
    assert x[0].contains(arb(0.8)) and x[1].contains(arb(1.4))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_interval_solve_encloses_the_exact_solution(n, seed):
    """solve() on a diagonally dominant matrix of dyadic balls contains the rational solution."""
    import flint

    rng = np.random.default_rng(seed)
    Mq = [[flint.fmpq(int(v), 64) for v in row] for row in rng.integers(-64, 65, size=(n, n))]
    for i in range(n):
        Mq[i][i] = Mq[i][i] + n * 2  # dominant: nonsingular
    bq = [flint.fmpq(int(v), 8) for v in rng.integers(-64, 65, size=n)]
    xq = flint.fmpq_mat(Mq).solve(flint.fmpq_mat([[v] for v in bq]))
    x = solve([[arb(float(v)) for v in row] for row in Mq], [arb(float(v)) for v in bq])
    for i in range(n):
        p, q = int(xq[i, 0].p), int(xq[i, 0].q)
        assert x[i].contains(arb(p) / arb(q)) or (x[i] * q).contains(arb(p))


def test_affine_taylor_model_is_exact():
    tm = TaylorModel([[arb(1), arb(2)], [arb(0), arb(-1)]], 1.0)
    v = tm.at(arb(0.25))
    assert v[0].contains(arb(1.5)) and v[1].contains(arb(-0.25)) and float(v[0].rad()) < 1e-15


def test_validated_is_formation_float_event_only():
    S, x0 = _sample(3)
    with pytest.raises(InvalidInput):
        simulate(S, x0, problem="formation", exact=True, validated=True)
    with pytest.raises(InvalidInput):
        simulate(S, x0, problem="formation", validated="yes")


def test_a_refusal_says_why(monkeypatch):
    """A run the enclosures cannot decide (here: a tiny evaluation budget) is not certified,
    and the message names the reason; the float trajectory is unchanged."""
    S, x0 = _sample(3)
    full = simulate(S, x0, problem="formation", t_end=None, validated=True)
    assert full.certified
    monkeypatch.setattr(sim_validate, "MAX_EVALS", 5)
    r = simulate(S, x0, problem="formation", t_end=None, validated=True)
    assert not r.certified
    assert "not certified: more than 5 enclosure evaluations on one arc" in r.message
    assert np.array_equal(r.times, full.times)


def test_formation_study_is_event_driven_and_certified_by_default():
    """The Monte Carlo formation study runs event-driven with the validated replay (``auto``);
    ``method="sampled"`` is still the zero-order hold."""
    from nnverify.study.montecarlo import run_montecarlo
    from nnverify.study.run import plan

    assert plan("formation", samples=2).method == "event"
    assert plan("formation", samples=2, method="sampled").method == "sampled"
    r = run_montecarlo("formation", samples=2, workers=1, bounds=False)
    assert r.method.startswith("event-driven, validated") and "2 of 2 runs certified" in r.method
    assert all(o.certified and o.status == "psi" for o in r.outcomes)
    s = run_montecarlo("formation", samples=2, workers=1, bounds=False, method="sampled", validate=0)
    assert s.method.startswith("sampled-data")


def test_report_text_counts_certified_formation_runs():
    from types import SimpleNamespace

    from nnverify.report.study import _certified_text

    t = _certified_text(SimpleNamespace(samples=10), 0)
    assert t.startswith(". Certified") and "10 of 10" in t and "other" not in t
    t = _certified_text(SimpleNamespace(samples=10), 3)
    assert "7 of 10" in t and "other 3" in t


def test_cli_montecarlo_method_option(capsys):
    """``nnverify montecarlo --method sampled`` keeps the zero-order hold; the default is event-driven."""
    import json

    from nnverify.cli.main import main

    base = ["montecarlo", "--problem", "formation", "--samples", "2", "--workers", "1", "--no-bounds", "--json",
            "--no-progress"]
    assert main(base + ["--method", "sampled", "--step", "0.02"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["studies"]["formation"]["method"].startswith("sampled-data (zero-order hold, h = 0.02")
    assert main(base) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["studies"]["formation"]["method"].startswith("event-driven, validated")
    assert main(base + ["--method", "sampled", "--step", "-1"]) == 2


# -- regressions of the refusal classes of the paper study (seed 0, run as the study runs them) --
def _study_run(idx: int):
    """The study's run of paper sample idx: to Psi, slide_step 0.5 (SampleConfig's)."""
    S, x0 = _sample(idx)
    return simulate(S, x0, problem="formation", method="event", t_end=float("inf"), slide_step=0.5, validated=True)


def _float_trace(idx: int):
    """The float event loop's raw trace of the study's run (knot kinds included)."""
    from nnverify.loop import sim_api
    from nnverify.loop.sim_events import EventOptions, run

    S, x0 = _sample(idx)
    model, _r = sim_api.build_model(S, "formation", exact=False)
    opts = EventOptions(t_end=None, max_events=10000, tie_atol=1e-12, geometry_atol=1e-9, time_atol=1e-12,
                        slide_step=0.5, slide_max_steps=200000)
    return model, run(model, [list(map(float, v)) for v in x0], opts)


def _events_agree(idx: int, r) -> None:
    """The replay's enclosed event times are the float run's event knots, one to one."""
    _model, tr = _float_trace(idx)
    knots = [float(t) for t, k in zip(tr.times, tr.kinds) if k in ("event", "psi")]
    assert np.array_equal(np.asarray(tr.times, dtype=float), r.times)  # the same float run
    taus = r.validation.event_times
    assert len(taus) == len(knots)
    for tau, t in zip(taus, knots):
        lo, hi = float(tau.lower()), float(tau.upper())
        assert abs(t - 0.5 * (lo + hi)) < 1e-6 + (hi - lo), (t, lo, hi)


@pytest.mark.parametrize("idx, why", [
    (207, "a left action came back within one float step (support not among the certified ties)"),
    (27, "the same, support class"),
    (26, "the same, seen as an unused tied action entering"),
    (24, "the sliding event's root is approached from beyond: own actions dropped from the ties"),
    (743, "a mode left too late (Psi reached before the trace's last mode)"),
])
def test_float_trace_that_once_disagreed_with_the_enclosures_is_certified(idx, why):
    r = _study_run(idx)
    assert r.certified, (why, r.message)
    _events_agree(idx, r)
    assert r.validation.rem_atol == sim_validate.REM_ATOL  # the first attempt certifies


@pytest.mark.parametrize("idx, reason", [
    (738, "is not certifiably positive at the start of an arc"),
    pytest.param(281, "no certified crossing", marks=pytest.mark.slow),
])
def test_refusal_by_width_is_certified_by_a_tighter_remainder_target(monkeypatch, idx, reason):
    """Box widths amplified at slow crossings: the default target refuses, a tighter one certifies."""
    r = _study_run(idx)
    assert r.certified, r.message
    assert r.validation.rem_atol < sim_validate.REM_ATOL
    _events_agree(idx, r)
    monkeypatch.setattr(sim_validate, "RETRY_REM_ATOLS", ())
    r0 = _study_run(idx)
    assert not r0.certified and reason in r0.message
    assert np.array_equal(r0.times, r.times)  # the float run does not depend on the replay


def test_simultaneous_weight_exits_stay_uncertified():
    """Sample 837: three sliding weights reach 0 together (float run too); undecidable in balls."""
    r = _study_run(837)
    assert not r.certified
    assert "the enclosure cannot separate the events" in r.message


def test_float_gap_rates_are_the_derivative_along_the_sliding_flow():
    """sim_slide._Arc.gap_rates (the first-order leaving test of the float run) is d/dt of the gap
    functions along x' = u(x): central differences of events() along the flow agree."""
    from nnverify.loop import sim_slide

    model, tr = _float_trace(207)
    checked = 0
    for k, md in enumerate(tr.modes):
        if not md.sliding_agents or tr.kinds[k] != "event":
            continue
        arc = sim_slide._Arc(model, md)
        x = np.array(tr.states[k], dtype=float).reshape(-1)
        _f, keys = arc.events(x)
        rates = arc.gap_rates(x, keys)
        v = arc.velocity(x)
        dt = 1e-6
        fd = (arc.events(x + dt * v)[0] - arc.events(x - dt * v)[0]) / (2 * dt)
        g = [j for j, key in enumerate(keys) if key[0] == "g"]
        assert np.allclose(rates[g], fd[g], rtol=1e-4, atol=1e-6), k
        checked += 1
    assert checked >= 3
