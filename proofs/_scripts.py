"""Standalone confirmation scripts for the counterexamples of the audit.

:func:`script_for` turns the counterexample of a failed claim into a Python program that uses only
the standard library (``fractions``, ``math``, ``json``) -- no nnverify -- and rebuilds the
instance from scratch: the graph, the desired distances *from the target positions*, the Voronoi
bound delta_i of every action set (by exact vertex enumeration of V_{U_i}(0)), the state's
requests and errors. It prints what it computed and, on its last line, ``VIOLATED`` iff it
confirms the violation (else ``NOT VIOLATED``). Square roots are compared through rational
enclosures sqrt(q) in [lo, lo + 2^-b] (integer square roots), so every comparison is exact.
"""

from __future__ import annotations

import json
from typing import Any

PREAMBLE = r'''"""Confirms a counterexample of the audit of the nearest-neighbor control letter, from scratch.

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


DATA = json.loads(r"""__DATA__""")
N = DATA["agents"]
EDGES = [tuple(e) for e in DATA["edges"]]
'''

_FORMATION = r'''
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
'''

_CHECKS: dict[str, str] = {}

_CHECKS["lemma3"] = r'''
X = [Q(row[0]) for row in DATA["state"]]  # dimension m = 1
Z = [X[i] - X[j] for i, j in EDGES]  # z = (B^T (x) I) x, in Im(B^T (x) I) by construction
BZ = [sum((Z[k] * (1 if i == e[0] else -1) for k, e in enumerate(EDGES) if i in e), Q(0)) for i in range(N)]
z_sq, bz_sq = dot(Z, Z), dot(BZ, BZ)
print("delta := ||(B (x) I) z||, delta^2 =", bz_sq, "; ||z||^2 =", z_sq)
print("Lemma 3 claims ||z|| <= delta")
print("VIOLATED" if z_sq > bz_sq else "NOT VIOLATED")
'''

_CHECKS["lemma3.proof_kernel"] = r'''
X = [Q(row[0]) for row in DATA["state"]]
Z = [X[i] - X[j] for i, j in EDGES]  # in Im(B^T)
BZ = [sum((Z[k] * (1 if i == e[0] else -1) for k, e in enumerate(EDGES) if i in e), Q(0)) for i in range(N)]
print("z = B^T x =", [str(v) for v in Z], "; B z =", [str(v) for v in BZ])
print("the proof writes Ker(B) ∩ Im(B^T) = ∅; z lies in both, so the intersection is not empty")
print("VIOLATED" if all(v == 0 for v in BZ) else "NOT VIOLATED")
'''

_CHECKS["prop1"] = r'''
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
'''

_CHECKS["prop1.vdot"] = r'''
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
'''
_CHECKS["prop1.psi"] = _CHECKS["prop1.vdot"]

_CHECKS["prop2"] = _FORMATION + r'''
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
'''

_CHECKS["prop2.dze_lower"] = _FORMATION + r'''
DZE_SQ = sum((E[k] * E[k] * dot(Z[k], Z[k]) for k in range(len(EDGES))), Q(0))
print("||D_z e||^2 =", DZE_SQ, " c_2^2 ||e||^2 =", C2_SQ * E_SQ)
print("the proof claims ||D_z e|| >= c_2 ||e|| whenever ||e|| < c_1")
print("VIOLATED" if E_SQ < C1 * C1 and DZE_SQ < C2_SQ * E_SQ else "NOT VIOLATED")
'''

_CHECKS["prop2.lemma3_use"] = _FORMATION + r'''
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
'''

_CHECKS["prop2.c2_positive"] = _FORMATION + r'''
print("the proof claims c_2^2 = sum_k (d_k^2 - c_1) > 0 and divides by c_2")
print("VIOLATED" if C2_SQ <= 0 else "NOT VIOLATED")
'''

_CHECKS["prop2.edot"] = r'''
z = [Q(c) for c in DATA["z"]]
v = [Q(c) for c in DATA["zdot"]]
d2 = Q(DATA["d_squared"])
# e(h) = ||z + h v||^2 - d^2 = (||z||^2 - d^2) + 2 <z, v> h + ||v||^2 h^2, so e'(0) is the h-coefficient
coeff_h = 2 * dot(z, v)
paper = dot(z, v)  # D_z^T z' for one edge
print("e' =", coeff_h, "; the paper's D_z^T z' =", paper)
print("VIOLATED" if coeff_h != paper else "NOT VIOLATED")
'''

SCRIPT_IDS = tuple(_CHECKS)


def script_for(claim_id: str, data: dict[str, Any]) -> str:
    """The standalone script confirming ``claim_id``'s counterexample ``data`` (see module doc).

    ``data`` holds ``agents``, ``edges`` and the claim's exact instance (strings "p/q").
    """
    if claim_id not in _CHECKS:
        raise KeyError(f"no confirmation script for {claim_id}")
    blob = json.dumps(data, sort_keys=True)
    if '"""' in blob:
        raise ValueError("counterexample data may not contain triple quotes")
    return PREAMBLE.replace("__DATA__", blob) + _CHECKS[claim_id]
