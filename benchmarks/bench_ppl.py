"""Benchmark: exact rational geometry through PPL (pplpy) -- nnverify against PPL's bare time.

Baseline, measured in the same run on the same inputs: PPL's bare vertex enumeration of V_U(0)
(integer-scaled constraint system, ``C_Polyhedron``, ``minimized_generators``, the points read
out), i.e. what the double description alone costs.  Against it: ``nnverify.delta(U,
exact=True)`` with the certificate built AND re-verified by the independent checker.  Also the
exact (A1) decision (certificate re-verified), the exact margin, and the whole-process
``nnverify check`` on the largest peer cases (``/usr/bin/time``, median of 3).

Inputs: every one of cddlib's example polytopes (the peer cases beside the repository, or
NNVERIFY_PEER_CASES; those where (A1) fails get the (A1) columns only), and U = {0} + p seeded
points uniform in the unit ball of R^m (floats, read exactly).  Times are the best of
``--rounds`` rounds, PPL and nnverify alternating within each round, on a fresh action set.
Also: the consensus worst case by PPL's vertex enumeration (``enumerate_max``) on a few
systems.  Writes benchmarks/results/ppl.md and ppl.json.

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

from nnverify.bounds.wc_enum import count_bases, enumerate_max
from nnverify.bounds.worst_case import psi_problem
from nnverify.geometry.actionset import action_set, load_action_set
from nnverify.geometry.assumption import check_a1, verify_a1
from nnverify.geometry.voronoi import delta, verify_delta_certificate
from nnverify.loop.graphs import path_graph, star_graph
from nnverify.loop.system import make_system

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results"
PEERS = Path(os.environ.get("NNVERIFY_PEER_CASES") or ROOT.parent / "shared" / "peer-cases" / "cddlib")
QUICK_PEERS = ["cdd_kkd18_4", "cdd_cube12", "cdd_cross12"]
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


def _best_pair(fa, fb, make, rounds: int):
    """Best times of fa and fb, alternating within each round (same load for both)."""
    ta = tb = math.inf
    oa = ob = None
    for _ in range(rounds):
        U = make()
        t = time.perf_counter()
        oa = fa(U)
        ta = min(ta, time.perf_counter() - t)
        U = make()
        t = time.perf_counter()
        ob = fb(U)
        tb = min(tb, time.perf_counter() - t)
    return ta, oa, tb, ob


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
        ta, a = _best(a1_exact, make, rounds)
        tm, mg = _best(margin_exact, make, 1)
        row = {"case": name, "m": U.dimension, "p": U.size - 1, "a1_holds": bool(a.holds), "a1_exact_s": ta,
               "a1_method": a.certificate.method, "a1_margin_s": tm, "margin": float(mg.margin)}
        if a.holds:
            tb, (nv, best), to, d = _best_pair(ppl_bare, ours, make, rounds)
            row.update({"vertices": nv, "ppl_bare_s": tb, "delta_cert_verified_s": to, "ratio": to / tb,
                        "equal": bool(d.value_sq_exact == best and len(d.vertices) == nv),
                        "delta": float(d.value), "method": d.method})
            print(f"{name}: bare {tb:.4f} ours {to:.4f} ratio {to / tb:.2f} a1 {ta:.4f} margin {tm:.4f}", flush=True)
        else:
            print(f"{name}: (A1) fails; a1 {ta:.4f}", flush=True)
        rows.append(row)
    return rows


def consensus_rows(rounds: int):
    """The consensus worst case max ||z||^2 over Psi by PPL's vertex enumeration."""
    cross = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]
    tri = [[0, 0], [0, 1], ["7/8", "-1/2"], ["-7/8", "-1/2"]]
    out = []
    for name, G, sets in [("path 4, cross/triangle", path_graph(4), [cross, tri, cross, tri]),
                          ("path 5, cross", path_graph(5), [cross] * 5),
                          ("star 5, cross/triangle", star_graph(5), [tri, cross, cross, tri, cross])]:
        P = psi_problem(make_system(G, agent_actions=sets))
        t, r = _best(lambda _U, P=P: enumerate_max(P, max_bases=10**7), lambda: None, rounds)
        out.append({"case": name, "n": P.n, "rows": len(P.G), "bases": count_bases(P), "vertices": r.vertices,
                    "value_sq": str(r.value_sq), "s": t})
        print(f"consensus {name}: {t:.4f} s, {r.vertices} vertices", flush=True)
    return out


