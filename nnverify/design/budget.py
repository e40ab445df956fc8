r"""``design_budgets``: per-agent scales s_i so the certified worst-case error is <= eps.

Scaling U_i by s_i > 0 scales delta_i of (eq:defCv) by s_i.  Coarser actions (larger delta_i)
are cheaper (fewer switches, cheaper hardware); with agent i's fineness cost w_i / delta_i
(weights w_i > 0, default 1) the design problem for consensus, relaxed to the proven corrected
bound of Proposition 1,

.. math:: \min \sum_i w_i/\delta_i \ (\text{or } \max_i w_i/\delta_i) \quad\text{s.t.}\quad
          \sqrt{\textstyle\sum_i \delta_i^2 / \lambda_2} \le \varepsilon,

is convex (the constraint is a Euclidean ball in delta, the objectives convex on delta > 0) and
has closed-form solutions.  ``sum``: the constraint is active and KKT gives
w_i / delta_i^2 = 2 mu delta_i, so delta_i = eps sqrt(lambda_2) w_i^{1/3} / sqrt(sum_j w_j^{2/3}).
``max``: at the optimum every w_i / delta_i is equal (else the largest could be lowered by
moving budget from an agent below the maximum), so delta_i = eps sqrt(lambda_2) w_i /
sqrt(sum_j w_j^2).  With equal weights both give delta_i = eps sqrt(lambda_2 / N).  That is the start.  The full ``bound`` engine (:func:`nnverify.consensus_bounds`,
:func:`nnverify.formation_bounds`) is then run on the scaled system: its certified upper end u
is usually below the corrected bound, so the scales are multiplied by a common factor
t = eps / u (the consensus loop is homogeneous: scaling every U_i by t scales the worst case by
t) and the result re-certified, scaling down by 2 % per round while the engine's upper end
exceeds eps (a count budget of rounds).  For formation the common factor is found by a
count-limited bisection, each trial certified by the engine.
"""

from __future__ import annotations

import math
from typing import Any

import flint
import numpy as np

from nnverify.bounds.consensus import consensus_bounds
from nnverify.bounds.formation import formation_bounds
from nnverify.design._types import BudgetDesign
from nnverify.errors import InvalidInput, NotCertified
from nnverify.geometry.actionset import ActionSet, action_set
from nnverify.loop.spectrum import lambda2_enclosure
from nnverify.loop.system import System, make_system
from nnverify.loop.system_file import system_to_json
from nnverify.tolerances import DESIGN_SCALE_BACKOFF

__all__ = ["convex_start", "design_budgets", "scale_system", "upper_end"]


def _fmpq(x: float, den: int = 10**6) -> flint.fmpq:
    from fractions import Fraction

    f = Fraction(x).limit_denominator(den)
    if f <= 0:
        f = Fraction(1, den)
    return flint.fmpq(f.numerator, f.denominator)


def _scale_set(U: ActionSet, s: flint.fmpq) -> ActionSet:
    import sympy as sp

    if U.exact_points is not None:
        return U.scaled(s)
    f = sp.Rational(int(s.p), int(s.q))
    return action_set([[str(sp.expand(c * f)) for c in r] for r in U.sympy_points()], name=U.name)


def scale_system(S: System, scales: list) -> System:
    """The system with U_i replaced by s_i U_i (exact rationals s_i); graph, d, x0 kept."""
    if len(scales) != S.n_agents:
        raise InvalidInput(f"scale_system: {len(scales)} scales for {S.n_agents} agents")
    sets = [_scale_set(U, s) for U, s in zip(S.action_sets, scales)]
    x0 = S.x0_exact if S.x0_exact is not None else S.x0
    d = S.distances_exact if S.distances_exact is not None else S.distances
    return make_system(S.graph, agent_actions=sets, distances=d, x0=x0,
                       name=(S.name + "-designed") if S.name else "designed")


def upper_end(S: System, problem: str, initial_error: Any = None, period: float | None = None):
    """(certified upper end, report) of the ``bound`` engine (inf when none applies): the worst
    case over Psi, or with ``period`` h the proven bound on limsup of the error of the
    zero-order-hold loop (``sampled_data.upper``)."""
    if problem == "consensus":
        rep = consensus_bounds(S, period=period)
    else:
        rep = formation_bounds(S, initial_error=initial_error, period=period)
    if period is None:
        up = rep.worst_case.get("upper")
    else:
        up = (rep.as_json().get("sampled_data") or {}).get("upper")
    return (math.inf if up is None else float(up)), rep


def convex_start(eps: float, lam2: float, weights: Any, cost: str) -> np.ndarray:
    """delta_i minimising the weighted fineness cost under sqrt(sum delta_i^2 / lambda2) <= eps
    (closed forms of the module docstring)."""
    w = np.asarray(weights, dtype=float)
    e = w ** (1.0 / 3.0) if cost == "sum" else w
    return eps * math.sqrt(lam2) * e / float(np.linalg.norm(e))


