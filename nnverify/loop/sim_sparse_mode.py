"""Array form of the consistent (Krasovskii) consensus velocity for the sparse engine (private).

Same rule as :mod:`nnverify.loop.sim_modes` (read its docstring first): at a switching state the
velocity solves the variational inequality of min 1/2 u^T (L (x) I) u over prod conv(A_i); the
free agents (card A_i > 1) are split into the connected components of the graph they induce and
each component ("group") is solved on its own by the same principal-pivoting search, started
from the previous supports.  What differs is only how each step is computed:

* the sliding equations of a group, N^T (L_GG (x) I) N lam = N^T dbase (N the directions
  a - s_0 of the supports, L_GG the principal submatrix of L on the group), are assembled as a
  sparse matrix and factorised by scipy.sparse.linalg.splu (dense LAPACK for small systems)
  instead of a dense pure-Python elimination;
* a group none of whose agents (or neighbours) changed its nearest-action set since the last
  event is not solved again: its solution is a function of (A_G, the fixed neighbours' actions)
  only, because L_GG is positive definite when an edge leaves the (connected) group G, so the
  strictly convex QP has one minimiser u_G, and the weights are unique when every support is
  affinely independent.  Groups where that argument fails (no edge leaving the group, e.g. the
  whole graph; an agent with more than m + 1 tied actions; a singular system) are always solved
  again.

Float mode only; exact mode keeps the scalar code of sim_modes (see sim_sparse).  A singular
system or an exhausted pivoting search falls back to the scalar code of sim_modes for that group.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from nnverify.errors import SolverFailure
from nnverify.loop.sim_modes import _evaluate, _recentre, _search_group
from nnverify.tolerances import PIVOT_RTOL

PIVOT_TOL = PIVOT_RTOL  # relative pivot tolerance of the sliding equations (the one sim_modes uses)
DENSE_MAX = 48  # groups with at most this many unknowns are solved densely (LAPACK)
BAND_MAX = 96  # banded Cholesky up to this bandwidth (in unknowns), sparse LU beyond


@dataclass
class ArrayMode:
    """A consistent velocity in array form: support mask, weights, u and eta' = -(L (x) I) u."""

    sup: np.ndarray  # (N, p) bool
    W: np.ndarray  # (N, p) float, weight of action a of agent i (0 off the support)
    U: np.ndarray  # (N, m)
    D: np.ndarray  # (N, m)
    recentred: bool = False

    def is_zero(self) -> bool:
        return bool(np.all(self.sup[:, 0]) and not np.any(self.sup[:, 1:]))


class GroupCache:
    """The previous event's mode and which agents' group solution may be reused."""

    def __init__(self) -> None:
        self.sup: np.ndarray | None = None
        self.W: np.ndarray | None = None
        self.reusable: np.ndarray | None = None  # per agent: its group's solution was unique
        self.solved = 0
        self.reused = 0

    def store(self, sup: np.ndarray, W: np.ndarray, reusable: np.ndarray | None) -> None:
        self.sup, self.W, self.reusable = sup, W, reusable


