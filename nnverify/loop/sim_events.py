"""The event loop of the event-driven simulator (private; see nnverify.loop.simulation).

Between events every agent's velocity u_i is constant (a single action, or a constant convex
combination while sliding in the consensus loop), so x(t) = x + t u is affine.  The next event
is the first t > 0 at which some action c not yet tied becomes as near to eta_i(t) as agent i's
current actions:

    f_c(t) = ||eta_i(t) - c||^2 - ||eta_i(t) - s_0||^2 = 0,

linear in t for consensus (eta affine) and cubic for formation (z affine, e quadratic,
D_z e cubic).  At each event the consistent velocity is recomputed (sim_modes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from nnverify.loop.sim_core import Model, dot, sub
from nnverify.loop.sim_modes import Mode, consistent_mode
from nnverify.loop.sim_roots import first_positive_root_exact, first_positive_root_float
from nnverify.loop.sim_slide import slide_arc
from nnverify.numbers.exact import fmpq_from_float


@dataclass
class Trace:
    """Raw piecewise-affine trajectory: knots and the mode on each interval."""

    times: list[Any] = field(default_factory=list)
    states: list[list[list[Any]]] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)  # per knot: start/event/psi/t_end/integration
    modes: list[Mode] = field(default_factory=list)  # per interval (between knot k and k+1)
    status: str = "running"
    t_reached: Any = None
    n_events: int = 0
    certified: bool = True  # False once a formation sliding arc was integrated numerically
    message: str = ""
    final_supports: tuple | None = None  # all (0,) when the run ended in Psi


@dataclass
class EventOptions:
    t_end: Any  # None: no final time
    max_events: int
    tie_atol: float
    geometry_atol: float
    time_atol: float
    slide_step: float
    slide_max_steps: int


def nearest_sets(model: Model, eta: list[list[Any]], forced: list[set[int]], opts: EventOptions,
                 gaps: list | None = None) -> list[tuple[int, ...]]:
    """A_i = phi_i(eta_i) (exact, or with the float tie tolerance), plus just-reached actions.

    ``gaps``, when given, receives ||eta_i - a||^2 - ||eta_i||^2 per agent (reused by the caller).
    """
    out = []
    exact = model.exact
    for i in range(model.n):
        g = model.gaps(i, eta[i])
        if gaps is not None:
            gaps.append(g)
        mn = min(g)
        if exact and opts.tie_atol == 0:
            out.append(tuple(a for a, v in enumerate(g) if v == mn or a in forced[i]))
            continue
        if exact:
            sc = 1 + dot(eta[i], eta[i]) + model.sqmax[i]
        else:  # rounding scale of the gaps: 2 max||u|| ||eta|| (||eta||^2 would tie everything far away)
            sc = 1 + 2.0 * (float(model.sqmax[i]) * float(dot(eta[i], eta[i]))) ** 0.5 + model.sqmax[i]
        tol = opts.tie_atol * sc if not exact else _q(opts.tie_atol) * sc
        loose = opts.geometry_atol * sc if not exact else _q(opts.geometry_atol) * sc
        out.append(tuple(a for a, v in enumerate(g) if v - mn <= tol or (a in forced[i] and v - mn <= loose)))
    return out


def run(model: Model, x0: list[list[Any]], opts: EventOptions) -> Trace:
    """Simulate from x0 until Psi, t_end or max_events; see module docstring."""

    exact = model.exact
    tr = Trace()
    x = [list(v) for v in x0]
    t = 0 if exact else 0.0
    tr.times.append(t)
    tr.states.append([list(v) for v in x])
    tr.kinds.append("start")
    forced: list[set[int]] = [set() for _ in range(model.n)]
    prev: list[tuple[int, ...]] | None = None
    wtol = 0.0 if exact else opts.geometry_atol
    while True:
        eta = model.request(x)
        G: list = []
        A = nearest_sets(model, eta, forced, opts, G)
        lin = model.linearization(x)
        mode = consistent_mode(model, lin, A, wtol=wtol, gtol=wtol, prefer=prev)
        if mode.is_zero():
            tr.status = "psi"
            tr.t_reached = t
            tr.kinds[-1] = "psi"
            tr.final_supports = mode.supports
            return tr
        if tr.n_events >= opts.max_events:
            tr.status = "max_events"
            tr.message = (f"stopped after max_events={opts.max_events} events at t={float(t):.6g} "
                          "(possible Zeno accumulation of switches); the trajectory is valid up to there")
            return tr
        if model.formation and mode.sliding_agents:
            tr.certified = False
            t, x, forced, done = slide_arc(model, x, t, A, mode, opts, tr)
            if exact and isinstance(t, float):  # the numerical arc ends at a float time: its binary value
                t = fmpq_from_float(t)
            prev = None
            if done:
                return tr
            continue
        tau, hits = _next_event(model, G, mode, A, lin, opts)
        infinite = opts.t_end is None
        if tau is None or (not infinite and t + tau >= opts.t_end):
            tr.modes.append(mode)
            if infinite:  # no event ever again: eta is constant, the agents translate together
                tr.status = "stationary"
                tr.message = "no further event: eta is constant from here on (the agents translate together)"
                tr.times.append(t)
                tr.states.append([list(v) for v in x])
                tr.kinds.append("t_end")
                return tr
            dt = opts.t_end - t
            x = [[x[i][c] + dt * mode.u[i][c] for c in range(model.m)] for i in range(model.n)]
            tr.times.append(opts.t_end)
            tr.states.append(x)
            tr.kinds.append("t_end")
            tr.status = "t_end"
            return tr
        x = [[x[i][c] + tau * mode.u[i][c] for c in range(model.m)] for i in range(model.n)]
        t = t + tau
        tr.modes.append(mode)
        tr.times.append(t)
        tr.states.append(x)
        tr.kinds.append("event")
        tr.n_events += 1
        forced = hits
        prev = [s for s in mode.supports]


def _next_event(model: Model, gaps, mode: Mode, A, lin, opts: EventOptions):
    """Smallest tau > 0 at which a new action becomes tied, and the set of (agent, action) hits."""
    exact = model.exact
    cands: list[tuple[Any, int, int]] = []
    best = None
    if model.formation:
        coeffs = _eta_poly(model, lin, mode.u)
    for i in range(model.n):
        S = mode.supports[i]
        s0i = S[0]
        s0 = model.actions[i][s0i]
        g = gaps[i]
        for c in range(len(model.actions[i])):
            if c in A[i]:
                if not model.formation or c in mode.tied[i]:
                    continue
            diff = sub(s0, model.actions[i][c])  # f_c(t) = 2<s0 - c, eta(t)> + |c|^2 - |s0|^2
            if not model.formation:
                rate = -2 * dot(diff, mode.d[i])
                if rate <= 0:
                    continue
                f0 = g[c] - g[s0i]
                tc = f0 / rate
            else:
                E0, E1, E2, E3 = coeffs[i]
                p = [(g[c] - g[s0i]), 2 * dot(diff, E1), 2 * dot(diff, E2), 2 * dot(diff, E3)]
                if c in A[i]:
                    p[0] = 0 * p[0]
                if exact:
                    tc = first_positive_root_exact(p, bound=best)
                else:
                    tc = first_positive_root_float(p, bound=best)
                if tc is None:
                    continue
            if not exact and tc < 0:
                tc = 0.0
            cands.append((tc, i, c))
            if best is None or tc < best:
                best = tc
    if best is None:
        return None, [set() for _ in range(model.n)]
    hits: list[set[int]] = [set() for _ in range(model.n)]
    if exact:
        lim = best + _q(opts.time_atol) * (1 + abs(best))
    else:
        lim = best + opts.time_atol * (1.0 + abs(best))
    for tc, i, c in cands:
        if tc <= lim:
            hits[i].add(c)
    return best, hits


def _q(v: float):

    return fmpq_from_float(float(v))


def _eta_poly(model: Model, lin, u):
    """Coefficient vectors E0..E3 with eta_i(t) = E0 + E1 t + E2 t^2 + E3 t^3 (formation)."""
    z, e = lin
    m = model.m
    zero = model.zero
    out = [[[zero] * m for _ in range(4)] for _ in range(model.n)]
    for k, (p, q) in enumerate(model.edges):
        v = sub(u[p], u[q])
        pk = dot(z[k], v)
        qk = dot(v, v)
        ek = e[k]
        terms = (
            [ek * z[k][c] for c in range(m)],
            [ek * v[c] + 2 * pk * z[k][c] for c in range(m)],
            [2 * pk * v[c] + qk * z[k][c] for c in range(m)],
            [qk * v[c] for c in range(m)],
        )
        for j in range(4):
            Tp, Tq, w = out[p][j], out[q][j], terms[j]
            for c in range(m):
                Tp[c] = Tp[c] - w[c]
                Tq[c] = Tq[c] + w[c]
    return out
