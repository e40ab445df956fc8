"""Regular polygons with sin/cos/sqrt coordinates: a sweep for the worst ``nnverify check`` times.

Writes benchmarks/results/polygons.md and polygons.json.

The sets are the regular p-gons (p = 3..12) of radius r in {1, 1/7, sqrt(2), sqrt(3)/2}, rotated
by k pi/q (pi/5, 3 pi/7, pi/9, 8 pi/9, 3 pi/11, pi/13, pi/17, 5 pi/24), written as
``(r)*cos(k*pi/q + 2*pi*j/p)``, with the action 0 at the centre ((A1) holds), and translated so
that its vertex j = 0 is the action 0 ((A1) fails: 0 is on the boundary of the hull).

Two stages, for the current tree and for the baseline commit BASE_COMMIT (checked out into a
temporary git worktree), measured in the same run:

1. screen: every set of the grid, in a child forked from a process that has imported nnverify
   (fresh caches per set; the time excludes the interpreter start and the imports), the
   analysis of ``nnverify check`` (``nnverify.cli.check.analyse``); the JSON payloads of the two
   trees are compared (they must be identical: exact results are unchanged);
2. whole process: for the TOP worst sets of either tree, ``nnverify check FILE --json`` as a
   subprocess, median wall and CPU of ``--runs`` runs (target < 1 s).

Usage: python benchmarks/bench_polygons.py [--quick] [--runs N] [--top N] [--no-base]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASE_COMMIT = "eb815b8"
RADII = ["1", "1/7", "sqrt(2)", "sqrt(3)/2"]
ROTATIONS = [(1, 5), (3, 7), (1, 9), (8, 9), (3, 11), (1, 13), (1, 17), (5, 24)]  # k pi / q


def polygon(p: int, rot: str, radius: str, centred: bool) -> list:
    """The p-gon around 0 plus the action 0 (centred), or translated so that vertex 0 is at 0."""
    pts: list = [[0, 0]]
    for j in range(p):
        ang = f"{rot} + 2*pi*{j}/{p}"
        if centred:
            pts.append([f"({radius})*cos({ang})", f"({radius})*sin({ang})"])
        elif j:
            pts.append([f"({radius})*cos({ang}) - ({radius})*cos({rot})",
                        f"({radius})*sin({ang}) - ({radius})*sin({rot})"])
    return pts


def grid(quick: bool) -> list[dict]:
    rots = ROTATIONS
    ps = range(3, 13)
    if quick:
        rots, ps = [(1, 5), (3, 11), (8, 9)], [3, 7, 11]
    out = []
    for p in ps:
        for k, q in rots:
            for r in RADII:
                for centred in (True, False):
                    name = f"{p}-gon r={r} rot {k}pi/{q}" + ("" if centred else " at a vertex")
                    out.append({"case": name, "p": p, "rot": f"{k}*pi/{q}", "radius": r, "centred": centred,
                                "actions": p + int(centred), "points": polygon(p, f"{k}*pi/{q}", r, centred)})
    return out


# stage 1, run with the tree on PYTHONPATH: read cases (file paths) from argv[1], one fork per case
_SCREEN = r'''
import json, os, sys, time, hashlib, select, signal
TIMEOUT = float(sys.argv[2])
import sympy, numpy, flint  # noqa: F401 - imported before forking, as in every process
import nnverify.cli.check as check
cases = json.loads(open(sys.argv[1]).read())
log = open(sys.argv[1] + ".log", "w")  # progress, one line per set
out = []
for path in cases:
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        t = time.perf_counter(); c = time.process_time()
        try:
            payload, _ = check.analyse(path)
            payload.pop("file", None)
            payload.pop("version", None)
            h = hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]
            res = {"ok": True, "hash": h, "a1": payload["a1"]}
        except Exception as exc:  # noqa: BLE001
            res = {"ok": False, "error": type(exc).__name__ + ": " + str(exc)[:200]}
        res["wall_s"] = time.perf_counter() - t
        res["cpu_s"] = time.process_time() - c
        os.write(w, json.dumps(res).encode())
        os.close(w)
        os._exit(0)
    os.close(w)
    data = b""
    t = time.perf_counter()
    while True:
        left = TIMEOUT - (time.perf_counter() - t)
        ready = select.select([r], [], [], max(left, 0))[0]
        if not ready:  # too slow: stopped, recorded as the timeout
            os.kill(pid, signal.SIGKILL)
            data = None
            break
        chunk = os.read(r, 65536)
        if not chunk:
            break
        data += chunk
    os.close(r)
    os.waitpid(pid, 0)
    out.append(json.loads(data) if data is not None else
               {"ok": False, "error": f"timeout > {TIMEOUT:.0f} s", "wall_s": TIMEOUT, "cpu_s": None, "timeout": True})
    log.write(f"{path} {out[-1]['wall_s']:.3f} {out[-1]['cpu_s']} {out[-1].get('hash', out[-1].get('error', '?')[:9]).replace(' ', '_')}\n")
    log.flush()
print(json.dumps(out))
'''


def screen(src: Path, files: list[str], tmp: Path, timeout: float) -> list[dict]:
    lst = tmp / f"cases_{src.name}.json"
    lst.write_text(json.dumps(files))
    env = dict(os.environ, PYTHONPATH=str(src))
    r = subprocess.run([sys.executable, "-c", _SCREEN, str(lst), str(timeout)], env=env, cwd=str(src), capture_output=True,
                       text=True, timeout=7200, check=False)
    if r.returncode != 0:
        print(r.stderr[-3000:], file=sys.stderr)
        raise SystemExit(1)
    return json.loads(r.stdout.strip().splitlines()[-1])


def run_cmd(src: Path, args: list[str], timeout: float) -> tuple[float, float, int]:
    """(wall s, CPU s, exit code) of ``python -m nnverify ARGS``."""
    import resource
    import time

    env = dict(os.environ, PYTHONPATH=str(src))
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-m", "nnverify", *args], env=env, cwd=str(src),
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return timeout, float("nan"), -1
    wall = time.perf_counter() - t
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), p.returncode


def whole(src: Path, f: str, runs: int, timeout: float) -> dict:
    got = [run_cmd(src, ["check", f, "--json"], timeout)]
    if got[0][2] != -1:  # a run that timed out is not repeated
        got += [run_cmd(src, ["check", f, "--json"], timeout) for _ in range(runs - 1)]
    return {"wall_s": statistics.median(g[0] for g in got), "cpu_s": statistics.median(g[1] for g in got),
            "exit": got[0][2], "runs": len(got)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="a small grid")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--top", type=int, default=12, help="whole-process runs for this many worst sets")
    ap.add_argument("--no-base", action="store_true", help="the current tree only")
    ap.add_argument("--src", default=str(ROOT), help="the tree measured as `now` (default: this one)")
    ap.add_argument("--timeout", type=float, default=40.0, help="screen: stop a set after this many seconds")
    ap.add_argument("--render", action="store_true", help="only re-render polygons.md from polygons.json")
    ap.add_argument("--from-logs", metavar="DIR", help="render polygons.md from the screen logs of an interrupted run")
    ap.add_argument("--now-commit", default="this tree", help="--from-logs: the commit measured as `now`")
    args = ap.parse_args()
    res = ROOT / "benchmarks" / "results"
    if args.from_logs:
        text = render_logs(Path(args.from_logs), args.now_commit)
        d = Path(args.from_logs)
        raw = {p.name[len("cases_"):-len(".json.log")]: {json.loads(Path(f).read_text())["name"]: v
                                                          for f, v in _read_log(p).items()}
               for p in sorted(d.glob("cases_*.json.log"))}
        (res / "polygons.json").write_text(json.dumps({"now_commit": args.now_commit, "base_commit": BASE_COMMIT,
                                                       "screen_wall_cpu_hash": raw}, indent=1))
        (res / "polygons.md").write_text(text)
        print(text)
        return
    if args.render:
        text = render(json.loads((res / "polygons.json").read_text()))
        (res / "polygons.md").write_text(text)
        print(text)
        return
    tmp = Path(tempfile.mkdtemp())
    cases = grid(args.quick)
    files = []
    for i, c in enumerate(cases):
        f = tmp / f"case{i}.json"
        f.write_text(json.dumps({"name": c["case"], "actions": c["points"]}))
        files.append(str(f))
    trees = {"now": Path(args.src)}
    made = []
    if not args.no_base:
        path = tmp / "base"
        if subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), BASE_COMMIT],
                          capture_output=True, check=False).returncode == 0:
            trees["base"] = path
            made.append(path)
    out: dict = {"load_1min_start": os.getloadavg()[0], "cores": os.cpu_count(), "base_commit": BASE_COMMIT,
                 "cases": len(cases), "screen": {}, "whole": []}
    try:
        for tree, src in trees.items():
            out["screen"][tree] = screen(src, files, tmp, args.timeout)
        worst: list[int] = []
        for tree in trees:
            order = sorted(range(len(cases)), key=lambda i: -out["screen"][tree][i]["wall_s"])
            worst += [i for i in order[: args.top] if i not in worst]
        for i in worst:
            row = {"case": cases[i]["case"], "actions": cases[i]["actions"], "index": i}
            for tree, src in trees.items():
                row[tree] = whole(src, files[i], args.runs, 3 * args.timeout)
                row[tree]["screen_s"] = out["screen"][tree][i]["wall_s"]
            out["whole"].append(row)
    finally:
        for p in made:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(p)],
                           capture_output=True, check=False)
    out["load_1min_end"] = os.getloadavg()[0]
    out["names"] = [c["case"] for c in cases]
    res.mkdir(parents=True, exist_ok=True)
    (res / "polygons.json").write_text(json.dumps(out, indent=1))
    text = render(out)
    (res / "polygons.md").write_text(text)
    print(text)


def _stats(rows: list[dict]) -> tuple[float, float, float]:
    w = sorted(r["wall_s"] for r in rows)
    return statistics.median(w), w[int(0.9 * (len(w) - 1))], w[-1]


def render(out: dict) -> str:
    sc = out["screen"]
    names = out["names"]
    trees = list(sc)
    lines = ["## Regular polygons with sin/cos/sqrt coordinates (`bench_polygons.py`)", "",
             (f"Machine load (1-min average): {out['load_1min_start']:.2f} at the start, {out['load_1min_end']:.2f} at "
              f"the end, on {out['cores']} cores. Grid: {out['cases']} sets (p = 3..12; radius 1, 1/7, sqrt(2), "
              "sqrt(3)/2; rotation pi/5, 3 pi/7, pi/9, 8 pi/9, 3 pi/11, pi/13, pi/17, 5 pi/24; centred at the "
              f"action 0, or with a vertex at 0). Baseline `base`: commit {out['base_commit']}, measured in the same run."), ""]
    if "base" in sc:
        same = sum(1 for a, b in zip(sc["now"], sc["base"]) if a.get("hash") == b.get("hash") and a["ok"] and b["ok"])
        diff = [(names[i], a, b) for i, (a, b) in enumerate(zip(sc["now"], sc["base"]))
                if not (a.get("hash") == b.get("hash") and a["ok"] and b["ok"])]
        lines += [(f"Exact results: the `check` JSON payloads (all keys but `file`, `version`) of `now` and `base` "
                   f"are identical on {same} of {out['cases']} sets.")]
        if diff:
            lines += ["Sets where they differ (base: error/timeout, or another representation of the same value):", "",
                      "| set | now | base | same (A1) verdict |", "|---|---|---|---|"]
            for n, a, b in diff:
                def _d(r):
                    return "ok" if r["ok"] else r["error"][:60].replace("|", "/")
                lines.append(f"| {n} | {_d(a)} | {_d(b)} | {a.get('a1') == b.get('a1') if a['ok'] and b['ok'] else '-'} |")
        lines.append("")
    errors = [(names[i], r["error"][:120]) for i, r in enumerate(sc["now"]) if not r["ok"]]
    lines += ["Screen (analysis only, forked after the imports; seconds):", "",
              "| tree | median | 90th percentile | max | sets > 0.5 s | errors |", "|---|---|---|---|---|---|"]
    for t in trees:
        med, p90, mx = _stats(sc[t])
        n5 = sum(1 for r in sc[t] if r["wall_s"] > 0.5)
        nerr = sum(1 for r in sc[t] if not r["ok"])
        lines.append(f"| {t} | {med:.3f} | {p90:.3f} | {mx:.3f} | {n5} | {nerr} |")
    for t in trees:
        order = sorted(range(len(names)), key=lambda i: -sc[t][i]["wall_s"])[:8]
        lines += ["", f"Worst sets of the screen, `{t}` (wall / CPU seconds): " + "; ".join(
            f"{names[i]} {sc[t][i]['wall_s']:.2f} / " + (f"{sc[t][i]['cpu_s']:.2f}" if sc[t][i]["cpu_s"] is not None
                                                       else "-") for i in order)]
    lines += ["", ("`nnverify check FILE --json`, whole process, median of "
                   f"{out['whole'][0]['now']['runs'] if out['whole'] else '-'} runs, the worst sets of the screen "
                   "(target < 1 s):"), ""]
    head = "| set | actions | now wall | now CPU |"
    sep = "|---|---|---|---|"
    if "base" in trees:
        head += " base wall | base CPU | base/now (wall) |"
        sep += "---|---|---|"
    lines += [head + " < 1 s (now) |", sep + "---|"]
    for r in sorted(out["whole"], key=lambda r: -r["now"]["wall_s"]):
        now = r["now"]
        s = f"| {r['case']} | {r['actions']} | {now['wall_s']:.2f} s | {now['cpu_s']:.2f} s |"
        if "base" in r:
            b = r["base"]
            s += f" {b['wall_s']:.2f} s | {b['cpu_s']:.2f} s | {b['wall_s'] / now['wall_s']:.2f} |"
        lines.append(s + f" {'yes' if now['wall_s'] < 1.0 else 'no'} |")
    if errors:
        lines += ["", "Errors (now): " + "; ".join(f"{n}: {e}" for n, e in errors[:10])]
    return "\n".join(lines) + "\n"


def _read_log(path: Path) -> dict[str, tuple]:
    out = {}
    for line in path.read_text().splitlines():
        f, w, c, *h = line.split()
        out[f] = (float(w), None if c == "None" else float(c), h[0] if h else None)
    return out


def render_logs(d: Path, now_commit: str) -> str:
    """The screen statistics of a run stopped before its whole-process stage (from the logs)."""
    logs = {p.name[len("cases_"):-len(".json.log")]: _read_log(p) for p in sorted(d.glob("cases_*.json.log"))}
    trees = sorted(logs, key=lambda t: t == "base")
    files = list(logs[trees[0]])
    names = {f: json.loads(Path(f).read_text())["name"] for f in files}
    lines = ["## Regular polygons with sin/cos/sqrt coordinates (`bench_polygons.py`)", "",
             (f"Screen of {len(files)} sets (p = 3..12; radius 1, 1/7, sqrt(2), sqrt(3)/2; rotation pi/5, 3 pi/7, pi/9, "
              "8 pi/9, 3 pi/11, pi/13, pi/17, 5 pi/24; centred at the action 0, or with a vertex at 0), analysis only, "
              f"forked after the imports, stopped at 40 s wall; trees: `now` = {now_commit}, `base` = commit "
              f"{BASE_COMMIT}. Rendered from the screen logs (the run was stopped before its whole-process stage); "
              "the machine was heavily loaded (1-min load 9-14 on 2 cores), so CPU seconds are the guide."), "",
             "| tree | sets | median wall | 90th pct wall | max wall | median CPU | 90th pct CPU | max CPU | CPU > 0.5 s | stopped |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for t in trees:
        tab = logs[t]
        w = sorted(x[0] for x in tab.values())
        c = sorted(x[1] if x[1] is not None else math.inf for x in tab.values())
        q = int(0.9 * (len(w) - 1))
        stopped = sum(1 for x in tab.values() if x[1] is None)
        mx = f"{c[-1]:.2f}" if math.isfinite(c[-1]) else "stopped"
        lines.append(f"| {t} | {len(tab)} | {statistics.median(w):.2f} | {w[q]:.2f} | {w[-1]:.2f} | "
                     f"{statistics.median(c):.2f} | {c[q]:.2f} | {mx} | {sum(1 for v in c if v > 0.5)} | {stopped} |")
    for t in trees:
        tab = logs[t]
        order = sorted(files, key=lambda f: -(tab[f][1] if tab[f][1] is not None else math.inf))[:10]
        lines += ["", f"Worst 10 sets of `{t}` by CPU seconds (the other trees in brackets):", ""]
        for f in order:
            other = ", ".join(f"{u}: " + (f"{logs[u][f][1]:.2f}" if logs[u][f][1] is not None else "stopped")
                              for u in trees if u != t)
            v = tab[f][1]
            lines.append(f"- {names[f]}: " + (f"{v:.2f}" if v is not None else "stopped") + f" s CPU, "
                         f"{tab[f][0]:.2f} s wall ({other})")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