def consistent_mode_arrays(sm: Any, A: np.ndarray, prefer: np.ndarray | None, dirty: np.ndarray,
                           cache: GroupCache, *, wtol: float, gtol: float,
                           max_combinations: int = 50000) -> ArrayMode:
    """The mode of sim_modes.consistent_mode for the nearest-action masks ``A`` (float).

    ``prefer`` is the previous interval's support mask (None at the start); ``dirty[i]`` is True
    when agent i or a neighbour changed its nearest-action set since the previous event.  A group
    without dirty agents is the same set of agents as at the previous event (its members and
    their neighbours kept their sets, hence their free/fixed status), with the same data.
    """
    n, p = A.shape
    nA = A.sum(axis=1)
    if np.all(A[:, 0]):  # u = 0 is consistent: the state is in Psi
        sup = np.zeros_like(A)
        sup[:, 0] = True
        W = sup.astype(float)
        Z = np.zeros((n, sm.m))
        cache.store(sup, W, None)
        return ArrayMode(sup, W, Z, Z.copy())
    free = nA > 1
    first = np.argmax(A, axis=1)
    sup = np.zeros_like(A)
    sup[sm.ar, first] = True
    W = sup.astype(float)
    U0 = np.where(free[:, None], 0.0, sm.P[sm.ar, first])
    if not np.any(free):
        cache.store(sup, W, None)
        return ArrayMode(sup, W, U0, sm.accumulate(U0))
    D0 = sm.laplacian_apply(U0)  # eta' of the fixed agents' actions: only the groups' solves read it
    budget = [max_combinations]
    idx, order, starts, lab = sm.free_components(free)
    reusable = np.zeros(n, dtype=bool)
    if cache.reusable is None:
        need = np.ones(idx.size, dtype=bool)
    else:
        need = dirty[idx] | ~cache.reusable[idx]
        keep = idx[~np.isin(lab, np.unique(lab[need]))]
        sup[keep], W[keep] = cache.sup[keep], cache.W[keep]
        reusable[keep] = True
        cache.reused += int(starts.size - 1 - np.unique(lab[need]).size)
    degenerate = nA > sm.m + 1
    for lb in np.unique(lab[need]):
        grp = idx[np.sort(order[starts[lb]:starts[lb + 1]])]
        gsup, gW, unique = _solve_group(sm, A, grp, D0, prefer, wtol=wtol, gtol=gtol, budget=budget)
        cache.solved += 1
        sup[grp] = gsup
        W[grp] = gW
        if unique and not np.any(degenerate[grp]):
            reusable[grp] = True
    U = np.zeros((n, sm.m))
    for a in range(p):  # acc = 0 + w_1 a_1 + w_2 a_2 + ... in the support order (as sim_modes)
        U = U + W[:, a, None] * sm.P[:, a]
    D = sm.accumulate(U)
    cache.store(sup, W, reusable)
    if np.all(free):
        rec = _recentre_arrays(sm, A, sup, U, D, wtol)
        if rec is not None:
            sup, W, U = rec
            cache.store(sup, W, None)
            return ArrayMode(sup, W, U, D, recentred=True)
    return ArrayMode(sup, W, U, D)


def _solve_group(sm, A, grp, D0, prefer, *, wtol, gtol, budget):
    """Principal pivoting of sim_modes._search_group on one group: (sup, W, unique).

    ``unique`` is False when the scalar fallback was needed (singular system or exhausted
    pivoting); such a solution is not reused at the next event.
    """
    g = grp.size
    Ag = A[grp]
    nA = Ag.sum(axis=1)
    if prefer is None:
        start = Ag.copy()
    else:
        pg = prefer[grp]
        same = np.all(pg == Ag, axis=1)
        subset = np.all(~pg | Ag, axis=1) & (nA > 3)
        start = np.where((same | subset)[:, None], pg, Ag)
    grpdata = _group_data(sm, A, grp, D0)
    combo = start
    seen: set[bytes] = set()
    for _ in range(8 * g + 8):
        k = combo.tobytes()
        if k in seen:
            break
        seen.add(k)
        budget[0] -= 1
        ev = _evaluate_arrays(sm, grpdata, Ag, combo, wtol=wtol, gtol=gtol)
        if ev is None:
            break
        Wc, choice = ev
        if choice is None:
            keep, W = _clean(combo, Wc, wtol)
            return keep, W, not grpdata.singular and grpdata.boundary
        kind, r, a = choice
        combo = combo.copy()
        if kind == 0:
            if combo[r].sum() == 1:
                break
            combo[r, a] = False
        else:
            combo[r, a] = True
    keep, W = _scalar_group(sm, A, grp, D0, prefer, wtol=wtol, gtol=gtol, budget=budget)
    return keep, W, False


STRUCT_CACHE = 16  # group structures kept (a group's agents often recur a few events later)


def _group_data(sm, A, grp, D0) -> _GroupData:
    """The structure of the group ``grp`` (cached by its agents) with this event's data."""
    key = grp.tobytes()
    cache = sm.group_structs
    gd = cache.pop(key, None)
    if gd is None:
        gd = _GroupData(sm, grp)
        if len(cache) >= STRUCT_CACHE:
            cache.pop(next(iter(cache)))
    cache[key] = gd
    gd.A, gd.D0full, gd.D0, gd.singular = A, D0, D0[grp], False
    return gd


