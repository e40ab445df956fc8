"""Benchmark: how many of the paper's formation samples the validated replay certifies.

Runs samples [START, STOP) of the paper formation study (master seed 0, as the report builds
them: nnverify.study.sample.build_sample) event-driven with the validated replay, t_end = inf,
and records per sample: certified, the refusal reason, final/max error, t_reached, the event
count and the CPU time.  Writes benchmarks/results/formation_certified.json (per sample) and
.md (counts, refusal reasons, median / worst CPU time on samples 0..39).

With ``--baseline FILE`` (a json this benchmark wrote for the code before a change) it adds
counts and times against it and checks that the runs the baseline certified keep their per-sample
values bit for bit; ``--rows FILE`` re-summarises an earlier json without running.

Usage: python benchmarks/bench_formation_certified.py [STOP] [START] [--out NAME] [--baseline FILE]
       [--rows FILE]
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

from nnverify.loop.simulation import simulate
from nnverify.study.design import StudyDesign
from nnverify.study.sample import SampleConfig, build_sample

#: the study's sliding first-step scale (SampleConfig.slide_step), as the report runs the samples
SLIDE_STEP = SampleConfig.__dataclass_fields__["slide_step"].default


def run_one(idx: int, design: StudyDesign) -> dict:
    S, x0, _meta = build_sample("paper", "formation", idx, 0, design)
    t0 = time.process_time()
    r = simulate(S, x0, problem="formation", method="event", t_end=math.inf, slide_step=SLIDE_STEP, validated=True)
    dt = time.process_time() - t0
    return {"index": idx, "N": S.n_agents, "certified": bool(r.certified), "cpu_s": dt,
            "reason": "" if r.certified else r.message.split("not certified: ")[-1],
            "final_error": float(r.final_error), "max_error": float(r.max_error),
            "t_reached": None if r.t_reached is None else float(r.t_reached), "events": int(r.n_events)}


def _opt(args: list[str], flag: str) -> str | None:
    if flag not in args:
        return None
    i = args.index(flag)
    val = args[i + 1]
    del args[i:i + 2]
    return val


def _compare(rows: list[dict], base: list[dict]) -> list[str]:
    """Lines comparing against a baseline run's rows: counts, times, per-sample value identity."""
    old = {r["index"]: r for r in base}
    both = [r for r in rows if r["index"] in old]
    keys = ("final_error", "max_error", "t_reached", "events")
    was = [r for r in both if old[r["index"]]["certified"]]
    changed = [r["index"] for r in was if any(r[k] != old[r["index"]][k] for k in keys)]
    lost = [r["index"] for r in was if not r["certified"]]
    gained = [r["index"] for r in both if r["certified"] and not old[r["index"]]["certified"]]

    def med(rs, lo=0, hi=40):
        v = [r["cpu_s"] for r in rs if lo <= r["index"] < hi]
        return (float(np.median(v)) * 1e3, float(max(v)) * 1e3) if v else (math.nan, math.nan)

    (mo, wo), (mn, wn) = med([old[r["index"]] for r in both]), med(both)
    return ["", "| | baseline | this run | ratio |", "|---|---|---|---|",
            (f"| certified | {sum(old[r['index']]['certified'] for r in both)}/{len(both)} | "
             f"{sum(r['certified'] for r in both)}/{len(both)} | |"),
            f"| median CPU 0..39 (ms) | {mo:.0f} | {mn:.0f} | {mn / mo:.2f}x |",
            f"| worst CPU 0..39 (ms) | {wo:.0f} | {wn:.0f} | {wn / wo:.2f}x |", "",
            f"Newly certified: {gained}; no longer certified: {lost or 'none'}.  Per-sample values "
            f"({', '.join(keys)}) of the {len(was)} runs the baseline certified: "
            + (f"changed on {changed}." if changed else "all identical (bit for bit).")]


def main() -> None:
    args = sys.argv[1:]
    name = _opt(args, "--out") or "formation_certified"
    baseline = _opt(args, "--baseline")  # a json this benchmark wrote for the code before
    reuse = _opt(args, "--rows")  # a json of this benchmark: re-summarise its rows, run nothing
    stop = int(args[0]) if args else 1000
    start = int(args[1]) if len(args) > 1 else 0
    design = StudyDesign()
    if reuse:
        prev = json.loads(Path(reuse).read_text())
        rows, load = prev["rows"], prev["summary"]["load"]
    else:
        rows = []
        for idx in range(start, stop):
            row = run_one(idx, design)
            rows.append(row)
            if not row["certified"]:
                print(idx, row["N"], row["reason"], flush=True)
        load = os.getloadavg()[0]
        start, stop = rows[0]["index"], rows[-1]["index"] + 1
    if reuse:
        start, stop = rows[0]["index"], rows[-1]["index"] + 1
    cert = sum(r["certified"] for r in rows)
    first = np.array([r["cpu_s"] for r in rows if r["index"] < 40])
    summary = {"samples": len(rows), "certified": cert, "load": load,
               "median_ms_0_39": float(np.median(first) * 1e3) if first.size else None,
               "worst_ms_0_39": float(first.max() * 1e3) if first.size else None,
               "median_ms_all": float(np.median([r["cpu_s"] for r in rows]) * 1e3),
               "worst_ms_all": float(max(r["cpu_s"] for r in rows) * 1e3)}
    res = ROOT / "results"
    res.mkdir(exist_ok=True)
    (res / f"{name}.json").write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    reasons: dict[str, int] = {}
    for r in rows:
        if not r["certified"]:
            key = re.sub(r"\d+", "k", re.sub(r" *(\([^)]*\)|\[[^\]]*\])", "", r["reason"].split(" near ")[0]))
            reasons[key] = reasons.get(key, 0) + 1
    lines = ["## Formation: certified validated runs", "",
             (f"Paper formation samples {start}..{stop - 1} (seed 0), event-driven to Psi with the validated "
              f"replay, as the study runs them; CPU times; machine load (1-min average) {load:.1f} on 2 cores."), "",
             (f"Certified: {cert}/{len(rows)}; CPU time per sample: median {summary['median_ms_all']:.0f} ms, "
              f"worst {summary['worst_ms_all']:.0f} ms over all.")]
    if first.size:
        lines.append(f"On samples 0..39: median {summary['median_ms_0_39']:.0f} ms, worst "
                     f"{summary['worst_ms_0_39']:.0f} ms (targets 50 ms, 2 s).")
    if baseline:
        lines.append(f"Baseline: {Path(baseline).name}.")
        lines += _compare(rows, json.loads(Path(baseline).read_text())["rows"])
    if reasons:
        lines += ["", "Refusals (reason: count): " + "; ".join(f"{k}: {v}" for k, v in sorted(reasons.items()))]
    (res / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
