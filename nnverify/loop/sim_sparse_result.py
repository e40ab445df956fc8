"""Vectorised assembly of a SimulationResult from a sparse-engine trace (private).

Produces the fields of :func:`nnverify.loop.sim_result.assemble` (same values; the error norms
are summed by numpy, so they agree to rounding) without Python loops over agents x intervals.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify.loop._results import SimulationResult, SlidingInterval
from nnverify.loop.sim_result import _f, assemble


def _popcount(codes: np.ndarray) -> np.ndarray:
    return np.bitwise_count(codes).astype(codes.dtype)


def _episodes(times: np.ndarray, codes: np.ndarray, supports, weights) -> list[SlidingInterval]:
    """sim_result.sliding_episodes from the (K, N) support codes."""
    K, n = codes.shape
    if K == 0:
        return []
    change = np.ones((K, n), dtype=bool)
    change[1:] = codes[1:] != codes[:-1]
    ii, kk = np.nonzero(change.T)  # run starts, agent-major, times ascending within an agent
    nxt = np.empty_like(kk)
    nxt[:-1] = np.where(ii[1:] == ii[:-1], kk[1:], K)
    nxt[-1:] = K
    keep = _popcount(codes[kk, ii]) > 1
    out = []
    for i, k, e in zip(ii[keep], kk[keep], nxt[keep]):
        j = int(e) - 1
        s = supports[k][i]
        out.append(SlidingInterval(
            agent=int(i), actions=tuple(int(a) for a in s), t_start=float(times[k]), t_end=float(times[j + 1]),
            weights_start=tuple(_f(w) for w in weights[k][i]), weights_end=tuple(_f(w) for w in weights[j][i])))
    out.sort(key=lambda e: (e.t_start, e.agent))
    return out


def _error_norms(model: Any, states: list) -> np.ndarray:
    """||z|| = ||(B^T (x) I) x|| of every knot, state by state (contiguous (N, m) rows gather fast)."""
    tails = np.array([p for p, _ in model.edges], dtype=int)
    heads = np.array([q for _, q in model.edges], dtype=int)
    out = np.empty(len(states))
    for k, x in enumerate(states):
        z = (x[tails] - x[heads]).reshape(-1)
        out[k] = z @ z
    return np.sqrt(np.maximum(out, 0.0))


def assemble_sparse(S: Any, problem: str, model: Any, tr: Any, T: float, *, seed: int | None,
                    rationalised: bool) -> SimulationResult:
    if model.exact:
        return assemble(S, problem, model, tr, T, seed=seed, rationalised=rationalised)
    n, m = model.n, model.m
    times = np.array([float(t) for t in tr.times])
    xs = [np.asarray(x, dtype=float) for x in tr.states]
    states = np.stack(xs)
    K = len(tr.modes)
    vel = np.asarray(np.stack([md.u for md in tr.modes]), dtype=float) if K else np.zeros((0, n, m))
    supports = [md.supports for md in tr.modes]
    weights = [md.weights for md in tr.modes]
    codes = np.stack(tr.codes) if K else np.zeros((0, n), dtype=np.int64)
    single = _popcount(codes) == 1
    actions = np.where(single, _popcount(np.maximum(codes, 1) - 1), -1).astype(int).reshape(K, n)  # 2^a - 1 has a bits
    allc = codes
    if tr.final_supports is not None:
        allc = np.vstack([codes, np.ones((1, n), dtype=codes.dtype)])
    switches = int(np.count_nonzero(allc[1:] != allc[:-1])) if allc.shape[0] > 1 else 0
    slides = _episodes(times, codes, supports, weights)
    errs = _error_norms(model, xs)
    reached = tr.status == "psi"
    return SimulationResult(
        problem=problem, method="event", times=times, states=states, velocities=vel,
        supports=supports, weights=weights, actions=actions, sliding=slides,
        switches=switches, sliding_intervals=len(slides), reached_psi=reached,
        t_reached=float(times[-1]) if reached else None, status=tr.status, final_state=states[-1].copy(),
        final_error=float(errs[-1]), max_error=float(errs.max()), t_end=float(T), n_events=tr.n_events,
        seed=seed, certified=tr.certified, rationalised=rationalised, exact_times=None, exact_states=None,
        message=tr.message, _system=S,
    )