class _GroupData:
    """Per-group constants: L_GG (the principal submatrix of L on the group) as an edge list,
    and the pairs of (agent, action) slots that can meet in N^T (L_GG (x) I) N."""

    def __init__(self, sm, grp) -> None:
        self.grp = grp
        self.A = self.D0full = self.D0 = None
        self.singular = False
        g = grp.size
        loc = np.full(sm.n, -1)
        loc[grp] = np.arange(g)
        inside = (loc[sm.tails] >= 0) & (loc[sm.heads] >= 0)
        self.ei, self.ej = loc[sm.tails[inside]], loc[sm.heads[inside]]
        self.deg = sm.deg[grp]
        self.pos = sm.pos[grp]  # bandwidth-reducing order of the agents (reverse Cuthill-McKee)
        # an edge leaving the group makes L_GG positive definite (the group is connected), so the
        # group's solution is unique; without one (a whole connected component) it is not reused
        indeg = np.bincount(self.ei, minlength=g) + np.bincount(self.ej, minlength=g)
        self.boundary = bool(np.any(self.deg > indeg))
        self.P = sm.P[grp]
        self.amax1 = sm.amax1[grp]
        self.ar = np.arange(g)
        self.m = sm.m
        self.simple = sm.simple
        self._pairs = None
        self._blocks: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def block_index(self, k: int):
        """Row, column (upper triangle) and flat block index of the k x k blocks of pairs()."""
        hit = self._blocks.get(k)
        if hit is None:
            rank, I1, I2, _co, _g = self.pairs()
            ia, ib = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
            R = ((rank[I1] * k)[:, None, None] + ia).reshape(-1)
            C = ((rank[I2] * k)[:, None, None] + ib).reshape(-1)
            up = np.nonzero(R <= C)[0]
            R, C = R[up], C[up]
            bw = int((C - R).max(initial=0))
            n = self.ar.size * k
            band = (bw + R - C) * n + C  # flat index into the (bw + 1, n) upper band storage
            hit = self._blocks[k] = (R, C, up, bw, band)
        return hit

    def lap(self, Y: np.ndarray) -> np.ndarray:
        """L_GG Y for Y (g, m): deg_i y_i minus the in-group neighbours."""
        g = self.grp.size
        out = self.deg[:, None] * Y
        if self.ei.size:
            for c in range(Y.shape[1]):
                out[:, c] -= np.bincount(self.ei, weights=Y[self.ej, c], minlength=g)
                out[:, c] -= np.bincount(self.ej, weights=Y[self.ei, c], minlength=g)
        return out

    def pairs(self):
        """Agent pairs (i, j, L_GG[i, j]) with rank(i) <= rank(j): the diagonal and in-group edges,
        ``rank`` the position in the bandwidth-reducing order."""
        if self._pairs is None:
            rank = np.empty(self.ar.size, dtype=int)
            rank[np.argsort(self.pos, kind="stable")] = self.ar
            lo = rank[self.ei] <= rank[self.ej]
            i1 = np.where(lo, self.ei, self.ej)
            i2 = np.where(lo, self.ej, self.ei)
            self._pairs = (rank, np.concatenate([self.ar, i1]), np.concatenate([self.ar, i2]),
                           np.concatenate([self.deg, -np.ones(i1.size)]), self.ar.size)
        return self._pairs


def _evaluate_arrays(sm, gd: _GroupData, Ag, combo, *, wtol, gtol):
    """sim_modes._evaluate for the support mask ``combo``: (clipped weights, pivot) or None.

    The pivot is None when the supports are consistent, else (kind, r, a) of the largest
    violation, ordered as max((severity, kind, r, a)) in sim_modes (kind 0 drops a negative
    weight, kind 1 adds a violating action).
    """
    g, p = combo.shape
    s0 = np.argmax(combo, axis=1)
    S0 = gd.P[gd.ar, s0]
    dbase = gd.D0 - gd.lap(S0)
    vm = combo.copy()
    vm[gd.ar, s0] = False
    vr, va = np.nonzero(vm)
    W = np.zeros((g, p))
    W[gd.ar, s0] = 1.0
    d = dbase
    diff = gd.P - S0[:, None, :]  # (g, p, m): a - s_0 for every slot
    if vr.size:
        nd = diff[vr, va]
        b = (nd * dbase[vr]).sum(axis=1)
        lam = _solve(gd, vr, nd, b)
        if lam is None:
            gd.singular = True
            return _scalar_evaluate(sm, gd, Ag, combo, wtol=wtol, gtol=gtol)
        W[vr, va] = lam
        W[gd.ar, s0] = 1.0 - np.bincount(vr, weights=lam, minlength=g)
        y = np.zeros((g, sm.m))
        for c in range(sm.m):
            y[:, c] = np.bincount(vr, weights=lam * nd[:, c], minlength=g)
        d = dbase - gd.lap(y)
    multi = combo.sum(axis=1) > 1
    negm = combo & multi[:, None] & (W < -wtol)
    Wc = np.where(multi[:, None] & combo, np.maximum(W, 0.0), W)
    tot = Wc.sum(axis=1)
    scale = np.where(multi & (tot > 0), tot, 1.0)
    Wc = np.where(multi[:, None], Wc / scale[:, None], Wc)
    cand = Ag & ~combo
    if np.any(cand):
        gv = diff[:, :, 0] * d[:, None, 0]
        for c in range(1, sm.m):
            gv = gv + diff[:, :, c] * d[:, None, c]
        lim = gtol * (1.0 + gd.amax1 * np.abs(d).sum(axis=1))
        viol = cand & (gv > lim[:, None])
    else:
        viol = cand
        gv = None
    if not np.any(negm) and not np.any(viol):
        return Wc, None
    rows, sev, kinds, acts = [], [], [], []
    if np.any(negm):
        r, a = np.nonzero(negm)
        rows.append(r), acts.append(a), sev.append(-W[r, a]), kinds.append(np.zeros(r.size, int))
    if np.any(viol):
        r, a = np.nonzero(viol)
        rows.append(r), acts.append(a), sev.append(gv[r, a]), kinds.append(np.ones(r.size, int))
    R, S, K, Aa = (np.concatenate(v) for v in (rows, sev, kinds, acts))
    j = np.lexsort((Aa, R, K, S))[-1]  # max over (severity, kind, r, a)
    return Wc, (int(K[j]), int(R[j]), int(Aa[j]))


