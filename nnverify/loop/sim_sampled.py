"""Sampled-data (zero-order hold) simulation, vectorised over a batch of systems (private).

x_{k+1} = x_k + h Phi(eta(x_k)) with eta = -(B (x) I)(B^T (x) I) x (consensus) or
eta = -(B (x) I) D_z e (formation); all systems share N, M, m and the number p of actions.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nnverify.tolerances import STEP_COUNT_RTOL
from nnverify.errors import InvalidInput
from nnverify.loop._types import System
from nnverify.loop._results import SampledBatchResult
from nnverify.loop._results import SimulationResult


def _arr(a: Any, name: str, ndim: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"simulate_sampled_batch: {name} must be a numeric array") from None
    if arr.ndim not in ndim:
        raise InvalidInput(f"simulate_sampled_batch: {name} must have {' or '.join(map(str, ndim))} dimensions, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"simulate_sampled_batch: {name} contains NaN or infinite entries")
    return arr


def stack_systems(systems: Any, *, problem: str) -> dict[str, np.ndarray]:

    if isinstance(systems, System):
        systems = [systems]
    systems = list(systems)
    if not systems:
        raise InvalidInput("batch_arrays: the list of systems is empty")
    for k, S in enumerate(systems):
        if not isinstance(S, System):
            raise InvalidInput(f"batch_arrays: systems[{k}] is {type(S).__name__}, not a System")
    S0 = systems[0]
    shape = (S0.n_agents, S0.n_edges, S0.dimension)
    p = max(U.size for S in systems for U in S.action_sets)
    Bs, Us, Ds = [], [], []
    for k, S in enumerate(systems):
        if (S.n_agents, S.n_edges, S.dimension) != shape:
            raise InvalidInput(f"batch_arrays: systems[{k}] has (N, M, m) = {(S.n_agents, S.n_edges, S.dimension)}, "
                               f"systems[0] has {shape}")
        Bs.append(S.incidence)
        rows = []
        for U in S.action_sets:
            P = np.asarray(U.points, dtype=float)
            if P.shape[0] < p:  # pad by repeating the zero action (never selected over row 0)
                P = np.vstack([P, np.zeros((p - P.shape[0], P.shape[1]))])
            rows.append(P)
        Us.append(np.stack(rows))
        if problem == "formation":
            if S.distances is None:
                raise InvalidInput(f"batch_arrays: systems[{k}] ({S.label}) has no distances (formation)")
            Ds.append(np.asarray(S.distances, dtype=float))
    out = {"incidence": np.stack(Bs), "actions": np.stack(Us)}
    if problem == "formation":
        out["distances"] = np.stack(Ds)
    return out


SPARSE_MIN_AGENTS = 128  # default of ``sparse`` in sampled_batch (measured crossover ~120 agents)


def _shared_incidence(B: np.ndarray):
    """(tails, heads, -B as a sparse N x M matrix) when every system of the batch has the same
    incidence matrix B, else None."""
    import scipy.sparse as sp

    B0 = B[0]
    if B.shape[0] > 1 and not np.all(B == B0):
        return None
    if not (np.all((B0 == 1).sum(axis=0) == 1) and np.all((B0 == -1).sum(axis=0) == 1)
            and np.all((B0 != 0).sum(axis=0) == 2)):
        return None  # not an incidence matrix (one +1 and one -1 per column): keep the matmul
    tails = np.argmax(B0 == 1, axis=0)
    heads = np.argmax(B0 == -1, axis=0)
    return tails, heads, sp.csr_matrix(-B0)


def _checked_batch(incidence: Any, actions: Any, x0: Any, *, step: float, t_end: float, problem: str,
                   distances: Any, record_every: int | None):
    """The batch's arrays, validated and broadcast: (X, B, U, h, K, D2); D2 is None for consensus."""
    if problem not in ("consensus", "formation"):
        raise InvalidInput(f"simulate_sampled_batch: problem must be 'consensus' or 'formation', got {problem!r}")
    X = _arr(x0, "x0", (3,)).copy()
    b, N, m = X.shape
    B = _arr(incidence, "incidence", (2, 3))
    if B.ndim == 2:
        B = np.broadcast_to(B, (b,) + B.shape)
    if B.shape[:2] != (b, N):
        raise InvalidInput(f"simulate_sampled_batch: incidence has shape {B.shape}, expected (batch, N, M) = ({b}, {N}, M)")
    M = B.shape[2]
    U = _arr(actions, "actions", (3, 4))
    if U.ndim == 3:
        U = np.broadcast_to(U, (b,) + U.shape)
    if U.shape[0] != b or U.shape[1] != N or U.shape[3] != m:
        raise InvalidInput(f"simulate_sampled_batch: actions has shape {U.shape}, expected (batch, N, p, m) = ({b}, {N}, p, {m})")
    if np.any(U[:, :, 0, :] != 0.0):
        raise InvalidInput("simulate_sampled_batch: actions[..., 0, :] must be the zero action of every U_i")
    for name, v in (("step", step), ("t_end", t_end)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not (0 < float(v) < math.inf):
            raise InvalidInput(f"simulate_sampled_batch: {name} must be finite and > 0, got {v!r}")
    h = float(step)
    K = int(math.ceil(float(t_end) / h - STEP_COUNT_RTOL))
    K = max(K, 1)
    D2 = None
    if problem == "formation":
        if distances is None:
            raise InvalidInput("simulate_sampled_batch: formation needs distances (batch, M)")
        D = _arr(distances, "distances", (1, 2))
        if D.ndim == 1:
            D = np.broadcast_to(D, (b, D.shape[0]))
        if D.shape != (b, M):
            raise InvalidInput(f"simulate_sampled_batch: distances has shape {D.shape}, expected ({b}, {M})")
        if np.any(D <= 0):
            raise InvalidInput("simulate_sampled_batch: distances must be > 0")
        D2 = D * D
    if record_every is not None and (not isinstance(record_every, (int, np.integer)) or record_every < 1):
        raise InvalidInput(f"simulate_sampled_batch: record_every must be a positive int, got {record_every!r}")
    return X, B, U, h, K, D2


def sampled_batch(incidence: Any, actions: Any, x0: Any, *, step: float, t_end: float, problem: str,
                  distances: Any, record_every: int | None, atol: float, keep_actions: bool = False,
                  sparse: bool | None = None):
    """See simulate_sampled_batch.  ``sparse`` (default: from SPARSE_MIN_AGENTS agents on, when the
    batch shares one incidence matrix) evaluates z = (B^T (x) I) x by indexing and eta = -(B (x) I) w by a
    sparse product, O(M) per step instead of the dense O(N M) matmul; z is bit-for-bit the same, eta to
    rounding.
    """

    X, B, U, h, K, D2 = _checked_batch(incidence, actions, x0, step=step, t_end=t_end, problem=problem,
                                       distances=distances, record_every=record_every)
    b, N, m = X.shape
    formation = D2 is not None
    M = B.shape[2]
    if sparse is None:  # below ~128 agents the dense batched matmul is as fast
        sparse = N >= SPARSE_MIN_AGENTS and _shared_incidence(B) is not None
    shared = _shared_incidence(B) if sparse else None
    if sparse and shared is None:
        raise InvalidInput("simulate_sampled_batch: the sparse evaluation needs one incidence matrix for the batch")
    if shared is None:
        Bt = np.ascontiguousarray(np.swapaxes(B, 1, 2))
        Bneg = np.ascontiguousarray(-B)
    else:
        tails, heads, Bsp = shared
    U = np.ascontiguousarray(U)
    sq = np.sum(U * U, axis=-1)  # (b, N, p)
    tol0 = atol * (1.0 + sq.max(axis=-1))  # (b, N)
    umax = np.sqrt(sq.max(axis=-1))  # (b, N)
    Uc = [np.ascontiguousarray(U[..., c]) for c in range(m)]  # (b, N, p) per coordinate
    Uflat = U.reshape(-1, m)
    base = (np.arange(b * N) * U.shape[2]).reshape(b, N)
    errors = np.empty((b, K + 1))
    switches = np.zeros(b, dtype=np.int64)
    chatter = np.zeros(b, dtype=np.int64)
    t_reached = np.full(b, np.nan)
    states = [X.copy()] if record_every else None
    acts = [] if keep_actions else None
    prev = prev2 = None
    in_chat = np.zeros((b, N), dtype=bool)
    done_at = None
    for k in range(K + 1):
        Z = Bt @ X if shared is None else X[:, tails] - X[:, heads]  # (b, M, m)
        if formation:
            E = np.sum(Z * Z, axis=-1) - D2
            errors[:, k] = np.sqrt(np.sum(E * E, axis=-1))
            W = E[..., None] * Z
        else:
            errors[:, k] = np.sqrt(np.sum(Z * Z, axis=(1, 2)))
            W = Z
        if k == K:
            break
        if shared is None:
            eta = Bneg @ W  # (b, N, m) = -(B (x) I) W
        else:
            eta = (Bsp @ np.swapaxes(W, 0, 1).reshape(M, b * m)).reshape(N, b, m).swapaxes(0, 1)
        g = eta[..., 0, None] * Uc[0]
        e2 = eta[..., 0] * eta[..., 0]
        for c in range(1, m):
            g += eta[..., c, None] * Uc[c]
            e2 += eta[..., c] * eta[..., c]
        g = sq - 2.0 * g  # ||eta - u||^2 - ||eta||^2, (b, N, p)
        thr = g.min(axis=-1) + (tol0 + atol * 2.0 * umax * np.sqrt(e2))  # rounding scale of the gaps
        idx = np.argmax(g <= thr[..., None], axis=-1)  # smallest index within the tie tolerance
        if acts is not None:
            acts.append(idx)
        allzero = ~np.any(idx, axis=1)
        newly = allzero & np.isnan(t_reached)
        t_reached[newly] = k * h
        if prev is not None:
            ch = idx != prev
            switches += ch.sum(axis=1)
            if prev2 is not None:
                c2 = ch & (idx == prev2)
                chatter += (c2 & ~in_chat).sum(axis=1)
                in_chat = c2 | (in_chat & ch)
        prev2, prev = prev, idx
        if np.all(allzero):
            done_at = k
            break
        X = X + h * Uflat[base + idx]
        if states is not None and (k + 1) % record_every == 0:
            states.append(X.copy())
    if done_at is not None:  # every system is frozen in Psi: the rest of the error curve is constant
        errors[:, done_at + 1:] = errors[:, done_at:done_at + 1]
        if states is not None:
            n_rec = K // record_every + 1
            while len(states) < n_rec:
                states.append(X.copy())
    times = np.arange(K + 1) * h
    res = SampledBatchResult(
        times=times, errors=errors, final_state=X, states=None if states is None else np.stack(states, axis=1),
        switches=switches, reached_psi=~np.isnan(t_reached), t_reached=t_reached, step=h, t_end=float(K * h),
        chatter=chatter,
    )
    if acts is not None:
        res.actions = np.stack(acts, axis=1) if acts else np.zeros((b, 0, N), dtype=int)  # type: ignore[attr-defined]
    return res


def sampled_single(S: Any, x0: np.ndarray, *, problem: str, step: float, t_end: float, seed: int | None,
                   atol: float, record_every: int):

    arrs = stack_systems([S], problem=problem)
    r = sampled_batch(arrs["incidence"], arrs["actions"], x0[None], step=step, t_end=t_end, problem=problem,
                      distances=arrs.get("distances"), record_every=record_every, atol=atol, keep_actions=True)
    states = r.states[0]
    K = r.times.size - 1
    times = r.times[::record_every][: states.shape[0]]
    if K % record_every:
        times = times[: states.shape[0]]
    acts = r.actions[0]  # (K', N) until every agent chose 0
    nsteps = acts.shape[0]
    vel = np.diff(states, axis=0) / np.diff(times)[:, None, None] if states.shape[0] > 1 else np.zeros((0,) + states.shape[1:])
    full_acts = np.zeros((K, S.n_agents), dtype=int)
    full_acts[:nsteps] = acts
    reached = bool(r.reached_psi[0])
    return SimulationResult(
        problem=problem, method="sampled", times=times, states=states, velocities=vel, supports=[], weights=[],
        actions=full_acts, sliding=[], switches=int(r.switches[0]), sliding_intervals=int(r.chatter[0]),
        reached_psi=reached, t_reached=float(r.t_reached[0]) if reached else None,
        status="psi" if reached else "t_end", final_state=r.final_state[0].copy(), final_error=float(r.errors[0, -1]),
        max_error=float(r.errors[0].max()), t_end=float(t_end), n_events=int(r.switches[0]), seed=seed,
        certified=False, message=f"zero-order hold, h = {step:g}, {K} steps", _system=S,
    )
