"""Result types of :mod:`nnverify.design` (its bottom): designed action sets, budgets, curves."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["BudgetDesign", "DesignResult", "LowerBound", "ParetoCurve"]


@dataclass(frozen=True)
class LowerBound:
    """A proven lower bound on delta / margin over all equal-norm sets of p actions in R^m.

    Attributes
    ----------
    value : float
        The bound, rounded down (never above the exact bound).
    exact : sympy expression or None
        The bound exactly, where it has a closed form (m = 2: 1/(2 cos^2(pi/p)); m = 3 area
        bound: p^2 / (2 (p - 2)^2); p = m + 1: m^2 / 2).
    cos_alpha : float
        The proven upper bound on cos(alpha), alpha the covering radius of the directions
        (value = 1 / (2 cos_alpha^2)).
    method : str
        "arc-length" (m = 2), "cap-area" (m >= 3), "simplex" (p = m + 1), "kept-arcs" (m = 2
        with kept actions): how it is proven.
    """

    value: float
    exact: Any
    cos_alpha: float
    method: str


@dataclass(frozen=True)
class DesignResult:
    """An action set U = {0, u_1..u_p} designed to minimise delta / margin.

    Attributes
    ----------
    actions : list of list of str
        The returned actions, zero first, as exact sympy-parsable strings.
    action_set : ActionSet
        The same set as an :class:`~nnverify.geometry.actionset.ActionSet`.
    delta, margin, ratio : float
        delta of (eq:defCv), the (A1) margin, and delta / margin.
    delta_exact, margin_exact, ratio_exact : sympy expression
        The same exactly (re-verified on the returned set).
    certified : bool
        True: (A1), its margin certificate and the delta certificate were re-verified exactly on
        the returned set by the independent checkers.
    lower_bound : LowerBound or None
        A proven lower bound on delta / margin for (m, p); None where none applies (kept actions
        of a different norm than the designed ones).
    optimal : bool
        True only when the exact ratio equals the exact lower bound.
    source : str
        Where the design comes from ("regular-polygon", "simplex", "cross-polytope",
        "optimised", ...).
    float_ratio : float
        The float ratio of the design before snapping to exact numbers.
    seed, starts, iterations : int
        The search budget (counts) and seed.
    notes : list of str
    """

    actions: list
    action_set: Any
    delta: float
    margin: float
    ratio: float
    delta_exact: Any
    margin_exact: Any
    ratio_exact: Any
    certified: bool
    lower_bound: LowerBound | None
    optimal: bool
    source: str
    float_ratio: float
    seed: int
    starts: int
    iterations: int
    dimension: int
    cardinality: int
    max_norm: Any
    symmetric: bool
    kept: int
    notes: list = field(default_factory=list)

    @property
    def gap(self) -> float | None:
        """ratio - lower_bound (how far from optimal the design can be), or None."""
        return None if self.lower_bound is None else max(0.0, self.ratio - self.lower_bound.value)


@dataclass(frozen=True)
class BudgetDesign:
    """Per-agent scale factors s_i so that the system's certified error is at most eps.

    Attributes
    ----------
    system : System
        The system with agent i's set scaled by ``scales[i]`` (rational).
    system_json : dict
        The same as a system-file object (SPEC section 3).
    scales : list of fmpq
        s_i, exact rationals.
    delta_i : list of float
        The new per-agent delta_i of (eq:defCv).
    target : float
    problem : str
    cost : str
        "sum" (maximise sum_i delta_i) or "max" (maximise min_i delta_i).
    convex_start : list of float
        delta_i of the convex relaxation (the corrected bound sqrt(sum delta_i^2 / lambda2) <= eps).
    certified_upper : float
        The ``bound`` engine's certified worst-case upper end for the returned system.
    report : BoundReport
    rounds : int
        How many scale-down and re-certify rounds were needed.
    """

    system: Any
    system_json: dict
    scales: list
    delta_i: list
    target: float
    problem: str
    cost: str
    convex_start: list
    certified_upper: float
    report: Any
    rounds: int
    notes: list = field(default_factory=list)


@dataclass(frozen=True)
class ParetoCurve:
    """delta / margin against p (the best design and the proven lower bound for each p).

    Attributes
    ----------
    dimension : int
    rows : list of dict
        kind "ratio": one row per p: ``p``, ``ratio``, ``lower_bound``, ``optimal``, ``source``,
        ``certified``.  kind "budget": one row per target: ``target``, ``certified_upper``,
        ``cost_sum`` (sum_i 1/delta_i), ``cost_max`` (max_i 1/delta_i), ``delta_i``.
    kind : {"ratio", "budget"}
    """

    dimension: int
    rows: list
    kind: str = "ratio"