def _solve(gd: _GroupData, vr, nd, b):
    """lam of M lam = b, M = N^T (L_GG (x) I) N; None when (numerically) singular.

    M is assembled in blocks L_ij N_i^T N_j (k x k, k = the largest number of unknowns of one
    agent; missing unknowns are padded with a unit diagonal), the agents in the bandwidth-reducing
    order.  Singular means a pivot <= PIVOT_TOL * max|M| (the rule of sim_core.solve_linear):
    LU with partial pivoting for small systems, banded Cholesky (M is positive semidefinite) or,
    when the bandwidth is large, sparse LU.
    """
    import scipy.linalg as sla

    g = gd.grp.size
    nv = vr.size
    cnt = np.bincount(vr, minlength=g)
    slot = np.arange(nv) - (np.cumsum(cnt) - cnt)[vr]
    k = int(cnt.max())
    NP = np.zeros((g, k, gd.m))
    NP[vr, slot] = nd
    rank, I1, I2, CO, _g = gd.pairs()
    A1, A2 = NP[I1], NP[I2]
    blk = A1[:, :, None, 0] * A2[:, None, :, 0]
    for c in range(1, gd.m):
        blk = blk + A1[:, :, None, c] * A2[:, None, :, c]
    blk = CO[:, None, None] * blk
    scale = float(np.abs(blk).max(initial=0.0))
    if scale == 0.0:
        return None
    R, C, up, bw, band = gd.block_index(k)
    V = blk.reshape(-1)[up]
    pos = rank[vr] * k + slot
    n = g * k
    pad = np.ones(n, dtype=bool)
    pad[pos] = False
    pidx = np.nonzero(pad)[0]  # padding unknowns: unit (times scale) diagonal
    rhs = np.zeros(n)
    rhs[pos] = b
    if n <= DENSE_MAX:
        M = np.zeros((n, n))
        np.add.at(M, (R, C), V)
        M[pidx, pidx] = scale
        M = M + np.triu(M, 1).T
        with warnings.catch_warnings():  # an exactly singular M is reported by the pivot test below
            warnings.simplefilter("ignore", sla.LinAlgWarning)
            lu, piv = sla.lu_factor(M, check_finite=False)
        if float(np.abs(np.diag(lu)).min()) <= PIVOT_TOL * scale:
            return None
        return sla.lu_solve((lu, piv), rhs, check_finite=False)[pos]
    if bw <= BAND_MAX:
        ab = np.zeros((bw + 1, n))
        if gd.simple:  # every (R, C) once: no multi-edges
            ab.reshape(-1)[band] = V
        else:
            np.add.at(ab.reshape(-1), band, V)
        ab[bw, pidx] = scale
        try:
            cb = sla.cholesky_banded(ab, lower=False, check_finite=False)
        except np.linalg.LinAlgError:
            return None
        if float((cb[-1] ** 2).min()) <= PIVOT_TOL * scale:
            return None
        return sla.cho_solve_banded((cb, False), rhs, check_finite=False)[pos]
    R, C, V = np.concatenate([R, pidx]), np.concatenate([C, pidx]), np.concatenate([V, np.full(pidx.size, scale)])
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    off = R != C
    M = sp.csc_matrix((np.concatenate([V, V[off]]), (np.concatenate([R, C[off]]), np.concatenate([C, R[off]]))),
                      shape=(n, n))
    try:
        lu = splu(M, diag_pivot_thresh=1.0)
    except RuntimeError:  # exactly singular
        return None
    if float(np.abs(lu.U.diagonal()).min()) <= PIVOT_TOL * scale:
        return None
    return lu.solve(rhs)[pos]


