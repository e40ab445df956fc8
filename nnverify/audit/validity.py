"""Where the consensus claims break: Lemma 3 and Proposition 1 against N, lambda_2 and the graph family.

:func:`validity_map` decides, for each graph family (paths, cycles, stars, triangle strips, complete graphs,
seeded random minimally rigid Henneberg graphs) and each N, three things:

* Lemma 3 (lem:main) holds on the graph iff lambda_2(L) >= 1, decided exactly (L^2 - L PSD by an
  exact LDL^T of the integer matrix; lambda_2 is printed as a float);
* Proposition 1 (prop:consensus): *proven* to hold when N <= 5 (tree-flow bound, ``prop1``'s card) or
  lambda_2 >= 1 (then sup_Psi ||z|| <= sqrt(sum delta_i^2 / lambda_2) <= sum delta_i); *refuted* when
  the certified lower end of sup_Psi ||z|| (:func:`nnverify.bounds.psi_worst_case`) exceeds
  sum_i delta_i for one of two delta-profiles -- ``uniform`` (every agent the set
  {0, ±e_1, ±e_2}) and ``ends`` (the two agents of largest effective resistance get that set
  scaled by 2, the others by 1/32, the shape of the minimal counterexample); otherwise ``open``;
* the worst case over the invariant set divided by the paper's bound for both profiles.

For the formation bound of Proposition 2's proof (delta/c_2) the map uses the study's design on
every family: agents' targets equidistant on the unit circle, the section IV triangle sets with
delta_i = 1/N (sum delta_i = 1), initial errors ||e(0)|| <= r = c_1/2. c_2 = 0 exactly when every
edge joins agents the same number of steps apart on the circle (all desired distances equal): the
bound is then undefined. Otherwise the certified worst case over Psi ∩ {||e|| <= r}
(:func:`nnverify.bounds.formation_bounds`, exactly re-checked witness) is compared with delta/c_2.

The study's own design (section IV: rigid networks with N = 3..7; nnverify draws triangle strips)
is marked ``study_design``. Budgets are counts (restarts of the worst-case search), never time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import flint
import numpy as np

from nnverify.bounds import formation_bounds, psi_problem, psi_worst_case
from nnverify.geometry import action_set
from nnverify.study import triangle_actions
from nnverify.loop import (
    Graph,
    circle_positions,
    complete_graph,
    cycle_graph,
    henneberg_graph,
    laplacian,
    make_system,
    path_graph,
    star_graph,
    triangle_strip_graph,
)
from nnverify.tolerances import VALIDITY_RATIO_RTOL
from nnverify.numbers import is_psd_rational

__all__ = ["FAMILIES", "FormationRow", "ValidityMap", "ValidityRow", "validity_map"]

FAMILIES = ("path", "cycle", "star", "strip", "complete", "rigid")


def _random_rigid(n: int):
    """A random minimally rigid graph (Henneberg type-I construction), seeded by n: the map is
    the same on every run."""
    return henneberg_graph(n, rng=np.random.default_rng(np.random.SeedSequence(entropy=20261216, spawn_key=(n,))))


_BUILD = {"path": path_graph, "cycle": cycle_graph, "star": star_graph, "strip": triangle_strip_graph,
          "complete": complete_graph, "rigid": _random_rigid}
_MIN_N = {"path": 2, "cycle": 3, "star": 2, "strip": 3, "complete": 2, "rigid": 3}
STUDY_DESIGN = ("strip", range(3, 8))


@dataclass(frozen=True)
class ValidityRow:
    """One graph of the map (see module doc)."""

    family: str
    agents: int
    lambda2: float
    lemma3_holds: bool
    prop1: str  # "holds (proved: N <= 5)", "holds (proved: lambda_2 >= 1)", "fails (certified)", "open"
    ratio_uniform: float  # certified lower end of sup_Psi ||z|| / sum_i delta_i, uniform profile
    ratio_ends: float  # the same, ends-heavy profile
    study_design: bool


@dataclass(frozen=True)
class FormationRow:
    """The bound delta/c_2 of Proposition 2's proof on the study's circle design (see module doc)."""

    family: str
    agents: int
    lambda2: float
    c2_zero: bool  # all desired distances equal: delta/c_2 undefined
    paper_bound: float | None  # delta/c_2 (None when c_2 = 0)
    worst_lower: float | None  # certified lower end of sup ||e|| over Psi within ||e|| <= r
    ratio: float | None  # worst_lower / paper_bound
    prop2_bound: str  # "undefined (c_2 = 0)", "fails (certified)", "no violation found"
    study_design: bool


@dataclass(frozen=True)
class ValidityMap:
    rows: list[ValidityRow] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)
    formation: list[FormationRow] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        return {"families": list(FAMILIES), "sizes": list(self.sizes), "rows": [asdict(r) for r in self.rows],
                "formation": [asdict(r) for r in self.formation],
                "formation_design": "targets equidistant on the unit circle, section IV triangle sets with "
                                    "delta_i = 1/N, initial errors ||e(0)|| <= c_1/2",
                "profiles": {"uniform": "every agent {0, ±e_1, ±e_2}",
                             "ends": "the two agents of largest effective resistance {0, ±2e_1, ±2e_2}, the others "
                                     "{0, ±e_1/32, ±e_2/32}"},
                "study_design": {"family": STUDY_DESIGN[0], "agents": list(STUDY_DESIGN[1])}}


def _cross(scale: flint.fmpq):
    z = flint.fmpq(0)
    return action_set([[z, z], [scale, z], [-scale, z], [z, scale], [z, -scale]])


def _lemma3_exact(L: np.ndarray) -> bool:
    """L^2 - L PSD, exactly (lambda_2 >= 1 on 1-perp, Lemma 3's condition)."""
    M = L @ L - L
    return is_psd_rational([[flint.fmpq(int(v)) for v in row] for row in M.tolist()])


def _ratio(G: Graph, scales: list[flint.fmpq], restarts: int) -> float:
    S = make_system(G, agent_actions=[_cross(s) for s in scales])
    wc = psi_worst_case(S, mode="fast", restarts=restarts)
    return float(wc.lower / sum(c.delta for c in psi_problem(S).cells))


def _formation_row(fam: str, n: int, lam2: float) -> FormationRow:
    G = _BUILD[fam](n)
    steps = {min(abs(i - j), n - abs(i - j)) for i, j in G.edges}
    c2_zero = len(steps) == 1  # equal chords of the regular n-gon: all d_k equal, c_2 = 0 exactly
    study = fam == STUDY_DESIGN[0] and n in STUDY_DESIGN[1]
    if c2_zero:
        return FormationRow(fam, n, lam2, True, None, None, None, "undefined (c_2 = 0)", study)
    P = np.asarray(circle_positions(n), dtype=float)
    t, h = np.asarray(G.tails), np.asarray(G.heads)
    d = np.linalg.norm(P[t] - P[h], axis=1)
    acts = [triangle_actions(1.0 / n, 2 * np.pi * ((0.618034 * k) % 1.0)) for k in range(n)]
    S = make_system(G, agent_actions=acts, distances=d, x0=P)
    rep = formation_bounds(S, initial_error=0.5 * float(np.min(d ** 2)), effort="fast", rng=np.random.default_rng(0))
    j = rep.as_json()
    pb = j.get("paper_bound")
    lo = (j.get("worst_case") or {}).get("lower")
    ratio = None if pb is None or lo is None else float(lo) / float(pb)
    status = "fails (certified)" if ratio is not None and ratio > 1.0 + VALIDITY_RATIO_RTOL else "no violation found"
    return FormationRow(fam, n, lam2, False, pb, lo, ratio, status, study)


def validity_map(sizes: range | list[int] = range(2, 13), *, restarts: int = 3,
                 formation_sizes: range | list[int] = range(3, 10)) -> ValidityMap:
    """Decide Lemma 3 and Proposition 1 over :data:`FAMILIES` x ``sizes``, and the bound delta/c_2 of
    Proposition 2's proof over :data:`FAMILIES` x ``formation_sizes`` (see module doc)."""
    rows = []
    for fam in FAMILIES:
        for n in sizes:
            if n < _MIN_N[fam]:
                continue
            G = _BUILD[fam](n)
            L = np.asarray(laplacian(G)).astype(np.int64)
            ev = np.linalg.eigvalsh(L.astype(float))
            lam2 = float(ev[1])
            l3 = _lemma3_exact(L)
            Lp = np.linalg.pinv(L.astype(float))
            R = np.diag(Lp)[:, None] + np.diag(Lp)[None, :] - 2 * Lp  # effective resistances
            i, j = np.unravel_index(int(np.argmax(R)), R.shape)
            ends = [flint.fmpq(2) if k in (i, j) else flint.fmpq(1, 32) for k in range(n)]
            r_uni = _ratio(G, [flint.fmpq(1)] * n, restarts)
            r_end = _ratio(G, ends, restarts)
            if n <= 5:
                p1 = "holds (proved: N <= 5)"
            elif l3:
                p1 = "holds (proved: lambda_2 >= 1)"
            elif max(r_uni, r_end) > 1.0 + VALIDITY_RATIO_RTOL:
                p1 = "fails (certified)"
            else:
                p1 = "open"
            rows.append(ValidityRow(fam, n, lam2, l3, p1, r_uni, r_end,
                                    fam == STUDY_DESIGN[0] and n in STUDY_DESIGN[1]))
    formation = []
    for fam in FAMILIES:
        for n in formation_sizes:
            if n < max(3, _MIN_N[fam]):
                continue
            L = np.asarray(laplacian(_BUILD[fam](n)), dtype=float)
            formation.append(_formation_row(fam, n, float(np.linalg.eigvalsh(L)[1])))
    return ValidityMap(rows=rows, sizes=list(sizes), formation=formation)
