"""Markdown + PDF reports: the reproduction of the paper's section IV, or the same for a system.

:func:`write_report` with no system reproduces the paper into ``reports/paper/``: ``report.md``
with the figures as PNG files beside it, and ``report.pdf``, one self-contained file with the
same content (figures embedded, tables typeset), plus ``data.json`` with every number the report
prints (per-sample values, statistics, counts, audit verdicts). Sections: setup; (A1) and delta of the action
sets; the bounds; simulation against bounds (the paper's Figures 1-4 and the per-sample view of
what simulations reached versus what the invariant set Psi allows); the audit's verdicts
(:func:`nnverify.audit.run_audit` with ``quick=True``); how to reproduce. A report for a user's
system (``system=``) has the same structure.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import time
from concurrent.futures import Executor
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import nnverify.study.montecarlo as mc
from nnverify import __version__
from nnverify.design import improvement_facts
from nnverify.errors import InvalidInput
from nnverify.loop.system import System, load_system
from nnverify.numbers.jsonable import jsonable
from nnverify.report.doc import Document
from nnverify.report.markdown import render_markdown
from nnverify.report.outdir import check_output_folder, staged_output
from nnverify.report.parts import (
    bounds_paper,
    distinct_sets,
    setup_paper,
    setup_system,
    summary,
    system_bounds,
    voronoi_figure,
)
from nnverify.report.pdf import render_pdf
from nnverify.report.sections import (
    a1_delta_section,
    audit_section,
    compute_a1_delta,
    compute_audit,
    paper_triangle_sets,
    improvement_section_doc,
    reproduce_section,
    system_bounds_section,
)
from nnverify.report.study import (
    render_job,
    render_trajectory,
    report_data,
    study_figure_jobs,
    study_section,
)
from nnverify.report.study import trajectory_index as _traj_index
from nnverify.study.pool import (
    check_executor,
    check_workers,
    ordered_map,
    process_pool,
    uses_processes,
)
from nnverify.study.progress import phase, progress_bar

__all__ = ["DEFAULT_OUT", "ReportResult", "write_report"]

#: Where ``nnverify report`` writes the paper reproduction by default (relative to the cwd).
DEFAULT_OUT = Path("reports") / "paper"


@dataclass
class ReportResult:
    """What :func:`write_report` produced.

    Attributes
    ----------
    out_dir, markdown, pdf : Path
    figures : list of Path
    pages : int
        Pages of the PDF.
    seconds : float
        Wall time.
    studies : dict
        problem -> MonteCarloResult.
    audit : dict
        ``ran``, ``fails`` (ids of claims that fail as the paper states them), ``claims``.
    violations : list of str
        Everything that does not hold (drives the exit code).
    """

    out_dir: Path
    markdown: Path
    pdf: Path
    figures: list[Path]
    pages: int
    seconds: float
    studies: dict[str, Any]
    audit: dict[str, Any]
    violations: list[str] = field(default_factory=list)

    @property
    def holds(self) -> bool:
        return not self.violations

    def as_json(self) -> dict[str, Any]:

        first = next(iter(self.studies.values()), None)
        return {
            "out_dir": str(self.out_dir), "markdown": str(self.markdown), "pdf": str(self.pdf),
            "figures": [str(p) for p in self.figures], "pages": self.pages, "seconds": self.seconds,
            "seed": None if first is None else first.seed,
            "samples": None if first is None else first.samples,
            "version": __version__, "holds": self.holds, "violations": self.violations,
            "counts": {p: r.counts for p, r in self.studies.items()},
            "audit_fails": self.audit.get("fails"),
        }


#: paper Figures 1 and 3: the trajectory figure's number and the N of the sample drawn
TRAJECTORY_FIGURES = {"consensus": (1, 7), "formation": (3, 4)}
FIGURE_NAMES = {"consensus": ("Figure 1 analogue", "Figure 2 analogue"),
                "formation": ("Figure 3 analogue", "Figure 4 analogue")}


@dataclass(frozen=True)
class _Plan:
    """Everything :func:`write_report` decided before any work (validated arguments)."""

    out: Path
    system: System | None
    samples: int
    seed: int
    workers: int
    audit: bool
    t_end: float | None
    grid_points: int
    progress: bool
    command: str
    problems: tuple[str, ...]

    @property
    def paper(self) -> bool:
        return self.system is None


def _check_count(name: str, v: object, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        kind = "a non-negative integer" if low == 0 else f"an integer >= {low}"
        raise InvalidInput(f"write_report: {name} must be {kind}, got {v!r}")
    return v


def _plan(out_dir: Any, *, samples: Any, seed: Any, system: Any, workers: Any, audit: bool, t_end: Any,
          grid_points: Any, progress: bool, command: str | None, executor: Any) -> _Plan:
    """Validate every argument and the output folder; nothing is written (raises InvalidInput)."""
    _check_count("samples", samples, 1)
    _check_count("seed", seed, 0)
    check_workers(workers, "write_report: workers")
    _check_count("grid_points", grid_points, 2)
    check_executor(executor)
    if t_end is not None and (isinstance(t_end, bool) or not isinstance(t_end, (int, float))
                              or not (math.isfinite(t_end) and t_end > 0)):
        raise InvalidInput(f"write_report: t_end must be finite and > 0, got {t_end!r}")
    S = None if system is None else (system if isinstance(system, System) else load_system(system))
    if out_dir is None:
        out = DEFAULT_OUT if S is None else Path("reports") / _slug(S.name or Path(str(S.source or "system")).stem)
    else:
        out = Path(out_dir)
    out = check_output_folder(out)
    if command is None:
        command = "nnverify report" + ("" if S is None else f" --system {S.source or '<system>'}") + \
            (f" --out {out_dir}" if out_dir is not None else "") + \
            (f" --samples {samples}" if samples != 1000 else "") + (f" --seed {seed}" if seed else "")
    problems = ("consensus", "formation") if S is None or S.distances is not None else ("consensus",)
    return _Plan(out=out, system=S, samples=samples, seed=seed, workers=workers, audit=bool(audit),
                 t_end=t_end, grid_points=grid_points, progress=bool(progress), command=command,
                 problems=problems)


def _side_spec(plan: _Plan, where: Path, sources: dict[str, Any]) -> dict[str, Any]:
    """The serial work (trajectories, Voronoi figure, exact (A1)/delta, bounds, audit) as plain data."""
    S = plan.system
    traj = {p: {"problem": p, "seed": plan.seed, "source": sources[p],
                "path": where / f"fig{TRAJECTORY_FIGURES[p][0]}_{p}_trajectory.png",
                "index": _traj_index(p, plan.samples, plan.seed, TRAJECTORY_FIGURES[p][1], sources[p]),
                "shape": None if S is None or p == "consensus" else sources[p].base}
            for p in plan.problems}
    a1_sets = paper_triangle_sets() if S is None else [(f"U_{i + 1}", U, None) for i, U in enumerate(distinct_sets(S))]
    return {"traj": traj, "out": where, "seed": plan.seed, "system": S, "problems": list(plan.problems),
            "a1_sets": a1_sets, "audit": plan.audit}


def side_work(spec: dict[str, Any]) -> tuple[dict, dict, dict, Path | None, dict, Any]:
    """Run the serial part of a report (module level: picklable for a worker process)."""
    S = spec["system"]
    trajs = {p: render_trajectory(job) for p, job in spec["traj"].items()}
    vfig = voronoi_figure(spec["out"], spec["seed"], S)
    bounds = system_bounds(S, spec["problems"]) if S is not None else {}
    a1f = compute_a1_delta(spec["a1_sets"])
    au = compute_audit(spec["seed"]) if spec["audit"] else {"ran": False, "error": "disabled (--no-audit)", "claims": []}
    improve = (improvement_facts(S, seed=spec["seed"], figure=Path(spec["out"]) / "fig_design_pareto.png")
               if S is not None else None)
    return a1f, au, trajs, vfig, {p: (b if isinstance(b, dict) else b.as_json()) for p, b in bounds.items()}, improve


def _compute(plan: _Plan, where: Path, executor: Executor | None, stack: ExitStack) -> dict[str, Any]:
    """Studies, figures and the serial side work, written into the staging folder ``where``."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    S = plan.system
    sources = {p: None if S is None else mc.user_source(S, p, seed=plan.seed) for p in plan.problems}
    spec = _side_spec(plan, where, sources)
    pool, side_pool = executor, executor
    if executor is None and plan.workers > 1:
        pool = stack.enter_context(process_pool(plan.workers))
        side_pool = stack.enter_context(process_pool(1))  # the serial work beside the Monte Carlo pool
    parallel = pool is not None and uses_processes(pool)  # pyplot is not thread-safe: threads draw in-process
    side = side_pool.submit(side_work, spec) if side_pool is not None and parallel else None
    studies = mc.run_studies(list(plan.problems), samples=plan.samples, seed=plan.seed, workers=plan.workers,
                             executor=pool, system=sources, t_end=plan.t_end, grid_points=plan.grid_points,
                             progress=plan.progress)
    timings["studies"] = time.perf_counter() - t0
    jobs, stat_paths = [], {}
    for p, r in studies.items():
        js, paths = study_figure_jobs(r, where, prefix=p, fig_number=TRAJECTORY_FIGURES[p][0] + 1)
        jobs += js
        stat_paths[p] = paths
    t1 = time.perf_counter()
    with progress_bar(len(jobs), "report figures", enabled=plan.progress, unit="figure") as bar:
        ordered_map(render_job, jobs, workers=1, executor=pool if parallel else None, progress=bar)
    timings["statistics_figures"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    what = "report: exact checks, bounds" + (" and audit" if plan.audit else "")
    with phase(what, enabled=plan.progress):
        a1_facts, aud, trajs, vfig, sys_bounds, improve = side_work(spec) if side is None else side.result()
    timings["side_wait"] = time.perf_counter() - t1
    return {"studies": studies, "stat_paths": stat_paths, "a1_facts": a1_facts, "audit": aud, "trajs": trajs,
            "voronoi": vfig, "bounds": sys_bounds, "improve": improve, "timings": timings}


def _document(plan: _Plan, c: dict[str, Any], *, seconds: float, started: str) -> tuple[Document, list[Path], list[str]]:
    """The report as a :class:`Document` (summary first), its figures and its violations."""
    studies, vfig = c["studies"], c["voronoi"]
    title = ("nnverify: reproduction of the Monte Carlo study (section IV) of the nearest-neighbor "
             "consensus/formation letter") if plan.paper else f"nnverify report for system {plan.system.label}"
    doc = Document(title)
    pending = Document("")  # sections built before the findings are known
    if plan.paper:
        setup_paper(pending, studies)
        dev = np.nanmax(np.r_[[np.nan], [o.delta_deviation for r in studies.values() for o in r.outcomes]])
        nsets = sum(o.n_agents for r in studies.values() for o in r.outcomes if math.isfinite(o.delta_deviation))
        a1_delta_section(pending, c["a1_facts"], float_deviation=float(dev), n_float_sets=nsets, voronoi_fig=vfig,
                         what="Exact check of the section's triangle sets (scaled, rotated), then a float check "
                         "of the sets drawn in the first samples of each study.")
        bounds_paper(pending, studies)
    else:
        setup_system(pending, plan.system, studies)
        a1_delta_section(pending, c["a1_facts"], float_deviation=None, n_float_sets=0, voronoi_fig=vfig,
                         what="The system's action sets (one row per distinct set).")
        system_bounds_section(pending, c["bounds"])
    figures: list[Path] = [] if vfig is None else [vfig]
    improve = c.get("improve")
    for p, r in studies.items():
        figs = {"trajectory": c["trajs"][p]["path"], "trajectory_index": c["trajs"][p]["index"], **c["stat_paths"][p]}
        figures += [figs["trajectory"], figs["statistics"], figs["per_sample"]]
        study_section(pending, r, figs, title=f"Simulation against bounds: {p}", paper_fig=FIGURE_NAMES[p])
    if improve is not None:
        improvement_section_doc(pending, improve)
        if improve.figure is not None:
            figures.append(improve.figure)
    audit_section(pending, c["audit"], seed=plan.seed)
    violations = summary(doc, studies, c["audit"], c["a1_facts"])
    doc.blocks += pending.blocks
    reproduce_section(doc, command=plan.command, seed=plan.seed, samples=plan.samples, seconds=seconds, started=started,
                      timings=c["timings"], studies=studies, audit=c["audit"])
    return doc, figures, violations


def _data(plan: _Plan, c: dict[str, Any], started: str, timings: dict[str, float]) -> dict[str, Any]:
    """Every number the report prints, for ``data.json``."""
    aud = c["audit"]
    return {"seed": plan.seed, "samples": plan.samples, "version": _version(), "generated": started,
            "command": plan.command, "studies": {p: r.as_json() for p, r in c["studies"].items()},
            "audit": {"ran": aud.get("ran"), "fails": aud.get("fails"),
                      "claims": [{k: cl.get(k) for k in ("id", "verdict", "condition", "severity")}
                                 for cl in aud.get("claims", [])]},
            # exceedance counts with intervals, overall and per N; the validity map
            **report_data(c["studies"], aud),
            # wall-clock times only here: every other number depends on the input and the seed only
            "timings": {**timings, "audit": aud.get("seconds")}}


def _write_files(plan: _Plan, c: dict[str, Any], where: Path, *, t0: float, started: str) -> tuple[list[Path], int, list[str]]:
    """report.md, report.pdf and data.json (once, with every timing) into ``where``."""
    timings = dict(c["timings"])
    t1 = time.perf_counter()
    doc, figures, violations = _document(plan, c, seconds=t1 - t0, started=started)
    (where / "report.md").write_text(render_markdown(doc, base=where), encoding="utf-8")
    timings["figures_and_sections"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    with phase("report: PDF", enabled=plan.progress):
        pages = render_pdf(doc, where / "report.pdf")
    timings["pdf"] = time.perf_counter() - t1
    timings["total"] = time.perf_counter() - t0
    (where / "data.json").write_text(json.dumps(jsonable(_data(plan, c, started, timings)), separators=(",", ":")),
                                     encoding="utf-8")
    return figures, pages, violations


def write_report(
    out_dir: str | Path | None = None,
    *,
    samples: int = 1000,
    seed: int = 0,
    system: str | Path | Any = None,
    workers: int = 2,
    audit: bool = True,
    t_end: float | None = None,
    grid_points: int = 241,
    progress: bool = False,
    command: str | None = None,
    executor: Executor | None = None,
) -> ReportResult:
    """Write ``report.md`` (+ PNG figures), ``report.pdf`` and ``data.json`` into ``out_dir``.

    Every argument and the output folder are validated before any work. The report is built in a
    staging folder beside ``out_dir`` and takes its place in one rename when complete, under a
    lock file (``.<name>.lock`` beside it): an interrupted run leaves the previous report intact,
    a second concurrent writer is refused, and a folder holding anything but a previous report's
    files is never replaced.

    Parameters
    ----------
    out_dir : path-like, optional
        Output folder. Default :data:`DEFAULT_OUT` for the paper, ``reports/<name>`` for a system.
    samples : int
        K per study.
    seed : int
        Master seed.
    system : path-like or System, optional
        A user's system (file path or :class:`~nnverify.loop.system.System`); None reproduces the paper.
    workers : int
        Worker processes when no ``executor`` is given; 1 runs everything in this process.
    audit : bool
        Run the quick audit (:func:`nnverify.audit.run_audit`) and include its verdicts.
    t_end, grid_points
        Horizon and grid of the studies (defaults of :func:`nnverify.study.montecarlo.run_montecarlo`).
    progress : bool
        Progress bars on stderr (tqdm; silent when stderr is not a terminal).
    command : str, optional
        The command line to print in "How to reproduce" (default: the equivalent CLI call).
    executor : concurrent.futures.Executor, optional
        Run the samples (and, for a process pool, the figures and the serial side work) on it;
        the caller owns it. The report does not depend on it.

    Returns
    -------
    ReportResult

    Raises
    ------
    InvalidInput
        Bad arguments, an unreadable system file, an output path that is a file or a folder with
        foreign files, an output folder another process is writing.
    """
    t0 = time.perf_counter()
    started = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S")
    plan = _plan(out_dir, samples=samples, seed=seed, system=system, workers=workers, audit=audit, t_end=t_end,
                 grid_points=grid_points, progress=progress, command=command, executor=executor)
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot

    with staged_output(plan.out) as where, ExitStack() as pools:
        c = _compute(plan, where, executor, pools)
        pools.close()  # workers stopped before the folder is published
        figures, pages, violations = _write_files(plan, c, where, t0=t0, started=started)
    final = [plan.out / Path(f).relative_to(where) for f in figures]
    return ReportResult(out_dir=plan.out, markdown=plan.out / "report.md", pdf=plan.out / "report.pdf",
                        figures=final, pages=pages, seconds=time.perf_counter() - t0, studies=c["studies"],
                        audit=c["audit"], violations=violations)


def _version() -> str:
    return __version__


def _slug(text: str) -> str:
    s = "".join(c if c.isalnum() or c in "-_" else "-" for c in text).strip("-")
    return s or "system"
