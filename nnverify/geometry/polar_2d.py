"""Exact 2-D polar hull in O(p log p): float polygon, exactly verified by filtered predicates.

Private helper of :mod:`nnverify.geometry.polar`.  Points q_j = g_j / h_j (h_j > 0) are handled in
homogeneous form (g_j, h_j), so no division is ever needed: sign det(q_a, q_b) =
sign det(g_a, g_b) and sign orient(q_a, q_b, q_c) = sign det[[g_a, h_a], [g_b, h_b], [g_c, h_c]].

The float hull v_0..v_{k-1} (counter-clockwise) is accepted only when, EXACTLY,
(a) det(v_i, v_{i+1}) > 0 for every i (0 strictly left of each edge),
(b) orient(v_{i-1}, v_i, v_{i+1}) > 0 (strict left turns),
(c) the polygon winds once around 0,
(d) every q_j lies in the closed triangle (0, v_i, v_{i+1}) of its angular wedge.
Then the polygon is strictly convex, contains every q_j and has vertices in Q, so it is
conv(Q) and its edges are all the facets.  Each predicate is evaluated in floats with a
rigorous error bound and exactly (fmpq) only when the float value is within the bound of 0.
Returns None when a check fails (the caller then uses the general exact algorithm).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nnverify.numbers.linalg import fused_dot
from nnverify.tolerances import ROUND_OUT_RTOL, UNDERFLOW_SLACK

U53 = 2.0 ** -53
TINY = UNDERFLOW_SLACK  # absolute term of the float error bounds

__all__ = ["exact_polygon"]


class _Pred:
    def __init__(self, sys) -> None:
        self.sys = sys
        self.gx = sys.Gf[:, 0]
        self.gy = sys.Gf[:, 1]
        self.h = sys.hf
        self.exact_calls = 0
        self.fused = getattr(sys.arith, "kind", "rational") == "algebraic"  # field data: one reduction

    # exact evaluations ---------------------------------------------------------------
    def det2_exact(self, a: int, b: int) -> int:
        self.exact_calls += 1
        ga, gb = self.sys.G[a], self.sys.G[b]
        if self.fused:  # exactly 0 (collinear directions) is decided by the residue alone
            v = fused_dot((ga[0], ga[1]), (gb[1], -gb[0]))
        else:
            v = ga[0] * gb[1] - ga[1] * gb[0]
        return (v > 0) - (v < 0)

    def orient_exact(self, a: int, b: int, c: int) -> int:
        self.exact_calls += 1
        G, h = self.sys.G, self.sys.h
        (ax, ay), (bx, by), (cx, cy) = G[a], G[b], G[c]
        v = h[a] * (bx * cy - by * cx) - h[b] * (ax * cy - ay * cx) + h[c] * (ax * by - ay * bx)
        return (v > 0) - (v < 0)

    # filtered, vectorised ------------------------------------------------------------------
    def det2(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        p1 = self.gx[a] * self.gy[b]
        p2 = self.gy[a] * self.gx[b]
        v = p1 - p2
        err = 8 * U53 * (np.abs(p1) + np.abs(p2)) + TINY
        s = np.sign(v).astype(np.int8)
        und = np.flatnonzero(np.abs(v) <= err)
        if und.size:
            A, B = np.broadcast_to(a, v.shape), np.broadcast_to(b, v.shape)
            for i in und.tolist():
                s[i] = self.det2_exact(int(A[i]), int(B[i]))
        return s

    def orient(self, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        gx, gy, h = self.gx, self.gy, self.h
        t1 = h[a] * (gx[b] * gy[c] - gy[b] * gx[c])
        t2 = h[b] * (gx[a] * gy[c] - gy[a] * gx[c])
        t3 = h[c] * (gx[a] * gy[b] - gy[a] * gx[b])
        v = t1 - t2 + t3
        perm = (np.abs(h[a]) * (np.abs(gx[b] * gy[c]) + np.abs(gy[b] * gx[c]))
                + np.abs(h[b]) * (np.abs(gx[a] * gy[c]) + np.abs(gy[a] * gx[c]))
                + np.abs(h[c]) * (np.abs(gx[a] * gy[b]) + np.abs(gy[a] * gx[b])))
        err = 24 * U53 * perm + TINY
        s = np.sign(v).astype(np.int8)
        und = np.flatnonzero(np.abs(v) <= err)
        if und.size:
            A, B, C = (np.broadcast_to(x, v.shape) for x in (a, b, c))
            for i in und.tolist():
                s[i] = self.orient_exact(int(A[i]), int(B[i]), int(C[i]))
        return s


def _half(x: float, y: float) -> int:
    return 0 if (y > 0 or (y == 0 and x > 0)) else 1


def exact_polygon(sys, hv: np.ndarray) -> dict[str, Any] | None:
    """Verify the CCW float hull ``hv`` of the 2-D system exactly; None if it is not conv(Q)."""
    pr = _Pred(sys)
    for _ in range(3):  # drop float "vertices" that are exactly collinear with their neighbours
        k = int(hv.shape[0])
        if k < 3:
            return None
        nxt = np.roll(hv, -1)
        prv = np.roll(hv, 1)
        turn = pr.orient(prv, hv, nxt)
        if np.any(turn < 0):
            return None
        if np.all(turn > 0):
            break
        hv = hv[turn > 0]
    else:
        return None
    k = int(hv.shape[0])
    if k < 3:
        return None
    nxt = np.roll(hv, -1)
    if np.any(pr.det2(hv, nxt) <= 0):
        return None
    if np.any(pr.orient(np.roll(hv, 1), hv, nxt) <= 0):
        return None
    # (c) winding number: with every step an angle in (0, pi), count passages through angle 0
    halves = []
    for j in hv.tolist():
        halves.append(_exact_half(sys, j))
    wind = sum(1 for i in range(k) if halves[i] == 1 and halves[(i + 1) % k] == 0)
    if wind != 1:
        return None
    # (d) wedge of every point by binary search on float angles (start at the angle-0 vertex)
    start = next(i for i in range(k) if halves[i] == 0 and halves[i - 1] == 1)
    ring = np.concatenate([hv[start:], hv[:start]])
    ang_v = np.arctan2(sys.Gf[ring, 1], sys.Gf[ring, 0]) % (2 * np.pi)
    n = sys.n
    ang_p = np.arctan2(sys.Gf[:, 1], sys.Gf[:, 0]) % (2 * np.pi)
    w = np.searchsorted(ang_v, ang_p, side="right") - 1
    w[w < 0] = k - 1
    is_vertex = np.zeros(n, dtype=bool)
    is_vertex[ring] = True
    rest = np.flatnonzero(~is_vertex)  # the hull vertices themselves need no check
    wr = w[rest]
    ok = (pr.det2(ring[wr], rest) >= 0) & (pr.det2(rest, ring[(wr + 1) % k]) >= 0)
    for i in np.flatnonzero(~ok).tolist():  # float angle put the point in a wrong wedge
        wj = _exact_wedge(sys, pr, ring, int(rest[i]))
        if wj is None:
            return None
        wr[i] = wj
    ins = pr.orient(ring[wr], ring[(wr + 1) % k], rest)
    if np.any(ins < 0):
        return None
    # tight sets: edge (ring[i], ring[i+1]) plus the points exactly on it.  A point on the ray
    # of ring[i+1] lies in wedges i and i+1; with orient = 0 in wedge i it is that vertex's
    # ray and the edge's line at once, i.e. on the edge (it is not a vertex, so not ring[i+1]).
    tight: dict[int, set[int]] = {i: {int(ring[i]), int(ring[(i + 1) % k])} for i in range(k)}
    for i in np.flatnonzero(ins == 0).tolist():
        j, e = int(rest[i]), int(wr[i])
        tight[e].add(j)
        # a duplicate of a hull vertex lies on both edges at that vertex
        if _same_point(sys, j, int(ring[e])):
            tight[(e - 1) % k].add(j)
        elif _same_point(sys, j, int(ring[(e + 1) % k])):
            tight[(e + 1) % k].add(j)
    return {"ring": ring, "tight": [tuple(sorted(tight[i])) for i in range(k)], "exact_calls": pr.exact_calls}


def _same_point(sys, a: int, b: int) -> bool:
    """q_a == q_b exactly (g_a h_b == g_b h_a)."""
    ga, gb, ha, hb = sys.G[a], sys.G[b], sys.h[a], sys.h[b]
    return all(x * hb == y * ha for x, y in zip(ga, gb))


def _exact_half(sys, j: int) -> int:
    x, y = sys.Gf[j]
    if y != 0 and x != 0:
        # a non-zero float is the rounding of a non-zero exact value of the same sign
        return _half(float(x), float(y))
    gx, gy = sys.G[j]
    return 0 if (gy > 0 or (gy == 0 and gx > 0)) else 1


def _exact_wedge(sys, pr: _Pred, ring: np.ndarray, j: int) -> int | None:
    """Index i with q_j in the closed cone (ring[i], ring[i+1]), by exact binary search."""
    k = ring.shape[0]
    hj = _exact_half(sys, j)

    def before_or_eq(i: int) -> bool:  # angle(ring[i]) <= angle(q_j) (angles from ring[0] = first in half 0)
        vi = int(ring[i])
        hv_ = _exact_half(sys, vi)
        if hv_ != hj:
            return hv_ < hj
        return pr.det2_exact(vi, j) >= 0

    lo, hi = 0, k - 1
    if not before_or_eq(0):
        lo = k - 1
    else:
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if before_or_eq(mid):
                lo = mid
            else:
                hi = mid - 1
    a, b = int(ring[lo]), int(ring[(lo + 1) % k])
    if pr.det2_exact(a, j) >= 0 and pr.det2_exact(j, b) >= 0:
        return lo
    return None


def edge_normal(sys, a: int, b: int) -> tuple:
    """Exact x with <g_a, x> = h_a and <g_b, x> = h_b."""
    (ax, ay), (bx, by) = sys.G[a], sys.G[b]
    ha, hb = sys.h[a], sys.h[b]
    inv = 1 / (ax * by - ay * bx)  # one inverse for both coordinates
    return ((ha * by - hb * ay) * inv, (hb * ax - ha * bx) * inv)


def _edge_normal_projective(sys, a: int, b: int) -> tuple:
    """(n1^2 + n2^2, d^2) with ||x||^2 = (n1^2 + n2^2) / d^2 for x = edge_normal(a, b) (no division)."""
    (ax, ay), (bx, by) = sys.G[a], sys.G[b]
    ha, hb = sys.h[a], sys.h[b]
    d = ax * by - ay * bx
    n1, n2 = ha * by - hb * ay, hb * ax - ha * bx
    return n1 * n1 + n2 * n2, d * d


def argmax_edge(sys, ring: np.ndarray) -> tuple[int, Any, list[int]]:
    """Edge of largest normal norm: float values with rigorous bounds, exact among candidates."""
    k = ring.shape[0]
    a = ring
    b = np.roll(ring, -1)
    ax, ay, bx, by = sys.Gf[a, 0], sys.Gf[a, 1], sys.Gf[b, 0], sys.Gf[b, 1]
    ha, hb = sys.hf[a], sys.hf[b]
    d = ax * by - ay * bx
    ed = 8 * U53 * (np.abs(ax * by) + np.abs(ay * bx)) + TINY
    n1 = ha * by - hb * ay
    n2 = hb * ax - ha * bx
    en1 = 16 * U53 * (np.abs(ha * by) + np.abs(hb * ay)) + TINY
    en2 = 16 * U53 * (np.abs(hb * ax) + np.abs(ha * bx)) + TINY
    # ||x||^2 = (n1^2 + n2^2) / d^2 with interval bounds (d > 0 was verified exactly)
    dl = np.maximum(d - ed, 0.0)
    num_hi = (np.abs(n1) + en1) ** 2 + (np.abs(n2) + en2) ** 2
    num_lo = np.maximum(np.abs(n1) - en1, 0.0) ** 2 + np.maximum(np.abs(n2) - en2, 0.0) ** 2
    with np.errstate(divide="ignore"):
        hi = np.where(dl > 0, num_hi / np.where(dl > 0, dl, 1.0) ** 2, np.inf) * (1 + ROUND_OUT_RTOL)
    lo = num_lo / (d + ed) ** 2 * (1 - ROUND_OUT_RTOL)
    cand = np.flatnonzero(hi >= lo.max()).tolist()
    # exact comparison of N_i / D_i against N_best / D_best as N_i D_best vs N_best D_i (D = d^2 > 0)
    best = None
    arg: list[int] = []
    for i in cand:
        N, D = _edge_normal_projective(sys, int(a[i]), int(b[i]))
        if best is not None:
            c = N * best[1] - best[0] * D
        if best is None or c > 0:
            best, arg = (N, D), [i]
        elif c == 0:
            arg.append(i)
    return arg[0], best[0] / best[1], arg
