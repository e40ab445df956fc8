"""The consistent velocity of the event-queue engine, re-solved only where it changed (private).

Same rule and the same principal-pivoting search as :func:`nnverify.loop.sim_sparse_global.global_mode`
(read it first): the free agents (card A_i > 1) slide with weights lam that solve the sliding
equations of their combination, N^T (L_GG (x) I) N lam = N^T dbase, every inconsistent group pivots
on its own largest violation (severity, kind, agent, action), started from the previous supports.
What differs is how much is recomputed at an event.

The sliding equation of an unknown (agent i, action a != s_0) says that the gap between a and s_0
stays constant: (a - s_0) . d_i = 0 with d = eta' = -(L (x) I) u.  The previous interval's raw
solution satisfies every equation whose row did not change; only the rows of agents whose
combination changed ("seeds") and of their neighbours have a residual r.  The correction delta of
M delta = r is solved on a window of free agents around the seeds (consecutive positions of the
bandwidth-reducing order, band Cholesky), the unknowns outside held fixed.  The window is accepted
when it holds whole groups (no free agent outside it is adjacent to it), or when the correction on
its two outer layers is below ``WINDOW_RTOL`` (2^-60) of its largest entry, i.e. far below the
rounding of the float solve itself; else it is doubled (up to the whole graph).  In a swarm the
correction of a local change decays geometrically along the graph, so the window, and the cost of an
event, do not grow with N.

Returns None (the caller then runs the full per-event code of sim_sparse, which handles these cases)
whenever the current engine leaves its one-system path: every agent free (recentring), a pivot at or
below the singularity tolerance, a support that would lose its last action, a repeated combination,
a band wider than BAND_MAX.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify.loop.sim_sparse_mode import BAND_MAX, PIVOT_TOL

WINDOW_RTOL = 2.0 ** -60  # correction on the window's outer layers, relative to its largest entry
WINDOW_MIN = 8  # smallest half-width (positions) of a window


def local_mode(q: Any, seeds: np.ndarray, check: np.ndarray, *, wtol: float, gtol: float) -> np.ndarray | None:
    """Pivot the combinations ``q.comb`` (changed at ``seeds``) to consistency; the agents touched.

    ``check`` are agents whose violations must be evaluated although their combination did not
    change (their nearest-action set did).  Updates q.comb, q.Wr (raw weights) and q.Uw (raw
    velocities) in place; returns the agents whose raw weights may have changed, or None.
    """
    rc = q.rc
    if q.nfree == q.n:
        return None
    touched = [np.asarray(seeds, dtype=np.int64)]
    moved = {int(i) for i in seeds}  # agents whose combination may differ from the event's start
    evaluated = np.unique(np.concatenate([np.asarray(check, dtype=np.int64), touched[0]]))
    seen: set[tuple] = set()
    work = np.asarray(seeds, dtype=np.int64)
    for _ in range(8 * q.nfree + 8):
        key = tuple(sorted((i, int(q.comb[i])) for i in moved))
        if key in seen:
            return None
        seen.add(key)
        if work.size:
            region = _window_solve(q, work)
            if region is None:
                return None
            touched.append(region[0])
            evaluated = np.union1d(evaluated, region[1])
        piv = _violations(q, evaluated, wtol=wtol, gtol=gtol)
        if piv is None:
            return np.unique(np.concatenate(touched))
        rr, aa, drop = _choose(q, *piv)
        if np.any(rc.pop[q.comb[rr[drop]]] == 1):
            return None
        q.comb[rr] ^= np.left_shift(1, aa)
        q.Wr[rr[drop], aa[drop]] = 0.0
        normalise_rows(q, rr)
        touched.append(rr)
        moved.update(rr.tolist())
        work = rr
    return None


def normalise_rows(q, R: np.ndarray) -> None:
    """Raw weights of the agents R restricted to their combinations, s_0's weight 1 - the others
    (u follows)."""
    if R.size == 0:
        return
    c = q.comb[R]
    s0 = q.rc.low[c]
    ar = np.arange(R.size)
    W = np.where(q.rc.mask(c), q.Wr[R], 0.0)
    W[ar, s0] = 0.0
    W[ar, s0] = 1.0 - W.sum(axis=1)
    q.Wr[R] = W
    q.Uw[R] = np.einsum("rp,rpm->rm", W, q.sm.P[R])


def _lap_rows(q, R: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """(L Y)_i for the agents R (padded neighbour lists of L, the diagonal included)."""
    return np.einsum("rd,rdm->rm", q.Lw[R], Y[q.Lnb[R]])


def _window(q, seeds: np.ndarray, half: int) -> np.ndarray:
    """Free agents whose position is within ``half`` of a seed's, in position order."""
    ps = np.sort(q.sm.pos[seeds])
    lo = np.maximum(ps - half, 0)
    hi = np.minimum(ps + half, q.n - 1)
    brk = np.nonzero(lo[1:] > hi[:-1] + 1)[0]  # merge overlapping ranges
    starts = np.concatenate([lo[:1], lo[brk + 1]])
    ends = np.concatenate([np.maximum.accumulate(hi)[brk], hi.max(initial=0)[None]])
    if starts.size == 1 and starts[0] == 0 and ends[0] == q.n - 1:
        posn = np.arange(q.n)
    else:
        posn = np.concatenate([np.arange(s, e + 1) for s, e in zip(starts.tolist(), ends.tolist())])
    wa = q.perm[posn]
    return wa[q.free[wa]]