def design_budgets(S: System, target_error: float, *, problem: str = "consensus", cost: str = "sum",
                   weights: Any = None, initial_error: Any = None, rounds: int = 12,
                   period: float | None = None) -> BudgetDesign:
    """Scale each agent's action set so the certified worst-case error is <= ``target_error``.

    Parameters
    ----------
    S : System
    target_error : float
        eps > 0, the largest allowed certified worst-case error (||z|| for consensus, ||e|| for
        formation: the ``bound`` engine's ``worst_case.upper``).
    problem : {"consensus", "formation"}
    cost : {"sum", "max"}
        Fineness cost sum_i w_i/delta_i or max_i w_i/delta_i (module docstring).
    weights : sequence of float, optional
        w_i > 0 per agent (default all 1: then both costs give equal delta_i).
    initial_error : number, optional
        Formation: r of the sublevel set (default ||e(x0)||).
    rounds : int
        Budget of engine calls after the start (count, not time).
    period : float, optional
        Sampling period h > 0 of a zero-order-hold implementation: the certified error is then
        the sampled-data bound (``bound --period h``), not the continuous-time worst case.

    Returns
    -------
    BudgetDesign
        ``certified_upper <= target_error`` always.

    Raises
    ------
    InvalidInput
        Bad arguments.
    NotCertified
        No scaling was certified below the target within ``rounds`` engine calls.
    """
    if not isinstance(S, System):
        raise InvalidInput(f"design_budgets: expected a System, got {type(S).__name__}")
    eps = float(target_error)
    if not (math.isfinite(eps) and eps > 0):
        raise InvalidInput(f"--target-error must be a finite number > 0, got {target_error!r}")
    if problem not in ("consensus", "formation"):
        raise InvalidInput(f"--problem must be consensus or formation, got {problem!r}")
    if cost not in ("sum", "max"):
        raise InvalidInput(f"--cost must be sum or max, got {cost!r}")
    if period is not None and not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
        raise InvalidInput(f"--period must be a finite number > 0, got {period!r}")
    u0, rep0 = upper_end(S, problem, initial_error, period)
    d0 = np.asarray(rep0.delta_i, dtype=float)
    lam = float(lambda2_enclosure(S.graph).lower)
    N = S.n_agents
    w = np.ones(N) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (N,) or not np.all(np.isfinite(w)) or not np.all(w > 0):
        raise InvalidInput(f"--weights must be {N} finite numbers > 0 (one per agent), got {weights!r}")
    target_delta = convex_start(eps, lam, w, cost)  # the convex optimum of the corrected-bound relaxation
    shape = target_delta / d0
    if problem == "formation":
        return _formation(S, eps, shape, target_delta, initial_error, rounds, cost, u0, period)
    notes: list[str] = []
    t = 1.0
    best = None
    for k in range(rounds + 1):
        scales = [_fmpq(float(c) * t) for c in shape]
        S2 = scale_system(S, scales)
        u, rep = upper_end(S2, problem, initial_error, period)
        if u <= eps:
            best = (scales, S2, u, rep, k)
            if k > 0 or not (u < eps):
                break
        if not math.isfinite(u):
            break
        # homogeneity: the worst case scales with t; aim just below eps, then 2 % per round
        t = t * eps / u * (1 - DESIGN_SCALE_BACKOFF) if k == 0 else t * 0.98
    if best is None:
        raise NotCertified(f"no scaling reached a certified worst case <= {eps} within {rounds} rounds")
    scales, S2, u, rep, k = best
    return BudgetDesign(system=S2, system_json=system_to_json(S2), scales=scales,
                        delta_i=list(map(float, rep.delta_i)), target=eps, problem=problem, cost=cost,
                        convex_start=[float(x) for x in target_delta], certified_upper=u, report=rep, rounds=k,
                        notes=notes)


def _formation(S, eps, shape, target_delta, initial_error, rounds, cost, u0, period=None) -> BudgetDesign:
    lo_t, hi_t = 0.0, None
    best = None
    t = 1.0
    for k in range(rounds + 1):
        scales = [_fmpq(float(c) * t) for c in shape]
        S2 = scale_system(S, scales)
        u, rep = upper_end(S2, "formation", initial_error, period)
        if u <= eps:
            lo_t, best = t, (scales, S2, u, rep, k)
        else:
            hi_t = t
        t = 2.0 * t if hi_t is None else 0.5 * (lo_t + hi_t)
    if best is None:
        raise NotCertified(f"no scaling reached a certified formation worst case <= {eps} within {rounds} rounds")
    scales, S2, u, rep, k = best
    return BudgetDesign(system=S2, system_json=system_to_json(S2), scales=scales,
                        delta_i=list(map(float, rep.delta_i)), target=eps, problem="formation", cost=cost,
                        convex_start=[float(x) for x in target_delta], certified_upper=u, report=rep, rounds=k,
                        notes=[f"original certified upper end {u0:.6g}"])
