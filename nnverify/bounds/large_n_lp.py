"""Sparse data and LPs of the large-N worst case of the consensus error over Psi.

The polytope of the disagreement inputs is

.. math:: P = \\{w : w_i \\in V_i = V_{U_i}(0)\\ \\forall i,\\ \\textstyle\\sum_i w_i = 0\\},

(w = -(L⊗I)x; Psi maps onto P), kept as a sparse HiGHS model with 2 N variables (m N in general)
so that only the objective changes between solves: support values max_{w in P} g . w for the
modal certificate and the steps of the successive-linearisation ascent (f(w) = w^T (L^+⊗I) w is
convex, so the LP step never decreases it). Every LP status is checked; a status other than
OPTIMAL raises :class:`nnverify.errors.SolverFailure`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import flint
import numpy as np

from nnverify.bounds.wc_cells import CellData, cell_data
from nnverify.bounds.wc_local import quiet_highs
from nnverify.errors import InvalidInput, NotCertified, SolverFailure
from nnverify.loop.graphs import as_graph
from nnverify.loop.system import System

__all__ = ["SparsePsi", "build_sparse_psi", "cell_vertices"]


def cell_vertices(c: CellData, m: int) -> list[list[flint.fmpq]]:
    """The vertices of V_i = {eta : A eta <= b} exactly (every m-subset of facets solved over Q).

    Raises
    ------
    NotCertified
        If the cell is not rational (algebraic action sets are left to the dense engine).
    """
    if c.arithmetic != "rational":
        raise NotCertified("large-N bound: algebraic cells are not supported")
    A = [[flint.fmpq(v) for v in row] for row in c.A_exact]
    b = [flint.fmpq(v) for v in c.b_exact]
    out: list[list[flint.fmpq]] = []
    for sub in itertools.combinations(range(len(A)), m):
        M = flint.fmpq_mat([A[r] for r in sub])
        if M.rank() < m:
            continue
        sol = M.solve(flint.fmpq_mat([[b[r]] for r in sub]))
        v = [sol[k, 0] for k in range(m)]
        if all(sum((a * x for a, x in zip(row, v)), flint.fmpq(0)) <= br for row, br in zip(A, b)) and v not in out:
            out.append(v)
    if len(out) < m + 1:
        raise NotCertified("large-N bound: a cell has too few vertices (unbounded?)")
    return out


@dataclass(eq=False)
class SparsePsi:
    """The sparse worst-case data of a consensus system.

    Attributes
    ----------
    n_agents, dimension : int
    edges : tuple of (i, j)
    laplacian : scipy.sparse.csc_matrix
        L = B B^T (float; exact integers).
    cells : list of CellData
        Distinct cells; ``cell_of[i]`` is agent i's.
    vertices : list of lists
        Exact vertices of each distinct cell; ``vert_f`` (N, J, m) float, per agent, padded.
    rho : list of fmpq
        rho_i >= delta_i^2 per agent.
    """

    n_agents: int
    dimension: int
    edges: tuple
    laplacian: Any
    cells: list
    cell_of: list
    vertices: list
    vert_f: np.ndarray
    rho: list
    _lu: Any = None
    _highs: Any = None
    lp_solves: int = 0
    _cache: dict = field(default_factory=dict)

    # --- f(w) = w^T (L^+ ⊗ I) w with one agent grounded -------------------------------------
    def potential(self, w: np.ndarray) -> np.ndarray:
        """y with L y = w (grounded at the last agent, y_N = 0), per coordinate; w sums to 0."""
        if self._lu is None:
            import scipy.sparse.linalg as spla

            self._lu = spla.splu(self.laplacian[:-1, :-1].tocsc())
        y = np.zeros_like(w)
        y[:-1] = self._lu.solve(np.ascontiguousarray(w[:-1]))
        return y

    def objective(self, w: np.ndarray) -> float:
        """f(w) = ||z||^2 of the state with input w (float)."""
        return float((w * self.potential(w)).sum())

    def support_float(self, g: np.ndarray, c: np.ndarray) -> float:
        """sum_i max_j eta_ij . (g_i - c) (float), an upper bound on max_{w in P} g . w."""
        return float(np.einsum("ijm,ijm->ij", self.vert_f, (g - c)[:, None, :]).max(axis=1).sum())

    # --- the LP over P -------------------------------------------------------------------------
    def _model(self):
        if self._highs is not None:
            return self._highs
        import highspy
        import scipy.sparse as sps

        h = quiet_highs()
        N, m = self.n_agents, self.dimension
        rr, cc, vv, up = [], [], [], []
        r = 0
        for i in range(N):
            c = self.cells[self.cell_of[i]]
            for a, b in zip(c.A, c.b):
                for k in range(m):
                    rr.append(r)
                    cc.append(i * m + k)
                    vv.append(float(a[k]))
                up.append(float(b))
                r += 1
        n_ineq = r
        for k in range(m):
            for i in range(N):
                rr.append(r)
                cc.append(i * m + k)
                vv.append(1.0)
            up.append(0.0)
            r += 1
        A = sps.csc_matrix((vv, (rr, cc)), shape=(r, N * m))
        inf = highspy.kHighsInf
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = N * m, r
        lp.col_cost_ = np.zeros(N * m)
        lp.col_lower_ = np.full(N * m, -inf)
        lp.col_upper_ = np.full(N * m, inf)
        lp.row_lower_ = np.r_[np.full(n_ineq, -inf), np.zeros(m)]
        lp.row_upper_ = np.array(up)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = A.indptr
        lp.a_matrix_.index_ = A.indices
        lp.a_matrix_.value_ = A.data
        lp.sense_ = highspy.ObjSense.kMaximize
        status = h.passModel(lp)
        if status != highspy.HighsStatus.kOk:
            raise SolverFailure(f"large-N bound: HiGHS rejected the LP model ({status})", status=str(status))
        self._n_ineq = n_ineq
        self._highs = h
        return h

    def lp_max(self, g: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """max_{w in P} g . w by HiGHS: (value, maximiser w (N, m), multiplier c (m,) of sum w = 0).

        Raises
        ------
        SolverFailure
            If the model status is not OPTIMAL.
        """
        import highspy

        h = self._model()
        N, m = self.n_agents, self.dimension
        h.changeColsCost(N * m, np.arange(N * m, dtype=np.int32), np.ascontiguousarray(g, dtype=float).ravel())
        run_status = h.run()
        self.lp_solves += 1
        st = h.getModelStatus()
        if run_status == highspy.HighsStatus.kError:
            raise SolverFailure(f"large-N bound: HiGHS run failed (model status {h.modelStatusToString(st)})",
                                status=h.modelStatusToString(st))
        if st != highspy.HighsModelStatus.kOptimal:
            raise SolverFailure(f"large-N bound: LP status {h.modelStatusToString(st)}", status=h.modelStatusToString(st))
        sol = h.getSolution()
        w = np.array(sol.col_value).reshape(N, m)
        duals = np.array(sol.row_dual)[self._n_ineq:]
        val = float(h.getInfo().objective_function_value)
        # the sign convention of equality duals differs between solvers: keep the one that bounds
        c = min((duals, -duals), key=lambda cc: self.support_float(g, cc))
        return val, w, c


def build_sparse_psi(S, *, where: str = "system") -> SparsePsi:
    """Sparse worst-case data of a consensus system (distinct cells computed once).

    Raises
    ------
    InvalidInput
        If ``S`` is not a System or a set fails (A1).
    NotCertified
        If a cell is algebraic (not supported here).
    """
    import scipy.sparse as sps

    if not isinstance(S, System):
        raise InvalidInput(f"{where}: expected an nnverify System, got {type(S).__name__}")
    G = as_graph(S.graph, f"{where}: graph")
    N = G.n_agents
    sets = tuple(S.action_sets)
    if len(sets) != N:
        raise InvalidInput(f"{where}: {len(sets)} action sets for {N} agents")
    m = sets[0].dimension
    keys: dict[Any, int] = {}
    cells: list[CellData] = []
    cell_of: list[int] = []
    for i, U in enumerate(sets):
        if U.dimension != m:
            raise InvalidInput(f"{where}: agent {i}'s action set has dimension {U.dimension}, agent 0's has {m}")
        key = ("f", U.points.tobytes()) if U.exact_points is None else ("x", tuple(tuple(r) for r in U.exact_points))
        if key not in keys:
            keys[key] = len(cells)
            cells.append(cell_data(U, where=f"{where}: agent {i}"))
        cell_of.append(keys[key])
    verts = [cell_vertices(c, m) for c in cells]
    J = max(len(v) for v in verts)
    vf = np.zeros((N, J, m))
    for i, t in enumerate(cell_of):
        vv = np.array([[float(x) for x in v] for v in verts[t]])
        vf[i, : len(vv)] = vv
        vf[i, len(vv):] = vv[0]
    rows = [e[0] for e in G.edges] + [e[1] for e in G.edges]
    cols = [e[1] for e in G.edges] + [e[0] for e in G.edges]
    A = sps.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(N, N))
    L = (sps.diags(np.asarray(A.sum(axis=1)).ravel()) - A).tocsc()
    return SparsePsi(n_agents=N, dimension=m, edges=tuple(G.edges), laplacian=L, cells=cells, cell_of=cell_of,
                     vertices=verts, vert_f=vf, rho=[cells[t].delta_sq_upper for t in cell_of])
