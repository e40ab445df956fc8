"""The paper's Monte Carlo study (section IV), or the same study for a user's system.

:func:`run_montecarlo` draws K samples (default 1000) with the design of
:mod:`nnverify.study.design` (N in 3..7, agents on the unit circle with a rigid triangle
strip graph, U_i = delta_i R(theta_i) {0, three unit directions of an equilateral triangle},
sum_i delta_i = 1), simulates each closed loop -- consensus x' = Phi(-(L ⊗ I)x) of
(eq:cl_nnc_x) or formation x' = Phi(-(B ⊗ I)D_z e) of (eq:cl_z_nnc) -- with the exact
event-driven method of :mod:`nnverify.loop.simulation` (float mode), evaluates the error norm
||z(t)|| or ||e(t)|| on a common time grid from the piecewise solution, and collects:

* statistics over time (:func:`error_statistics`): the 2.5-97.5 percentile band (the paper's
  blue area), the min/max envelope (red area) and the mean;
* per sample: the final error, the paper's bound (Proposition 1: delta = sum_i delta_i;
  Proposition 2: delta / c_2), the corrected (proven) bound and the certified worst case
  [lower, upper] of the error over the invariant set Psi (:mod:`nnverify.bounds.consensus`,
  :mod:`nnverify.bounds.formation`);
* counts of samples whose final error, or whose certified worst case, exceeds each bound -- the
  two views side by side: what the simulations reached, what the invariant set allows.

Sample k is seeded by ``SeedSequence(seed, spawn_key=(problem, k))``, so results are identical
for any number of worker processes.
"""

from __future__ import annotations

import time
from concurrent.futures import Executor
from typing import Any

import numpy as np

from nnverify.study.design import StudyDesign, StudySample, draw_sample
from nnverify.study.result import MonteCarloResult
from nnverify.study.result import check_int as _check_int
from nnverify.study.run import (
    DEFAULT_SAMPLES,
)
from nnverify.study.sample import SampleOutcome, build_sample
from nnverify.study.stats import ErrorStatistics, error_statistics
from nnverify.errors import InvalidInput
from nnverify.study.pool import check_executor, ordered_map
from nnverify.study.progress import progress_bar
from nnverify.study.run import cost, finish, plan
from nnverify.study.sample import run_chunk
from nnverify.study.user import user_source
from nnverify.study.parts import part_json

__all__ = [
    "DEFAULT_SAMPLES",
    "ErrorStatistics",
    "MonteCarloResult",
    "StudyDesign",
    "StudySample",
    "draw_sample",
    "error_statistics",
    "run_montecarlo",
    "run_part",
    "run_studies",
    "sample_system",
    "user_source",
]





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


