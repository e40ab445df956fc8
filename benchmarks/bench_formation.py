"""Benchmark: event-driven formation runs -- numerical (old) vs validated (new) vs solve_ivp.

Samples: the paper's formation study (section IV), samples 0..K-1 of master seed 0
(nnverify.study.design.draw_sample via study.sample.build_sample), run to Psi (t_end = inf).

* ``float``: ``simulate(..., problem="formation")``, sliding arcs by DP5(4), ``certified=False``
  (the baseline: the event loop without validation);
* ``new``: ``simulate(..., validated=True)``: the same float run plus the ball-arithmetic replay
  (128-bit interval Taylor models of the arcs, event functions as Taylor models in t, events
  isolated by interval Newton); ``certified`` counted;
* ``old`` (only with ``--baseline-src DIR``, a source tree of an earlier nnverify): the earlier
  validated replay (53-bit boxes, events by bisection on state enclosures), measured in the same
  run in a subprocess;
* ``solve_ivp+events`` (first ``IVP_PER_N`` samples per N): RK45 on x' = Phi(eta(x)) with the
  switching surfaces as terminal events, restarted after each, tolerances tightened
  (1e-3, 1e-5, ..., 1e-11) until the state at T = min(1, 0.9 t_reached) is within ``TARGET`` of
  the certified run's (whose enclosure there is far tighter); its CPU time at that tolerance.

Times are CPU times (``time.process_time``).  Writes benchmarks/results/formation.md and .json.
Usage: python benchmarks/bench_formation.py [K] [--baseline-src DIR]
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

from nnverify.loop.simulation import simulate  # noqa: E402
from nnverify.study.design import StudyDesign  # noqa: E402
from nnverify.study.sample import build_sample  # noqa: E402

TARGET = 1e-6
IVP_PER_N = 2
MAX_RESTARTS = 3000
IVP_BUDGET_S = 3.0  # per sample and tolerance: report '>' beyond this (baseline only)

_OLD_RUNNER = """
import json, sys, time
from nnverify.loop.simulation import simulate
from nnverify.study.design import StudyDesign
from nnverify.study.sample import build_sample
out = {}
for idx in range(int(sys.argv[1])):
    S, x0, _m = build_sample("paper", "formation", idx, 0, StudyDesign())
    t0 = time.process_time()
    r = simulate(S, x0, problem="formation", t_end=None, validated=True)
    out[idx] = [time.process_time() - t0, bool(r.certified)]
