"""Float search for action sets with a small delta / margin (the guide; exact checks follow).

delta / margin = 1 / (r(conv U) * r(conv Q)) with q_j = 2 u_j / ||u_j||^2 (the margin is the
inradius r(conv U) around 0; the Voronoi cell V_U(0) = {x : <q_j, x> <= 1} is the polar of
conv Q, so delta = 1 / r(conv Q)).  Both inradii are minima over the facets of a convex hull,
and a facet through the rows G (m x m) is at distance 1 / ||G^{-1} 1|| from 0, a smooth
function of G.  The search maximises a soft minimum of log r(conv U) + log r(conv Q) by
projected gradient ascent on the sphere of radius R (the free actions keep the norm R), from
seeded multi-starts, with a count-based budget: the result depends on the inputs and the seed
only.
"""

from __future__ import annotations

import math

import numpy as np
from nnverify.tolerances import DESIGN_DISTINCT_RTOL, DESIGN_STEP_RTOL

_TAU0 = 0.02  # initial soft-min temperature, relative to R (tuned on the known 3-D coverings)

__all__ = ["deep_hole", "float_ratio", "greedy_fill", "local_search"]


def _facets(P: np.ndarray):
    """Facet index tuples of conv(P) and their distances from 0 (None: 0 is not interior)."""
    from scipy.spatial import ConvexHull, QhullError

    m = P.shape[1]
    if P.shape[0] < m + 1:
        return None
    if m == 1:
        lo, hi = int(np.argmin(P[:, 0])), int(np.argmax(P[:, 0]))
        if not (P[lo, 0] < 0 < P[hi, 0]):
            return None
        return np.array([[lo], [hi]]), np.array([-P[lo, 0], P[hi, 0]])
    try:
        hull = ConvexHull(P)
    except (QhullError, ValueError):
        return None
    off = -hull.equations[:, -1]
    if not np.all(off > DESIGN_DISTINCT_RTOL * max(1.0, float(np.abs(P).max()))):
        return None
    return hull.simplices, off


def _inradius_grad(P: np.ndarray, tau: float):
    """(true inradius, soft inradius, d soft / d P) of conv(P) around 0, or None."""
    fac = _facets(P)
    if fac is None:
        return None
    simp, _ = fac
    grad = np.zeros_like(P)
    ds, gs = [], []
    for s in simp:
        G = P[s]
        try:
            y = np.linalg.solve(G, np.ones(len(s)))
        except np.linalg.LinAlgError:
            continue
        ny = float(np.linalg.norm(y))
        z = np.linalg.solve(G.T, y)
        ds.append(1.0 / ny)
        gs.append((s, np.outer(z, y) / ny**3))
    if not ds:
        return None
    d = np.asarray(ds)
    r = float(d.min())
    w = np.exp(-(d - r) / tau)
    w /= w.sum()
    soft = r - tau * math.log(float(np.exp(-(d - r) / tau).sum()))
    for wk, (s, g) in zip(w, gs):
        grad[s] += wk * g
    return r, soft, grad


def _objective(P: np.ndarray, tau: float):
    """log r(conv P) + log r(conv Q): (true value, soft value, soft gradient w.r.t. P)."""
    n2 = np.einsum("ij,ij->i", P, P)
    Q = 2.0 * P / n2[:, None]
    a = _inradius_grad(P, tau)
    b = _inradius_grad(Q, tau * 2.0 / float(n2.mean()))
    if a is None or b is None:
        return None
    ra, sa, ga = a
    rb, sb, gb = b
    # chain rule through q = 2 u / |u|^2: dq/du = (2/|u|^2) (I - 2 u u^T / |u|^2)
    gq = 2.0 / n2[:, None] * (gb - 2.0 * P * (np.einsum("ij,ij->i", gb, P) / n2)[:, None])
    if not (sa > 0 and sb > 0):  # temperature too high for this configuration
        return None
    true = math.log(ra) + math.log(rb)
    return true, math.log(sa) + math.log(sb), ga / sa + gq / sb


