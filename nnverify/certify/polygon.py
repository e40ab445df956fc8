"""Independent exact check of a 2-D :class:`PolygonCertificate` (delta of (eq:defCv) in the plane).

Argument (:func:`verify_polygon`): if hull = v_0..v_{k-1} has det(v_i, v_{i+1}) > 0 for all i
(0 strictly left of every edge, each angular step in (0, pi)), strict left turns at every vertex,
and winds once around 0, it is a strictly convex polygon with 0 in its interior; if moreover every
q_j lies in the closed triangle (0, v_i, v_{i+1}) of its angular wedge, the polygon is conv(Q) and
its k edges are all the facets, so the cell's vertices are the k edge normals and delta^2 is the
largest squared edge normal.

Every sign is decided by a filtered predicate: a float evaluation with a rigorous error bound
(:data:`nnverify.tolerances.PRODUCT_FILTER_RTOL`, ``ORIENTATION_FILTER_RTOL``, plus
``UNDERFLOW_SLACK``), and the exact value whenever the float one is within its bound of 0. Like
the rest of :mod:`nnverify.certify`, this shares no code with the construction.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify.certify._types import PolygonCertificate
from nnverify.errors import CertificateRejected
from nnverify.tolerances import ORIENTATION_FILTER_RTOL, PRODUCT_FILTER_RTOL, UNDERFLOW_SLACK

__all__ = ["verify_polygon"]


def _sgn(x: Any) -> int:
    return (x > 0) - (x < 0)


class _Plane:
    """The rows g_j (exact: fmpq, or number-field elements) with h_j, their float images, and the filtered predicates."""

    def __init__(self, rows: Any, h: Any, floats: tuple[np.ndarray, np.ndarray] | None) -> None:
        self.rows, self.h = rows, h
        self.keys = sorted(rows)
        self.pos = {j: i for i, j in enumerate(self.keys)}
        if floats is not None:
            Gf, hf = floats
        else:
            Gf = np.array([[float(c) for c in rows[j]] for j in self.keys])  # faithful images (fmpq or field)
            hf = np.array([float(h[j]) for j in self.keys])
        self.x, self.y, self.hf = Gf[:, 0], Gf[:, 1], hf

    def d2(self, a: int, b: int) -> Any:
        """det(g_a, g_b), exactly."""
        ra, rb = self.rows[a], self.rows[b]
        return ra[0] * rb[1] - ra[1] * rb[0]

    def o3(self, a: int, b: int, c: int) -> Any:
        """The sign-carrying determinant of the homogeneous points (g, h), exactly."""
        h = self.h
        return h[a] * self.d2(b, c) - h[b] * self.d2(a, c) + h[c] * self.d2(a, b)

    @staticmethod
    def filt(vals: np.ndarray, bounds: np.ndarray, exact: Any, items: Any) -> np.ndarray:
        """Signs of ``vals``; exact ``exact(*items(i))`` where |vals[i]| <= bounds[i]."""
        out = np.sign(vals).astype(int)
        for i in np.flatnonzero(np.abs(vals) <= bounds).tolist():
            out[i] = _sgn(exact(*items(i)))
        return out

    def d2_signs(self, A: np.ndarray, B: np.ndarray, items: Any) -> np.ndarray:
        """Filtered signs of det(g_A, g_B) over index arrays (positions in ``keys``)."""
        x, y = self.x, self.y
        p1, p2 = x[A] * y[B], y[A] * x[B]
        return self.filt(p1 - p2, PRODUCT_FILTER_RTOL * (abs(p1) + abs(p2)) + UNDERFLOW_SLACK, self.d2, items)

    def o3_signs(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, items: Any) -> np.ndarray:
        """Filtered signs of :meth:`o3` over index arrays."""
        x, y, hf = self.x, self.y, self.hf
        a1 = hf[A] * (x[B] * y[C] - y[B] * x[C])
        a2 = hf[B] * (x[A] * y[C] - y[A] * x[C])
        a3 = hf[C] * (x[A] * y[B] - y[A] * x[B])
        bound = ORIENTATION_FILTER_RTOL * (abs(hf[A]) * (abs(x[B] * y[C]) + abs(y[B] * x[C]))
                                           + abs(hf[B]) * (abs(x[A] * y[C]) + abs(y[A] * x[C]))
                                           + abs(hf[C]) * (abs(x[A] * y[B]) + abs(y[A] * x[B]))) + UNDERFLOW_SLACK
        return self.filt(a1 - a2 + a3, bound, self.o3, items)

    def normal_sq(self, a: int, b: int) -> Any:
        """Squared norm of the normal of the edge (q_a, q_b), exactly."""
        rows, h = self.rows, self.h
        d = self.d2(a, b)
        n1 = h[a] * rows[b][1] - h[b] * rows[a][1]
        n2 = h[b] * rows[a][0] - h[a] * rows[b][0]
        return (n1 * n1 + n2 * n2) / (d * d)


def _check_convex_around_zero(pl: _Plane, hull: list[int]) -> np.ndarray:
    """0 strictly left of every edge and strict left turns; returns the hull's positions."""
    k = len(hull)
    H = np.array([pl.pos[j] for j in hull])
    N, P = np.roll(H, -1), np.roll(H, 1)
    if np.any(pl.d2_signs(H, N, lambda i: (hull[i], hull[(i + 1) % k])) <= 0):
        raise CertificateRejected("polygon certificate: 0 is not strictly left of every hull edge")
    if np.any(pl.o3_signs(P, H, N, lambda i: (hull[i - 1], hull[i], hull[(i + 1) % k])) <= 0):
        raise CertificateRejected("polygon certificate: the hull is not strictly convex at some vertex")
    return H


