"""Known designs (regular polygon, simplex, cross-polytope) and the snap of float designs to
exact numbers.

Every design is a list of exact rows (sympy expressions or rationals), zero row excluded.  Float
designs are snapped to rational points exactly on the sphere of radius R by the inverse
stereographic projection: a unit w with largest entry |w_k| is sent to t = w_{-k} / (1 + |w_k|),
t is rounded to rationals with denominators <= D, and
w' = ((1 - |t|^2) sign(w_k) e_k + 2 t) / (1 + |t|^2) is rational with ||w'|| = 1 exactly.  So a
snapped design keeps one norm exactly and the lower bound of :mod:`nnverify.design.lower`
applies to it.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

__all__ = ["ALGEBRAIC_POLYGONS", "arcs_fill", "cross_polytope", "icosahedron", "polygon", "simplex", "snap_rows"]

#: regular p-gons whose exact (A1) and delta certificates the exact engine decides quickly
#: (their coordinates need at most square roots); other p are snapped to rational points
ALGEBRAIC_POLYGONS = frozenset({3, 4, 6, 8})


def _sym(R):
    import sympy as sp

    R = Fraction(R)
    return sp.Rational(R.numerator, R.denominator)


def polygon(p: int, R, *, phase: float = 0.0) -> tuple[list, np.ndarray]:
    """Regular p-gon of radius R: exact rows (cos, sin)(2 pi k / p) R and their floats."""
    import sympy as sp

    rows = [[_sym(R) * sp.cos(2 * sp.pi * k / p), _sym(R) * sp.sin(2 * sp.pi * k / p)]
            for k in range(p)]
    P = np.array([[float(c) for c in r] for r in rows])
    return rows, P


def cross_polytope(m: int, R) -> tuple[list, np.ndarray]:
    """+-R e_k, k = 1..m (rational)."""
    rows = []
    for k in range(m):
        for s in (1, -1):
            rows.append([s * R if j == k else Fraction(0) for j in range(m)])
    return rows, np.array([[float(c) for c in r] for r in rows])


def simplex(m: int, R) -> tuple[list, np.ndarray]:
    """Regular simplex of m + 1 vertices at norm R (exact, square roots only).

    Vertices e_1..e_m and a (1, .., 1) with a = (1 - sqrt(m+1)) / m, centred and scaled.
    """
    import sympy as sp

    a = (1 - sp.sqrt(m + 1)) / m
    V = [[sp.Integer(int(i == j)) for j in range(m)] for i in range(m)] + [[a] * m]
    c = [sum(v[j] for v in V) / (m + 1) for j in range(m)]
    V = [[v[j] - c[j] for j in range(m)] for v in V]
    n = sp.sqrt(sp.radsimp(sp.expand(sum(x * x for x in V[0]))))
    rows = [[sp.radsimp(_sym(R) * x / n) for x in v] for v in V]
    return rows, np.array([[float(c) for c in r] for r in rows])


def arcs_fill(kept: np.ndarray, p: int, R: float) -> np.ndarray:
    """m = 2: the p - k free directions spread evenly over the arcs between kept directions, the
    count per arc by the greedy allocation that attains the kept-arcs lower bound
    (:func:`nnverify.design.lower.lower_bound_kept_2d`)."""
    a = np.sort(np.mod(np.arctan2(kept[:, 1], kept[:, 0]), 2 * np.pi))
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * np.pi]]))
    counts = np.zeros(len(gaps), dtype=int)
    for _ in range(p - len(gaps)):
        counts[int(np.argmax(gaps / (counts + 1)))] += 1
    ang = [a[i] + gaps[i] * j / (counts[i] + 1) for i in range(len(gaps)) for j in range(1, counts[i] + 1)]
    return R * np.c_[np.cos(ang), np.sin(ang)].reshape(-1, 2)


def icosahedron(R: float) -> np.ndarray:
    """The 12 vertices (0, +-1, +-phi) and cyclic shifts, at norm R (float; snapped by the caller)."""
    phi = (1 + 5**0.5) / 2
    P = [(0.0, s, t * phi) for s in (1, -1) for t in (1, -1)]
    P = [q[k:] + q[:k] for q in P for k in range(3)]
    A = np.array(P, dtype=float)
    return R * A / np.linalg.norm(A, axis=1)[:, None]


def _snap_unit(w: np.ndarray, D: int) -> list[Fraction]:
    k = int(np.argmax(np.abs(w)))
    s = 1 if w[k] >= 0 else -1
    t = [Fraction(float(w[j]) / (1.0 + abs(float(w[k])))).limit_denominator(D)
         for j in range(len(w)) if j != k]
    t2 = sum((x * x for x in t), Fraction(0))
    out, it = [], iter(t)
    for j in range(len(w)):
        out.append(s * (1 - t2) / (1 + t2) if j == k else 2 * next(it) / (1 + t2))
    return out


def snap_rows(V: np.ndarray, R: Fraction, D: int) -> list[list[Fraction]]:
    """Rational rows of norm exactly R close to the float rows of V (any norm; directions kept)."""
    return [[R * c for c in _snap_unit(v / np.linalg.norm(v), D)] for v in np.asarray(V, float)]