def float_ratio(P: np.ndarray) -> float:
    """delta / margin of U = {0} + rows of P in floats (inf when (A1) fails)."""
    P = np.asarray(P, dtype=float)
    n2 = np.einsum("ij,ij->i", P, P)
    fa = _facets(P)
    fb = _facets(2.0 * P / n2[:, None])
    if fa is None or fb is None:
        return math.inf
    return 1.0 / (float(fa[1].min()) * float(fb[1].min()))


def deep_hole(P: np.ndarray) -> np.ndarray | None:
    """Unit outward normal of the facet of conv(P) nearest to 0 (the largest angular hole)."""
    fac = _facets(P)
    if fac is None:
        return None
    simp, off = fac
    s = simp[int(np.argmin(off))]
    y = np.linalg.solve(P[s], np.ones(len(s)))
    return y / np.linalg.norm(y)


def greedy_fill(fixed: np.ndarray, n_free: int, R: float, *, symmetric: bool,
                rng: np.random.Generator) -> np.ndarray:
    """Add ``n_free`` actions of norm R one by one at the current largest hole."""
    m = fixed.shape[1]
    free: list[np.ndarray] = []
    while len(free) < n_free:
        P = np.vstack([fixed, *free]) if (len(fixed) or free) else np.zeros((0, m))
        hole = deep_hole(P) if P.shape[0] > m else None
        g = rng.normal(size=m)  # drawn every time, so the stream does not depend on the branch
        c = np.asarray(hole if hole is not None else g / float(np.linalg.norm(g)))  # (A1) not yet
        free.append(R * c)
        if symmetric:
            free.append(-R * c)
    return np.asarray(free[:n_free]).reshape(n_free, m)


def _assemble(fixed: np.ndarray, V: np.ndarray, symmetric: bool) -> np.ndarray:
    parts = [fixed, V, -V] if symmetric else [fixed, V]
    return np.vstack([x for x in parts if len(x)])


def local_search(fixed: np.ndarray, V: np.ndarray, R: float, *, symmetric: bool,
                 iterations: int) -> tuple[np.ndarray, float]:
    """Projected gradient ascent of the soft objective over the free rows V (norm R).

    Returns the free rows with the best true ratio met and that ratio.  A step is kept when the
    soft objective (a soft minimum, temperature tau, of log r(conv U) + log r(conv Q)) does not
    decrease; the step length adapts (x 1.25 on success, x 0.5 on failure) and tau halves each
    time the step has shrunk below 1e-6 R.  ``iterations`` is the count budget.
    """
    V = R * V / np.linalg.norm(V, axis=1)[:, None]
    best_V, best = V, float_ratio(_assemble(fixed, V, symmetric))
    if not math.isfinite(best) or V.shape[0] == 0:
        return best_V, best
    step, tau = 0.05 * R, _TAU0
    cur = _objective(_assemble(fixed, V, symmetric), tau * R)
    for _ in range(iterations):
        if cur is None:
            break
        _, soft, g = cur
        k = len(fixed)
        gV = g[k:k + len(V)] - (g[k + len(V):] if symmetric else 0.0)
        gV = gV - (np.einsum("ij,ij->i", gV, V) / R**2)[:, None] * V  # tangent to the sphere
        n = float(np.linalg.norm(gV))
        if n == 0.0:
            break
        W = V + step * gV / n
        W = R * W / np.linalg.norm(W, axis=1)[:, None]
        new = _objective(_assemble(fixed, W, symmetric), tau * R)
        if new is not None and new[1] >= soft:  # ascent of the smooth objective at this tau
            V, cur, step = W, new, min(step * 1.25, 0.5 * R)
            r = float_ratio(_assemble(fixed, V, symmetric))
            if r < best:
                best_V, best = V, r
        else:
            step *= 0.5
            if step < DESIGN_STEP_RTOL * R:  # converged at this temperature: cool down
                tau, step = max(tau * 0.5, DESIGN_STEP_RTOL), 0.01 * R
                cur = _objective(_assemble(fixed, V, symmetric), tau * R)
    return best_V, best
