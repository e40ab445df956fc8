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


DATA = json.loads(r"""{"action_sets": [[["0", "0"], ["5/2", "0"], ["-5/2", "0"], ["0", "5/2"], ["0", "-5/2"]], [["0", "0"], ["5/2", "0"], ["-5/2", "0"], ["0", "5/2"], ["0", "-5/2"]], [["0", "0"], ["5/2", "0"], ["-5/2", "0"], ["0", "5/2"], ["0", "-5/2"]]], "agent_actions": [[["0", "0"], ["5/2", "0"], ["-5/2", "0"], ["0", "5/2"], ["0", "-5/2"]], [["0", "0"], ["5/2", "0"], ["-5/2", "0"], ["0", "5/2"], ["0", "-5/2"]], [["0", "0"], ["5/2", "0"], ["-5/2", "0"], ["0", "5/2"], ["0", "-5/2"]]], "agents": 3, "cycle_sums": [["-1/4", "1"]], "distances_squared": ["1", "2", "1"], "e": ["0", "-3/4", "1/4"], "edges": [[0, 1], [1, 2], [0, 2]], "family": "triangle", "graph": {"agents": 3, "edges": [[0, 1], [1, 2], [0, 2]]}, "minimality": "graphs with N <= 2 are trees, where the step holds (Im(B^T \u2297 I) is everything); N = 3 (a triangle) fails: first hit of an exhaustive search (9 instances)", "note": "a state of Psi (an equilibrium) with ||e|| < c_1 where D_z e has a component in Ker(B \u2297 I) (the cycle sum is not 0), so Lemma 3 cannot be applied to D_z e", "state": [["0", "0"], ["1", "0"], ["1/2", "1"]], "target_positions": [["0", "0"], ["1", "0"], ["0", "1"]]}""")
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

U = [[[Q(c) for c in u] for u in s] for s in DATA["action_sets"]]
inside = all(strictly_inside_cell(U[i], [-c for c in Y[i]]) for i in range(N))
M = len(EDGES)
BT = []  # rows of B^T (x) I_m: edge k, coordinate a
for k, (i, j) in enumerate(EDGES):
    for a in range(m):
        row = [Q(0)] * (N * m)
        row[i * m + a], row[j * m + a] = Q(1), Q(-1)
        BT.append(row)
DZE = [E[k] * Z[k][a] for k in range(M) for a in range(m)]
r0 = rank([list(c) for c in zip(*BT)])  # rank of the column space of B^T (x) I
r1 = rank([list(c) for c in zip(*BT)] + [DZE])
print("state in Psi:", inside, "; ||e|| < c_1:", E_SQ < C1 * C1)
print("rank(B^T (x) I) =", r0, "; rank with D_z e appended =", r1)
print("the proof applies Lemma 3 to D_z e, i.e. claims D_z e in Im(B^T (x) I)")
print("VIOLATED" if inside and E_SQ < C1 * C1 and r1 > r0 else "NOT VIOLATED")
