"""Types of the closed loop (the bottom of :mod:`nnverify.loop`): graphs, systems, simulation results.

Everything else in the sub-package builds on these; this module imports nothing of it.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnverify.loop._deprecated import exact_twin
from nnverify.loop._values import parse_api_state, squared_distances_exact
from nnverify.errors import InvalidInput
from nnverify.geometry.actionset import ActionSet
from nnverify.numbers.exact import JsonDecimal

#: Graphs with at least this many agents use the sparse eigensolver in :func:`lambda2`.
SPARSE_THRESHOLD = 500


def _as_index(value: object, *, where: str) -> int:
    """An agent index or count given as a Python/numpy int (or the exact text of a JSON int)."""
    if isinstance(value, bool):
        raise InvalidInput(f"{where} is {value!r}, not an integer")
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, JsonDecimal) and re.fullmatch(r"-?[0-9]+", str(value)):
        # the exact text of a JSON integer literal (system files)
        return int(value)
    raise InvalidInput(f"{where} is {value!r}, not an integer")


@dataclass(frozen=True)
class Graph:
    """An undirected, oriented, simple graph on agents 0, ..., N-1.

    Parameters
    ----------
    n_agents : int
        N >= 2.
    edges : iterable of pairs (i, j)
        Edge k is oriented from i (b_ik = +1) to j (b_jk = -1), so z_k = x_i - x_j.
    where : str, keyword-only
        How error messages name the source (e.g. a file name). Default ``"graph"``.
    require_connected : bool, keyword-only
        Connectedness is an assumption of the paper (Ker L = span 1); by default a disconnected
        graph is rejected. ``False`` admits it (e.g. to test that lambda_2 = 0 then).
    labels : sequence, keyword-only, optional
        The caller's name of each agent (``labels[i]`` is agent i), e.g. the node labels of a
        networkx graph; kept for :func:`~nnverify.loop.graphs.to_networkx` and
        :meth:`index_of`. Not part of equality.

    Raises
    ------
    InvalidInput
        N < 2, a non-integer or out-of-range index, a self-loop, a duplicate edge ((i, j) and
        (j, i) are the same edge), or (by default) a disconnected graph. The message names the
        offending edge or agent.

    Examples
    --------
    >>> G = Graph(3, [(0, 1), (1, 2)])
    >>> G.n_edges, G.edges
    (2, ((0, 1), (1, 2)))
    """

    n_agents: int
    edges: tuple[tuple[int, int], ...]
    labels: tuple[Any, ...] | None = field(default=None, compare=False, hash=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False, hash=False)

    def __init__(
        self,
        n_agents: int,
        edges: Iterable[Sequence[int]],
        *,
        where: str = "graph",
        require_connected: bool = True,
        labels: Sequence[Any] | None = None,
    ) -> None:
        n = _as_index(n_agents, where=f"{where}: the number of agents")
        if n < 2:
            raise InvalidInput(f"{where}: the number of agents must be >= 2, got {n}")
        if isinstance(edges, (str, bytes)) or not isinstance(edges, Iterable):
            raise InvalidInput(f"{where}: edges must be a list of pairs [i, j], got {type(edges).__name__}")
        out: list[tuple[int, int]] = []
        seen: dict[frozenset, int] = {}
        for k, e in enumerate(edges):
            if isinstance(e, np.ndarray):
                e = e.tolist()
            if not isinstance(e, (list, tuple)) or len(e) != 2:
                raise InvalidInput(f"{where}: edges[{k}] = {e!r} is not a pair [i, j] of agent indices")
            i = _as_index(e[0], where=f"{where}: edges[{k}][0]")
            j = _as_index(e[1], where=f"{where}: edges[{k}][1]")
            for pos, a in ((0, i), (1, j)):
                if not 0 <= a < n:
                    raise InvalidInput(
                        f"{where}: edges[{k}] = [{i}, {j}]: agent index {a} is out of range "
                        f"(agents are 0..{n - 1})"
                    )
            if i == j:
                raise InvalidInput(f"{where}: edges[{k}] = [{i}, {j}] is a self-loop")
            key = frozenset((i, j))
            if key in seen:
                raise InvalidInput(
                    f"{where}: edges[{k}] = [{i}, {j}] duplicates edges[{seen[key]}] = "
                    f"[{out[seen[key]][0]}, {out[seen[key]][1]}] (edges are undirected)"
                )
            seen[key] = k
            out.append((i, j))
        object.__setattr__(self, "n_agents", n)
        object.__setattr__(self, "edges", tuple(out))
        object.__setattr__(self, "labels", _check_labels(labels, n, where))
        object.__setattr__(self, "_cache", {})
        if require_connected:
            reached = self._reachable_from_0()
            if len(reached) < n:
                lonely = next(a for a in range(n) if a not in reached)
                raise InvalidInput(
                    f"{where}: the graph is not connected: agent {lonely} cannot be reached from "
                    f"agent 0 (only {len(reached)} of {n} agents can); the paper assumes a connected graph"
                )

    def _reachable_from_0(self) -> set[int]:
        """Agents reachable from agent 0 (breadth-first search, O(M))."""
        adj: dict[int, list[int]] = {}
        for i, j in self.edges:
            adj.setdefault(i, []).append(j)
            adj.setdefault(j, []).append(i)
        seen = {0}
        frontier = [0]
        while frontier:
            nxt = []
            for a in frontier:
                for b in adj.get(a, ()):
                    if b not in seen:
                        seen.add(b)
                        nxt.append(b)
            frontier = nxt
        return seen

    # --- basic structure -------------------------------------------------------------------
    @property
    def n_edges(self) -> int:
        """M, the number of edges."""
        return len(self.edges)

    @property
    def tails(self) -> np.ndarray:
        """First entries i of the edges (the +1 end), shape (M,), int."""
        if "tails" not in self._cache:
            t = np.array([e[0] for e in self.edges], dtype=np.intp).reshape(-1)
            t.setflags(write=False)
            self._cache["tails"] = t
        return self._cache["tails"]

    @property
    def heads(self) -> np.ndarray:
        """Second entries j of the edges (the -1 end), shape (M,), int."""
        if "heads" not in self._cache:
            h = np.array([e[1] for e in self.edges], dtype=np.intp).reshape(-1)
            h.setflags(write=False)
            self._cache["heads"] = h
        return self._cache["heads"]

    def neighbors(self, i: int) -> tuple[int, ...]:
        """The agents adjacent to agent ``i`` (sorted)."""
        i = _as_index(i, where="agent")
        if not 0 <= i < self.n_agents:
            raise InvalidInput(f"agent {i} is out of range (agents are 0..{self.n_agents - 1})")
        return tuple(sorted({b for a, b in self.edges if a == i} | {a for a, b in self.edges if b == i}))

    def degrees(self) -> np.ndarray:
        """Degrees of the agents, shape (N,) (the diagonal of L)."""
        d = np.zeros(self.n_agents, dtype=np.int64)
        np.add.at(d, self.tails, 1)
        np.add.at(d, self.heads, 1)
        return d

    def components(self) -> list[tuple[int, ...]]:
        """Connected components (each sorted), the one containing agent 0 first."""
        parent = list(range(self.n_agents))

        def find(a: int) -> int:
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        for i, j in self.edges:
            ri, rj = find(i), find(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
        groups: dict[int, list[int]] = {}
        for a in range(self.n_agents):
            groups.setdefault(find(a), []).append(a)
        return [tuple(g) for _, g in sorted(groups.items())]

    @property
    def is_connected(self) -> bool:
        """True when every agent can be reached from agent 0."""
        return len(self._reachable_from_0()) == self.n_agents

    def label_of(self, i: int) -> Any:
        """The caller's label of agent ``i`` (``i`` itself when the graph has no labels)."""
        i = _as_index(i, where="label_of: agent")
        if not 0 <= i < self.n_agents:
            raise InvalidInput(f"label_of: agent {i} is out of range (agents are 0..{self.n_agents - 1})")
        return i if self.labels is None else self.labels[i]

    def index_of(self, label: Any) -> int:
        """The agent index of a node label (the inverse of :meth:`label_of`)."""
        if self.labels is None:
            i = _as_index(label, where="index_of: label")
            if 0 <= i < self.n_agents:
                return i
        else:
            table = self._cache.get("index_of")
            if table is None:
                table = self._cache["index_of"] = {v: k for k, v in enumerate(self.labels)}
            if label in table:
                return table[label]
        raise InvalidInput(f"index_of: {label!r} is not a node of this graph")

    def __repr__(self) -> str:
        extra = "" if self.labels is None else f", labels={list(self.labels)!r}"
        return f"Graph(n_agents={self.n_agents}, edges={list(self.edges)!r}{extra})"


