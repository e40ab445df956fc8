"""A grid of small consensus studies: bound tightness and exceedances across N, graphs, sets.

Each cell of the grid fixes the number of agents N, a graph family (path, cycle, star, triangle
strip, complete), a distribution of the set scales r_i (``equal``: r_i = 1/N; ``dirichlet``:
(r_1..r_N) ~ Dirichlet(1, ..., 1), so sum_i r_i = 1 as in section IV) and an action-set shape
(U_i = r_i R(theta_i) {0, the p unit directions of a triangle, square or hexagon}, theta_i
uniform). The cell's system is drawn from ``SeedSequence(seed, spawn_key=(SWEEP_KEY, N, family,
distribution, shape))``, so a cell does not depend on the rest of the grid; its study draws a few
random initial states (:func:`nnverify.study.user.user_source`, seeded per sample as every
study) and simulates each closed loop exactly (event-driven). Per cell the study reports the
paper's bound sum_i delta_i (Proposition 1), the corrected bound sqrt(sum_i delta_i^2/lambda_2),
the certified worst case [lower, upper] of ||z|| over Psi -- for N above ``worst_case_max_agents``
the worst-case engine is skipped (paper and corrected bounds only; the cell says so) -- and the
exceedance counts of :func:`nnverify.study.result.counts`.

All cells run on one executor (the local pool, or a Dask cluster's executor), so a sweep over a
cluster is ``run_sweep(..., executor=client.get_executor())``.
"""

from __future__ import annotations

import math
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnverify import __version__
from nnverify.errors import InvalidInput
from nnverify.geometry.actionset import action_set
from nnverify.loop.graphs import (
    complete_graph,
    cycle_graph,
    path_graph,
    star_graph,
    triangle_strip_graph,
)
from nnverify.loop.system import make_system
from nnverify.study.design import circle_points
from nnverify.study.montecarlo import execute_plans
from nnverify.study.result import MonteCarloResult, check_int, violations
from nnverify.study.run import finish, plan
from nnverify.study.user import user_source

__all__ = ["DISTRIBUTIONS", "FAMILIES", "SHAPES", "SweepCell", "SweepResult", "cell_system", "run_sweep"]

FAMILIES = {"path": path_graph, "cycle": cycle_graph, "star": star_graph, "strip": triangle_strip_graph,
            "complete": complete_graph}
#: number of unit directions of each shape (besides the action 0)
SHAPES = {"triangle": 3, "square": 4, "hexagon": 6}
DISTRIBUTIONS = ("equal", "dirichlet")
#: smallest N of each family (a cycle needs 3 agents, a strip 3)
_MIN_N = {"path": 2, "cycle": 3, "star": 2, "strip": 3, "complete": 2}
#: first entry of the spawn key of a cell's system (sample seeds use the problem codes 0, 1)
SWEEP_KEY = 7
#: default grid: finishes in well under a minute on two cores
DEFAULT_N = (4, 8, 16)
#: complete graphs only up to this N (N (N-1)/2 edges)
COMPLETE_MAX_N = 16
#: above this N a cell gets the paper and corrected bounds only (the worst-case engine is too slow)
WORST_CASE_MAX_AGENTS = 12


@dataclass
class SweepCell:
    """One cell: its parameters, its bounds and the exceedance counts of its study."""

    n_agents: int
    family: str
    distribution: str
    shape: str
    samples: int
    paper_bound: float
    corrected_bound: float
    worst_lower: float
    worst_upper: float
    max_final_error: float
    worst_case: bool
    counts: dict[str, Any]
    violations: list[str]
    notes: list[str] = field(default_factory=list)

    def ratios(self) -> dict[str, float | None]:
        """Tightness against the paper's bound: max final error, corrected, worst-case upper."""
        def r(x: float) -> float | None:
            p = self.paper_bound
            return float(x / p) if math.isfinite(x) and math.isfinite(p) and p > 0 else None
        return {"final_over_paper": r(self.max_final_error), "corrected_over_paper": r(self.corrected_bound),
                "worst_lower_over_paper": r(self.worst_lower), "worst_upper_over_paper": r(self.worst_upper)}

    def as_json(self) -> dict[str, Any]:
        def f(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None
        return {"agents": self.n_agents, "family": self.family, "distribution": self.distribution,
                "shape": self.shape, "samples": self.samples, "paper_bound": f(self.paper_bound),
                "corrected_bound": f(self.corrected_bound),
                "worst_case": {"lower": f(self.worst_lower), "upper": f(self.worst_upper),
                               "computed": self.worst_case},
                "max_final_error": f(self.max_final_error), "ratios": self.ratios(), "counts": self.counts,
                "violations": self.violations, "notes": self.notes}


@dataclass
class SweepResult:
    """All cells of a sweep, in grid order (N, family, distribution, shape)."""

    seed: int
    samples: int
    cells: list[SweepCell]
    seconds: float
    workers: int
    skipped: list[str] = field(default_factory=list)
    version: str = __version__

    @property
    def holds(self) -> bool:
        return not any(c.violations for c in self.cells)

    def as_json(self) -> dict[str, Any]:
        return {"seed": self.seed, "samples": self.samples, "version": self.version, "workers": self.workers,
                "seconds": self.seconds, "holds": self.holds, "cells": [c.as_json() for c in self.cells],
                "skipped": self.skipped}


def _choice(value: Any, allowed: Any, name: str) -> list[str]:
    vals = list(value)
    bad = [v for v in vals if v not in allowed]
    if not vals or bad:
        raise InvalidInput(f"sweep: {name} must be a non-empty list of {sorted(allowed)}, got {vals!r}")
    return list(dict.fromkeys(vals))


def cell_system(n: int, family: str, distribution: str, shape: str, *, seed: int = 0) -> Any:
    """The system of one cell (agents on the unit circle, seeded set scales and rotations)."""
    n = check_int(n, "N", _MIN_N.get(family, 2))
    if family not in FAMILIES or distribution not in DISTRIBUTIONS or shape not in SHAPES:
        raise InvalidInput(f"sweep cell: unknown family/distribution/shape {family!r}/{distribution!r}/{shape!r}")
    key = (SWEEP_KEY, n, list(FAMILIES).index(family), DISTRIBUTIONS.index(distribution), list(SHAPES).index(shape))
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))
    r = np.full(n, 1.0 / n) if distribution == "equal" else rng.dirichlet(np.ones(n))
    theta = rng.uniform(0.0, 2.0 * math.pi, size=n)
    p = SHAPES[shape]
    unit = np.array([[0.0, 0.0]] + [[math.cos(2 * math.pi * k / p), math.sin(2 * math.pi * k / p)] for k in range(p)])
    sets = []
    for i in range(n):
        c, s = math.cos(theta[i]), math.sin(theta[i])
        sets.append(action_set(float(r[i]) * unit @ np.array([[c, s], [-s, c]]), exact=False, name=f"U_{i + 1}"))
    return make_system(FAMILIES[family](n), agent_actions=sets, x0=circle_points(n),
                       name=f"N={n} {family} {distribution} {shape}")


