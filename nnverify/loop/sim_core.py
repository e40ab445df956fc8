"""Scalar-generic building blocks of the event-driven simulator (private).

Everything here works on plain Python lists of scalars, where a scalar is either a Python
``float`` (float mode, decisions with tolerances) or an exact number (exact mode, every decision
exact, tolerances zero): a :class:`flint.fmpq`, or for algebraic data (sqrt(3)/2, cos(2 pi/5))
an element of the one number field Q(theta) of the run
(:class:`nnverify.numbers.field.FieldElem`: exact zero test of the residue, sign by balls).  Systems in the paper are tiny (N <= 7, m = 2, card U_i = 4),
so pure-Python loops beat numpy call overhead here and one code path serves both modes.

The closed loop is x' in K(Phi(eta(x))) with eta = -grad W(x), where
W = V = 1/2 x^T (L (x) I) x (consensus, eq:cl_nnc_x) or W = J = 1/4 <e, e> (formation,
eq:cl_z_nnc).  Both are written edge-wise with edge k = (p, q), z_k = x_p - x_q:

* consensus: eta_p -= z_k, eta_q += z_k;
* formation: eta_p -= e_k z_k, eta_q += e_k z_k with e_k = ||z_k||^2 - d_k^2.

The directional derivative of eta along a velocity u is eta' = -H u with H = hess W:
edge-wise h_k = v_k (consensus) or h_k = e_k v_k + 2 z_k <z_k, v_k> (formation), v_k = u_p - u_q,
and eta'_p -= h_k, eta'_q += h_k.
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from typing import Any

import flint

from nnverify.numbers.field import FieldElem

Vec = list  # list of m scalars


def dot(a: Sequence[Any], b: Sequence[Any]) -> Any:
    """<a, b> (exact for fmpq, since 0 + fmpq is an fmpq)."""
    return sum(map(operator.mul, a, b))


def sub(a: Sequence[Any], b: Sequence[Any]) -> Vec:
    return list(map(operator.sub, a, b))


class Model:
    """Edge-wise description of one closed loop (consensus or formation) in one number field.

    Parameters
    ----------
    n_agents, dim
        N and m.
    edges
        Edge list (p, q), edge k oriented p -> q (z_k = x_p - x_q), as in SPEC section 3.
    actions
        ``actions[i][a]`` is action a of U_i as a tuple of scalars (row a of ``U_i.points``;
        row 0 is the zero action).
    d2
        Squared desired distances d_k^2 (formation) or None (consensus).
    exact
        True when every scalar is exact (fmpq, or FieldElem of one field).
    """

    def __init__(self, n_agents: int, dim: int, edges: Sequence[tuple[int, int]],
                 actions: Sequence[Sequence[Sequence[Any]]], d2: Sequence[Any] | None, *,
                 exact: bool, zero: Any) -> None:
        self.n = n_agents
        self.m = dim
        self.edges = [(int(p), int(q)) for p, q in edges]
        self.actions = [[list(a) for a in U] for U in actions]
        self.sq = [[dot(a, a) for a in U] for U in self.actions]
        # 2 max_a ||a||_1 per agent: scale of the float (VI) tolerance
        self.sqmax = [max(s) for s in self.sq]
        self.amax1 = [2.0 * max(sum(abs(float(c)) for c in a) for a in U) for U in self.actions]
        self.d2 = None if d2 is None else list(d2)
        self.formation = d2 is not None
        self.exact = exact
        self.zero = zero
        self._resp: dict[tuple[int, int], dict[int, Vec]] = {}  # consensus responses (state-free)
        self._diff: dict[tuple[int, int, int], Vec] = {}
        self.incident: list[list[tuple[int, int]]] = [[] for _ in range(n_agents)]  # (edge, sign b_ik)
        for k, (p, q) in enumerate(self.edges):
            self.incident[p].append((k, 1))
            self.incident[q].append((k, -1))

    # -- state functions ---------------------------------------------------------------------
    def zeros(self) -> list[Vec]:
        return [[self.zero] * self.m for _ in range(self.n)]

    def edge_vectors(self, x: Sequence[Vec]) -> list[Vec]:
        return [sub(x[p], x[q]) for p, q in self.edges]

    def errors(self, z: Sequence[Vec]) -> list[Any] | None:
        if not self.formation:
            return None
        return [dot(zk, zk) - d2 for zk, d2 in zip(z, self.d2)]

    def request(self, x: Sequence[Vec]) -> list[Vec]:
        """eta = -grad W(x): -(L (x) I) x or -(B (x) I) D_z e, shape (N, m)."""
        z = self.edge_vectors(x)
        e = self.errors(z)
        eta = self.zeros()
        for k, (p, q) in enumerate(self.edges):
            w = z[k] if e is None else [e[k] * c for c in z[k]]
            ep, eq = eta[p], eta[q]
            for c in range(self.m):
                ep[c] = ep[c] - w[c]
                eq[c] = eq[c] + w[c]
        return eta

    def linearization(self, x: Sequence[Vec]) -> tuple[list[Vec], list[Any] | None]:
        """(z, e) at x: the data the map u -> eta' = -H u needs (nothing for consensus)."""
        if not self.formation:
            return None, None
        z = self.edge_vectors(x)
        return z, self.errors(z)

    def eta_rate(self, lin: tuple[list[Vec], list[Any] | None], u: Sequence[Vec]) -> list[Vec]:
        """eta' = -H(x) u for the velocity u (exact for consensus; first order for formation)."""
        z, e = lin
        d = self.zeros()
        for k, (p, q) in enumerate(self.edges):
            v = sub(u[p], u[q])
            if e is None:
                h = v
            else:
                s = 2 * dot(z[k], v)
                h = [e[k] * v[c] + s * z[k][c] for c in range(self.m)]
            dp, dq = d[p], d[q]
            for c in range(self.m):
                dp[c] = dp[c] - h[c]
                dq[c] = dq[c] + h[c]
        return d

    def action_response(self, lin: tuple[list[Vec], list[Any] | None], j: int, a: int) -> dict[int, Vec]:
        """:meth:`response` to action index a of agent j (cached for consensus: H = L (x) I)."""
        if self.formation:
            return self.response(lin, j, self.actions[j][a])
        key = (j, a)
        r = self._resp.get(key)
        if r is None:
            r = self._resp[key] = self.response(lin, j, self.actions[j][a])
        return r

    def diff(self, i: int, a: int, b: int) -> Vec:
        """Action a minus action b of agent i (cached)."""
        key = (i, a, b)
        v = self._diff.get(key)
        if v is None:
            v = self._diff[key] = sub(self.actions[i][a], self.actions[i][b])
        return v

    def response(self, lin: tuple[list[Vec], list[Any] | None], j: int, a: Sequence[Any]) -> dict[int, Vec]:
        """Sparse eta' caused by u_j = a (all other inputs zero): agent -> vector."""
        z, e = lin
        out: dict[int, Vec] = {}
        for k, sgn in self.incident[j]:
            p, q = self.edges[k]
            if e is None:
                h = [sgn * c for c in a]
            else:
                s = 2 * sgn * dot(z[k], a)
                h = [sgn * e[k] * a[c] + s * z[k][c] for c in range(self.m)]
            for agent, sign in ((p, -1), (q, 1)):
                acc = out.get(agent)
                if acc is None:
                    out[agent] = [sign * c for c in h]
                else:
                    for c in range(self.m):
                        acc[c] = acc[c] + sign * h[c]
        return out

    def lyapunov(self, x: Sequence[Vec]) -> Any:
        """V = 1/2 ||z||^2 (consensus) or J = 1/4 ||e||^2 (formation)."""
        z = self.edge_vectors(x)
        if not self.formation:
            return sum((dot(zk, zk) for zk in z), self.zero) / 2
        e = self.errors(z)
        return sum((ek * ek for ek in e), self.zero) / 4

    def error_sq(self, x: Sequence[Vec]) -> Any:
        """||z||^2 (consensus) or ||e||^2 (formation)."""
        z = self.edge_vectors(x)
        if not self.formation:
            return sum((dot(zk, zk) for zk in z), self.zero)
        return sum((ek * ek for ek in self.errors(z)), self.zero)

    # -- nearest-neighbor geometry -------------------------------------------------------------
    def gaps(self, i: int, eta_i: Sequence[Any]) -> list[Any]:
        """||eta_i - a||^2 - ||eta_i||^2 = ||a||^2 - 2 <a, eta_i> for every a in U_i."""
        return [self.sq[i][a] - 2 * dot(act, eta_i) for a, act in enumerate(self.actions[i])]


