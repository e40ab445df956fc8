"""Planning and assembling Monte Carlo studies: arguments, fixed task chunks, grid, result (private).

:func:`nnverify.study.montecarlo.run_studies` validates each study with :func:`plan`, runs all tasks
in one process pool and assembles each study with :func:`finish`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from nnverify.errors import InvalidInput
from nnverify.study.design import PROBLEM_CODES, StudyDesign, draw_sample
from nnverify.study.result import MonteCarloResult, check_int as _check_int, counts as _counts
from nnverify.study.sample import SampleConfig, SampleOutcome, UserSource
from nnverify.study.stats import error_statistics
from nnverify.loop.system import System
from nnverify.study.sample import curve_on_grid
from nnverify.study.user import user_source

__all__ = ["DEFAULT_BOUND_EFFORT", "Plan", "cost", "finish", "plan"]

#: K of section IV.
DEFAULT_SAMPLES = 1000
#: Sampled batches run up to this time; samples still moving continue event-driven.
SAMPLED_UNTIL = 60.0
#: Default sampling period h of the sampled method.
DEFAULT_STEP = 0.01
#: The common grid ends when this fraction of the samples has settled (reached Psi or stopped).
GRID_SETTLED_FRACTION = 0.99
#: Default number of points of the common time grid.
DEFAULT_GRID_POINTS = 241
#: Worst-case engine effort per problem when ``bound_effort="auto"``: consensus runs the full
#: (certified gap <= 1.05) engine, mode "tight" of :func:`nnverify.bounds.worst_case.psi_worst_case`;
#: formation keeps its fast engine.
DEFAULT_BOUND_EFFORT = {"consensus": "full", "formation": "fast"}


def _tasks(source: Any, problem: str, K: int, seed: int, cfg: SampleConfig, design: StudyDesign,
           indices: list[int] | None = None) -> list[tuple]:
    """Fixed chunks (independent of the worker count, so results are too).

    Event-driven: consecutive indices, 8 per chunk. Sampled: grouped by number of agents (one
    batch shape), 100 per chunk, chunks ordered by their first index.
    """
    idx = list(range(K)) if indices is None else list(indices)
    if cfg.method == "event":
        return [(source, problem, tuple(idx[i : i + 8]), seed, cfg) for i in range(0, len(idx), 8)]
    groups: dict[int, list[int]] = {}
    for k in idx:
        n = draw_sample(problem, k, seed=seed, design=design).n_agents if source == "paper" else 0
        groups.setdefault(n, []).append(k)
    chunks = [tuple(g[i : i + 100]) for g in groups.values() for i in range(0, len(g), 100)]
    chunks.sort(key=lambda c: c[0])
    return [(source, problem, c, seed, cfg) for c in chunks]


def _settle_time(o: SampleOutcome) -> float:
    return o.t_reached if o.t_reached is not None else float(o.knots_t[-1])


def _grid_end(outcomes: list[SampleOutcome], quantile: float = GRID_SETTLED_FRACTION) -> float:
    """Smallest 'round' time (2 significant digits) by which ``quantile`` of the samples settled.

    A few samples with a tiny delta_i move very slowly (speed delta_i) and settle late; the grid
    stops when 99 % have settled, and the study reports how many were still moving then (their
    final errors are the true end values all the same).
    """
    ts = np.array([_settle_time(o) for o in outcomes])
    t = float(np.quantile(ts, quantile, method="higher"))
    t = max(t, 1e-3)  # shortest horizon of a study, in time units (not a tolerance)
    e = 10.0 ** (math.floor(math.log10(t)) - 1)
    return float(math.ceil(t * 1.0001 / e) * e)


def plan(
    problem: str = "consensus",
    *,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    workers: int = 2,
    system: Any = None,
    design: StudyDesign | None = None,
    t_end: float | None = None,
    grid_points: int = DEFAULT_GRID_POINTS,
    method: str = "auto",
    step: float | None = None,
    validate: int | None = None,
    bounds: bool = True,
    bound_effort: str = "auto",
    samples_range: tuple[int, int] | None = None,
    worst_case: bool = True,
) -> "Plan":
    """Validate the arguments of one study and cut it into tasks (see :func:`run_montecarlo`).

    Parameters
    ----------
    problem : {"consensus", "formation"}
    samples : int
        K >= 1 (the paper: 1000).
    seed : int
        Master seed; sample k uses ``SeedSequence(seed, spawn_key=(problem code, k))``.
    workers : int
        Worker processes (results do not depend on it).
    system : System or UserSource, optional
        A user's system: samples are random initial states of it (see :func:`user_source`).
    design : StudyDesign, optional
        Free parameters of the paper's design.
    t_end : float, optional
        Simulation horizon (default: none, every run continues until it reaches Psi; the
        event-driven simulator's Zeno guard ``max_events`` stops pathological runs). The common grid runs from 0 to the first round time after every sample
        settled (or ``t_end``).
    grid_points : int
        n, points of the common grid.
    method : {"auto", "event", "sampled"}
        "event": the event-driven simulator (float mode; formation runs are re-derived in ball
        arithmetic, validated interval Taylor models of the sliding arcs and certified events,
        and count as certified only when every arc and event is enclosed); "sampled": zero-order
        hold with period ``step`` (default :data:`DEFAULT_STEP`), batched per number of agents;
        "auto" (the default): event for both problems.
    step : float, optional
        Sampling period h of the sampled method.
    validate : int, optional
        With the sampled method: re-simulate this many samples (the first indices) with the
        event-driven method and report the differences (default 4; 0 disables).
    bounds : bool
        Compute the per-sample bounds (paper, corrected, worst case).
    bound_effort : {"auto", "fast", "full"}
        Worst-case engine effort per sample: "auto" is :data:`DEFAULT_BOUND_EFFORT` of the problem;
        consensus "full" certifies upper/lower <= 1.05 (mode "tight"), "fast" only the spectral bound.
    samples_range : (int, int), optional
        (A, B): run only samples A..B-1 of the K-sample study, with their usual seeds (a part of
        a study split over jobs; :mod:`nnverify.study.parts` merges the parts).
    worst_case : bool
        Consensus: False skips the worst-case engine (paper and corrected bounds only).

    Returns
    -------
    _Plan

    Raises
    ------
    InvalidInput
        Unknown problem or method, non-positive samples/workers/horizon/step, a negative seed.
    """

    if problem not in PROBLEM_CODES:
        raise InvalidInput(f"problem must be one of {sorted(PROBLEM_CODES)}, got {problem!r}")
    K = _check_int(samples, "samples", 1)
    seed = _check_int(seed, "seed", 0)
    workers = _check_int(workers, "workers", 1)
    npts = _check_int(grid_points, "grid_points", 2)
    if method not in ("auto", "event", "sampled"):
        raise InvalidInput(f"method must be 'auto', 'event' or 'sampled', got {method!r}")
    if method == "auto":  # formation: event-driven with the validated (ball-arithmetic) replay
        method = "event"
    if step is None:
        step = DEFAULT_STEP
    step = _positive_float(step, "step")
    if bound_effort not in ("auto", "fast", "full"):
        raise InvalidInput(f"bound_effort must be 'auto', 'fast' or 'full', got {bound_effort!r}")
    if bound_effort == "auto":
        bound_effort = DEFAULT_BOUND_EFFORT[problem]
    n_val = 4 if validate is None else _check_int(validate, "validate", 0)
    # without t_end, runs end in Psi (max_events guards Zeno in the event-driven simulator)
    T = math.inf if t_end is None else _positive_float(t_end, "t_end")
    design = StudyDesign() if design is None else design
    if not isinstance(design, StudyDesign):
        raise InvalidInput(f"design must be a StudyDesign, got {type(design).__name__}")
    source, label = _source(system, problem, seed)
    cfg = SampleConfig(t_end=T, method=method, step=float(step), bounds=bool(bounds), design=design,
                       bound_effort=bound_effort, worst_case=bool(worst_case))
    lo, hi = check_range(samples_range, K)
    tasks = _tasks(source, problem, K, seed, cfg, design, indices=list(range(lo, hi)))
    val_tasks: list[tuple] = []
    val_idx = [k for k in range(min(n_val, K)) if lo <= k < hi]
    if method == "sampled" and val_idx:
        vcfg = SampleConfig(t_end=math.inf if t_end is None else T, method="event", bounds=False, design=design,
                            delta_check_samples=0)
        val_tasks = _tasks(source, problem, K, seed, vcfg, design, indices=val_idx)
    return Plan(problem=problem, K=K, seed=seed, workers=workers, npts=npts, T=T, step=float(step),
                method=method, source=source, label=label, design=design, tasks=tasks, val_tasks=val_tasks,
                samples_range=None if samples_range is None else (lo, hi))


def check_range(samples_range: Any, K: int) -> tuple[int, int]:
    """(A, B) with 0 <= A < B <= K (the whole study when ``samples_range`` is None)."""
    if samples_range is None:
        return 0, K
    try:
        lo, hi = samples_range
    except (TypeError, ValueError):
        raise InvalidInput(f"samples_range must be a pair (A, B), got {samples_range!r}") from None
    lo = _check_int(lo, "samples_range start", 0)
    hi = _check_int(hi, "samples_range end", 1)
    if not lo < hi <= K:
        raise InvalidInput(f"samples_range {lo}:{hi} must satisfy 0 <= A < B <= samples = {K}")
    return lo, hi


def _positive_float(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise InvalidInput(f"{name} must be finite and > 0, got {value!r}")
    return float(value)


def _source(system: Any, problem: str, seed: int) -> tuple[Any, str]:
    """(what the samples are drawn from, its label): the paper's design or a user's system."""
    if system is None:
        return "paper", "paper"
    if isinstance(system, UserSource):
        return system, system.system.label
    if isinstance(system, System):
        return user_source(system, problem, seed=seed), system.label
    raise InvalidInput(f"system must be an nnverify System or UserSource, got {type(system).__name__}")


@dataclass
class Plan:
    problem: str
    K: int
    seed: int
    workers: int
    npts: int
    T: float
    step: float
    method: str
    source: Any
    label: str
    design: StudyDesign
    tasks: list[tuple]
    val_tasks: list[tuple]
    samples_range: tuple[int, int] | None = None
    #: the study's design as JSON when it is rebuilt from parts (else taken from design/source)
    design_json: dict | None = None


def finish(plan: Plan, exact: list[SampleOutcome], outcomes: list[SampleOutcome], seconds: float) -> MonteCarloResult:

    outcomes = sorted(outcomes, key=lambda o: o.index)
    T, step = plan.T, plan.step
    grid = np.linspace(0.0, min(_grid_end(outcomes), T), plan.npts)
    moving = sum(1 for o in outcomes if _settle_time(o) > grid[-1])
    curves = np.vstack([curve_on_grid(o, grid) for o in outcomes])
    stats = error_statistics(grid, curves)
    notes = sorted({n for o in outcomes for n in o.notes})
    validation = None
    by_index = {o.index: k for k, o in enumerate(outcomes)}
    if exact:
        rows = []
        for e in sorted(exact, key=lambda o: o.index):
            o = outcomes[by_index[e.index]]
            rows.append({
                "index": e.index, "agents": e.n_agents, "final_event": e.final_error, "final_sampled": o.final_error,
                "final_abs_diff": abs(e.final_error - o.final_error),
                "curve_max_abs_diff": float(np.max(np.abs(curve_on_grid(e, grid) - curves[by_index[e.index]]))),
                "event_seconds": e.sim_seconds, "event_certified": e.certified,
            })
        validation = {"samples": rows, "max_final_abs_diff": max(r["final_abs_diff"] for r in rows),
                      "max_curve_abs_diff": max(r["curve_max_abs_diff"] for r in rows), "step": float(step)}
    source = plan.source
    design_json = plan.design_json if plan.design_json is not None else plan.design.as_json() if source == "paper" else {
        "initial_states": "random around base state", "base": source.base.tolist(), "scale": source.scale}
    if plan.method == "event" and plan.problem == "formation":
        cert = sum(1 for o in outcomes if o.certified)
        meth = ("event-driven, validated (float event loop, sliding arcs by DP5(4); every run re-derived in "
                "128-bit ball arithmetic: interval Taylor models of the arcs, event times isolated by interval "
                f"Newton; {cert} of {len(outcomes)} runs certified); error curves from the float run's knots, "
                "affine between knots")
    elif plan.method == "event":
        meth = ("exact event-driven (float mode); error curves evaluated exactly on the grid from the "
                "piecewise-affine solution")
    else:
        meth = (f"sampled-data (zero-order hold, h = {step:g}), batched per number of agents, up to "
                f"t = {SAMPLED_UNTIL:g}, then event-driven for samples still moving; error curves interpolated "
                "linearly between samples")
    res = MonteCarloResult(
        problem=plan.problem, seed=plan.seed, samples=len(outcomes), source=plan.label, times=grid, curves=curves,
        statistics=stats, outcomes=outcomes, counts=_counts(outcomes), design=design_json, method=meth,
        workers=plan.workers, seconds=seconds, notes=notes,
    )
    res.validation = validation
    res.samples_range = plan.samples_range
    res.horizon = T
    res.counts["settled_after_grid_end"] = moving
    res.counts["latest_settle_time"] = max(_settle_time(o) for o in outcomes)
    return res


def cost(task: tuple) -> float:
    """Relative cost of a task, to start the longest first (never changes a result)."""
    cfg = task[4]
    n = len(task[2]) * (task[0].system.n_agents ** 2 if isinstance(task[0], UserSource) else 1)
    if not cfg.bounds:  # validation runs: event-driven formation is the slowest per sample
        return 20.0 * n
    return (3.0 if task[1] == "formation" else 1.0) * n


