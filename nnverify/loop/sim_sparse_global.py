"""All sliding groups of an event in one banded system (private; the sparse engine's fast path).

The consistent velocity of :mod:`nnverify.loop.sim_sparse_mode` splits the free agents
(card A_i > 1) into the connected components ("groups") of the graph they induce and runs the
principal-pivoting search of sim_modes on each group, assembling and factorising each group's
sliding equations N^T (L_GG (x) I) N lam = N^T dbase on its own.  In a swarm most agents slide
in one giant group whose solution changes (globally: the inverse of L_GG is dense) at almost
every event, and the per-group bookkeeping (group structures, index arrays, one factorisation
per group and pivot step) costs a multiple of the factorisation itself.

Here the sliding equations of *every* group are one system over all agents, in one fixed
layout: agent i owns the unknowns pos(i) k .. pos(i) k + k - 1 (pos the bandwidth-reducing
order of the whole graph, k the largest number of unknowns of one agent), and unused slots
(fixed agents, agents with fewer unknowns) get a unit diagonal.  Two free agents joined by an
edge are in the same group, so this matrix is block diagonal by group, its band structure and
index arrays are computed once per k, and its banded Cholesky factor restricted to a group is
the group's own (the entries coupling two groups are exact zeros).  The search runs on all
groups at once: each pivot step evaluates every group with one factorisation and pivots every
inconsistent group on its own largest violation, i.e. each group follows exactly the sequence
of supports of the per-group search.

Whenever this path is not the plain case (a pivot at or below the singularity tolerance, a
support that would lose its last action, a repeated combination, every agent free, a
bandwidth beyond BAND_MAX) it returns None and the caller runs the per-group code of
sim_sparse_mode, which handles those cases (scalar least-norm fallbacks, recentring).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify.loop.sim_sparse_bits import MAX_BITS, RowCodes
from nnverify.loop.sim_sparse_mode import BAND_MAX, PIVOT_TOL, ArrayMode


class GlobalSystem:
    """Band layout of the sliding equations of all agents (per k, built on first use)."""

    def __init__(self, sm: Any) -> None:
        self.sm = sm
        n = sm.n
        self.n = n
        L = sm.L.tocoo()
        pos = sm.pos
        up = pos[L.row] <= pos[L.col]  # each unordered pair once, oriented along the band order
        self.I1, self.I2, self.co = L.row[up], L.col[up], L.data[up].astype(float)
        self.Lcsr = sm.L.tocsr()
        o = np.argsort(sm.tails, kind="stable")  # edges by tail: the rows of a CSR adjacency
        self.et, self.eh = sm.tails[o], sm.heads[o]
        self.eh32 = self.eh.astype(np.int32)
        self.rc = RowCodes(sm.p) if sm.p <= MAX_BITS else None  # None: always the per-group code
        self.Pc = [np.ascontiguousarray(sm.P[:, :, c]) for c in range(sm.m)]  # action components, (N, p) each
        self.Pflat = np.ascontiguousarray(sm.P.reshape(-1, sm.m))  # row i p + a: action a of agent i
        self.layouts: dict[int, tuple] = {}
        self.solved = 0  # factorisations
        self.events = 0  # events whose velocity this path computed

    def labels(self, free: np.ndarray) -> np.ndarray:
        """Component label of every free agent in the graph induced on the free agents (-1: fixed)."""
        import scipy.sparse as sp
        from scipy.sparse.csgraph import connected_components

        both = free[self.et] & free[self.eh]
        indptr = np.zeros(self.n + 1, dtype=np.int32)
        np.cumsum(np.bincount(self.et[both], minlength=self.n), out=indptr[1:])
        ind = self.eh32[both]
        g = sp.csr_matrix((np.ones(ind.size), ind, indptr), shape=(self.n, self.n))
        _nc, lab = connected_components(g, directed=True, connection="weak")
        return np.where(free, lab, -1)

    def layout(self, k: int):
        """Flat band positions (k, k, pairs) of the block entries (s, t) of every pair (the lower
        triangle of a diagonal block is sent to a scratch cell past the band), bandwidth, size."""
        hit = self.layouts.get(k)
        if hit is None:
            pos = self.sm.pos
            bw = (int((pos[self.I2] - pos[self.I1]).max(initial=0)) + 1) * k - 1
            size = self.n * k
            s = np.arange(k)[:, None, None]
            t = np.arange(k)[None, :, None]
            R = pos[self.I1][None, None, :] * k + s
            C = pos[self.I2][None, None, :] * k + t
            band = np.where(R <= C, (bw + R - C) * size + C, (bw + 1) * size)
            hit = self.layouts[k] = (band.reshape(-1), bw, size)
        return hit

    def solve(self, vr: np.ndarray, slot: np.ndarray, nd: list[np.ndarray], b: np.ndarray, k: int):
        """lam of the block-diagonal system (unknown v: agent vr[v], slot[v], direction with
        components nd[c][v]); None when not positive definite beyond the pivot tolerance or too wide."""
        from scipy.linalg.lapack import dpbtrf, dpbtrs

        band, bw, size = self.layout(k)
        if bw > BAND_MAX:
            return None
        m = self.sm.m
        NP = np.zeros((m * k, self.n))  # row c k + s, column i: component c of agent i's s-th direction
        for c in range(m):
            NP[c * k + slot, vr] = nd[c]
        X1 = [np.take(NP[r], self.I1) for r in range(m * k)]  # contiguous 1-D gathers
        X2 = [np.take(NP[r], self.I2) for r in range(m * k)]
        V = np.empty((k, k, self.I1.size))
        tmp = np.empty(self.I1.size)
        for s in range(k):
            for t in range(k):
                v = np.multiply(X1[s], X2[t], out=V[s, t])
                for c in range(1, m):
                    v += np.multiply(X1[c * k + s], X2[c * k + t], out=tmp)
                v *= self.co
        V = V.reshape(-1)
        scale = float(np.abs(V).max(initial=0.0))
        if scale == 0.0:
            return None
        store = np.zeros((bw + 1) * size + 1)
        store[band] = V
        ab = store[:-1].reshape(bw + 1, size)
        upos = self.sm.pos[vr] * k + slot
        pad = np.ones(size, dtype=bool)
        pad[upos] = False
        ab[bw, pad] = scale
        cb, info = dpbtrf(ab, lower=0, overwrite_ab=1)
        if info != 0 or float((cb[bw] ** 2).min()) <= PIVOT_TOL * scale:
            return None
        rhs = np.zeros(size)
        rhs[upos] = b
        x, info = dpbtrs(cb, rhs, lower=0, overwrite_b=1)
        if info != 0:
            return None
        self.solved += 1
        return x[upos]


def global_mode(sm: Any, gs: GlobalSystem, A: np.ndarray, prefer: np.ndarray | None, *, wtol: float,
                gtol: float) -> ArrayMode | None:
    """sim_sparse_mode.consistent_mode_arrays on all groups at once (float); None: use that code."""
    rc = gs.rc
    if rc is None:
        return None
    cA = rc.code(A)
    nA = rc.pop[cA]
    free = nA > 1
    if np.all(cA & 1) or not np.any(free) or np.all(free):
        return None  # Psi, no sliding, or the whole graph one group (recentring): the general code
    first = rc.low[cA]
    ar = sm.ar
    fixed_u = gs.Pflat[ar * A.shape[1] + first] * (~free)[:, None]
    D0 = -(gs.Lcsr @ fixed_u)
    if prefer is None:
        cc = cA
    else:
        cP = rc.code(prefer)
        keep = ((cP == cA) | (((cP & ~cA) == 0) & (nA > 3))) & free
        cc = np.where(keep, cP, cA)
    combo = rc.mask(cc)
    lab = None
    seen: set[bytes] = set()
    for _ in range(8 * int(free.sum()) + 8):
        key = cc.tobytes()
        if key in seen:
            return None
        seen.add(key)
        ev = _evaluate(sm, gs, A, combo, cc, free, D0, wtol=wtol, gtol=gtol)
        if ev is None:
            return None
        Wc, piv = ev
        if piv is None:  # every group consistent (a group's numbers do not depend on the others)
            break
        kind, r, a, sev = piv
        if np.all(r == r[0]):  # one agent: one group
            last = np.lexsort((a, r, kind, sev))[-1:]
        else:  # one pivot per inconsistent group: its largest (severity, kind, agent, action)
            if lab is None:
                lab = gs.labels(free)
            order = np.lexsort((a, r, kind, sev, lab[r]))
            gl = lab[r][order]
            last = order[np.nonzero(np.append(gl[1:] != gl[:-1], True))[0]]
        kk, rr, aa = kind[last], r[last], a[last]
        drop = kk == 0
        if np.any(rc.pop[cc[rr[drop]]] == 1):
            return None
        cc = cc.copy()
        cc[rr] ^= 1 << aa  # drop (kind 0) clears a set bit, add (kind 1) sets a clear one
        combo = combo.copy()
        combo[rr, aa] = ~drop
    else:
        return None
    return _finish(sm, rc, cA, cc, combo, Wc, free, wtol)


def _finish(sm, rc, cA, cc, combo, Wout, free, wtol) -> ArrayMode:
    """Supports and weights (sim_sparse_mode._clean on the free agents), u and eta'."""
    n, p = combo.shape
    multi = (rc.pop[cc] > 1)[:, None]
    keep = combo & ~(multi & (Wout <= wtol))
    Wk = np.where(keep, Wout, 0.0)
    tot = Wk @ np.ones(p)
    Wk = np.where(multi, Wk / np.where(tot > 0, tot, 1.0)[:, None], Wk)
    first = rc.low[cA]
    fixed = ~free
    sup = np.where(free[:, None], keep, False)
    sup[sm.ar[fixed], first[fixed]] = True
    W = np.where(free[:, None], Wk, 0.0)
    W[sm.ar[fixed], first[fixed]] = 1.0
    U = np.zeros((n, sm.m))
    for a in range(p):  # acc = 0 + w_1 a_1 + w_2 a_2 + ... in the support order (as sim_modes)
        U = U + W[:, a, None] * sm.P[:, a]
    return ArrayMode(sup, W, U, sm.accumulate(U))


