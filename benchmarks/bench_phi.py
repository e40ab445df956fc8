"""Benchmark: batched nearest-neighbor selection phi of (phi_eq) against scipy's cKDTree.query.

For each action set (zero + p - 1 distinct integer points, seeded) and n = 10^6 queries, of
which 10% are exact ties (midpoints between an action and its nearest other action, exactly
representable in binary, so they lie exactly on a bisector):

* baseline A: ``cKDTree(U).query(eta, k=1)`` (default: one thread), tree build included;
* baseline B: the same with ``workers=-1`` (every core, like nnverify's default);
* nnverify: ``select_with_ties(U, eta)`` on a fresh action set built before the clock starts
  (norms, tree build, tie detection and tie resolution included).

cKDTree returns *some* nearest point and no tie information; nnverify returns the smallest
index among all minimisers and a tie flag.  The script checks that the two agree on every
non-tied query.  Times are the best of ``--repeat`` runs.

Run:  .venv/bin/python benchmarks/bench_phi.py [--quick]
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
from nnverify.geometry.nearest import select_with_ties

RESULTS = Path(__file__).resolve().parent / "results"


def make_case(p: int, m: int, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    from scipy.spatial import cKDTree

    R = max(2, int(np.ceil(p ** (1.0 / m))))
    pts: set[tuple[int, ...]] = {(0,) * m}
    while len(pts) < p:
        pts.add(tuple(int(v) for v in rng.integers(-R, R + 1, size=m)))
    P = np.array(sorted(pts, key=lambda t: (any(t), t)), dtype=float)  # zero first
    eta = rng.uniform(-1.5 * R, 1.5 * R, size=(n, m))
    n_tie = n // 10
    a = rng.integers(0, p, size=n_tie)
    _, nb = cKDTree(P).query(P, k=2)
    eta[:n_tie] = (P[a] + P[nb[a, 1]]) / 2.0  # exactly on the bisector of u_a and its neighbour
    rng.shuffle(eta)
    return P, eta


def best(fn, repeat: int, make=lambda: None):
    """Best wall time of fn(make()) over ``repeat`` runs; make() is not timed."""
    t_best, out = float("inf"), None
    for _ in range(repeat):
        arg = make()
        t = time.perf_counter()
        out = fn(arg)
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


def run_case(p: int, m: int, n: int, repeat: int, rng) -> dict:
    from scipy.spatial import cKDTree

    P, eta = make_case(p, m, n, rng)
    fresh = lambda: action_set(P, exact=False)  # noqa: E731 - a new set, so no cached tree
    t_a, (_, ia) = best(lambda _: cKDTree(P).query(eta, k=1), repeat)
    t_b, _ = best(lambda _: cKDTree(P).query(eta, k=1, workers=-1), repeat)
    t_k2, _ = best(lambda _: cKDTree(P).query(eta, k=2), repeat)
    t_1, _ = best(lambda U: select_with_ties(U, eta, workers=1), repeat, fresh)
    t_n, (idx, tied) = best(lambda U: select_with_ties(U, eta), repeat, fresh)
    U = action_set(P, exact=False)
    # same rows as P (P has zero first and distinct rows), so indices are comparable
    assert np.array_equal(U.points, P)
    agree = bool(np.array_equal(idx[~tied], ia[~tied]))
    return {"p": p, "m": m, "n": n, "ties": int(tied.sum()), "ckdtree_1": t_a, "ckdtree_all": t_b,
            "ckdtree_k2_1": t_k2, "nnverify_1": t_1, "nnverify_all": t_n, "ratio_vs_default": t_n / t_a,
            "ratio_same_threads": t_n / t_b, "ratio_1thread": t_1 / t_a, "agree_off_ties": agree}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="n = 10^5, one repeat")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--render", action="store_true", help="only re-render phi.md from phi.json")
    args = ap.parse_args()
    n = 10**5 if args.quick else 10**6
    repeat = 1 if args.quick else args.repeat
    rng = np.random.default_rng(args.seed)
    cases = [(4, 2), (16, 2), (100, 2), (10_000, 2), (16, 3), (10_000, 3)]
    if args.render:
        saved = json.loads((RESULTS / "phi.json").read_text())
        write_md(saved["rows"], saved["meta"])
        return
    rows = []
    for p, m in cases:
        r = run_case(p, m, n, repeat, rng)
        rows.append(r)
        print(json.dumps(r))
    RESULTS.mkdir(exist_ok=True)
    meta = {"seed": args.seed, "repeat": repeat, "n": n, "cores": os.cpu_count(), "python": platform.python_version()}
    (RESULTS / "phi.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    write_md(rows, meta)


def write_md(rows: list[dict], meta: dict) -> None:
    n, repeat, seed, cores = meta["n"], meta["repeat"], meta["seed"], meta["cores"]
    lines = [
        "## phi (batched nearest-neighbor selection) vs scipy cKDTree.query",
        "",
        f"n = {n:,} queries per case, 10% of them exact ties (on a bisector); best of {repeat} runs, "
        f"seed {seed}, {cores} cores. nnverify = `select_with_ties` on a fresh action set "
        "(tree build, tie detection and resolution included); baseline = `cKDTree(U).query(eta, k=1)` "
        "(tree build included), which returns no tie information. Ratios < 1: nnverify faster.",
        "",
        "| m | p | ties found | cKDTree 1 thread s | cKDTree all cores s | cKDTree k=2 s | nnverify 1 thread s "
        "| nnverify all cores s | nnverify / cKDTree default | nnverify / cKDTree same threads | 1 thread / 1 thread "
        "| agree off ties |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['m']} | {r['p']} | {r['ties']:,} | {r['ckdtree_1']:.3f} | {r['ckdtree_all']:.3f} | "
            f"{r['ckdtree_k2_1']:.3f} | {r['nnverify_1']:.3f} | {r['nnverify_all']:.3f} | {r['ratio_vs_default']:.2f} | "
            f"{r['ratio_same_threads']:.2f} | {r['ratio_1thread']:.2f} | {r['agree_off_ties']} |")
    lines.append("")
    lines.append("Small p uses blocked brute force on ||u||^2 - 2<u, eta> (numpy, threads over blocks); "
                 "p > 128 uses a k=2 cKDTree query plus a tolerance test, with k=3 (escalating) / brute-force "
                 "resolution of the tied rows (the `cKDTree k=2` column is the floor of that design). The machine is shared with other jobs; the ratios are "
                 "from one run and carry its noise.")
    (RESULTS / "phi.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