def _check_labels(labels: Sequence[Any] | None, n: int, where: str) -> tuple[Any, ...] | None:
    if labels is None:
        return None
    if isinstance(labels, (str, bytes)):
        raise InvalidInput(f"{where}: labels must be a sequence of {n} node labels, got a string")
    out = tuple(labels)
    if len(out) != n:
        raise InvalidInput(f"{where}: {len(out)} labels for {n} agents")
    try:
        if len(set(out)) != n:
            raise InvalidInput(f"{where}: node labels must be distinct")
    except TypeError:
        raise InvalidInput(f"{where}: node labels must be hashable") from None
    return None if out == tuple(range(n)) else out


def _is_networkx(G: object) -> bool:
    # a networkx graph can only exist if networkx was imported: do not import it to find out
    nx = sys.modules.get("networkx")
    return nx is not None and isinstance(G, nx.Graph)


def graph_from_networkx(H: Any, *, where: str = "networkx graph") -> Graph:
    """A :class:`Graph` from an undirected networkx graph, keeping its node labels.

    Nodes 0..N-1 keep their numbers; other labels are numbered in sorted order (iteration order
    when they cannot be sorted) and stored in ``Graph.labels``. If every edge carries the
    ``index`` and ``tail`` attributes written by ``to_networkx``, edge order and orientation are
    restored; otherwise edges follow ``H.edges`` order, oriented as networkx reports them.
    """
    if not _is_networkx(H):
        raise InvalidInput(f"{where}: expected a networkx Graph, got {type(H).__name__}")
    if H.is_directed() or H.is_multigraph():
        raise InvalidInput(f"{where}: directed graphs and multigraphs are not supported (edges are undirected)")
    nodes = list(H.nodes)
    if set(nodes) == set(range(len(nodes))):
        order: list[Any] = list(range(len(nodes)))
    else:
        try:
            order = sorted(nodes)
        except TypeError:
            order = nodes
    label = {v: k for k, v in enumerate(order)}
    data = list(H.edges(data=True))
    if data and all("index" in d and "tail" in d for _, _, d in data):
        edges = []
        for u, v, d in sorted(data, key=lambda t: t[2]["index"]):
            if d["tail"] == u:
                edges.append((label[u], label[v]))
            elif d["tail"] == v:
                edges.append((label[v], label[u]))
            else:
                raise InvalidInput(f"{where}: edge ({u!r}, {v!r}) has tail {d['tail']!r}, not one of its ends")
    else:
        edges = [(label[u], label[v]) for u, v, _ in data]
    return Graph(len(nodes), edges, where=where, labels=order)


