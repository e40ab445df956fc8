"""Communication graphs G = (V, E): incidence matrix B, Laplacian L = B B^T, lambda_2, generators.

Orientation (SPEC section 3): edge k = (i, j) is oriented from its first to its second entry,
so the incidence matrix has b_ik = +1, b_jk = -1 and the relative position of the paper,
z = (B^T ⊗ I_m) x, has blocks z_k = x_i - x_j.

The 2-D rigid graphs of the paper's Monte Carlo study (agents on a circle with a rigid
communication graph) are built by :func:`triangle_strip_graph` and :func:`henneberg_graph`
(Henneberg type-I extensions, minimally rigid: M = 2N - 3); the rigidity checks live in
:mod:`nnverify.loop.rigidity` and are re-exported here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify.tolerances import EIGSH_RTOL, EIGSH_SHIFT, KERNEL_VALUE_RTOL, KERNEL_VECTOR_RTOL
from nnverify.loop.spectrum import Lambda2Enclosure, lambda2_enclosure
from nnverify.loop.rigidity import (
    chord_distances,
    circle_positions,
    edges_independent,
    is_infinitesimally_rigid,
    is_rigid,
    rigidity_matrix,
    rigidity_rank,
)
from nnverify.errors import InvalidInput, SolverFailure
from nnverify.loop._types import SPARSE_THRESHOLD, _as_index, Graph, _check_graph, as_graph, graph_from_networkx
from nnverify.loop._deprecated import exact_twin
from nnverify.loop._types import incidence, incidence_sparse, laplacian, laplacian_sparse, laplacian_exact

__all__ = [
    "Graph",
    "Lambda2Enclosure",
    "as_graph",
    "chord_distances",
    "circle_positions",
    "complete_graph",
    "cycle_graph",
    "edges_independent",
    "from_networkx",
    "henneberg_graph",
    "incidence",
    "incidence_sparse",
    "is_infinitesimally_rigid",
    "is_rigid",
    "lambda2",
    "lambda2_enclosure",
    "lambda2_exact",
    "laplacian",
    "laplacian_exact",
    "laplacian_sparse",
    "path_graph",
    "rigidity_matrix",
    "rigidity_rank",
    "star_graph",
    "to_networkx",
    "triangle_strip_graph",
]



















# --- algebraic connectivity -----------------------------------------------------------------
def lambda2(G: Graph, *, method: str = "auto", tol: float = EIGSH_RTOL, exact: bool = False) -> Any:
    """Algebraic connectivity lambda_2(L), the second smallest eigenvalue of L = B B^T.

    Parameters
    ----------
    G : Graph
    method : {"auto", "dense", "sparse"}, keyword-only
        ``"auto"``: dense ``numpy.linalg.eigvalsh`` for N < 500, sparse shift-invert
        ``scipy.sparse.linalg.eigsh`` otherwise.
    tol : float, keyword-only
        Relative residual accepted from the sparse eigensolver, ||L v - lambda v|| <=
        tol * ||L||_1; the sparse result is rejected otherwise.
    exact : bool, keyword-only
        Return lambda_2 exactly, as a sympy algebraic number (the smallest non-zero root of the
        characteristic polynomial of L over the integers; for small graphs, e.g. in tests);
        ``method`` and ``tol`` are then not used.

    Returns
    -------
    float
        lambda_2 >= 0; it is > 0 iff G is connected (0 is returned exactly for a disconnected
        graph).

    Raises
    ------
    SolverFailure
        When ARPACK does not converge or its eigenpairs fail the residual check.

    Examples
    --------
    >>> round(lambda2(complete_graph(4)), 12)
    4.0
    """
    if exact:
        return _lambda2_exact(G)
    G = _check_graph(G)
    if method not in ("auto", "dense", "sparse"):
        raise InvalidInput(f"lambda2: method must be 'auto', 'dense' or 'sparse', got {method!r}")
    if not G.is_connected:
        return 0.0
    key = ("lambda2", method)
    if key in G._cache:
        return G._cache[key]
    use_sparse = method == "sparse" or (method == "auto" and G.n_agents >= SPARSE_THRESHOLD)
    if not use_sparse:
        w = np.linalg.eigvalsh(laplacian(G))
        val = float(max(w[1], 0.0))
    else:
        val = _lambda2_sparse(G, tol=tol)
    G._cache[key] = val
    return val


def _lambda2_sparse(G: Graph, *, tol: float) -> float:
    from scipy.sparse.linalg import ArpackError, ArpackNoConvergence, eigsh

    L = laplacian_sparse(G).astype(float)
    n = G.n_agents
    if n < 3:
        return float(np.linalg.eigvalsh(L.toarray())[1])
    norm1 = float(abs(L).sum(axis=0).max())
    # shift-invert around a point just below 0: the two eigenvalues nearest it are 0 and lambda_2
    sigma = -EIGSH_SHIFT * max(norm1, 1.0) / n
    v0 = np.random.default_rng(0).standard_normal(n)
    try:
        w, V = eigsh(L.tocsc(), k=2, sigma=sigma, which="LM", v0=v0, tol=0)
    except ArpackNoConvergence as exc:
        raise SolverFailure(f"lambda2: ARPACK did not converge for N = {n}", status="ARPACK_NO_CONVERGENCE") from exc
    except ArpackError as exc:  # pragma: no cover - ARPACK internal error
        raise SolverFailure(f"lambda2: ARPACK failed for N = {n}: {exc}", status="ARPACK_ERROR") from exc
    order = np.argsort(w)
    w, V = w[order], V[:, order]
    res = np.linalg.norm(L @ V - V * w, axis=0)
    if not np.all(res <= tol * norm1 * np.linalg.norm(V, axis=0)):
        raise SolverFailure(f"lambda2: eigsh residuals {res.tolist()} exceed the tolerance", status="INACCURATE")
    # the eigenvector of the smallest value must be the consensus direction 1/sqrt(N)
    ones = np.ones(n) / np.sqrt(n)
    if abs(abs(ones @ V[:, 0]) / np.linalg.norm(V[:, 0]) - 1.0) > KERNEL_VECTOR_RTOL or abs(w[0]) > KERNEL_VALUE_RTOL * norm1:
        raise SolverFailure("lambda2: eigsh did not return the kernel vector 1 first", status="INACCURATE")
    return float(max(w[1], 0.0))


def _lambda2_exact(G: Graph):
    """lambda_2 exactly, as a sympy algebraic number (for small graphs, e.g. in tests).

    Computes the characteristic polynomial of L over the integers (python-flint), divides out
    the factor lambda of the kernel vector 1, and returns the smallest real root of the
    quotient as a sympy ``CRootOf`` or radical (0 when G is disconnected).

    Examples
    --------
    >>> lambda2(path_graph(3), exact=True)
    1
    """
    import flint
    import sympy as sp

    G = _check_graph(G)
    cp = flint.fmpz_mat(laplacian(G, exact=True)).charpoly()
    coeffs = [int(c) for c in cp.coeffs()]  # low -> high; coeffs[0] = det L = 0
    if coeffs[0] != 0:  # pragma: no cover - L is always singular
        raise InvalidInput("lambda2: L is not singular (internal error)")
    lam = sp.Symbol("lam")
    q = sp.Poly(list(reversed(coeffs[1:])), lam)
    roots = sp.real_roots(q)
    return sp.nsimplify(roots[0]) if roots[0].is_Rational else roots[0]


# --- generators -----------------------------------------------------------------------------
def _check_n(n: object, minimum: int, name: str) -> int:
    v = _as_index(n, where=f"{name}: n_agents")
    if v < minimum:
        raise InvalidInput(f"{name}: n_agents must be >= {minimum}, got {v}")
    return v


def path_graph(n_agents: int) -> Graph:
    """Path 0 - 1 - ... - (N-1), edges (i, i+1); lambda_2 = 2 (1 - cos(pi / N))."""
    n = _check_n(n_agents, 2, "path_graph")
    return Graph(n, [(i, i + 1) for i in range(n - 1)])


def cycle_graph(n_agents: int) -> Graph:
    """Cycle on N >= 3 agents, edges (i, i+1 mod N); lambda_2 = 2 (1 - cos(2 pi / N))."""
    n = _check_n(n_agents, 3, "cycle_graph")
    return Graph(n, [(i, (i + 1) % n) for i in range(n)])


def star_graph(n_agents: int) -> Graph:
    """Star with centre 0 and leaves 1..N-1, edges (0, i); lambda_2 = 1."""
    n = _check_n(n_agents, 2, "star_graph")
    return Graph(n, [(0, i) for i in range(1, n)])


def complete_graph(n_agents: int) -> Graph:
    """Complete graph K_N, edges (i, j) for i < j in lexicographic order; lambda_2 = N."""
    n = _check_n(n_agents, 2, "complete_graph")
    return Graph(n, [(i, j) for i in range(n) for j in range(i + 1, n)])


def triangle_strip_graph(n_agents: int) -> Graph:
    """Triangle strip: edges (i, i+1) and (i, i+2); minimally rigid in 2-D (M = 2N - 3).

    Each agent i >= 2 is joined to its two predecessors (a Henneberg type-I vertex addition),
    so the graph is generically minimally rigid in the plane (Laman).
    """
    n = _check_n(n_agents, 2, "triangle_strip_graph")
    edges = [(0, 1)]
    for v in range(2, n):
        edges += [(v - 2, v), (v - 1, v)]
    return Graph(n, edges)


def henneberg_graph(n_agents: int, *, rng: np.random.Generator | int | None = None) -> Graph:
    """Random minimally rigid 2-D graph by Henneberg type-I vertex additions (M = 2N - 3).

    Starts from the edge (0, 1); agent v = 2, ..., N-1 is joined to two distinct agents chosen
    uniformly among 0..v-1. Every such graph is generically minimally rigid in the plane.

    Parameters
    ----------
    n_agents : int
        N >= 2.
    rng : numpy Generator, int seed or None, keyword-only
    """
    n = _check_n(n_agents, 2, "henneberg_graph")
    gen = np.random.default_rng(rng)
    edges = [(0, 1)]
    for v in range(2, n):
        a, b = sorted(int(t) for t in gen.choice(v, size=2, replace=False))
        edges += [(a, v), (b, v)]
    return Graph(n, edges)


# --- networkx ---------------------------------------------------------------------------------
def to_networkx(G: Graph):
    """Return an ``nx.Graph``; edge attributes ``index`` (k) and ``tail`` (the tail's node).

    Nodes are 0..N-1, or the graph's ``labels`` when it has them (a graph built from networkx
    gets its node labels back). The attributes make :func:`from_networkx` restore the edge
    order and orientation exactly.
    """
    import networkx as nx

    G = _check_graph(G)
    name = G.label_of
    H = nx.Graph()
    H.add_nodes_from(name(i) for i in range(G.n_agents))
    for k, (i, j) in enumerate(G.edges):
        H.add_edge(name(i), name(j), index=k, tail=name(i))
    return H


def from_networkx(H: Any, *, where: str = "networkx graph") -> Graph:
    """Build a :class:`Graph` from an undirected ``nx.Graph``, keeping its node labels.

    Nodes 0..N-1 keep their numbers; other node labels are numbered in sorted order (or in
    iteration order if they cannot be sorted) and kept in ``Graph.labels`` (see
    :meth:`Graph.index_of`), so :func:`to_networkx` gives the labels back. If every edge carries
    the ``index`` and ``tail`` attributes written by :func:`to_networkx`, edge order and
    orientation are restored; otherwise edges follow ``H.edges`` order, each oriented as
    networkx reports it. Every function taking a graph accepts a networkx graph directly.

    Raises
    ------
    InvalidInput
        Directed graphs or multigraphs, self-loops, fewer than 2 nodes, a disconnected graph.
    """
    import networkx  # noqa: F401 - so that a non-networkx object gets the clear message

    return graph_from_networkx(H, where=where)


lambda2_exact = exact_twin(__name__, "lambda2_exact", lambda2)
