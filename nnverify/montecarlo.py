"""The paper's Monte Carlo study (section IV), or the same study for a user's system.

:func:`run_montecarlo` draws K samples (default 1000) with the design of
:mod:`nnverify._internal.mc_design` (N in 3..7, agents on the unit circle with a rigid triangle
strip graph, U_i = delta_i R(theta_i) {0, three unit directions of an equilateral triangle},
sum_i delta_i = 1), simulates each closed loop -- consensus x' = Phi(-(L ⊗ I)x) of
(eq:cl_nnc_x) or formation x' = Phi(-(B ⊗ I)D_z e) of (eq:cl_z_nnc) -- with the exact
event-driven method of :mod:`nnverify.simulation` (float mode), evaluates the error norm
||z(t)|| or ||e(t)|| on a common time grid from the piecewise solution, and collects:

* statistics over time (:func:`error_statistics`): the 2.5-97.5 percentile band (the paper's
  blue area), the min/max envelope (red area) and the mean;
* per sample: the final error, the paper's bound (Proposition 1: delta = sum_i delta_i;
  Proposition 2: delta / c_2), the corrected (proven) bound and the certified worst case
  [lower, upper] of the error over the invariant set Psi (:mod:`nnverify.bounds_consensus`,
  :mod:`nnverify.bounds_formation`);
* counts of samples whose final error, or whose certified worst case, exceeds each bound -- the
  two views side by side: what the simulations reached, what the invariant set allows.

Sample k is seeded by ``SeedSequence(seed, spawn_key=(problem, k))``, so results are identical
for any number of worker processes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import __version__
from ._internal.mc_design import PROBLEM_CODES, StudyDesign, StudySample, draw_sample
from ._internal.mc_sample import SampleConfig, SampleOutcome, UserSource, build_sample
from ._internal.mc_stats import ErrorStatistics, error_statistics, exceedance_counts
from .errors import InvalidInput

__all__ = [
    "DEFAULT_SAMPLES",
    "ErrorStatistics",
    "MonteCarloResult",
    "StudyDesign",
    "StudySample",
    "draw_sample",
    "error_statistics",
    "run_montecarlo",
    "run_studies",
    "sample_system",
    "user_source",
]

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


@dataclass
class MonteCarloResult:
    """Outcome of one Monte Carlo study (one problem).

    Attributes
    ----------
    problem : {"consensus", "formation"}
    seed : int
        Master seed.
    samples : int
        K.
    source : str
        "paper" (section IV design) or the user's system file/name.
    times : numpy.ndarray
        The common grid, shape (n,).
    curves : numpy.ndarray
        Error norms on the grid, shape (K, n): ||z(t)|| (consensus) or ||e(t)|| (formation).
    statistics : ErrorStatistics
        Band, envelope and mean of ``curves``.
    outcomes : list of SampleOutcome
        Per-sample numbers, in sample order.
    counts : dict
        Exceedance counts (see :func:`_counts`).
    design : dict
        The design parameters (JSON).
    method : str
        How trajectories were computed.
    workers : int
    seconds : float
        Wall time of the study.
    version : str
    """

    problem: str
    seed: int
    samples: int
    source: str
    times: np.ndarray
    curves: np.ndarray
    statistics: ErrorStatistics
    outcomes: list[SampleOutcome]
    counts: dict[str, Any]
    design: dict[str, Any]
    method: str
    workers: int
    seconds: float
    version: str = __version__
    notes: list[str] = field(default_factory=list)
    validation: dict[str, Any] | None = None
    horizon: float = math.nan

    def column(self, name: str) -> np.ndarray:
        """Per-sample values of an outcome field (``"final_error"``, ``"paper_bound"``, ...)."""
        if not self.outcomes or not hasattr(self.outcomes[0], name):
            raise InvalidInput(f"MonteCarloResult.column: unknown field {name!r}")
        return np.array([np.nan if getattr(o, name) is None else getattr(o, name) for o in self.outcomes],
                        dtype=float)

    @property
    def error_symbol(self) -> str:
        return "||z||" if self.problem == "consensus" else "||e||"

    def as_json(self, *, curves: bool = False, per_sample: bool = True) -> dict[str, Any]:
        """JSON object: seed, samples, version, statistics, counts, per-sample numbers."""
        out: dict[str, Any] = {
            "problem": self.problem,
            "seed": self.seed,
            "samples": self.samples,
            "version": self.version,
            "source": self.source,
            "method": self.method,
            "workers": self.workers,
            "seconds": self.seconds,
            "design": self.design,
            "error": self.error_symbol,
            "counts": self.counts,
            "statistics": self.statistics.as_json(),
            "notes": self.notes,
            "horizon": self.horizon if math.isfinite(self.horizon) else None,
            "validation": self.validation,
        }
        if per_sample:
            out["per_sample"] = [o.as_json() for o in self.outcomes]
        if curves:
            out["curves"] = self.curves.tolist()
        return out


def _check_int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < minimum:
        raise InvalidInput(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _counts(outcomes: list[SampleOutcome]) -> dict[str, Any]:
    """Exceedance counts of the two views (reached by simulation / allowed by Psi)."""

    def col(name: str) -> np.ndarray:
        return np.array([getattr(o, name) for o in outcomes], dtype=float)

    final, paper, corr = col("final_error"), col("paper_bound"), col("corrected_bound")
    undefined = int(np.sum(np.isposinf(paper)))
    paper = np.where(np.isposinf(paper), np.nan, paper)
    lo, hi = col("worst_lower"), col("worst_upper")
    return {
        "samples": len(outcomes),
        "reached_psi": int(sum(o.reached_psi for o in outcomes)),
        "bounds_failed": int(sum(any(n.startswith("bounds failed") for n in o.notes) for o in outcomes)),
        "with_paper_bound": int(np.isfinite(paper).sum()),
        "paper_bound_undefined": undefined,
        "with_corrected_bound": int(np.isfinite(corr).sum()),
        "with_worst_case_lower": int(np.isfinite(lo).sum()),
        "with_worst_case_upper": int(np.isfinite(hi).sum()),
        "final_exceeds_paper": exceedance_counts(final, paper),
        "final_exceeds_corrected": exceedance_counts(final, corr),
        "final_exceeds_worst_upper": exceedance_counts(final, hi),
        "final_exceeds_worst_lower": exceedance_counts(final, lo),
        "worst_lower_exceeds_paper": exceedance_counts(lo, paper),
        "worst_upper_exceeds_paper": exceedance_counts(hi, paper),
        "worst_lower_exceeds_corrected": exceedance_counts(lo, corr),
        "max_final_error": float(np.nanmax(final)) if final.size else None,
        "max_final_over_paper": _max_ratio(final, paper),
        "max_worst_lower_over_paper": _max_ratio(lo, paper),
        "max_final_over_worst_upper": _max_ratio(final, hi),
        "median_final_over_worst_lower": _median_ratio(final, lo),
    }


def _median_ratio(a: np.ndarray, b: np.ndarray) -> float | None:
    ok = np.isfinite(a) & np.isfinite(b) & (b > 1e-12)
    return float(np.median(a[ok] / b[ok])) if np.any(ok) else None


def _max_ratio(a: np.ndarray, b: np.ndarray) -> float | None:
    ok = np.isfinite(a) & np.isfinite(b) & (b > 0)
    return float(np.max(a[ok] / b[ok])) if np.any(ok) else None


def user_source(system: Any, problem: str, *, seed: int = 0, scale: float | None = None) -> UserSource:
    """Random-initial-state source for a user's :class:`~nnverify.system.System`.

    Consensus samples start at the file's ``x0`` (or 0) plus a uniform perturbation in
    [-a, a]^(N m), a = ``scale`` (default: 1, or the spread of ``x0``). Formation samples start
    near a realisation of the desired distances (the file's ``x0`` if ||e(x0)|| < c_1/2, else a
    least-squares realisation found from a seeded random start), perturbed per agent and halved
    until ||e(0)|| < 0.9 c_1, the region where Proposition 2 claims to apply.

    Raises
    ------
    InvalidInput
        Formation without distances, distances that cannot be realised, a bad scale.
    """
    from .system import System, formation_error
    from .voronoi import delta

    if not isinstance(system, System):
        raise InvalidInput(f"user_source: expected an nnverify System, got {type(system).__name__}")
    if problem not in PROBLEM_CODES:
        raise InvalidInput(f"problem must be one of {sorted(PROBLEM_CODES)}, got {problem!r}")
    def delta_or_nan(U: Any) -> float:
        try:
            return float(delta(U, exact=False, certify=False).value)
        except InvalidInput:  # (A1) fails: the cell is unbounded; the study still simulates
            return math.nan

    deltas = tuple(delta_or_nan(U) for U in system.action_sets)
    n, m = system.n_agents, system.dimension
    x_file = None if system.x0 is None else np.asarray(system.x0, dtype=float)
    if problem == "consensus":
        base = np.zeros((n, m)) if x_file is None else x_file
        if scale is None:
            spread = 0.0 if x_file is None else float(np.ptp(x_file))
            scale = max(1.0, 0.25 * spread)
    else:
        if system.distances is None:
            raise InvalidInput(f"{system.label}: a formation study needs 'distances' in the system file")
        d2 = np.asarray(system.distances, dtype=float) ** 2
        c1 = float(d2.min())
        if x_file is not None and np.linalg.norm(formation_error(system, x_file)) < 0.5 * c1:
            base = x_file
        else:
            base = _realise(system, seed)
        if scale is None:
            scale = 0.25 * float(np.sqrt(c1))
    if not (math.isfinite(scale) and scale > 0):
        raise InvalidInput(f"user_source: scale must be finite and > 0, got {scale!r}")
    return UserSource(system=system, base=np.asarray(base, dtype=float), scale=float(scale), deltas=deltas)


def _realise(system: Any, seed: int) -> np.ndarray:
    """x with e(x) ~ 0 by least squares from seeded random starts (formation, no usable x0)."""
    from scipy.optimize import least_squares

    from .system import formation_error

    n, m = system.n_agents, system.dimension
    d = np.asarray(system.distances, dtype=float)
    c1 = float(np.min(d**2))
    rng = np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(99,)))
    best = None
    for _ in range(20):
        x = rng.normal(scale=float(d.mean()), size=n * m)
        sol = least_squares(lambda v: formation_error(system, v.reshape(n, m)), x, xtol=1e-14, ftol=1e-14,
                            gtol=1e-14)
        err = float(np.linalg.norm(sol.fun))
        if best is None or err < best[0]:
            best = (err, sol.x.reshape(n, m))
        if err < 1e-9 * max(1.0, c1):
            break
    assert best is not None
    if best[0] >= 0.5 * c1:
        raise InvalidInput(
            f"{system.label}: the desired distances could not be realised in R^{m} "
            f"(best ||e|| = {best[0]:.3g} >= c_1/2 = {0.5 * c1:.3g}); give an x0 near the desired shape"
        )
    return best[1] - best[1].mean(axis=0)


def sample_system(problem: str, index: int, *, seed: int = 0, system: Any = None,
                  design: StudyDesign | None = None) -> tuple[Any, np.ndarray]:
    """The system and initial state of sample ``index`` of a study (to plot or re-run it).

    ``system`` is None for the paper's design, else a :class:`UserSource` from
    :func:`user_source`.
    """
    _check_int(index, "index", 0)
    _check_int(seed, "seed", 0)
    S, x0, _ = build_sample("paper" if system is None else system, problem, index, seed, design or StudyDesign())
    return S, x0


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
    t = max(t, 1e-3)
    e = 10.0 ** (math.floor(math.log10(t)) - 1)
    return float(math.ceil(t * 1.0001 / e) * e)


def run_montecarlo(problem: str = "consensus", *, workers: int = 2, progress: bool = False,
                   **kwargs: Any) -> MonteCarloResult:
    """Run the Monte Carlo study of section IV (or of a user's system) for one problem.

    Keyword arguments are those of :func:`_plan` (documented there): ``samples``, ``seed``,
    ``system``, ``design``, ``t_end``, ``grid_points``, ``method``, ``step``, ``validate``,
    ``bounds``, ``bound_effort``.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    InvalidInput
        Unknown problem or method, non-positive samples/workers/horizon/step, a negative seed.

    Examples
    --------
    >>> r = run_montecarlo("consensus", samples=2, workers=1, bounds=False)
    >>> r.samples, r.curves.shape[0], r.counts["reached_psi"]
    (2, 2, 2)
    """
    return run_studies([problem], workers=workers, progress=progress, **kwargs)[problem]


def _plan(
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
    bound_effort: str = "fast",
) -> "_Plan":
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
        "event": the exact event-driven simulator (float mode); "sampled": zero-order hold with
        period ``step`` (default :data:`DEFAULT_STEP`), batched per number of agents; "auto":
        event for consensus, sampled for formation (the event-driven formation simulator
        integrates sliding arcs numerically and is too slow for 1000 samples).
    step : float, optional
        Sampling period h of the sampled method.
    validate : int, optional
        With the sampled method: re-simulate this many samples (the first indices) with the
        event-driven method and report the differences (default 4; 0 disables).
    bounds : bool
        Compute the per-sample bounds (paper, corrected, worst case).
    bound_effort : {"fast", "full"}
        Worst-case engine effort per sample ("fast" is meant for Monte Carlo).

    Returns
    -------
    _Plan

    Raises
    ------
    InvalidInput
        Unknown problem or method, non-positive samples/workers/horizon/step, a negative seed.
    """
    from .system import System

    if problem not in PROBLEM_CODES:
        raise InvalidInput(f"problem must be one of {sorted(PROBLEM_CODES)}, got {problem!r}")
    K = _check_int(samples, "samples", 1)
    seed = _check_int(seed, "seed", 0)
    workers = _check_int(workers, "workers", 1)
    npts = _check_int(grid_points, "grid_points", 2)
    if method not in ("auto", "event", "sampled"):
        raise InvalidInput(f"method must be 'auto', 'event' or 'sampled', got {method!r}")
    if method == "auto":
        method = "event" if problem == "consensus" else "sampled"
    if step is None:
        step = DEFAULT_STEP
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not (math.isfinite(step) and step > 0):
        raise InvalidInput(f"step must be finite and > 0, got {step!r}")
    if bound_effort not in ("fast", "full"):
        raise InvalidInput(f"bound_effort must be 'fast' or 'full', got {bound_effort!r}")
    n_val = 4 if validate is None else _check_int(validate, "validate", 0)
    if t_end is None:  # runs end in Psi (max_events guards Zeno in the event-driven simulator)
        T = math.inf
    else:
        T = t_end
        if isinstance(T, bool) or not isinstance(T, (int, float)) or not (math.isfinite(T) and T > 0):
            raise InvalidInput(f"t_end must be finite and > 0, got {t_end!r}")
    T = float(T)
    design = StudyDesign() if design is None else design
    if not isinstance(design, StudyDesign):
        raise InvalidInput(f"design must be a StudyDesign, got {type(design).__name__}")
    if system is None:
        source: Any = "paper"
        label = "paper"
    elif isinstance(system, UserSource):
        source, label = system, system.system.label
    elif isinstance(system, System):
        source = user_source(system, problem, seed=seed)
        label = system.label
    else:
        raise InvalidInput(f"system must be an nnverify System or UserSource, got {type(system).__name__}")
    cfg = SampleConfig(t_end=T, method=method, step=float(step), bounds=bool(bounds), design=design,
                       bound_effort=bound_effort)
    tasks = _tasks(source, problem, K, seed, cfg, design)
    val_tasks: list[tuple] = []
    if method == "sampled" and n_val:
        vcfg = SampleConfig(t_end=math.inf if t_end is None else T, method="event", bounds=False, design=design,
                            delta_check_samples=0)
        val_tasks = _tasks(source, problem, min(n_val, K), seed, vcfg, design)
    return _Plan(problem=problem, K=K, seed=seed, workers=workers, npts=npts, T=T, step=float(step),
                 method=method, source=source, label=label, design=design, tasks=tasks, val_tasks=val_tasks)


@dataclass
class _Plan:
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


def _finish(plan: _Plan, exact: list[SampleOutcome], outcomes: list[SampleOutcome], seconds: float) -> MonteCarloResult:
    from ._internal.mc_sample import curve_on_grid

    outcomes = sorted(outcomes, key=lambda o: o.index)
    T, step = plan.T, plan.step
    grid = np.linspace(0.0, min(_grid_end(outcomes), T), plan.npts)
    moving = sum(1 for o in outcomes if _settle_time(o) > grid[-1])
    curves = np.vstack([curve_on_grid(o, grid) for o in outcomes])
    stats = error_statistics(grid, curves)
    notes = sorted({n for o in outcomes for n in o.notes})
    validation = None
    if exact:
        rows = []
        for e in exact:
            o = outcomes[e.index]
            rows.append({
                "index": e.index, "agents": e.n_agents, "final_event": e.final_error, "final_sampled": o.final_error,
                "final_abs_diff": abs(e.final_error - o.final_error),
                "curve_max_abs_diff": float(np.max(np.abs(curve_on_grid(e, grid) - curves[e.index]))),
                "event_seconds": e.sim_seconds, "event_certified": e.certified,
            })
        validation = {"samples": rows, "max_final_abs_diff": max(r["final_abs_diff"] for r in rows),
                      "max_curve_abs_diff": max(r["curve_max_abs_diff"] for r in rows), "step": float(step)}
    source = plan.source
    design_json = plan.design.as_json() if source == "paper" else {
        "initial_states": "random around base state", "base": source.base.tolist(), "scale": source.scale}
    if plan.method == "event":
        meth = ("exact event-driven (float mode); error curves evaluated exactly on the grid from the "
                "piecewise-affine solution")
    else:
        meth = (f"sampled-data (zero-order hold, h = {step:g}), batched per number of agents, up to "
                f"t = {SAMPLED_UNTIL:g}, then event-driven for samples still moving; error curves interpolated "
                "linearly between samples")
    res = MonteCarloResult(
        problem=plan.problem, seed=plan.seed, samples=plan.K, source=plan.label, times=grid, curves=curves,
        statistics=stats, outcomes=outcomes, counts=_counts(outcomes), design=design_json, method=meth,
        workers=plan.workers, seconds=seconds, notes=notes,
    )
    res.validation = validation
    res.horizon = T
    res.counts["settled_after_grid_end"] = moving
    res.counts["latest_settle_time"] = max(_settle_time(o) for o in outcomes)
    return res


def _cost(task: tuple) -> float:
    cfg = task[4]
    n = len(task[2])
    if not cfg.bounds:  # validation runs: event-driven formation is the slowest per sample
        return 20.0 * n
    return (3.0 if task[1] == "formation" else 1.0) * n


def run_studies(problems: Any = ("consensus", "formation"), *, workers: int = 2, progress: bool = False,
                **kwargs: Any) -> dict[str, MonteCarloResult]:
    """Run several studies in one process pool (no idle tail between them).

    Parameters
    ----------
    problems : sequence of {"consensus", "formation"}
    workers : int
    progress : bool
    **kwargs
        As :func:`run_montecarlo` (``system`` may be a mapping problem -> source).

    Returns
    -------
    dict
        problem -> MonteCarloResult, in the order given.
    """
    from ._internal.mc_pool import ordered_map
    from ._internal.mc_progress import Progress
    from ._internal.mc_sample import run_chunk

    probs = list(problems)
    if not probs or len(set(probs)) != len(probs):
        raise InvalidInput(f"run_studies: problems must be distinct and non-empty, got {problems!r}")
    systems = kwargs.pop("system", None)
    plans = []
    for p in probs:
        sysp = systems.get(p) if isinstance(systems, dict) else systems
        plans.append(_plan(p, workers=workers, system=sysp, **kwargs))
    keyed = [(i, "val", t) for i, pl in enumerate(plans) for t in pl.val_tasks] + \
            [(i, "run", t) for i, pl in enumerate(plans) for t in pl.tasks]
    order = sorted(range(len(keyed)), key=lambda q: -_cost(keyed[q][2]))  # longest first
    total = sum(pl.K for pl in plans)
    t0 = time.perf_counter()
    label = "montecarlo " + "+".join(probs)
    with Progress(total, label, enabled=progress) as bar:
        parts = ordered_map(run_chunk, [keyed[q][2] for q in order], workers=workers, progress=bar,
                            weights=[0 if keyed[q][1] == "val" else len(keyed[q][2][2]) for q in order])
    seconds = time.perf_counter() - t0
    got: dict[tuple[int, str], list[SampleOutcome]] = {}
    for q, part in zip(order, parts):
        i, kind, _ = keyed[q]
        got.setdefault((i, kind), []).extend(part)
    return {pl.problem: _finish(pl, got.get((i, "val"), []), got.get((i, "run"), []), seconds)
            for i, pl in enumerate(plans)}
