"""Float geometry of the polar hull conv(Q), Q = {g_j / h_j}: facets and their normals.

Private helper of :mod:`nnverify.geometry.polar`.  The polytope of interest is
``P = {x : <g_j, x> <= h_j}`` with every ``h_j > 0``; its vertices are the normals ``a_F`` of
the facets ``{q : <a_F, q> = 1}`` of ``conv(Q)``.  Nothing here is exact: the results guide the
exact code in :mod:`nnverify.geometry.polar_exact` and serve the float API.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnverify import tolerances
from nnverify.errors import InvalidInput, SolverFailure

__all__ = ["FloatHull", "float_hull", "monotone_chain"]


#: What a failing (A1) means for the user, whatever step of the hull found it.
A1_FAILS = ("(A1) fails: 0 is not in the interior of conv(U) (all actions lie in a closed half-space through 0), so the Voronoi cell V_U(0) is unbounded and delta does not exist")


class FloatUnbounded(InvalidInput):
    """Float evidence that 0 is not interior to conv(Q) (P unbounded); message says why."""


@dataclass(frozen=True)
class FloatHull:
    """Facets of conv(Q) found in floating point.

    Attributes
    ----------
    normals : ndarray (F, m)
        a_F with facet hyperplane {q : <a_F, q> = 1}; CCW order when m = 2.
    facets : tuple of tuple of int, or (simplices, labels) arrays
        For each facet, the indices j of the points of Q that Qhull / the chain put on it
        (for m = 2 the two endpoints of the edge, in CCW order).  Qhull results hold the
        raw form ``(simplices, labels)`` (labels: merged facet of each simplex, or None when
        no simplices merge); use :func:`facet_lists` to get tuples.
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


def facet_lists(fh: "FloatHull", index: np.ndarray | None = None) -> tuple[tuple[int, ...], ...]:
    """The facets of ``fh`` as tuples, optionally renumbered through ``index``."""
    f = fh.facets
    if isinstance(f, tuple) and (not f or isinstance(f[0], tuple)):
        if index is None:
            return f
        return tuple(tuple(index[list(t)].tolist()) for t in f)
    simplices, inv = f
    n_f = len(fh.normals)
    if inv is None and m_is_2(fh):
        vals = (simplices if index is None else index[simplices]).tolist()
        return tuple(tuple(v) for v in vals)
    if inv is None:
        S = np.sort(simplices, axis=1)
        vals = (S if index is None else index[S]).tolist()
        return tuple(tuple(v) for v in vals)
    m = simplices.shape[1]
    big = int(simplices.max()) + 1
    pairs = np.unique(inv.repeat(m).astype(np.int64) * big + simplices.reshape(-1))
    lab = pairs // big
    pts = pairs % big
    cuts = np.searchsorted(lab, np.arange(1, n_f))
    vals = (pts if index is None else index[pts]).tolist()
    b = [0, *cuts.tolist(), len(vals)]
    return tuple(tuple(vals[b[k]:b[k + 1]]) for k in range(len(b) - 1))


