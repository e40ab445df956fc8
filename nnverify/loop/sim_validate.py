"""Validated replay of an event-driven formation run (private; see nnverify.loop.taylor).

The float event loop proposes the sequence of supports; this module re-derives the trajectory
in ball arithmetic (PREC = 128 bits) and certifies it: on every arc the state is enclosed
(affine arcs exactly, sliding arcs by validated Taylor steps aimed at the float run's event
time), every event function (sliding weights, gaps g_{i,c} to not-yet-tied actions) is a
Taylor model in t on each step (nnverify.loop.taylor_events) and certified positive up to the
event, the event time is a ball from interval Newton on exactly one function with a certified
sign change, and at every event the next supports are checked to be a consistent (Krasovskii)
velocity on the enclosure of the event state: support weights > 0, actions tied but unused
strictly leaving (first nonzero Taylor coefficient of the gap > 0).  Anything that cannot be
decided raises :class:`Uncertified` with the reason; the run is then not certified.

Known limitation: the state is carried as a box (no Lohner / affine correlation).  Widths grow
little along the Taylor steps but by the factor |u| |grad g| / |g'| at each event (a slow,
grazing crossing turns the state width into a wider event-time ball and back into state width).
The widths start at the sliding steps' absolute remainder target; a run refused with the default
target (1e-15) is replayed from the start with tighter ones (TAYLOR_RETRY_REM_ATOLS, down to
1e-30, inside the 128-bit working precision), which leaves 5-15 more orders of magnitude for
the amplification and certifies long runs with many slow crossings (at 1.5-3x the steps, paid
only by those runs).  What stays refused on the paper's 1000 runs is, apart from one, sliding
weights of different agents reaching 0 together (the float run sees the same): simultaneous
events that no enclosure can order.  Refused runs are never reported as certified.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import flint

from nnverify.tolerances import (FIRST_STEP_FLOOR, TAYLOR_GIVE_UP_STEP, TAYLOR_MIN_STEP, TAYLOR_REM_ATOL,
                                 TAYLOR_RETRY_REM_ATOLS)
from nnverify.loop.taylor import ArcField, TaylorModel, Uncertified, arb
from nnverify.loop.taylor_events import EventModel, first_event

ORDER = 10  # Taylor order of the sliding steps
#: working precision (bits) of the replay: the box enclosures widen at every grazing event by
#: |u| |grad g| / |g'|; starting 75 bits below the float run leaves room for long runs
PREC = 128
#: length cap of arb_series inside the replay (python-flint truncates every series at ctx.cap,
#: default 10; the steps need orders 0..ORDER+1 of the event functions)
SERIES_CAP = 32
#: longest first step of a sliding arc (the remainder control shrinks it)
SLIDE_FIRST_STEP = 1.0
MAX_EVALS = 4000  # enclosure evaluations per arc (a count budget, not a time limit)
#: target width of the Taylor remainder per sliding step: absolute + relative to the state's width
REM_ATOL, REM_RTOL = TAYLOR_REM_ATOL, 0.3
#: a refused run is replayed again with these absolute remainder targets (tighter first steps:
#: the box widths, which every slow crossing amplifies, start 5, 10, 15 orders lower; costs
#: 1.5-3x the steps, so only runs the default target cannot certify pay for it)
RETRY_REM_ATOLS = TAYLOR_RETRY_REM_ATOLS


@dataclass
class Replay:
    """Outcome: certified or not (with the reason), event-time balls, per-step models."""

    certified: bool = False
    reason: str = ""
    event_times: list[Any] = field(default_factory=list)
    steps: list[tuple[float, TaylorModel, ArcField]] = field(default_factory=list)  # (t0, model, field)
    t_reached: Any = None
    #: the absolute remainder target of the sliding steps of this (the last) attempt
    rem_atol: float = 0.0


def _pos(v) -> bool:
    return bool(v > 0)


def _field(model, supports, watch):
    return ArcField(model.n, model.m, model.edges, model.actions, model.d2, supports, watch)


def _mode_check(model, x, supports, tied, order):
    """Certify that ``supports`` is consistent at the ball x with tie sets ``tied``.

    Support weights > 0; every tied, unused action c is left: its gap's first nonzero Taylor
    coefficient (order 1, or order 2 for the action whose weight just reached 0, whose gap rate
    is 0 there by continuity of u) is > 0.  Returns the arc's field and its fresh gaps {j: order}.
    """
    for i, s in enumerate(supports):
        if not set(s) <= set(tied[i]):
            raise Uncertified(f"agent {i}: support {s} is not among the certified ties {tied[i]}")
    frozen = [_frozen(model, supports, i) for i in range(model.n)]
    watch = [[c for c in range(len(model.actions[i]))
              if c not in supports[i] and not (frozen[i] and c in tied[i])] for i in range(model.n)]
    F = _field(model, supports, watch)
    vals = F.events(x)[0]
    if not all(_pos(v) for v in vals[: F.n_weights]):
        raise Uncertified("a sliding weight is not certifiably positive at an event state")
    nw = F.n_weights
    fresh = {}
    coeffs: dict = {}  # order -> every event function's coefficient at x (shared by the tied gaps)
    for g, (i, c, _d, _s) in enumerate(F.gaps):
        if c in tied[i]:
            fresh[nw + g] = _leaving_order(F, x, nw + g, order.get((i, c), 1), coeffs)
    F.frozen = [tuple(c for c in tied[i] if c not in supports[i]) if frozen[i] else () for i in range(model.n)]
    return F, fresh


def _frozen(model, supports, i: int) -> bool:
    """eta_i is constant on the arc: agent i and its neighbours use one and the same action
    (v_k = 0 exactly on every incident edge), so agent i's ties persist unchanged."""
    for p, q in model.edges:
        if i in (p, q):
            if len(supports[p]) > 1 or len(supports[q]) > 1:
                return False
            if list(model.actions[p][supports[p][0]]) != list(model.actions[q][supports[q][0]]):
                return False
    return True


