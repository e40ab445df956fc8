"""Benchmark: delta of (eq:bndVoronoi) -- nnverify float and exact paths against baselines.

Baselines, measured in the same run on the same inputs:
* ``scipy.spatial.Voronoi`` of U, vertices of the region of 0, max norm;
* ``scipy.spatial.HalfspaceIntersection`` of {<u_j, x> <= ||u_j||^2/2} with interior point 0.

Inputs: U = {0} + p points uniform in the unit ball of R^m (seeded), and a 2-D "circle" stress
set (every point on the hull of Q).  Times are the best of ``--repeat`` runs (fresh action set
each run, so no cache is reused).  Writes benchmarks/results/delta.md and delta.json.

Run:  .venv/bin/python benchmarks/bench_delta.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from nnverify.actionset import action_set
from nnverify.certificates import verify_delta_certificate
from nnverify.voronoi import delta

RESULTS = Path(__file__).resolve().parent / "results"


def ball(p: int, m: int, rng) -> np.ndarray:
    X = rng.normal(size=(p, m))
    X /= np.linalg.norm(X, axis=1)[:, None]
    X *= rng.random(p)[:, None] ** (1.0 / m)
    return np.vstack([np.zeros(m), X])


def circle(p: int, rng) -> np.ndarray:
    t = np.sort(rng.random(p)) * 2 * np.pi
    return np.vstack([[0.0, 0.0], np.column_stack([np.cos(t), np.sin(t)])])


def base_voronoi(X: np.ndarray) -> float:
    from scipy.spatial import Voronoi

    vor = Voronoi(X)
    reg = vor.regions[vor.point_region[0]]
    if -1 in reg or not reg:
        raise RuntimeError("unbounded region")
    V = vor.vertices[reg]
    return float(np.sqrt((V**2).sum(axis=1).max()))


def base_halfspace(X: np.ndarray) -> float:
    from scipy.spatial import HalfspaceIntersection

    P = X[1:]
    hs = np.hstack([P, -0.5 * (P**2).sum(axis=1)[:, None]])
    hi = HalfspaceIntersection(hs, np.zeros(X.shape[1]))
    V = hi.intersections
    return float(np.sqrt((V**2).sum(axis=1).max()))


def best_time(fn, make, repeat: int):
    best, out = float("inf"), None
    for _ in range(repeat):
        arg = make()
        t = time.perf_counter()
        out = fn(arg)
        best = min(best, time.perf_counter() - t)
    return best, out


def run_case(label: str, X: np.ndarray, repeat: int, *, verify: bool) -> dict:
    row: dict = {"case": label, "p": int(X.shape[0] - 1), "m": int(X.shape[1])}
    t_vor, d_vor = best_time(base_voronoi, lambda: X, repeat)
    t_hs, d_hs = best_time(base_halfspace, lambda: X, repeat)
    t_f, r_f = best_time(lambda U: delta(U), lambda: action_set(X), repeat)
    t_e, r_e = best_time(lambda U: delta(U, exact=True), lambda: action_set(X), repeat)
    row.update(
        t_voronoi=t_vor, t_halfspace=t_hs, t_float=t_f, t_exact=t_e,
        delta_voronoi=d_vor, delta_halfspace=d_hs, delta_float=r_f.value, delta_exact=r_e.value,
        float_agrees=r_e.float_agrees, n_vertices=len(r_e.vertices),
    )
    if verify:
        t = time.perf_counter()
        v = verify_delta_certificate(action_set(X), r_e.certificate)
        row["t_verify"] = time.perf_counter() - t
        assert v == r_e.value_sq_exact
    for k in ("delta_voronoi", "delta_halfspace", "delta_float"):
        assert abs(row[k] - r_e.value) <= 1e-9 * r_e.value, (label, k, row[k], r_e.value)
    return row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller sizes, one repetition")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    rep = 1 if args.quick else args.repeat
    sizes2 = [10**2, 10**3, 10**4] if args.quick else [10**2, 10**3, 10**4, 10**5]
    rows = []
    for p in sizes2:
        rows.append(run_case("ball", ball(p, 2, rng), rep, verify=True))
    for p in ([10**3] if args.quick else [10**3, 10**4]):
        rows.append(run_case("circle", circle(p, rng), rep, verify=True))
    for m in (3, 4, 5, 6):
        rows.append(run_case("ball", ball(10**3, m, rng), rep, verify=True))
    if not args.quick:
        rows.append(run_case("ball", ball(10**4, 3, rng), rep, verify=True))
    for r in rows:
        r["float_over_halfspace"] = r["t_float"] / r["t_halfspace"]
        r["float_over_voronoi"] = r["t_float"] / r["t_voronoi"]
        r["exact_over_float"] = r["t_exact"] / r["t_float"]
    RESULTS.mkdir(exist_ok=True)
    meta = {"seed": args.seed, "repeat": rep, "python": platform.python_version(), "machine": platform.machine()}
    (RESULTS / "delta.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    lines = [
        "## delta (Voronoi cell radius): float and exact vs scipy baselines",
        "",
        f"Best of {rep} runs, seed {args.seed}. Baselines: `scipy.spatial.Voronoi` (region of 0) and",
        "`scipy.spatial.HalfspaceIntersection` (interior point 0). Ratios < 1 mean nnverify is faster.",
        "Exact = rational arithmetic with the completeness certificate built; verify = the independent",
        "exact checker on that certificate.",
        "",
        "| case | m | p | Voronoi s | Halfspace s | float s | exact s | verify s | float/Halfspace | float/Voronoi | exact/float | vertices | float hull right |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['m']} | {r['p']} | {r['t_voronoi']:.4f} | {r['t_halfspace']:.4f} | {r['t_float']:.4f} | "
            f"{r['t_exact']:.4f} | {r.get('t_verify', float('nan')):.4f} | {r['float_over_halfspace']:.2f} | "
            f"{r['float_over_voronoi']:.3f} | {r['exact_over_float']:.1f} | {r['n_vertices']} | {r['float_agrees']} |"
        )
    (RESULTS / "delta.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
