"""Tight consensus enclosures in the main job: old engines against the new default, in one run.

The old tree (commit ``OLD_REV``, before this work) is extracted with ``git archive``; every case
runs in a fresh subprocess with PYTHONPATH = old or new tree, so both pay the same start-up:

* the consensus study of the default ``nnverify report`` (paper design, seed 0, first ``K``
  samples, one worker in-process): the old default effort ("fast": ascent + spectral bound), the
  old full effort ("full" = mode "auto": enumeration / Shor+RLT SDP via cvxpy / branch-and-bound)
  and the new default (consensus "full" = mode "tight": the cheapest stage first, each later one
  only while the certified gap upper/lower > 1.05). Per-sample certified gap shares and times;
  the study's CPU time includes the (identical) simulations, measured alone in a bounds-free run;
* with ``--report``: the whole default ``nnverify report`` (1000 samples per study, 2 workers)
  for both trees, its wall and CPU time and the gap shares over its 1000 consensus samples.

Run: ``python benchmarks/bench_tight.py [--samples K] [--report]``; writes
``benchmarks/results/tight.md`` and ``tight.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "benchmarks" / "results"
OLD_REV = "c9deede"

_STUDY = """
import json, sys, time
from nnverify.study.montecarlo import run_montecarlo
K, effort = int(sys.argv[1]), sys.argv[2]
kw = {"bounds": False} if effort == "none" else ({} if effort == "default" else {"bound_effort": effort})
t, c = time.perf_counter(), time.process_time()
r = run_montecarlo("consensus", samples=K, seed=0, workers=1, **kw)
wall, cpu = time.perf_counter() - t, time.process_time() - c
print(json.dumps({"wall": wall, "cpu": cpu, "lower": [o.worst_lower for o in r.outcomes],
                  "upper": [o.worst_upper for o in r.outcomes], "bound_s": [o.bound_seconds for o in r.outcomes],
                  "notes": [o.notes for o in r.outcomes if o.notes]}))
"""


def _old_tree(dst: Path) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    arc = subprocess.run(["git", "-C", str(REPO), "archive", OLD_REV], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dst)], input=arc, check=True)
    return dst


def _env(tree: Path) -> dict:
    return dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1")


def gap_stats(lower, upper) -> dict:
    lo, up = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    g = np.where(lo > 0, up / np.where(lo > 0, lo, 1.0), np.inf)
    return {"n": int(g.size), "within_1.05": float(np.mean(g <= 1.05)), "within_1.10": float(np.mean(g <= 1.10)),
            "median": float(np.median(g)), "worst": float(np.max(g))}


def study_case(tree: Path, K: int, effort: str) -> dict:
    p = subprocess.run([sys.executable, "-c", _STUDY, str(K), effort], capture_output=True, text=True,
                       env=_env(tree), cwd=str(tree), check=True)
    j = json.loads(p.stdout)
    out = {"wall_s": j["wall"], "cpu_s": j["cpu"], "bound_s_mean": float(np.mean(j["bound_s"])),
           "bound_s_max": float(np.max(j["bound_s"])), "notes": len(j["notes"])}
    if effort != "none":
        out |= gap_stats(j["lower"], j["upper"])
    return out


def report_case(tree: Path, where: Path) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "nnverify", "report", "--out", str(where), "--json"], capture_output=True,
                   text=True, env=_env(tree), cwd=str(tree), check=False)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    data = json.loads((where / "data.json").read_text())
    ps = data["studies"]["consensus"]["per_sample"]
    stats = gap_stats([s["worst_case"]["lower"] or 0.0 for s in ps], [s["worst_case"]["upper"] or np.inf for s in ps])
    return {"wall_s": wall, "cpu_s": cpu, "studies_s": data["timings"]["studies"]} | stats


def section(res: dict) -> list[str]:
    K = res["samples"]
    rows = res["study"]
    sim = rows["simulation only (new)"]["cpu_s"]
    ref = rows["old full (mode auto)"]
    lines = ["## tight: certified consensus enclosures in the default report's study", "",
             f"Consensus study of the default `nnverify report` (paper design, seed 0), first {K} samples, one "
             f"worker in-process; old = commit {OLD_REV} (same run, fresh processes); load {res['load']}. "
             "Gap = certified upper / certified lower of sup ||z|| over Psi per sample. Bound CPU = study CPU "
             f"minus the CPU of the same study without bounds ({sim:.1f} s, the simulations).", "",
             "| engine | within 1.05 | within 1.10 | median gap | worst gap | bound wall ms/sample (mean) "
             "| bound CPU s | old full / this (CPU) |", "|---|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        if "median" not in r:
            continue
        bcpu = max(r["cpu_s"] - sim, 1e-9)
        lines.append(f"| {name} | {r['within_1.05']:.1%} | {r['within_1.10']:.1%} | {r['median']:.4f} | "
                     f"{r['worst']:.4f} | {1000 * r['bound_s_mean']:.1f} | {bcpu:.1f} | "
                     f"{(ref['cpu_s'] - sim) / bcpu:.1f} |")
    rep = res.get("report")
    if rep:
        lines += ["", f"Whole default `nnverify report` (1000 samples per study, 2 workers; load {rep['load']}): "
                  "wall and CPU (the process and its workers), gap shares over its 1000 consensus samples.", "",
                  "| tree | wall s | CPU s | studies s | within 1.05 | within 1.10 | median gap | worst gap |",
                  "|---|---|---|---|---|---|---|---|"]
        for name in ("old", "new"):
            r = rep[name]
            lines.append(f"| {name} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['studies_s']:.1f} | "
                         f"{r['within_1.05']:.1%} | {r['within_1.10']:.1%} | {r['median']:.4f} | {r['worst']:.4f} |")
    return lines + [""]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--report", action="store_true", help="also time the whole default report, old and new")
    args = ap.parse_args()
    res: dict = {"samples": args.samples, "old_rev": OLD_REV, "load": "%.1f, %.1f, %.1f on %d cores" % (
        *os.getloadavg(), os.cpu_count() or 0)}
    with tempfile.TemporaryDirectory() as tmp:
        old = _old_tree(Path(tmp) / "old")
        cases = {"old fast (old default)": (old, "fast"), "old full (mode auto)": (old, "full"),
                 "new default (consensus full = mode tight)": (REPO, "default"), "simulation only (new)": (REPO, "none")}
        res["study"] = {}
        for name, (tree, effort) in cases.items():
            res["study"][name] = study_case(tree, args.samples, effort)
            print(name, res["study"][name], flush=True)
        if args.report:
            res["report"] = {"load": "%.1f, %.1f, %.1f" % os.getloadavg()}
            for name, tree in (("old", old), ("new", REPO)):
                res["report"][name] = report_case(tree, Path(tmp) / f"report_{name}")
                print(name, res["report"][name], flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "tight.json").write_text(json.dumps(res, indent=1))
    (OUT / "tight.md").write_text("\n".join(section(res)))
    print("\n".join(section(res)))


if __name__ == "__main__":
    main()