def _leaving_order(F, x, j: int, first: int, coeffs: dict) -> int:
    """The order of the first nonzero Taylor coefficient of the tied gap j at x (it must be > 0).

    Coefficients below ``first`` vanish structurally; a coefficient enclosed by exactly {0}
    vanishes for every point of the ball (e.g. eta_i does not move to first order).
    """
    for o in range(first, 5):
        if o not in coeffs:
            coeffs[o] = F.event_coeff(x, o)
        c = coeffs[o][j]
        if c.is_zero() and c.is_exact():
            continue
        if _pos(c):
            return o
        break
    i, a = F.gaps[j - F.n_weights][:2]
    raise Uncertified(f"agent {i}: the tied, unused action {a} is not certifiably left at an event state "
                      f"(order-{o} coefficient {c.str(3)}, weight exit: {first == 2})")


def _initial_ties(model, x):
    ties = []
    for i in range(model.n):
        eta = _eta(model, x, i)
        g = [dot_(a, a) - 2 * dot_(a, eta) for a in ([arb(float(c)) for c in a_] for a_ in model.actions[i])]
        best = min(range(len(g)), key=lambda a: float(g[a].mid()))
        tie = [a for a in range(len(g)) if not _pos(g[a] - g[best])]
        if len(tie) > 1:
            raise Uncertified(f"agent {i}: a tie at the initial state cannot be decided in ball arithmetic")
        ties.append(tuple(tie))
    return ties


def dot_(a, b):
    acc = a[0] * b[0]
    for p, q in zip(a[1:], b[1:]):
        acc = acc + p * q
    return acc


def _eta(model, x, i):
    m = model.m
    out = [arb(0)] * m
    for k, (p, q) in enumerate(model.edges):
        if i not in (p, q):
            continue
        z = [x[p * m + c] - x[q * m + c] for c in range(m)]
        e = dot_(z, z) - arb(float(model.d2[k]))
        s = -1 if i == p else 1
        out = [out[c] + s * e * z[c] for c in range(m)]
    return out


class _Budget:
    def __init__(self) -> None:
        self.left = MAX_EVALS

    def take(self) -> None:
        self.left -= 1
        if self.left < 0:
            raise Uncertified(f"more than {MAX_EVALS} enclosure evaluations on one arc")


def _sliding_step(F, x, hs: float, t: float, rem_atol: float):
    """A validated Taylor step from the ball x, its length shrunk until the remainder is small."""
    tol = rem_atol + REM_RTOL * max(float(c.rad()) for c in x)
    try:
        tm = F.step(x, hs, ORDER, tol=tol, h_min=TAYLOR_MIN_STEP)
    except Uncertified:  # accept a larger remainder rather than a tiny step
        try:
            tm = F.step(x, TAYLOR_MIN_STEP, ORDER, h_min=TAYLOR_GIVE_UP_STEP)
        except Uncertified:
            raise Uncertified(f"no validated Taylor step at t={t:.6g}") from None
    return tm, tm.h


