"""Reusable counterexample-search machinery for the proof obligations (consensus and formation).

The pieces:

* :func:`graph_family` / :func:`graph_strategy`: connected graphs from named families (path,
  cycle, star, complete, random tree, random connected, barbell, triangle strip) of any size —
  deterministic from (family, n, seed), so a counterexample is reproducible from its recipe;
* :func:`rational_shape` / :func:`scaled_sets`: exact rational action sets (cross, triangle,
  hexagon) scaled per agent, giving non-uniform delta_i;
* :func:`hypothesis_find`: Hypothesis' ``find`` (random generation + built-in shrinking) run
  under an explicit seed and example budget, returning None when nothing is found;
* :func:`optimise_profile`: Nelder-Mead over per-agent log-scales maximising a score (e.g. the
  certified worst case over Psi divided by a claimed bound);
* :func:`shrink_profile`: greedy shrinking of a profile (round scales to powers of two, drop
  agents where the family allows it) while the score stays above a threshold;
* :func:`is_psd_rational`: exact PSD test (LDL^T allowing zero pivots).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import flint
import numpy as np

from nnverify.geometry import action_set
from nnverify.loop import Graph, complete_graph, cycle_graph, make_system, path_graph, star_graph, triangle_strip_graph
from nnverify.numbers import is_psd_rational  # noqa: F401 - re-exported to the proofs

FAMILIES = ("path", "cycle", "star", "complete", "tree", "random", "barbell", "strip")


def graph_family(family: str, n: int, seed: int = 0):
    """A connected :class:`nnverify.loop.graphs.Graph` of the named family with n agents."""
    n = int(n)
    rng = np.random.default_rng([seed, n, FAMILIES.index(family)])
    if family == "path":
        return path_graph(n)
    if family == "cycle":
        return cycle_graph(max(n, 3))
    if family == "star":
        return star_graph(n)
    if family == "complete":
        return complete_graph(n)
    if family == "strip":
        return triangle_strip_graph(max(n, 3))
    if family == "barbell":
        k = max(2, n // 3)
        edges = [(i, j) for i in range(k) for j in range(i + 1, k)]
        edges += [(n - 1 - i, n - 1 - j) for i in range(k) for j in range(i + 1, k)]
        edges += [(i, i + 1) for i in range(k - 1, n - k)]
        return Graph(n, sorted(set(tuple(sorted(e)) for e in edges)))
    # random tree by attaching each new node to a random earlier one
    edges = [(int(rng.integers(0, i)), i) for i in range(1, n)]
    if family == "random":
        extra = int(rng.integers(0, n + 1))
        for _ in range(extra):
            a, b = sorted(int(v) for v in rng.choice(n, 2, replace=False))
            if (a, b) not in edges:
                edges.append((a, b))
    if family not in ("tree", "random"):
        raise ValueError(f"unknown graph family {family!r}")
    return Graph(n, edges)


_SHAPES = {
    "cross": [(1, 0), (-1, 0), (0, 1), (0, -1)],
    "triangle": [(0, 1), (flint.fmpq(7, 8), flint.fmpq(-1, 2)), (flint.fmpq(-7, 8), flint.fmpq(-1, 2))],
    "hexagon": [(1, 0), (flint.fmpq(1, 2), flint.fmpq(7, 8)), (flint.fmpq(-1, 2), flint.fmpq(7, 8)),
                (-1, 0), (flint.fmpq(-1, 2), flint.fmpq(-7, 8)), (flint.fmpq(1, 2), flint.fmpq(-7, 8))],
}
SHAPES = tuple(_SHAPES)


def rational_shape(shape: str, scale) -> list[list[flint.fmpq]]:
    """Exact rational action set (zero first) of a named 2-D shape times ``scale``."""
    s = flint.fmpq(scale) if not isinstance(scale, flint.fmpq) else scale
    return [[flint.fmpq(0), flint.fmpq(0)]] + [[flint.fmpq(a) * s, flint.fmpq(b) * s] for a, b in _SHAPES[shape]]


def scale_to_rational(x: float, bits: int = 10) -> flint.fmpq:
    """A positive dyadic rational near x (denominator 2^bits)."""
    return max(flint.fmpq(int(round(x * (1 << bits))), 1 << bits), flint.fmpq(1, 1 << bits))


def scaled_sets(shape: str | list[str], scales) -> list:
    """One exact ActionSet per agent: shape_i scaled by scales[i] (rationalised)."""
    shapes = [shape] * len(scales) if isinstance(shape, str) else list(shape)
    out = []
    for sh, s in zip(shapes, scales):
        q = s if isinstance(s, flint.fmpq) else scale_to_rational(float(s))
        out.append(action_set(rational_shape(sh, q)))
    return out


def make_consensus_system(family: str, n: int, shape, scales, seed: int = 0):
    """System for a graph family and per-agent scaled rational action sets."""
    G = graph_family(family, n, seed)
    scales = list(scales)
    scales = (scales + scales[-1:] * G.n_agents)[: G.n_agents]  # families with a minimum size
    return make_system(G, agent_actions=scaled_sets(shape, scales))


def hypothesis_find(strategy, predicate: Callable[[Any], bool], *, seed: int, max_examples: int,
                    shrink_calls: int = 25):
    """Hypothesis ``find`` with a fixed seed and budget; the minimal (shrunk) example, or None.

    Shrinking is capped: after the first hit, at most ``shrink_calls`` further predicate calls
    are made (later candidates are reported as not failing, so Hypothesis keeps the smallest
    failing example seen so far).
    """
    import random

    from hypothesis import HealthCheck, find, settings
    from hypothesis.errors import NoSuchExample

    state = {"hit": None, "calls": 0}
    memo: dict[str, bool] = {}

    def capped(x):
        key = repr(x)
        if key in memo:  # Hypothesis replays examples; answers must be reproducible
            return memo[key]
        if state["hit"] is not None and state["calls"] - state["hit"] > shrink_calls:
            memo[key] = False
            return False
        state["calls"] += 1
        ok = bool(predicate(x))
        if ok and state["hit"] is None:
            state["hit"] = state["calls"]
        memo[key] = ok
        return ok

    st = settings(max_examples=max_examples, database=None, deadline=None,
                  suppress_health_check=list(HealthCheck))
    try:
        return find(strategy, capped, settings=st, random=random.Random(seed))
    except NoSuchExample:
        return None


class EvalBudget:
    """A count of score evaluations shared by the searches (never seconds: verdicts depend on the seed only)."""

    def __init__(self, evaluations: float) -> None:
        self.remaining = evaluations

    @property
    def exhausted(self) -> bool:
        return self.remaining <= 0

    def take(self) -> None:
        self.remaining -= 1


def optimise_profile(score: Callable[[np.ndarray], float], n: int, *, starts: list[np.ndarray],
                     max_evals: int, budget: EvalBudget) -> tuple[np.ndarray, float, int]:
    """Maximise score(log-scales) by Nelder-Mead from several starts; (best, value, evaluations)."""
    from scipy.optimize import minimize

    best_x, best_f, evals = starts[0], -np.inf, 0

    def neg(x):
        nonlocal best_x, best_f, evals
        evals += 1
        if budget.exhausted:
            return 0.0
        budget.take()
        x = np.clip(x, -6.0, 6.0)
        f = score(x)
        if f > best_f:
            best_x, best_f = np.array(x), f
        return -f

    per = max(10, max_evals // max(1, len(starts)))
    for x0 in starts:
        if budget.exhausted:
            break
        minimize(neg, np.asarray(x0, dtype=float), method="Nelder-Mead",
                 options={"maxfev": per, "xatol": 1e-3, "fatol": 1e-6, "initial_simplex": None})
    return best_x, best_f, evals


def coordinate_ascent(score: Callable[[np.ndarray], float], x0: np.ndarray, *, steps=(2.0, -2.0),
                      sweeps: int = 4, budget: EvalBudget, lo: float = -6.0, hi: float = 6.0
                      ) -> tuple[np.ndarray, float, int]:
    """Greedy coordinate ascent on integer log2-scales: try each step on each coordinate, keep
    improvements; stops after a sweep without improvement (deterministic)."""
    x = np.array(x0, dtype=float)
    fx, evals = score(x), 1
    for _ in range(sweeps):
        improved = False
        for i in range(len(x)):
            for st in steps:
                if budget.exhausted:
                    return x, fx, evals
                y = x.copy()
                y[i] = min(max(y[i] + st, lo), hi)
                if y[i] == x[i]:
                    continue
                fy = score(y)
                budget.take()
                evals += 1
                if fy > fx * (1 + 1e-9):
                    x, fx, improved = y, fy, True
        if not improved:
            break
    return x, fx, evals


def shrink_profile(logs: np.ndarray, keep: Callable[[np.ndarray], bool]) -> np.ndarray:
    """Round each log2-scale to an integer (one at a time) while ``keep`` stays true."""
    cur = np.array(logs, dtype=float)
    for i in range(len(cur)):
        trial = cur.copy()
        trial[i] = float(np.round(trial[i] / np.log(2)) * np.log(2))
        if keep(trial):
            cur = trial
    return cur


def fmt_q(q) -> str:
    """An exact rational as a 'p/q' string."""
    q = flint.fmpq(q)
    return f"{int(q.p)}/{int(q.q)}" if q.q != 1 else str(int(q.p))


def poly_nonneg_by_coefficients(expr, variables) -> bool:
    """Sufficient symbolic test: expand expr as a polynomial in nonnegative ``variables``; all
    coefficients >= 0 proves expr >= 0 on the nonnegative orthant."""
    import sympy as sp

    poly = sp.Poly(sp.expand(expr), *variables)
    return all(c >= 0 for c in poly.coeffs())
