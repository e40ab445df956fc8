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


DATA = json.loads(r"""{"action_sets": [[["0", "0"], ["2", "0"], ["-2", "0"], ["0", "2"], ["0", "-2"]], [["0", "0"], ["1/32", "0"], ["-1/32", "0"], ["0", "1/32"], ["0", "-1/32"]], [["0", "0"], ["1/32", "0"], ["-1/32", "0"], ["0", "1/32"], ["0", "-1/32"]], [["0", "0"], ["1/32", "0"], ["-1/32", "0"], ["0", "1/32"], ["0", "-1/32"]], [["0", "0"], ["1/32", "0"], ["-1/32", "0"], ["0", "1/32"], ["0", "-1/32"]], [["0", "0"], ["2", "0"], ["-2", "0"], ["0", "2"], ["0", "-2"]]], "agents": 6, "construction": {"j": 5, "k": 4}, "delta_sq": ["2", "1/2048", "1/2048", "1/2048", "1/2048", "2"], "edges": [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]], "graph": {"agents": 6, "edges": [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]], "family": "path"}, "in_interior_of_psi": true, "minimality": "N <= 5 cannot fail: ||z||^2 <= (N-1) S^2/4 <= S^2 (S = sum_i delta_i), proven via a spanning tree's flow and checked exactly on all 30 connected graphs with 2 <= N <= 5; N = 6 fails (this instance)", "note": "every agent's unique nearest action at this state is 0 (checked exactly), so x(t) = x for all t is the solution, and ||z(t)|| > sum_i delta_i forever", "paper_bound": 2.9168154723945086, "state": [["75/16", "75/16"], ["15/4", "15/4"], ["45/16", "45/16"], ["15/8", "15/8"], ["15/16", "15/16"], ["0", "0"]], "z_norm": 2.9646353064078554, "z_norm_sq": "1125/128"}""")
N = DATA["agents"]
EDGES = [tuple(e) for e in DATA["edges"]]

U = [[[Q(c) for c in u] for u in s] for s in DATA["action_sets"]]
X = [[Q(c) for c in row] for row in DATA["state"]]
m = len(X[0])
ok = all(a1_holds(s) for s in U)
D2 = [delta_sq(s) for s in U]
Z = [[a - b for a, b in zip(X[i], X[j])] for i, j in EDGES]
LX = [[Q(0)] * m for _ in range(N)]  # (L (x) I) x = (B (x) I) z
for k, (i, j) in enumerate(EDGES):
    for a in range(m):
        LX[i][a] += Z[k][a]
        LX[j][a] -= Z[k][a]
eta = [[-c for c in row] for row in LX]
inside = all(strictly_inside_cell(U[i], eta[i]) for i in range(N))
z_sq = sum((dot(z, z) for z in Z), Q(0))
z_lo, _ = sqrt_enclosure(z_sq)
bound_hi = sum((sqrt_enclosure(d)[1] for d in D2), Q(0))
print("(A1) for every U_i:", ok, "; delta_i^2:", [str(d) for d in D2])
print("every request -(Lx)_i strictly inside V_i (0 is every agent's unique nearest action, so x(t) = x"
      " is the Krasovskii solution from x):", inside)
print("||z||^2 =", z_sq, "; ||z|| >=", float(z_lo), "; sum_i delta_i <=", float(bound_hi))
print("Proposition 1 claims z(t) -> B_delta with delta = sum_i delta_i")
print("VIOLATED" if ok and inside and z_lo > bound_hi else "NOT VIOLATED")
