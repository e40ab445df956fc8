"""Event-driven consensus simulation that scales with the graph (private; the "sparse" engine).

The same solution as the event loop of :mod:`nnverify.loop.sim_events` (read its docstring and
:mod:`nnverify.loop.sim_modes`), computed with array code:

* the state scans of every event (eta = -(L (x) I) x, the nearest-action sets
  A_i = phi_i(eta_i) with the tie tolerance, the next event time of every agent and action)
  are O(N + M) vector operations in the same floating-point order as the scalar code, so the
  decisions are bit-for-bit those of the scalar engine given the same velocities;
* the consistent velocity of all groups of tied agents comes from one block-diagonal banded
  system over all agents in a fixed layout (:mod:`nnverify.loop.sim_sparse_global`); the
  cases it leaves (singular or degenerate systems, every agent tied, wide bands) are solved
  per group with sparse linear algebra, where a group whose inputs did not change since the
  previous event keeps its solution (:mod:`nnverify.loop.sim_sparse_mode`);
* the per-agent row reductions over action sets use integer bit codes
  (:mod:`nnverify.loop.sim_sparse_bits`);
* nothing of size N x N is formed.

Float mode uses float64 arrays.  Exact mode (consensus, every tie decided exactly) runs the same
scans on object arrays of the model's exact scalars and takes the consistent velocity from the
scalar code of sim_modes, so exact runs are exact and identical to the scalar engine.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from nnverify.loop.sim_core import Model
from nnverify.loop.sim_events import EventOptions, Trace
from nnverify.loop.sim_modes import Mode, consistent_mode
from nnverify.loop.sim_sparse_bits import MAX_BITS, RowCodes
from nnverify.loop.sim_sparse_global import GlobalSystem, global_mode
from nnverify.loop.sim_sparse_mode import ArrayMode, GroupCache, consistent_mode_arrays

GLOBAL_SYSTEM = True  # all groups in one banded system (sim_sparse_global); False: per-group code only


class SparseModel:
    """Array view of a consensus :class:`Model`: padded actions, incidence slots, sparse L."""

    def __init__(self, model: Model) -> None:
        import scipy.sparse as sp

        if model.formation:
            raise ValueError("the sparse engine simulates the consensus loop only")
        self.model = model
        n, m = model.n, model.m
        self.n, self.m, self.exact = n, m, model.exact
        self.dtype = object if model.exact else float
        p = max(len(U) for U in model.actions)
        self.p = p
        P = np.empty((n, p, m), dtype=self.dtype)
        sq = np.empty((n, p), dtype=self.dtype)
        self.valid = np.zeros((n, p), dtype=bool)
        for i, U in enumerate(model.actions):
            for a in range(p):
                b = a if a < len(U) else 0  # padding repeats the zero action, masked by ``valid``
                P[i, a] = U[b]
                sq[i, a] = model.sq[i][b]
            self.valid[i, : len(U)] = True
        self.P, self.sq = P, sq
        self.Pc = [np.ascontiguousarray(P[:, :, c]) for c in range(m)]  # action components, (N, p) each
        self.padded = not bool(np.all(self.valid))
        self.ar = np.arange(n)
        self.sqmax = np.array(model.sqmax, dtype=self.dtype)
        self.amax1 = np.array(model.amax1, dtype=float)
        E = np.array(model.edges, dtype=int).reshape(-1, 2)
        self.tails, self.heads = E[:, 0], E[:, 1]
        # slot j: every agent's j-th incident edge (ascending edge index, as Model.incident),
        # coefficient -1 for a tail (eta_p -= z_k), +1 for a head (eta_q += z_k)
        self.slots = []
        mm = np.arange(m)
        deg = max((len(inc) for inc in model.incident), default=0)
        for j in range(deg):
            rows = [(i, inc[j][0], -inc[j][1]) for i, inc in enumerate(model.incident) if len(inc) > j]
            ag = np.array([r[0] for r in rows], dtype=int)
            ed = np.array([r[1] for r in rows], dtype=int)
            co = np.array([r[2] for r in rows], dtype=self.dtype if self.exact else float)
            full = ag.size == n  # every agent has a j-th edge: no scatter needed
            self.slots.append((None if full else (ag[:, None] * m + mm).reshape(-1), (ed[:, None] * m + mm).reshape(-1),
                               np.repeat(co, m)))
        self.tails_f = (E[:, 0][:, None] * m + mm).reshape(-1)
        self.heads_f = (E[:, 1][:, None] * m + mm).reshape(-1)
        k = E.shape[0]
        ones = np.ones(k)
        adj = sp.coo_matrix((np.concatenate([ones, ones]), (np.concatenate([E[:, 0], E[:, 1]]),
                                                            np.concatenate([E[:, 1], E[:, 0]]))), shape=(n, n)).tocsr()
        adj.sum_duplicates()
        adj.data[:] = 1.0
        self.adj = adj
        deg_v = np.zeros(n)
        np.add.at(deg_v, E[:, 0], 1.0)
        np.add.at(deg_v, E[:, 1], 1.0)
        Bm = sp.coo_matrix((np.concatenate([ones, -ones]), (np.concatenate([E[:, 0], E[:, 1]]),
                                                            np.concatenate([np.arange(k), np.arange(k)]))), shape=(n, k))
        self.L = (Bm @ Bm.T).tocsr()  # L = B B^T (multi-edges counted as in the scalar code)
        self.deg = deg_v
        self.simple = len({(min(a, b), max(a, b)) for a, b in model.edges}) == k  # no multi-edges
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        perm = reverse_cuthill_mckee(adj, symmetric_mode=True)
        self.pos = np.empty(n, dtype=int)
        self.pos[perm] = np.arange(n)
        self._comp: tuple[bytes, Any] | None = None
        self.group_structs: dict[bytes, Any] = {}  # sim_sparse_mode's per-group structures (LRU)

    def zeros(self) -> np.ndarray:
        if self.exact:
            return np.full((self.n, self.m), self.model.zero, dtype=object)
        return np.zeros((self.n, self.m))

    def dot_actions(self, V: np.ndarray, Q: np.ndarray | None = None) -> np.ndarray:
        """<Q_{i,a}, V_i> for every agent and action (Q defaults to the actions), in sum() order."""
        Q = self.P if Q is None else Q
        acc = Q[:, :, 0] * V[:, None, 0]
        for c in range(1, self.m):
            acc = acc + Q[:, :, c] * V[:, None, c]
        return acc

    def gaps(self, eta: np.ndarray) -> np.ndarray:
        """||a||^2 - 2 <a, eta_i> for every a in U_i (padding: a copy of the zero action's gap)."""
        return self.sq - 2 * self.dot_actions(eta)

    def free_components(self, free: np.ndarray):
        """Components of the graph induced on the free agents: (idx, order, starts, lab).

        ``idx`` are the free agents (ascending), ``lab`` their component labels 0..c-1, and
        ``idx[order[starts[l]:starts[l + 1]]]`` the agents of component l.
        """
        import scipy.sparse as sp
        from scipy.sparse.csgraph import connected_components

        key = free.tobytes()
        if self._comp is not None and self._comp[0] == key:
            return self._comp[1]
        idx = np.nonzero(free)[0]
        both = free[self.tails] & free[self.heads]
        g = sp.coo_matrix((np.ones(int(both.sum())), (self.tails[both], self.heads[both])), shape=(self.n, self.n))
        _nc, lab = connected_components(g, directed=False)
        _u, lab = np.unique(lab[idx], return_inverse=True)
        order = np.argsort(lab, kind="stable")
        starts = np.searchsorted(lab[order], np.arange(_u.size + 1))
        out = (idx, order, starts, lab)
        self._comp = (key, out)
        return out

    def accumulate(self, X: np.ndarray) -> np.ndarray:
        """-(B (x) I)(B^T (x) I) X summed edge by edge in the scalar code's order (request, eta_rate)."""
        Xf = X.reshape(-1)
        z = Xf[self.tails_f] - Xf[self.heads_f]
        o = self.zeros().reshape(-1)
        for ag, ed, co in self.slots:
            if ag is None:
                o = o + co * z[ed]
            else:
                o[ag] = o[ag] + co * z[ed]
        return o.reshape(self.n, self.m)

    def laplacian_apply(self, U: np.ndarray) -> np.ndarray:
        """-(L (x) I) U by a sparse product (float; not in the scalar code's summation order)."""
        return -(self.L @ U)


def nearest_masks(sm: SparseModel, G: np.ndarray, eta: np.ndarray, forced: np.ndarray, opts: EventOptions) -> np.ndarray:
    """sim_events.nearest_sets as a boolean mask (N, p)."""
    mn = np.min(np.where(sm.valid, G, G[:, :1]), axis=1) if sm.padded else np.min(G, axis=1)
    gap = G - mn[:, None]
    if sm.exact:
        if opts.tie_atol != 0:
            raise ValueError("the sparse engine decides exact ties with tie_atol = 0 only")
        A = np.asarray(gap == 0, dtype=bool) | forced
    else:
        ee = eta[:, 0] * eta[:, 0]
        for c in range(1, sm.m):
            ee = ee + eta[:, c] * eta[:, c]
        sc = 1 + 2.0 * np.power(sm.sqmax * ee, 0.5) + sm.sqmax
        A = (gap <= (opts.tie_atol * sc)[:, None]) | (forced & (gap <= (opts.geometry_atol * sc)[:, None]))
    return A & sm.valid


def next_event(sm: SparseModel, G: np.ndarray, A: np.ndarray, s0: np.ndarray, D: np.ndarray,
               opts: EventOptions) -> tuple[Any, np.ndarray]:
    """sim_events._next_event (consensus): smallest tau > 0 and the hit mask (N, p)."""
    P0 = sm.P[sm.ar, s0]
    if sm.exact:
        rate = -2 * sm.dot_actions(D, P0[:, None, :] - sm.P)
    else:  # the same products and sums per component planes (contiguous (N, p) arrays)
        acc = (P0[:, 0, None] - sm.Pc[0]) * D[:, 0, None]
        for c in range(1, sm.m):
            acc = acc + (P0[:, c, None] - sm.Pc[c]) * D[:, c, None]
        rate = -2 * acc
    cand = sm.valid & ~A & (rate > 0)
    hits = np.zeros_like(A)
    if not np.any(cand):
        return None, hits
    r, c = np.nonzero(cand)
    f0 = G[r, c] - G[r, s0[r]]
    tc = f0 / rate[r, c]
    if sm.exact:
        best = min(tc)
        lim = best
    else:
        tc = np.maximum(tc.astype(float), 0.0)
        best = float(tc.min())
        lim = best + opts.time_atol * (1.0 + abs(best))
    sel = np.array([v <= lim for v in tc], dtype=bool) if sm.exact else tc <= lim
    hits[r[sel], c[sel]] = True
    return best, hits


def run_sparse(model: Model, x0: list[list[Any]], opts: EventOptions) -> Trace:
    """sim_events.run for the consensus loop with array scans (see module docstring)."""
    sm = SparseModel(model)
    exact = sm.exact
    tr = Trace()
    X = np.array(x0, dtype=sm.dtype).reshape(sm.n, sm.m)
    t: Any = 0 if exact else 0.0
    tr.times.append(t)
    tr.states.append(X)
    tr.kinds.append("start")
    forced = np.zeros((sm.n, sm.p), dtype=bool)
    prev: np.ndarray | None = None
    prevA: np.ndarray | None = None
    wtol = 0.0 if exact else opts.geometry_atol
    cache = GroupCache()
    gs = GlobalSystem(sm)
    rec = _Recorder(sm)
    while True:
        eta = sm.accumulate(X)
        G = sm.gaps(eta)
        A = nearest_masks(sm, G, eta, forced, opts)
        if exact:
            am = _exact_mode(sm, A, prev, wtol)
        else:
            am = global_mode(sm, gs, A, prev, wtol=wtol, gtol=wtol) if GLOBAL_SYSTEM else None
            if am is None:
                if prevA is None:
                    dirty = np.ones(sm.n, dtype=bool)
                else:
                    ch = np.any(A != prevA, axis=1).astype(float)
                    dirty = (ch + sm.adj @ ch) > 0
                am = consistent_mode_arrays(sm, A, prev, dirty, cache, wtol=wtol, gtol=wtol)
            else:
                cache.store(am.sup, am.W, None)  # not reusable by the per-group code's next event
                gs.events += 1
        prevA = A
        if am.is_zero():
            tr.status = "psi"
            tr.t_reached = t
            tr.kinds[-1] = "psi"
            tr.final_supports = tuple((0,) for _ in range(sm.n))
            break
        if tr.n_events >= opts.max_events:
            tr.status = "max_events"
            tr.message = (f"stopped after max_events={opts.max_events} events at t={float(t):.6g} "
                          "(possible Zeno accumulation of switches); the trajectory is valid up to there")
            break
        tr.modes.append(rec.mode(am))
        s0 = np.argmax(am.sup, axis=1) if rec.rc is None else rec.rc.low[rec.codes[-1]]
        tau, hits = next_event(sm, G, A, s0, am.D, opts)
        X, t, stop = advance(tr, X, t, tau, am.U, opts.t_end)
        if stop:
            break
        forced = hits
        prev = am.sup
    tr.codes = rec.codes
    tr.stats = {"groups_solved": cache.solved, "groups_reused": cache.reused, "global_events": gs.events,
                "global_solves": gs.solved}
    return tr


def _exact_mode(sm: SparseModel, A: np.ndarray, prev: np.ndarray | None, wtol: float) -> ArrayMode:
    """The scalar sim_modes.consistent_mode (exact arithmetic), converted to arrays."""
    Al = [tuple(int(a) for a in np.nonzero(row)[0]) for row in A]
    pref = None if prev is None else [tuple(int(a) for a in np.nonzero(row)[0]) for row in prev]
    md = consistent_mode(sm.model, (None, None), Al, wtol=wtol, gtol=wtol, prefer=pref)
    sup = np.zeros_like(A)
    W = np.full(A.shape, sm.model.zero, dtype=object)
    for i, (s, w) in enumerate(zip(md.supports, md.weights)):
        sup[i, list(s)] = True
        for a, v in zip(s, w):
            W[i, a] = v
    am = ArrayMode(sup, W, np.array(md.u, dtype=object).reshape(sm.n, sm.m),
                   np.array(md.d, dtype=object).reshape(sm.n, sm.m))
    am.scalar = md
    return am


class WeightRow(Sequence):
    """One interval's weights, per agent a tuple in support order, read from the weight array.

    Behaves like the tuple of tuples of the scalar engine (indexing, iteration, ==) without
    building N tuples per event.
    """

    __slots__ = ("_W", "_single", "_sup")

    def __init__(self, W: np.ndarray, sup: np.ndarray, recentred: bool, single: np.ndarray | None = None) -> None:
        self._W, self._sup = W, sup
        self._single = ((sup.sum(axis=1) == 1) if single is None else single) & (not recentred)

    def __len__(self) -> int:
        return self._W.shape[0]

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return tuple(self[j] for j in range(*i.indices(len(self))))
        if self._single[i]:
            return (1,)
        return tuple(float(self._W[i, a]) for a in np.nonzero(self._sup[i])[0])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Sequence) and tuple(self) == tuple(other)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return repr(tuple(self))


