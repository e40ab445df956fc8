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
  ``certified=False``).  With ``validated=True`` the run is re-derived in ball arithmetic
  (:mod:`nnverify.loop.sim_validate`): interval Taylor enclosures of the sliding arcs, every
  event isolated by a certified sign change, every mode checked consistent on the enclosure of
  its event state; ``certified`` is then True exactly when all of that succeeded.
* Arrival in Psi (every agent's consistent input is 0, i.e. -(b_i (x) I) z, resp.
  -(b_i (x) I) D_z e, lies in the closed Voronoi cell V_{U_i}(0) for all i) stops the run:
  x' = 0 from then on.  Zeno accumulation is guarded by ``max_events`` (status
  ``"max_events"``, never a silent wrong answer).

With ``exact=True`` the consensus loop runs entirely in exact arithmetic: float inputs are taken
as their exact binary values, and all the system's constants (actions such as sqrt(3)/2 or
cos(2 pi/5), an exact x0) are lifted into ONE real number field Q(theta)
(:class:`nnverify.numbers.field.FieldElem`; fmpq when everything is rational).  States and event
times (roots of linear equations) are elements of that field, every tie in phi_i is an exact
residue test; nothing is rounded (``rationalised=False``).  Only exact *formation* runs (cubic
event equations, roots certified in fmpq to 2^-200) and transcendental data (e.g. sin(1)) still
replace irrational values by their binary floats, flagged ``rationalised=True``.

The *sampled-data* simulator (zero-order hold with period h:
x_{k+1} = x_k + h Phi(eta(x_k))) is :func:`simulate` with ``method="sampled"`` or, vectorised
over a batch of systems of one shape, :func:`simulate_sampled_batch`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nnverify import tolerances
from nnverify.loop.sim_api import run_simulation
from nnverify.loop.sim_sampled import stack_systems
from nnverify.loop.sim_sampled import sampled_batch
from nnverify.loop._results import DEFAULT_T_END, DEFAULT_SEED, Problem, SlidingInterval, SimulationResult, SampledBatchResult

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











def simulate(S: Any, x0: Any = None, *, problem: Problem = "consensus", method: str = "event",
             t_end: float | None = None, step: float | None = None,
             rng: np.random.Generator | int | None = None, exact: bool = False,
             max_events: int = 20000, atol: float | None = None, time_atol: float | None = None,
             slide_step: float = 0.02, record_every: int = 1, engine: str = "auto",
             validated: bool = False) -> SimulationResult:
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
        Event mode in exact arithmetic (consensus: exact, in fmpq or the number field of the
        system's algebraic constants; formation: certified event times to 2^-200, sliding
        arcs numerical).
    max_events : int
        Zeno guard: at most this many events (status ``"max_events"`` when hit).
    atol, time_atol : float, optional
        Float tie tolerance (default ``tie_atol``) and coincident-event tolerance (default
        ``event_time_atol``) from :mod:`nnverify.tolerances`.
    slide_step : float
        Formation sliding arcs: RK4 step relative to the local time scale 1 / ||H||.
    record_every : int
        Sampled mode: keep every k-th state in ``states`` (errors use every step).
    engine : {"auto", "sparse", "queue", "dense"}
        Event-driven consensus: ``"sparse"`` (chosen by ``"auto"`` from 24 agents on) scans the state with
        array code and solves the sliding equations per group of tied agents with sparse
        factorisations (cost grows with the graph, not N^3); ``"queue"`` computes the same run
        with per-agent event keys and re-solves the sliding velocity only around the agents whose
        combination changed (float mode; exact runs are the sparse engine's); ``"dense"`` is the
        scalar reference implementation (always used for formation).  All give the same solution.
    validated : bool
        Formation, float event mode: re-derive the run in ball arithmetic (interval Taylor
        enclosures of the sliding arcs, certified event isolation, consistency of every mode;
        see :mod:`nnverify.loop.sim_validate`).  ``certified`` is then True only when every arc
        and every event is enclosed; the enclosures are in ``validation``, a refusal's reason in
        ``message``.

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

    return run_simulation(S, x0, problem=problem, method=method, t_end=t_end, step=step, rng=rng,
                          exact=exact, max_events=max_events, atol=atol, time_atol=time_atol,
                          slide_step=slide_step, record_every=record_every, engine=engine, validated=validated)




def batch_arrays(systems: Any, *, problem: Problem = "consensus") -> dict[str, np.ndarray]:
    """Stack systems of one shape (same N, M, m and card U_i) into the arrays of
    :func:`simulate_sampled_batch`: ``incidence`` (batch, N, M), ``actions`` (batch, N, p, m),
    ``distances`` (batch, M) for formation.

    Raises
    ------
    InvalidInput
        Empty list, shapes that differ, formation without distances.
    """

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

    return sampled_batch(incidence, actions, x0, step=step, t_end=t_end, problem=problem,
                         distances=distances, record_every=record_every,
                         atol=tolerances.resolve(atol, "tie_atol"))
