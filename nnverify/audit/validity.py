"""Where the consensus claims break: Lemma 3 and Proposition 1 against N, lambda_2 and the graph family.

:func:`validity_map` decides, for each graph family (paths, cycles, stars, triangle strips, complete
graphs) and each N, three things:

* Lemma 3 (lem:main) holds on the graph iff lambda_2(L) >= 1, decided exactly (L^2 - L PSD by an
  exact LDL^T of the integer matrix; lambda_2 is printed as a float);
* Proposition 1 (prop:consensus): *proven* to hold when N <= 5 (tree-flow bound, ``prop1``'s card) or
  lambda_2 >= 1 (then sup_Psi ||z|| <= sqrt(sum delta_i^2 / lambda_2) <= sum delta_i); *refuted* when
  the certified lower end of sup_Psi ||z|| (:func:`nnverify.bounds.psi_worst_case`) exceeds
  sum_i delta_i for one of two delta-profiles -- ``uniform`` (every agent the set
  {0, ±e_1, ±e_2}) and ``ends`` (the two agents of largest effective resistance get that set
  scaled by 2, the others by 1/32, the shape of the minimal counterexample); otherwise ``open``;
* the worst case over the invariant set divided by the paper's bound for both profiles.

The study's own design (section IV: rigid networks with N = 3..7; nnverify draws triangle strips)
is marked ``study_design``. Budgets are counts (restarts of the worst-case search), never time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import flint
import numpy as np

from nnverify.bounds import psi_problem, psi_worst_case
from nnverify.geometry import action_set
from nnverify.loop import (
    Graph,
    complete_graph,
    cycle_graph,
    laplacian,
    make_system,
    path_graph,
    star_graph,
    triangle_strip_graph,
)

__all__ = ["FAMILIES", "ValidityMap", "ValidityRow", "validity_map"]

FAMILIES = ("path", "cycle", "star", "strip", "complete")
_BUILD = {"path": path_graph, "cycle": cycle_graph, "star": star_graph, "strip": triangle_strip_graph,
          "complete": complete_graph}
_MIN_N = {"path": 2, "cycle": 3, "star": 2, "strip": 3, "complete": 2}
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
class ValidityMap:
    rows: list[ValidityRow] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        return {"families": list(FAMILIES), "sizes": list(self.sizes), "rows": [asdict(r) for r in self.rows],
                "profiles": {"uniform": "every agent {0, ±e_1, ±e_2}",
                             "ends": "the two agents of largest effective resistance {0, ±2e_1, ±2e_2}, the others "
                                     "{0, ±e_1/32, ±e_2/32}"},
                "study_design": {"family": STUDY_DESIGN[0], "agents": list(STUDY_DESIGN[1])}}


def _cross(scale: flint.fmpq):
    z = flint.fmpq(0)
    return action_set([[z, z], [scale, z], [-scale, z], [z, scale], [z, -scale]])


def _lemma3_exact(L: np.ndarray) -> bool:
    """L^2 - L PSD, exactly (symmetric LDL^T over Q, zero pivots need a zero column)."""
    M = L @ L - L
    A = [[flint.fmpq(int(v)) for v in row] for row in M.tolist()]
    n = len(A)
    for k in range(n):
        d = A[k][k]
        if d < 0:
            return False
        if d == 0:
            if any(A[i][k] != 0 for i in range(k + 1, n)):
                return False
            continue
        for i in range(k + 1, n):
            if A[i][k] != 0:
                f = A[i][k] / d
                for j in range(k + 1, n):
                    A[i][j] -= f * A[k][j]
    return True


def _ratio(G: Graph, scales: list[flint.fmpq], restarts: int) -> float:
    S = make_system(G, agent_actions=[_cross(s) for s in scales])
    wc = psi_worst_case(S, mode="fast", restarts=restarts)
    return float(wc.lower / sum(c.delta for c in psi_problem(S).cells))


def validity_map(sizes: range | list[int] = range(2, 13), *, restarts: int = 3) -> ValidityMap:
    """Decide Lemma 3 and Proposition 1 over :data:`FAMILIES` x ``sizes`` (see module doc)."""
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
            elif max(r_uni, r_end) > 1.0 + 1e-9:
                p1 = "fails (certified)"
            else:
                p1 = "open"
            rows.append(ValidityRow(fam, n, lam2, l3, p1, r_uni, r_end,
                                    fam == STUDY_DESIGN[0] and n in STUDY_DESIGN[1]))
    return ValidityMap(rows=rows, sizes=list(sizes))