def m_is_2(fh: "FloatHull") -> bool:
    return fh.normals.shape[1] == 2


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def hull2d(Q: np.ndarray) -> np.ndarray:
    """Strictly convex hull of 2-D points, counter-clockwise, as indices into ``Q``.

    Qhull (its 2-D vertices come counter-clockwise); the monotone chain when Qhull refuses
    (e.g. collinear input).  A vectorised numpy quickhull was tried and measured slower than
    Qhull at every size (see benchmarks/results/delta.md), so it is not used.
    """
    if Q.shape[0] <= 64:
        # small sets: the chain is microseconds, while importing scipy.spatial costs ~0.3 s of
        # the `nnverify check` start-up
        return monotone_chain(Q)
    from scipy.spatial import ConvexHull, QhullError

    try:
        return np.asarray(ConvexHull(Q).vertices, dtype=np.intp)
    except QhullError:
        return monotone_chain(Q)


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
                inside &= cr > tolerances.get("geometry_atol") * scale * scale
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
        raise FloatUnbounded("(A1) fails: U has no non-zero action, so 0 is not in the interior of conv(U) and the Voronoi cell V_U(0) is all of R^m")
    if m == 1:
        hi = int(np.argmax(Q[:, 0]))
        lo = int(np.argmin(Q[:, 0]))
        if not (Q[hi, 0] > atol * scale and Q[lo, 0] < -atol * scale):
            raise FloatUnbounded("(A1) fails: 0 is not in the interior of conv(U): all non-zero actions lie on one side of 0, so the Voronoi cell V_U(0) is unbounded")
        normals = np.array([[1.0 / Q[hi, 0]], [1.0 / Q[lo, 0]]])
        return FloatHull(normals, ((hi,), (lo,)), ((hi,), (lo,)), (hi, lo), "interval")
    if m == 2:
        hv = hull2d(Q)
        if hv.shape[0] < 3:
            raise FloatUnbounded(A1_FAILS)
        nxt = np.empty_like(hv)
        nxt[:-1] = hv[1:]
        nxt[-1] = hv[0]
        ax, ay = Q[hv, 0], Q[hv, 1]
        bx, by = Q[nxt, 0], Q[nxt, 1]
        det = ax * by - ay * bx
        dx, dy = bx - ax, by - ay
        # 0 is interior iff it is strictly left of every CCW edge (distance det/|edge| > 0)
        bad = det <= atol * scale * np.sqrt(dx * dx + dy * dy)
        if bad.any():
            raise FloatUnbounded(A1_FAILS)
        normals = np.empty((hv.shape[0], 2))
        normals[:, 0] = dy / det
        normals[:, 1] = -dx / det
        return FloatHull(normals, (np.stack([hv, nxt], axis=1), None), (), hv, "qhull-2d")
    return _qhull(Q, atol=atol, scale=scale)


def _qhull(Q: np.ndarray, *, atol: float, scale: float) -> FloatHull:
    from scipy.spatial import ConvexHull, QhullError

    n, m = Q.shape
    if n < m + 1:
        raise FloatUnbounded(f"(A1) fails: 0 is not in the interior of conv(U): U has {n} non-zero actions, and at least m + 1 = {m + 1} are needed to surround 0 in dimension {m}")
    try:
        hull = ConvexHull(Q)
    except QhullError as exc:  # flat input, or precision trouble: let exact arithmetic decide
        raise FloatQhullError(str(exc).splitlines()[0] if str(exc) else "Qhull failed", status="qhull") from None
    eq = hull.equations
    off = -eq[:, -1]
    if np.any(off <= atol * scale):
        raise FloatUnbounded(A1_FAILS)
    normals_all = eq[:, :-1] / off[:, None]
    simplices = hull.simplices
    # merge coplanar simplices: Qhull's triangulation ('Qt') gives every simplex of a merged
    # facet that facet's hyperplane bit for bit, so equal rows are found exactly
    ps = np.sort(eq @ _PROBE[: m + 1]) if m < 64 else np.zeros(2)
    if ps.size < 2 or np.all(ps[1:] != ps[:-1]):  # all hyperplanes distinct: nothing to merge
        return FloatHull(normals_all, (simplices, None), (), hull.vertices, "qhull")
    _, first, inv = np.unique(eq, axis=0, return_index=True, return_inverse=True)
    return FloatHull(normals_all[first], (simplices, inv.reshape(-1)), (), hull.vertices, "qhull")


_PROBE = np.sqrt(np.arange(2.0, 66.0))  # fixed irrational-ish weights (no RNG at import)


class LazyFacets:
    """Tuple-like view of a float hull's facet point sets, built on first access."""

    def __init__(self, fh: "FloatHull", index: np.ndarray | None) -> None:
        self._fh = fh
        self._index = index
        self._val: tuple | None = None

    def _get(self) -> tuple:
        if self._val is None:
            self._val = facet_lists(self._fh, self._index)
        return self._val

    def __len__(self) -> int:
        return len(self._fh.normals)

    def __getitem__(self, k):
        return self._get()[k]

    def __iter__(self):
        return iter(self._get())

    def __eq__(self, other) -> bool:
        return tuple(self) == tuple(other)

    def __repr__(self) -> str:
        return repr(self._get())


class FloatQhullError(SolverFailure):
    """Qhull could not compute the hull (precision or degeneracy); not a verdict on (A1)."""