def _evaluate(sm, gs: GlobalSystem, A, combo, cc, free, D0, *, wtol, gtol):
    """sim_sparse_mode._evaluate_arrays for every group: (clipped weights, pivots).

    The pivots are the arrays (kind, agent, action, severity) of all violations (kind 0 a
    negative weight, kind 1 a violating action), or None when there is none.
    """
    n, p = combo.shape
    m = sm.m
    ar = sm.ar
    rc = gs.rc
    s0 = rc.low[cc]
    s0f = ar * p + s0  # flat (agent, action) index of s_0
    S0 = gs.Pflat[s0f]
    dbase = D0 - gs.Lcsr @ (S0 * free[:, None])
    diff = [gs.Pc[c] - S0[:, c, None] for c in range(m)]  # a - s_0 per component, (N, p)
    vm = combo.copy()
    vm.reshape(-1)[s0f] = False
    flat = np.flatnonzero(vm)
    vr, va = flat // p, flat % p
    W = np.zeros((n, p))
    W[ar, s0] = 1.0
    d = dbase
    if vr.size:
        nd = [diff[c][vr, va] for c in range(m)]
        b = nd[0] * dbase[vr, 0]
        for c in range(1, m):
            b += nd[c] * dbase[vr, c]
        cnt = np.bincount(vr, minlength=n)
        slot = np.arange(vr.size) - (np.cumsum(cnt) - cnt)[vr]
        lam = gs.solve(vr, slot, nd, b, int(cnt.max()))
        if lam is None:
            return None
        W[vr, va] = lam
        W[ar, s0] = 1.0 - np.bincount(vr, weights=lam, minlength=n)
        y = np.empty((n, m))
        for c in range(m):
            y[:, c] = np.bincount(vr, weights=lam * nd[c], minlength=n)
        d = dbase - gs.Lcsr @ y
    multi = rc.pop[cc] > 1
    cm = combo & multi[:, None]
    negm = cm & (W < -wtol)
    Wp = np.where(cm, np.maximum(W, 0.0), W)
    tot = Wp @ np.ones(p)
    Wc = Wp / np.where(multi & (tot > 0), tot, 1.0)[:, None]  # x / 1.0 == x: single rows unchanged
    gv = diff[0] * d[:, 0, None]
    absd = np.abs(d[:, 0])
    for c in range(1, m):
        gv += diff[c] * d[:, c, None]
        absd += np.abs(d[:, c])
    lim = gtol * (1.0 + sm.amax1 * absd)
    viol = A & ~combo & (gv > lim[:, None])
    r0, a0 = np.nonzero(negm)
    r1, a1 = np.nonzero(viol)
    if r0.size == 0 and r1.size == 0:
        return Wc, None
    piv = (np.concatenate([np.zeros(r0.size, int), np.ones(r1.size, int)]), np.concatenate([r0, r1]),
           np.concatenate([a0, a1]), np.concatenate([-W[r0, a0], gv[r1, a1]]))
    return Wc, piv