def _clean(combo, Wc, wtol):
    """Drop tied-but-unused actions (weight <= wtol) of sliding agents and renormalise."""
    multi = combo.sum(axis=1) > 1
    keep = combo & ~(multi[:, None] & (Wc <= wtol))
    W = np.where(keep, Wc, 0.0)
    tot = W.sum(axis=1)
    W = np.where(multi[:, None], W / np.where(tot > 0, tot, 1.0)[:, None], W)
    return keep, W


# -- fallbacks to the scalar code of sim_modes -------------------------------------------------

def _scalar_inputs(sm, A, grp, D0):
    model = sm.model
    Al = {int(i): tuple(int(a) for a in np.nonzero(A[i])[0]) for i in grp}
    d0 = {int(i): [float(v) for v in D0[i]] for i in grp}
    resp = {(j, a): model.action_response((None, None), j, a) for j in Al for a in Al[j]}
    return Al, d0, resp


def _scalar_evaluate(sm, gd, Ag, combo, *, wtol, gtol):
    """sim_modes._evaluate (dense, scalar; least-norm on singular systems) for one combination."""
    model = sm.model
    Al, d0, resp = _scalar_inputs(sm, gd.A, gd.grp, gd.D0full)
    cb = tuple(tuple(int(a) for a in np.nonzero(row)[0]) for row in combo)
    ev = _evaluate(model, Al, [int(i) for i in gd.grp], cb, d0, resp, wtol=wtol, gtol=gtol)
    if ev is None:
        return None
    wts, negs, viols = ev
    W = np.zeros(combo.shape)
    for r, (s, w) in enumerate(zip(cb, wts)):
        W[r, list(s)] = [float(v) for v in w]
    cand = [(sev, 0, r, a) for sev, r, a in negs] + [(sev, 1, r, a) for sev, r, a in viols]
    if not cand:
        return W, None
    _sev, kind, r, a = max(cand)
    return W, (kind, r, a)


def _scalar_group(sm, A, grp, D0, prefer, *, wtol, gtol, budget):
    model = sm.model
    Al, d0, resp = _scalar_inputs(sm, A, grp, D0)
    pref = None
    if prefer is not None:
        pref = {int(i): tuple(int(a) for a in np.nonzero(prefer[i])[0]) for i in grp}
    found = _search_group(model, Al, [int(i) for i in grp], d0, resp, pref, wtol=wtol, gtol=gtol, budget=budget)
    if found is None:
        raise SolverFailure(
            f"no consistent (Krasovskii) velocity found for agents {[int(i) for i in grp]} with nearest-action "
            f"sets {[Al[int(i)] for i in grp]}; float tolerances too tight or data degenerate (try exact=True)")
    p = A.shape[1]
    sup = np.zeros((grp.size, p), bool)
    W = np.zeros((grp.size, p))
    for r, i in enumerate(grp):
        s, w = found[int(i)]
        sup[r, list(s)] = True
        W[r, list(s)] = [float(v) for v in w]
    return _clean(sup, W, wtol)


def _recentre_arrays(sm, A, sup, U, D, wtol):
    """sim_modes._recentre (every agent tied) on lists; back to arrays."""
    model = sm.model
    lim = -wtol * (1.0 + sm.amax1 * np.abs(D).sum(axis=1))  # gtol == wtol in the event loop
    s0 = np.argmax(sup, axis=1)
    diff = sm.P - sm.P[sm.ar, s0][:, None, :]
    keep = A & (sup | (np.einsum("npm,nm->np", diff, D) >= lim[:, None]))
    keep = np.where((A.sum(axis=1) == 1)[:, None], A, keep)
    tied = [tuple(int(a) for a in np.nonzero(row)[0]) for row in keep]
    rec = _recentre(model, U.tolist(), tied, False, wtol)
    if rec is None:
        return None
    s, w, un = rec
    supm = np.zeros_like(sup)
    Wn = np.zeros(sup.shape)
    for i, (si, wi) in enumerate(zip(s, w)):
        supm[i, list(si)] = True
        Wn[i, list(si)] = [float(v) for v in wi]
    return supm, Wn, np.array(un, dtype=float)