def _window_solve(q, seeds: np.ndarray):
    """Solve the correction around ``seeds``; (agents whose weights changed, agents to evaluate)."""
    rc = q.rc
    hot = np.unique(np.concatenate([seeds, q.Lnb[seeds].reshape(-1)]))
    hot = hot[q.free[hot]]
    half = max(q.half, WINDOW_MIN, 2 * q.bwpos + 2)
    grown = False
    while True:
        wa = _window(q, seeds, half)
        if wa.size == 0:
            break
        cc = q.comb[wa]
        cnt = rc.pop[cc] - 1
        k = int(cnt.max())
        if k == 0:
            break
        res = _solve_window(q, wa, cc, k, hot)
        if res is None:
            return None
        vr, va, delta, ok = res
        if ok:
            before = q.Wr[wa]
            q.Wr[wa[vr], va] += delta
            ar = np.arange(wa.size)
            s0 = rc.low[cc]
            q.Wr[wa, s0[ar]] = 0.0
            q.Wr[wa, s0[ar]] = 1.0 - q.Wr[wa].sum(axis=1)
            moved = np.any(q.Wr[wa] != before, axis=1)  # corrections below the weights' rounding leave them as they are
            wa = wa[moved]
            q.Uw[wa] = np.einsum("wp,wpm->wm", q.Wr[wa], q.sm.P[wa])
            break
        half *= 2
        grown = True
    q.half = half if grown else max(WINDOW_MIN, half - half // 64)
    ch = np.concatenate([seeds, wa])
    ev = np.unique(np.concatenate([ch, q.Lnb[ch].reshape(-1)]))
    return ch, ev


def _solve_window(q, wa, cc, k, hot):
    """(rows, actions, delta, accepted) of M delta = r on the window ``wa``; None: singular/wide.

    M = N^T (L_WW (x) I) N over the unknowns (agent, action != s_0) in the window's position
    order (one unknown per slot, no padding), upper band storage; r = N^T d on the hot agents.
    ``k`` (the most unknowns of one agent) only bounds the bandwidth.
    """
    from scipy.linalg.lapack import dpbtrf, dpbtrs

    rc, sm = q.rc, q.sm
    w = wa.size
    ar = np.arange(w)
    s0 = rc.low[cc]
    msk = rc.mask(cc)
    msk[ar, s0] = False
    vr, va = np.nonzero(msk)
    nv = vr.size
    cnt = np.bincount(vr, minlength=w)
    start = np.cumsum(cnt) - cnt
    P = sm.P[wa]
    ND = P[vr, va] - P[vr, s0[vr]]  # (nv, m): a - s_0 of every unknown
    rank = q.rank
    rank[wa] = ar
    nb = q.Lnb[wa]
    rj = rank[nb]
    hr = rank[hot]
    rank[wa] = -1
    lw = q.Lw[wa]
    live = lw != 0
    I1, col = np.nonzero((rj >= ar[:, None]) & live)
    I2 = rj[I1, col]
    bnd = np.any((rj < 0) & live & q.free[nb], axis=1)
    c1, c2 = cnt[I1], cnt[I2]
    ne = c1 * c2
    pid = np.repeat(np.arange(I1.size), ne)
    off = np.arange(pid.size) - np.repeat(np.cumsum(ne) - ne, ne)
    c2p = c2[pid]
    u = start[I1][pid] + off // c2p
    v = start[I2][pid] + off % c2p
    up = u <= v
    u, v, pid = u[up], v[up], pid[up]
    V = lw[I1, col][pid] * np.einsum("em,em->e", ND[u], ND[v])
    scale = float(np.abs(V).max(initial=0.0))
    if scale == 0.0:
        return None
    bw = int((v - u).max(initial=0))
    if bw > BAND_MAX:
        return None
    ab = np.zeros((bw + 1, nv))
    ab[bw + u - v, v] = V
    cb, info = dpbtrf(ab, lower=0, overwrite_ab=1)
    if info != 0 or float((cb[bw] ** 2).min()) <= PIVOT_TOL * scale:
        return None
    ishot = np.zeros(w, dtype=bool)
    ishot[hr[hr >= 0]] = True
    hv = np.nonzero(ishot[vr])[0]  # unknowns of hot agents: the only nonzero residuals
    rhs = np.zeros(nv)
    if hv.size:
        d = -_lap_rows(q, wa[vr[hv]], q.Uw)
        rhs[hv] = np.einsum("hm,hm->h", ND[hv], d)
    delta, info = dpbtrs(cb, rhs, lower=0, overwrite_b=1)
    if info != 0:
        return None
    ok = True
    if np.any(bnd):
        shell = bnd.copy()
        inner = rj[bnd]
        shell[inner[inner >= 0]] = True
        big = float(np.abs(delta).max(initial=0.0))
        edge = float(np.abs(delta[shell[vr]]).max(initial=0.0))
        ok = edge <= WINDOW_RTOL * big
    return vr, va, delta, ok


def _violations(q, E: np.ndarray, *, wtol: float, gtol: float):
    """sim_sparse_global._evaluate's pivots restricted to the agents E: (kind, r, a, sev) or None."""
    rc = q.rc
    sm = q.sm
    cc = q.comb[E]
    multi = rc.pop[cc] > 1
    combo = rc.mask(cc)
    W = q.Wr[E]
    negm = combo & multi[:, None] & (W < -wtol)
    d = -_lap_rows(q, E, q.Uw)
    s0 = rc.low[cc]
    P = sm.P[E]
    diff = P - P[np.arange(E.size), s0][:, None, :]
    gv = np.einsum("epm,em->ep", diff, d)
    absd = np.abs(d).sum(axis=1)
    lim = gtol * (1.0 + sm.amax1[E] * absd)
    viol = rc.mask(q.cA[E]) & ~combo & (gv > lim[:, None])
    r0, a0 = np.nonzero(negm)
    r1, a1 = np.nonzero(viol)
    if r0.size == 0 and r1.size == 0:
        return None
    kind = np.concatenate([np.zeros(r0.size, int), np.ones(r1.size, int)])
    r = E[np.concatenate([r0, r1])]
    a = np.concatenate([a0, a1])
    sev = np.concatenate([-W[r0, a0], gv[r1, a1]])
    return kind, r, a, sev


def _choose(q, kind, r, a, sev):
    """One pivot per inconsistent group (its largest (severity, kind, agent, action)): rows, actions, drop."""
    if np.all(r == r[0]):
        last = np.lexsort((a, r, kind, sev))[-1:]
    else:
        lab = _labels(q, np.unique(r))
        lr = lab[np.searchsorted(np.unique(r), r)]
        order = np.lexsort((a, r, kind, sev, lr))
        gl = lr[order]
        last = order[np.nonzero(np.append(gl[1:] != gl[:-1], True))[0]]
    return r[last], a[last], kind[last] == 0


def _labels(q, agents: np.ndarray) -> np.ndarray:
    """Group (free component) label of each of ``agents`` (sorted, distinct): breadth-first search
    over the free agents from one of them until it has met all the others or is exhausted; the
    labelling of the whole graph when a search visits more than LOCAL_SEARCH agents."""
    lab: dict[int, int] = {}
    rest = agents.tolist()
    budget = LOCAL_SEARCH
    while rest:
        i = rest[0]
        targets = set(rest)
        seen = {i}
        found = {i}
        front = [i]
        while front and len(found) < len(targets):
            nxt = []
            for v in front:
                for j in q.nbrs[v]:
                    if j in seen or not q.free[j]:
                        continue
                    seen.add(j)
                    nxt.append(j)
                    if j in targets:
                        found.add(j)
            budget -= len(nxt)
            if budget < 0:
                return q.gs.labels(q.free)[agents]
            front = nxt
        for j in found:
            lab[j] = i
        rest = [j for j in rest if j not in found]
    return np.array([lab[int(i)] for i in agents])


LOCAL_SEARCH = 4096  # agents visited by _labels before it labels the whole graph
