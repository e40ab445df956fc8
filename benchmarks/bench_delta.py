"""Benchmark: delta of (eq:bndVoronoi) -- nnverify float and exact paths against baselines.

Baselines, measured in the same run on the same inputs:
* ``scipy.spatial.Voronoi`` of U, vertices of the region of 0, max norm;
* ``scipy.spatial.HalfspaceIntersection`` of {<u_j, x> <= ||u_j||^2/2} with interior point 0.

Inputs: U = {0} + p points uniform in the unit ball of R^m (seeded), and a 2-D "circle" stress
set (every point on the hull of Q).  Times are the best of several interleaved rounds (fresh action set
each run, so no cache is reused).  Rounds interleave the four methods, so machine load affects
baselines and nnverify alike.  Writes benchmarks/results/delta.md and delta.json.

Run:  .venv/bin/python benchmarks/bench_delta.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from nnverify.geometry.actionset import action_set
from nnverify.geometry.voronoi import verify_delta_certificate
from nnverify.geometry.voronoi import delta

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


def run_case(label: str, X: np.ndarray, repeat: int, *, verify: bool) -> dict:
    """Interleaved timing: every round runs all four methods once (rotating order), so load
    spikes hit baselines and nnverify alike; the best time per method is kept.  Cheap cases get
    up to ``5 * repeat`` rounds (about 2 s of work), a method slower than 5 s runs once."""
    row: dict = {"case": label, "p": int(X.shape[0] - 1), "m": int(X.shape[1])}
    methods = {
        "voronoi": (base_voronoi, lambda: X),
        "halfspace": (base_halfspace, lambda: X),
        "float": (lambda U: delta(U), lambda: action_set(X)),
        "exact": (lambda U: delta(U, exact=True), lambda: action_set(X)),
    }
    best = {k: float("inf") for k in methods}
    out: dict = {}
    rounds = 0
    names = list(methods)
    while True:
        for k in names[rounds % 4:] + names[: rounds % 4]:
            if rounds > 0 and best[k] > 5.0:
                continue
            fn, make = methods[k]
            arg = make()
            t = time.perf_counter()
            out[k] = fn(arg)
            best[k] = min(best[k], time.perf_counter() - t)
        rounds += 1
        total = sum(v for v in best.values() if v <= 5.0)
        if rounds >= max(repeat, 1) and (rounds >= 5 * repeat or total * rounds > 2.0):
            break
    r_f, r_e = out["float"], out["exact"]
    row.update(
        t_voronoi=best["voronoi"], t_halfspace=best["halfspace"], t_float=best["float"], t_exact=best["exact"],
        rounds=rounds, delta_voronoi=out["voronoi"], delta_halfspace=out["halfspace"], delta_float=r_f.value,
        delta_exact=r_e.value, float_agrees=r_e.float_agrees, n_vertices=len(r_e.vertices),
    )
    if verify:
        t = time.perf_counter()
        v = verify_delta_certificate(action_set(X), r_e.certificate)
        row["t_verify"] = time.perf_counter() - t
        assert v == r_e.value_sq_exact
    for k in ("delta_voronoi", "delta_halfspace", "delta_float"):
        assert abs(row[k] - r_e.value) <= 1e-9 * r_e.value, (label, k, row[k], r_e.value)
    return row


PEER = ["cdd_kkd18_4", "cdd_kkd27_5", "cdd_kkd38_6", "cdd_samplelp3_120cell", "cdd_cube12", "cdd_cross8",
        "cdd_cross10", "cdd_cross12"]


QHULL_HANGS = {"cdd_cross10", "cdd_cross12"}


def peer_rows(quick: bool) -> list[dict]:
    """Exact delta (+ certificate check) on real cddlib inputs, next to what scipy does."""
    from nnverify.geometry.actionset import load_action_set

    root = Path(__file__).resolve().parents[2] / "shared" / "peer-cases" / "cddlib"
    out = []
    for name in PEER[:5] if quick else PEER:
        path = root / f"{name}.json"
        if not path.exists():
            continue
        U = load_action_set(path)
        row = {"case": name, "m": U.dimension, "p": U.size - 1}
        X = np.asarray(U.points)
        if name in QHULL_HANGS:
            # Qhull (hence the baseline and nnverify's float path) does not finish here in
            # minutes (cross10 measured > 290 s): not run
            row.update(halfspace="not run (Qhull > 5 min)", t_halfspace=float("nan"), float="not run", t_float=float("nan"))
        else:
            t = time.perf_counter()
            try:
                row["halfspace"] = f"{base_halfspace(X):.12g}"
            except Exception as exc:  # noqa: BLE001 - the baseline's failure is the data point
                row["halfspace"] = type(exc).__name__
            row["t_halfspace"] = time.perf_counter() - t
            t = time.perf_counter()
            f = delta(action_set(X))
            row["t_float"] = time.perf_counter() - t
            row["float"] = f"{f.value:.12g}"
        t = time.perf_counter()
        e = delta(U, exact=True)
        row["t_exact"] = time.perf_counter() - t
        t = time.perf_counter()
        assert verify_delta_certificate(U, e.certificate) == e.value_sq_exact
        row["t_verify"] = time.perf_counter() - t
        row.update(exact=f"{e.value:.12g}", vertices=len(e.vertices), method=e.method)
        out.append(row)
    return out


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
    peers = peer_rows(args.quick)
    RESULTS.mkdir(exist_ok=True)
    import os

    meta = {"seed": args.seed, "repeat": rep, "python": platform.python_version(), "machine": platform.machine(),
            "load_average": os.getloadavg()}
    (RESULTS / "delta.json").write_text(json.dumps({"meta": meta, "rows": rows, "peer_cases": peers}, indent=2))
    lines = [
        "## delta (Voronoi cell radius): float and exact vs scipy baselines",
        "",
        f"Best of 1-{5 * rep} interleaved rounds (column `rounds`), seed {args.seed}. Baselines: `scipy.spatial.Voronoi` (region of 0) and",
        "`scipy.spatial.HalfspaceIntersection` (interior point 0). Ratios < 1 mean nnverify is faster.",
        "Exact = rational arithmetic with the completeness certificate built; verify = the independent",
        "exact checker on that certificate.",
        "",
        "| case | m | p | rounds | Voronoi s | Halfspace s | float s | exact s | verify s | float/Halfspace | float/Voronoi | exact/float | vertices | float hull right |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['m']} | {r['p']} | {r['rounds']} | {r['t_voronoi']:.4f} | {r['t_halfspace']:.4f} | {r['t_float']:.4f} | "
            f"{r['t_exact']:.4f} | {r.get('t_verify', float('nan')):.4f} | {r['float_over_halfspace']:.2f} | "
            f"{r['float_over_voronoi']:.3f} | {r['exact_over_float']:.1f} | {r['n_vertices']} | {r['float_agrees']} |"
        )
    lines += [
        "",
        f"Load average during the run: {', '.join(f'{x:.1f}' for x in meta['load_average'])} (2 cores).",
        "",
        "Peer cases (cddlib inputs): single runs; the scipy HalfspaceIntersection baseline's answer or",
        "error, nnverify float, nnverify exact (certificate built and independently re-verified).",
        "",
        "| case | m | p | Halfspace | Halfspace s | float | float s | exact | exact s | verify s | vertices | method |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in peers:
        lines.append(
            f"| {r['case']} | {r['m']} | {r['p']} | {r['halfspace']} | {r['t_halfspace']:.3f} | {r['float']} | "
            f"{r['t_float']:.3f} | {r['exact']} | {r['t_exact']:.3f} | {r['t_verify']:.3f} | {r['vertices']} | {r['method']} |"
        )
    (RESULTS / "delta.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
