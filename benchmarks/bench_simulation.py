"""Benchmark: event-driven simulation vs scipy.integrate.solve_ivp, and sampled batch throughput.

Systems: the paper's Monte Carlo design (section IV): N = 3..7 agents on a Henneberg (rigid)
graph, m = 2, U_i = delta_i R(theta_i){0, (sin 0, cos 0), (sin 2pi/3, cos 2pi/3),
(sin 4pi/3, cos 4pi/3)}, sum delta_i = 1, agents on the unit circle plus noise.

Reference: the exact (rational) event-driven solution at time T (= 0.9 t_reached, mid-flight
with sliding).  Baselines, measured in the same run on the same systems:

* ``RK45``: ``solve_ivp(method="RK45")`` on x' = Phi(eta(x)) with the deterministic selection,
  tolerances tightened (rtol = atol = 1e-3, 1e-4, ...) until the final-state error is at most
  the target; its time at the first tolerance that reaches it;
* ``RK45+events``: the switching surfaces as terminal events, integration restarted with the
  new actions after each (the usual way to simulate a switched system); chattering on sliding
  surfaces makes it restart at every crossing, capped at ``MAX_RESTARTS``.

Ratio = baseline time / event-driven (float) time at equal or better final-state accuracy.
Times are CPU times of this process (``time.process_time``), so that a busy shared machine
does not distort the ratios.  Writes benchmarks/results/simulation.md and .json.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

from nnverify.loop.graphs import henneberg_graph
from nnverify.loop.simulation import batch_arrays, simulate, simulate_sampled_batch
from nnverify.loop.system import make_system

TARGET = 1e-6
MAX_RESTARTS = 3000
BASELINE_BUDGET_S = 6.0  # per system and baseline: give up (report '>') beyond this


def tri(delta: float, theta: float) -> np.ndarray:
    R = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    P = np.array([[0.0, 0.0]] + [[math.sin(a), math.cos(a)] for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)])
    return delta * (R @ P.T).T


def paper_system(N: int, seed: int, *, formation: bool = False):
    rng = np.random.default_rng(seed)
    G = henneberg_graph(N, rng=rng)
    d = rng.dirichlet(np.ones(N))
    circ = np.array([[math.cos(2 * math.pi * i / N), math.sin(2 * math.pi * i / N)] for i in range(N)])
    kw = {}
    if formation:
        kw["distances"] = [float(np.linalg.norm(circ[p] - circ[q])) for p, q in G.edges]
    S = make_system(G, agent_actions=[tri(d[i], rng.uniform(0, 2 * math.pi)) for i in range(N)], **kw)
    return S, circ + 0.3 * rng.standard_normal((N, 2))


def rhs_factory(S):
    L = S.laplacian
    U = [np.asarray(A.points) for A in S.action_sets]
    sq = [np.sum(P * P, axis=1) for P in U]
    N, m = S.n_agents, S.dimension

    def select(x):
        eta = -(L @ x.reshape(N, m))
        return [int(np.argmin(sq[i] - 2 * U[i] @ eta[i])) for i in range(N)], eta

    def f(t, x):
        idx, _ = select(x)
        return np.concatenate([U[i][idx[i]] for i in range(N)])

    return f, select, U, sq, L


def run_rk45(S, x0, T, rtol):
    from scipy.integrate import solve_ivp

    f, *_ = rhs_factory(S)
    t0 = time.process_time()
    sol = solve_ivp(f, (0.0, T), x0.reshape(-1), method="RK45", rtol=rtol, atol=rtol)
    return time.process_time() - t0, sol.y[:, -1].reshape(x0.shape), sol.success


def run_rk45_events(S, x0, T, rtol):
    from scipy.integrate import solve_ivp

    _f, select, U, sq, L = rhs_factory(S)
    N, m = x0.shape
    t0 = time.process_time()
    x = x0.reshape(-1).copy()
    t = 0.0
    restarts = 0
    while t < T and restarts < MAX_RESTARTS and time.process_time() - t0 < BASELINE_BUDGET_S:
        idx, _ = select(x)
        u = np.concatenate([U[i][idx[i]] for i in range(N)])

        def make(i, c, cur):
            def ev(_t, y):
                eta = -(L[i] @ y.reshape(N, m))
                g = sq[i] - 2 * U[i] @ eta
                return g[c] - g[cur]
            ev.terminal = True
            ev.direction = -1
            return ev

        events = [make(i, c, idx[i]) for i in range(N) for c in range(len(U[i])) if c != idx[i]]
        sol = solve_ivp(lambda _t, _y: u, (t, T), x, method="RK45", rtol=rtol, atol=rtol, events=events)
        x = sol.y[:, -1].copy()
        t = float(sol.t[-1])
        restarts += 1
        if sol.status == 1:  # an event: nudge past it so the next solve sees the new actions
            x = x + 1e-12 * u
    return time.process_time() - t0, x.reshape(N, m), (t >= T), restarts


def timeit(fn, repeat=5):
    best = math.inf
    out = None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def main() -> None:
    rows = []
    for N in range(3, 8):
        for seed in range(2):
            S, x0 = paper_system(N, 100 * N + seed)
            ref_full = simulate(S, x0, exact=True, t_end=math.inf)
            T = 0.9 * float(ref_full.t_reached)
            ref = simulate(S, x0, exact=True, t_end=T)
            xref = ref.final_state
            t_ev, ev = timeit(lambda: simulate(S, x0, t_end=T))
            err_ev = float(np.abs(ev.final_state - xref).max())
            # RK45: tighten until the target accuracy is met
            rk = None
            for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10):
                tt, xf, ok = run_rk45(S, x0, T, rtol)
                err = float(np.abs(xf - xref).max())
                rk = (tt, err, rtol)
                if err <= TARGET or tt > BASELINE_BUDGET_S:
                    break
            rke = None
            for rtol in (1e-6, 1e-9):
                tt, xf, reached, restarts = run_rk45_events(S, x0, T, rtol)
                err = float(np.abs(xf - xref).max()) if reached else math.inf
                rke = (tt, err, rtol, restarts, reached)
                if err <= TARGET or not reached:
                    break
            rows.append({
                "N": N, "seed": 100 * N + seed, "T": T, "events": ev.n_events, "sliding": ev.sliding_intervals,
                "event_ms": t_ev * 1e3, "event_err": err_ev,
                "rk45_ms": rk[0] * 1e3, "rk45_err": rk[1], "rk45_rtol": rk[2], "rk45_ratio": rk[0] / t_ev,
                "rk45_met_target": rk[1] <= TARGET,
                "rk45ev_ms": rke[0] * 1e3, "rk45ev_err": rke[1], "rk45ev_restarts": rke[3],
                "rk45ev_reached_T": rke[4], "rk45ev_ratio": rke[0] / t_ev, "rk45ev_met_target": rke[1] <= TARGET,
            })
            print(rows[-1], flush=True)
    # typical run to Psi (the Monte Carlo workload)
    to_psi = {}
    for N in range(3, 8):
        ts = []
        for seed in range(20):
            S, x0 = paper_system(N, 7000 + 37 * N + seed)
            t0 = time.process_time()
            r = simulate(S, x0, t_end=math.inf)
            ts.append(time.process_time() - t0)
            assert r.status == "psi", r.status
        to_psi[N] = {"median_ms": float(np.median(ts) * 1e3), "p90_ms": float(np.quantile(ts, 0.9) * 1e3)}
    form = {}
    for N in (3, 5, 7):
        ts, st = [], []
        for seed in range(4):
            S, x0 = paper_system(N, 9000 + seed, formation=True)
            t0 = time.process_time()
            r = simulate(S, x0, problem="formation", t_end=30.0)
            ts.append(time.process_time() - t0)
            st.append(r.status)
        form[N] = {"median_ms": float(np.median(ts) * 1e3), "psi": st.count("psi"), "runs": len(st)}
    # sampled batch throughput
    systems, X0 = [], []
    for k in range(1000):
        S, x0 = paper_system(7, 20000 + k)
        systems.append(S)
        X0.append(x0)
    arrs = batch_arrays(systems)
    X0 = np.stack(X0)
    steps = 1000
    t0 = time.process_time()
    b = simulate_sampled_batch(arrs["incidence"], arrs["actions"], X0, step=0.01, t_end=steps * 0.01)
    tb = time.process_time() - t0
    n_steps_done = b.times.size - 1
    thr = 1000 * 7 * n_steps_done / tb
    # baseline for throughput: the same ZOH loop one system at a time (nnverify.loop.system velocity)
    from nnverify.loop.system import nn_consensus_velocity

    t0 = time.process_time()
    for k in range(20):
        x = X0[k].copy()
        for _ in range(steps):
            x = x + 0.01 * nn_consensus_velocity(systems[k], x)
    tl = (time.process_time() - t0) / 20 * 1000
    thr_loop = 1000 * 7 * steps / tl
    out = {"target_accuracy": TARGET, "rows": rows, "to_psi": to_psi, "formation": form,
           "sampled_batch": {"batch": 1000, "N": 7, "steps": n_steps_done, "seconds": tb,
                             "agent_steps_per_s": thr, "loop_agent_steps_per_s": thr_loop,
                             "speedup_vs_loop": thr / thr_loop}}
    (ROOT / "results").mkdir(exist_ok=True)
    (ROOT / "results" / "simulation.json").write_text(json.dumps(out, indent=2))
    r1 = [r["rk45_ratio"] for r in rows]
    r2 = [r["rk45ev_ratio"] for r in rows]
    lines = [
        "## Simulation (`benchmarks/bench_simulation.py`)",
        "",
        "Event-driven Krasovskii simulation (float mode, exact event logic) against",
        "`scipy.integrate.solve_ivp` on the paper's systems (N = 3..7, m = 2, triangle action sets),",
        f"final state at T = 0.9 t_reached compared with the exact rational solution; baseline",
        f"tolerances tightened until the error is <= {TARGET:g} (or {BASELINE_BUDGET_S:g} s per run are spent).",
        "Ratio = baseline time / event-driven time (larger = event-driven faster); CPU times.",
        "",
        "| N | seed | events | sliding | event ms | event err | RK45 ms | RK45 err | RK45 ratio | RK45+events ms | err | restarts | ratio |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['N']} | {r['seed']} | {r['events']} | {r['sliding']} | {r['event_ms']:.2f} | {r['event_err']:.1e} | "
            f"{r['rk45_ms']:.1f} | {r['rk45_err']:.1e} | {r['rk45_ratio']:.0f}{'' if r['rk45_met_target'] else ' (target not met)'} | "
            f"{r['rk45ev_ms']:.1f} | {r['rk45ev_err']:.1e} | {r['rk45ev_restarts']} | "
            f"{r['rk45ev_ratio']:.0f}{'' if r['rk45ev_met_target'] else ' (target not met)'} |"
        )
    lines += [
        "",
        f"Median ratio: RK45 {np.median(r1):.0f}x, RK45+events {np.median(r2):.0f}x "
        f"(minimum {min(r1):.0f}x and {min(r2):.0f}x; a ratio marked 'target not met' is a lower bound).",
        "",
        "Float event-driven runs to Psi (20 systems per N; the Monte Carlo workload):",
        "",
        "| N | median ms | p90 ms |",
        "|---|---|---|",
    ]
    for N, v in to_psi.items():
        lines.append(f"| {N} | {v['median_ms']:.1f} | {v['p90_ms']:.1f} |")
    lines += ["", "Formation (event-driven, sliding arcs integrated by DP5(4), T = 30):", "",
              "| N | median ms | reached Psi |", "|---|---|---|"]
    for N, v in form.items():
        lines.append(f"| {N} | {v['median_ms']:.0f} | {v['psi']}/{v['runs']} |")
    sb = out["sampled_batch"]
    lines += ["", f"Sampled (zero-order hold) batch: 1000 systems x N = 7, {sb['steps']} steps of h = 0.01 in "
              f"{sb['seconds']:.2f} s = {sb['agent_steps_per_s']:.3g} agent-steps/s; the same loop one system at a "
              f"time with `nnverify.loop.system.nn_consensus_velocity`: {sb['loop_agent_steps_per_s']:.3g} agent-steps/s "
              f"(batch {sb['speedup_vs_loop']:.0f}x faster).", ""]
    (ROOT / "results" / "simulation.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
