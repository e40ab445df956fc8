"""One Monte Carlo sample: build its system, simulate it exactly, bound it (private).

A *task* names a sample without carrying its data: ``(source, problem, index, seed, config)``.
The worker rebuilds the sample from its own seeded generator, so running tasks in any process,
in any order, gives the same outcome. The outcome holds the error curve on the common grid and
the per-sample numbers the study reports; trajectories are not shipped back (re-draw a sample
by index to plot it).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidInput, NNVerifyError
from .mc_design import StudyDesign, draw_sample, sample_rng

__all__ = ["SampleConfig", "SampleOutcome", "UserSource", "build_sample", "run_sample"]


@dataclass(frozen=True)
class SampleConfig:
    """Settings shared by every sample of a study (picklable)."""

    grid: np.ndarray
    t_end: float
    method: str = "event"
    step: float | None = None
    bounds: bool = True
    check_delta: bool = True
    design: StudyDesign = field(default_factory=StudyDesign)


@dataclass(frozen=True)
class UserSource:
    """Random initial states for a user's system (``--system``).

    Consensus: x0 = base + uniform([-a, a]^(N x m)). Formation: x0 = base + a disc/ball
    perturbation per agent, halved until ||e(x0)|| < start_fraction * c_1 (c_1 = min_k d_k^2),
    where base realises the desired distances (the file's x0 when it already does, else a
    least-squares realisation computed once).
    """

    system: Any
    base: np.ndarray
    scale: float
    start_fraction: float = 0.9
    deltas: tuple[float, ...] | None = None


@dataclass
class SampleOutcome:
    """Everything the study keeps of one sample.

    ``curve[j]`` is ||z(t_j)|| (consensus) or ||e(t_j)|| (formation) on the common grid,
    evaluated from the exact piecewise solution. Bounds are NaN when not available for the
    sample, with the reason in ``notes``.
    """

    index: int
    problem: str
    n_agents: int
    n_edges: int
    deltas: list[float]
    curve: np.ndarray
    initial_error: float
    final_error: float
    max_error: float
    reached_psi: bool
    t_reached: float | None
    switches: int
    sliding_intervals: int
    paper_bound: float = math.nan
    corrected_bound: float = math.nan
    worst_lower: float = math.nan
    worst_upper: float = math.nan
    lambda2: float = math.nan
    delta_deviation: float = math.nan
    sim_seconds: float = 0.0
    bound_seconds: float = 0.0
    notes: list[str] = field(default_factory=list)

    def as_json(self) -> dict[str, Any]:
        def f(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "index": self.index,
            "agents": self.n_agents,
            "edges": self.n_edges,
            "delta_i": [float(d) for d in self.deltas],
            "initial_error": f(self.initial_error),
            "final_error": f(self.final_error),
            "max_error": f(self.max_error),
            "reached_psi": bool(self.reached_psi),
            "t_reached": f(self.t_reached),
            "switches": int(self.switches),
            "sliding_intervals": int(self.sliding_intervals),
            "paper_bound": f(self.paper_bound),
            "corrected_bound": f(self.corrected_bound),
            "worst_case": {"lower": f(self.worst_lower), "upper": f(self.worst_upper)},
            "lambda2": f(self.lambda2),
            "delta_deviation": f(self.delta_deviation),
            "notes": list(self.notes),
        }


def _count(v: Any) -> int:
    if v is None:
        return 0
    if isinstance(v, (int, np.integer)):
        return int(v)
    try:
        return len(v)
    except TypeError:
        return int(v)


def build_sample(source: Any, problem: str, index: int, seed: int, design: StudyDesign) -> tuple[Any, np.ndarray, dict]:
    """The system and initial state of sample ``index``; ``source`` is "paper" or a UserSource."""
    from ..system import make_system

    if source == "paper":
        s = draw_sample(problem, index, seed=seed, design=design)
        from ..actionset import action_set
        from ..graphs import Graph

        sets = [action_set(P, exact=False, name=f"U_{i + 1}") for i, P in enumerate(s.action_points)]
        S = make_system(Graph(s.n_agents, s.edges), agent_actions=sets, distances=s.distances, x0=s.x0,
                        name=f"{problem} sample {index}")
        return S, s.x0, {"deltas": list(map(float, s.deltas)), "design_sample": s}
    if isinstance(source, UserSource):
        S = source.system
        rng = sample_rng(seed, problem, index)
        n, m = S.n_agents, S.dimension
        if problem == "consensus":
            x0 = source.base + rng.uniform(-source.scale, source.scale, size=(n, m))
        else:
            from ..system import formation_error

            d2 = np.asarray(S.distances, dtype=float) ** 2
            c1 = float(d2.min())
            g = rng.normal(size=(n, m))
            g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-300)
            r = source.scale * rng.uniform(0.0, 1.0, size=(n, 1)) ** (1.0 / m)
            p = g * r
            x0 = source.base + p
            for _ in range(60):
                if np.linalg.norm(formation_error(S, x0)) < source.start_fraction * c1:
                    break
                p = p / 2.0
                x0 = source.base + p
            else:  # pragma: no cover - base itself realises the distances, so halving ends
                raise InvalidInput(f"{S.label}: could not draw a formation start with ||e(0)|| < c_1")
        return S, x0, {"deltas": None if source.deltas is None else list(source.deltas)}
    raise InvalidInput(f"Monte Carlo source must be 'paper' or a UserSource, got {source!r}")


def _curve(result: Any, grid: np.ndarray) -> np.ndarray:
    f = getattr(result, "error_at", None)
    if f is None:
        raise InvalidInput("simulation result has no error_at(t); cannot evaluate the error on the grid")
    try:
        c = np.asarray(f(grid), dtype=float)
        if c.shape == grid.shape:
            return c
    except (TypeError, ValueError):
        pass
    return np.array([float(f(float(t))) for t in grid])


def _bounds(S: Any, problem: str, initial_error: float, out: SampleOutcome) -> None:
    t0 = time.perf_counter()
    try:
        if problem == "consensus":
            from ..bounds_consensus import consensus_bounds

            rep = consensus_bounds(S)
        else:
            from ..bounds_formation import formation_bounds

            rep = formation_bounds(S, initial_error=initial_error)
        j = rep.as_json() if hasattr(rep, "as_json") else dict(rep)
    except ImportError as exc:
        out.notes.append(f"bounds not computed: {exc}")
        return
    except NNVerifyError as exc:
        out.notes.append(f"bounds failed: {type(exc).__name__}: {exc}")
        return
    finally:
        out.bound_seconds = time.perf_counter() - t0

    def num(v: Any) -> float:
        try:
            x = float(v)
        except (TypeError, ValueError):
            return math.nan
        return x if math.isfinite(x) else math.nan

    out.paper_bound = num(j.get("paper_bound"))
    if j.get("paper_bound") is not None and not math.isfinite(out.paper_bound):
        out.notes.append("paper bound is infinite/undefined for this sample")
    out.corrected_bound = num(j.get("corrected_bound"))
    if j.get("corrected_bound") is None and j.get("corrected_reason"):
        out.notes.append(f"no corrected bound: {j['corrected_reason']}")
    wc = j.get("worst_case") or {}
    out.worst_lower = num(wc.get("lower"))
    out.worst_upper = num(wc.get("upper"))
    if wc.get("upper") is None and wc.get("reason"):
        out.notes.append(f"no worst-case upper: {wc['reason']}")
    out.lambda2 = num(j.get("lambda2"))


def run_sample(task: tuple) -> SampleOutcome:
    """Run one task ``(source, problem, index, seed, config)``; see the module docstring."""
    source, problem, index, seed, cfg = task
    from ..simulation import simulate
    from ..system import edge_vectors, formation_error

    S, x0, meta = build_sample(source, problem, index, seed, cfg.design)
    if problem == "consensus":
        e0 = float(np.linalg.norm(edge_vectors(S, x0)))
    else:
        e0 = float(np.linalg.norm(formation_error(S, x0)))
    t0 = time.perf_counter()
    kwargs: dict[str, Any] = {"problem": problem, "method": cfg.method, "t_end": cfg.t_end}
    if cfg.step is not None:
        kwargs["step"] = cfg.step
    res = simulate(S, x0, **kwargs)
    curve = _curve(res, cfg.grid)
    sim_s = time.perf_counter() - t0
    t_reached = getattr(res, "t_reached", None)
    out = SampleOutcome(
        index=int(index),
        problem=problem,
        n_agents=S.n_agents,
        n_edges=S.n_edges,
        deltas=meta["deltas"] if meta["deltas"] is not None else [math.nan] * S.n_agents,
        curve=curve,
        initial_error=e0,
        final_error=float(res.final_error),
        max_error=float(res.max_error),
        reached_psi=bool(res.reached_psi),
        t_reached=None if t_reached is None else float(t_reached),
        switches=_count(getattr(res, "switches", 0)),
        sliding_intervals=_count(getattr(res, "sliding_intervals", 0)),
        sim_seconds=sim_s,
    )
    if source == "paper" and cfg.check_delta:
        try:
            from ..voronoi import delta

            dev = 0.0
            for U, d in zip(S.action_sets, meta["deltas"]):
                dev = max(dev, abs(delta(U, exact=False, certify=False).value - d) / d)
            out.delta_deviation = dev
        except ImportError as exc:
            out.notes.append(f"delta not checked: {exc}")
    if cfg.bounds:
        _bounds(S, problem, e0, out)
    return out
