"""Realisable, minimal counterexamples of the formation claims (Proposition 2 and its proof steps).

Every formation instance of the audit carries ``target_positions`` p: a configuration that realises
the desired distances exactly, d_k^2 = ||p_i - p_j||^2 (rational p, so exact). :func:`check_realisable`
re-derives d from p and rejects an instance whose distances do not match (an unrealisable instance
is a defect of the audit, never a verdict).

Minimality (fewest agents). With one edge (N = 2), c_2^2 = sum_k (d_k^2 - c_1) = 0: the bound
delta/c_2 is infinite and c_2 ||e|| = 0, so neither ``prop2`` nor ``prop2.dze_lower`` can fail;
N = 3 is the fewest agents, and a path suffices: e concentrated on the short edge (d_1 = 1) while a
long edge (d_2 = L) inflates c_2 = sqrt(L^2 - 1) -- the proof's c_2 bounds sum_k ||z_k||^2 from
below where min_k ||z_k||^2 is needed. ``prop2.lemma3_use`` needs a cycle (on a tree Im(B^T ⊗ I)
is everything), so a triangle (N = 3) is the fewest agents. The searches below are exhaustive over
small integer/dyadic parameters in a fixed order of size, so the first hit is the smallest.
"""

from __future__ import annotations

import itertools
from typing import Any

import flint

from proofs._framework import Inconclusive
from proofs.prop2_common import Instance, exact_quantities, in_psi, qparse, qstr

Q = flint.fmpq

PATH3 = [(0, 1), (1, 2)]
TRIANGLE = [(0, 1), (1, 2), (0, 2)]


def realised_d2(edges, positions) -> list[flint.fmpq]:
    """d_k^2 = ||p_i - p_j||^2 for the target positions p (exact)."""
    return [sum(((positions[i][a] - positions[j][a]) ** 2 for a in range(len(positions[0]))), Q(0))
            for i, j in edges]


def check_realisable(ce: dict[str, Any], claim: str) -> None:
    """Raise Inconclusive unless ce's target positions realise its desired distances exactly."""
    if "target_positions" not in ce:
        raise Inconclusive(f"{claim}: formation counterexample without target_positions (realisability unchecked)")
    edges = [tuple(e) for e in ce["edges"]]
    p = [[qparse(c) for c in row] for row in ce["target_positions"]]
    if len(p) != int(ce["agents"]):
        raise Inconclusive(f"{claim}: {len(p)} target positions for {ce['agents']} agents")
    d2 = realised_d2(edges, p)
    if "distances_squared" in ce and [qparse(v) for v in ce["distances_squared"]] != d2:
        raise Inconclusive(f"{claim}: the desired distances are not realised by the target positions "
                           "(unrealisable instance: a defect of the audit)")


def _cross(s: flint.fmpq) -> list[list[flint.fmpq]]:
    z = Q(0)
    return [[z, z], [s, z], [-s, z], [z, s], [z, -s]]


def _as_json(inst: Instance, p, family: str) -> dict[str, Any]:
    ce = inst.as_json()
    ce.update({"agents": inst.n, "edges": [list(e) for e in inst.edges], "family": family,
               "target_positions": [[qstr(c) for c in row] for row in p],
               "action_sets": ce["agent_actions"]})
    return ce


def path3_instance(L: int, a: flint.fmpq, s: flint.fmpq, s2: flint.fmpq) -> tuple[Instance, list]:
    """Path 0-1-2, targets (0,0), (1,0), (1+L,0) (d^2 = 1, L^2); state x_1 = 0, x_0 = (a, a),
    x_2 = (L, 0): e = (2a^2 - 1, 0), requests ∓e_1 (a, a) at agents 0, 1 and 0 at agent 2; agents 0, 1
    have {0, ±s e_1, ±s e_2}, agent 2 the same scaled s2."""
    p = [[Q(0), Q(0)], [Q(1), Q(0)], [Q(1 + L), Q(0)]]
    x = [[a, a], [Q(0), Q(0)], [Q(L), Q(0)]]
    inst = Instance(n=3, edges=list(PATH3), d2=realised_d2(PATH3, p), actions=[_cross(s), _cross(s), _cross(s2)], x=x)
    return inst, p


