"""Event-driven consensus with an event queue: per-event work local to the agents that change (private).

The "queue" engine computes the solution of the "sparse" engine (:func:`nnverify.loop.sim_sparse.run_sparse`;
read its docstring and :mod:`nnverify.loop.sim_sparse_global`) without scanning all agents at an event:

* every agent's next event time (the first action c not in A_i whose gap to s_0 closes,
  t_i + f_c / rate_c) is a key of a two-level tournament (:mod:`nnverify.loop.sim_queue_keys`),
  recomputed only when the agent's eta', first support action s_0 or nearest set A_i changed.
  The keys only propose: the agents whose key is within a margin of the smallest are re-evaluated
  at the event with the sparse engine's formulas (f_c / rate_c from the state at the last event,
  the same ``time_atol`` for simultaneous hits), so the event time and the hit set are the ones of
  a full scan;
* A_i is re-evaluated (the same tie rule, bit for bit) only where it can change: the agents hit at
  this or the previous event (forced actions are added, then must hold without forcing), the agents
  near an event, and the agents tied to an action they do not use (that tie opens);
* the consistent velocity is re-solved only around the agents whose combination changed
  (:mod:`nnverify.loop.sim_queue_slide`), and eta' only for their neighbours;
* the state is advanced by one vector update x += tau u per event (the trajectory stores every knot
  anyway; the update is the same floating-point operation as the sparse engine's); every decision
  reads only the rows it needs.

Whenever the sparse engine would leave its one-system path (every agent tied, singular or degenerate
sliding systems, wide bands), the event is computed by the sparse engine's full per-event code and
the queue is rebuilt, so those cases are the sparse engine's.  Float mode with at most
``sim_sparse_bits.MAX_BITS`` actions per agent; anything else runs the sparse engine itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify.loop.sim_core import Model
from nnverify.loop.sim_events import EventOptions, Trace
from nnverify.loop.sim_modes import Mode
from nnverify.loop.sim_queue_keys import EventKeys
from nnverify.loop.sim_queue_slide import local_mode, normalise_rows
from nnverify.loop.sim_sparse import SparseModel, WeightRow, advance, nearest_masks, run_sparse
from nnverify.loop.sim_sparse_bits import MAX_BITS, RowCodes
from nnverify.loop.sim_sparse_global import GlobalSystem, global_mode
from nnverify.loop.sim_sparse_mode import GroupCache, consistent_mode_arrays

# keys within NEAR_RTOL (relative to the time to the event) of the smallest are re-evaluated exactly;
# not a tolerance: a search margin over the keys' rounding (any value far above it gives the same run)
NEAR_RTOL = 1e-6
CHECK_FULL = False  # tests: compare every event's nearest sets and event time with a full scan


class QueueState:
    """Per-agent state of the queue engine (arrays of length N, rows touched per event)."""

    def __init__(self, sm: SparseModel) -> None:
        n, p = sm.n, sm.p
        self.sm, self.n, self.p = sm, n, p
        self.rc = RowCodes(p)
        self.gs = GlobalSystem(sm)
        self.perm = np.argsort(sm.pos)
        L = sm.L.tocsr()
        L.sort_indices()
        rows = np.diff(L.indptr)
        d1 = int(rows.max(initial=1))
        self.Lnb = np.repeat(np.arange(n)[:, None], d1, axis=1)
        self.Lw = np.zeros((n, d1))
        ri = np.repeat(np.arange(n), rows)
        ci = np.arange(L.indices.size) - np.repeat(L.indptr[:-1], rows)
        self.Lnb[ri, ci] = L.indices
        self.Lw[ri, ci] = L.data
        self.bwpos = int(np.abs(sm.pos[ri] - sm.pos[L.indices]).max(initial=0))
        self.nbrs = [[int(j) for j in L.indices[L.indptr[i]:L.indptr[i + 1]] if j != i] for i in range(n)]
        inc = sm.model.incident
        dm = max((len(x) for x in inc), default=0)
        self.inc_e = np.zeros((n, max(dm, 1)), dtype=int)
        self.inc_c = np.zeros((n, max(dm, 1)))
        self.inc_ok = np.zeros((n, max(dm, 1)), dtype=bool)
        for i, x in enumerate(inc):
            for j, (k, sgn) in enumerate(x):
                self.inc_e[i, j], self.inc_c[i, j], self.inc_ok[i, j] = k, -sgn, True
        self.dfull = int(self.inc_ok.all(axis=0).sum())  # slots every agent has
        self.rank = np.full(n, -1)
        self.half = 16
        self.cA = np.zeros(n, dtype=np.int64)
        self.free = np.zeros(n, dtype=bool)
        self.nfree = 0
        self.comb = np.zeros(n, dtype=np.int64)
        self.Wr = np.zeros((n, p))
        self.Uw = np.zeros((n, sm.m))
        self.cS = np.zeros(n, dtype=np.int64)
        self.sup = np.zeros((n, p), dtype=bool)
        self.Wf = np.zeros((n, p))
        self.U = np.zeros((n, sm.m))
        self.D = np.zeros((n, sm.m))
        self.keys = EventKeys(n)
        self.opening: set[int] = set()  # cS_i != cA_i (restarted from A_i, or a tie that opens)
        self.cleaned: set[int] = set()  # comb_i != cS_i (actions dropped by the clean-up)
        self.recentred = False
        self.stats = {"queue_events": 0, "full_events": 0, "window_agents": 0}

    # -- row-wise versions of the sparse engine's scans (same operations, same order) ----------
    def acc_rows(self, R: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """SparseModel.accumulate restricted to the agents R."""
        sm = self.sm
        E = self.inc_e[R]
        C = self.inc_c[R]
        Z = Y[sm.tails[E]] - Y[sm.heads[E]]
        o = np.zeros((R.size, sm.m))
        for j in range(E.shape[1]):
            nxt = o + C[:, j, None] * Z[:, j]
            o = nxt if j < self.dfull else np.where(self.inc_ok[R, j][:, None], nxt, o)
        return o

    def gaps_rows(self, R: np.ndarray, eta: np.ndarray) -> np.ndarray:
        sm = self.sm
        P = sm.P[R]
        acc = P[:, :, 0] * eta[:, None, 0]
        for c in range(1, sm.m):
            acc = acc + P[:, :, c] * eta[:, None, c]
        return sm.sq[R] - 2 * acc

    def nearest_rows(self, R, G, eta, forced, opts) -> np.ndarray:
        sm = self.sm
        valid = sm.valid[R]
        mn = np.min(np.where(valid, G, G[:, :1]), axis=1) if sm.padded else np.min(G, axis=1)
        gap = G - mn[:, None]
        ee = eta[:, 0] * eta[:, 0]
        for c in range(1, sm.m):
            ee = ee + eta[:, c] * eta[:, c]
        sqmax = sm.sqmax[R]
        sc = 1 + 2.0 * np.power(sqmax * ee, 0.5) + sqmax
        A = (gap <= (opts.tie_atol * sc)[:, None]) | (forced & (gap <= (opts.geometry_atol * sc)[:, None]))
        return A & valid

    def times_rows(self, R: np.ndarray, X: np.ndarray) -> np.ndarray:
        """Time to each action's event from the state X (sparse_events.next_event's tc; inf: none)."""
        sm = self.sm
        eta = self.acc_rows(R, X)
        G = self.gaps_rows(R, eta)
        s0 = self.rc.low[self.cS[R]]
        ar = np.arange(R.size)
        P0 = sm.P[R, s0]
        D = self.D[R]
        acc = (P0[:, 0, None] - sm.Pc[0][R]) * D[:, 0, None]
        for c in range(1, sm.m):
            acc = acc + (P0[:, c, None] - sm.Pc[c][R]) * D[:, c, None]
        rate = -2 * acc
        cand = sm.valid[R] & ~self.rc.mask(self.cA[R]) & (rate > 0)
        tc = np.full(G.shape, np.inf)
        f0 = G - G[ar, s0][:, None]
        np.divide(f0, rate, out=tc, where=cand)
        return np.where(cand, np.maximum(tc, 0.0), np.inf)

    # -- bookkeeping ---------------------------------------------------------------------------
    def set_A(self, R: np.ndarray, codes: np.ndarray) -> np.ndarray:
        """Store new nearest-set codes of R; the agents whose set changed."""
        ch = codes != self.cA[R]
        C = R[ch]
        if C.size:
            self.cA[C] = codes[ch]
            f = self.rc.pop[codes[ch]] > 1
            self.nfree += int(f.sum()) - int(self.free[C].sum())
            self.free[C] = f
            self._track(C)
        return C

    def _track(self, R: np.ndarray) -> None:
        op = self.cA[R] != self.cS[R]
        self.opening.difference_update(R[~op].tolist())
        self.opening.update(R[op].tolist())
        cl = self.comb[R] != self.cS[R]
        self.cleaned.difference_update(R[~cl].tolist())
        self.cleaned.update(R[cl].tolist())

    def push(self, R: np.ndarray, t: float, X: np.ndarray) -> None:
        if R.size:
            self.keys.set(R, t + self.times_rows(R, X).min(axis=1))

    def finish(self, F: np.ndarray, wtol: float) -> np.ndarray:
        """Supports, weights and u of the agents F from their raw weights (global_mode's _finish);
        returns the agents whose u changed."""
        rc, sm = self.rc, self.sm
        p = self.p
        cc = self.comb[F]
        multi = rc.pop[cc] > 1
        combo = rc.mask(cc)
        W = self.Wr[F]
        cm = combo & multi[:, None]
        Wp = np.where(cm, np.maximum(W, 0.0), W)
        tot = Wp @ np.ones(p)
        Wc = Wp / np.where(multi & (tot > 0), tot, 1.0)[:, None]
        keep = combo & ~(multi[:, None] & (Wc <= wtol))
        Wk = np.where(keep, Wc, 0.0)
        tot = Wk @ np.ones(p)
        Wk = np.where(multi[:, None], Wk / np.where(tot > 0, tot, 1.0)[:, None], Wk)
        free = self.free[F]
        first = rc.low[self.cA[F]]
        fx = np.nonzero(~free)[0]
        sup = np.where(free[:, None], keep, False)
        sup[fx, first[fx]] = True
        Wn = np.where(free[:, None], Wk, 0.0)
        Wn[fx, first[fx]] = 1.0
        U = np.zeros((F.size, sm.m))
        P = sm.P[F]
        for a in range(p):
            U = U + Wn[:, a, None] * P[:, a]
        self.sup[F] = sup
        self.Wf[F] = Wn
        old = self.U[F]
        self.U[F] = U
        oldc = self.cS[F].copy()
        self.cS[F] = rc.code(sup)
        self._track(F)
        return F[np.any(U != old, axis=1) | (oldc != self.cS[F])]


def run_queue(model: Model, x0: list[list[Any]], opts: EventOptions) -> Trace:
    """sim_sparse.run_sparse with an event queue and local updates (see module docstring)."""
    if model.exact or model.formation or max(len(U) for U in model.actions) > MAX_BITS:
        return run_sparse(model, x0, opts)
    sm = SparseModel(model)
    q = QueueState(sm)
    n = sm.n
    tr = Trace()
    X = np.array(x0, dtype=float).reshape(n, sm.m)
    t = 0.0
    tr.times.append(t)
    tr.states.append(X)
    tr.kinds.append("start")
    wtol = opts.geometry_atol
    everyone = np.arange(n)
    Ra = everyone
    forced: dict[int, np.ndarray] = {}
    prev_forced: list[int] = []
    collected = np.zeros(0, dtype=int)
    started = False
    resync = True
    sup_t = [()] * n
    codes: list[np.ndarray] = []
    while True:
        F = np.zeros((Ra.size, sm.p), dtype=bool)
        for r, i in enumerate(Ra.tolist()):
            if i in forced:
                F[r] = forced[i]
        eta = q.acc_rows(Ra, X)
        A = q.nearest_rows(Ra, q.gaps_rows(Ra, eta), eta, F, opts)
        changed = q.set_A(Ra, q.rc.code(A))
        if CHECK_FULL:
            _check_sets(q, X, forced, opts)
        if np.all(q.cA & 1):
            tr.status, tr.t_reached, tr.kinds[-1] = "psi", t, "psi"
            tr.final_supports = tuple((0,) for _ in range(n))
            break
        Uchg = _mode(q, X, forced, changed, started, resync, wtol, opts)
        resync = Uchg is None
        started = True
        if tr.n_events >= opts.max_events:
            tr.status = "max_events"
            tr.message = (f"stopped after max_events={opts.max_events} events at t={float(t):.6g} "
                          "(possible Zeno accumulation of switches); the trajectory is valid up to there")
            break
        # eta' of the neighbours of agents whose u changed; new event times where anything moved
        if resync:  # after a full step (eta' set there)
            q.keys.reset()
            Th = everyone
        else:
            Dset = np.unique(np.concatenate([Uchg, q.Lnb[Uchg].reshape(-1)]))
            Dn = q.acc_rows(Dset, q.U)
            Dchg = Dset[np.any(Dn != q.D[Dset], axis=1)]
            q.D[Dset] = Dn
            Th = np.unique(np.concatenate([Dchg, Uchg, changed, collected]))
        cprev = codes[-1] if codes else None
        code = q.cS.copy()
        codes.append(code)
        rows = everyone if cprev is None else np.nonzero(code != cprev)[0]
        for i in rows.tolist():
            sup_t[i] = tuple(int(a) for a in np.nonzero(q.sup[i])[0])
        single = q.rc.pop[code] == 1
        tr.modes.append(Mode(tuple(sup_t), WeightRow(q.Wf.copy(), q.sup.copy(), q.recentred, single),
                             q.U.copy(), q.D.copy(), ()))
        q.push(Th, t, X)
        tau, hits, collected = _select(q, t, X, opts)
        X, t, stop = advance(tr, X, t, tau, q.U, opts.t_end)
        if stop:
            break
        nf = list(hits)
        Ra = np.unique(np.array(nf + prev_forced + list(q.opening) + collected.tolist(), dtype=int))
        prev_forced = nf
        forced = hits
    tr.codes = codes
    tr.stats = dict(q.stats, global_solves=q.gs.solved)
    return tr


def _mode(q: QueueState, X, forced, changed, started, resync, wtol, opts):
    """This event's velocity (local, or the sparse engine's full code); agents whose u changed, or
    None after a full step (everything rebuilt)."""
    rc = q.rc
    q.recentred = False
    if resync:
        cand = np.arange(q.n)
    else:
        cand = np.unique(np.array(changed.tolist() + list(q.opening) + list(q.cleaned), dtype=int))
    cA = q.cA[cand]
    if started:
        cP = q.cS[cand]
        keep = q.free[cand] & ((cP == cA) | (((cP & ~cA) == 0) & (rc.pop[cA] > 3)))
        cc = np.where(keep, cP, cA)
    else:
        cc = cA
    new = cc != q.comb[cand]
    if resync:
        new[:] = True
    seeds = cand[new]
    q.comb[seeds] = cc[new]
    normalise_rows(q, seeds)
    touched = local_mode(q, seeds, changed, wtol=wtol, gtol=wtol)
    if touched is not None:
        q.stats["queue_events"] += 1
        F = np.unique(np.concatenate([touched, changed, seeds]))
        q.stats["window_agents"] += int(touched.size)
        return q.finish(F, wtol)
    _full(q, X, forced, started, wtol, opts)
    return None


def _full(q: QueueState, X, forced, started, wtol, opts) -> None:
    """The sparse engine's per-event code on all agents; every per-agent array rebuilt from it."""
    sm = q.sm
    q.stats["full_events"] += 1
    Fm = np.zeros((q.n, q.p), dtype=bool)
    for i, row in forced.items():
        Fm[i] = row
    eta = sm.accumulate(X)
    A = nearest_masks(sm, sm.gaps(eta), eta, Fm, opts)
    prev = q.sup.copy() if started else None
    am = global_mode(sm, q.gs, A, prev, wtol=wtol, gtol=wtol)
    if am is None:
        am = consistent_mode_arrays(sm, A, prev, np.ones(q.n, dtype=bool), GroupCache(), wtol=wtol, gtol=wtol)
    q.cA[:] = q.rc.code(A)
    q.free[:] = q.rc.pop[q.cA] > 1
    q.nfree = int(q.free.sum())
    q.sup[:] = am.sup
    q.cS[:] = q.rc.code(am.sup)
    q.comb[:] = q.cS
    q.Wf[:] = am.W
    q.Wr[:] = am.W
    q.U[:] = am.U
    q.Uw[:] = am.U
    q.D[:] = am.D
    q.recentred = am.recentred
    q.opening = set(np.nonzero(q.cA != q.cS)[0].tolist())
    q.cleaned = set()


