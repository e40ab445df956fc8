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


DATA = json.loads(r"""{"action_sets": [[["0", "0"], ["1", "0"], ["-1", "0"], ["0", "1"], ["0", "-1"]], [["0", "0"], ["1", "0"], ["-1", "0"], ["0", "1"], ["0", "-1"]], [["0", "0"], ["1/32", "0"], ["-1/32", "0"], ["0", "1/32"], ["0", "-1/32"]]], "agent_actions": [[["0", "0"], ["1", "0"], ["-1", "0"], ["0", "1"], ["0", "-1"]], [["0", "0"], ["1", "0"], ["-1", "0"], ["0", "1"], ["0", "-1"]], [["0", "0"], ["1/32", "0"], ["-1/32", "0"], ["0", "1/32"], ["0", "-1/32"]]], "agents": 3, "distances_squared": ["1", "4"], "edges": [[0, 1], [1, 2]], "facts": {"c2_positive": true, "e_below_c1": true, "exceeds_paper_bound": true, "in_psi": true, "norm_e": 0.875, "paper_bound": 0.8292543400047218, "ratio": 1.0551648122758306}, "family": "path3", "graph": {"agents": 3, "edges": [[0, 1], [1, 2]]}, "minimality": "N = 2 (one edge) cannot fail: c_2 = 0, the bound is infinite; N = 3 fails (this path); smallest instance of an exhaustive grid (4 instances tried in order of size)", "note": "every agent's request is strictly inside its Voronoi cell (checked exactly), so 0 is each agent's unique nearest action: x(t) = x is the unique Krasovskii solution from x, with z' = 0, e' = 0 and ||e(t)|| = ||e(0)|| < c_1 for all t, above delta/c_2 forever", "state": [["1/4", "1/4"], ["0", "0"], ["2", "0"]], "target_positions": [["0", "0"], ["1", "0"], ["3", "0"]]}""")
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
ok = all(a1_holds(s) for s in U)
DELTA2 = [delta_sq(s) for s in U]
inside = all(strictly_inside_cell(U[i], [-c for c in Y[i]]) for i in range(N))
e_lo, _ = sqrt_enclosure(E_SQ)
c2_lo, _ = sqrt_enclosure(C2_SQ)
delta_hi = sum((sqrt_enclosure(d)[1] for d in DELTA2), Q(0))
print("(A1) for every U_i:", ok, "; delta_i^2:", [str(d) for d in DELTA2])
print("every request strictly inside its Voronoi cell (x is an equilibrium, the unique solution from x):",
      inside)
print("||e(0)|| < c_1:", E_SQ < C1 * C1, "; c_2 > 0:", C2_SQ > 0)
print("||e|| >=", float(e_lo), " and the bound delta/c_2 <=", float(delta_hi / c2_lo) if c2_lo > 0 else None)
print("the proof of Proposition 2 (and section IV) claims ||e|| <= delta/c_2 in Psi")
print("VIOLATED" if ok and inside and E_SQ < C1 * C1 and C2_SQ > 0 and c2_lo > 0 and e_lo * c2_lo > delta_hi
      else "NOT VIOLATED")
