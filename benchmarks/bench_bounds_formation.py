"""Benchmark of nnverify.bounds.formation: time of formation_bounds against N, and its gap.

Baseline (same run): naive random search -- 20,000 random states near the realisation, each
tested (float) for Psi ∩ {||e|| <= r}; its best ||e|| is a lower bound only, with no witness
certificate. Ratios: nnverify time / baseline time, and nnverify lower / baseline lower.

Also: the section IV Monte Carlo systems (``nnverify.study.design.draw_sample``) in fast
mode (the Monte Carlo's per-system budget is 30 ms).

Writes benchmarks/results/bounds_formation.md and .json.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

import nnverify.bounds.formation_geom as fb_geom
from nnverify.study.design import circle_points, draw_sample, triangle_actions
from nnverify.bounds.wc_cells import cell_data
from nnverify.bounds.formation import formation_bounds
from nnverify.loop.graphs import Graph, path_graph, triangle_strip_graph
from nnverify.loop.system import make_system


def _system(G, noise, seed):
    rng = np.random.default_rng(seed)
    n = G.n_agents
    shape = circle_points(n)
    t, h = np.array(G.tails), np.array(G.heads)
    d = np.linalg.norm(shape[t] - shape[h], axis=1)
    deltas = rng.dirichlet(np.ones(n))
    acts = [triangle_actions(float(dl), rng.uniform(0, 2 * np.pi)) for dl in deltas]
    return make_system(G, agent_actions=acts, distances=d, x0=shape + noise * rng.standard_normal(shape.shape))


def _baseline(S, rep, samples=20000, seed=0):
    rng = np.random.default_rng(seed)
    F = fb_geom.FormationData(n=S.n_agents, m=2, tails=np.asarray(S.graph.tails), heads=np.asarray(S.graph.heads),
                              B=np.asarray(S.incidence, float), d2=np.asarray(S.distances) ** 2)
    cells = [cell_data(U, where="bench") for U in S.action_sets]
    p, _ = fb_geom.gauss_newton_realisation(F, S.x0.reshape(-1))
    t0 = time.process_time()
    best = 0.0
    r2 = rep.initial_error ** 2
    for scale in (1e-3, 1e-2, 3e-2, 1e-1):
        X = p + scale * rng.standard_normal((samples // 4, p.size))
        Z = X.reshape(len(X), S.n_agents, 2)
        z = Z[:, F.tails] - Z[:, F.heads]
        e = np.einsum("bkm,bkm->bk", z, z) - F.d2
        y = np.einsum("ik,bkm->bim", F.B, z * e[..., None])
        ok = np.einsum("bk,bk->b", e, e) <= r2
        for i, c in enumerate(cells):
            ok &= np.all((-y[:, i, :]) @ c.A.T < c.b, axis=1)
        if ok.any():
            best = max(best, float(np.sqrt(np.max(np.einsum("bk,bk->b", e[ok], e[ok])))))
    return time.process_time() - t0, best


def _time(fn, repeat=3):
    """Best CPU time (process_time: robust on the shared, contended machine) and the result."""
    ts, out = [], None
    for _ in range(repeat):
        t = time.process_time()
        out = fn()
        ts.append(time.process_time() - t)
    return min(ts), out


def main() -> None:
    rows = []
    for family, make in (("path (tree)", path_graph), ("triangle strip (minimally rigid)", triangle_strip_graph)):
        for n in (3, 4, 5, 7, 10, 20, 50, 200):
            for noise in (0.002, 0.05):
                S = _system(make(n), noise, seed=n)
                if n <= 50:
                    formation_bounds(S, effort="fast")  # warm caches/imports
                tf, rf = _time(lambda: formation_bounds(S, effort="fast"), repeat=3 if n <= 50 else 1)
                if n <= 10:
                    tF, rF = _time(lambda: formation_bounds(S, effort="full"), repeat=1)
                else:  # full effort (SLSQP polishing) is not meant for large N; report fast there
                    tF, rF = tf, rf
                tb, lb = _baseline(S, rF) if n <= 50 else (float("nan"), float("nan"))
                rows.append({
                    "family": family, "N": n, "M": S.n_edges, "noise": noise, "r": rF.initial_error,
                    "fast_s": tf, "full_s": tF, "baseline_s": tb,
                    "lower_fast": rf.lower, "lower_full": rF.lower, "upper": rF.upper, "baseline_lower": lb,
                    "gap_full": rF.gap, "corrected": rF.corrected_bound,
                    "certificate": rF.extra["certificate"], "paper_bound": rF.paper_bound,
                    "paper_bound_holds": rF.paper_bound_holds,
                })
                print(rows[-1], flush=True)
    # Monte Carlo systems of section IV
    mc = []
    for k in range(40):
        s = draw_sample("formation", k, seed=0)
        S = make_system(Graph(s.n_agents, s.edges), agent_actions=list(s.action_points), distances=s.distances,
                        x0=s.x0)
        formation_bounds(S, effort="fast")
        t, rep = _time(lambda: formation_bounds(S, effort="fast"), repeat=2)
        mc.append({"N": s.n_agents, "seconds": t, "gap": rep.gap, "certificate": rep.extra["certificate"],
                   "paper_bound_holds": rep.paper_bound_holds})
    out = {"rows": rows, "montecarlo": {
        "samples": len(mc), "median_ms": 1000 * statistics.median(m["seconds"] for m in mc),
        "max_ms": 1000 * max(m["seconds"] for m in mc),
        "p90_ms": 1000 * sorted(m["seconds"] for m in mc)[int(0.9 * len(mc))],
        "certified_corrected": sum(m["certificate"] is not None for m in mc),
        "paper_bound_false": sum(m["paper_bound_holds"] is False for m in mc),
        "paper_bound_true": sum(m["paper_bound_holds"] is True for m in mc)}}
    res = ROOT / "results"
    res.mkdir(exist_ok=True)
    (res / "bounds_formation.json").write_text(json.dumps(out, indent=1, default=str))
    lines = ["## Formation bounds (`formation_bounds`, Proposition 2)", "",
             "Baseline: naive random search (20,000 float states near the realisation, tested for Psi and "
             "||e|| <= r; lower bound only, uncertified). Times are the best of repeated runs on a shared "
             "2-core machine, measured as CPU time (`time.process_time`; wall-clock was 2-4x larger under the "
             "concurrent load of the other sessions); `gap` = certified upper / exactly verified lower (full effort "
             "for N <= 10, fast above).", "",
             "| graph | N | M | noise | r | fast [ms cpu] | full [ms cpu] | baseline [ms cpu] | full/baseline time | lower full | "
             "lower baseline | upper | gap | upper from |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    def g(v, spec=".4g"):
        return "n/a" if v is None or (isinstance(v, float) and v != v) else format(v, spec)

    for r in rows:
        gap = g(r["gap_full"], ".3f")
        lines.append(
            f"| {r['family']} | {r['N']} | {r['M']} | {r['noise']} | {r['r']:.3g} | {1000 * r['fast_s']:.1f} | "
            f"{1000 * r['full_s']:.1f} | {g(1000 * r['baseline_s'], '.1f')} | {g(r['full_s'] / r['baseline_s'], '.2f')} | "
            f"{g(r['lower_full'])} | {g(r['baseline_lower'])} | {g(r['upper'])} | {gap} | "
            f"{r['certificate'] or 'r (sublevel)'} |")
    m = out["montecarlo"]
    lines += ["", f"Section IV Monte Carlo systems (N = 3..7, Henneberg graphs on the unit circle, triangle sets, "
                  f"sum delta_i = 1), fast mode, {m['samples']} samples: median {m['median_ms']:.1f} ms, "
                  f"90th percentile {m['p90_ms']:.1f} ms, max {m['max_ms']:.1f} ms per system; corrected bound "
                  f"certified for {m['certified_corrected']}; paper_bound_holds false for {m['paper_bound_false']}, "
                  f"true for {m['paper_bound_true']}.", ""]
    (res / "bounds_formation.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