def _arc(model, F, x, t, t_end, fresh, budget, rep, h0, goal=None, rem_atol=REM_ATOL):
    """Walk one arc from the ball x at time t (float lower end of the ball time).

    Returns (elapsed time ball, event offset ball X or None, event function j or None, state ball).
    """
    h = h0
    off = arb(0)  # elapsed time on this arc, exactly (sum of step lengths in ball arithmetic)
    while True:
        hs = min(h, math.inf if t_end is None else t_end - t)
        if F.nl == 0:  # affine: x(t) = x + t u exactly, the event functions cubic in t
            u = F.velocity(x)[0]
            tm = TaylorModel([[xc, uc] for xc, uc in zip(x, u)], hs)
            ev = EventModel.from_series(F, tm.coef, None, 1, hs, fresh)
        else:
            if goal is not None and goal - t > 0:  # aim just past the float run's event
                hs = min(hs, 1.02 * (goal - t) + FIRST_STEP_FLOOR)
            tm, hs = _sliding_step(F, x, hs, t, rem_atol)
            ev = EventModel.from_series(F, tm.series[0], tm.series[1], ORDER, hs, fresh)
        found = first_event(ev, budget)
        if found is not None and found[0] == "cut":  # cut the step just before the event
            hs = found[1]
            tm = TaylorModel(tm.coef, hs, tm.series)
            found = None
        if found is not None:
            _kind, X, j = found
            rep.steps.append((t, TaylorModel(tm.coef, min(hs, _up(X)), tm.series), F))  # the arc ends at the event
            return off, X, j, tm.at(X)
        rep.steps.append((t, tm, F))
        fresh = {}
        x = tm.at(arb(hs))
        t = t + hs
        off = off + hs
        if t_end is not None and t >= t_end:
            return off, None, None, x
        h = max(hs * 2.0, TAYLOR_MIN_STEP)


def _up(X) -> float:
    """A float >= every point of the ball X."""
    return math.nextafter(float(X.upper()), math.inf)


def _first_step(dur: float, nknots: int, F) -> float:
    """A first step length from the float run: the whole affine arc, a share of a sliding one."""
    d = max(dur, FIRST_STEP_FLOOR)
    return 1.25 * d if F.nl == 0 else min(1.02 * d, SLIDE_FIRST_STEP)


def replay(model, x0, trace, t_end: float | None) -> Replay:
    """Certify the float trace ``trace`` (sim_events.Trace) of the formation run from x0.

    Each attempt is a complete replay; a refused one is repeated with the tighter remainder
    targets RETRY_REM_ATOLS (the first certified attempt is returned, else the last refusal).
    """
    prec, cap = flint.ctx.prec, flint.ctx.cap
    flint.ctx.prec = PREC
    flint.ctx.cap = max(cap, SERIES_CAP)
    try:
        for rem_atol in (REM_ATOL, *RETRY_REM_ATOLS):
            rep = Replay(rem_atol=rem_atol)
            try:
                _replay(model, x0, trace, t_end, rep, rem_atol)
                rep.certified = True
                break
            except Uncertified as exc:
                rep.reason = str(exc)
    finally:
        flint.ctx.prec, flint.ctx.cap = prec, cap
    return rep


def _supports_seq(trace):
    """The trace's supports, one entry per arc, with the arc's float duration (a step hint)."""
    out: list = []
    for k, md in enumerate(trace.modes):
        s = tuple(tuple(v) for v in md.supports)
        dt = float(trace.times[k + 1]) - float(trace.times[k]) if k + 1 < len(trace.times) else 1.0
        if not out or out[-1][0] != s:
            out.append([s, dt, 0])
        else:
            out[-1][1] += dt
        out[-1][2] += 1
    return out


def _replay(model, x0, trace, t_end, rep: Replay, rem_atol: float = REM_ATOL) -> None:
    x = [arb(float(c)) for row in x0 for c in row]
    seq = _supports_seq(trace)
    tied = _initial_ties(model, x)
    t = 0.0
    tb = arb(0)  # the event time as a ball (t is its lower end, used for stepping)
    budget = _Budget()
    order: dict = {}
    for k, (sup, dur, nknots) in enumerate(seq):
        if all(0 in T for T in tied):
            raise Uncertified("the trace continues in Psi")
        F, fresh = _mode_check(model, x, sup, tied, order)
        budget.left = MAX_EVALS
        nw = F.n_weights
        off, X, j, xe = _arc(model, F, x, t, t_end, fresh, budget, rep, _first_step(dur, nknots, F), t + dur,
                            rem_atol)
        if j is None:
            rep.t_reached = None
            if k != len(seq) - 1:
                raise Uncertified("t_end reached before the trace's last mode")
            return
        tb = tb + off + X
        tau = tb
        rep.event_times.append(tau)
        t = float(tb.lower())
        x = xe
        tied = [tuple(sorted(set(s) | set(fz))) for s, fz in zip(sup, F.frozen)]
        order = {}
        if j >= nw:  # a gap closed: action c becomes tied
            i, c, _d, _s = F.gaps[j - nw]
            tied[i] = tuple(sorted(set(tied[i]) | {c}))
        else:  # a weight reached 0: the action stays tied, its gap starts at second order
            order[F.weight_owner[j]] = 2
        if all(0 in T for T in tied):
            if k != len(seq) - 1:
                raise Uncertified("Psi reached (certified) before the trace's last mode")
            rep.t_reached = tau
            return
    raise Uncertified("the trace ended before the validated run did")
