"""Side by side with the engines of commit 003a63b (issue 10), measured in one run.

The old tree is extracted with ``git archive`` into a temporary folder; every case runs in a
fresh subprocess (PYTHONPATH = old or new tree) so that both pay the same start-up:

* time of ``bound --json`` on 2-D cycle systems (4 and 6 agents) with pentagon sets written in
  cos/sin (algebraic): capped at ``cap`` seconds;
* determinism: ``bound --json`` on the formation examples under OPENBLAS_NUM_THREADS=1 and 2,
  fields that differ (timings excluded);
* the sampled-data bound at h = 0.02 against the continuous certified bound (new only).

Used by ``bench_bounds.py`` (section appended to ``results/bounds.md``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OLD_REV = "003a63b"


def _old_tree(dst: Path) -> Path:
    arc = subprocess.run(["git", "-C", str(REPO), "archive", OLD_REV], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dst)], input=arc, check=True)
    return dst


def _cycle_files(dst: Path) -> list[Path]:
    out = []
    U = [[0, 0]] + [[f"cos(2*pi*{k}/5)", f"sin(2*pi*{k}/5)"] for k in range(5)]
    for n in (4, 6):
        p = dst / f"cycle{n}_pentagon.json"
        p.write_text(json.dumps({"name": f"cycle{n}_pentagon", "agents": n, "dimension": 2,
                                 "edges": [[i, (i + 1) % n] for i in range(n)], "actions": U}))
        out.append(p)
    return out


def _bound(tree: Path, path: Path, extra: list[str], threads: int = 1, cap: float = 60.0):
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS=str(threads))
    t0 = time.perf_counter()
    try:
        # cwd = the tree itself: "python -m" puts the working directory first on sys.path
        p = subprocess.run([sys.executable, "-m", "nnverify", "bound", str(path), "--json", *extra],
                           capture_output=True, text=True, env=env, timeout=cap, cwd=str(tree), check=False)
    except subprocess.TimeoutExpired:
        return None, cap
    dt = time.perf_counter() - t0
    try:
        return json.loads(p.stdout), dt
    except json.JSONDecodeError:
        return None, dt


def _strip(o):
    if isinstance(o, dict):
        return {k: _strip(v) for k, v in o.items() if k != "timings" and "seconds" not in k}
    if isinstance(o, list):
        return [_strip(v) for v in o]
    return o


def _ndiff(a, b) -> int:
    if isinstance(a, dict) and isinstance(b, dict):
        return len(set(a) ^ set(b)) + sum(_ndiff(a[k], b[k]) for k in set(a) & set(b))
    if isinstance(a, list) and isinstance(b, list):
        return abs(len(a) - len(b)) + sum(_ndiff(x, y) for x, y in zip(a, b))
    return int(a != b)


def compare(cap: float = 60.0) -> dict:
    rows: dict = {"cycles": [], "determinism": [], "sampled": []}
    with tempfile.TemporaryDirectory() as td:
        (Path(td) / "old").mkdir()
        old = _old_tree(Path(td) / "old")
        for f in _cycle_files(Path(td)):
            _, t_old = _bound(old, f, [], cap=cap)
            j, t_new = _bound(REPO, f, [], cap=cap)
            rows["cycles"].append({"system": f.stem, "old_s": t_old, "old_capped": t_old >= cap, "new_s": t_new,
                                   "new_worst_case": None if j is None else j["worst_case"]})
            print(rows["cycles"][-1], flush=True)
        for name in ("paper4_formation", "triangle_formation", "k33_circle_formation"):
            f = REPO / "examples" / f"{name}.json"
            rec = {"system": name}
            for label, tree in (("old", old), ("new", REPO)):
                a, _ = _bound(tree, f, ["--problem", "formation"], threads=1, cap=cap)
                b, _ = _bound(tree, f, ["--problem", "formation"], threads=2, cap=cap)
                rec[label] = None if a is None or b is None else _ndiff(_strip(a), _strip(b))
            rows["determinism"].append(rec)
            print(rec, flush=True)
    for name, prob in (("paper7_system", "consensus"), ("cycle4_system", "consensus"),
                       ("paper4_formation", "formation"), ("triangle_formation", "formation")):
        j, _ = _bound(REPO, REPO / "examples" / f"{name}.json", ["--problem", prob, "--period", "0.02"], cap=cap)
        sd = j["sampled_data"]
        rows["sampled"].append({"system": name, "period": 0.02, "upper": sd["upper"],
                                "continuous": sd.get("continuous_upper"), "method": sd["method"]})
        print(rows["sampled"][-1], flush=True)
    return rows


def section(rows: dict, load: str) -> list[str]:
    lines = ["", f"### Against commit {OLD_REV} (same run, each case a fresh process; load {load})", "",
             "| system (`bound --json`) | old s | new s | old / new |", "|---|---|---|---|"]
    for r in rows["cycles"]:
        old = f"> {r['old_s']:.0f} (cap)" if r["old_capped"] else f"{r['old_s']:.1f}"
        lines.append(f"| {r['system']} | {old} | {r['new_s']:.1f} | {'>= ' if r['old_capped'] else ''}"
                     f"{r['old_s'] / r['new_s']:.1f} |")
    lines += ["", "Fields of `bound --json --problem formation` that differ between OPENBLAS_NUM_THREADS=1 and 2 "
              "(timings excluded):", "", "| system | old | new |", "|---|---|---|"]
    for r in rows["determinism"]:
        lines.append(f"| {r['system']} | {r['old']} | {r['new']} |")
    lines += ["", "Sampled-data bound (`--period 0.02`) against the continuous certified bound (target <= 2x):", "",
              "| system | h | sampled upper | continuous upper | ratio | method |", "|---|---|---|---|---|---|"]
    for r in rows["sampled"]:
        ratio = "-" if r["upper"] is None or not r["continuous"] else f"{r['upper'] / r['continuous']:.2f}"
        lines.append(f"| {r['system']} | {r['period']} | {r['upper']} | {r['continuous']} | {ratio} | {r['method']} |")
    return lines + [""]
