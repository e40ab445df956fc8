"""Exact real-algebraic inputs (sin/cos/sqrt strings): whole-process commands and in-process exact
kernels, measured for the current tree and for baselines checked out into temporary git worktrees.

Writes benchmarks/results/numbers.md and numbers.json.

Baselines:

* ``prev`` (commit PREV_COMMIT): the number-field type before this round (sympy witness test in
  the worst case, eager algebraic delta rows, rationalised exact simulation);
* ``orig`` (commit ORIG_COMMIT, only with ``--orig``): the code before the number-field type
  (sympy expressions, evalf cutoffs), one run with a timeout, "> T s" when it does not finish.

Measured (median wall of ``--runs`` runs, and the median CPU time user+sys of the process):

* ``nnverify check FILE --json`` on 2-D triangle / regular-polygon sin/cos/sqrt sets (target < 1 s);
* ``nnverify bound FILE --json`` on a 7-agent triangle strip, every agent the triangle of radius 3
  rotated by pi/5 written as ``3*cos(pi/5)`` etc. (target < 5 s);
* ``nnverify report --system FILE --samples 4`` on a 5-agent strip of cos(2 pi k/5) pentagons
  (target < 30 s; one run per tree);
* in-process, CPU time, median of 11 fresh sets: ``delta(U, exact=True)`` for points
  r_k (cos, sin)(2 pi j_k/24) vs the same points rounded to 6 decimals (target ratio <= 5);
* in-process: exact event simulation (``simulate(S, exact=True)``) of a 5-agent strip with
  sqrt(3)/2 triangles and cos(2 pi k/5) pentagons, and whether it was rationalised.

Usage: python benchmarks/bench_numbers.py [--quick] [--orig] [--runs N] [--old-timeout SECONDS]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PREV_COMMIT = "c9deede"
ORIG_COMMIT = "003a63b"


def polygon(n: int, rot: str, radius: str = "1") -> list:
    pts = [[0, 0]]
    for k in range(n):
        pts.append([f"{radius}*cos({rot} + 2*pi*{k}/{n})", f"{radius}*sin({rot} + 2*pi*{k}/{n})"])
    return pts


def check_cases() -> dict[str, list]:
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


def strip(n: int, sets: list) -> dict:
    edges = [[i, i + 1] for i in range(n - 1)] + [[i, i + 2] for i in range(n - 2)]
    return {"name": f"strip{n}", "dimension": 2, "agents": n, "edges": edges,
            "agent_actions": [sets[i % len(sets)] for i in range(n)]}


def strip7() -> dict:
    tri = [[0, 0], ["3*cos(pi/5)", "3*sin(pi/5)"], ["3*cos(pi/5 + 2*pi/3)", "3*sin(pi/5 + 2*pi/3)"],
           ["3*cos(pi/5 - 2*pi/3)", "3*sin(pi/5 - 2*pi/3)"]]
    return strip(7, [tri])


def pent5() -> dict:
    return strip(5, [[[0, 0]] + [[f"cos(2*pi*{k}/5)", f"sin(2*pi*{k}/5)"] for k in range(5)]])


def run_cmd(src: Path, args: list[str], timeout: float) -> tuple[float | None, float | None]:
    """(wall seconds, CPU seconds of the process tree) of ``python -m nnverify ARGS`` (None on timeout)."""
    import resource

    env = dict(os.environ, PYTHONPATH=str(src))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    try:
        subprocess.run([sys.executable, "-m", "nnverify", *args], env=env, cwd=str(src),
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return None, None
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def median_cmd(src: Path, args: list[str], runs: int, timeout: float) -> dict:
    walls, cpus = [], []
    for _ in range(runs):
        w, c = run_cmd(src, args, timeout)
        if w is None:
            return {"wall_s": None, "cpu_s": None, "runs": runs}
        walls.append(w)
        cpus.append(c)
    return {"wall_s": statistics.median(walls), "cpu_s": statistics.median(cpus), "runs": runs}


# in-process kernels, run in a child process with the tree on PYTHONPATH (identical code for both)
_KERNELS = r'''
import json, random, statistics, sys, time, math
from nnverify.geometry.actionset import action_set
from nnverify.geometry.voronoi import delta

def rows(p, seed=0):
    rnd = random.Random(seed)
    ex, ro = [[0, 0]], [[0, 0]]
    for k in range(p):
        r = rnd.randint(100, 200)
        j = (7 * k) % 24
        ex.append([f"{r}/100*cos(2*pi*{j}/24)", f"{r}/100*sin(2*pi*{j}/24)"])
        a = 2 * math.pi * j / 24
        ro.append([f"{r / 100 * math.cos(a):.6f}", f"{r / 100 * math.sin(a):.6f}"])
    return ex, ro

def med(r, k):
    ts = []
    for _ in range(k):
        U = action_set(r)
        t = time.process_time()
        delta(U, exact=True)
        ts.append(time.process_time() - t)
    return statistics.median(ts)

out = {"delta": [], "sim": None}
ex, ro = rows(100); med(ex, 2); med(ro, 2)  # warm-up: imports and field construction
for p in [int(v) for v in sys.argv[1].split(",")]:
    ex, ro = rows(p)
    a, r = med(ex, 11), med(ro, 11)
    out["delta"].append({"p": p, "algebraic_s": a, "rational_s": r, "ratio": a / r})
from nnverify.loop.graphs import triangle_strip_graph
from nnverify.loop.simulation import simulate
from nnverify.loop.system import make_system
tri = action_set([[0, 0], [0, 1], ["sqrt(3)/2", "-1/2"], ["-sqrt(3)/2", "-1/2"]])
pent = action_set([[0, 0]] + [[f"cos(2*pi*{k}/5)", f"sin(2*pi*{k}/5)"] for k in range(5)])
S = make_system(triangle_strip_graph(5), agent_actions=[tri, pent, tri, pent, tri])
simulate(S, rng=0, exact=True, t_end=math.inf)
te, tf, ev, rat, dev = [], [], 0, False, 0.0
for seed in range(5):
    t = time.process_time(); e = simulate(S, rng=seed, exact=True, t_end=math.inf); te.append(time.process_time() - t)
    t = time.process_time(); f = simulate(S, rng=seed, t_end=math.inf); tf.append(time.process_time() - t)
    ev += e.n_events
    rat = rat or bool(e.rationalised)
    dev = max(dev, float(abs(e.final_state - f.final_state).max()))
kind = type(e.exact_times[-1]).__name__
out["sim"] = {"exact_s": statistics.median(te), "float_s": statistics.median(tf), "events": ev,
              "rationalised": rat, "max_final_state_diff": dev, "time_type": kind}
print(json.dumps(out))
'''


def kernels(src: Path, ps: list[int]) -> dict | None:
    env = dict(os.environ, PYTHONPATH=str(src))
    r = subprocess.run([sys.executable, "-c", _KERNELS, ",".join(map(str, ps))], env=env, cwd=str(src),
                       capture_output=True, text=True, timeout=900, check=False)
    if r.returncode != 0:
        print(r.stderr[-2000:], file=sys.stderr)
        return None
    return json.loads(r.stdout.strip().splitlines()[-1])


def _worktree(commit: str, tmp: Path, name: str) -> Path | None:
    path = tmp / name
    ok = subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), commit],
                        capture_output=True, check=False).returncode == 0
    return path if ok else None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="1 run per command, fewer cases")
    ap.add_argument("--orig", action="store_true", help=f"also time the original code {ORIG_COMMIT} (check only)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--old-timeout", type=float, default=30.0)
    ap.add_argument("--render", action="store_true", help="only re-render numbers.md from numbers.json")
    args = ap.parse_args()
    res = ROOT / "benchmarks" / "results"
    if args.render:
        lines = render(json.loads((res / "numbers.json").read_text()))
        (res / "numbers.md").write_text("\n".join(lines) + "\n")
        print("\n".join(lines))
        return
    runs = 1 if args.quick else args.runs
    load = os.getloadavg()[0]
    tmp = Path(tempfile.mkdtemp())
    trees = {"now": ROOT}
    made = []
    for name, commit in (("prev", PREV_COMMIT),) + ((("orig", ORIG_COMMIT),) if args.orig else ()):
        p = _worktree(commit, tmp, name)
        if p is not None:
            trees[name] = p
            made.append(p)
    out: dict = {"load_1min_start": load, "cores": os.cpu_count(), "prev_commit": PREV_COMMIT,
                 "orig_commit": ORIG_COMMIT if args.orig else None, "check": [], "bound": {}, "report": {},
                 "kernels": {}}
    try:
        cases = check_cases()
        if args.quick:
            cases = dict(list(cases.items())[:3])
        for name, pts in cases.items():
            f = tmp / (name.replace(" ", "_").replace("/", "_").replace("*", "").replace("=", "") + ".json")
            f.write_text(json.dumps({"name": name, "actions": pts}))
            row = {"case": name, "actions": len(pts)}
            for tree, src in trees.items():
                r = 1 if tree == "orig" else runs
                to = args.old_timeout if tree == "orig" else 120.0
                row[tree] = median_cmd(src, ["check", str(f), "--json"], r, to)
            out["check"].append(row)
        f7 = tmp / "strip7.json"
        f7.write_text(json.dumps(strip7()))
        f5 = tmp / "pent5.json"
        f5.write_text(json.dumps(pent5()))
        for tree, src in trees.items():
            if tree == "orig":
                continue
            out["bound"][tree] = median_cmd(src, ["bound", str(f7), "--json"], runs, 300.0)
            out["report"][tree] = median_cmd(src, ["report", "--system", str(f5), "--samples", "4", "--out",
                                                   str(tmp / f"rep_{tree}"), "--no-progress", "--json"], 1, 600.0)
            out["kernels"][tree] = kernels(src, [10, 100] if args.quick else [10, 100, 1000])
    finally:
        for p in made:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(p)],
                           capture_output=True, check=False)
    out["load_1min_end"] = os.getloadavg()[0]
    res.mkdir(parents=True, exist_ok=True)
    (res / "numbers.json").write_text(json.dumps(out, indent=1))
    lines = render(out)
    (res / "numbers.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def _t(d: dict | None, key: str = "wall_s", to: float | None = None) -> str:
    if d is None:
        return "-"
    v = d.get(key)
    if v is None:
        return f"> {to:.0f} s" if to else "timeout"
    return f"{v:.2f} s"


def _ratio(a: dict | None, b: dict | None, key: str = "wall_s") -> str:
    if not a or not b or a.get(key) is None or b.get(key) is None:
        return "-"
    return f"{a[key] / b[key]:.2f}"


def render(out: dict) -> list[str]:
    orig = out.get("orig_commit")
    lines = ["## Exact real-algebraic inputs (`bench_numbers.py`)", "",
             (f"Machine load (1-min average): {out['load_1min_start']:.2f} at the start, {out['load_1min_end']:.2f} at "
              f"the end, on {out['cores']} cores; wall times scale with the load, the CPU columns are the process's "
              f"own user+sys time (the better guide on a loaded machine; contention inflates it too). "
              f"Baseline `prev`: commit {out['prev_commit']} (the number-field type before this "
              "round), measured in the same run" + (f"; `orig`: commit {orig} (sympy expressions), one run" if orig else "")
              + "."), "",
             "`nnverify check FILE --json`, whole process, median (target < 1 s):", "",
             "| set | actions | now wall | now CPU | prev wall | prev CPU | now/prev (CPU) |"
             + (" orig wall |" if orig else "") + " < 1 s wall | < 1 s CPU |",
             "|---|---|---|---|---|---|---|" + ("---|" if orig else "") + "---|---|"]
    for r in out["check"]:
        now, prev = r.get("now"), r.get("prev")
        ok = now and now["wall_s"] is not None and now["wall_s"] < 1.0
        okc = now and now["cpu_s"] is not None and now["cpu_s"] < 1.0
        lines.append(f"| {r['case']} | {r['actions']} | {_t(now)} | {_t(now, 'cpu_s')} | {_t(prev)} | "
                     f"{_t(prev, 'cpu_s')} | {_ratio(now, prev, 'cpu_s')} |"
                     + (f" {_t(r.get('orig'), to=30)} |" if orig else "") + f" {'yes' if ok else 'no'} | "
                     f"{'yes' if okc else 'no'} |")
    b, rp = out["bound"], out["report"]
    lines += ["", "Whole-process commands on systems (median wall; CPU includes worker processes):", "",
              "| command | target | now wall | now CPU | prev wall | prev CPU | now/prev (CPU) | met (wall) | met (CPU) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for label, d, target in (("`bound` 7-agent strip, 3*cos(pi/5) triangles", b, 5.0),
                             ("`report --system` 5-agent cos(2 pi/5) strip, 4 samples", rp, 30.0)):
        now, prev = d.get("now"), d.get("prev")
        ok = now and now["wall_s"] is not None and now["wall_s"] < target
        okc = now and now["cpu_s"] is not None and now["cpu_s"] < target
        lines.append(f"| {label} | < {target:.0f} s | {_t(now)} | {_t(now, 'cpu_s')} | {_t(prev)} | {_t(prev, 'cpu_s')} | "
                     f"{_ratio(now, prev, 'cpu_s')} | {'yes' if ok else 'no'} | {'yes' if okc else 'no'} |")
    kn, kp = out["kernels"].get("now"), out["kernels"].get("prev")
    lines += ["", "Exact delta, algebraic set vs the same set rounded to rationals, in-process CPU time, median of 11 "
              "(target ratio <= 5):", "",
              "| p | algebraic (now) | rational (now) | ratio now | ratio prev | <= 5 |", "|---|---|---|---|---|---|"]
    prev_by_p = {d["p"]: d for d in (kp or {}).get("delta", [])}
    for d in (kn or {}).get("delta", []):
        pp = prev_by_p.get(d["p"])
        prev_ratio = f"{pp['ratio']:.2f}" if pp else "-"
        lines.append(f"| {d['p']} | {d['algebraic_s'] * 1e3:.2f} ms | {d['rational_s'] * 1e3:.2f} ms | {d['ratio']:.2f} | "
                     f"{prev_ratio} | {'yes' if d['ratio'] <= 5 else 'no'} |")
    lines += ["", "Exact event simulation, 5-agent strip of sqrt(3)/2 triangles and cos(2 pi k/5) pentagons, 5 seeds "
              "(median CPU per run):", "",
              "| tree | exact run | float run | events (5 runs) | event-time type | rationalised | max abs diff to float |",
              "|---|---|---|---|---|---|---|"]
    for tree, k in (("now", kn), ("prev", kp)):
        s = (k or {}).get("sim")
        if s:
            lines.append(f"| {tree} | {s['exact_s'] * 1e3:.1f} ms | {s['float_s'] * 1e3:.1f} ms | {s['events']} | "
                         f"{s['time_type']} | {s['rationalised']} | {s['max_final_state_diff']:.1e} |")
    return lines


if __name__ == "__main__":
    main()
