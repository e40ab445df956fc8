"""Why the delta/c_2 bound cannot hold on over-braced graphs (bounds-B): self-stress equilibria.

``prop2.self_stress``: in R^2, a graph with M > 2N - 3 edges has, at every configuration x, a
self-stress w(x) != 0 (R(x)^T w = (B ⊗ I) D_z w = 0), and every x with e(x) = t w(x) is an
equilibrium in Psi for *every* choice of action sets (its request is exactly 0, inside every
open cell), with ||e|| = |t| ||w|| independent of delta_i.

Proof (checked here). R(x) is M x 2N and annihilates the three trivial motions (two translations
and the rotation (-x_i2, x_i1)), which are linearly independent whenever two points differ, so
rank R <= 2N - 3 < M and Ker R^T != {0}. If e = t w then (B ⊗ I) D_z e = R^T e = t R^T w = 0.
The identities R t_1 = R t_2 = R rho = 0 are verified symbolically with sympy on K_4 and K_5 (a
generic symbolic configuration); the construction is exercised exactly on random rational K_4
instances: pick x, an exact rational self-stress w (nullspace of R^T over Q), t, and set
d_k^2 = ||z_k||^2 - t w_k; then the exact request is 0.
"""

from __future__ import annotations

import flint
import numpy as np

from proofs._framework import Context, Obligation, Verdict

Q = flint.fmpq
STATEMENT = ("Over-braced graphs (M > 2N - 3 in R^2) have a self-stress w(x) at every configuration, and any x "
             "with e(x) = t w(x) is an equilibrium in Psi for all action sets, with ||e|| = |t| ||w|| "
             "independent of the delta_i.")


def _trivial_identities(n: int) -> bool:
    import sympy as sp

    edges = [(i, j) for i in range(n) for j in range(i + 1, n)]
    x = sp.symbols(f"x0:{2 * n}", real=True)
    R = sp.zeros(len(edges), 2 * n)
    for k, (i, j) in enumerate(edges):
        for a in range(2):
            R[k, 2 * i + a] = x[2 * i + a] - x[2 * j + a]
            R[k, 2 * j + a] = -(x[2 * i + a] - x[2 * j + a])
    t1 = sp.Matrix([1 if r % 2 == 0 else 0 for r in range(2 * n)])
    t2 = sp.Matrix([1 if r % 2 == 1 else 0 for r in range(2 * n)])
    rho = sp.Matrix([(-x[r + 1] if r % 2 == 0 else x[r - 1]) for r in range(2 * n)])
    return all(sp.expand(v) == 0 for vec in (R * t1, R * t2, R * rho) for v in vec)


def _exact_instance(rng: np.random.Generator) -> dict:
    """Random rational K4 configuration, exact self-stress, distances making it an equilibrium."""
    n, edges = 4, [(i, j) for i in range(4) for j in range(i + 1, 4)]
    x = [[Q(int(v), 8) for v in row] for row in rng.integers(-16, 16, size=(n, 2))]
    z = [[x[i][a] - x[j][a] for a in range(2)] for i, j in edges]
    # R^T (2N x M) over Q; its nullspace by exact row reduction
    RT = flint.fmpq_mat(2 * n, len(edges))
    for k, (i, j) in enumerate(edges):
        for a in range(2):
            RT[2 * i + a, k] = z[k][a]
            RT[2 * j + a, k] = -z[k][a]
    rref, rank = RT.rref()
    if rank >= len(edges):
        return {}
    pivots, r = [], 0
    for c in range(len(edges)):
        if r < rank and rref[r, c] != 0:
            pivots.append(c)
            r += 1
    free = [c for c in range(len(edges)) if c not in pivots][0]
    w = [Q(0)] * len(edges)
    w[free] = Q(1)
    for row, c in enumerate(pivots):
        w[c] = -rref[row, free]
    L2 = [z[k][0] ** 2 + z[k][1] ** 2 for k in range(len(edges))]
    wmax = max(abs(v) for v in w)
    t = min(L2) / (4 * wmax)  # keeps d_k^2 = L2_k - t w_k >= 3/4 min L2 > 0
    d2 = [L2[k] - t * w[k] for k in range(len(edges))]
    e = [L2[k] - d2[k] for k in range(len(edges))]
    y = [[Q(0), Q(0)] for _ in range(n)]
    for k, (i, j) in enumerate(edges):
        for a in range(2):
            y[i][a] += e[k] * z[k][a]
            y[j][a] -= e[k] * z[k][a]
    return {"x": x, "w": w, "t": t, "d2": d2, "e": e, "request_is_zero": all(c == 0 for row in y for c in row),
            "e_nonzero": any(v != 0 for v in e), "c1": min(d2), "e_sq": sum((v * v for v in e), Q(0))}


def decide(ctx: Context) -> Verdict:
    sizes = (4,) if ctx.quick else (4, 5)
    ident = all(_trivial_identities(n) for n in sizes)
    rng = ctx.rng(31)
    made, ok_all, example = 0, True, None
    for _ in range(5 if ctx.quick else 25):
        inst = _exact_instance(rng)
        if not inst or min(inst["d2"]) <= 0:
            continue
        made += 1
        ok = inst["request_is_zero"] and inst["e_nonzero"]
        ok_all = ok_all and ok
        if example is None and ok:
            example = inst
    holds = ident and ok_all and made > 0
    details = {"trivial_motion_identities": ident, "exact_instances": made}
    if example is not None:
        details["example"] = {
            "graph": "K4", "state": [[str(c) for c in row] for row in example["x"]],
            "self_stress": [str(v) for v in example["w"]], "t": str(example["t"]),
            "distances_squared": [str(v) for v in example["d2"]],
            "norm_e_sq": str(example["e_sq"]), "e_below_c1": example["e_sq"] < example["c1"] ** 2,
        }
    return Verdict(id="prop2.self_stress", statement=STATEMENT, verdict="holds" if holds else "fails",
                   method=("sympy: R annihilates the trivial motions (rank R <= 2N - 3 < M); exact rational "
                           "construction on random K4 configurations (nullspace of R^T over Q): request exactly 0"),
                   counterexample=None, details=details)


OBLIGATIONS = [Obligation(id="prop2.self_stress", statement=STATEMENT, decide=decide)]
