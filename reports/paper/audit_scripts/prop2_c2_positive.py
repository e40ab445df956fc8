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


DATA = json.loads(r"""{"agents": 2, "c2_squared": "0", "distances_squared": ["1"], "edges": [[0, 1]], "note": "one edge (the fewest agents): c_2^2 = d_1^2 - c_1 = 0; the same happens whenever all desired distances are equal (e.g. a regular polygon on a cycle, the circle design of section IV): delta/c_2 is undefined", "search_hit": [1, 1, 1], "state": [["0", "0"], ["1", "0"]], "target_positions": [["0", "0"], ["1", "0"]]}""")
N = DATA["agents"]
EDGES = [tuple(e) for e in DATA["edges"]]

P = [[Q(c) for c in row] for row in DATA["target_positions"]]
X = [[Q(c) for c in row] for row in DATA["state"]]
m = len(X[0])
D2 = [dot([a - b for a, b in zip(P[i], P[j])], [a - b for a, b in zip(P[i], P[j])]) for i, j in EDGES]
Z = [[a - b for a, b in zip(X[i], X[j])] for i, j in EDGES]
E = [dot(z, z) - d2 for z, d2 in zip(Z, D2)]
Y = [[Q(0)] * m for _ in range(N)]  # y = (B (x) I) D_z e; agent i requests eta_i = -y_i
for k, (i, j) in enumerate(EDGES):
    for a in range(m):
        Y[i][a] += E[k] * Z[k][a]
        Y[j][a] -= E[k] * Z[k][a]
E_SQ = dot(E, E)
C1 = min(D2)
C2_SQ = sum((v - C1 for v in D2), Q(0))
print("desired distances squared d_k^2 (from the target positions):", [str(v) for v in D2])
print("formation error e:", [str(v) for v in E], " ||e||^2 =", E_SQ, " c_1 =", C1, " c_2^2 =", C2_SQ)

print("the proof claims c_2^2 = sum_k (d_k^2 - c_1) > 0 and divides by c_2")
print("VIOLATED" if C2_SQ <= 0 else "NOT VIOLATED")
