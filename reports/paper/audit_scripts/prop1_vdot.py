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


DATA = json.loads(r"""{"W_i": [["0", "0"], ["1", "0"], ["0", "-1"]], "action_sets": [[["0", "0"], ["1", "0"], ["-1", "0"], ["0", "1"], ["0", "-1"]], [["0", "0"], ["1", "0"], ["-1", "0"], ["0", "1"], ["0", "-1"]]], "agent": 0, "agents": 2, "edges": [[0, 1]], "eta_i": ["1/2", "-1/2"], "graph": {"agents": 2, "edges": [[0, 1]]}, "inner_products_<-eta_i,u>": ["0", "-1/2", "-1/2"], "note": "0 is in W_i together with a nonzero action, so eta_i is on the boundary of V_i (not in int V_i) while every agent can take u = 0: V' = 0 is attained and x(t) = x is a Krasovskii solution", "state": [["-1/2", "1/2"], ["0", "0"]]}""")
N = DATA["agents"]
EDGES = [tuple(e) for e in DATA["edges"]]

U = [[[Q(c) for c in u] for u in s] for s in DATA["action_sets"]]
X = [[Q(c) for c in row] for row in DATA["state"]]
m = len(X[0])
LX = [[Q(0)] * m for _ in range(N)]
for i, j in EDGES:
    for a in range(m):
        LX[i][a] += X[i][a] - X[j][a]
        LX[j][a] -= X[i][a] - X[j][a]
eta = [[-c for c in row] for row in LX]
W = [nearest(U[i], eta[i]) for i in range(N)]
zero_everywhere = all(any(all(c == 0 for c in U[i][k]) for k in W[i]) for i in range(N))
boundary = [i for i in range(N) if not strictly_inside_cell(U[i], eta[i])]
print("nearest actions phi_i(eta_i):", [[[str(c) for c in U[i][k]] for k in W[i]] for i in range(N)])
print("0 is a nearest action of every agent (so x(t) = x is a Krasovskii solution and V' = 0 is attained):",
      zero_everywhere)
print("agents whose request is NOT in int V_i (the paper says V' < 0 there):", boundary)
print("VIOLATED" if zero_everywhere and boundary else "NOT VIOLATED")