def as_graph(G: object, name: str = "G") -> Graph:
    """``G`` as a :class:`Graph`: an nnverify Graph as is, a networkx graph converted (labels kept).

    Raises
    ------
    InvalidInput
        Anything else, or a networkx graph that is directed, a multigraph, has self-loops or is
        disconnected.
    """
    if isinstance(G, Graph):
        return G
    if _is_networkx(G):
        return graph_from_networkx(G, where=name)
    raise InvalidInput(f"{name} must be an nnverify Graph or a networkx graph, got {type(G).__name__}")


_check_graph = as_graph  # the name the engines use


@dataclass(frozen=True, eq=False)
class System:
    """A multi-agent system: graph G, action sets U_i, optional distances d and state x0.

    Attributes
    ----------
    graph : Graph
        Connected communication graph (edge k = (i, j) oriented i -> j).
    action_sets : tuple of ActionSet
        U_i of agent i (one per agent; the same object repeated when the file gave one shared
        ``actions`` set).
    dimension : int
        m.
    distances : numpy.ndarray or None
        Desired distances d_k > 0 (float, edge order), formation problems only.
    distances_exact : tuple or None
        The same exactly (fmpq or sympy), None when given as binary floats through the API.
    x0 : numpy.ndarray or None
        Initial state, shape (N, m).
    x0_exact : tuple of tuples or None
        The same exactly (fmpq or sympy), None when given as binary floats.
    name, source : str or None
        Label and file it came from (used in messages).
    """

    graph: Graph
    action_sets: tuple[ActionSet, ...]
    dimension: int
    distances: np.ndarray | None = None
    distances_exact: tuple[Any, ...] | None = None
    x0: np.ndarray | None = None
    x0_exact: tuple[tuple[Any, ...], ...] | None = None
    name: str | None = None
    source: str | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_agents(self) -> int:
        """N."""
        return self.graph.n_agents

    @property
    def n_edges(self) -> int:
        """M."""
        return self.graph.n_edges

    @property
    def incidence(self) -> np.ndarray:
        """B (N x M)."""
        return incidence(self.graph)

    @property
    def laplacian(self) -> np.ndarray:
        """L = B B^T (N x N)."""
        return laplacian(self.graph)

    @property
    def label(self) -> str:
        """How messages name the system: its file, else its name, else 'system'."""
        return self.source or self.name or "system"

    @property
    def shared_actions(self) -> bool:
        """True when every agent uses the same action set object."""
        return all(U is self.action_sets[0] for U in self.action_sets)

    @property
    def is_formation(self) -> bool:
        """True when desired distances are given."""
        return self.distances is not None

    @property
    def distances_squared_exact(self) -> tuple[Any, ...] | None:
        """d_k^2 exactly (fmpq when rational, else sympy); binary values for float input."""
        if self.distances is None:
            return None
        if "d2" not in self._cache:
            self._cache["d2"] = squared_distances_exact(self)
        return self._cache["d2"]

    def with_x0(self, x0: Any) -> System:
        """A copy with initial state ``x0`` (validated like :func:`make_system`'s)."""
        xf, xe = parse_api_state(x0, self.n_agents, self.dimension, where=f"{self.label}: x0")
        return System(self.graph, self.action_sets, self.dimension, self.distances, self.distances_exact,
                      xf, xe, self.name, self.source)

    def __repr__(self) -> str:
        kind = "formation" if self.is_formation else "consensus"
        return (f"System(name={self.name!r}, N={self.n_agents}, M={self.n_edges}, m={self.dimension}, "
                f"{kind}, action set sizes={[U.size for U in self.action_sets]})")


