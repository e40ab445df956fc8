"""Report sections for Monte Carlo studies: figures, tables, findings (private).

Every number printed here is read from a :class:`nnverify.study.montecarlo.MonteCarloResult` (or
recomputed from it); nothing is typed in.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from nnverify.report.doc import Document
from nnverify.study.design import draw_sample
from nnverify.study.figures import plot_trajectory
from nnverify.study.montecarlo import sample_system
from nnverify.loop.simulation import simulate
import nnverify.study.figures as figures
from nnverify.study.pool import ordered_map

__all__ = ["bounds_table", "render_job", "render_jobs", "render_trajectory", "study_figure_jobs", "study_section", "trajectory_index"]


def g(x: Any, digits: int = 4) -> str:
    """Compact float for tables; 'n/a' for None/NaN."""
    if x is None:
        return "n/a"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(v):
        return "n/a" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return f"{v:.{digits}g}"


def _close(fig: Any) -> None:
    import matplotlib.pyplot as plt

    plt.close(fig)


def trajectory_index(problem: str, samples: int, seed: int, n_agents: int | None, system_source: Any = None) -> int:
    """The first sample index < K with ``n_agents`` agents (0 if none or for a user's system).

    Decided from the sampling design alone, so the trajectory figure can be drawn while the
    study runs.
    """
    if n_agents is None or system_source is not None:
        return 0

    for k in range(samples):
        if draw_sample(problem, k, seed=seed).n_agents == n_agents:
            return k
    return 0


def render_trajectory(job: dict[str, Any]) -> dict[str, Any]:
    """Re-simulate one sample (event-driven) and draw its trajectory (Figure 1 / 3 analogue)."""

    problem, idx, seed, src = job["problem"], job["index"], job["seed"], job["source"]
    S, x0 = sample_system(problem, idx, seed=seed, system=src)
    sim = simulate(S, x0, problem=problem, t_end=math.inf, slide_step=0.5)
    shape = job.get("shape")
    if shape is None and problem == "formation" and src is None:

        shape = draw_sample(problem, idx, seed=seed).shape
    sym = "||z||" if problem == "consensus" else "||e||"
    _close(plot_trajectory(sim.times, sim.states, edges=S.graph.edges, shape=shape, path=job["path"],
                           title=f"{problem}, sample {idx}: N = {S.n_agents}, final {sym} = {sim.final_error:.3g}"))
    return {"path": job["path"], "index": idx, "final_error": float(sim.final_error), "agents": S.n_agents}


def render_job(job: tuple[str, dict[str, Any]]) -> Any:
    kind, kw = job

    if kind == "trajectory":
        return render_trajectory(kw)
    _close(getattr(figures, kind)(*kw.pop("args", ()), **kw))
    return kw["path"]


def render_jobs(jobs: list[tuple[str, dict[str, Any]]], *, workers: int) -> list[Any]:
    """Render figure jobs ``(function name in nnverify.study.figures | "trajectory", kwargs)`` in parallel."""

    return ordered_map(render_job, jobs, workers=workers)


def study_figure_jobs(result: Any, out: Path, *, prefix: str, fig_number: int) -> tuple[list, dict[str, Path]]:
    """Statistics and per-sample figure jobs of one study (rendered by :func:`render_jobs`)."""
    sym = result.error_symbol
    paper = result.column("paper_bound")
    paper = np.where(np.isinf(paper), np.nan, paper)  # undefined (c_2 = 0) is not drawn
    corr = result.column("corrected_bound")
    lines: dict[str, float | None] = {}
    if np.any(np.isfinite(paper)):
        lo, hi = np.nanmin(paper), np.nanmax(paper)
        # display only: print one number for an interval this narrow (not a tolerance)
        if math.isclose(lo, hi, rel_tol=1e-9):
            lines[f"paper ({g(hi)})"] = float(hi)
        else:
            lines[f"paper (median over samples, {g(np.nanmedian(paper))})"] = float(np.nanmedian(paper))
    if np.any(np.isfinite(corr)):
        lines[f"corrected (median over samples, {g(np.nanmedian(corr))})"] = float(np.nanmedian(corr))
    wl = result.column("worst_lower")
    if np.any(np.isfinite(wl)):
        lines[f"worst-case lower (largest over samples, {g(np.nanmax(wl))})"] = float(np.nanmax(wl))
    settle = np.array([o.t_reached if o.t_reached is not None else np.nan for o in result.outcomes])
    med = float(np.nanmedian(settle)) if np.any(np.isfinite(settle)) else float(result.times[-1])
    # axis choice (not a tolerance)
    xscale = "symlog" if result.times[-1] > 10.0 * max(med, 1e-9) and result.times[-1] > 10.0 else "linear"
    ps = out / f"fig{fig_number}_{prefix}_statistics.png"
    pb = out / f"fig_{prefix}_bounds_per_sample.png"
    jobs = [
        ("plot_error_statistics", dict(args=(result.statistics,), ylabel=f"{sym}(t)", bounds=lines, path=ps,
                                       xscale=xscale,
                                       title=f"{result.problem}: {result.samples} samples, seed {result.seed}")),
        ("plot_bounds_per_sample", dict(args=(result.column("final_error"),), paper=paper, corrected=corr,
                                        worst_lower=wl, worst_upper=result.column("worst_upper"),
                                        ylabel=f"final {sym}", path=pb,
                                        title=f"{result.problem}: simulated final error vs bounds, per sample")),
    ]
    return jobs, {"statistics": ps, "per_sample": pb}


def bounds_table(result: Any) -> tuple[list[str], list[list[str]]]:
    """Per N: samples, lambda_2 range, final error, paper, corrected and worst-case ranges."""
    header = ["N", "samples", "λ2", f"max final {result.error_symbol}", "paper bound", "corrected bound",
              "worst case lower", "worst case upper"]
    rows = []
    n = np.array([o.n_agents for o in result.outcomes])

    def rng_(a: np.ndarray) -> str:
        a = a[np.isfinite(a)]
        if a.size == 0:
            return "n/a"
        lo, hi = float(a.min()), float(a.max())
        return g(lo) if math.isclose(lo, hi, rel_tol=1e-9) else f"{g(lo)} – {g(hi)}"  # display only (not a tolerance)

    cols = {k: result.column(k) for k in ("lambda2", "final_error", "paper_bound", "corrected_bound",
                                          "worst_lower", "worst_upper")}
    for N in sorted(set(n.tolist())):
        m = n == N
        rows.append([str(N), str(int(m.sum())), rng_(cols["lambda2"][m]), g(np.nanmax(cols["final_error"][m])),
                     rng_(cols["paper_bound"][m]), rng_(cols["corrected_bound"][m]),
                     rng_(cols["worst_lower"][m]), rng_(cols["worst_upper"][m])])
    return header, rows


def _counts_rows(c: dict[str, Any]) -> list[list[str]]:
    def frac(k: str, of: str) -> str:
        return f"{c[k]} / {c[of]}"

    return [
        ["simulations: final error > paper bound", frac("final_exceeds_paper", "with_paper_bound")],
        ["simulations: final error > corrected bound", frac("final_exceeds_corrected", "with_corrected_bound")],
        ["simulations: final error > certified worst-case upper", frac("final_exceeds_worst_upper",
                                                                        "with_worst_case_upper")],
        ["invariant set: certified worst case (lower) > paper bound", frac("worst_lower_exceeds_paper",
                                                                           "with_worst_case_lower")],
        ["invariant set: paper bound not certified (upper > paper)", frac("worst_upper_exceeds_paper",
                                                                          "with_worst_case_upper")],
        ["invariant set: worst case (lower) > corrected bound", frac("worst_lower_exceeds_corrected",
                                                                     "with_worst_case_lower")],
        ["simulation end state beats the bound engine's witness (final > worst-case lower)",
         frac("final_exceeds_worst_lower", "with_worst_case_lower")],
        ["largest final error / paper bound", g(c["max_final_over_paper"])],
        ["largest certified worst case / paper bound", g(c["max_worst_lower_over_paper"])],
        ["largest final error / certified worst-case upper", g(c["max_final_over_worst_upper"])],
        ["median final error / certified worst case (lower)", g(c["median_final_over_worst_lower"])],
    ]


def study_section(doc: Document, result: Any, figs: dict[str, Any], *, title: str, paper_fig: str) -> None:
    """Append the 'simulation against bounds' section of one study."""
    c = result.counts
    sym = result.error_symbol
    doc.heading(title, 1)
    st = result.statistics
    status = {}
    for o in result.outcomes:
        status[o.status] = status.get(o.status, 0) + 1
    sampled = result.method.startswith("sampled")
    uncert = 0 if sampled else sum(1 for o in result.outcomes if not o.certified)
    doc.para(
        f"{result.samples} samples ({result.source}), master seed {result.seed}, {result.workers} workers, "
        f"{result.seconds:.1f} s. Trajectories: {result.method}. "
        f"{c['reached_psi']} of {result.samples} runs reached the invariant set Psi (every agent's action 0); "
        f"the common grid ends at t = {g(result.times[-1])}, when 99 % had settled "
        f"({c.get('settled_after_grid_end', 0)} settled later, the latest at t = {g(c.get('latest_settle_time'))}; "
        "their final errors are the end values all the same); run end states: "
        + ", ".join(f"{k or 'unknown'}: {v}" for k, v in sorted(status.items()))
        + (f"; {uncert} runs contain numerically integrated sliding arcs (not certified)." if uncert else ".")
    )
    doc.para(
        f"At t = {g(st.times[-1])}: the 2.5–97.5 percentile band of {sym} is [{g(st.lower[-1])}, "
        f"{g(st.upper[-1])}], the envelope [{g(st.minimum[-1])}, {g(st.maximum[-1])}], the mean {g(st.mean[-1])} "
        f"(at t = 0: mean {g(st.mean[0])}, max {g(st.maximum[0])})."
    )
    v = getattr(result, "validation", None)
    if v:
        doc.para(
            f"Sampled-data against exact: the first {len(v['samples'])} samples were also simulated with the "
            f"event-driven method (formation sliding arcs integrated numerically, see nnverify.loop.simulation). Largest "
            f"difference of the final {sym}: {g(v['max_final_abs_diff'])}; largest difference of {sym}(t) on the grid: "
            f"{g(v['max_curve_abs_diff'])} (h = {g(v['step'])})."
        )
        doc.table(["sample", "N", f"final {sym} (event)", f"final {sym} (sampled)", "|difference|",
                   "max |curve difference|"],
                  [[str(r["index"]), str(r["agents"]), g(r["final_event"], 6), g(r["final_sampled"], 6),
                    g(r["final_abs_diff"]), g(r["curve_max_abs_diff"])] for r in v["samples"]],
                  caption=f"{result.problem}: sampled-data vs event-driven")
    if c.get("paper_bound_undefined"):
        doc.para(f"For {c['paper_bound_undefined']} samples the paper's bound is undefined: all desired distances "
                 "are equal (N = 3, the equilateral triangle), so c_2 = 0 and δ/c_2 has no value (audit claim "
                 "prop2.c2_positive). They are left out of the paper-bound counts.")
    doc.figure(figs["trajectory"], f"{paper_fig[0]}: {result.problem} trajectory of sample "
               f"{figs['trajectory_index']} (circles: start, squares: end; grey: graph at start and end).")
    doc.figure(figs["statistics"], f"{paper_fig[1]}: statistics of {sym}(t) over {result.samples} samples: "
               "blue = 2.5–97.5 percentile band (the paper's 95 % area), red = min/max envelope (100 % of the "
               "data), line = mean; horizontal lines: bounds.")
    doc.heading("Reached versus allowed", 2)
    doc.para(
        "Left of the comparison, what the simulations reached (final error); right, what the invariant set Psi "
        "allows (the certified worst case of the error over Psi, an enclosure [lower, upper] whose lower end is "
        "attained by a state checked exactly to lie in Psi). Random trajectories rarely end at the worst "
        "equilibria, so a bound can be far above every simulation and still be violated inside Psi."
    )
    doc.table(["count", "value"], _counts_rows(c), caption=f"{result.problem}: exceedance counts")
    h, rows = bounds_table(result)
    doc.table(h, rows, caption=f"{result.problem}: bounds by number of agents N")
    doc.figure(figs["per_sample"], f"{result.problem}: per sample (sorted by final error), the simulated final {sym} "
               "(dots: what the simulations reached) against the paper's bound, the corrected bound and the "
               "certified worst-case enclosure [lower, upper] over Psi (triangles: what the invariant set allows); "
               "right: ratios final error / upper bound (above the red line = bound exceeded).")
    if result.notes:
        doc.para("Notes from the runs (distinct messages): " + "; ".join(result.notes[:8]))
