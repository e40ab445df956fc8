"""Multi-agent systems of section III: graph, per-agent action sets, laws, errors, Lyapunov functions.

Notation of the paper: N agents x_i in R^m with single-integrator dynamics x_i' = u_i
(eq:main); incidence matrix B, Laplacian L = B B^T; relative positions z = (B^T ⊗ I_m) x
(z_k = x_i - x_j for edge k = (i, j)); formation error e_k = ||z_k||^2 - d_k^2 (eq:error_vec);
D_z = diag(z_1, ..., z_M) in R^{Mm x M}.

* consensus request eta = -(L ⊗ I_m) x = -(B ⊗ I_m) z, closed loop x' = Phi(eta) (eq:cl_nnc_x);
* formation request eta = -(B ⊗ I_m) D_z e, closed loop (eq:cl_z_nnc);
* Phi(eta) = (phi_1(eta_1), ..., phi_N(eta_N)) (eq:Phi), phi_i the nearest-neighbor map of
  (phi_eq) into U_i, made single-valued by :func:`nnverify.geometry.nearest.select` (smallest index
  among the minimisers, so the zero action wins its ties);
* V = 1/2 ||z||^2 (consensus), J = 1/4 ||e||^2 (formation).

States are float arrays of shape (N, m) or batches (..., N, m). With ``exact=True`` (keyword-only,
the one convention of the package) a function takes an exact state (fmpq, ints, Fractions,
decimal strings or sympy numbers; floats by their binary values) and computes in exact arithmetic
(fmpq when everything is rational, sympy otherwise), returning rows of exact numbers. The former
``*_exact`` twins (``edge_vectors_exact``, ...) remain as deprecated wrappers. Loading system files (SPEC section 3) is
:func:`load_system` (implemented in :mod:`nnverify.loop.system_file`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from nnverify.loop.system_exact import consensus_request_exact as _consensus_request_exact
from nnverify.loop.system_exact import edge_vectors_exact as _edge_vectors_exact
from nnverify.loop.system_exact import exact_state
from nnverify.loop.system_exact import formation_error_exact as _formation_error_exact
from nnverify.loop.system_exact import formation_request_exact as _formation_request_exact
from nnverify.loop.system_exact import lyapunov_J_exact as _lyapunov_J_exact
from nnverify.loop.system_exact import lyapunov_V_exact as _lyapunov_V_exact
from nnverify.loop.system_exact import nn_phi_exact
from nnverify.loop.system_file import build_system_api, load_system, save_system, system_to_json
from nnverify.geometry.actionset import ActionSet
from nnverify.geometry.nearest import select, select_with_ties
from nnverify.errors import InvalidInput
from nnverify.loop._deprecated import exact_twin
from nnverify.loop._types import System, _check_system

__all__ = [
    "System",
    "consensus_request",
    "consensus_request_exact",
    "continuous_consensus_velocity",
    "continuous_formation_velocity",
    "edge_vectors",
    "edge_vectors_exact",
    "exact_state",
    "formation_error",
    "formation_error_exact",
    "formation_request",
    "formation_request_exact",
    "in_psi",
    "in_psi_exact",
    "load_system",
    "lyapunov_J",
    "lyapunov_J_exact",
    "lyapunov_V",
    "lyapunov_V_exact",
    "make_system",
    "nn_actions",
    "nn_consensus_velocity",
    "nn_formation_velocity",
    "nn_phi_exact",
    "request",
    "save_system",
    "system_to_json",
]




def make_system(
    graph: Any,
    actions: Any = None,
    *,
    agent_actions: Sequence[Any] | None = None,
    distances: Any = None,
    x0: Any = None,
    name: str | None = None,
) -> System:
    """Build a :class:`System` from a graph and action sets (API counterpart of a system file).

    Parameters
    ----------
    graph : Graph or networkx.Graph
        Connected graph; networkx graphs are converted with :func:`nnverify.loop.graphs.from_networkx`.
    actions : ActionSet or array-like, optional
        One action set U shared by every agent (exactly one of ``actions``/``agent_actions``).
    agent_actions : sequence of ActionSet or array-like, keyword-only
        U_i per agent, length N.
    distances : array-like, keyword-only
        d_k > 0 per edge (formation). Exact when every entry is an int, fmpq, Fraction, numeric
        string or sympy number; binary floats otherwise.
    x0 : array-like (N, m), keyword-only
        Initial state, exact or float like ``distances``.
    name : str, keyword-only

    Raises
    ------
    InvalidInput
        Both or neither of actions/agent_actions, wrong number of sets, dimensions that do not
        agree, non-positive or non-finite distances, an x0 of the wrong shape.

    Examples
    --------
    >>> from nnverify.loop.graphs import complete_graph
    >>> S = make_system(complete_graph(3), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]])
    >>> S.n_agents, S.n_edges, S.dimension
    (3, 3, 2)
    """
    return build_system_api(graph, actions, agent_actions=agent_actions, distances=distances, x0=x0, name=name)




def _state(S: System, x: Any, name: str = "x") -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name}: expected a float array of shape (N, m) = ({S.n_agents}, {S.dimension})") from None
    if arr.ndim < 2 or arr.shape[-2:] != (S.n_agents, S.dimension):
        raise InvalidInput(
            f"{name}: expected shape (..., N, m) = (..., {S.n_agents}, {S.dimension}) for {S.label}, got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name}: contains NaN or infinite entries")
    return arr


def edge_vectors(S: System, x: Any, *, exact: bool = False) -> Any:
    """z = (B^T ⊗ I_m) x: z_k = x_i - x_j for edge k = (i, j); shape (..., M, m).

    With ``exact=True`` (keyword-only): an exact state in, M rows of m exact numbers out (module docstring).

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> S = make_system(path_graph(3), [[0], [1], [-1]])
    >>> edge_vectors(S, [[0.0], [1.0], [3.0]]).ravel().tolist()
    [-1.0, -2.0]
    """
    if exact:
        return _edge_vectors_exact(S, x)
    S = _check_system(S)
    X = _state(S, x)
    return np.take(X, S.graph.tails, axis=-2) - np.take(X, S.graph.heads, axis=-2)


def _scatter(S: System, w: np.ndarray) -> np.ndarray:
    """(B ⊗ I_m) w for edge vectors w of shape (..., M, m) -> (..., N, m)."""
    B = S.incidence
    if S.n_agents * S.n_edges <= 250_000:
        if w.ndim == 2:
            return B @ w
        # one GEMM over the whole batch (batched matmul of tiny matrices is slow)
        return np.moveaxis(np.tensordot(B, w, axes=([1], [-2])), 0, -2)
    out = np.zeros(w.shape[:-2] + (S.n_agents, S.dimension))
    np.add.at(out, (..., S.graph.tails, slice(None)), w)
    np.add.at(out, (..., S.graph.heads, slice(None)), -w)
    return out


def _squared_distances(S: System) -> np.ndarray:
    if S.distances is None:
        raise InvalidInput(f"{S.label}: no desired distances (a formation needs 'distances', one d_k per edge)")
    return S.distances**2


def formation_error(S: System, x: Any, *, exact: bool = False) -> Any:
    """e of (eq:error_vec): e_k = ||z_k||^2 - d_k^2, shape (..., M).

    With ``exact=True`` (keyword-only): an exact state in, M exact numbers out (module docstring).

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> S = make_system(path_graph(2), [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], distances=[1])
    >>> formation_error(S, [[0.0, 0.0], [2.0, 0.0]]).tolist()
    [3.0]
    """
    if exact:
        return _formation_error_exact(S, x)
    z = edge_vectors(S, x)
    return np.einsum("...km,...km->...k", z, z) - _squared_distances(S)


def consensus_request(S: System, x: Any, *, exact: bool = False) -> Any:
    """eta = -(L ⊗ I_m) x = -(B ⊗ I_m) z, the input the consensus law requests; (..., N, m).

    With ``exact=True`` (keyword-only): an exact state in, N rows of m exact numbers out (module docstring).

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> S = make_system(path_graph(3), [[0], [1], [-1]])
    >>> consensus_request(S, [[0.0], [1.0], [3.0]]).ravel().tolist()
    [1.0, 1.0, -2.0]
    """
    if exact:
        return _consensus_request_exact(S, x)
    return -_scatter(S, edge_vectors(S, x))


def formation_request(S: System, x: Any, *, exact: bool = False) -> Any:
    """eta = -(B ⊗ I_m) D_z e, the input the formation law requests; (..., N, m).

    With ``exact=True`` (keyword-only): an exact state in, N rows of m exact numbers out (module docstring).
    """
    if exact:
        return _formation_request_exact(S, x)
    z = edge_vectors(S, x)
    e = np.einsum("...km,...km->...k", z, z) - _squared_distances(S)
    return -_scatter(S, z * e[..., None])


def request(S: System, x: Any, problem: str = "consensus", *, exact: bool = False) -> Any:
    """:func:`consensus_request` or :func:`formation_request` by ``problem`` (``exact`` as there)."""
    if problem == "consensus":
        return consensus_request(S, x, exact=exact)
    if problem == "formation":
        return formation_request(S, x, exact=exact)
    raise InvalidInput(f"problem must be 'consensus' or 'formation', got {problem!r}")


def lyapunov_V(S: System, x: Any, *, exact: bool = False) -> Any:
    """V = 1/2 ||z||^2 = 1/2 x^T (L ⊗ I_m) x (consensus Lyapunov function); shape (...).

    With ``exact=True`` (keyword-only): an exact state in, one exact number out (module docstring).

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> S = make_system(path_graph(3), [[0], [1], [-1]])
    >>> lyapunov_V(S, [[0.0], [1.0], [3.0]])
    2.5
    """
    if exact:
        return _lyapunov_V_exact(S, x)
    z = edge_vectors(S, x)
    v = 0.5 * np.einsum("...km,...km->...", z, z)
    return float(v) if np.ndim(v) == 0 else v


def lyapunov_J(S: System, x: Any, *, exact: bool = False) -> Any:
    """J = 1/4 ||e||^2 (formation Lyapunov function); shape (...).

    With ``exact=True`` (keyword-only): an exact state in, one exact number out (module docstring).
    """
    if exact:
        return _lyapunov_J_exact(S, x)
    e = formation_error(S, x)
    j = 0.25 * np.einsum("...k,...k->...", e, e)
    return float(j) if np.ndim(j) == 0 else j


def _select(U: ActionSet, eta: np.ndarray, atol: float | None) -> np.ndarray:
    return np.asarray(select(U, eta, atol=atol), dtype=np.intp)


def nn_actions(S: System, eta: Any, *, atol: float | None = None) -> np.ndarray:
    """Indices of the selected actions of Phi(eta) (eq:Phi), one per agent; shape (..., N).

    Index ``a[..., i]`` refers to row of ``S.action_sets[i].points``; ties are broken by
    :func:`nnverify.geometry.nearest.select` (smallest index, zero first), float tolerance ``tie_atol``.
    """
    S = _check_system(S)
    E = _state(S, eta, name="eta")
    lead = E.shape[:-2]
    flat = E.reshape(-1, S.n_agents, S.dimension)
    out = np.empty(flat.shape[:2], dtype=np.intp)
    if S.shared_actions:
        out[:] = _select(S.action_sets[0], flat.reshape(-1, S.dimension), atol).reshape(flat.shape[:2])
    else:
        for i, U in enumerate(S.action_sets):
            out[:, i] = _select(U, flat[:, i, :], atol)
    return out.reshape(lead + (S.n_agents,))


def _apply(S: System, idx: np.ndarray) -> np.ndarray:
    if S.shared_actions:
        return S.action_sets[0].points[idx]
    out = np.empty(idx.shape + (S.dimension,))
    for i, U in enumerate(S.action_sets):
        out[..., i, :] = U.points[idx[..., i]]
    return out


def nn_consensus_velocity(S: System, x: Any, *, atol: float | None = None) -> np.ndarray:
    """x' = Phi(-(L ⊗ I_m) x) of (eq:cl_nnc_x), with the single-valued selection; (..., N, m).

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> S = make_system(path_graph(3), [[0], [1], [-1]])
    >>> nn_consensus_velocity(S, [[0.0], [1.0], [3.0]]).ravel().tolist()
    [1.0, 1.0, -1.0]
    """
    return _apply(S, nn_actions(S, consensus_request(S, x), atol=atol))


def nn_formation_velocity(S: System, x: Any, *, atol: float | None = None) -> np.ndarray:
    """x' = Phi(-(B ⊗ I_m) D_z e) of (eq:cl_z_nnc), with the single-valued selection; (..., N, m)."""
    return _apply(S, nn_actions(S, formation_request(S, x), atol=atol))


