"""Benchmark: start-up and answer time of ``nnverify check`` (target: < 1 s wall on a small file).

Each command is run ``--runs`` times as a fresh subprocess (Python start-up included); the table
gives the median and the minimum wall time.  Baselines measured in the same run: ``python -c
pass`` (bare interpreter) and ``python -c "import numpy, sympy, flint"`` (the unavoidable
imports for an algebraic file such as examples/triangle.json).  Also reported: the in-process
import time of ``nnverify`` (``python -X importtime``), and that no heavy module (scipy, cvxpy,
matplotlib) is imported by ``nnverify check`` on the small examples.

Run:  .venv/bin/python benchmarks/bench_cli.py [--runs N]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results"
PY = sys.executable
EXE = Path(PY).with_name("nnverify")


def wall(cmd: list[str], runs: int) -> tuple[float, float, int]:
    times, code = [], 0
    for _ in range(runs):
        t = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, cwd=ROOT)
        times.append(time.perf_counter() - t)
        code = r.returncode
    return statistics.median(times), min(times), code


def heavy_modules(args: list[str]) -> list[str]:
    code = ("import sys, runpy; sys.argv = ['nnverify'] + %r\n"
            "from nnverify.cli import main\n"
            "import io, contextlib\n"
            "with contextlib.redirect_stdout(io.StringIO()): main(sys.argv[1:])\n"
            "print(','.join(m for m in ('scipy', 'scipy.optimize', 'scipy.spatial', 'cvxpy', 'matplotlib') "
            "if m in sys.modules))" % (args,))
    r = subprocess.run([PY, "-c", code], capture_output=True, text=True, cwd=ROOT)
    return [m for m in r.stdout.strip().split(",") if m]


def peer_cases(nn: list[str]) -> list[dict]:
    folder = ROOT.parent / "shared" / "peer-cases" / "cddlib"
    out = []
    for f in sorted(folder.glob("*.json")):
        t = time.perf_counter()
        r = subprocess.run(nn + ["check", str(f), "--json"], capture_output=True, text=True, cwd=ROOT, timeout=900)
        wall_s = time.perf_counter() - t
        d = json.loads(r.stdout) if r.stdout else {}
        de = d.get("delta_exact")
        out.append({"case": f.stem, "m": d.get("dimension"), "size": d.get("size"), "exit": r.returncode,
                    "a1": d.get("a1"), "margin": None if d.get("a1_margin") is None else float(f"{d['a1_margin']:.6g}"),
                    "delta_exact": de if de is None or len(de) <= 24 else de[:21] + "...", "wall_s": wall_s})
        print(json.dumps(out[-1]), flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--peer", action="store_true",
                    help="also time one `nnverify check --json` per cddlib peer case (../shared/peer-cases)")
    args = ap.parse_args()
    nn = [str(EXE)] if EXE.exists() else [PY, "-m", "nnverify.cli"]
    cases = [
        ("python -c pass (baseline)", [PY, "-c", "pass"]),
        ("import numpy, sympy, flint (baseline)", [PY, "-c", "import numpy, sympy, flint"]),
        ("import nnverify", [PY, "-c", "import nnverify"]),
        ("nnverify check examples/triangle.json --json", nn + ["check", "examples/triangle.json", "--json"]),
        ("nnverify check examples/triangle.json", nn + ["check", "examples/triangle.json"]),
        ("nnverify check examples/cross3.json --json", nn + ["check", "examples/cross3.json", "--json"]),
        ("nnverify check examples/halfplane_fails.json --json", nn + ["check", "examples/halfplane_fails.json", "--json"]),
        ("nnverify check missing.json (exit 2)", nn + ["check", "missing.json"]),
    ]
    rows = []
    base = None
    for label, cmd in cases:
        med, mn, code = wall(cmd, args.runs)
        if base is None:
            base = med
        rows.append({"command": label, "median_s": med, "min_s": mn, "exit": code, "over_bare_python": med / base})
        print(json.dumps(rows[-1]), flush=True)
    heavy = {a: heavy_modules(a.split()) for a in ("check examples/triangle.json", "check examples/cross3.json")}
    try:
        load = os.getloadavg()
    except OSError:  # pragma: no cover
        load = None
    RESULTS.mkdir(exist_ok=True)
    meta = {"runs": args.runs, "cores": os.cpu_count(), "loadavg": load}
    (RESULTS / "cli.json").write_text(json.dumps({"meta": meta, "rows": rows, "heavy_modules": heavy}, indent=2))
    tri = next(r for r in rows if r["command"] == "nnverify check examples/triangle.json --json")
    lines = [
        "## nnverify check: start-up and answer time (target < 1 s wall on a small file)",
        "",
        f"Fresh subprocess per run, {args.runs} runs each, median and minimum wall time, Python start-up "
        f"included. Load average during the run: {load}. Ratio = median / median of bare `python -c pass`.",
        "",
        "| command | median s | min s | exit | / bare python |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| `{r['command']}` | {r['median_s']:.3f} | {r['min_s']:.3f} | {r['exit']} | {r['over_bare_python']:.1f} |")
    lines.append("")
    lines.append(f"Target met (median < 1 s for examples/triangle.json): **{tri['median_s'] < 1.0}** "
                 f"(min {tri['min_s']:.3f} s). Heavy modules imported by `nnverify check`: "
                 + "; ".join(f"{k}: {v or 'none'}" for k, v in heavy.items())
                 + ". The triangle file has `sqrt(3)/2` entries, so sympy (parsing, exact closed forms) is "
                 "unavoidable; small sets are decided by the exact simplex without importing scipy.")
    peer_rows = peer_cases(nn) if args.peer else []
    if peer_rows:
        lines += ["", "### `nnverify check` on the cddlib peer cases (one run each, exact throughout)", "",
                  "| case | m | size | exit | a1 | margin | delta_exact | wall s |", "|---|---|---|---|---|---|---|---|"]
        for r in peer_rows:
            lines.append(f"| {r['case']} | {r['m']} | {r['size']} | {r['exit']} | {r['a1']} | {r['margin']} | "
                         f"{r['delta_exact']} | {r['wall_s']:.2f} |")
        ok = all((r["a1"] is False) == r["case"].startswith("cdd_fail_") for r in peer_rows)
        lines.append("")
        lines.append(f"Every `cdd_fail_*` case fails (A1) and every other case holds: **{ok}**.")
        (RESULTS / "cli.json").write_text(json.dumps({"meta": meta, "rows": rows, "heavy_modules": heavy,
                                                      "peer": peer_rows}, indent=2))
    (RESULTS / "cli.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
