"""The sweep's table (Markdown + JSON) and figures of bound tightness and exceedances."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from nnverify.errors import InvalidInput
from nnverify.study.figures import _finish, _plt
from nnverify.study.sweep import SweepResult

__all__ = ["plot_sweep_exceedances", "plot_sweep_tightness", "sweep_markdown", "write_sweep"]

_EXCEED = ("final_exceeds_paper", "final_exceeds_corrected", "final_exceeds_worst_upper",
           "worst_lower_exceeds_paper", "worst_upper_exceeds_paper")


def _g(x: float | None) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.4g}"


def sweep_markdown(r: SweepResult) -> str:
    """A Markdown section: one row per cell, ratios to the paper's bound sum_i delta_i."""
    lines = [
        "## Sweep: bound tightness and exceedances", "",
        f"{len(r.cells)} cells, {r.samples} samples each, seed {r.seed}, nnverify {r.version}, "
        f"{r.seconds:.1f} s on {r.workers} workers. Ratios are to the paper's bound sum_i delta_i "
        "(Proposition 1): the largest simulated final ||z||, the corrected bound "
        "sqrt(sum delta_i^2 / lambda_2) and the certified worst case [lower, upper] of ||z|| over Psi "
        "('–': not computed, see the notes).", "",
        "| N | graph | r_i | U_i | final/paper | corrected/paper | worst lower/paper | worst upper/paper "
        "| final > paper | final > corrected | worst lower > paper | note |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in r.cells:
        q, k = c.ratios(), c.counts
        note = "paper + corrected only" if not c.worst_case else ("; ".join(c.violations) or "")
        lines.append(
            f"| {c.n_agents} | {c.family} | {c.distribution} | {c.shape} | {_g(q['final_over_paper'])} "
            f"| {_g(q['corrected_over_paper'])} | {_g(q['worst_lower_over_paper'])} | "
            f"{_g(q['worst_upper_over_paper'])} | {k['final_exceeds_paper']}/{c.samples} | "
            f"{k['final_exceeds_corrected']}/{c.samples} | {k['worst_lower_exceeds_paper']}/{c.samples} | {note} |")
    if r.skipped:
        lines += ["", "Skipped cells: " + "; ".join(r.skipped) + "."]
    lines += ["", "Verdict: " + ("no sample exceeds a bound." if r.holds else
                                 f"{sum(bool(c.violations) for c in r.cells)} cells with a sample or a certified "
                                 "worst case above a bound (see the table).")]
    return "\n".join(lines) + "\n"


def plot_sweep_tightness(r: SweepResult, path: str | Path | None = None, *, dpi: int = 120) -> Any:
    """Ratios to the paper's bound against N, one panel per quantity, one marker per family."""
    plt = _plt()
    quantities = (("final_over_paper", "max simulated final ||z||"), ("corrected_over_paper", "corrected bound"),
                  ("worst_upper_over_paper", "certified worst-case upper"))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    fams = sorted({c.family for c in r.cells})
    marks = dict(zip(fams, "osD^vx"))
    for ax, (key, title) in zip(axes, quantities):
        for fam in fams:
            pts = [(c.n_agents, c.ratios()[key]) for c in r.cells if c.family == fam and c.ratios()[key] is not None]
            if pts:
                x, y = np.array(pts, dtype=float).T
                ax.scatter(x * np.exp(0.04 * (fams.index(fam) - 2)), y, marker=marks[fam], label=fam, alpha=0.7)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_xscale("log")
        ns = sorted({c.n_agents for c in r.cells})
        ax.set_xticks(ns, [str(n) for n in ns])
        ax.minorticks_off()
        ax.set_xlabel("N (agents)")
        ax.set_title(f"{title} / paper bound")
    axes[0].set_ylabel("ratio to sum_i delta_i")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return _finish(fig, path, dpi)


def plot_sweep_exceedances(r: SweepResult, path: str | Path | None = None, *, dpi: int = 120) -> Any:
    """Exceedance counts summed over the cells of each N."""
    plt = _plt()
    ns = sorted({c.n_agents for c in r.cells})
    fig, ax = plt.subplots(figsize=(8, 4))
    width = 0.8 / len(_EXCEED)
    for j, key in enumerate(_EXCEED):
        y = [sum(c.counts[key] for c in r.cells if c.n_agents == n) for n in ns]
        ax.bar(np.arange(len(ns)) + (j - len(_EXCEED) / 2 + 0.5) * width, y, width, label=key.replace("_", " "))
    tot = [sum(c.samples for c in r.cells if c.n_agents == n) for n in ns]
    ax.set_xticks(np.arange(len(ns)), [f"N={n}\n({t} samples)" for n, t in zip(ns, tot)])
    ax.set_ylabel("count")
    ax.set_title("exceedances per N (summed over cells)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _finish(fig, path, dpi)


def write_sweep(r: SweepResult, out: str | Path) -> dict[str, Path]:
    """Write sweep.md, sweep.json, tightness.png and exceedances.png into the folder ``out``."""
    d = Path(out)
    if d.exists() and not d.is_dir():
        raise InvalidInput(f"{d}: exists and is not a folder")
    d.mkdir(parents=True, exist_ok=True)
    paths = {"markdown": d / "sweep.md", "json": d / "sweep.json", "tightness": d / "tightness.png",
             "exceedances": d / "exceedances.png"}
    paths["markdown"].write_text(sweep_markdown(r), encoding="utf-8")
    paths["json"].write_text(json.dumps(r.as_json(), indent=1) + "\n", encoding="utf-8")
    plt = _plt()
    plt.close(plot_sweep_tightness(r, paths["tightness"]))
    plt.close(plot_sweep_exceedances(r, paths["exceedances"]))
    return paths
