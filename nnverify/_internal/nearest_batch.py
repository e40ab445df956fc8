"""Batched float kernels of :mod:`nnverify.nearest` (brute force and cKDTree with tie detection).

Both kernels compute, for every query row ``eta``, the scores
``s_k = ||u_k||^2 - 2 <u_k, eta>`` (= ``||u_k - eta||^2 - ||eta||^2``) of the candidates, the float
minimiser ``a`` (smallest index among exact float minimisers), and the tolerance set
``T = {k : s_k <= s_a + atol * (1 + ||eta||^2 + ||u_a||^2)}``.  They return the smallest index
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
TIE_K = 8


def resolve_workers(workers: int) -> int:
    """Number of threads: ``-1`` means every core."""
    return max(1, os.cpu_count() or 1) if workers == -1 else workers


def _brute_block(points_t, nv, eta, atol, idx_out, tied_out) -> None:
    d = eta @ points_t
    d *= -2.0
    d += nv
    a = d.argmin(axis=1)
    rows = np.arange(a.shape[0])
    thr = d[rows, a] + atol * (1.0 + np.einsum("ij,ij->i", eta, eta) + nv[a])
    mask = d <= thr[:, None]
    tied = np.count_nonzero(mask, axis=1) > 1
    if tied.any():
        a[tied] = mask[tied].argmax(axis=1)  # first True = smallest tolerance-minimiser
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
    points_t = np.ascontiguousarray(points.T)
    rows = max(1, BRUTE_BLOCK // max(p, 1))
    blocks = [(s, min(n, s + rows)) for s in range(0, n, rows)]

    def run(b):
        s, e = b
        _brute_block(points_t, nv, eta[s:e], atol, idx[s:e], tied[s:e])

    _parallel(blocks, run, workers)
    return idx, tied


def _scores(points, nv, eta, cand):
    c = points[cand]  # (r, k, m)
    return nv[cand] - 2.0 * np.einsum("rkm,rm->rk", c, eta)


def tree_select(tree, points: np.ndarray, nv: np.ndarray, eta: np.ndarray, atol: float, *,
                workers: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """cKDTree k=2 query; rows whose two nearest are tolerance-tied get a k=8 query and, if the
    8th is still tied, brute force over all points."""
    n, p = eta.shape[0], points.shape[0]
    idx = np.empty(n, dtype=np.intp)
    tied = np.zeros(n, dtype=bool)
    for s in range(0, n, TREE_BLOCK):
        e = eta[s:s + TREE_BLOCK]
        _, cand = tree.query(e, k=2, workers=workers)
        sc = _scores(points, nv, e, cand)
        second = sc[:, 1] < sc[:, 0]
        rows = np.arange(e.shape[0])
        a = cand[rows, second.astype(np.intp)]
        smin = np.minimum(sc[:, 0], sc[:, 1])
        tol = atol * (1.0 + np.einsum("ij,ij->i", e, e) + nv[a])
        t = np.abs(sc[:, 1] - sc[:, 0]) <= tol
        idx[s:s + e.shape[0]] = a
        if t.any():
            rt = np.flatnonzero(t)
            ia, ta = _resolve(tree, points, nv, e[rt], atol, workers=workers)
            idx[s + rt] = ia
            tied[s + rt] = ta
    return idx, tied


def _resolve(tree, points, nv, e, atol, *, workers: int):
    p = points.shape[0]
    k = min(p, TIE_K)
    _, cand = tree.query(e, k=k, workers=workers)
    sc = _scores(points, nv, e, cand)
    j = sc.argmin(axis=1)
    rows = np.arange(e.shape[0])
    a = cand[rows, j]
    thr = sc[rows, j] + atol * (1.0 + np.einsum("ij,ij->i", e, e) + nv[a])
    mask = sc <= thr[:, None]
    idx = np.where(mask, cand, p).min(axis=1)
    tied = np.count_nonzero(mask, axis=1) > 1
    full = mask[:, -1] & (k < p)  # the tie set may extend beyond the k nearest
    if full.any():
        rf = np.flatnonzero(full)
        bi, bt = brute_select(points, nv, e[rf], atol, workers=1)
        idx[rf] = bi
        tied[rf] = bt
    return idx, tied
