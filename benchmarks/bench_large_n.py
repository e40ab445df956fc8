"""Benchmark: certified consensus worst case at large N, modal engine vs today's dense fallback.

Systems: the triangle strip on N agents (edges (i, i+1), (i, i+2)), every U_i the triangle set
of radius 1/N (theta = 0), as in bench_swarm.py. For each N:

* modal engine (:func:`nnverify.bounds.large_n.large_n_worst_case`, K = 1 and K = 2 slow modes):
  certified lower (exact witness in Psi) and upper (exactly verified modal certificate);
* baseline, in the same run: the dense engine (:func:`nnverify.bounds.worst_case.psi_worst_case`,
  "auto"), which above 60 agents falls back to the closed form sqrt(sum_i delta_i^2 / lambda_2)
  for the upper bound and its ascent witness for the lower bound.

Second section (``--part formation``, in benchmarks/bench_large_n_formation.py): the certified
minimally rigid formation bound at large N (:func:`nnverify.bounds.formation_cert.rigid_certificate`).

Times are wall seconds of this process (the machine is shared; load noted). Writes
benchmarks/results/large_n.md and large_n.json (a part not re-run keeps its stored rows). ``--no-dense-above N`` skips the baseline above N
agents (its exact problem set-up, an exact inverse of the grounded Laplacian, takes minutes at
N = 1000).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

from bench_large_n_formation import formation_lines, formation_rows

from nnverify.bounds.large_n import large_n_worst_case
from nnverify.bounds.worst_case import psi_worst_case
from nnverify.loop.graphs import triangle_strip_graph
from nnverify.loop.system import make_system
from nnverify.study.design import triangle_actions

SIZES = (100, 200, 500, 1000)


def strip_system(N: int):
    """Triangle strip on N agents, U_i = triangle set of radius 1/N (theta = 0)."""
    return make_system(triangle_strip_graph(N), triangle_actions(1.0 / N, 0.0), name=f"strip{N}")


def _modal(N: int, K: int) -> dict:
    t0 = time.perf_counter()
    r = large_n_worst_case(strip_system(N), modes=K)
    s = time.perf_counter() - t0
    return {"lower": r.lower, "upper": r.upper, "gap": r.gap, "seconds": s, "leaves": r.leaves, "nodes": r.nodes,
            "lp_solves": r.lp_solves, "stages": {k: round(v, 3) for k, v in r.timings.items()}}


def _dense(N: int) -> dict:
    t0 = time.perf_counter()
    r = psi_worst_case(strip_system(N))
    s = time.perf_counter() - t0
    return {"lower": r.lower, "upper": r.upper, "gap": r.gap, "seconds": s, "method": r.upper_method}


def _consensus_rows(sizes: list[int], no_dense_above: int | None) -> list[dict]:
    large_n_worst_case(strip_system(20))  # warm-up: imports, caches
    rows = []
    for N in sizes:
        row = {"N": N, "modal1": _modal(N, 1), "modal2": _modal(N, 2)}
        if no_dense_above is None or N <= no_dense_above:
            row["dense"] = _dense(N)
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def _consensus_lines(out: dict) -> list[str]:
    rows = out["rows"]
    load0, load1 = out["load_avg_start"], out["load_avg_end"]
    targets = {"N1000_gap_le_1.2": all(r["modal1"]["gap"] <= 1.2 for r in rows if r["N"] == 1000),
               "N1000_under_120s": all(r["modal1"]["seconds"] < 120 for r in rows if r["N"] == 1000)}
    out["targets"] = targets
    lines = [
        "## Certified consensus worst case at large N (modal certificate vs the dense engine's closed-form fallback)",
        "",
        ("Triangle strip, U_i = triangle set of radius 1/N (theta = 0). sup ||z|| over Psi: certified lower (exact "
         "witness in Psi) and upper bounds. Baseline: `psi_worst_case` (\"auto\") in the same run, which above 60 "
         "agents uses the closed form sqrt(sum delta_i^2 / lambda_2) as its upper bound. Wall seconds; "
         f"machine: {out['cpus']} cores, load average {load0[0]:.1f} at start, {load1[0]:.1f} at end (shared)."),
        "",
        ("| N | lower | upper K=1 | gap K=1 | s K=1 | upper K=2 | gap K=2 | s K=2 | baseline upper | baseline gap | "
         "baseline s | upper: baseline / K=1 |"),
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        a, b, d = r["modal1"], r["modal2"], r.get("dense")
        base = (f"{d['upper']:.4f} | {d['gap']:.3f} | {d['seconds']:.1f} | {d['upper'] / a['upper']:.3f}" if d
                else "not run | | | ")
        lines.append(f"| {r['N']} | {max(a['lower'], b['lower']):.4f} | {a['upper']:.4f} | {a['gap']:.3f} | "
                     f"{a['seconds']:.1f} | {b['upper']:.4f} | {b['gap']:.3f} | {b['seconds']:.1f} | {base} |")
    lines += [
        "",
        ("Targets at N = 1000 (K = 1): gap <= 1.2 "
         f"{'met' if targets['N1000_gap_le_1.2'] else 'NOT met'}, under 2 minutes "
         f"{'met' if targets['N1000_under_120s'] else 'NOT met'}."),
        ("Stages of the K = 1 run at the largest N (s): "
         + ", ".join(f"{k} {v}" for k, v in rows[-1]["modal1"]["stages"].items()) + "."),
        "",
    ]
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=["consensus", "formation", "all"], default="all")
    ap.add_argument("--no-dense-above", type=int, default=None)
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--formation-sizes", type=int, nargs="*", default=[100, 300, 1000])
    ap.add_argument("--exact-up-to", type=int, default=100,
                    help="formation: run the exact-elimination baseline up to this many agents")
    args = ap.parse_args(argv)
    res = ROOT / "results"
    res.mkdir(exist_ok=True)
    path = res / "large_n.json"
    out = json.loads(path.read_text()) if path.exists() else {}
    if args.part in ("consensus", "all"):
        load0 = os.getloadavg()
        rows = _consensus_rows(args.sizes, args.no_dense_above)
        out.update({"rows": rows, "load_avg_start": load0, "load_avg_end": os.getloadavg(), "cpus": os.cpu_count()})
    if args.part in ("formation", "all"):
        out["formation"] = formation_rows(args.formation_sizes, args.exact_up_to)
    lines = _consensus_lines(out) if "rows" in out else []
    if "formation" in out:
        lines += formation_lines(out["formation"])
    path.write_text(json.dumps(out, indent=2) + "\n")
    (res / "large_n.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
