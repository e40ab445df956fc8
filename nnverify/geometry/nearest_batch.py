"""Batched float kernels of :mod:`nnverify.geometry.nearest` (brute force and cKDTree with tie detection).

Both kernels compute, for every query row ``eta``, the scores
``s_k = ||u_k||^2 - 2 <u_k, eta>`` (= ``||u_k - eta||^2 - ||eta||^2``) of the candidates, the float
minimiser ``a`` (smallest index among exact float minimisers), and the tolerance set
``T = {k : s_k <= s_a + atol * (1 + 2 max||u|| ||eta|| + ||u_a||^2)}``.  They return the smallest index
in ``T`` and whether ``|T| > 1`` (a tie).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

__all__ = ["brute_select", "resolve_workers", "tree_select"]

# working-set size of one brute-force block, in float64 entries (~2 MB: stays in cache)
BRUTE_BLOCK = 1 << 18
TREE_BLOCK = 1 << 16
TIE_K = 3
NARROW_P = 32  # up to this many actions the column-major kernel is used


def eta_scale(eta: np.ndarray, nv: np.ndarray) -> np.ndarray:
    """Scale of the rounding error of the scores ||u||^2 - 2<u, eta>: 2 max||u|| ||eta|| per row.

    (Not ||eta||^2: that grows faster than the scores' spread, so for ||eta|| >> ||u|| every
    action would be "tied" and far-away points would look like Psi.)
    """
    return 2.0 * np.sqrt(float(nv.max(initial=0.0))) * np.sqrt(np.einsum("ij,ij->i", eta, eta))


def resolve_workers(workers: int) -> int:
    """Number of threads: ``-1`` means every core."""
    return max(1, os.cpu_count() or 1) if workers == -1 else workers


def _brute_block(points_m2t, nv, eta, atol, idx_out, tied_out) -> None:
    """Row-major block: scores (r, p), reductions along rows (better for larger p)."""
    d = eta @ points_m2t  # scores s = ||u||^2 - 2 <u, eta>: one matmul against -2 U^T, one add
    d += nv
    a = d.argmin(axis=1)
    rows = np.arange(a.shape[0])
    dmin = d[rows, a]
    thr = dmin + atol * (1.0 + eta_scale(eta, nv) + nv[a])
    # tie iff the best *other* score is within the tolerance: a min-reduction, no mask
    d[rows, a] = np.inf
    tied = d.min(axis=1) <= thr if d.shape[1] > 1 else np.zeros(a.shape[0], dtype=bool)
    if tied.any():
        t = np.flatnonzero(tied)
        d[t, a[t]] = dmin[t]
        a[t] = (d[t] <= thr[t, None]).argmax(axis=1)  # first True = smallest tolerance-minimiser
    idx_out[:] = a
    tied_out[:] = tied


def _brute_block_narrow(points_m2, nv, eta, atol, idx_out, tied_out) -> None:
    """Column-major block for small p: scores (p, r); p elementwise passes beat numpy's
    reductions along a short last axis by 2-3x."""
    p = points_m2.shape[0]
    # einsum, not BLAS: a (p, m) x (m, r) product with tiny m makes OpenBLAS spin up threads,
    # which costs 10x on a busy machine
    D = np.einsum("pm,rm->pr", points_m2, eta)
    D += nv[:, None]
    best = D[0].copy()
    a = np.zeros(eta.shape[0], dtype=np.intp)
    for k in range(1, p):
        better = D[k] < best  # strict: equal scores keep the smaller index
        np.copyto(a, k, where=better)
        np.minimum(best, D[k], out=best)
    thr = best + atol * (1.0 + eta_scale(eta, nv) + nv[a])
    cnt = np.zeros(eta.shape[0], dtype=np.int32)
    for k in range(p):
        cnt += D[k] <= thr
    tied = cnt > 1
    if tied.any():
        t = np.flatnonzero(tied)
        a[t] = (D[:, t] <= thr[t]).argmax(axis=0)  # first True = smallest tolerance-minimiser
    idx_out[:] = a
    tied_out[:] = tied


def _parallel(blocks, fn, workers: int) -> None:
    if workers <= 1 or len(blocks) <= 1:
        for b in blocks:
            fn(b)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(fn, blocks))


def brute_select(points: np.ndarray, nv: np.ndarray, eta: np.ndarray, atol: float, *,
                 workers: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Brute force over all p candidates, in blocks that bound memory (numpy releases the GIL)."""
    n, p = eta.shape[0], points.shape[0]
    idx = np.empty(n, dtype=np.intp)
    tied = np.empty(n, dtype=bool)
    narrow = p <= NARROW_P
    points_m2t = np.ascontiguousarray(-2.0 * (points if narrow else points.T))
    kernel = _brute_block_narrow if narrow else _brute_block
    rows = max(1, BRUTE_BLOCK // max(p, 1))
    blocks = [(s, min(n, s + rows)) for s in range(0, n, rows)]

    def run(b):
        s, e = b
        kernel(points_m2t, nv, eta[s:e], atol, idx[s:e], tied[s:e])

    _parallel(blocks, run, workers)
    return idx, tied


def _scores(points, nv, eta, cand):
    c = points[cand]  # (r, k, m)
    return nv[cand] - 2.0 * np.einsum("rkm,rm->rk", c, eta)


def tree_select(tree, points: np.ndarray, nv: np.ndarray, eta: np.ndarray, atol: float, *,
                workers: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """cKDTree k=2 query; rows whose two nearest are tolerance-tied get a k=3 query, escalating
    (k=12, 48, ..., then brute force over all points) while the k-th is still tied.  Off ties the tree's nearest point is the
    unique float minimiser; on ties the scores of the candidates are recomputed as in the
    brute-force kernel, so both kernels make the same decisions."""
    n, p = eta.shape[0], points.shape[0]
    idx = np.empty(n, dtype=np.intp)
    tied = np.zeros(n, dtype=bool)
    for s in range(0, n, TREE_BLOCK):
        e = eta[s:s + TREE_BLOCK]
        dist, cand = tree.query(e, k=2, workers=workers)
        a = cand[:, 0]
        # squared distances differ by the same amount as the scores ||u||^2 - 2<u, eta>
        gap = dist[:, 1] ** 2 - dist[:, 0] ** 2
        tol = atol * (1.0 + eta_scale(e, nv) + nv[a])
        t = gap <= tol
        idx[s:s + e.shape[0]] = a
        if t.any():
            rt = np.flatnonzero(t)
            ia, ta = _resolve(tree, points, nv, e[rt], atol, workers=workers)
            idx[s + rt] = ia
            tied[s + rt] = ta
    return idx, tied


def _resolve(tree, points, nv, e, atol, *, workers: int, k: int = TIE_K):
    """Tie set of the rows ``e`` from their k nearest; rows whose k-th is still tied escalate
    to 4k nearest, then to brute force over all points."""
    p = points.shape[0]
    k = min(p, k)
    _, cand = tree.query(e, k=k, workers=workers)
    sc = _scores(points, nv, e, cand)
    j = sc.argmin(axis=1)
    rows = np.arange(e.shape[0])
    a = cand[rows, j]
    thr = sc[rows, j] + atol * (1.0 + eta_scale(e, nv) + nv[a])
    mask = sc <= thr[:, None]
    idx = np.where(mask, cand, p).min(axis=1)
    tied = np.count_nonzero(mask, axis=1) > 1
    full = mask[:, -1] & (k < p)  # the tie set may extend beyond the k nearest
    if full.any():
        rf = np.flatnonzero(full)
        if 4 * k < p:
            bi, bt = _resolve(tree, points, nv, e[rf], atol, workers=workers, k=4 * k)
        else:
            bi, bt = brute_select(points, nv, e[rf], atol, workers=1)
        idx[rf] = bi
        tied[rf] = bt
    return idx, tied
