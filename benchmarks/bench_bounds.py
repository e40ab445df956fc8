"""Benchmark of `bound` (consensus): time against N and the certified gap upper/lower.

Systems as in the paper's Monte Carlo study (2-D, triangle action sets of radius delta_i rotated
by random theta_i, sum delta_i = 1, rigid triangle-strip graphs), N = 3..200. Baseline measured
in the same run: the closed-form corrected bound (spectral certificate) with the same certified
witness, i.e. mode "fast"; ratios compare the full engine ("auto": enumeration / Shor+RLT SDP /
branch-and-bound) with it. Targets (issue 4): gap <= 1.05 for N <= 7 in under 1 s each; a valid
enclosure for N = 200 in under a minute.

Run: ``.venv/bin/python benchmarks/bench_bounds.py [--quick]``; writes
``benchmarks/results/bounds.md`` and ``bounds.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "results"


def paper_system(n: int, rng: np.random.Generator):
    from nnverify.loop.graphs import triangle_strip_graph
    from nnverify.loop.system import make_system

    d = rng.dirichlet(np.ones(n))
    sets = []
    for i in range(n):
        th = rng.uniform(0, 2 * np.pi)
        sets.append([[0.0, 0.0]] + [[d[i] * np.sin(a + th), d[i] * np.cos(a + th)]
                                    for a in (0, 2 * np.pi / 3, 4 * np.pi / 3)])
    return make_system(triangle_strip_graph(n), agent_actions=sets)


def run(sizes, reps: int, seed: int) -> list[dict]:
    from nnverify.bounds.consensus import consensus_bounds
    from nnverify.bounds.worst_case import verify_worst_case

    rng = np.random.default_rng(seed)
    consensus_bounds(paper_system(4, np.random.default_rng(99)))  # warm imports (enumeration)
    consensus_bounds(paper_system(6, np.random.default_rng(99)))  # warm imports (cvxpy, SDP)
    rows = []
    for n in sizes:
        for r in range(reps if n <= 20 else 1):
            S = paper_system(n, rng)
            t0 = time.perf_counter()
            fast = consensus_bounds(S, mode="fast")
            t_fast = time.perf_counter() - t0
            t0, c0 = time.perf_counter(), time.process_time()
            full = consensus_bounds(S, mode="auto")
            t_full, c_full = time.perf_counter() - t0, time.process_time() - c0
            t0 = time.perf_counter()
            verify_worst_case(S, full.result)
            t_ver = time.perf_counter() - t0
            wf, wa = fast.worst_case, full.worst_case
            rows.append({
                "N": n, "rep": r, "edges": S.n_edges,
                "fast_s": t_fast, "auto_s": t_full, "auto_cpu_s": c_full, "verify_s": t_ver,
                "lower": wa["lower"], "upper": wa["upper"],
                "gap_auto": wa["upper"] / wa["lower"], "gap_fast": wf["upper"] / wf["lower"],
                "method": full.as_json()["worst_case_method"],
                "paper_bound": full.paper_bound, "corrected_bound": full.corrected_bound,
                "paper_bound_holds": full.paper_bound_holds,
            })
            print(f"N={n:4d} rep={r} auto {t_full:7.3f}s fast {t_fast:6.3f}s gap {rows[-1]['gap_auto']:.4f} "
                  f"(fast {rows[-1]['gap_fast']:.3f}) via {rows[-1]['method']}", flush=True)
    return rows


def _load() -> str:
    try:
        import os

        return f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    except OSError:
        return "unknown"


def write(rows: list[dict], seed: int, compared: dict | None = None) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "bounds.json").write_text(json.dumps({"seed": seed, "machine": platform.platform(), "rows": rows,
                                                 "against_003a63b": compared}, indent=1))
    by = {}
    for r in rows:
        by.setdefault(r["N"], []).append(r)
    lines = [
        "## bounds (consensus worst case over Psi): time and certified gap vs N",
        "",
        f"Seed {seed}; paper-like systems (triangle sets, sum delta_i = 1, triangle-strip graphs, 2-D).",
        "Baseline in the same run: mode `fast` (closed-form corrected bound as the certified upper, ascent",
        "witness). `auto` = exact enumeration / Shor+RLT SDP (Clarabel, exact re-verified) / branch-and-bound.",
        "Gap = certified upper / certified lower (1 = exact). Times are seconds per system (max over reps);",
        f"wall time depends on the machine's load (load average {_load()} when written), CPU time less so.",
        "",
        "| N | reps | auto wall s (max) | auto CPU s (max) | fast wall s (max) | verify s | gap auto (max) | gap fast (max) | gap fast / gap auto | method(s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, rs in sorted(by.items()):
        ga = max(r["gap_auto"] for r in rs)
        gf = max(r["gap_fast"] for r in rs)
        lines.append(f"| {n} | {len(rs)} | {max(r['auto_s'] for r in rs):.3f} | {max(r['auto_cpu_s'] for r in rs):.3f} | "
                     f"{max(r['fast_s'] for r in rs):.3f} | "
                     f"{max(r['verify_s'] for r in rs):.3f} | {ga:.4f} | {gf:.3f} | {gf / ga:.2f} | "
                     f"{', '.join(sorted({r['method'] for r in rs}))} |")
    small = [r for r in rows if r["N"] <= 7]
    big = [r for r in rows if r["N"] == max(by)]
    lines += ["",
              f"Targets: N <= 7 gap <= 1.05 in < 1 s: worst gap {max(r['gap_auto'] for r in small):.4f}, worst time "
              f"{max(r['auto_s'] for r in small):.3f} s; N = {max(by)} valid enclosure in "
              f"{max(r['auto_s'] for r in big):.1f} s (gap {max(r['gap_auto'] for r in big):.3f}).", ""]
    if compared is not None:
        from bench_bounds_compare import section

        lines += section(compared, _load())
    (OUT / "bounds.md").write_text("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-compare", action="store_true", help="skip the side-by-side run against commit 003a63b")
    a = ap.parse_args()
    sizes = [3, 5, 7, 20, 50] if a.quick else [3, 4, 5, 6, 7, 10, 20, 50, 100, 200]
    compared = None
    if not a.no_compare:
        import sys

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from bench_bounds_compare import compare

        compared = compare()
    rows = run(sizes, reps=3 if a.quick else 5, seed=a.seed)
    write(rows, a.seed, compared)


if __name__ == "__main__":
    main()