# --- float laws -------------------------------------------------------------------------------
def _check_system(S: object) -> System:
    if not isinstance(S, System):
        raise InvalidInput(f"expected an nnverify.loop.system.System, got {type(S).__name__}")
    return S














# --- matrices ------------------------------------------------------------------------------
def incidence(G: Graph) -> np.ndarray:
    """Incidence matrix B in R^{N x M} of the paper (b_ik = +1 at the first entry of edge k).

    Returns a read-only float array; z = (B^T ⊗ I_m) x has z_k = x_i - x_j.

    Examples
    --------
    >>> incidence(Graph(3, [(0, 1), (1, 2)])).tolist()
    [[1.0, 0.0], [-1.0, 1.0], [0.0, -1.0]]
    """
    G = _check_graph(G)
    if "B" not in G._cache:
        B = np.zeros((G.n_agents, G.n_edges))
        k = np.arange(G.n_edges)
        B[G.tails, k] = 1.0
        B[G.heads, k] = -1.0
        B.setflags(write=False)
        G._cache["B"] = B
    return G._cache["B"]


def incidence_sparse(G: Graph):
    """B as a ``scipy.sparse.csr_array`` (for large N)."""
    from scipy import sparse

    G = _check_graph(G)
    k = np.arange(G.n_edges)
    rows = np.concatenate([G.tails, G.heads])
    cols = np.concatenate([k, k])
    vals = np.concatenate([np.ones(G.n_edges), -np.ones(G.n_edges)])
    return sparse.csr_array((vals, (rows, cols)), shape=(G.n_agents, G.n_edges))


def laplacian(G: Graph, *, exact: bool = False) -> Any:
    """Laplacian L = B B^T (N x N, read-only float array); L 1 = 0.

    With ``exact=True``: L as a list of lists of Python ints.

    Examples
    --------
    >>> laplacian(Graph(2, [(0, 1)])).tolist(), laplacian(Graph(2, [(0, 1)]), exact=True)
    ([[1.0, -1.0], [-1.0, 1.0]], [[1, -1], [-1, 1]])
    """
    G = _check_graph(G)
    if "L" not in G._cache:
        L = np.zeros((G.n_agents, G.n_agents))
        np.add.at(L, (G.tails, G.heads), -1.0)
        np.add.at(L, (G.heads, G.tails), -1.0)
        L[np.diag_indices(G.n_agents)] = G.degrees()
        L.setflags(write=False)
        G._cache["L"] = L
    L = G._cache["L"]
    return [[int(v) for v in row] for row in L.astype(np.int64)] if exact else L


def laplacian_sparse(G: Graph):
    """L = B B^T as a ``scipy.sparse.csr_array``."""
    B = incidence_sparse(G)
    return (B @ B.T).tocsr()


laplacian_exact = exact_twin(__name__, "laplacian_exact", laplacian)


