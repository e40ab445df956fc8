"""Confirms a counterexample of the audit of the nearest-neighbor control letter, from scratch.

Standard library only (fractions, math, json); exact rational arithmetic throughout.
The last line printed is VIOLATED iff the violation is confirmed.
"""
import json
import math
from fractions import Fraction as Q


def sqrt_enclosure(x, bits=96):
    """Rationals lo <= sqrt(x) <= hi with hi - lo = 2^-bits (x >= 0 rational)."""
    x = Q(x)
    lo = Q(math.isqrt(x.numerator * 4 ** bits // x.denominator), 2 ** bits)
    return lo, lo + Q(1, 2 ** bits)


def dot(a, b):
    return sum((p * q for p, q in zip(a, b)), Q(0))


def a1_holds(U):
    """(A1) in 2-D, exactly: no c != 0 with <c, u> <= 0 for every u in U (candidates: c perpendicular
    to some u, which suffices: rotate a separating c until its boundary line meets a point of U)."""
    for u in U:
        if u == [0, 0]:
            continue
        for c in ([-u[1], u[0]], [u[1], -u[0]]):
            if all(dot(c, v) <= 0 for v in U):
                return False
    return True


def delta_sq(U):
    """delta^2 = max ||v||^2 over the vertices of V_U(0) = {eta : <u, eta> <= ||u||^2/2} (2-D)."""
    rows = [(u, dot(u, u) / 2) for u in U if any(c != 0 for c in u)]
    best = None
    for k, (a, b) in enumerate(rows):
        for c, d in rows[k + 1:]:
            det = a[0] * c[1] - a[1] * c[0]
            if det == 0:
                continue
            v = [(b * c[1] - a[1] * d) / det, (a[0] * d - b * c[0]) / det]
            if all(dot(u, v) <= h for u, h in rows):
                best = dot(v, v) if best is None else max(best, dot(v, v))
    return best


def strictly_inside_cell(U, eta):
    """eta in int V_U(0): 0 is the unique nearest action of eta (||eta - u|| > ||eta|| for u != 0)."""
    return all(dot(u, eta) < dot(u, u) / 2 for u in U if any(c != 0 for c in u))


def nearest(U, eta):
    """phi(eta): the indices of the nearest actions (ties included)."""
    d = [dot([a - b for a, b in zip(u, eta)], [a - b for a, b in zip(u, eta)]) for u in U]
    return [k for k, v in enumerate(d) if v == min(d)]


def rank(rows):
    """Rank of a rational matrix (list of rows) by Gaussian elimination."""
    A = [list(r) for r in rows]
    r = 0
    for c in range(len(A[0]) if A else 0):
        p = next((i for i in range(r, len(A)) if A[i][c] != 0), None)
        if p is None:
            continue
        A[r], A[p] = A[p], A[r]
        for i in range(len(A)):
            if i != r and A[i][c] != 0:
                f = A[i][c] / A[r][c]
                A[i] = [x - f * y for x, y in zip(A[i], A[r])]
        r += 1
    return r


DATA = json.loads(r"""{"agents": 4, "delta_sq": "2", "dimension": 1, "edges": [[0, 1], [1, 2], [2, 3]], "lambda2": 0.585786437626905, "minimality": "every connected graph with N < 4 agents satisfies Lemma 3 (exact PSD test of L^2 - L on all 3 of them); among the 6 connected graphs with N = 4, the failing ones were searched for the integer state with the smallest max |x_i|, then sum |x_i|", "note": "delta := ||(B\u2297I)z|| exactly; then ||z||^2 > delta^2 (exact integers)", "state": [["1"], ["0"], ["-1"], ["-2"]], "z_norm_sq": "3"}""")
N = DATA["agents"]
EDGES = [tuple(e) for e in DATA["edges"]]

X = [Q(row[0]) for row in DATA["state"]]  # dimension m = 1
Z = [X[i] - X[j] for i, j in EDGES]  # z = (B^T (x) I) x, in Im(B^T (x) I) by construction
BZ = [sum((Z[k] * (1 if i == e[0] else -1) for k, e in enumerate(EDGES) if i in e), Q(0)) for i in range(N)]
z_sq, bz_sq = dot(Z, Z), dot(BZ, BZ)
print("delta := ||(B (x) I) z||, delta^2 =", bz_sq, "; ||z||^2 =", z_sq)
print("Lemma 3 claims ||z|| <= delta")
print("VIOLATED" if z_sq > bz_sq else "NOT VIOLATED")
