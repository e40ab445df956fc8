"""Turn an event trace into a SimulationResult (private)."""

from __future__ import annotations

from typing import Any

import flint
import numpy as np
from nnverify.loop._results import SlidingInterval
from nnverify.loop._results import SimulationResult


def _f(v: Any) -> float:
    if isinstance(v, float):
        return v
    if isinstance(v, int):
        return float(v)
    if isinstance(v, flint.fmpq):
        return int(v.p) / int(v.q)
    return float(v)  # FieldElem: nearest float from its ball


def count_switches(supports: list[tuple[tuple[int, ...], ...]]) -> int:
    s = 0
    for k in range(1, len(supports)):
        a, b = supports[k - 1], supports[k]
        s += sum(1 for i in range(len(a)) if a[i] != b[i])
    return s


def sliding_episodes(times: list[float], supports, weights):

    out = []
    if not supports:
        return out
    n = len(supports[0])
    K = len(supports)
    for i in range(n):
        k = 0
        while k < K:
            s = supports[k][i]
            if len(s) < 2:
                k += 1
                continue
            j = k
            while j + 1 < K and supports[j + 1][i] == s:
                j += 1
            out.append(SlidingInterval(
                agent=i, actions=tuple(int(a) for a in s), t_start=float(times[k]), t_end=float(times[j + 1]),
                weights_start=tuple(_f(w) for w in weights[k][i]), weights_end=tuple(_f(w) for w in weights[j][i]),
            ))
            k = j + 1
    out.sort(key=lambda e: (e.t_start, e.agent))
    return out


def assemble(S: Any, problem: str, model: Any, tr: Any, T: float, *, seed: int | None, rationalised: bool):

    times = [_f(t) for t in tr.times]
    states = np.array([[[_f(c) for c in v] for v in x] for x in tr.states], dtype=float)
    n, m = model.n, model.m
    K = len(tr.modes)
    vel = np.array([[[_f(c) for c in v] for v in md.u] for md in tr.modes], dtype=float).reshape(K, n, m)
    supports = [md.supports for md in tr.modes]
    weights = [md.weights for md in tr.modes]
    actions = np.array([[s[0] if len(s) == 1 else -1 for s in sup] for sup in supports], dtype=int).reshape(K, n)
    slides = sliding_episodes(times, supports, weights)
    errs = np.sqrt(np.array([max(_f(model.error_sq(x)), 0.0) for x in tr.states]))
    reached = tr.status == "psi"
    t_end_out = T
    res = SimulationResult(
        problem=problem, method="event", times=np.array(times), states=states, velocities=vel,
        supports=supports, weights=weights, actions=actions, sliding=slides,
        switches=count_switches(supports + ([tr.final_supports] if tr.final_supports is not None else [])), sliding_intervals=len(slides), reached_psi=reached,
        t_reached=times[-1] if reached else None, status=tr.status, final_state=states[-1].copy(),
        final_error=float(errs[-1]), max_error=float(errs.max()), t_end=float(t_end_out), n_events=tr.n_events,
        seed=seed, certified=tr.certified, rationalised=rationalised,
        exact_times=list(tr.times) if model.exact else None,
        exact_states=[[list(v) for v in x] for x in tr.states] if model.exact else None,
        message=tr.message, validation=getattr(tr, "validation", None), _system=S,
    )
    return res
