"""Benchmark: exact rational geometry through PPL (pplpy) -- nnverify against PPL's bare time.

Baseline, measured in the same run on the same inputs: PPL's bare vertex enumeration of V_U(0)
(integer-scaled constraint system, ``C_Polyhedron``, ``minimized_generators``, the points read
out), i.e. what the double description alone costs.  Against it: ``nnverify.delta(U,
exact=True)`` with the certificate built AND re-verified by the independent checker.  Also the
exact (A1) decision (certificate re-verified), the exact margin, and the whole-process
``nnverify check`` on the largest peer cases (``/usr/bin/time``, median of 3).

Inputs: cddlib's example polytopes (the peer cases beside the repository, or
NNVERIFY_PEER_CASES), and U = {0} + p seeded points uniform in the unit ball of R^m (floats,
read exactly).  Times are the best of ``--rounds`` interleaved rounds on a fresh action set.
Writes benchmarks/results/ppl.md and ppl.json.

Run:  python benchmarks/bench_ppl.py [--rounds 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import flint
import numpy as np

from nnverify.geometry.actionset import action_set, load_action_set
from nnverify.geometry.assumption import check_a1, verify_a1
from nnverify.geometry.voronoi import delta, verify_delta_certificate

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results"
PEERS = Path(os.environ.get("NNVERIFY_PEER_CASES") or ROOT.parent / "shared" / "peer-cases" / "cddlib")
PEER_NAMES = ["cdd_kkd18_4", "cdd_kkd27_5", "cdd_kkd38_6", "cdd_cube12", "cdd_cross8", "cdd_cross10", "cdd_cross12",
              "cdd_samplelp3_120cell"]
BALLS = [(2, 10_000), (3, 10_000), (4, 1000), (5, 100), (6, 60), (8, 20)]  # m = 12: the peer cases


def ppl_bare(U) -> tuple[int, flint.fmpq]:
    """PPL alone: vertices of V_U(0) from its constraints; (count, max ||x||^2)."""
    import ppl

    cs = ppl.Constraint_System()
    for r in U.exact_rational_points()[1:]:
        h = sum((c * c for c in r), flint.fmpq(0)) / 2
        den = math.lcm(*(int(c.q) for c in list(r) + [h]))
        cs.insert(ppl.Linear_Expression([int(c.p) * (den // int(c.q)) for c in r], -int(h.p) * (den // int(h.q))) <= 0)
    pts = [(g.coefficients(), g.divisor()) for g in ppl.C_Polyhedron(cs).minimized_generators() if g.is_point()]
    best = max(flint.fmpq(sum(int(c) ** 2 for c in e), int(d) ** 2) for e, d in pts)
    return len(pts), best


def ours(U):
    d = delta(U, exact=True)
    v = verify_delta_certificate(U, d.certificate)
    assert v == d.value_sq_exact
    return d


def a1_exact(U):
    r = check_a1(U, exact=True, margin=False)
    assert verify_a1(U, r, raise_on_failure=True)
    return r


def margin_exact(U):
    r = check_a1(U, exact=True, margin=True)
    assert verify_a1(U, r, raise_on_failure=True)
    return r


def _best(fn, make, rounds: int):
    best, out = math.inf, None
    for _ in range(rounds):
        U = make()
        t = time.perf_counter()
        out = fn(U)
        best = min(best, time.perf_counter() - t)
    return best, out


def ball(p: int, m: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(p, m))
    X /= np.linalg.norm(X, axis=1)[:, None]
    X *= rng.random(p)[:, None] ** (1.0 / m)
    return np.vstack([np.zeros(m), X])


def case_rows(cases, rounds: int):
    rows = []
    for name, make in cases:
        U = make()
        tb, (nv, best) = _best(ppl_bare, make, rounds)
        to, d = _best(ours, make, rounds)
        ta, a = _best(a1_exact, make, rounds)
        tm, mg = _best(margin_exact, make, 1)
        rows.append({
            "case": name, "m": U.dimension, "p": U.size - 1, "vertices": nv,
            "ppl_bare_s": tb, "delta_cert_verified_s": to, "ratio": to / tb,
            "equal": bool(d.value_sq_exact == best and len(d.vertices) == nv),
            "a1_exact_s": ta, "a1_method": a.certificate.method, "a1_margin_s": tm,
            "margin": float(mg.margin), "delta": float(d.value), "method": d.method,
        })
        print(f"{name}: bare {tb:.3f} ours {to:.3f} ratio {to / tb:.2f} a1 {ta:.3f} margin {tm:.3f}", flush=True)
    return rows


def cli_times(names, reps: int = 3):
    out = []
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for name in names:
        ts = []
        for _ in range(reps):
            p = subprocess.run(["/usr/bin/time", "-f", "%e", sys.executable, "-m", "nnverify", "check",
                                str(PEERS / f"{name}.json")], check=False, capture_output=True, text=True, env=env)
            if p.returncode != 0:
                raise RuntimeError(f"nnverify check {name}: exit {p.returncode}: {p.stderr[-300:]}")
            ts.append(float(p.stderr.strip().splitlines()[-1]))
        out.append({"case": name, "median_s": statistics.median(ts), "runs_s": ts, "under_3s": statistics.median(ts) < 3})
        print(f"nnverify check {name}: {ts}", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="fewer cases (kkd18_4, cube12, cross12, two balls)")
    args = ap.parse_args()
    names = PEER_NAMES if not args.quick else ["cdd_kkd18_4", "cdd_cube12", "cdd_cross12"]
    balls = BALLS if not args.quick else BALLS[:1] + BALLS[-1:]
    load0 = os.getloadavg()
    peer = case_rows([(n, lambda n=n: load_action_set(PEERS / f"{n}.json")) for n in names], args.rounds)
    rand = case_rows([(f"ball m={m} p={p}", lambda m=m, p=p: action_set(ball(p, m))) for m, p in balls], args.rounds)
    cli = cli_times(["cdd_cube12", "cdd_cross12", "cdd_samplelp3_120cell"])
    load1 = os.getloadavg()
    RESULTS.mkdir(exist_ok=True)
    meta = {"python": platform.python_version(), "machine": platform.machine(), "rounds": args.rounds,
            "load_before": load0, "load_after": load1}
    (RESULTS / "ppl.json").write_text(json.dumps({"meta": meta, "peer": peer, "random": rand, "cli": cli}, indent=1))
    (RESULTS / "ppl.md").write_text(_markdown(meta, peer, rand, cli))


def _markdown(meta, peer, rand, cli) -> str:
    L = ["## Exact rational geometry through PPL: nnverify vs PPL's bare vertex enumeration", "",
         (f"Best of {meta['rounds']} interleaved rounds. Baseline: PPL alone (constraints of V_U(0) integer-scaled, "
          "`C_Polyhedron`, `minimized_generators`). nnverify: `delta(U, exact=True)` with the certificate built "
          "and re-verified by the independent checker. Ratio = nnverify / PPL bare (target <= 1.5). "
          "(A1): `check_a1(exact=True, margin=False)` with `verify_a1`; margin: the same with the exact margin "
          "(single run)."), "",
         "| case | m | p | vertices | PPL bare s | delta+cert+verify s | ratio | equal | (A1) s | (A1) method | (A1)+margin s | margin | delta |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in peer + rand:
        L.append(f"| {r['case']} | {r['m']} | {r['p']} | {r['vertices']} | {r['ppl_bare_s']:.4f} | "
                 f"{r['delta_cert_verified_s']:.4f} | {r['ratio']:.2f} | {r['equal']} | {r['a1_exact_s']:.4f} | "
                 f"{r['a1_method']} | {r['a1_margin_s']:.4f} | {r['margin']:.6g} | {r['delta']:.6g} |")
    L += ["", "Whole-process `nnverify check` (`/usr/bin/time`, median of 3; target < 3 s):", "",
          "| case | median s | runs s | < 3 s |", "|---|---|---|---|"]
    for c in cli:
        L.append(f"| {c['case']} | {c['median_s']:.2f} | {', '.join(f'{t:.2f}' for t in c['runs_s'])} | {c['under_3s']} |")
    lb, la = meta["load_before"], meta["load_after"]
    L += ["", f"Load average before / after the run: {lb[0]:.1f}, {lb[1]:.1f}, {lb[2]:.1f} / "
          f"{la[0]:.1f}, {la[1]:.1f}, {la[2]:.1f} (2 cores, shared).", ""]
    return "\n".join(L)


if __name__ == "__main__":
    main()
