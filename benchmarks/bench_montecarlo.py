"""Benchmark: the Monte Carlo study against a solve_ivp baseline, and the default report's run time.

Writes ``benchmarks/results/montecarlo.md`` and ``.json``.

* nnverify: :func:`nnverify.study.montecarlo.run_studies` simulating K samples per problem (the
  study's simulators: event-driven consensus, batched sampled-data formation with event-driven
  continuation), on 1 worker, simulation only (``bounds=False``), so it compares like with like.
* baseline: each sample simulated on its own with ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6,
  atol 1e-9) on the discontinuous right-hand side x' = Phi(eta(x)) from the same x0 to the time
  at which nnverify found the sample settled in Psi. The baseline is measured on a subset of the
  samples (``--baseline-samples``, each capped by ``--rhs-budget`` right-hand-side evaluations;
  capped runs count with the time they used, so the extrapolation is a lower bound on the
  baseline) and extrapolated linearly to K: stated in the table.
* the default ``nnverify report`` (K = 1000 per study + the quick audit), wall time, unless
  ``--skip-report``.

Usage: ``python benchmarks/bench_montecarlo.py [--samples K] [--baseline-samples n] [--skip-report]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


class _Budget(Exception):
    pass


def _rhs_factory(S, problem: str):
    """x' = Phi(eta(x)) in plain vectorised numpy (argmin over each agent's actions; ties to the
    lowest index, so the zero action wins, as nnverify.geometry.nearest.select does)."""
    B = np.asarray(S.incidence, dtype=float)
    L = B @ B.T
    U = np.stack([np.asarray(A.points, dtype=float) for A in S.action_sets])  # (N, p, m)
    d2 = None if S.distances is None else np.asarray(S.distances, dtype=float) ** 2
    n, m = S.n_agents, S.dimension

    def rhs(x):
        X = x.reshape(n, m)
        if problem == "consensus":
            eta = -L @ X
        else:
            Z = B.T @ X
            e = np.einsum("km,km->k", Z, Z) - d2
            eta = -B @ (Z * e[:, None])
        dist = np.einsum("npm,npm->np", U - eta[:, None, :], U - eta[:, None, :])
        return U[np.arange(n), np.argmin(dist, axis=1)].ravel()

    return rhs


def baseline_one(S, x0, problem: str, t_end: float, budget: int) -> dict:
    from scipy.integrate import solve_ivp

    from nnverify.loop.system import edge_vectors, formation_error

    f = _rhs_factory(S, problem)
    shape = x0.shape
    calls = [0]

    def rhs(_t, y):
        calls[0] += 1
        if calls[0] > budget:
            raise _Budget
        return f(y)

    t0 = time.perf_counter()
    done = True
    try:
        sol = solve_ivp(rhs, (0.0, t_end), x0.ravel(), method="RK45", rtol=1e-6, atol=1e-9)
        x_end = sol.y[:, -1].reshape(shape)
    except _Budget:
        done, x_end = False, None
    sec = time.perf_counter() - t0
    err = None
    if x_end is not None:
        err = float(np.linalg.norm(edge_vectors(S, x_end) if problem == "consensus" else formation_error(S, x_end)))
    return {"seconds": sec, "finished": done, "rhs_calls": calls[0], "final_error": err}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--baseline-samples", type=int, default=12)
    ap.add_argument("--rhs-budget", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-report", action="store_true")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from nnverify import __version__
    from nnverify.study.montecarlo import run_studies, sample_system

    K = args.samples
    rows, js = [], {"version": __version__, "seed": args.seed, "samples": K, "machine": platform.machine(),
                    "cpus": os.cpu_count(), "problems": {}}
    for problem in ("consensus", "formation"):
        t0 = time.perf_counter()
        res = run_studies([problem], samples=K, seed=args.seed, workers=1, bounds=False, validate=0)[problem]
        ours = time.perf_counter() - t0
        n = min(args.baseline_samples, K)
        base = []
        for o in res.outcomes[:n]:
            S, x0 = sample_system(problem, o.index, seed=args.seed)
            t_end = o.t_reached if o.t_reached is not None else float(o.knots_t[-1])
            b = baseline_one(S, x0, problem, max(t_end, 1e-6), args.rhs_budget)
            b["index"], b["nnverify_final_error"] = o.index, o.final_error
            base.append(b)
        per = sum(b["seconds"] for b in base) / n
        extrap = per * K
        finished = [b for b in base if b["finished"]]
        dev = max((abs(b["final_error"] - b["nnverify_final_error"]) for b in finished), default=None)
        js["problems"][problem] = {
            "nnverify_seconds": ours, "nnverify_method": res.method, "baseline_subset": n,
            "baseline_seconds_subset": sum(b["seconds"] for b in base), "baseline_seconds_extrapolated": extrap,
            "baseline_finished": len(finished), "baseline_runs": base, "ratio": ours / extrap,
            "max_final_error_difference": dev,
        }
        rows.append([problem, str(K), f"{ours:.2f}", f"{n}", f"{len(finished)}/{n}", f"{per:.3f}",
                     f"{extrap:.1f}", f"{ours / extrap:.4f}", f"{extrap / ours:.0f}x",
                     "n/a" if dev is None else f"{dev:.2e}"])
    report_s = None
    if not args.skip_report:
        out = ROOT / "benchmarks" / "_out" / "report"
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "nnverify.cli", "report", "--out", str(out), "--no-progress"],
                           capture_output=True, text=True, cwd=ROOT)
        report_s = time.perf_counter() - t0
        js["report"] = {"seconds": report_s, "exit_code": p.returncode, "stdout": p.stdout[-500:],
                        "stderr": p.stderr[-500:]}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "montecarlo.json").write_text(json.dumps(js, indent=2, default=str))
    lines = [
        "## Monte Carlo study (section IV) vs a solve_ivp baseline",
        "",
        f"Seed {args.seed}, K = {K} samples per problem, 1 worker, simulation only (no bounds). nnverify: the "
        "study's own simulators (consensus: exact event-driven, float mode; formation: batched sampled-data "
        "h = 0.01, event-driven continuation after t = 60). Baseline: `scipy.integrate.solve_ivp` (RK45, "
        "rtol 1e-6, atol 1e-9) per sample on the discontinuous right-hand side x' = Phi(eta(x)) (written in "
        "vectorised numpy: argmin over each agent's actions), to the settle time nnverify "
        f"found; measured on the first {args.baseline_samples} samples (each capped at {args.rhs_budget} "
        "right-hand-side evaluations; capped runs count with the time they used, so the extrapolated baseline "
        "is a lower bound) and **extrapolated linearly to K**.",
        "",
        "| problem | K | nnverify s | baseline subset | baseline finished | baseline s/sample | baseline s (extrapolated to K) "
        "| ratio nnverify/baseline | speed-up | max final-error difference (finished runs) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ] + ["| " + " | ".join(r) + " |" for r in rows]
    if report_s is not None:
        lines += ["", f"Default `nnverify report` (both studies, K = 1000 each, bounds, quick audit, figures, "
                      f"Markdown + PDF; 2 workers): **{report_s:.1f} s** wall (exit code "
                      f"{js['report']['exit_code']}: 1 = the report shows claims that do not hold). Measured on a "
                      f"machine with load average {os.getloadavg()[0]:.1f} at the end of the run."]
    (OUT / "montecarlo.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
