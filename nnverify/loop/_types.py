"""Types of the closed loop (the bottom of :mod:`nnverify.loop`): graphs, systems, simulation results.

Everything else in the sub-package builds on these; this module imports nothing of it.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
import math
from typing import Any, Literal
import numpy as np
from nnverify.errors import InvalidInput
from nnverify.numbers.exact import JsonDecimal
from nnverify.geometry.actionset import ActionSet
from nnverify import __version__
from nnverify.loop._deprecated import exact_twin
from nnverify.loop._values import parse_api_state, squared_distances_exact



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
    _cache: dict = field(default_factory=dict, repr=False, compare=False, hash=False)

    def __init__(
        self,
        n_agents: int,
        edges: Iterable[Sequence[int]],
        *,
        where: str = "graph",
        require_connected: bool = True,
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

    def __repr__(self) -> str:
        return f"Graph(n_agents={self.n_agents}, edges={list(self.edges)!r})"


def _check_graph(G: object, name: str = "G") -> Graph:
    if not isinstance(G, Graph):
        raise InvalidInput(f"{name} must be an nnverify.loop.graphs.Graph, got {type(G).__name__}")
    return G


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

    def with_x0(self, x0: Any) -> "System":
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


DEFAULT_T_END = 100.0
"""Default final time T of :func:`simulate` (event mode usually stops earlier, in Psi)."""


DEFAULT_SEED = 0
"""Seed of the random initial state when neither x0 nor a seed is given."""


Problem = Literal["consensus", "formation"]


@dataclass(frozen=True)
class SlidingInterval:
    """One sliding episode of one agent: eta_i stays on the surfaces between ``actions``.

    Attributes
    ----------
    agent : int
    actions : tuple of int
        Rows of ``U_i.points`` whose cells meet where agent i slides (card >= 2).
    t_start, t_end : float
    weights_start, weights_end : tuple of float
        Convex weights (same order as ``actions``) at the start and at the end.
    """

    agent: int
    actions: tuple[int, ...]
    t_start: float
    t_end: float
    weights_start: tuple[float, ...]
    weights_end: tuple[float, ...]


@dataclass
class SimulationResult:
    """A simulated trajectory of the nearest-neighbor closed loop.

    Attributes
    ----------
    problem : {"consensus", "formation"}
    method : {"event", "sampled"}
    times : ndarray (K+1,)
        Knot times: events (event mode; plus integration knots on formation sliding arcs) or the
        sampling grid (sampled mode).
    states : ndarray (K+1, N, m)
        x at the knots; x is affine between consecutive knots (event mode, except on formation
        sliding arcs where the knots are integration steps).
    velocities : ndarray (K, N, m)
        u on each interval.
    supports, weights : list
        Per interval, per agent: the actions used (rows of ``U_i.points``) and their convex
        weights (one action with weight 1 unless sliding).
    actions : ndarray (K, N) of int
        The action per interval and agent, -1 where the agent slides.
    sliding : list of SlidingInterval
    switches : int
        Number of changes of an agent's action (support) between consecutive intervals.
    sliding_intervals : int
        ``len(sliding)`` (event mode); in sampled mode the number of chattering episodes
        (an agent alternating between actions at consecutive samples).
    reached_psi : bool
        Whether the run ended in Psi (every agent's input 0).
    t_reached : float or None
    status : str
        "psi", "t_end", "max_events" (Zeno guard) or "stationary".
    final_state, final_error, max_error
        x at the end, ||z|| (consensus) or ||e|| (formation) at the end, and its maximum over
        the knots (for consensus ||z(t)||^2 is convex on each affine piece, so this is the
        maximum over the whole trajectory).
    exact_times, exact_states : list or None
        fmpq knots in exact mode.
    certified : bool
        False when some part was integrated numerically (formation sliding arcs) or sampled.
    rationalised : bool
        True when exact mode replaced irrational data by binary floats.
    seed : int or None
        Seed of the random initial state (None when x0 was given).
    t_end : float
    n_events : int
    message : str
    """

    problem: str
    method: str
    times: np.ndarray
    states: np.ndarray
    velocities: np.ndarray
    supports: list
    weights: list
    actions: np.ndarray
    sliding: list[SlidingInterval]
    switches: int
    sliding_intervals: int
    reached_psi: bool
    t_reached: float | None
    status: str
    final_state: np.ndarray
    final_error: float
    max_error: float
    t_end: float
    n_events: int
    seed: int | None = None
    certified: bool = True
    rationalised: bool = False
    exact_times: list | None = None
    exact_states: list | None = None
    message: str = ""
    validation: Any = None  # formation, validated=True: the ball-arithmetic replay (sim_validate.Replay)
    _system: Any = field(default=None, repr=False)

    def state_at(self, t: float) -> np.ndarray:
        """x(t) by interpolation between knots (exact on affine pieces); constant after the end."""
        t = float(t)
        if not math.isfinite(t) or t < 0:
            raise InvalidInput(f"state_at: t must be finite and >= 0, got {t!r}")
        ts = self.times
        if t >= ts[-1] or len(ts) == 1:
            return self.states[-1].copy()
        k = int(np.searchsorted(ts, t, side="right") - 1)
        dt = t - ts[k]
        return self.states[k] + dt * self.velocities[k]

    def switching_times(self, agent: int | None = None) -> np.ndarray:
        """Times at which ``agent``'s action (support) changes, or any agent's when None.

        Event mode only (``supports`` recorded); includes the arrival in Psi.
        """
        if self.method != "event":
            raise InvalidInput("switching_times: available for method 'event' (sampled runs record actions)")
        n = self.final_state.shape[0]
        if agent is not None and (isinstance(agent, bool) or not isinstance(agent, (int, np.integer))
                                  or not 0 <= agent < n):
            raise InvalidInput(f"switching_times: agent must be an int in [0, {n}), got {agent!r}")
        agents = range(n) if agent is None else [int(agent)]
        sups = list(self.supports)
        if self.reached_psi:
            sups.append(tuple((0,) for _ in range(n)))
        out = [float(self.times[k]) for k in range(1, len(sups))
               if any(sups[k][i] != sups[k - 1][i] for i in agents)]
        return np.array(out)

    def error_at(self, t: float) -> float:
        """||z(t)|| (consensus) or ||e(t)|| (formation)."""
        return float(_error_norms(self._system, self.problem, self.state_at(t)[None])[0])

    def error_curve(self, ts: Any) -> np.ndarray:
        """The error norm at the times ``ts`` (array-like), vectorised."""
        ts = np.asarray(ts, dtype=float)
        if ts.ndim != 1 or not np.all(np.isfinite(ts)) or np.any(ts < 0):
            raise InvalidInput("error_curve: ts must be a 1-D array of finite times >= 0")
        X = np.stack([self.state_at(t) for t in ts]) if len(ts) else np.zeros((0,) + self.final_state.shape)
        return _error_norms(self._system, self.problem, X)

    def as_json(self) -> dict[str, Any]:
        """The SPEC ``simulate`` JSON keys (plus nothing else)."""

        return {
            "problem": self.problem,
            "method": self.method,
            "seed": self.seed,
            "version": __version__,
            "final_state": self.final_state.tolist(),
            "final_error": float(self.final_error),
            "max_error": float(self.max_error),
            "switches": int(self.switches),
            "sliding_intervals": int(self.sliding_intervals),
            "reached_psi": bool(self.reached_psi),
            "t_reached": None if self.t_reached is None else float(self.t_reached),
            "t_end": float(self.t_end),
        }


@dataclass
class SampledBatchResult:
    """Sampled-data (zero-order hold) simulation of a batch of systems of one shape.

    Attributes
    ----------
    times : ndarray (K+1,)
        k h, k = 0..K.
    errors : ndarray (batch, K+1)
        ||z(t_k)|| (consensus) or ||e(t_k)|| (formation).
    final_state : ndarray (batch, N, m)
    states : ndarray (batch, K'+1, N, m) or None
        Every ``record_every``-th state when requested.
    switches : ndarray (batch,) of int
        Action changes summed over agents.
    reached_psi : ndarray (batch,) of bool
        Every agent's action is 0 at the last sample (then x stays put forever).
    t_reached : ndarray (batch,)
        First sample time with every action 0 (nan when never).
    step, t_end : float
    """

    times: np.ndarray
    errors: np.ndarray
    final_state: np.ndarray
    states: np.ndarray | None
    switches: np.ndarray
    reached_psi: np.ndarray
    t_reached: np.ndarray
    step: float
    t_end: float
    chatter: np.ndarray | None = None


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


def _error_norms(S: Any, problem: str, X: np.ndarray) -> np.ndarray:
    tails = np.asarray([p for p, _ in S.graph.edges], dtype=int)
    heads = np.asarray([q for _, q in S.graph.edges], dtype=int)
    Z = X[..., tails, :] - X[..., heads, :]
    if problem == "consensus":
        return np.sqrt(np.sum(Z * Z, axis=(-2, -1)))
    d2 = np.asarray(S.distances, dtype=float) ** 2
    E = np.sum(Z * Z, axis=-1) - d2
    return np.sqrt(np.sum(E * E, axis=-1))