def run_montecarlo(problem: str = "consensus", *, workers: int = 2, progress: bool = False,
                   executor: Executor | None = None, **kwargs: Any) -> MonteCarloResult:
    """Run the Monte Carlo study of section IV (or of a user's system) for one problem.

    Parameters
    ----------
    problem : {"consensus", "formation"}
    workers : int
        Worker processes when no ``executor`` is given (results do not depend on it); 1 runs
        in-process without starting any other process.
    progress : bool
        Progress bar on stderr (tqdm; silent when stderr is not a terminal).
    executor : concurrent.futures.Executor, optional
        Run the samples on this executor instead (a ProcessPoolExecutor, a ThreadPoolExecutor,
        a Dask client's executor...); the caller owns it. Results are the same, in the same
        order, for any executor and any number of workers.
    samples : int, keyword
        K >= 1 (the paper: 1000).
    seed : int, keyword
        Master seed; sample k uses ``SeedSequence(seed, spawn_key=(problem code, k))``.
    system : System or UserSource, keyword, optional
        A user's system: samples are random initial states of it (see :func:`user_source`).
    design : StudyDesign, keyword, optional
        Free parameters of the paper's design.
    t_end : float, keyword, optional
        Simulation horizon (default: none; every run continues until it reaches Psi).
    grid_points : int, keyword
        Points of the common time grid (it ends when 99 % of the samples have settled).
    method : {"auto", "event", "sampled"}, keyword
        "auto" and "event": event-driven (formation: with the validated ball-arithmetic replay,
        ``certified`` per sample); "sampled": batched sampled-data (h = ``step``) with
        event-driven continuation after t = 60.
    step : float, keyword, optional
        Sampling period h (default 0.01).
    validate : int, keyword, optional
        Sampled method: re-simulate this many samples event-driven and report the difference
        (default 4).
    bounds : bool, keyword
        Compute the per-sample paper / corrected / worst-case bounds (default True).
    bound_effort : {"auto", "fast", "full"}, keyword
        Worst-case engine effort per sample (default "auto": consensus "full", certified gap
        <= 1.05, formation "fast"; :data:`nnverify.study.run.DEFAULT_BOUND_EFFORT`).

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
    return run_studies([problem], workers=workers, progress=progress, executor=executor, **kwargs)[problem]


def run_studies(problems: Any = ("consensus", "formation"), *, workers: int = 2, progress: bool = False,
                executor: Executor | None = None, **kwargs: Any) -> dict[str, MonteCarloResult]:
    """Run several studies in one process pool (no idle tail between them).

    Parameters
    ----------
    problems : sequence of {"consensus", "formation"}
    workers : int
    progress : bool
    executor : concurrent.futures.Executor, optional
        As :func:`run_montecarlo`.
    **kwargs
        As :func:`run_montecarlo` (``system`` may be a mapping problem -> source).

    Returns
    -------
    dict
        problem -> MonteCarloResult, in the order given.
    """

    plans, got, seconds = _execute(problems, workers, progress, executor, kwargs)
    return {pl.problem: finish(pl, got.get((i, "val"), []), got.get((i, "run"), []), seconds)
            for i, pl in enumerate(plans)}


def run_part(problem: str = "consensus", *, samples_range: tuple[int, int], workers: int = 2,
             progress: bool = False, executor: Executor | None = None,
             **kwargs: Any) -> tuple[MonteCarloResult, dict[str, Any]]:
    """Run samples A..B-1 of a study (``samples_range=(A, B)``) for a job of a split study.

    Returns the part's own result (statistics over its samples only) and its part file
    (:func:`nnverify.study.parts.part_json`); :func:`nnverify.study.parts.merge_parts` of the
    parts covering 0..K-1 equals the unsplit study field by field. Arguments as
    :func:`run_montecarlo`; sample k has the seed it has in the whole study.
    """
    plans, got, seconds = _execute([problem], workers, progress, executor,
                                   dict(kwargs, samples_range=samples_range))
    pl = plans[0]
    exact = got.get((0, "val"), [])
    res = finish(pl, exact, got.get((0, "run"), []), seconds)
    return res, part_json(res, pl, exact)


def _execute(problems: Any, workers: int, progress: bool, executor: Executor | None,
             kwargs: dict[str, Any]) -> tuple[list[Any], dict[tuple[int, str], list[SampleOutcome]], float]:
    """Plan the studies, run all their tasks on one executor; outcomes keyed (study, kind)."""
    check_executor(executor)
    probs = list(problems)
    if not probs or len(set(probs)) != len(probs):
        raise InvalidInput(f"run_studies: problems must be distinct and non-empty, got {problems!r}")
    systems = kwargs.pop("system", None)
    plans = []
    for p in probs:
        sysp = systems.get(p) if isinstance(systems, dict) else systems
        plans.append(plan(p, workers=workers, system=sysp, **kwargs))
    got, seconds = execute_plans(plans, workers=workers, progress=progress, executor=executor,
                                 label="montecarlo " + "+".join(probs))
    return plans, got, seconds


def execute_plans(plans: list[Any], *, workers: int = 2, progress: bool = False, executor: Executor | None = None,
                  label: str = "montecarlo") -> tuple[dict[tuple[int, str], list[SampleOutcome]], float]:
    """Run the tasks of planned studies on one executor, longest first; outcomes keyed (study, kind).

    ``plans`` come from :func:`nnverify.study.run.plan`; assemble study i with
    ``finish(plans[i], got.get((i, "val"), []), got.get((i, "run"), []), seconds)``.
    """
    check_executor(executor)
    keyed = [(i, "val", t) for i, pl in enumerate(plans) for t in pl.val_tasks] + \
            [(i, "run", t) for i, pl in enumerate(plans) for t in pl.tasks]
    order = sorted(range(len(keyed)), key=lambda q: -cost(keyed[q][2]))  # longest first
    total = sum(len(t[2]) for pl in plans for t in pl.tasks)
    t0 = time.perf_counter()
    with progress_bar(total, label, enabled=progress) as bar:
        parts = ordered_map(run_chunk, [keyed[q][2] for q in order], workers=workers, executor=executor, progress=bar,
                            weights=[0 if keyed[q][1] == "val" else len(keyed[q][2][2]) for q in order])
    seconds = time.perf_counter() - t0
    got: dict[tuple[int, str], list[SampleOutcome]] = {}
    for q, part in zip(order, parts):
        i, kind, _ = keyed[q]
        got.setdefault((i, kind), []).extend(part)
    return got, seconds