def continuous_consensus_velocity(S: System, x: Any) -> np.ndarray:
    """The unquantised consensus law x' = -(L ⊗ I_m) x; (..., N, m)."""
    return consensus_request(S, x)


def continuous_formation_velocity(S: System, x: Any) -> np.ndarray:
    """The unquantised formation law x' = -(B ⊗ I_m) D_z e; (..., N, m)."""
    return formation_request(S, x)


def in_psi(S: System, x: Any, *, problem: str = "consensus", closed: bool = False, exact: bool = False,
           atol: float | None = None) -> np.ndarray | bool:
    """Membership of x in the invariant set Psi of the proofs of Props. 1 and 2.

    With eta the request of ``problem`` (:func:`request`) and phi_i the nearest-neighbor map of
    (phi_eq) into U_i:

    * ``closed=False`` (default): the open set int Psi = {x : phi_i(eta_i) = {0} for all i},
      i.e. eta_i in int V_{U_i}(0): every agent's nearest action is 0 and none ties with it;
    * ``closed=True``: the closed set Psi = {x : 0 in phi_i(eta_i) for all i}, i.e. eta_i in
      V_{U_i}(0) (ties with 0 allowed), the set over which the worst case of
      :func:`nnverify.bounds.psi_worst_case` is taken.

    Parameters
    ----------
    S : System
    x : array-like
        State (N, m) or a batch (..., N, m) of float states; with ``exact``, one exact state.
    problem : {"consensus", "formation"}, keyword-only
    closed : bool, keyword-only
        Test the closed set instead of its interior.
    exact : bool, keyword-only
        Decide in exact arithmetic (no tolerance); otherwise ties are float ties within
        ``atol`` (default ``tie_atol`` of :mod:`nnverify.tolerances`).
    atol : float, optional, keyword-only
        Float tie tolerance; ignored when ``exact``.

    Returns
    -------
    bool or numpy.ndarray of bool
        A bool for one state, an array of shape (...) for a float batch.

    Examples
    --------
    >>> from fractions import Fraction
    >>> from nnverify.loop.graphs import path_graph
    >>> S = make_system(path_graph(2), [[0], [1], [-1]])
    >>> in_psi(S, [[0], [Fraction(1, 4)]], exact=True), in_psi(S, [[0], [Fraction(1, 2)]], exact=True)
    (True, False)
    >>> in_psi(S, [[0], [Fraction(1, 2)]], exact=True, closed=True)  # eta = 1/2 ties 0 with 1
    True
    """
    S = _check_system(S)
    if problem not in ("consensus", "formation"):
        raise InvalidInput(f"problem must be 'consensus' or 'formation', got {problem!r}")
    if exact:
        eta = request(S, x, problem, exact=True)
        phis = nn_phi_exact(S, eta)
        return all(0 in p for p in phis) if closed else all(p == (0,) for p in phis)
    E = request(S, x, problem)
    flat = E.reshape(-1, S.n_agents, S.dimension)
    ok = np.ones(flat.shape[:2], dtype=bool)
    for i, U in enumerate(S.action_sets):
        idx, tied = select_with_ties(U, flat[:, i, :], atol=atol)
        # select_with_ties returns the smallest index among the (float) minimisers: 0 when the
        # zero action is one of them; ``tied`` says whether another action ties with it
        ok[:, i] = (np.asarray(idx) == 0) if closed else (np.asarray(idx) == 0) & ~np.asarray(tied, dtype=bool)
    res = ok.all(axis=1).reshape(E.shape[:-2])
    return bool(res) if res.ndim == 0 else res


# --- deprecated ``*_exact`` twins (one convention: ``exact=True``) ------------------------------
edge_vectors_exact = exact_twin(__name__, "edge_vectors_exact", edge_vectors)
formation_error_exact = exact_twin(__name__, "formation_error_exact", formation_error)
consensus_request_exact = exact_twin(__name__, "consensus_request_exact", consensus_request)
formation_request_exact = exact_twin(__name__, "formation_request_exact", formation_request)
lyapunov_V_exact = exact_twin(__name__, "lyapunov_V_exact", lyapunov_V)
lyapunov_J_exact = exact_twin(__name__, "lyapunov_J_exact", lyapunov_J)
in_psi_exact = exact_twin(__name__, "in_psi_exact", in_psi)
