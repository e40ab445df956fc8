"""Sections and helpers of :func:`nnverify.report.write_report` (private): setup, bounds, findings,
a user's system, the Voronoi figure."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from nnverify.study.design import StudyDesign
from nnverify.study.result import violations
from nnverify.study.stats import format_percent
from nnverify.report.study import SYMBOL, exceedance_summary
from nnverify.errors import NNVerifyError
from nnverify.loop.system import formation_error
from nnverify.study.figures import plot_voronoi_cells
from nnverify.study.montecarlo import sample_system
from nnverify.bounds.consensus import consensus_bounds
from nnverify.bounds.formation import formation_bounds

__all__ = ["bounds_paper", "distinct_sets", "reached_versus_allowed", "setup_paper", "setup_system", "summary",
           "system_bounds", "unspecified_choices", "voronoi_figure"]


def setup_paper(doc: Any, studies: dict[str, Any]) -> None:

    d = StudyDesign()
    doc.heading("Setup", 1)
    doc.para(
        "Reproduction of the Monte Carlo study of section IV of Almuzakki and Jayawardhana, “Cooperative "
        "Nearest-Neighbor Control of Multi-Agent Systems: Consensus and Formation Control Problems”. Each agent "
        "x_i' = u_i applies the action of its finite set U_i nearest to what the continuous law requests: "
        "consensus u = Φ(−(L⊗I)x) (eq:cl_nnc_x), formation u = Φ(−(B⊗I)D_z e) (eq:cl_z_nnc)."
    )
    rows = [
        ["samples K per study", ", ".join(f"{p}: {r.samples}" for p, r in studies.items())],
        ["number of agents N", f"uniform in {{{d.n_min}, …, {d.n_max}}}"],
        ["initial positions", f"N equidistant points of the unit circle + perturbation (consensus: uniform in "
                              f"[−{d.perturbation}, {d.perturbation}]² per agent; formation: uniform in a disc of "
                              f"radius {d.perturbation}, halved until ‖e(0)‖ < {d.start_fraction} c_1)"],
        ["communication graph", "triangle strip, edges (i, i+1), (i, i+2): minimally rigid in 2-D, M = 2N − 3"],
        ["action sets U_i", "δ_i R(θ_i) {0, (sin 0, cos 0), (sin 2π/3, cos 2π/3), (sin 4π/3, cos 4π/3)}"],
        ["θ_i", "uniform in [0, 2π)"],
        ["δ_i", "Dirichlet(1, …, 1), so Σ_i δ_i = 1 (“the maximum error bound is 1”)"],
        ["formation shape", "desired distances d_k of the N equidistant points on the circle of radius 1"],
        ["simulation", next(iter(studies.values())).method if studies else "n/a"],
        ["time grid", ", ".join(f"{p}: [0, {r.times[-1]:g}], {r.times.size} points" for p, r in studies.items())],
        ["statistics", "2.5–97.5 percentile band, min/max envelope, mean of the error norm on the grid"],
    ]
    doc.table(["item", "choice"], rows, caption="Monte Carlo design (section IV, items 1–5)")
    unspecified_choices(doc, studies, d)


def unspecified_choices(doc: Any, studies: dict[str, Any], d: StudyDesign) -> None:
    """The choices section IV leaves open, with the value this study uses (read from the design
    and the results, nothing typed in)."""
    horizon = "; ".join(
        f"{p}: every run until it reaches Ψ" + (f" (or t = {r.horizon:g})" if math.isfinite(r.horizon) else "")
        + f", statistics on [0, {r.times[-1]:g}] ({r.times.size} points, step {r.times[1] - r.times[0]:.3g})"
        for p, r in studies.items())
    rows = [
        ["perturbation of the initial positions",
         f"consensus: each coordinate + uniform [−{d.perturbation:g}, {d.perturbation:g}]; formation: + a point "
         f"uniform in the disc of radius {d.perturbation:g}, scaled by 1/2 until ‖e(0)‖ < {d.start_fraction:g} c_1 "
         "(so every sample meets Proposition 2's ‖e(0)‖ < c_1)"],
        ["simulation horizon", horizon],
        ["formation desired distances d_k", "chords of the regular N-gon inscribed in the unit circle: "
         "d_k = 2 sin(π q/N) for edge (i, j), q = min(|i − j|, N − |i − j|)"],
        ["rotation angles θ_i", "independent, uniform in [0, 2π), one per agent"],
        ["radii δ_i", "(δ_1, …, δ_N) ~ Dirichlet(1, …, 1), i.e. uniform on the simplex Σ_i δ_i = 1, "
         "floored at 10⁻¹² and renormalised (a zero radius would make U_i = {0})"],
        ["number of agents N", f"independent, uniform in {{{d.n_min}, …, {d.n_max}}} per sample"],
        ["communication graph", f"{d.graph}: edges (0, 1), then (v − 2, v), (v − 1, v) for v = 2, …, N − 1, "
         "each oriented i → j with i < j (z_k = x_i − x_j)"],
        ["number of samples K", ", ".join(f"{p}: {r.samples}" for p, r in studies.items())],
        ["random numbers", "sample k of a study from numpy SeedSequence(master seed, spawn_key = (problem, k))"],
        ["“95 % area” of Figures 2 and 4", "the pointwise 2.5–97.5 percentile band (numpy's linear percentiles)"],
    ]
    doc.table(["choice the paper leaves open", "value used here"], rows,
              caption="the paper's unspecified choices and the values used")


def bounds_paper(doc: Any, studies: dict[str, Any]) -> None:
    doc.heading("The bounds", 1)
    doc.para(
        "Paper's bounds, as stated: Proposition 1, ‖z‖ → B_δ with δ = Σ_i δ_i (= 1 in this design); "
        "Proposition 2, ‖e‖ ≤ δ / c_2 in Psi when ‖e(0)‖ < c_1 = min_k d_k², with c_2² = Σ_k (d_k² − c_1). "
        "Corrected bound: the bound proven for the same system by nnverify (proof obligations in proofs/, "
        "`nnverify bound` key corrected_bound). Worst case: a certified enclosure [lower, upper] of the largest "
        "error over the invariant set Psi (for formation within the sublevel set ‖e‖ ≤ ‖e(0)‖); lower is "
        "attained by a state found by the search and checked exactly to lie in Psi, upper carries a certificate."
    )
    reached_versus_allowed(doc)
    for p, r in studies.items():
        c = r.counts
        paper = r.column("paper_bound")
        n_inf = int(np.sum(~np.isfinite(paper)))
        doc.para(
            f"{p}: paper bound available for {c['with_paper_bound']} of {r.samples} samples"
            + (f" ({n_inf} without a finite value, e.g. c_2 = 0)" if n_inf else "")
            + f"; corrected bound for {c['with_corrected_bound']}; certified worst case for "
            f"{c['with_worst_case_lower']} (lower) and {c['with_worst_case_upper']} (upper)."
        )


def reached_versus_allowed(doc: Any) -> None:
    """How the study sections compare simulations with bounds (written once, for both studies)."""
    doc.heading("Reached versus allowed", 2)
    doc.para(
        "Each study section compares what the simulations reached (the final error of each run) with what the "
        "invariant set Ψ allows (the certified worst case of the error over Ψ, an enclosure [lower, upper] whose "
        "lower end is the error at a state found by the search and checked exactly to lie in Ψ). Random "
        "trajectories rarely end at the worst equilibria, so a bound can be far above every simulation and still "
        "be violated inside Ψ. An exceedance count k of n counts the samples for which both sides are available; "
        "each comes with its Clopper–Pearson 95 % confidence interval, over all samples and per number of "
        "agents N."
    )


def summary(doc: Any, studies: dict[str, Any], audit: dict[str, Any], a1: dict[str, Any]) -> list[str]:

    doc.heading("Findings", 1)
    items, bad = [], []
    for p, r in studies.items():
        c = r.counts
        v = violations(c)
        bad += [f"{p}: {s}" for s in v]
        e = exceedance_summary(r)
        fp, wp, fl = e["final_exceeds_paper"], e["worst_lower_exceeds_paper"], e["final_exceeds_worst_lower"]
        per_n = ", ".join(f"N = {N}: {x.exceeded}/{x.compared}" for N, x in wp["by_n"].items() if x.compared)
        sym = SYMBOL.get(p, "‖e‖")
        items.append(
            f"**{p}**: the largest final {sym} over {r.samples} simulations is {c['max_final_error']:.4g}; "
            f"{_ex(fp['all'])} samples with a paper bound exceed it (largest ratio {_g(c['max_final_over_paper'])}). "
            f"Over the invariant set, the certified worst case exceeds the paper's bound in {_ex(wp['all'])} samples "
            f"(largest ratio {_g(c['max_worst_lower_over_paper'])}" + (f"; by N: {per_n}" if per_n else "")
            + f"); the median sample ends at {_g(c['median_final_over_worst_lower'])} of its certified worst case."
            + (f" In {_ex(fl['all'])} samples the simulation's end state (itself a point of "
               "Ψ" + (" within the sublevel set ‖e‖ ≤ ‖e(0)‖" if p == "formation" else "")
               + ") has a larger error than the lower end of the enclosure, so there the lower end is not the "
               "largest error over Ψ (the enclosure still holds: the upper end bounds both)."
               if fl["all"].exceeded else "")
        )
    if audit.get("ran"):
        f = audit.get("fails") or []
        items.append(f"**audit**: {len(audit['claims'])} claims decided; fail as stated: "
                     + (", ".join(f) if f else "none") + ".")
        bad += [f"audit: claim {i} fails as stated" for i in f]
        errors = audit.get("errors") or {}
        if errors:  # an obligation that could not be decided is not a pass
            items.append(f"**audit errors**: {len(errors)} claim(s) could not be decided: " + ", ".join(sorted(errors)) + ".")
            bad += [f"audit: claim {i} could not be decided" for i in sorted(errors)]
    elif audit.get("error") and "disabled" not in str(audit.get("error")):
        items.append(f"**audit**: failed to run ({audit['error']}).")
        bad.append(f"audit: failed to run ({audit['error']})")
    else:
        items.append("**audit**: not run (see its section).")
    if not a1.get("a1_all", True):
        bad.append("(A1) fails or was not decided for some action set")
    doc.bullets(items)
    return bad


def _ex(e: Any) -> str:
    """``"k of n (95 % CI lo–hi %)"``."""
    if not e.compared:
        return "0 of 0"
    return f"{e.exceeded} of {e.compared} (95 % CI {format_percent(e.lower)}–{format_percent(e.upper)} %)"


def _g(x: Any) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.3g}"


def distinct_sets(S: Any) -> list[Any]:
    out: list[Any] = []
    for U in S.action_sets:
        if not any(U is V for V in out):
            out.append(U)
    return out


def setup_system(doc: Any, S: Any, studies: dict[str, Any]) -> None:
    doc.heading("Setup", 1)
    r0 = next(iter(studies.values()))
    rows = [
        ["system", S.label], ["agents N, edges M, dimension m", f"{S.n_agents}, {S.n_edges}, {S.dimension}"],
        ["edges", ", ".join(f"({i},{j})" for i, j in S.graph.edges)],
        ["action set sizes", ", ".join(str(U.size) for U in S.action_sets)],
        ["distances d_k", "none (consensus only)" if S.distances is None
         else ", ".join(f"{d:.4g}" for d in S.distances)],
        ["initial states", "random: " + "; ".join(
            f"{p}: around {'the file x0' if S.x0 is not None and p == 'consensus' else 'a realisation of d' if p == 'formation' else 'the origin'}"
            f", scale {r.design.get('scale', 0):.3g}" for p, r in studies.items())],
        ["samples K per study", str(r0.samples)], ["simulation", r0.method],
    ]
    doc.table(["item", "value"], rows, caption="system and Monte Carlo setup")


def system_bounds(S: Any, problems: list[str]) -> dict[str, Any]:

    out: dict[str, Any] = {}
    for p in problems:
        try:
            if p == "consensus":

                out[p] = consensus_bounds(S)
            else:

                r = None
                if S.x0 is not None:
                    r = float(np.linalg.norm(formation_error(S, np.asarray(S.x0, dtype=float))))
                out[p] = formation_bounds(S, initial_error=r)
        except (ImportError, NNVerifyError) as exc:
            out[p] = {"paper_bound": None, "corrected_bound": None,
                      "corrected_reason": f"not computed: {type(exc).__name__}: {exc}"}
    return out


def voronoi_figure(out: Path, seed: int, S: Any) -> Path | None:
    import matplotlib.pyplot as plt


    try:
        if S is None:

            Ssys, _ = sample_system("consensus", 0, seed=seed)
            sets = list(Ssys.action_sets)
            labels = [f"U_{i + 1} (sample 0)" for i in range(len(sets))]
        else:
            sets = [U for U in distinct_sets(S) if U.dimension == 2]
            labels = [f"U_{i + 1}" for i in range(len(sets))]
            if not sets:
                return None
        p = out / "fig_voronoi_cells.png"
        plt.close(plot_voronoi_cells(sets, labels=labels, path=p))
        return p
    except ImportError:
        return None
