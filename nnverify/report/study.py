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
from nnverify.study.stats import format_percent, exceedance

__all__ = ["COMPARISONS", "SYMBOL", "bounds_table", "exceedance_json", "exceedance_summary", "paper_bound_lines",
           "per_n_table", "readable_notes", "render_job", "render_jobs", "render_trajectory", "report_data",
           "study_figure_jobs", "study_section", "trajectory_index", "zoom_end"]

#: The error symbol of each problem, as the report writes it (the audit section's Unicode norm).
SYMBOL = {"consensus": "‖z‖", "formation": "‖e‖"}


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
    sym = SYMBOL.get(problem, "‖e‖")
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


def _symbol(result: Any) -> str:
    return SYMBOL.get(result.problem, "‖e‖")


def _same(lo: float, hi: float) -> bool:
    """Print one number for a range this narrow (display only, not a tolerance)."""
    return math.isclose(lo, hi, rel_tol=1e-9)


def paper_bound_lines(result: Any) -> dict[str, float]:
    """The paper's bound as horizontal lines: one line when it is the same for every sample, else
    one line per number of agents N (the bound of section IV depends on N only: δ = 1 and, for
    formation, c_2 of the circle shape with N points)."""
    paper = result.column("paper_bound")
    paper = np.where(np.isinf(paper), np.nan, paper)  # undefined (c_2 = 0) is not drawn
    ok = np.isfinite(paper)
    if not np.any(ok):
        return {}
    lo, hi = float(np.nanmin(paper)), float(np.nanmax(paper))
    if _same(lo, hi):
        return {f"paper ({g(hi)})": hi}
    n = np.array([o.n_agents for o in result.outcomes])
    out = {}
    for N in sorted(set(n[ok].tolist())):
        v = paper[(n == N) & ok]
        if _same(float(v.min()), float(v.max())):
            out[f"paper, N = {N} ({g(v.max())})"] = float(v.max())
        else:
            out[f"paper, N = {N} (median {g(np.median(v))})"] = float(np.median(v))
    return out


def zoom_end(result: Any) -> float | None:
    """End of the transient panel of the statistics figure: None (one panel) unless the grid runs
    more than ten times longer than the median settling time; then four median settling times,
    at least ten grid steps."""
    settle = np.array([o.t_reached if o.t_reached is not None else np.nan for o in result.outcomes])
    t = result.times
    if not np.any(np.isfinite(settle)):
        return None
    med = float(np.nanmedian(settle))
    # figure layout choices (not tolerances)
    if not med > 0 or t[-1] <= 10.0 * med:
        return None
    return float(min(t[-1], max(4.0 * med, t[min(10, t.size - 1)])))


def study_figure_jobs(result: Any, out: Path, *, prefix: str, fig_number: int) -> tuple[list, dict[str, Path]]:
    """Statistics and per-sample figure jobs of one study (rendered by :func:`render_jobs`)."""
    sym = _symbol(result)
    paper = result.column("paper_bound")
    paper = np.where(np.isinf(paper), np.nan, paper)  # undefined (c_2 = 0) is not drawn
    corr = result.column("corrected_bound")
    lines: dict[str, float | None] = dict(paper_bound_lines(result))
    if np.any(np.isfinite(corr)):
        lines[f"corrected (median over samples, {g(np.nanmedian(corr))})"] = float(np.nanmedian(corr))
    wl = result.column("worst_lower")
    if np.any(np.isfinite(wl)):
        lines[f"worst-case lower (largest over samples, {g(np.nanmax(wl))})"] = float(np.nanmax(wl))
    ps = out / f"fig{fig_number}_{prefix}_statistics.png"
    pb = out / f"fig_{prefix}_bounds_per_sample.png"
    jobs = [
        ("plot_error_statistics", dict(args=(result.statistics,), ylabel=f"{sym}(t)", bounds=lines, path=ps,
                                       zoom=zoom_end(result), final_values=result.column("final_error"),
                                       title=f"{result.problem}: {result.samples} samples, seed {result.seed}")),
        ("plot_bounds_per_sample", dict(args=(result.column("final_error"),), paper=paper, corrected=corr,
                                        worst_lower=wl, worst_upper=result.column("worst_upper"),
                                        ylabel=f"final {sym}", path=pb,
                                        title=f"{result.problem}: simulated final error vs bounds, per sample")),
    ]
    return jobs, {"statistics": ps, "per_sample": pb}