def cli_times(names, reps: int = 3):
    out = []
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for name in names:
        ts, cpu = [], []
        for _ in range(reps):
            p = subprocess.run(["/usr/bin/time", "-f", "%e %U %S", sys.executable, "-m", "nnverify", "check",
                                str(PEERS / f"{name}.json")], check=False, capture_output=True, text=True, env=env)
            if p.returncode != 0:
                raise RuntimeError(f"nnverify check {name}: exit {p.returncode}: {p.stderr[-300:]}")
            wall, user, sys_ = map(float, p.stderr.strip().splitlines()[-1].split())
            ts.append(wall)
            cpu.append(user + sys_)  # CPU seconds: what the run costs, less dependent on the shared machine's load
        out.append({"case": name, "median_s": statistics.median(ts), "runs_s": ts, "under_3s": statistics.median(ts) < 3,
                    "median_cpu_s": statistics.median(cpu)})
        print(f"nnverify check {name}: {ts}", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="fewer cases (kkd18_4, cube12, cross12, two balls)")
    args = ap.parse_args()
    names = sorted(p.stem for p in PEERS.glob("*.json")) if not args.quick else QUICK_PEERS
    balls = BALLS if not args.quick else BALLS[:1] + BALLS[-1:]
    load0 = os.getloadavg()
    peer = case_rows([(n, lambda n=n: load_action_set(PEERS / f"{n}.json")) for n in names], args.rounds)
    rand = case_rows([(f"ball m={m} p={p}", lambda m=m, p=p: action_set(ball(p, m))) for m, p in balls], args.rounds)
    cons = consensus_rows(args.rounds)
    cli = cli_times(["cdd_cube12", "cdd_cross12", "cdd_samplelp3_120cell"])
    load1 = os.getloadavg()
    RESULTS.mkdir(exist_ok=True)
    meta = {"python": platform.python_version(), "machine": platform.machine(), "rounds": args.rounds,
            "load_before": load0, "load_after": load1}
    (RESULTS / "ppl.json").write_text(json.dumps({"meta": meta, "peer": peer, "random": rand, "consensus": cons,
                                                  "cli": cli}, indent=1))
    (RESULTS / "ppl.md").write_text(_markdown(meta, peer, rand, cons, cli))


def _markdown(meta, peer, rand, cons, cli) -> str:
    held = [r for r in peer + rand if r["a1_holds"]]
    met = [r for r in held if r["ratio"] <= 1.5]
    L = ["## Exact rational geometry through PPL: nnverify vs PPL's bare vertex enumeration", "",
         (f"Best of {meta['rounds']} rounds, PPL and nnverify alternating within each round. Baseline: PPL alone "
          "(constraints of V_U(0) integer-scaled, `C_Polyhedron`, `minimized_generators`, the points read out). "
          "nnverify: `delta(U, exact=True)` with the certificate built and re-verified by the independent checker. "
          "Ratio = nnverify / PPL bare (target <= 1.5). (A1): `check_a1(exact=True, margin=False)` with `verify_a1`; "
          "margin: the same with the exact margin (single run)."), "",
         f"Target ratio <= 1.5 met on {len(met)} of {len(held)} bounded cases.", "",
         "| case | m | p | vertices | PPL bare s | delta+cert+verify s | ratio | equal | (A1) s | (A1) method | (A1)+margin s | margin | delta |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in peer + rand:
        if not r["a1_holds"]:
            L.append(f"| {r['case']} | {r['m']} | {r['p']} | (A1) fails | | | | | {r['a1_exact_s']:.4f} | "
                     f"{r['a1_method']} | {r['a1_margin_s']:.4f} | {r['margin']:.6g} | |")
            continue
        L.append(f"| {r['case']} | {r['m']} | {r['p']} | {r['vertices']} | {r['ppl_bare_s']:.4f} | "
                 f"{r['delta_cert_verified_s']:.4f} | {r['ratio']:.2f} | {r['equal']} | {r['a1_exact_s']:.4f} | "
                 f"{r['a1_method']} | {r['a1_margin_s']:.4f} | {r['margin']:.6g} | {r['delta']:.6g} |")
    L += ["", ("Consensus worst case max ||z||^2 over Psi by PPL's vertex enumeration (`enumerate_max`, exact; "
               "bases = the count that budgets the call):"), "",
          "| system | n | rows | bases | vertices | max ||z||^2 | s |", "|---|---|---|---|---|---|---|"]
    for c in cons:
        L.append(f"| {c['case']} | {c['n']} | {c['rows']} | {c['bases']} | {c['vertices']} | {c['value_sq']} | {c['s']:.4f} |")
    L += ["", ("Whole-process `nnverify check` (`/usr/bin/time`, median of 3; target < 3 s; CPU = user + system "
               "seconds, the cost of the run, less dependent on the machine's load than the wall time):"), "",
          "| case | median s | runs s | < 3 s | median CPU s |", "|---|---|---|---|---|"]
    for c in cli:
        L.append(f"| {c['case']} | {c['median_s']:.2f} | {', '.join(f'{t:.2f}' for t in c['runs_s'])} | {c['under_3s']} | "
                 f"{c['median_cpu_s']:.2f} |")
    lb, la = meta["load_before"], meta["load_after"]
    L += ["", f"Load average before / after the run: {lb[0]:.1f}, {lb[1]:.1f}, {lb[2]:.1f} / "
          f"{la[0]:.1f}, {la[1]:.1f}, {la[2]:.1f} (2 cores, shared).", ""]
    return "\n".join(L)


if __name__ == "__main__":
    main()
