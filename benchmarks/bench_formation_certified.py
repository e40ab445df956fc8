"""Benchmark: how many of the paper's formation samples the validated replay certifies.

Runs samples [START, STOP) of the paper formation study (master seed 0, as the report builds
them: nnverify.study.sample.build_sample) event-driven with the validated replay, t_end = inf,
and records per sample: certified, the refusal reason, final/max error, t_reached, the event
count and the CPU time.  Writes benchmarks/results/formation_certified.json (per sample) and
.md (counts, refusal reasons, median / worst CPU time on samples 0..39).

Usage: python benchmarks/bench_formation_certified.py [STOP] [START] [--out NAME]
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

from nnverify.loop.simulation import simulate  # noqa: E402
from nnverify.study.design import StudyDesign  # noqa: E402
from nnverify.study.sample import SampleConfig, build_sample  # noqa: E402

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


def main() -> None:
    args = sys.argv[1:]
    name = "formation_certified"
    if "--out" in args:
        i = args.index("--out")
        name = args[i + 1]
        del args[i:i + 2]
    stop = int(args[0]) if args else 1000
    start = int(args[1]) if len(args) > 1 else 0
    design = StudyDesign()
    rows = []
    for idx in range(start, stop):
        row = run_one(idx, design)
        rows.append(row)
        if not row["certified"]:
            print(idx, row["N"], row["reason"], flush=True)
    cert = sum(r["certified"] for r in rows)
    first = np.array([r["cpu_s"] for r in rows if r["index"] < 40])
    summary = {"samples": len(rows), "certified": cert, "load": os.getloadavg()[0],
               "median_ms_0_39": float(np.median(first) * 1e3) if first.size else None,
               "worst_ms_0_39": float(first.max() * 1e3) if first.size else None,
               "median_ms_all": float(np.median([r["cpu_s"] for r in rows]) * 1e3)}
    res = ROOT / "results"
    res.mkdir(exist_ok=True)
    (res / f"{name}.json").write_text(json.dumps({"summary": summary, "rows": rows}, indent=1))
    reasons: dict[str, int] = {}
    for r in rows:
        if not r["certified"]:
            key = r["reason"].split(" near ")[0].split(" (")[0]
            reasons[key] = reasons.get(key, 0) + 1
    lines = ["## Formation: certified validated runs", "",
             f"Paper formation samples {start}..{stop - 1} (seed 0), event-driven to Psi with the validated "
             f"replay; CPU times; machine load (1-min average) {summary['load']:.1f} on 2 cores.", "",
             f"Certified: {cert}/{len(rows)}."]
    if first.size:
        lines.append(f"CPU time per sample on 0..39: median {summary['median_ms_0_39']:.0f} ms, worst "
                     f"{summary['worst_ms_0_39']:.0f} ms (targets 50 ms, 2 s).")
    if reasons:
        lines += ["", "Refusals (reason: count): " + "; ".join(f"{k}: {v}" for k, v in sorted(reasons.items()))]
    (res / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
