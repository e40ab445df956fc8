"""Benchmark: per-sample formation enclosures of the default report's Monte Carlo, old vs new, one run.

Runs the formation study of ``nnverify report`` (paper design, seed 0, sampled-data simulation,
fast bound effort) on samples 0..K-1 (each sample has its usual seed, so these are the report's
first K samples) twice, in subprocesses: with the baseline tree (``git archive <baseline>``,
default ``main``) and with this working tree. Reported per version and per N:

* share of samples whose certified gap (worst-case upper / exactly verified lower) is <= 1.10;
* share with a corrected bound (any method), and with a non-trivial one (upper < r);
* how many simulation end states exceed the witness (``final > lower``; and by more than 0.1 %:
  the validated end state itself is a witness only after its request is shrunk by 1e-4);
* time: the summed per-sample bound seconds (the bound call only) and the study's wall time.

Usage: ``python benchmarks/bench_formation_bounds.py [K] [baseline-ref]`` (K default 200).
Writes benchmarks/results/formation_bounds.md and .json.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent
REPO = ROOT.parent
GAP = 1.10


def _worker(out_path: str, k: int) -> None:
    """Run samples 0..k-1 of the report's formation study with the nnverify found on sys.path."""
    from nnverify.study.montecarlo import run_montecarlo

    t0 = time.perf_counter()
    res = run_montecarlo("formation", samples=1000, seed=0, workers=2, samples_range=(0, k), grid_points=241)
    wall = time.perf_counter() - t0
    rows = [{"n": o.n_agents, "r": o.initial_error, "final": o.final_error, "lower": o.worst_lower,
             "upper": o.worst_upper, "corrected": o.corrected_bound, "seconds": o.bound_seconds}
            for o in res.outcomes]
    Path(out_path).write_text(json.dumps({"wall": wall, "rows": rows}))


def _run(pythonpath: str, k: int) -> dict:
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as fh:
        out = fh.name
    env = dict(os.environ, PYTHONPATH=pythonpath, OPENBLAS_NUM_THREADS="1")
    subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", out, str(k)], env=env, check=True,
                   cwd=pythonpath)
    data = json.loads(Path(out).read_text())
    os.unlink(out)
    return data


def _fin(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def _summary(rows: list[dict]) -> dict:
    n = len(rows)
    if n == 0:
        return {}
    gaps = [r["upper"] / r["lower"] if _fin(r["lower"]) and r["lower"] > 0 and _fin(r["upper"]) else math.inf
            for r in rows]
    gaps_sorted = sorted(gaps)
    return {
        "samples": n,
        "gap_le": sum(g <= GAP for g in gaps) / n,
        "median_gap": gaps_sorted[n // 2],
        "corrected": sum(_fin(r["corrected"]) for r in rows) / n,
        "nontrivial_upper": sum(_fin(r["upper"]) and r["upper"] < r["r"] * (1 - 1e-9) for r in rows) / n,
        "final_above_lower": sum(_fin(r["lower"]) and r["final"] > r["lower"] for r in rows),
        "final_above_lower_1e3": sum(_fin(r["lower"]) and r["final"] > 1.001 * r["lower"] for r in rows),
        "bound_seconds": sum(r["seconds"] for r in rows),
    }


def _load() -> str:
    try:
        return f"{os.getloadavg()[0]:.2f} (1-min load average, 2 cores)"
    except OSError:  # pragma: no cover
        return "n/a"


def main() -> None:
    k = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    base = sys.argv[2] if len(sys.argv) > 2 else "main"
    load_before = _load()
    with tempfile.TemporaryDirectory() as tmp:
        tar = Path(tmp) / "base.tar"
        subprocess.run(["git", "-C", str(REPO), "archive", "-o", str(tar), base], check=True)
        with tarfile.open(tar) as tf:
            tf.extractall(Path(tmp) / "base", filter="data")
        old = _run(str(Path(tmp) / "base"), k)
    new = _run(str(REPO), k)
    result = {"K": k, "baseline": base, "load_before": load_before, "load_after": _load(), "versions": {}}
    for name, data in (("old", old), ("new", new)):
        rows = data["rows"]
        per_n = {str(n): _summary([r for r in rows if r["n"] == n]) for n in sorted({r["n"] for r in rows})}
        result["versions"][name] = {"wall": data["wall"], "all": _summary(rows), "per_n": per_n}
    out_dir = ROOT / "results"
    out_dir.mkdir(exist_ok=True)
    (out_dir / "formation_bounds.json").write_text(json.dumps(result, indent=1))
    (out_dir / "formation_bounds.md").write_text(_markdown(result))
    print(_markdown(result))


def _markdown(res: dict) -> str:
    o, n = res["versions"]["old"], res["versions"]["new"]
    lines = [
        "## Formation enclosures of the report's Monte Carlo (old vs new, same run)",
        "",
        (f"Samples 0..{res['K'] - 1} of the default `nnverify report` formation study (seed 0, sampled-data "
         f"simulation, fast bound effort, 2 workers); baseline `{res['baseline']}` (git archive) vs this tree. "
         f"Gap = certified upper / exactly verified lower of sup ||e|| over Psi ∩ {{||e|| <= r}}. "
         f"Machine load before/after: {res['load_before']} / {res['load_after']}."),
        "",
        ("| version | gap <= 1.10 | median gap | corrected bound | upper < r | final > lower | final > 1.001 lower | "
         "bound s (sum) | study wall s |"),
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, v in (("old", o), ("new", n)):
        a = v["all"]
        lines.append(f"| {name} | {a['gap_le']:.3f} | {a['median_gap']:.3f} | {a['corrected']:.3f} | "
                     f"{a['nontrivial_upper']:.3f} | {a['final_above_lower']} | {a['final_above_lower_1e3']} | "
                     f"{a['bound_seconds']:.1f} | "
                     f"{v['wall']:.1f} |")
    ratio = n["all"]["bound_seconds"] / max(o["all"]["bound_seconds"], 1e-9)
    lines += ["", f"Bound time new/old: {ratio:.2f}; study wall new/old: {n['wall'] / max(o['wall'], 1e-9):.2f}.",
              "", "| N | samples | gap <= 1.10 old | new | corrected old | new | median gap old | new |",
              "|---|---|---|---|---|---|---|---|"]
    for key in n["per_n"]:
        a, b = o["per_n"].get(key, {}), n["per_n"][key]
        lines.append(f"| {key} | {b['samples']} | {a.get('gap_le', math.nan):.3f} | {b['gap_le']:.3f} | "
                     f"{a.get('corrected', math.nan):.3f} | {b['corrected']:.3f} | "
                     f"{a.get('median_gap', math.nan):.3f} | {b['median_gap']:.3f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        _worker(sys.argv[2], int(sys.argv[3]))
    else:
        main()