#: The exceedance comparisons: key -> (value column, bound column, row label, short label).
COMPARISONS = {
    "final_exceeds_paper": ("final_error", "paper_bound", "simulations: final error > paper bound", "final > paper"),
    "final_exceeds_corrected": ("final_error", "corrected_bound", "simulations: final error > corrected bound",
                                "final > corrected"),
    "final_exceeds_worst_upper": ("final_error", "worst_upper",
                                  "simulations: final error > certified worst-case upper", "final > worst upper"),
    "worst_lower_exceeds_paper": ("worst_lower", "paper_bound",
                                  "invariant set: certified worst case (lower) > paper bound", "worst lower > paper"),
    "worst_upper_exceeds_paper": ("worst_upper", "paper_bound",
                                  "invariant set: paper bound not certified (upper > paper)", "worst upper > paper"),
    "worst_lower_exceeds_corrected": ("worst_lower", "corrected_bound",
                                      "invariant set: worst case (lower) > corrected bound", "worst lower > corrected"),
    "final_exceeds_worst_lower": ("final_error", "worst_lower",
                                  "simulation end state above the worst-case lower end (final > lower)",
                                  "final > worst lower"),
}


def exceedance_summary(result: Any) -> dict[str, dict[str, Any]]:
    """Every exceedance count of a study, over all samples and per number of agents N.

    The denominator of each count is the number of samples for which both sides are available
    (e.g. the samples that have a paper bound), and each count carries its Clopper-Pearson 95 %
    interval (:func:`nnverify.study.stats.exceedance`).

    Returns
    -------
    dict
        key of :data:`COMPARISONS` -> ``{"all": Exceedance, "by_n": {N: Exceedance}}``.
    """
    n = np.array([o.n_agents for o in result.outcomes])
    cols: dict[str, np.ndarray] = {}
    for name in {c for v in COMPARISONS.values() for c in v[:2]}:
        a = result.column(name)
        cols[name] = np.where(np.isinf(a), np.nan, a)  # an undefined bound (c_2 = 0) is not compared
    out = {}
    for key, (val, bnd, *_) in COMPARISONS.items():
        out[key] = {"all": exceedance(cols[val], cols[bnd]),
                    "by_n": {int(N): exceedance(cols[val][n == N], cols[bnd][n == N]) for N in sorted(set(n.tolist()))}}
    return out


def exceedance_json(result: Any) -> dict[str, Any]:
    """:func:`exceedance_summary` as plain JSON (the ``exceedance`` key of data.json)."""
    return {k: {"all": v["all"].as_json(), "by_n": {str(N): e.as_json() for N, e in v["by_n"].items()}}
            for k, v in exceedance_summary(result).items()}


def report_data(studies: dict[str, Any], aud: dict[str, Any]) -> dict[str, Any]:
    """The keys data.json adds beside the studies: the exceedance counts with intervals, per N,
    and the audit's validity map (None when the audit did not run)."""
    return {"exceedance": {p: exceedance_json(r) for p, r in studies.items()},
            "validity_map": aud.get("validity_map")}


def _short(e: Any) -> str:
    """Compact per-N cell: ``"k/n (lo–hi %)"``."""
    if not e.compared:
        return "–"
    return f"{e.exceeded}/{e.compared} ({format_percent(e.lower)}–{format_percent(e.upper)} %)"


def bounds_table(result: Any) -> tuple[list[str], list[list[str]]]:
    """Per N: samples, lambda_2 range, final error, paper, corrected and worst-case ranges."""
    header = ["N", "samples", "λ2", f"max final {_symbol(result)}", "paper bound", "corrected bound",
              "worst case lower", "worst case upper"]
    rows = []
    n = np.array([o.n_agents for o in result.outcomes])

    def rng_(a: np.ndarray) -> str:
        a = a[np.isfinite(a)]
        if a.size == 0:
            return "n/a"
        lo, hi = float(a.min()), float(a.max())
        return g(lo) if _same(lo, hi) else f"{g(lo)} – {g(hi)}"

    cols = {k: result.column(k) for k in ("lambda2", "final_error", "paper_bound", "corrected_bound",
                                          "worst_lower", "worst_upper")}
    for N in sorted(set(n.tolist())):
        m = n == N
        rows.append([str(N), str(int(m.sum())), rng_(cols["lambda2"][m]), g(np.nanmax(cols["final_error"][m])),
                     rng_(cols["paper_bound"][m]), rng_(cols["corrected_bound"][m]),
                     rng_(cols["worst_lower"][m]), rng_(cols["worst_upper"][m])])
    return header, rows


