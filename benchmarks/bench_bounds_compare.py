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


_STUDY = """
import json, time, numpy as np
from nnverify.study.montecarlo import run_studies
t = time.perf_counter()
r = run_studies(("consensus", "formation"), samples=SAMPLES, seed=0, workers=2)
out = {"seconds": time.perf_counter() - t}
for p, res in r.items():
    ps = res.as_json()["per_sample"]
    ok = [q for q in ps if q["worst_case"]["lower"]]
    g = np.array([q["worst_case"]["upper"] / q["worst_case"]["lower"] for q in ok])
    fe = np.array([q["final_error"] / q["worst_case"]["lower"] for q in ok])
    out[p] = {"median_gap": float(np.median(g)), "within_1.05": float(np.mean(g <= 1.05)),
              "within_1.10": float(np.mean(g <= 1.10)), "end_above_witness": int(np.sum(fe > 1 + 1e-6)),
              "samples": len(ps)}
print(json.dumps(out))
"""


def _study(tree: Path, samples: int) -> dict | None:
    env = dict(os.environ, PYTHONPATH=str(tree))
    p = subprocess.run([sys.executable, "-c", _STUDY.replace("SAMPLES", str(samples))], capture_output=True,
                       text=True, env=env, cwd=str(tree), timeout=1800, check=False)
    try:
        return json.loads(p.stdout)
    except json.JSONDecodeError:
        return None


def compare(cap: float = 60.0, study_samples: int = 200) -> dict:
    rows: dict = {"cycles": [], "determinism": [], "sampled": [], "study": {}}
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
        for label, tree in (("old", old), ("new", REPO)):
            rows["study"][label] = _study(tree, study_samples)
            print(label, rows["study"][label], flush=True)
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
    st = rows.get("study") or {}
    if st.get("old") and st.get("new"):
        lines += ["", f"Monte Carlo studies (paper design, {st['new']['consensus']['samples']} samples each, seed 0, "
                  "default bound effort, 2 workers): per-sample certified gap upper/lower and simulation end states "
                  "above the certified witness", "",
                  "| | old | new |", "|---|---|---|",
                  f"| wall s (both studies) | {st['old']['seconds']:.1f} | {st['new']['seconds']:.1f} |"]
        for p in ("consensus", "formation"):
            for k in ("median_gap", "within_1.05", "within_1.10", "end_above_witness"):
                lines.append(f"| {p} {k} | {st['old'][p][k]:.3g} | {st['new'][p][k]:.3g} |")
    lines += ["", "Sampled-data bound (`--period 0.02`) against the continuous certified bound (target <= 2x):", "",
              "| system | h | sampled upper | continuous upper | ratio | method |", "|---|---|---|---|---|---|"]
    for r in rows["sampled"]:
        ratio = "-" if r["upper"] is None or not r["continuous"] else f"{r['upper'] / r['continuous']:.2f}"
        lines.append(f"| {r['system']} | {r['period']} | {r['upper']} | {r['continuous']} | {ratio} | {r['method']} |")
    return lines + [""]
