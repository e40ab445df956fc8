"""States in the consensus invariant set Psi (helper of nnverify.strategies.consensus_psi_states).

Psi = {x : eta_i in int V_{U_i}(0) for all i}, eta = -(L ⊗ I_m) x. In eta-coordinates Psi is
P = (V_1 x ... x V_N) ∩ {sum_i eta_i = 0} (the image of -(L ⊗ I) is exactly the zero-sum
subspace for a connected graph), a convex set containing 0 in its relative interior. Every
point of P lies on a ray {s a : s >= 0} from 0 with a in the zero-sum subspace, and the ray
meets P in [0, s*) with s* = min_{i, j : <u_ij, a_i> > 0} (||u_ij||^2 / 2) / <u_ij, a_i>. So
drawing a and a fraction f in (0, 1) and setting eta = f s* a reaches all of P; x is then the
exact solution of L x = -eta with x_0 = 0, plus a translation along the consensus manifold.
"""

from __future__ import annotations

from typing import Any

import flint
import numpy as np

from nnverify.errors import InvalidInput

from nnverify.loop.system import System
from nnverify.loop.graphs import laplacian
from nnverify.loop.system import in_psi


def _facets_rational(S: "System") -> list[list[tuple[tuple[flint.fmpq, ...], flint.fmpq]]]:
    out = []
    for U in S.action_sets:
        rows = U.exact_rational_points()
        out.append([(tuple(u), sum((c * c for c in u), flint.fmpq(0)) / 2) for u in rows[1:]])
    return out


def ray_limit(S: "System", a: list[list[flint.fmpq]]) -> flint.fmpq | None:
    """s* of the module docstring for rational action sets (None: the ray never leaves)."""
    best = None
    for i, facets in enumerate(_facets_rational(S)):
        for u, h in facets:
            p = sum((x * y for x, y in zip(u, a[i])), flint.fmpq(0))
            if p > 0:
                v = h / p
                if best is None or v < best:
                    best = v
    return best


def ray_limit_float(S: "System", a: np.ndarray) -> float | None:
    """s* computed in floats (for algebraic or float action sets)."""
    best = None
    for i, U in enumerate(S.action_sets):
        P = U.points[1:]
        p = P @ a[i]
        h = 0.5 * np.einsum("pm,pm->p", P, P)
        pos = p > 0
        if np.any(pos):
            v = float(np.min(h[pos] / p[pos]))
            best = v if best is None else min(best, v)
    return best


def solve_from_request(S: "System", eta: list[list[flint.fmpq]]) -> list[list[flint.fmpq]]:
    """The x with x_0 = 0 and -(L ⊗ I) x = eta, exactly (eta must sum to 0)."""

    n, m = S.n_agents, S.dimension
    for t in range(m):
        if sum((eta[i][t] for i in range(n)), flint.fmpq(0)) != 0:
            raise InvalidInput("solve_from_request: eta does not sum to zero (not in the image of L)")
    L = laplacian(S.graph, exact=True)
    Lr = flint.fmpq_mat([[flint.fmpq(L[i][j]) for j in range(1, n)] for i in range(1, n)])
    rhs = flint.fmpq_mat([[-eta[i][t] for t in range(m)] for i in range(1, n)])
    X = Lr.solve(rhs)
    return [[flint.fmpq(0)] * m] + [[X[i, t] for t in range(m)] for i in range(n - 1)]


def zero_sum(a: list[list[flint.fmpq]]) -> list[list[flint.fmpq]]:
    """Project onto {sum_i a_i = 0}: subtract the mean."""
    n, m = len(a), len(a[0])
    mean = [sum((a[i][t] for i in range(n)), flint.fmpq(0)) / n for t in range(m)]
    return [[a[i][t] - mean[t] for t in range(m)] for i in range(n)]


def state_in_psi(S: "System", a: list[list[flint.fmpq]], f: flint.fmpq, shift: list[flint.fmpq],
                 *, cap: flint.fmpq) -> list[list[flint.fmpq]] | None:
    """x with eta(x) = f s* a (s* capped at ``cap``), translated by ``shift``; exact rationals.

    Returns None when the exact membership check fails after the float fallback's retries
    (algebraic action sets).
    """

    a = zero_sum(a)
    if all(c == 0 for r in a for c in r):
        eta = a
    else:
        rational = all(U.arithmetic != "algebraic" for U in S.action_sets)
        if rational:
            s = ray_limit(S, a)
            s = cap if s is None or s > cap else s
            eta = [[f * s * c for c in r] for r in a]
        else:
            af = np.array([[int(c.p) / int(c.q) for c in r] for r in a])
            sf = ray_limit_float(S, af)
            s = cap if sf is None else min(cap, flint.fmpq(*float(sf).as_integer_ratio()))
            g = f
            for _ in range(12):
                eta = [[g * s * c for c in r] for r in a]
                x = solve_from_request(S, eta)
                if in_psi(S, x, exact=True):
                    break
                g = g / 2
            else:
                return None
    x = solve_from_request(S, eta)
    return [[c + d for c, d in zip(r, shift)] for r in x]


def check_consensus_system(S: Any) -> "System":

    if not isinstance(S, System):
        raise InvalidInput(f"system must be an nnverify System, got {type(S).__name__}")
    return S