def _counts_rows(result: Any, summ: dict[str, dict[str, Any]]) -> tuple[list[list[str]], list[list[str]]]:
    """Rows of the exceedance table (all samples, with intervals) and of the per-N table."""
    c = result.counts
    rows = [[COMPARISONS[k][2], str(v["all"].exceeded), str(v["all"].compared),
             "n/a" if not v["all"].compared else f"{format_percent(v['all'].lower)}–{format_percent(v['all'].upper)} %"]
            for k, v in summ.items()]
    ratios = [
        ["largest final error / paper bound", g(c["max_final_over_paper"])],
        ["largest certified worst case / paper bound", g(c["max_worst_lower_over_paper"])],
        ["largest final error / certified worst-case upper", g(c["max_final_over_worst_upper"])],
        ["median final error / certified worst case (lower)", g(c["median_final_over_worst_lower"])],
    ]
    return rows, ratios


def per_n_table(summ: dict[str, dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """Per-N exceedance counts ``k/n (95 % interval)``, one column per N."""
    present = {N for v in summ.values() for N in v["by_n"]}
    ns = list(range(min(present), max(present) + 1)) if present else []  # an N without samples shows "–"
    rows = [[COMPARISONS[k][3]] + [_short(v["by_n"][N]) if N in v["by_n"] else "–" for N in ns]
            for k, v in summ.items()]
    return ["count"] + [f"N = {N}" for N in ns], rows


#: Symbols of the bound engines' messages, defined for the reader (they come from the certified
#: rigidity neighbourhood of nnverify.bounds.formation_cert).
_NOTE_TERMS = [
    ("sigma_min(R)", "σ_min(R)"), ("s^2", "s²"), ("Lam", "Λ"), ("eps", "ε"), ("delta/c_2", "δ/c_2"),
]
_NOTE_DEFINITIONS = (
    "Symbols in these notes: R is the rigidity matrix (row k: the edge vector z_k placed at the agents of "
    "edge k), σ_min(R) its smallest singular value; s² is a certified lower bound on λ_min(R Rᵀ) at a "
    "realisation of the desired distances d; Λ is a certified upper bound on λ_max(L), the largest eigenvalue "
    "of the graph Laplacian L; r = ‖e(0)‖ and ε is the error ‖e‖ of the rational realisation used."
)


def readable_notes(notes: list[str]) -> tuple[list[str], bool]:
    """The run notes with the bound engines' ASCII symbols written as in the report (Unicode);
    the second value says whether a symbol needing :data:`_NOTE_DEFINITIONS` occurs."""
    out, defined = [], False
    for n in notes:
        for a, b in _NOTE_TERMS:
            if a in n:
                n = n.replace(a, b)
                defined |= a in ("sigma_min(R)", "s^2", "Lam", "eps")
        out.append(n)
    return out, defined


def _range(a: np.ndarray) -> str:
    a = a[np.isfinite(a)]
    if a.size == 0:
        return "n/a"
    lo, hi = float(a.min()), float(a.max())
    return g(lo) if _same(lo, hi) else f"{g(lo)} – {g(hi)}"


def _settling_text(result: Any, sym: str) -> str:
    """What the statistics figure shows at the grid end, and how it relates to the final errors."""
    c, st = result.counts, result.statistics
    # a run settles when it reaches Ψ; one that never does "settles" at its last event (as the study counts)
    settle = np.array([o.t_reached if o.t_reached is not None else float(o.knots_t[-1]) if len(o.knots_t)
                       else np.nan for o in result.outcomes], dtype=float)
    T = float(result.times[-1])
    late = int(np.sum(~(settle <= T)))  # NaN (unknown) counts as late
    final = result.column("final_error")
    text = (f"At the grid end t = {g(T)}: the 2.5–97.5 percentile band of {sym} is [{g(st.lower[-1])}, "
            f"{g(st.upper[-1])}], the envelope [{g(st.minimum[-1])}, {g(st.maximum[-1])}], the mean "
            f"{g(st.mean[-1])} (at t = 0: mean {g(st.mean[0])}, max {g(st.maximum[0])}). ")
    if late:
        mask = ~(settle <= T)
        at_end, fin = result.curves[mask, -1], final[mask]
        text += (f"{late} of {result.samples} runs had not settled by t = {g(T)} (the latest settles at t = "
                 f"{g(c.get('latest_settle_time'))}): at the grid end {'it is' if late == 1 else 'they are'} at "
                 f"{_range(at_end)} and still moving; {'its' if late == 1 else 'their'} final "
                 f"{'error is' if late == 1 else 'errors are'} {_range(fin)}. ")
        top = int(np.argmax(result.curves[:, -1]))
        if mask[top]:
            text += (f"So the envelope's top at the grid end, {g(st.maximum[-1])}, is a run still moving, not a final "
                     f"error: the largest final error (after settling) is {g(c['max_final_error'])}.")
        else:
            text += (f"The envelope's top at the grid end, {g(st.maximum[-1])}, is the final error of a settled run "
                     f"(the largest final error is {g(c['max_final_error'])}).")
        text += " The strip right of the figure shows every run's final error."
    else:
        text += (f"Every run had settled by the grid end, so the envelope there equals the range of the final errors "
                 f"(largest {g(c['max_final_error'])}).")
    return text


def _certified_text(result: Any, uncert: int) -> str:
    """Formation, event-driven: how many runs the validated replay certified."""
    n = result.samples
    return (f". Certified (validated replay in ball arithmetic: interval Taylor models of every arc, every "
            f"event time isolated, each mode re-checked on the enclosure of its event state): {n - uncert} of {n}"
            + (f"; the other {uncert} are float runs only (reasons in the data's notes)." if uncert else "."))


def study_section(doc: Document, result: Any, figs: dict[str, Any], *, title: str, paper_fig: str) -> None:
    """Append the 'simulation against bounds' section of one study."""
    c = result.counts
    sym = _symbol(result)
    doc.heading(title, 1)
    status: dict[str, int] = {}
    for o in result.outcomes:
        status[o.status] = status.get(o.status, 0) + 1
    sampled = result.method.startswith("sampled")
    uncert = 0 if sampled else sum(1 for o in result.outcomes if not o.certified)
    doc.para(
        f"{result.samples} samples ({result.source}), master seed {result.seed}, {result.workers} workers, "
        f"{result.seconds:.1f} s. Trajectories: {result.method}. "
        f"{c['reached_psi']} of {result.samples} runs reached the invariant set Ψ (every agent's action 0); "
        f"the common grid of the figure ends at t = {g(result.times[-1])}; run end states: "
        + ", ".join(f"{k or 'unknown'}: {v}" for k, v in sorted(status.items()))
        + (_certified_text(result, uncert) if result.problem == "formation" and not sampled else
           f"; {uncert} runs contain numerically integrated sliding arcs (not certified)." if uncert else ".")
    )
    doc.para(_settling_text(result, sym))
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
               f"{figs['trajectory_index']} (circles: start, squares: end; grey: graph at start and end).",
               width_fraction=0.55)
    lines = paper_bound_lines(result)
    doc.figure(figs["statistics"], f"{paper_fig[1]}: statistics of {sym}(t) over {result.samples} samples on a "
               "linear time axis: blue = 2.5–97.5 percentile band (the paper's 95 % area), red = min/max envelope "
               "(100 % of the data), line = mean; horizontal lines: bounds"
               + (" (the paper's bound depends on N: one line per N)" if len(lines) > 1 else "")
               + (", left panel: the transient enlarged" if zoom_end(result) is not None else "")
               + "; right strip: each run's final error (after settling, also for runs settling after the grid end).",
               width_fraction=0.8)
    summ = exceedance_summary(result)
    doc.heading(f"Reached versus allowed: {result.problem}", 2)
    rows, ratios = _counts_rows(result, summ)
    doc.table(["count", "k", "n", "95 % CI"], rows, caption=f"{result.problem}: exceedance counts, all samples")
    h, prow = per_n_table(summ)
    doc.table(h, prow, caption=f"{result.problem}: exceedance counts k/n (95 % CI) by number of agents N (rows as "
              "in the table above: final = simulated final error, worst lower/upper = the enclosure's ends)")
    doc.table(["ratio", "value"], ratios, caption=f"{result.problem}: largest and median ratios")
    h, rows = bounds_table(result)
    doc.table(h, rows, caption=f"{result.problem}: bounds by number of agents N")
    doc.figure(figs["per_sample"], f"{result.problem}: per sample (sorted by final error), the simulated final {sym} "
               "(dots: what the simulations reached) against the paper's bound, the corrected bound and the "
               "certified worst-case enclosure [lower, upper] over Ψ (triangles: what the invariant set allows); "
               "right: ratios final error / upper bound (above the red line = bound exceeded).", width_fraction=0.85)
    if result.notes:
        notes, defined = readable_notes(result.notes[:8])
        doc.para("Notes from the runs (distinct messages): " + "; ".join(notes) + "."
                 + (" " + _NOTE_DEFINITIONS if defined else ""))
