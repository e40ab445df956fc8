"""Classify the formation samples of a report by why their certified gap upper/lower exceeds 1.10.

Reads ``studies.formation.per_sample`` of a report's data.json (default reports/paper/data.json, the
default ``nnverify report``: 1000 paper samples, seed 0) and puts each sample in one class:

* ``ok`` — upper / lower <= 1.10;
* ``gram upper`` — the upper end is the refined whole-set Gram bound (triangles), above 1.10 x lower;
* ``r, singular frameworks reachable`` — the upper end is r = ||e(x0)|| and the sublevel set holds a
  collinear self-stressed critical point of J (an exact equilibrium of Psi for any action sets,
  :mod:`nnverify.bounds.formation_stress`): r >= the smallest designed ||e|| of such a point;
* ``r, no singular framework`` — the upper end is r and r is below every collinear critical point
  of the graph's triangles (the nearest degenerate triangle in length space is such a point, so
  the sublevel set holds only non-degenerate triangles): a whole-set rigid bound could apply here.

The sample systems are rebuilt from the design (``sample_system``) only to evaluate the collinear
critical points (floats; a diagnostic, not a certificate). Usage:
``python benchmarks/bench_formation_gap_classes.py [data.json]``; writes
benchmarks/results/formation_gap_classes.md and .json.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
REPO = ROOT.parent
GAP = 1.10


def _min_collapse(index: int, seed: int) -> float:
    """Smallest ||e|| of a single collapsed triangle of sample ``index`` (inf without triangles)."""
    from nnverify.bounds.formation_geom import FormationData
    from nnverify.bounds.formation_stress import _triangle_options
    from nnverify.study.montecarlo import sample_system

    S, _x0 = sample_system("formation", index, seed=seed)
    F = FormationData(n=S.n_agents, m=2, tails=np.asarray(S.graph.tails), heads=np.asarray(S.graph.heads),
                      B=np.asarray(S.incidence, dtype=float), d2=np.asarray(S.distances, dtype=float) ** 2)
    norms = [float(np.linalg.norm(e)) for opts in _triangle_options(F) for e, _ in opts]
    return min(norms, default=float("inf"))


def classify(data: dict) -> list[dict]:
    """One row per formation sample: n, r, lower, upper, gap and the class."""
    study = data["studies"]["formation"]
    seed = int(study.get("seed", 0))
    rows = []
    for s in study["per_sample"]:
        lo, up, r = s["worst_case"]["lower"], s["worst_case"]["upper"], s["initial_error"]
        gap = up / lo if lo else float("inf")
        if gap <= GAP:
            cls = "ok"
        elif up < r * (1 - 1e-12):
            cls = "gram upper"
        else:
            cls = ("r, singular frameworks reachable" if _min_collapse(s["index"], seed) <= r
                   else "r, no singular framework")
        rows.append({"index": s["index"], "n": s["agents"], "r": r, "lower": lo, "upper": up, "gap": gap,
                     "corrected": s["corrected_bound"] is not None, "class": cls})
    return rows


def _markdown(rows: list[dict], source: str) -> str:
    classes = ["ok", "gram upper", "r, singular frameworks reachable", "r, no singular framework"]
    ns = sorted({r["n"] for r in rows})
    count = Counter((r["n"], r["class"]) for r in rows)
    lines = ["## Formation: why the certified gap exceeds 1.10", "",
             f"Source: `{source}` ({len(rows)} samples; gap = worst-case upper / exactly verified lower).", "",
             "| N | " + " | ".join(classes) + " | median gap of the rest |",
             "|---|" + "---|" * (len(classes) + 1)]
    for n in ns:
        rest = [r["gap"] for r in rows if r["n"] == n and r["class"] != "ok"]
        med = f"{float(np.median(rest)):.2f}" if rest else "-"
        lines.append(f"| {n} | " + " | ".join(str(count[(n, c)]) for c in classes) + f" | {med} |")
    tot = Counter(r["class"] for r in rows)
    lines.append("| all | " + " | ".join(str(tot[c]) for c in classes) + " | |")
    lines += ["", f"Corrected bound present: {sum(r['corrected'] for r in rows)} / {len(rows)}.", ""]
    return "\n".join(lines)


def main() -> None:
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "reports" / "paper" / "data.json"
    rows = classify(json.loads(src.read_text()))
    out = ROOT / "results"
    out.mkdir(exist_ok=True)
    label = src.relative_to(REPO) if src.is_relative_to(REPO) else src.name
    (out / "formation_gap_classes.md").write_text(_markdown(rows, str(label)))
    (out / "formation_gap_classes.json").write_text(json.dumps(rows, indent=1))
    print(_markdown(rows, str(label)))


if __name__ == "__main__":
    main()