class _Recorder:
    """Per-interval supports as tuples, rebuilt only for agents whose support changed."""

    def __init__(self, sm: SparseModel) -> None:
        self.sm = sm
        self.sup: list[tuple[int, ...]] = []
        self.last: np.ndarray | None = None
        self.bits = (1 << np.arange(sm.p)).astype(np.int64)
        self.rc = RowCodes(sm.p) if sm.p <= MAX_BITS else None
        self.codes: list[np.ndarray] = []  # per interval: bit mask of each agent's support

    def mode(self, am: ArrayMode) -> Mode:
        code = (am.sup * self.bits).sum(axis=1) if self.rc is None else self.rc.code(am.sup)
        self.codes.append(code)
        scalar = getattr(am, "scalar", None)
        if scalar is not None:
            return Mode(scalar.supports, scalar.weights, am.U, am.D, scalar.tied)
        if self.last is None:
            rows = range(self.sm.n)
            self.sup = [()] * self.sm.n
        else:
            rows = np.nonzero(code != self.last)[0]
        for i in rows:
            self.sup[i] = tuple(int(a) for a in np.nonzero(am.sup[i])[0])
        self.last = code
        single = None if self.rc is None else self.rc.pop[code] == 1
        return Mode(tuple(self.sup), WeightRow(am.W, am.sup, am.recentred, single), am.U, am.D, ())


def advance(tr: Trace, X, t, tau, U, t_end):
    """Move the state X(t) along the velocity U to the next event (after tau) or to t_end, and
    record it in the trace; returns (X, t, stop) with stop True when the run ends there."""
    infinite = t_end is None
    if tau is None or (not infinite and t + tau >= t_end):
        if infinite:
            tr.status = "stationary"
            tr.message = "no further event: eta is constant from here on (the agents translate together)"
            tr.times.append(t)
            tr.states.append(X)
            tr.kinds.append("t_end")
            return X, t, True
        X = X + (t_end - t) * U
        tr.times.append(t_end)
        tr.states.append(X)
        tr.kinds.append("t_end")
        tr.status = "t_end"
        return X, t, True
    X = X + tau * U
    t = t + tau
    tr.times.append(t)
    tr.states.append(X)
    tr.kinds.append("event")
    tr.n_events += 1
    return X, t, False