def _cell(res: MonteCarloResult, key: tuple[int, str, str, str], worst: bool) -> SweepCell:
    o = res.outcomes[0]  # every sample of a cell has the same system, hence the same bounds
    notes = list(res.notes)
    if not worst:
        notes = [f"N = {key[0]} > {WORST_CASE_MAX_AGENTS}: worst-case engine skipped (too slow for a study); "
                 "paper and corrected bounds only"] + [n for n in notes if not n.startswith("worst case over Psi")]
    return SweepCell(n_agents=key[0], family=key[1], distribution=key[2], shape=key[3], samples=res.samples,
                     paper_bound=o.paper_bound, corrected_bound=o.corrected_bound, worst_lower=o.worst_lower,
                     worst_upper=o.worst_upper, max_final_error=float(np.max(res.column("final_error"))),
                     worst_case=worst, counts=res.counts, violations=violations(res.counts), notes=notes)


def run_sweep(
    n_agents: Any = DEFAULT_N,
    *,
    families: Any = tuple(FAMILIES),
    distributions: Any = DISTRIBUTIONS,
    shapes: Any = tuple(SHAPES),
    samples: int = 2,
    seed: int = 0,
    workers: int = 2,
    executor: Executor | None = None,
    worst_case_max_agents: int = WORST_CASE_MAX_AGENTS,
    progress: bool = False,
) -> SweepResult:
    """Run the grid of consensus studies (see the module docstring).

    Parameters
    ----------
    n_agents : sequence of int
        Values of N (2..1000; event-driven runs at large N are slow, see the README).
    families, distributions, shapes : sequence of str
        Subsets of :data:`FAMILIES`, :data:`DISTRIBUTIONS`, :data:`SHAPES`. Complete graphs only
        for N <= :data:`COMPLETE_MAX_N`; families need N >= 3 for cycle and strip (the skipped
        cells are listed in ``skipped``).
    samples : int
        Initial states per cell (each seeded as in every study).
    seed : int
        Master seed of the cells' systems and samples.
    workers, executor
        As :func:`nnverify.study.montecarlo.run_montecarlo`: all cells run on one executor.
    worst_case_max_agents : int
        Cells with more agents get the paper and corrected bounds only.

    Returns
    -------
    SweepResult

    Raises
    ------
    InvalidInput
        An unknown family / distribution / shape, N outside 2..1000, non-positive samples.
    """
    ns = [check_int(n, "N", 2) for n in n_agents]
    if not ns or max(ns) > 1000:
        raise InvalidInput(f"sweep: N must be a non-empty list of integers in 2..1000, got {list(n_agents)!r}")
    fams = _choice(families, FAMILIES, "families")
    dists = _choice(distributions, DISTRIBUTIONS, "distributions")
    shps = _choice(shapes, SHAPES, "shapes")
    samples = check_int(samples, "samples", 1)
    seed = check_int(seed, "seed", 0)
    wmax = check_int(worst_case_max_agents, "worst_case_max_agents", 0)
    keys, plans, skipped = [], [], []
    for n in sorted(set(ns)):
        for fam in fams:
            if n < _MIN_N[fam] or (fam == "complete" and n > COMPLETE_MAX_N):
                skipped.append(f"N = {n} {fam}: " + (f"needs N >= {_MIN_N[fam]}" if n < _MIN_N[fam]
                                                      else f"complete graphs only for N <= {COMPLETE_MAX_N}"))
                continue
            for dist in dists:
                for shp in shps:
                    S = cell_system(n, fam, dist, shp, seed=seed)
                    keys.append((n, fam, dist, shp))
                    plans.append(plan("consensus", samples=samples, seed=seed, workers=workers, method="event",
                                      system=user_source(S, "consensus", seed=seed), worst_case=n <= wmax))
    got, seconds = execute_plans(plans, workers=workers, progress=progress, executor=executor, label="sweep")
    cells = [_cell(finish(pl, [], got.get((i, "run"), []), seconds), keys[i], keys[i][0] <= wmax)
             for i, pl in enumerate(plans)]
    return SweepResult(seed=seed, samples=samples, cells=cells, seconds=seconds, workers=workers, skipped=skipped)