def _select(q: QueueState, t: float, X, opts):
    """(tau, hits {agent: mask}, re-evaluated agents) of the next event; tau None when there is none."""
    ref = q.keys.smallest()
    while True:
        if ref == np.inf:
            return None, {}, np.zeros(0, dtype=int)
        margin = NEAR_RTOL * (1.0 + abs(ref - t)) + 64 * np.finfo(float).eps * (1.0 + abs(t))
        R = q.keys.below(ref + margin)
        tc = q.times_rows(R, X)
        fin = tc[np.isfinite(tc)]
        if fin.size == 0:  # keys without an event any more: drop them
            q.keys.set(R, np.full(R.size, np.inf))
            ref = q.keys.smallest()
            continue
        best = float(fin.min())
        if t + best + 0.5 * margin <= ref + margin:
            break
        ref = t + best  # the exact time is later than the keys said: widen around it
    lim = best + opts.time_atol * (1.0 + abs(best))
    sel = tc <= lim
    hits = {int(i): sel[r] for r, i in enumerate(R.tolist()) if sel[r].any()}
    return best, hits, R


def _check_sets(q: QueueState, X, forced, opts) -> None:
    """Tests: the maintained nearest sets equal a full scan's."""
    sm = q.sm
    Fm = np.zeros((q.n, q.p), dtype=bool)
    for i, row in forced.items():
        Fm[i] = row
    eta = sm.accumulate(X)
    A = nearest_masks(sm, sm.gaps(eta), eta, Fm, opts)
    bad = np.nonzero(q.rc.code(A) != q.cA)[0]
    if bad.size:
        raise AssertionError(f"queue engine: nearest sets of agents {bad.tolist()[:10]} differ from a full scan")