def _ring_from_winding(pl: _Plane, hull: list[int]) -> list[int]:
    """The hull rotated to start at the first vertex of the upper half-plane; checks it winds once."""
    k = len(hull)

    def half(j: int) -> int:
        gx, gy = pl.rows[j]
        return 0 if (gy > 0 or (gy == 0 and gx > 0)) else 1

    hs = [half(j) for j in hull]
    if sum(1 for i in range(k) if hs[i] == 1 and hs[(i + 1) % k] == 0) != 1:
        raise CertificateRejected("polygon certificate: the hull does not wind exactly once around 0")
    r0 = next(i for i in range(k) if hs[i] == 0 and hs[i - 1] == 1)
    return hull[r0:] + hull[:r0]


def _check_points_in_wedges(pl: _Plane, ring: list[int], others: list[int]) -> None:
    """Every other q_j lies in the closed triangle (0, v_t, v_{t+1}) of its angular wedge."""
    k = len(ring)
    x, y = pl.x, pl.y
    R = np.array([pl.pos[j] for j in ring])
    O = np.array([pl.pos[j] for j in others])
    ang_r = np.arctan2(y[R], x[R]) % (2 * np.pi)
    w = np.searchsorted(ang_r, np.arctan2(y[O], x[O]) % (2 * np.pi), side="right") - 1
    w[w < 0] = k - 1
    sa = pl.d2_signs(R[w], O, lambda i: (ring[w[i]], others[i]))
    sb = pl.d2_signs(O, R[(w + 1) % k], lambda i: (others[i], ring[(w[i] + 1) % k]))
    for i in np.flatnonzero((sa < 0) | (sb < 0)).tolist():  # wrong float wedge: linear exact scan
        j = others[i]
        found = next((t for t in range(k) if _sgn(pl.d2(ring[t], j)) >= 0 and _sgn(pl.d2(j, ring[(t + 1) % k])) >= 0),
                     None)
        if found is None:
            raise CertificateRejected(f"polygon certificate: point {j} lies in no wedge")
        w[i] = found
    s = pl.o3_signs(R[w], R[(w + 1) % k], O, lambda i: (ring[w[i]], ring[(w[i] + 1) % k], others[i]))
    if np.any(s < 0):
        j = others[int(np.flatnonzero(s < 0)[0])]
        raise CertificateRejected(f"polygon certificate: point {j} lies outside the claimed hull")