def _exact(v: Any) -> Any:
    return v if isinstance(v, (flint.fmpq, FieldElem)) else flint.fmpq(v)


def solve_linear(A: list[list[Any]], b: list[Any], *, exact: bool, pivot_tol: float = 0.0) -> list[Any] | None:
    """Solve the square system A w = b by Gaussian elimination (partial pivoting in float).

    Returns None when A is singular (exactly, or to the relative pivot tolerance in float).
    """
    n = len(b)
    if exact:  # fmpq or elements of the run's number field Q(theta): every pivot test is exact
        M = [[_exact(v) for v in A[r]] + [_exact(b[r])] for r in range(n)]
    else:
        M = [[float(v) for v in A[r]] + [float(b[r])] for r in range(n)]
    scale = 0.0
    if not exact:
        scale = max((abs(v) for row in A for v in row), default=0.0)
        if scale == 0.0:
            return None
    for col in range(n):
        if exact:
            piv = next((r for r in range(col, n) if M[r][col] != 0), None)
            if piv is None:
                return None
        else:
            piv = max(range(col, n), key=lambda r: abs(M[r][col]))
            if abs(M[piv][col]) <= pivot_tol * scale:
                return None
        if piv != col:
            M[col], M[piv] = M[piv], M[col]
        pr = M[col]
        inv = 1 / pr[col] if exact else 1.0 / pr[col]
        for r in range(col + 1, n):
            f = M[r][col]
            if f == 0:
                continue
            f = f * inv
            row = M[r]
            for c in range(col, n + 1):
                row[c] = row[c] - f * pr[c]
    w: list[Any] = [None] * n
    for r in range(n - 1, -1, -1):
        s = M[r][n]
        for c in range(r + 1, n):
            s = s - M[r][c] * w[c]
        w[r] = s / M[r][r]
    return w
