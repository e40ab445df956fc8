"""The worst case over the consensus invariant set Psi as a finite-dimensional problem.

With y = (L⊗I_m) x and w = -y, the closed invariant set of the nearest-neighbor consensus loop
is Psi = {x : w_i in V_i for all i}, V_i = V_{U_i}(0) = {eta : <u, eta> <= ||u||^2/2, u in U_i}.
Every w in the polytope

.. math:: P = \\{w : w_i \\in V_i,\\ \\textstyle\\sum_i w_i = 0\\}

is attained (Im(L⊗I) = {sum_i w_i = 0}), and ||z||^2 = x^T (L⊗I) x = w^T (L^+⊗I) w. Grounding
agent N (x_N = 0) gives the reduced form used everywhere here: with v = (w_1, ..., w_{N-1}) and
the grounded Laplacian Lhat (L without row and column N, positive definite for connected G),

.. math:: \\|z\\|^2 = f(v) = v^T (\\hat L^{-1} \\otimes I_m) v, \\qquad w_N = -\\textstyle\\sum_{i<N} v_i.

Each cell inequality becomes a row of ``G`` acting on [1; v]: g_p(v) = G_p [1; v] >= 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import flint
import numpy as np

from nnverify.errors import InvalidInput
from nnverify.numbers.exact import fmpq_from_float, to_float
from nnverify.bounds.wc_cells import CellData, cell_data
from nnverify.loop.graphs import as_graph, laplacian

#: Up to this many agents a matrix M(mu) > 0 of the worst-case bounds is decided by exact minors
#: (:func:`nnverify.numbers.psd.is_pd_rational`); above, by a verified factorisation
#: (:func:`nnverify.numbers.psd.is_pd_by_factor`), whose cost grows more slowly with N.
EXACT_MINORS_MAX_N = 40


@dataclass(frozen=True, eq=False)
class PsiProblem:
    """Data of max ||z|| over Psi in the reduced coordinates v (see module docstring).

    Attributes
    ----------
    n_agents, dimension : int
        N and m.
    edges : tuple of (i, j)
        The graph's oriented edges.
    laplacian : ndarray of int
        L = B B^T.
    Q : ndarray
        Lhat^{-1} ⊗ I_m, shape (n, n) with n = (N - 1) m.
    Lhat_inv_exact : flint.fmpq_mat
        Lhat^{-1} exactly.
    cells : tuple of CellData
        V_i as H-polytopes (float and exact), with delta_i.
    G : ndarray
        Stacked reduced constraints, shape (K, n + 1): row p is [b_p, -a_p^T E_i] so that
        g_p(v) = G_p [1; v] >= 0; ``owner[p]`` is the agent of row p.
    """

    n_agents: int
    dimension: int
    edges: tuple[tuple[int, int], ...]
    laplacian: np.ndarray
    Q: np.ndarray
    Lhat_inv_exact: Any
    cells: tuple[CellData, ...]
    G: np.ndarray
    owner: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Number of reduced variables (N - 1) m."""
        return (self.n_agents - 1) * self.dimension

    @property
    def arithmetic(self) -> str:
        """'rational' if every cell is rational, else 'algebraic'."""
        return "rational" if all(c.arithmetic == "rational" for c in self.cells) else "algebraic"

    @property
    def delta(self) -> np.ndarray:
        """delta_i of (eq:defCv), float, agent order."""
        return np.array([c.delta for c in self.cells])

    def full_w(self, v: np.ndarray) -> np.ndarray:
        """w = (v_1, ..., v_{N-1}, -sum v_i), shape (N, m)."""
        v = np.asarray(v, dtype=float).reshape(self.n_agents - 1, self.dimension)
        return np.vstack([v, -v.sum(axis=0, keepdims=True)])

    def objective(self, v: np.ndarray) -> float:
        """f(v) = ||z||^2 (float)."""
        v = np.asarray(v, dtype=float).ravel()
        return float(v @ self.Q @ v)

    def state_from_v(self, v: np.ndarray) -> np.ndarray:
        """A state x (N, m) with (L⊗I) x = -w, grounded at x_N = 0 (float)."""
        N, m = self.n_agents, self.dimension
        if N == 1:
            return np.zeros((1, m))
        Lhat = self.laplacian[:-1, :-1].astype(float)
        vv = np.asarray(v, dtype=float).reshape(N - 1, m)
        xh = np.linalg.solve(Lhat, -vv)
        return np.vstack([xh, np.zeros((1, m))])

    def v_from_state(self, x: np.ndarray) -> np.ndarray:
        """The reduced point of a state: v = -(Lhat ⊗ I)(x_hat - x_N), the inverse of :meth:`state_from_v`."""
        N, m = self.n_agents, self.dimension
        xx = np.asarray(x, dtype=float).reshape(N, m)
        xh = xx[:-1] - xx[-1]
        return (-(self.laplacian[:-1, :-1].astype(float) @ xh)).reshape(-1)

    def slack(self, v: np.ndarray) -> np.ndarray:
        """g_p(v) for every constraint row (float)."""
        return self.G[:, 0] + self.G[:, 1:] @ np.asarray(v, dtype=float).ravel()


