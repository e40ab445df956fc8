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
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nnverify.errors import InvalidInput
import nnverify.study.montecarlo as mc
from nnverify.report.doc import Document
from nnverify.report.markdown import render_markdown
from nnverify.report.pdf import render_pdf
from nnverify.report.sections import (
    a1_delta_section,
    audit_section,
    compute_a1_delta,
    compute_audit,
    paper_triangle_sets,
    reproduce_section,
    system_bounds_section,
)
from nnverify.report.parts import (
    bounds_paper,
    distinct_sets,
    setup_paper,
    setup_system,
    summary,
    system_bounds,
    voronoi_figure,
)
from nnverify.report.study import (
    render_jobs,
    render_trajectory,
    report_data,
    study_figure_jobs,
    study_section,
)
from nnverify.report.study import trajectory_index as _traj_index
from nnverify.study.pool import SideJob
from nnverify.numbers.jsonable import jsonable
from nnverify import __version__
from nnverify.loop.system import System, load_system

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
) -> ReportResult:
    """Write ``report.md`` (+ PNG figures) and ``report.pdf`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like, optional
        Output folder (created). Default :data:`DEFAULT_OUT` for the paper, ``reports/<name>``
        for a system.
    samples : int
        K per study.
    seed : int
        Master seed.
    system : path-like or System, optional
        A user's system (file path or :class:`~nnverify.loop.system.System`); None reproduces the paper.
    workers : int
        Worker processes of the Monte Carlo runs.
    audit : bool
        Run the quick audit (:func:`nnverify.audit.run_audit`) and include its verdicts.
    t_end, grid_points
        Horizon and grid of the studies (defaults of :func:`nnverify.study.montecarlo.run_montecarlo`).
    progress : bool
        Progress bars on stderr.
    command : str, optional
        The command line to print in "How to reproduce" (default: the equivalent CLI call).

    Returns
    -------
    ReportResult

    Raises
    ------
    InvalidInput
        Bad arguments, an unreadable system file, an output path that is a file.
    """

    t0 = time.perf_counter()
    started = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise InvalidInput(f"write_report: samples must be an integer >= 1, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidInput(f"write_report: seed must be a non-negative integer, got {seed!r}")
    S = None
    if system is not None:

        S = system if isinstance(system, System) else load_system(system)
    if out_dir is None:
        out = DEFAULT_OUT if S is None else Path("reports") / _slug(S.name or Path(str(S.source or "system")).stem)
    else:
        out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"write_report: output path {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    if command is None:
        command = "nnverify report" + ("" if S is None else f" --system {S.source or '<system>'}") + \
            (f" --out {out}" if out_dir is not None else "") + \
            (f" --samples {samples}" if samples != 1000 else "") + (f" --seed {seed}" if seed else "")


    problems = ["consensus", "formation"] if S is None or S.distances is not None else ["consensus"]
    sources: dict[str, Any] = {p: None if S is None else mc.user_source(S, p, seed=seed) for p in problems}
    a1_sets = paper_triangle_sets() if S is None else [(f"U_{i + 1}", U, None) for i, U in enumerate(distinct_sets(S))]

    traj_names = {"consensus": (1, 7), "formation": (3, 4)}  # paper Figures 1 and 3: N = 7 and N = 4
    traj_jobs = {
        p: {"problem": p, "seed": seed, "source": sources[p], "path": out / f"fig{traj_names[p][0]}_{p}_trajectory.png",
            "index": _traj_index(p, samples, seed, traj_names[p][1], sources[p]),
            "shape": None if S is None or p == "consensus" else sources[p].base}
        for p in problems
    }

    def side_work() -> tuple[dict, dict, dict, Path | None, dict]:
        trajs = {p: render_trajectory(job) for p, job in traj_jobs.items()}
        vfig = voronoi_figure(out, seed, S)
        bounds = system_bounds(S, problems) if S is not None else {}
        a1f = compute_a1_delta(a1_sets)
        au = compute_audit(seed) if audit else {"ran": False, "error": "disabled (--no-audit)", "claims": []}
        return a1f, au, trajs, vfig, {p: (b if isinstance(b, dict) else b.as_json()) for p, b in bounds.items()}

    # the trajectory and Voronoi figures, the exact (A1)/delta checks, the system's bounds and the
    # audit are serial work: they run in their own process while the Monte Carlo pool works
    for name, v in (("workers", workers), ("grid_points", grid_points)):
        if isinstance(v, bool) or not isinstance(v, int) or v < (1 if name == "workers" else 2):
            raise InvalidInput(f"write_report: {name} must be an integer >= {1 if name == 'workers' else 2}, got {v!r}")
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot  # noqa: F401 - imported once here, inherited by the forked processes

    side = SideJob(side_work)
    try:
        studies = mc.run_studies(problems, samples=samples, seed=seed, workers=workers, system=sources,
                                 t_end=t_end, grid_points=grid_points, progress=progress)
    except BaseException:
        side.cancel()
        raise
    timings = {"studies": time.perf_counter() - t0}
    jobs, stat_paths = [], {}
    for i, (p, r) in enumerate(studies.items()):
        js, paths = study_figure_jobs(r, out, prefix=p, fig_number=traj_names[p][0] + 1)
        jobs += js
        stat_paths[p] = paths
    t_fig = time.perf_counter()
    render_jobs(jobs, workers=workers)
    timings["statistics_figures"] = time.perf_counter() - t_fig
    a1_facts, aud, trajs, vfig, sys_bounds = side.result()
    timings["side_wait"] = time.perf_counter() - t_fig - timings["statistics_figures"]
    t_fig = time.perf_counter()

    title = ("nnverify: reproduction of the Monte Carlo study (section IV) of the nearest-neighbor "
             "consensus/formation letter") if S is None else f"nnverify report for system {S.label}"
    doc = Document(title)
    figures: list[Path] = []
    pending = Document("")  # sections built before the findings are known
    if S is None:
        setup_paper(pending, studies)
        dev = np.nanmax(np.r_[[np.nan], [o.delta_deviation for r in studies.values() for o in r.outcomes]])
        nsets = sum(o.n_agents for r in studies.values() for o in r.outcomes if math.isfinite(o.delta_deviation))
        a1_delta_section(pending, a1_facts, float_deviation=float(dev), n_float_sets=nsets, voronoi_fig=vfig,
                         what="Exact check of the section's triangle sets (scaled, rotated), then a float check "
                         "of the sets drawn in the first samples of each study.")
        bounds_paper(pending, studies)
    else:
        setup_system(pending, S, studies)
        a1_delta_section(pending, a1_facts, float_deviation=None, n_float_sets=0, voronoi_fig=vfig,
                         what="The system's action sets (one row per distinct set).")
        system_bounds_section(pending, sys_bounds)
    if vfig is not None:
        figures.append(vfig)
    names = {"consensus": ("Figure 1 analogue", "Figure 2 analogue"),
             "formation": ("Figure 3 analogue", "Figure 4 analogue")}
    for p, r in studies.items():
        labels = names[p]
        figs = {"trajectory": trajs[p]["path"], "trajectory_index": trajs[p]["index"], **stat_paths[p]}
        figures += [figs["trajectory"], figs["statistics"], figs["per_sample"]]
        study_section(pending, r, figs, title=f"Simulation against bounds: {p}", paper_fig=labels)
    audit_section(pending, aud, seed=seed)
    violations = summary(doc, studies, aud, a1_facts)
    doc.blocks += pending.blocks
    seconds = time.perf_counter() - t0
    reproduce_section(doc, command=command, seed=seed, samples=samples, seconds=seconds, started=started,
                      timings=timings, studies=studies, audit=aud)
    timings["figures_and_sections"] = time.perf_counter() - t_fig
    md = out / "report.md"
    md.write_text(render_markdown(doc, base=out), encoding="utf-8")
    import json


    data = {"seed": seed, "samples": samples, "version": _version(), "generated": started, "command": command,
            "studies": {p: r.as_json() for p, r in studies.items()},
            "audit": {"ran": aud.get("ran"), "fails": aud.get("fails"), "seconds": aud.get("seconds"),
                      "claims": [{k: c.get(k) for k in ("id", "verdict", "condition", "severity")}
                                 for c in aud.get("claims", [])]},
            **report_data(studies, aud)}  # exceedance counts with intervals, per N; the validity map
    (out / "data.json").write_text(json.dumps(jsonable(data), separators=(",", ":")), encoding="utf-8")
    pdf = out / "report.pdf"
    t_pdf = time.perf_counter()
    pages = render_pdf(doc, pdf)
    timings["pdf"] = time.perf_counter() - t_pdf
    timings["total"] = time.perf_counter() - t0
    data["timings"] = timings
    (out / "data.json").write_text(json.dumps(jsonable(data), separators=(",", ":")), encoding="utf-8")
    return ReportResult(out_dir=out, markdown=md, pdf=pdf, figures=figures, pages=pages,
                        seconds=time.perf_counter() - t0, studies=studies, audit=aud, violations=violations)


def _version() -> str:

    return __version__


def _slug(text: str) -> str:
    s = "".join(c if c.isalnum() or c in "-_" else "-" for c in text).strip("-")
    return s or "system"