def _largest_normal_sq(pl: _Plane, hull: list[int], H: np.ndarray) -> Any:
    """max over the hull's edges of the squared normal, exactly.

    The float estimate of an edge's squared normal, n1^2 + n2^2 over a^2, is enclosed with a
    forward error bound (inputs within a few ulp of the exact rows, a few roundings per product):
    every edge whose upper end reaches the largest lower end is evaluated exactly, and so is every
    edge whose determinant a is not separated from 0 by its error bound. The maximum is therefore
    the exact maximum over all edges, whatever the cancellation in a.
    """
    k = len(hull)
    N = np.roll(H, -1)
    x, y, hf = pl.x, pl.y, pl.hf
    a_ = x[H] * y[N] - y[H] * x[N]
    n1 = hf[H] * y[N] - hf[N] * y[H]
    n2 = hf[N] * x[H] - hf[H] * x[N]
    u = 2 * PRODUCT_FILTER_RTOL  # relative error of a float product of faithful images, with slack
    ea = u * (np.abs(x[H] * y[N]) + np.abs(y[H] * x[N]))
    e1 = u * (np.abs(hf[H] * y[N]) + np.abs(hf[N] * y[H]))
    e2 = u * (np.abs(hf[N] * x[H]) + np.abs(hf[H] * x[N]))
    a_lo = np.abs(a_) - ea
    unsure = ~(a_lo > 0)  # the float determinant does not bound the exact one away from 0
    safe_lo = np.where(unsure, 1.0, a_lo)
    num_lo = np.maximum(np.abs(n1) - e1, 0.0) ** 2 + np.maximum(np.abs(n2) - e2, 0.0) ** 2
    num_hi = (np.abs(n1) + e1) ** 2 + (np.abs(n2) + e2) ** 2
    est_lo = num_lo / (np.abs(a_) + ea) ** 2 * (1 - 4 * u)
    est_hi = num_hi / safe_lo ** 2 * (1 + 4 * u)
    best_lo = float(np.max(np.where(unsure, 0.0, est_lo))) if k else 0.0
    cand = np.flatnonzero(unsure | ~(est_hi < best_lo)).tolist()
    return max(pl.normal_sq(hull[i], hull[(i + 1) % k]) for i in cand)


def verify_polygon(rows: Any, h: Any, cert: PolygonCertificate,
                   floats: tuple[np.ndarray, np.ndarray] | None = None) -> Any:
    """Exact check of a :class:`PolygonCertificate`; returns delta^2 (fmpq).

    Parameters
    ----------
    rows : mapping
        Row index j -> exact 2-D row g_j (fmpq); q_j = g_j / h_j.
    h : mapping
        j -> h_j (fmpq; ||u_j||^2 / 2 for the Voronoi form, 1 for points).
    cert : PolygonCertificate
    floats : (ndarray, ndarray), optional
        Float images of the rows and of h (within a few ulp), in sorted-key order.

    Raises
    ------
    NotCertified
        If the hull is not conv(Q), or the argmax or the value is wrong (see the module docstring).
    """
    hull = list(cert.hull)
    k = len(hull)
    if k < 3 or len(set(hull)) != k or any(j not in rows for j in hull):
        raise CertificateRejected("polygon certificate: the hull must list at least 3 distinct valid rows")
    pl = _Plane(rows, h, floats)
    H = _check_convex_around_zero(pl, hull)
    ring = _ring_from_winding(pl, hull)
    hull_set = set(hull)
    others = [j for j in pl.keys if j not in hull_set]
    if others:
        _check_points_in_wedges(pl, ring, others)
    best = _largest_normal_sq(pl, hull, H)
    if not (0 <= cert.argmax < k) or pl.normal_sq(hull[cert.argmax], hull[(cert.argmax + 1) % k]) != best:
        raise CertificateRejected("polygon certificate: the argmax edge is not one of largest normal")
    if cert.value_sq != best:
        raise CertificateRejected("polygon certificate: the value does not equal the largest squared normal")
    return best
