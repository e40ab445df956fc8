"""Benchmark: assumption (A1) -- exact certified decision vs float LPs and a Qhull baseline.

Inputs: U = {0} + p points uniform in the unit ball of R^m (seeded), plus two 2-D stress sets
whose 0 lies 1e-13 inside / exactly on the boundary of conv(U).  Every set is decided

* by the baseline ``scipy.spatial.ConvexHull`` of the nonzero points: (A1) iff every facet
  offset is negative (0 strictly inside) -- a float verdict without certificate;
* by the separation LP alone (HiGHS via scipy, and cvxpy + Clarabel): float verdict;
* by ``check_a1(U, exact=True, margin=False)`` with either solver: exact verdict with an
  inclusion-minimal spanning subset or a Farkas direction, each established in exact
  arithmetic (floats read as their binary values);
* ``verify_a1``: the independent exact re-check of that certificate.

Times are the best of ``--repeat`` runs.  Writes benchmarks/results/a1.md and a1.json.

Run:  .venv/bin/python benchmarks/bench_a1.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from nnverify.geometry.actionset import action_set
from nnverify.geometry.assumption import check_a1, verify_a1
from nnverify.geometry.assumption_lp import separation_lp

RESULTS = Path(__file__).resolve().parent / "results"


def ball(p: int, m: int, rng) -> np.ndarray:
    X = rng.normal(size=(p, m))
    X /= np.linalg.norm(X, axis=1)[:, None]
    X *= rng.random(p)[:, None] ** (1.0 / m)
    return np.vstack([np.zeros(m), X])


def boundary(p: int, offset: float, rng) -> np.ndarray:
    """Upper half disc with (+-1, 0) and one point (0, -offset): 0 is `offset` inside (or on)."""
    t = rng.random(p - 3) * np.pi
    X = np.column_stack([np.cos(t), np.sin(t)]) * rng.random(p - 3)[:, None]
    return np.vstack([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, -offset], X])


def hull_verdict(X: np.ndarray) -> bool:
    from scipy.spatial import ConvexHull

    try:
        h = ConvexHull(X[1:])
    except Exception:  # noqa: BLE001 - Qhull precision errors: the baseline gives no answer
        return False
    return bool(np.all(h.equations[:, -1] < 0))


def best(fn, repeat: int):
    t_best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


def run_case(label: str, X: np.ndarray, repeat: int, expect: bool | None = None) -> dict:
    U = action_set(X, exact=False)
    P = U.points[1:]
    t_hull, v_hull = best(lambda: hull_verdict(X), repeat)
    t_h, lp_h = best(lambda: separation_lp(P, solver="highs"), repeat)
    t_c, lp_c = best(lambda: separation_lp(P, solver="cvxpy"), repeat)
    t_eh, r_h = best(lambda: check_a1(U, exact=True, solver="highs", margin=False), repeat)
    t_ec, r_c = best(lambda: check_a1(U, exact=True, solver="cvxpy", margin=False), repeat)
    t_v, ok = best(lambda: verify_a1(U, r_h), repeat)
    assert ok and verify_a1(U, r_c) and r_h.holds == r_c.holds
    if expect is not None:
        assert r_h.holds is expect, label
    return {
        "case": label, "m": int(X.shape[1]), "p": int(X.shape[0] - 1),
        "a1_exact": r_h.holds, "hull_verdict": v_hull, "lp_verdict_highs": lp_h.value < 0.5,
        "lp_verdict_cvxpy": lp_c.value < 0.5, "spanning": len(r_h.spanning_subset or ()),
        "method": r_h.certificate.method,
        "hull_s": t_hull, "lp_highs_s": t_h, "lp_cvxpy_s": t_c, "exact_highs_s": t_eh, "exact_cvxpy_s": t_ec,
        "verify_s": t_v, "cvxpy_over_highs_lp": t_c / t_h, "exact_over_hull": t_eh / t_hull,
        "exact_over_lp": t_eh / t_h,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    repeat = 1 if args.quick else args.repeat
    rng = np.random.default_rng(args.seed)
    sizes = [100, 1000, 10_000] + ([] if args.quick else [100_000])
    cases = [(f"ball", ball(p, 2, rng), None) for p in sizes]
    cases += [("ball", ball(1000, m, rng), None) for m in (3, 4, 5, 6)]
    cases += [("boundary +1e-13", boundary(1000, 1e-13, rng), True), ("boundary 0", boundary(1000, 0.0, rng), False)]
    rows = []
    for label, X, expect in cases:
        r = run_case(label, X, repeat, expect)
        rows.append(r)
        print(json.dumps(r), flush=True)
    RESULTS.mkdir(exist_ok=True)
    meta = {"seed": args.seed, "repeat": repeat, "cores": os.cpu_count(), "python": platform.python_version()}
    (RESULTS / "a1.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    lines = [
        "## (A1): exact certified decision vs float LPs and a Qhull baseline",
        "",
        f"Best of {repeat} runs, seed {args.seed}. Baseline: `scipy.spatial.ConvexHull` of the nonzero "
        "actions, (A1) iff every facet offset is < 0 (float verdict, no certificate). LP = the separation "
        "LP alone (float verdict). Exact = `check_a1(U, exact=True, margin=False)`: exact verdict plus an "
        "inclusion-minimal spanning subset or a Farkas direction established in exact arithmetic; verify = "
        "the independent exact checker. The margin (core-B's exact polar) is not included.",
        "",
        "| case | m | p | (A1) exact | Qhull says | LP says | Qhull s | HiGHS LP s | cvxpy LP s | exact (HiGHS) s "
        "| exact (cvxpy) s | verify s | cvxpy/HiGHS LP | exact/Qhull | exact/LP | |V| | method |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['m']} | {r['p']} | {r['a1_exact']} | {r['hull_verdict']} | {r['lp_verdict_highs']} | "
            f"{r['hull_s']:.4f} | {r['lp_highs_s']:.4f} | {r['lp_cvxpy_s']:.4f} | {r['exact_highs_s']:.4f} | "
            f"{r['exact_cvxpy_s']:.4f} | {r['verify_s']:.4f} | {r['cvxpy_over_highs_lp']:.2f} | "
            f"{r['exact_over_hull']:.2f} | {r['exact_over_lp']:.2f} | {r['spanning']} | {r['method']} |")
    lines.append("")
    faster_lp = sum(r["lp_highs_s"] <= r["lp_cvxpy_s"] for r in rows)
    faster_exact = sum(r["exact_highs_s"] <= r["exact_cvxpy_s"] for r in rows)
    lines.append(f"HiGHS was faster than cvxpy + Clarabel for the bare separation LP in {faster_lp} of {len(rows)} "
                 f"rows and for the whole exact decision in {faster_exact} of {len(rows)} rows (cvxpy re-compiles "
                 "every small LP of the subset search); `solver=\"auto\"` therefore picks HiGHS. On the boundary "
                 "rows the float verdicts (Qhull, LP) cannot be trusted; the exact column is the arbiter "
                 "(asserted by the script).")
    (RESULTS / "a1.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
