"""Trade-off curves: delta / margin against p, the error-vs-cost frontier of a system, their
figure and table, and the "how to improve this design" text a report can include.

Figures follow the conventions of the study's figures (matplotlib with the Agg backend imported
lazily, a PNG written when ``path`` is given, the Figure returned).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nnverify.design._types import ParetoCurve
from nnverify.design.budget import design_budgets, upper_end
from nnverify.design.single import design_action_set
from nnverify.errors import InvalidInput
from nnverify.geometry.assumption import check_a1
from nnverify.geometry.voronoi import delta
from nnverify.loop.system import System
from nnverify.tolerances import DESIGN_IMPROVE_RTOL

__all__ = ["Improvement", "improvement_facts", "improvement_section", "pareto_budget", "pareto_ratio", "plot_pareto", "ratio_table"]


def pareto_ratio(m: int, *, max_p: int = 32, min_p: int | None = None, seed: int = 0, starts: int = 2,
                 iterations: int = 100) -> ParetoCurve:
    """Best certified delta / margin and the proven lower bound for p = m + 1 .. ``max_p``.

    Each row is a :func:`~nnverify.design.single.design_action_set` result (certified exactly).
    """
    lo = m + 1 if min_p is None else min_p
    if not isinstance(max_p, int) or max_p < lo:
        raise InvalidInput(f"--max-p must be an integer >= {lo}, got {max_p!r}")
    rows = []
    for p in range(lo, max_p + 1):
        if m == 1 and p != 2:
            continue
        r = design_action_set(m, p, seed=seed, starts=starts, iterations=iterations)
        assert r.lower_bound is not None  # no kept actions: the equal-norm bound applies
        rows.append({"p": p, "ratio": r.ratio, "ratio_exact": str(r.ratio_exact),
                     "lower_bound": r.lower_bound.value, "lower_bound_method": r.lower_bound.method,
                     "gap": r.gap, "optimal": r.optimal, "source": r.source, "certified": r.certified})
    return ParetoCurve(dimension=m, rows=rows, kind="ratio")


def pareto_budget(S: System, *, problem: str = "consensus", initial_error: Any = None,
                  factors: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0)) -> ParetoCurve:
    """Error-vs-cost frontier of a system: budgets designed for targets eps = f * u0.

    u0 is the certified worst-case upper end of the system as given; for each factor f the
    per-agent scales of :func:`~nnverify.design.budget.design_budgets` are certified below f u0.
    The fineness cost is sum_i 1/delta_i (and max_i 1/delta_i).
    """
    if not isinstance(S, System):
        raise InvalidInput(f"pareto_budget: expected a System, got {type(S).__name__}")
    u0, _ = upper_end(S, problem, initial_error)
    if not np.isfinite(u0):
        raise InvalidInput("pareto_budget: the system has no certified worst-case upper end to start from")
    rows = []
    for f in factors:
        r = design_budgets(S, f * u0, problem=problem, initial_error=initial_error)
        d = np.asarray(r.delta_i, dtype=float)
        rows.append({"target": r.target, "certified_upper": r.certified_upper,
                     "cost_sum": float(np.sum(1.0 / d)), "cost_max": float(np.max(1.0 / d)),
                     "delta_i": r.delta_i})
    return ParetoCurve(dimension=S.dimension, rows=rows, kind="budget")


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_pareto(curve: ParetoCurve, *, path: str | Path | None = None, dpi: int = 130):
    """Figure of a :class:`ParetoCurve` (PNG at ``path`` when given); returns the Figure.

    kind "ratio": certified delta / margin of the best design and the proven lower bound
    against p; kind "budget": certified worst-case error against the fineness cost.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    if curve.kind == "ratio":
        p = [r["p"] for r in curve.rows]
        ax.plot(p, [r["ratio"] for r in curve.rows], "o-", color="tab:blue", label="designed (certified)")
        ax.plot(p, [r["lower_bound"] for r in curve.rows], "--", color="black", label="proven lower bound")
        opt = [r for r in curve.rows if r["optimal"]]
        if opt:
            ax.plot([r["p"] for r in opt], [r["ratio"] for r in opt], "s", color="tab:green", mfc="none",
                    ms=9, label="proven optimal")
        ax.set_xlabel("number of nonzero actions p")
        ax.set_ylabel("delta / margin")
        ax.set_yscale("log")
        ax.set_title(f"Action-set design in R^{curve.dimension}")
    else:
        c = [r["cost_sum"] for r in curve.rows]
        ax.plot(c, [r["certified_upper"] for r in curve.rows], "o-", color="tab:purple",
                label="certified worst-case error")
        ax.plot(c, [r["target"] for r in curve.rows], ":", color="gray", label="target")
        ax.set_xlabel("fineness cost sum_i 1/delta_i")
        ax.set_ylabel("error bound")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title("Error-vs-cost frontier")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if path is not None:
        pth = Path(path)
        if not pth.parent.is_dir():
            raise InvalidInput(f"figure: folder {pth.parent} does not exist")
        fig.savefig(pth, dpi=dpi, bbox_inches="tight")
    return fig