print(json.dumps(out))
"""


def _old_replay(src: str, K: int) -> dict[int, list]:
    """CPU seconds and certified flag of the earlier validated replay per sample (subprocess)."""
    env = dict(os.environ, PYTHONPATH=src)
    res = subprocess.run([sys.executable, "-c", _OLD_RUNNER, str(K)], env=env, capture_output=True, text=True,
                         check=True, cwd=src)
    return {int(k): v for k, v in json.loads(res.stdout.strip().splitlines()[-1]).items()}


def _cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def _ivp_events(S, x0, T, rtol):
    from scipy.integrate import solve_ivp

    N, m = x0.shape
    E = np.array(S.graph.edges, dtype=int)
    d2 = np.asarray(S.distances, dtype=float) ** 2
    U = [np.asarray(A.points, dtype=float) for A in S.action_sets]
    sq = [np.sum(P * P, axis=1) for P in U]

    def eta_of(y):
        X = y.reshape(N, m)
        Z = X[E[:, 0]] - X[E[:, 1]]
        w = ((Z * Z).sum(1) - d2)[:, None] * Z
        eta = np.zeros((N, m))
        np.add.at(eta, E[:, 0], -w)
        np.add.at(eta, E[:, 1], w)
        return eta

    t0 = time.process_time()
    x, t, restarts = x0.reshape(-1).copy(), 0.0, 0
    while t < T and restarts < MAX_RESTARTS and time.process_time() - t0 < IVP_BUDGET_S:
        eta = eta_of(x)
        idx = [int(np.argmin(sq[i] - 2 * U[i] @ eta[i])) for i in range(N)]
        u = np.concatenate([U[i][idx[i]] for i in range(N)])

        def make(i, c, cur):
            def ev(_t, y):
                g = sq[i] - 2 * U[i] @ eta_of(y)[i]
                return g[c] - g[cur]
            ev.terminal, ev.direction = True, -1
            return ev

        evs = [make(i, c, idx[i]) for i in range(N) for c in range(len(U[i])) if c != idx[i]]
        sol = solve_ivp(lambda _t, _y: u, (t, T), x, method="RK45", rtol=rtol, atol=rtol, events=evs)
        x, t = sol.y[:, -1].copy(), float(sol.t[-1])
        restarts += 1
        if sol.status == 1:
            x = x + 1e-12 * u
    return time.process_time() - t0, x.reshape(N, m), t >= T


def _ivp_equal_accuracy(S, x0, T, ref):
    total = 0.0
    for rtol in (1e-3, 1e-5, 1e-7, 1e-9, 1e-11):
        dt, xT, done = _ivp_events(S, x0, T, rtol)
        total = dt
        if done and float(np.max(np.abs(xT - ref))) <= TARGET:
            return dt, rtol, True
        if not done:
            return total, rtol, False
    return total, rtol, False


def main() -> None:
    args = sys.argv[1:]
    src = None
    if "--baseline-src" in args:
        i = args.index("--baseline-src")
        src = args[i + 1]
        del args[i:i + 2]
    K = int(args[0]) if args else 40
    design = StudyDesign()
    old_rep = _old_replay(src, K) if src else {}
    rows = []
    ivp_count: dict[int, int] = {}
    for idx in range(K):
        S, x0, _meta = build_sample("paper", "formation", idx, 0, design)
        t_old, r_old = _cpu(lambda: simulate(S, x0, problem="formation", t_end=None))
        t_new, r_new = _cpu(lambda: simulate(S, x0, problem="formation", t_end=None, validated=True))
        row = {"index": idx, "N": S.n_agents, "float_s": t_old, "new_s": t_new, "certified": bool(r_new.certified),
               "events": int(r_new.n_events), "reason": "" if r_new.certified else r_new.message.split("not certified: ")[-1]}
        if idx in old_rep:
            row["old_s"], row["old_certified"] = old_rep[idx]
        if ivp_count.get(S.n_agents, 0) < IVP_PER_N and r_new.t_reached is not None:
            ivp_count[S.n_agents] = ivp_count.get(S.n_agents, 0) + 1
            T = min(1.0, 0.9 * r_new.t_reached)
            dt, rtol, ok = _ivp_equal_accuracy(S, x0, T, r_new.state_at(T))
            row.update({"ivp_s": dt, "ivp_rtol": rtol, "ivp_ok": ok})
        rows.append(row)
        print(idx, S.n_agents, f"float {t_old*1e3:.0f} ms new {t_new*1e3:.0f} ms", r_new.certified, flush=True)
    per_n = {}
    for N in sorted({r["N"] for r in rows}):
        rs = [r for r in rows if r["N"] == N]
        flt = np.array([r["float_s"] for r in rs])
        new = np.array([r["new_s"] for r in rs])
        old = np.array([r["old_s"] for r in rs if "old_s" in r])
        ivp = [r for r in rs if "ivp_s" in r]
        per_n[N] = {"samples": len(rs), "float_median_ms": float(np.median(flt) * 1e3),
                    "float_worst_ms": float(flt.max() * 1e3),
                    "old_median_ms": float(np.median(old) * 1e3) if old.size else math.nan,
                    "old_worst_ms": float(old.max() * 1e3) if old.size else math.nan,
                    "old_certified": sum(r.get("old_certified", False) for r in rs),
                    "new_median_ms": float(np.median(new) * 1e3), "new_worst_ms": float(new.max() * 1e3),
                    "certified": sum(r["certified"] for r in rs),
                    "ivp_median_ms": float(np.median([r["ivp_s"] for r in ivp]) * 1e3) if ivp else math.nan,
                    "ivp_reached": sum(r["ivp_ok"] for r in ivp), "ivp_runs": len(ivp)}
    new_all = np.array([r["new_s"] for r in rows])
    summary = {"samples": len(rows), "certified": sum(r["certified"] for r in rows),
               "new_median_ms": float(np.median(new_all) * 1e3), "new_worst_ms": float(new_all.max() * 1e3),
               "float_median_ms": float(np.median([r["float_s"] for r in rows]) * 1e3),
               "old_median_ms": float(np.median([r["old_s"] for r in rows if "old_s" in r]) * 1e3) if old_rep else None,
               "old_worst_ms": max(r["old_s"] for r in rows if "old_s" in r) * 1e3 if old_rep else None,
               "old_certified": sum(r.get("old_certified", False) for r in rows) if old_rep else None,
               "load": os.getloadavg()[0]}
    out = {"target_accuracy": TARGET, "per_N": per_n, "summary": summary, "rows": rows}
    res = ROOT / "results"
    res.mkdir(exist_ok=True)
    (res / "formation.json").write_text(json.dumps(out, indent=1))
    lines = ["## Formation: validated event-driven runs", "",
             f"Paper formation samples 0..{K - 1} (seed 0), run to Psi; CPU times; machine load "
             f"(1-min average) {summary['load']:.1f} on 2 cores.  float = the event loop alone, sliding arcs by "
             "DP5(4) (certified=False; the baseline); new = the same run plus the validated replay (128-bit "
             "interval Taylor models, events isolated by interval Newton on Taylor models in t); "
             + ("old = the earlier validated replay (53-bit box enclosures), same run; " if old_rep else "")
             + f"solve_ivp = RK45 with the switching surfaces as events, to {TARGET:g} at "
             f"T = min(1, 0.9 t_reached) ({IVP_PER_N} samples per N; '>' = budget or restart cap hit).", "",
             "| N | samples | certified new (old) | float median / worst (ms) | old median / worst (ms) | "
             "new median / worst (ms) | new/float | new/old | solve_ivp median (ms), reached |",
             "|---|---|---|---|---|---|---|---|---|"]
    for N, p in per_n.items():
        gt = ">" if p["ivp_reached"] < p["ivp_runs"] else ""
        ivp = f"{gt}{p['ivp_median_ms']:.0f}, {p['ivp_reached']}/{p['ivp_runs']}" if p["ivp_runs"] else "-"
        oldc = f" ({p['old_certified']})" if old_rep else ""
        oldt = f"{p['old_median_ms']:.0f} / {p['old_worst_ms']:.0f}" if old_rep else "-"
        ratio_old = f"{p['new_median_ms'] / p['old_median_ms']:.2f}x" if old_rep else "-"
        lines.append(f"| {N} | {p['samples']} | {p['certified']}{oldc} | {p['float_median_ms']:.0f} / {p['float_worst_ms']:.0f} | "
                     f"{oldt} | {p['new_median_ms']:.0f} / {p['new_worst_ms']:.0f} | "
                     f"{p['new_median_ms'] / p['float_median_ms']:.1f}x | {ratio_old} | {ivp} |")
    met = summary["new_median_ms"] <= 50 and summary["new_worst_ms"] <= 2000
    lines += ["", f"All: {summary['certified']}/{summary['samples']} certified"
              + (f" (old: {summary['old_certified']}/{summary['samples']})" if old_rep else "")
              + f"; new median {summary['new_median_ms']:.0f} ms, worst {summary['new_worst_ms']:.0f} ms "
              f"(targets: 50 ms, 2 s; {'met' if met else 'NOT met'})"
              + (f"; old median {summary['old_median_ms']:.0f} ms, worst {summary['old_worst_ms']:.0f} ms" if old_rep else "")
              + ".", ""]
    reasons: dict[str, int] = {}
    for r in rows:
        if not r["certified"]:
            key = r["reason"].split(" near ")[0].split(" (")[0]
            reasons[key] = reasons.get(key, 0) + 1
    if reasons:
        lines += ["Refusals (reason: count): " + "; ".join(f"{k}: {v}" for k, v in sorted(reasons.items())), ""]
    (res / "formation.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