def build_problem(graph, action_sets, *, where: str = "system") -> PsiProblem:
    """Assemble the reduced problem for a graph and one action set per agent.

    Raises
    ------
    InvalidInput
        If the number of action sets differs from N, dimensions disagree, or some U_i fails
        (A1) (its cell is unbounded, so Psi has no finite worst case).
    """

    graph = as_graph(graph, f"{where}: graph")  # an nnverify Graph, or a networkx graph converted
    sets = tuple(action_sets)
    N = graph.n_agents
    if len(sets) != N:
        raise InvalidInput(f"{where}: {len(sets)} action sets for {N} agents")
    m = sets[0].dimension
    for i, U in enumerate(sets):
        if U.dimension != m:
            raise InvalidInput(f"{where}: agent {i}'s action set has dimension {U.dimension}, agent 0's has {m}")
    cells = tuple(cell_data(U, where=f"{where}: agent {i}") for i, U in enumerate(sets))
    L = np.asarray(laplacian(graph)).astype(np.int64)
    Lhat_exact = flint.fmpq_mat([[int(v) for v in row[:-1]] for row in L[:-1]])
    Lhat_inv = Lhat_exact.inv()
    Linv_f = np.array([[to_float(Lhat_inv[i, j]) for j in range(N - 1)] for i in range(N - 1)])
    Q = np.kron(Linv_f, np.eye(m))
    n = (N - 1) * m
    rows, owner = [], []
    for i, c in enumerate(cells):
        for a, b in zip(c.A, c.b):
            r = np.zeros(n + 1)
            r[0] = b
            if i < N - 1:
                r[1 + i * m: 1 + (i + 1) * m] = -a
            else:
                for k in range(N - 1):
                    r[1 + k * m: 1 + (k + 1) * m] = a
            rows.append(r)
            owner.append(i)
    return PsiProblem(
        n_agents=N,
        dimension=m,
        edges=tuple(graph.edges),
        laplacian=L,
        Q=Q,
        Lhat_inv_exact=Lhat_inv,
        cells=cells,
        G=np.array(rows),
        owner=np.array(owner, dtype=int),
    )


def rational_vector(x: np.ndarray, *, denominator_bits: int = 40) -> list[flint.fmpq]:
    """Round floats to nearby rationals with denominator 2^denominator_bits (exact values)."""
    out = []
    scale = 1 << denominator_bits
    for v in np.asarray(x, dtype=float).ravel():
        if not np.isfinite(v):
            raise InvalidInput(f"non-finite coordinate {v!r} in a candidate state")
        out.append(flint.fmpq(int(round(v * scale)), scale))
    return out


__all__ = ["PsiProblem", "build_problem", "fmpq_from_float", "rational_vector"]
