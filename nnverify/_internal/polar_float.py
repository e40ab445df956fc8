"""Float geometry of the polar hull conv(Q), Q = {g_j / h_j}: facets and their normals.

Private helper of :mod:`nnverify.polar`.  The polytope of interest is
``P = {x : <g_j, x> <= h_j}`` with every ``h_j > 0``; its vertices are the normals ``a_F`` of
the facets ``{q : <a_F, q> = 1}`` of ``conv(Q)``.  Nothing here is exact: the results guide the
exact code in :mod:`nnverify._internal.polar_exact` and serve the float API.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput, SolverFailure

__all__ = ["FloatHull", "float_hull", "monotone_chain"]


class FloatUnbounded(InvalidInput):
    """Float evidence that 0 is not interior to conv(Q) (P unbounded); message says why."""


@dataclass(frozen=True)
class FloatHull:
    """Facets of conv(Q) found in floating point.

    Attributes
    ----------
    normals : ndarray (F, m)
        a_F with facet hyperplane {q : <a_F, q> = 1}; CCW order when m = 2.
    facets : tuple of tuple of int
        For each facet, the indices j of the points of Q that Qhull / the chain put on it
        (for m = 2 the two endpoints of the edge, in CCW order).
    simplices : tuple of tuple of int
        Qhull's triangulated boundary (m indices each), or the edges when m = 2.
    hull_vertices : tuple of int
        Indices of the vertices of conv(Q) (CCW for m = 2).
    method : str
    """

    normals: np.ndarray
    facets: tuple[tuple[int, ...], ...]
    simplices: tuple[tuple[int, ...], ...]
    hull_vertices: tuple[int, ...]
    method: str


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def monotone_chain(Q: np.ndarray) -> np.ndarray:
    """Strictly convex hull of 2-D points, CCW, as indices into ``Q`` (Andrew's monotone chain).

    Points strictly inside the Akl-Toussaint octagon are discarded first (vectorised), so the
    sequential chain usually runs on a small remainder; collinear boundary points are dropped.
    """
    n = Q.shape[0]
    idx = np.arange(n)
    if n > 64:
        # Akl-Toussaint: extreme points along 8 directions; drop points strictly inside
        dirs = np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1]], float)
        proj = Q @ dirs.T
        ext = np.unique(np.argmax(proj, axis=0))
        poly = Q[ext]
        # order extreme points CCW around their centroid
        c = poly.mean(axis=0)
        order = np.argsort(np.arctan2(poly[:, 1] - c[1], poly[:, 0] - c[0]))
        poly = poly[order]
        if poly.shape[0] >= 3:
            inside = np.ones(n, dtype=bool)
            scale = np.abs(Q).max() if n else 1.0
            for k in range(poly.shape[0]):
                a = poly[k]
                b = poly[(k + 1) % poly.shape[0]]
                cr = (b[0] - a[0]) * (Q[:, 1] - a[1]) - (b[1] - a[1]) * (Q[:, 0] - a[0])
                inside &= cr > 1e-9 * scale * scale
            idx = idx[~inside]
    pts = Q[idx]
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    pts = pts[order]
    idx = idx[order]
    xs = pts[:, 0].tolist()
    ys = pts[:, 1].tolist()
    ids = idx.tolist()

    def half(seq):
        hull: list[int] = []
        for k in seq:
            xk, yk = xs[k], ys[k]
            while len(hull) >= 2:
                i, j = hull[-2], hull[-1]
                if (xs[j] - xs[i]) * (yk - ys[i]) - (ys[j] - ys[i]) * (xk - xs[i]) <= 0.0:
                    hull.pop()
                else:
                    break
            hull.append(k)
        return hull

    r = range(len(ids))
    lower = half(r)
    upper = half(reversed(r))
    chain = lower[:-1] + upper[:-1]
    return np.array([ids[k] for k in chain], dtype=np.intp)


def float_hull(Q: np.ndarray, *, atol: float) -> FloatHull:
    """Facets of conv(Q) in floating point, for Q with 0 in its interior.

    Parameters
    ----------
    Q : ndarray (n, m), m >= 1
        The polar points q_j (finite).
    atol : float
        Relative slack: a facet whose distance to 0 is at most ``atol`` times the scale of Q
        counts as passing through 0 (then P is unbounded).

    Raises
    ------
    FloatUnbounded
        If 0 is (numerically) not interior to conv(Q).
    """
    n, m = Q.shape
    scale = float(np.abs(Q).max()) if n else 0.0
    if n == 0 or scale == 0.0:
        raise FloatUnbounded("(A1) fails: there is no non-zero point, the cell is all of R^m")
    if m == 1:
        hi = int(np.argmax(Q[:, 0]))
        lo = int(np.argmin(Q[:, 0]))
        if not (Q[hi, 0] > atol * scale and Q[lo, 0] < -atol * scale):
            raise FloatUnbounded("(A1) fails: all non-zero actions lie on one side of 0")
        normals = np.array([[1.0 / Q[hi, 0]], [1.0 / Q[lo, 0]]])
        return FloatHull(normals, ((hi,), (lo,)), ((hi,), (lo,)), (hi, lo), "interval")
    if m == 2:
        hv = monotone_chain(Q)
        if hv.shape[0] < 3:
            raise FloatUnbounded("(A1) fails: the actions are collinear, conv(U) has empty interior")
        A = Q[hv]
        B = np.roll(A, -1, axis=0)
        det = A[:, 0] * B[:, 1] - A[:, 1] * B[:, 0]
        edge = np.sqrt(((B - A) ** 2).sum(axis=1))
        if np.any(det <= atol * scale * edge):
            k = int(np.argmin(det))
            raise FloatUnbounded(
                f"(A1) fails: 0 is not interior to conv(U) (a hull edge through points {int(hv[k])} and "
                f"{int(hv[(k + 1) % len(hv)])} passes through or beyond 0)"
            )
        normals = np.column_stack([(B[:, 1] - A[:, 1]) / det, (A[:, 0] - B[:, 0]) / det])
        hvl = hv.tolist()
        facets = tuple((hvl[k], hvl[(k + 1) % len(hvl)]) for k in range(len(hvl)))
        return FloatHull(normals, facets, facets, tuple(hvl), "monotone-chain")
    return _qhull(Q, atol=atol, scale=scale)


def _qhull(Q: np.ndarray, *, atol: float, scale: float) -> FloatHull:
    from scipy.spatial import ConvexHull, QhullError

    n, m = Q.shape
    s = np.linalg.svd(Q, compute_uv=False)
    if n < m + 1 or s[m - 1] <= 1e-13 * s[0]:
        raise FloatUnbounded("(A1) fails: the actions do not span R^m (conv(U) has empty interior)")
    opts = "Qt Qx" if m >= 5 else "Qt"
    try:
        hull = ConvexHull(Q, qhull_options=opts)
    except QhullError as exc:  # precision trouble: let the exact path decide
        raise FloatQhullError(str(exc).splitlines()[0] if str(exc) else "Qhull failed") from None
    eq = hull.equations
    off = -eq[:, -1]
    if np.any(off <= atol * scale):
        raise FloatUnbounded("(A1) fails: 0 is not interior to conv(U) (a hull facet passes through or beyond 0)")
    normals_all = eq[:, :-1] / off[:, None]
    simplices = hull.simplices
    # merge coplanar simplices (Qt triangulates non-simplicial facets)
    key = np.round(normals_all / (np.abs(normals_all).max(axis=1, keepdims=True)), 9)
    key = np.hstack([key, np.round(np.log2(np.abs(normals_all).max(axis=1, keepdims=True)), 9)])
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    groups: dict[int, set[int]] = {}
    for f, g in enumerate(inv.tolist()):
        groups.setdefault(g, set()).update(simplices[f].tolist())
    order = sorted(groups)
    normals = normals_all[first[order]]
    facets = tuple(tuple(sorted(groups[g])) for g in order)
    return FloatHull(
        normals,
        facets,
        tuple(tuple(int(v) for v in s) for s in simplices),
        tuple(int(v) for v in hull.vertices),
        "qhull",
    )


class FloatQhullError(SolverFailure):
    """Qhull could not compute the hull (precision or degeneracy); not a verdict on (A1)."""
