"""Exact real-algebraic inputs: `nnverify check` on sin/cos/sqrt action sets, old vs new, and the
exact algebraic delta against the exact rational delta of the same set rounded.

Writes benchmarks/results/numbers.md and numbers.json.

* check: whole-process wall time of ``python -m nnverify check FILE --json``, median of 5 runs, for
  the current tree; the baseline is the same command on the code before the number-field type
  (commit 003a63b, checked out into a temporary git worktree), one run with a timeout, reported
  as "> T s" when it does not finish.
* delta: ``delta(U, exact=True)`` in-process, algebraic set (points r_k (cos, sin)(2 pi k / 24),
  r_k rational) vs the same points rounded to 6 decimals (rational), p = 10, 100, 1000.

Usage: python benchmarks/bench_numbers.py [--quick] [--old-timeout SECONDS]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OLD_COMMIT = "003a63b"


def polygon(n: int, rot: str, radius: str = "1") -> list:
    pts = [[0, 0]]
    for k in range(n):
        pts.append([f"{radius}*cos({rot} + 2*pi*{k}/{n})", f"{radius}*sin({rot} + 2*pi*{k}/{n})"])
    return pts


def cases() -> dict[str, list]:
    return {
        "triangle r=3 rot pi/7": polygon(3, "pi/7", "3"),
        "triangle rot pi/5": polygon(3, "pi/5"),
        "4 points sin(2*pi/5)": [[0, 0], ["sin(2*pi/5)", 1], [-1, 0], [0, -1]],
        "SPEC triangle sqrt(3)/2": [[0, 0], [0, 1], ["sqrt(3)/2", "-1/2"], ["-sqrt(3)/2", "-1/2"]],
        "pentagon rot pi/7": polygon(5, "pi/7"),
        "hexagon rot pi/5": polygon(6, "pi/5"),
        "octagon rot pi/12": polygon(8, "pi/12"),
        "12-gon rot pi/5": polygon(12, "pi/5"),
        "12-gon rot pi/7": polygon(12, "pi/7"),
    }


_CPU: list[float] = []  # CPU seconds (user + sys) of the last run_check child


def run_check(src: Path, file: Path, timeout: float) -> float | None:
    """Wall seconds of one ``nnverify check`` process (None on timeout); its CPU time in _CPU."""
    import resource

    env = dict(os.environ, PYTHONPATH=str(src))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    try:
        subprocess.run([sys.executable, "-m", "nnverify", "check", str(file), "--json"], env=env, cwd=str(src),
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return None
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    _CPU[:] = [(r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)]
    return wall


def delta_rows(p: int, seed: int = 0):
    rnd = random.Random(seed)
    exact, rounded = [[0, 0]], [[0, 0]]
    for k in range(p):
        r = f"{rnd.randint(100, 200)}/100"
        j = (7 * k) % 24
        exact.append([f"{r}*cos(2*pi*{j}/24)", f"{r}*sin(2*pi*{j}/24)"])
    import sympy as sp

    for row in exact[1:]:
        rounded.append([f"{float(sp.N(sp.sympify(c), 20)):.6f}" for c in row])
    return exact, rounded


def time_delta(rows) -> tuple[float, float]:
    """(parse seconds, exact delta seconds) in this process (imports warmed up before)."""
    from nnverify.geometry.actionset import action_set
    from nnverify.geometry.voronoi import delta

    t = time.perf_counter()
    U = action_set(rows)
    t1 = time.perf_counter()
    delta(U, exact=True)
    return t1 - t, time.perf_counter() - t1


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--old-timeout", type=float, default=30.0)
    args = ap.parse_args()
    load = os.getloadavg()[0]
    cores = os.cpu_count()
    tmp = Path(tempfile.mkdtemp())
    old = tmp / "old"
    have_old = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), OLD_COMMIT],
                              capture_output=True, check=False).returncode == 0
    rows_out = []
    try:
        for name, pts in cases().items():
            f = tmp / (name.replace(" ", "_").replace("/", "_").replace("*", "") + ".json")
            f.write_text(json.dumps({"name": name, "actions": pts}))
            runs, cpus = [], []
            for _ in range(1 if args.quick else 5):
                runs.append(run_check(ROOT, f, 120.0))
                cpus.append(_CPU[0] if runs[-1] is not None else None)
            ok = all(r is not None for r in runs)
            new = statistics.median(runs) if ok else None
            new_cpu = statistics.median(cpus) if ok else None
            oldt = run_check(old, f, args.old_timeout) if have_old else None
            rows_out.append({"case": name, "actions": len(pts), "new_s": new, "new_cpu_s": new_cpu,
                             "old_s": oldt, "old_timeout_s": args.old_timeout, "target_met": new is not None and new < 1.0})
    finally:
        if have_old:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], capture_output=True, check=False)
    sys.path.insert(0, str(ROOT))
    deltas = []
    time_delta(delta_rows(100)[1])  # warm-up: imports (scipy, sympy) are not part of either time
    time_delta(delta_rows(10)[1])
    for p in ([10, 100] if args.quick else [10, 100, 1000]):
        ex, ro = delta_rows(p)
        (pa, ta), (pr, tr) = time_delta(ex), time_delta(ro)
        deltas.append({"p": p, "algebraic_s": ta, "rational_s": tr, "ratio": ta / tr, "target_met": ta / tr <= 5,
                       "algebraic_parse_s": pa, "rational_parse_s": pr})
    out = {"load_1min": load, "check": rows_out, "delta": deltas}
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    (res / "numbers.json").write_text(json.dumps(out, indent=1))

    def fmt(t, to=None):
        return f"> {to:.0f} s" if t is None else f"{t:.2f} s"

    lines = ["## Exact real-algebraic inputs (`bench_numbers.py`)", "",
             (f"Machine load (1-min average) at the start: {load:.2f} on {cores} cores (wall times scale with it; "
              f"the CPU column is the process's own user+sys time). Baseline: the code at commit {OLD_COMMIT} "
              "(sympy expressions, evalf cutoffs), one run with a timeout."), "",
             "`nnverify check FILE --json`, whole process (target < 1 s, median of 5):", "",
             "| set | actions | now (median wall) | now (median CPU) | before (wall) | ratio | < 1 s wall |",
             "|---|---|---|---|---|---|---|"]
    for r in rows_out:
        ratio = "-" if (r["new_s"] is None or r["old_s"] is None) else f"{r['new_s'] / r['old_s']:.3f}"
        if r["old_s"] is None and r["new_s"] is not None:
            ratio = f"< {r['new_s'] / r['old_timeout_s']:.3f}"
        cpu = "-" if r["new_cpu_s"] is None else f"{r['new_cpu_s']:.2f} s"
        lines.append(f"| {r['case']} | {r['actions']} | {fmt(r['new_s'], 120)} | {cpu} | {fmt(r['old_s'], r['old_timeout_s'])} | "
                     f"{ratio} | {'yes' if r['target_met'] else 'no'} |")
    lines += ["", "Exact delta, algebraic set vs the same set rounded to rationals (target ratio <= 5):", "",
              "| p | algebraic delta | rational delta | ratio | <= 5 | parse algebraic | parse rational |",
              "|---|---|---|---|---|---|---|"]
    for d in deltas:
        lines.append(f"| {d['p']} | {d['algebraic_s']:.3f} s | {d['rational_s']:.3f} s | {d['ratio']:.2f} | "
                     f"{'yes' if d['target_met'] else 'no'} | {d['algebraic_parse_s']:.3f} s | {d['rational_parse_s']:.3f} s |")
    (res / "numbers.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
