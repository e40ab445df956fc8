"""Exact membership in Psi and certified lower bounds from witness states.

A state x is in the (closed) invariant set Psi iff 0 is a nearest action of every agent:
0 in phi_i(-(L⊗I)x)_i, i.e. <u, eta_i> <= ||u||^2/2 for every u in U_i with
eta_i = -(Lx)_i. This module decides that exactly for a rational x (every action of U_i is
tested, not only the facets), and turns a float candidate into a rational witness, shrinking it
toward consensus (x -> s x, s < 1) if rounding pushed it out: V_i is convex and contains 0, so
s * eta_i stays inside once eta_i is (nearly) inside.
"""

from __future__ import annotations

import math


import flint
import numpy as np

from nnverify.errors import InvalidInput, NotCertified
from nnverify.numbers.exact import fmpq_from_float, to_float
from nnverify.bounds.wc_problem import PsiProblem, rational_vector
from nnverify.bounds._types import CertifiedWitness
from nnverify.numbers.sign import exact_sign


def _nonneg(expr) -> bool:
    """Exact sign test expr >= 0 for an exact real (fmpq fast path)."""
    if isinstance(expr, flint.fmpq):
        return expr >= 0
    return exact_sign(expr) >= 0  # exact zero test and certified sign (Undecided otherwise)


def eta_exact(problem: PsiProblem, x: list[list[flint.fmpq]]) -> list[list[flint.fmpq]]:
    """eta = -(L⊗I) x exactly (L is an integer matrix)."""
    N, m = problem.n_agents, problem.dimension
    L = problem.laplacian
    out = []
    for i in range(N):
        row = []
        for k in range(m):
            s = flint.fmpq(0)
            for j in range(N):
                if L[i, j]:
                    s += int(L[i, j]) * x[j][k]
            row.append(-s)
        out.append(row)
    return out


def agent_in_psi(U, eta: list[flint.fmpq]) -> bool:
    """0 in phi_U(eta), decided exactly against every action of U (in U's number field)."""
    if U.exact_points is None:
        pts = [[fmpq_from_float(float(c)) for c in row] for row in U.points[1:]]
    else:
        pts = [list(r) for r in U.exact_points[1:]]  # fmpq or one field's elements (no sympy)
    for u in pts:
        val = sum((c * c for c in u), flint.fmpq(0)) / 2 - sum((c * e for c, e in zip(u, eta)), flint.fmpq(0))
        if not _nonneg(val):
            return False
    return True


def in_psi_problem(problem: PsiProblem, x: list[list[flint.fmpq]]) -> tuple[bool, list[int]]:
    """Exact test that x lies in the closed Psi of a reduced problem; (verdict, violating agents).

    The same set as :func:`nnverify.loop.system.in_psi` with ``closed=True, exact=True``, decided
    on the problem's exact cell rows (shared with the worst-case search).
    """
    eta = eta_exact(problem, x)
    bad = [i for i, c in enumerate(problem.cells) if not agent_in_psi(c.U, eta[i])]
    return (not bad), bad


def z_norm_sq_exact(problem: PsiProblem, x: list[list[flint.fmpq]]) -> flint.fmpq:
    """||z||^2 = sum over edges ||x_i - x_j||^2, exactly."""
    s = flint.fmpq(0)
    for i, j in problem.edges:
        for k in range(problem.dimension):
            d = x[i][k] - x[j][k]
            s += d * d
    return s


def sqrt_down(q: flint.fmpq) -> float:
    """A float s with s^2 <= q (a certified lower bound on sqrt(q))."""
    if q <= 0:
        return 0.0
    s = math.sqrt(to_float(q))
    while fmpq_from_float(s) ** 2 > q:
        s = math.nextafter(s, 0.0)
    return s


def sqrt_up(q: flint.fmpq) -> float:
    """A float s with s^2 >= q (a certified upper bound on sqrt(q))."""
    if q <= 0:
        return 0.0
    s = math.sqrt(to_float(q))
    while fmpq_from_float(s) ** 2 < q:
        s = math.nextafter(s, math.inf)
    return s


def certify_witness(problem: PsiProblem, x_float: np.ndarray) -> CertifiedWitness:
    """Round a float state to a rational one in Psi (shrinking toward consensus if needed).

    Returns
    -------
    CertifiedWitness
        ``x`` (rational, N x m), ``x_float``, ``z_sq`` (exact ||z||^2), ``lower`` (float with
        lower^2 <= z_sq), ``shrink`` (the factor s applied, 1 if none).

    Raises
    ------
    NotCertified
        If no shrink factor down to 1 - 2^-4 puts the state in Psi.
    """
    N, m = problem.n_agents, problem.dimension
    x_float = np.asarray(x_float, dtype=float)
    if x_float.shape != (N, m) or not np.all(np.isfinite(x_float)):
        raise InvalidInput(f"witness state must be a finite ({N}, {m}) array, got shape {x_float.shape}")
    x_float = x_float - x_float[-1]
    flat = rational_vector(x_float)
    base = [flat[i * m:(i + 1) * m] for i in range(N)]
    for k in (None, 40, 32, 24, 16, 8, 4):
        s = flint.fmpq(1) if k is None else 1 - flint.fmpq(1, 1 << k)
        x = [[c * s for c in row] for row in base]
        ok, _ = in_psi_problem(problem, x)
        if ok:
            zs = z_norm_sq_exact(problem, x)
            return CertifiedWitness(x=x, x_float=np.array([[to_float(c) for c in r] for r in x]), z_sq=zs,
                                    lower=sqrt_down(zs), shrink=s)
    raise NotCertified("the candidate worst-case state could not be placed in Psi exactly")


def certify_exact_v(problem: PsiProblem, v: list[flint.fmpq]) -> CertifiedWitness | None:
    """Witness from an exact reduced point v: x_hat = -Lhat^{-1} v, x_N = 0 (exact).

    Returns None when the state is not in Psi (then the caller falls back on rounding).
    """
    N, m = problem.n_agents, problem.dimension
    Li = problem.Lhat_inv_exact
    x = []
    for a in range(N - 1):
        row = []
        for d in range(m):
            s = flint.fmpq(0)
            for b in range(N - 1):
                q = Li[a, b]
                if q != 0:
                    s -= q * v[b * m + d]
            row.append(s)
        x.append(row)
    x.append([flint.fmpq(0)] * m)
    ok, _ = in_psi_problem(problem, x)
    if not ok:
        return None
    zs = z_norm_sq_exact(problem, x)
    return CertifiedWitness(x=x, x_float=np.array([[to_float(c) for c in r] for r in x]), z_sq=zs,
                            lower=sqrt_down(zs), shrink=flint.fmpq(1))
