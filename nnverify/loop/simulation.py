r"""Simulation of the nearest-neighbor closed loops of section III (event-driven and sampled).

Solution concept
----------------
The closed loops

.. math::

    \dot x = \Phi(-(L\otimes I_m)x)                 \quad \text{(eq:cl_nnc_x, consensus)}, \qquad
    \dot x = \Phi(-(B\otimes I_m)D_z e)             \quad \text{(formation, eq:cl_z_nnc)},

have a discontinuous right-hand side: Phi applies agent-wise the nearest-neighbor map
phi_i of (phi_eq) over the finite set U_i.  Their solutions are the Krasovskii solutions, i.e.
absolutely continuous x with x' in K(F)(x), K the Krasovskii regularisation of section II.  We
write eta = -grad W(x) for the requested input, W = V = 1/2 ||z||^2 (consensus) or
W = J = 1/4 ||e||^2 (formation), and use the agent-wise regularisation
x'_i in conv(phi_i(eta_i)) (it contains K(F)(x); the two agree whenever the switching surfaces
met at x are in general position, which is the generic case).

The *event-driven* simulator (:func:`simulate` with ``method="event"``) follows one such
solution exactly:

* Between events every u_i is constant, so x is affine in t.  An event is the first time some
  action c becomes as near to eta_i as agent i's current action(s), i.e. eta_i reaches a
  bisector 2 <c - a, eta> = ||c||^2 - ||a||^2 of agent i's Voronoi diagram: a linear equation in t
  for consensus, a cubic for formation (roots isolated exactly/certified in exact mode).
* At an event the velocity is chosen *consistent*: weights w_i on A_i = phi_i(eta_i) with
  supp(w_i) subset argmax_{a in A_i} <a, eta'_i>, eta' = -H u (H = hess W).  For consensus this
  is the optimality condition of min 1/2 u^T (L (x) I) u over prod conv(A_i), so eta' is unique.
  For consensus eta' is unique, hence so is z(t); x is unique up to a common translation,
  which can only arise when *every* agent is tied: then the centre of mass is kept at rest
  when admissible (the choice the Krasovskii set of the composite map makes, e.g. for two
  agents with eta_2 = -eta_1).
  A support of two or more actions is a **sliding mode** (Filippov/Krasovskii sliding): the
  convex combination that keeps eta_i on the intersection of the switching surfaces, found
  jointly for all agents (their conditions are coupled through L, resp. H).  Chattering is
  never stepped through.  In consensus the sliding weights are constant until the next event;
  in formation they vary with x and the sliding arc is integrated numerically (RK4 on the
  reduced ODE with projection onto the surfaces; the result is then flagged
  ``certified=False``).
* Arrival in Psi (every agent's consistent input is 0, i.e. -(b_i (x) I) z, resp.
  -(b_i (x) I) D_z e, lies in the closed Voronoi cell V_{U_i}(0) for all i) stops the run:
  x' = 0 from then on.  Zeno accumulation is guarded by ``max_events`` (status
  ``"max_events"``, never a silent wrong answer).

With ``exact=True`` the consensus loop runs entirely in rational arithmetic (fmpq states and
event times; float inputs are rationalised exactly, algebraic action coordinates such as
sqrt(3)/2 are replaced by their binary floats, flagged ``rationalised=True``).

The *sampled-data* simulator (zero-order hold with period h:
x_{k+1} = x_k + h Phi(eta(x_k))) is :func:`simulate` with ``method="sampled"`` or, vectorised
over a batch of systems of one shape, :func:`simulate_sampled_batch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from nnverify import tolerances
from nnverify.errors import InvalidInput

__all__ = [
    "DEFAULT_SEED",
    "DEFAULT_T_END",
    "SampledBatchResult",
    "SimulationResult",
    "SlidingInterval",
    "batch_arrays",
    "simulate",
    "simulate_sampled_batch",
]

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
        from nnverify import __version__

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


def _error_norms(S: Any, problem: str, X: np.ndarray) -> np.ndarray:
    tails = np.asarray([p for p, _ in S.graph.edges], dtype=int)
    heads = np.asarray([q for _, q in S.graph.edges], dtype=int)
    Z = X[..., tails, :] - X[..., heads, :]
    if problem == "consensus":
        return np.sqrt(np.sum(Z * Z, axis=(-2, -1)))
    d2 = np.asarray(S.distances, dtype=float) ** 2
    E = np.sum(Z * Z, axis=-1) - d2
    return np.sqrt(np.sum(E * E, axis=-1))


def simulate(S: Any, x0: Any = None, *, problem: Problem = "consensus", method: str = "event",
             t_end: float | None = None, step: float | None = None,
             rng: np.random.Generator | int | None = None, exact: bool = False,
             max_events: int = 20000, atol: float | None = None, time_atol: float | None = None,
             slide_step: float = 0.02, record_every: int = 1) -> SimulationResult:
    """Simulate the nearest-neighbor closed loop of system ``S`` (see the module docstring).

    Parameters
    ----------
    S : nnverify.loop.system.System
        Graph G, action sets U_i (and distances d_k for ``problem="formation"``).
    x0 : array-like (N, m), optional
        Initial state x(0); default ``S.x0``, else random x0_i ~ N(0, I_m) i.i.d. drawn with
        ``rng`` (default seed :data:`DEFAULT_SEED`).  Exact entries (int, fmpq, strings) are kept
        exactly in exact mode.
    problem : {"consensus", "formation"}
    method : {"event", "sampled"}
        Exact event-driven Krasovskii solution, or zero-order hold with period ``step``.
    t_end : float, optional
        Final time T (default :data:`DEFAULT_T_END`); ``math.inf`` is allowed in event mode
        (the run then ends in Psi or by the ``max_events`` guard).
    step : float, optional
        Sampling period h (``method="sampled"`` only; required there).
    rng : numpy.random.Generator or int or None
        Randomness for the initial state (used only when no x0 is available).
    exact : bool
        Event mode in rational arithmetic (consensus: exact; formation: certified event times
        to 2^-200, sliding arcs numerical).
    max_events : int
        Zeno guard: at most this many events (status ``"max_events"`` when hit).
    atol, time_atol : float, optional
        Float tie tolerance (default ``tie_atol``) and coincident-event tolerance (default
        ``event_time_atol``) from :mod:`nnverify.tolerances`.
    slide_step : float
        Formation sliding arcs: RK4 step relative to the local time scale 1 / ||H||.
    record_every : int
        Sampled mode: keep every k-th state in ``states`` (errors use every step).

    Returns
    -------
    SimulationResult

    Raises
    ------
    InvalidInput
        Bad system, state, problem, method, times, or a formation problem without distances.
    SolverFailure
        When no consistent sliding velocity can be resolved in float arithmetic.

    Examples
    --------
    >>> from nnverify.loop.graphs import path_graph
    >>> from nnverify.loop.system import make_system
    >>> S = make_system(path_graph(2), [[0], [1], [-1]])
    >>> r = simulate(S, [[0], [3]], exact=True)
    >>> r.reached_psi, r.t_reached, r.switches
    (True, 1.25, 2)
    """
    from nnverify.loop.sim_api import run_simulation

    return run_simulation(S, x0, problem=problem, method=method, t_end=t_end, step=step, rng=rng,
                          exact=exact, max_events=max_events, atol=atol, time_atol=time_atol,
                          slide_step=slide_step, record_every=record_every)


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


def batch_arrays(systems: Any, *, problem: Problem = "consensus") -> dict[str, np.ndarray]:
    """Stack systems of one shape (same N, M, m and card U_i) into the arrays of
    :func:`simulate_sampled_batch`: ``incidence`` (batch, N, M), ``actions`` (batch, N, p, m),
    ``distances`` (batch, M) for formation.

    Raises
    ------
    InvalidInput
        Empty list, shapes that differ, formation without distances.
    """
    from nnverify.loop.sim_sampled import stack_systems

    return stack_systems(systems, problem=problem)


def simulate_sampled_batch(incidence: Any, actions: Any, x0: Any, *, step: float, t_end: float,
                           problem: Problem = "consensus", distances: Any = None,
                           record_every: int | None = None, atol: float | None = None) -> SampledBatchResult:
    """Zero-order-hold simulation x_{k+1} = x_k + h Phi(eta(x_k)) of a batch, as array code.

    Parameters
    ----------
    incidence : array (batch, N, M) or (N, M)
        Incidence matrices B (b_ik = +1 for the tail of edge k), one per system or shared.
    actions : array (batch, N, p, m) or (N, p, m)
        U_i as arrays, row 0 of each the zero action (pad smaller sets by repeating a row).
    x0 : array (batch, N, m)
    step, t_end : float
        h > 0 and T > 0; K = ceil(T / h) steps (the last sample is at K h >= T).
    problem : {"consensus", "formation"}
    distances : array (batch, M) or (M,), formation only
    record_every : int, optional
        Keep every k-th state (memory: batch * K / k * N * m floats).
    atol : float, optional
        Tie tolerance (default ``tie_atol``); ties go to the smallest index, so zero wins.

    Returns
    -------
    SampledBatchResult

    Raises
    ------
    InvalidInput
        Shapes that do not agree, non-finite entries, a zero action missing from row 0,
        h <= 0 or T <= 0.
    """
    from nnverify.loop.sim_sampled import sampled_batch

    return sampled_batch(incidence, actions, x0, step=step, t_end=t_end, problem=problem,
                         distances=distances, record_every=record_every,
                         atol=tolerances.resolve(atol, "tie_atol"))