def ratio_table(curve: ParetoCurve) -> str:
    """Markdown table of a :class:`ParetoCurve`."""
    if curve.kind == "ratio":
        lines = ["| p | delta / margin (certified) | proven lower bound | gap | optimal | design |",
                 "|---|---|---|---|---|---|"]
        for r in curve.rows:
            lines.append(f"| {r['p']} | {r['ratio']:.10g} | {r['lower_bound']:.10g} | {r['gap']:.1e} | "
                         f"{'yes' if r['optimal'] else 'not proven'} | {r['source']} |")
    else:
        lines = ["| target eps | certified worst case | cost sum 1/delta_i | cost max 1/delta_i |",
                 "|---|---|---|---|"]
        for r in curve.rows:
            lines.append(f"| {r['target']:.6g} | {r['certified_upper']:.6g} | {r['cost_sum']:.6g} | {r['cost_max']:.6g} |")
    return "\n".join(lines)


@dataclass(frozen=True)
class Improvement:
    """What :func:`improvement_facts` found for a user's system: one sentence per distinct action
    set (its delta / margin against the best certified design with the same p and the proven lower
    bound), and the delta / margin-against-p curve with its figure when one was asked for."""

    bullets: list[str]
    curve: ParetoCurve | None = None
    figure: Path | None = None


def improvement_facts(S: System, *, seed: int = 0, starts: int = 2, iterations: int = 100,
                      figure: str | Path | None = None, max_p: int = 12) -> Improvement:
    """The facts of the "How to improve this design" section for a user's system.

    For each distinct action set of ``S`` (p nonzero actions in R^m): its delta / margin of
    (eq:defCv) and (A1) (exact engines), the best certified design with the same p, the proven
    lower bound, and the designed actions; with ``figure`` a PNG of delta / margin against p (up
    to ``max_p``) is written.
    """
    if not isinstance(S, System):
        raise InvalidInput(f"improvement_section: expected a System, got {type(S).__name__}")
    bullets: list[str] = []
    seen: set[int] = set()
    for i, U in enumerate(S.action_sets):
        if id(U) in seen:
            continue
        seen.add(id(U))
        m, p = U.dimension, U.size - 1
        a1 = check_a1(U)
        if not a1.holds:
            bullets.append(f"agent {i}: (A1) fails, so delta is unbounded; any design below repairs it.")
            continue
        cur = float(delta(U, exact=U.is_exact).value) / float(a1.margin)
        if m == 1 and p != 2:
            continue
        r = design_action_set(m, p, seed=seed, starts=starts, iterations=iterations)
        if r.lower_bound is None:  # no kept actions, so the equal-norm bound applies; never silent
            raise InvalidInput(f"improvement_section: no proven lower bound for m = {m}, p = {p}")
        better = cur > r.ratio * (1 + DESIGN_IMPROVE_RTOL)
        bullets.append(
            f"agent {i} (and those sharing its set): delta / margin = {cur:.6g} with {p} actions; "
            f"the designed set of {p} actions of one norm reaches {r.ratio:.6g} (certified; "
            f"proven lower bound {r.lower_bound.value:.6g}{', optimal' if r.optimal else ''}). "
            + ("Replacing the set by it (scaled to the same margin) shrinks delta by "
               f"{100 * (1 - r.ratio / cur):.1f} % at the same authority." if better
               else "Your set is already as good as the designed one.")
            + " Designed actions: " + "; ".join("(" + ", ".join(a) + ")" for a in r.actions[1:]))
    if figure is None:
        return Improvement(bullets)
    curve = pareto_ratio(S.dimension, max_p=max(max_p, S.dimension + 1), seed=seed, starts=starts,
                         iterations=iterations)
    plot_pareto(curve, path=figure)
    return Improvement(bullets, curve, Path(figure))


def improvement_section(S: System, *, seed: int = 0, starts: int = 2, iterations: int = 100,
                        figure: str | Path | None = None, max_p: int = 12) -> str:
    """Markdown "How to improve this design" section for a user's system (see
    :func:`improvement_facts`; with ``figure`` the PNG is written and linked)."""
    facts = improvement_facts(S, seed=seed, starts=starts, iterations=iterations, figure=figure, max_p=max_p)
    out = ["## How to improve this design", ""] + [f"- {b}" for b in facts.bullets]
    if facts.curve is not None and facts.figure is not None:
        out += ["", f"![delta / margin against p]({facts.figure.name})", "", ratio_table(facts.curve)]
    return "\n".join(out) + "\n"