def minimal_prop2(recheck) -> tuple[dict[str, Any], int] | None:
    """Smallest path-3 instance refuting ||e|| <= delta/c_2 (exhaustive over a fixed small grid,
    in order of size); ``recheck`` is prop2's exact re-check. Returns (counterexample, tried)."""
    tried = 0
    for L in (2, 3, 4, 5):
        for den in (2, 4, 8):
            for num in range(1, 2 * den):
                a = Q(num, den)
                e1 = 2 * a * a - 1
                if e1 == 0 or not abs(e1) < 1:
                    continue
                for k in range(8):  # s = 2^-k... the smallest cell that contains the request
                    s = Q(2, 2 ** k)
                    if not abs(e1 * a) < s / 2:
                        break
                    tried += 1
                    inst, p = path3_instance(L, a, s, Q(1, 32))
                    try:
                        facts = recheck(inst.as_json())
                    except (AssertionError, ValueError):
                        continue
                    ce = _as_json(inst, p, "path3")
                    ce["facts"] = facts
                    ce["note"] = (
                        "every agent's request is strictly inside its Voronoi cell (checked exactly), so 0 is "
                        "each agent's unique nearest action: x(t) = x is the unique Krasovskii solution from x, "
                        "with z' = 0, e' = 0 and ||e(t)|| = ||e(0)|| < c_1 for all t, above delta/c_2 forever")
                    return ce, tried
    return None


def minimal_dze() -> tuple[dict[str, Any], int] | None:
    """Smallest path-3 instance with ||e|| < c_1 and ||D_z e|| < c_2 ||e|| (exhaustive, in order)."""
    tried = 0
    for L in (2, 3, 4, 5):
        for den in (1, 2, 4, 8):
            for num in range(1, 2 * den):
                a = Q(num, den)
                tried += 1
                inst, p = path3_instance(L, a, Q(1), Q(1))
                q = exact_quantities(inst)
                if q["e_sq"] != 0 and q["e_sq"] < q["c1"] ** 2 and q["dze_sq"] < q["c2_sq"] * q["e_sq"]:
                    ce = _as_json(inst, p, "path3")
                    for key in ("agent_actions", "action_sets"):
                        ce.pop(key, None)
                    ce["note"] = ("an inequality at one state with ||e|| < c_1: the error sits on the short edge, "
                                  "the long edge inflates c_2")
                    ce.update({"e": [qstr(v) for v in q["e"]], "norm_Dze_sq": qstr(q["dze_sq"]),
                               "c2_sq_times_norm_e_sq": qstr(q["c2_sq"] * q["e_sq"]), "c1": qstr(q["c1"])})
                    return ce, tried
    return None


def minimal_lemma3_use(in_image) -> tuple[dict[str, Any], int] | None:
    """Smallest triangle instance (targets with coordinates in {0..2}, state = targets + h/2 with
    h in {-1, 0, 1}^6) in Psi with ||e|| < c_1 and D_z e not in Im(B^T ⊗ I) (exhaustive, in order)."""
    tried = 0
    targets = []
    for c in itertools.product(range(3), repeat=3):
        p = [[Q(0), Q(0)], [Q(c[0]), Q(0)], [Q(c[1]), Q(c[2])]]
        if c[0] > 0 and c[2] > 0:  # a proper triangle with p_0 at the origin, p_1 on the axis
            targets.append(p)
    targets.sort(key=lambda p: (sum(abs(int(v.p)) for row in p for v in row), [str(v) for row in p for v in row]))
    moves = sorted(itertools.product((-1, 0, 1), repeat=6), key=lambda h: (sum(map(abs, h)), h))
    for p in targets:
        d2 = realised_d2(TRIANGLE, p)
        for h in moves:
            tried += 1
            x = [[p[i][a] + Q(h[2 * i + a], 2) for a in range(2)] for i in range(3)]
            inst = Instance(n=3, edges=list(TRIANGLE), d2=d2, actions=[], x=x)
            q = exact_quantities(inst)
            if q["e_sq"] == 0 or not q["e_sq"] < q["c1"] ** 2 or in_image(inst, q):
                continue
            # action sets {0, ±s e_1, ±s e_2} with s > 2 max |y_i|: every request strictly inside
            s = max([Q(1)] + [2 * abs(c) + 1 for row in q["y"] for c in row])
            inst.actions = [_cross(s)] * 3
            if not in_psi(inst, q["y"]):
                continue
            ce = _as_json(inst, p, "triangle")
            ce["e"] = [qstr(v) for v in q["e"]]
            ce["note"] = ("a state of Psi (an equilibrium) with ||e|| < c_1 where D_z e has a component in "
                          "Ker(B ⊗ I) (the cycle sum is not 0), so Lemma 3 cannot be applied to D_z e")
            return ce, tried
    return None


def c2_zero_instance() -> dict[str, Any]:
    """One edge (N = 2), targets (0,0), (1,0): c_2^2 = d_1^2 - c_1 = 0."""
    p = [[Q(0), Q(0)], [Q(1), Q(0)]]
    return {"agents": 2, "edges": [[0, 1]], "target_positions": [[qstr(c) for c in row] for row in p],
            "distances_squared": [qstr(v) for v in realised_d2([(0, 1)], p)], "state": [["0", "0"], ["1", "0"]],
            "c2_squared": "0"}
