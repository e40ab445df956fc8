"""Benchmark: event-driven consensus at swarm scale, scalar engine ("dense") vs sparse engine.

Systems (:func:`triangle_strip_system`): the triangle strip on N agents (edges (i, i+1) and
(i, i+2)), every U_i the triangle set of section IV with radius delta = 1/N and theta = 0
(nnverify.study.design.triangle_actions), x0 ~ N(0, I) i.i.d. from the seed (simulate's default
initial state).  Each run goes to Psi (t_end = inf).

Four engines run on the same systems and seeds in this run: the scalar engine ("dense", the
reference), the sparse engine with the per-group sliding solves of an earlier release
("per-group", ``sim_sparse.GLOBAL_SYSTEM = False``), the sparse engine with all groups in
one banded system ("global", the default) and the event-queue engine ("queue", engine="queue":
per-agent event keys, nearest sets and sliding velocities re-solved only where they change),
compared with "global" as its baseline, event for event.  ``SWARM_SKIP_DENSE=1`` runs only
"global" and "queue" (a short run; the dense and per-group columns are then left out).  The two sparse runs are compared event for event at
every N (same supports on every interval, times and final states to rounding).  The dense engine is timed in
full up to ``DENSE_FULL_MAX`` agents.  Beyond, its full time is extrapolated by the power law
t(N) = t(200) (N / 200)^alpha fitted to its full runs at N = 100 and 200, and it is also run for
``DENSE_BOUNDED_EVENTS`` events (max_events) to check that its supports agree with the sparse
engine's on that prefix and to report the prefix's ms per event (a lower bound of the full
run's: the sliding groups, hence the per-event cost, grow along a run).  Times are CPU seconds
of this process (time.process_time).

Writes benchmarks/results/swarm.md and swarm.json.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))

from nnverify.loop.graphs import triangle_strip_graph
from nnverify.loop.simulation import simulate
from nnverify.loop.system import make_system
from nnverify.study.design import triangle_actions

SIZES = (10, 25, 50, 100, 200, 500, 1000)
DENSE_FULL_MAX = 200
DENSE_BOUNDED_EVENTS = 300
SEED = 0
SAMPLED_STEP = 1e-3
SAMPLED_STEPS = {100: 3000, 1000: 400}  # steps per run (the per-step cost is what is compared)


def triangle_strip_system(N: int):
    """Triangle strip on N agents, U_i = triangle set of radius 1/N (theta = 0)."""
    acts = triangle_actions(1.0 / N, 0.0)
    return make_system(triangle_strip_graph(N), agent_actions=[acts] * N, name=f"strip{N}")


def _run(S, engine: str, max_events: int = 10 ** 7, global_system: bool = True, stats: dict | None = None):
    from nnverify.loop import sim_api, sim_queue, sim_sparse

    sim_sparse.GLOBAL_SYSTEM = global_system

    def spy(*a, **k):
        tr = sim_queue.run_queue(*a, **k)
        if stats is not None:
            stats.update(tr.stats)
        return tr

    sim_api.run_queue = spy
    try:
        t0 = time.process_time()
        r = simulate(S, rng=SEED, t_end=math.inf, engine=engine, max_events=max_events)
        return r, time.process_time() - t0
    finally:
        sim_sparse.GLOBAL_SYSTEM = True
        sim_api.run_queue = sim_queue.run_queue


def _locality(r) -> float:
    """Mean number of agents whose velocity changes (beyond 1e-12 relative) from one interval to the next."""
    V = r.velocities
    if V.shape[0] < 2:
        return 0.0
    dv = np.abs(np.diff(V, axis=0)).max(axis=2)
    return float((dv > 1e-12 * (1.0 + np.abs(V).max())).sum(axis=1).mean())


def _agree(a, b) -> dict:
    """Event-for-event comparison of two runs of the same system."""
    same = a.n_events == b.n_events and a.status == b.status and a.supports == b.supports
    return {"same": bool(same),
            "max_time_diff": float(np.abs(a.times - b.times).max()) if same else None,
            "max_final_state_diff": float(np.abs(a.final_state - b.final_state).max()) if same else None,
            "time_scale": float(1.0 + np.abs(a.times).max())}


def sampled_rows() -> list[dict]:
    """Zero-order hold x_{k+1} = x_k + h Phi(eta(x_k)): dense incidence matmul vs sparse incidence."""
    from nnverify.loop.sim_sampled import sampled_batch, stack_systems

    out = []
    for N, steps in SAMPLED_STEPS.items():
        arrs = stack_systems([triangle_strip_system(N)], problem="consensus")
        x0 = np.random.default_rng(SEED).standard_normal((1, N, 2))
        kw = {"step": SAMPLED_STEP, "t_end": SAMPLED_STEP * steps, "problem": "consensus", "distances": None,
                  "record_every": None, "atol": 1e-12, "keep_actions": True}
        res, ts = {}, {}
        sampled_batch(arrs["incidence"], arrs["actions"], x0, **dict(kw, t_end=10 * SAMPLED_STEP))  # warm-up
        for mode in (False, True):
            t0 = time.process_time()
            res[mode] = sampled_batch(arrs["incidence"], arrs["actions"], x0, sparse=mode, **kw)
            ts[mode] = time.process_time() - t0
        out.append({"N": N, "steps": steps, "dense_s": ts[False], "sparse_s": ts[True],
                    "dense_us_per_step": 1e6 * ts[False] / steps,
                    "sparse_us_per_step": 1e6 * ts[True] / steps, "speedup": ts[False] / ts[True],
                    "same_actions": bool(np.array_equal(res[False].actions, res[True].actions)),
                    "max_state_diff": float(np.abs(res[False].final_state - res[True].final_state).max())})
        print(json.dumps(out[-1]), flush=True)
    return out


def _dense_columns(S, N: int, new, t_new: float, rows: list[dict]) -> dict:
    """The scalar engine (full up to DENSE_FULL_MAX, else a bounded prefix and an extrapolation)
    and the per-group sparse engine, against the global sparse engine."""
    grp, t_grp = _run(S, "sparse", global_system=False)
    ag = _agree(grp, new)
    row = {"pergroup_s": t_grp, "pergroup_ms_per_event": 1e3 * t_grp / max(grp.n_events, 1),
           "global_vs_pergroup_speedup": t_grp / t_new, "same_as_pergroup": ag["same"],
           "pergroup_max_time_diff": ag["max_time_diff"], "pergroup_max_final_state_diff": ag["max_final_state_diff"]}
    if N <= DENSE_FULL_MAX:
        old, t_old = _run(S, "dense")
        same = (old.n_events == new.n_events and old.supports == new.supports)
        row.update(dense_s=t_old, dense_events=old.n_events, dense_ms_per_event=1e3 * t_old / max(old.n_events, 1),
                   dense_extrapolated=False, same_supports=bool(same),
                   max_time_diff=float(np.abs(old.times - new.times).max()) if same else None,
                   max_final_state_diff=float(np.abs(old.final_state - new.final_state).max()) if same else None)
    else:
        old, t_old = _run(S, "dense", max_events=DENSE_BOUNDED_EVENTS)
        full = {r["N"]: r["dense_s"] for r in rows if not r["dense_extrapolated"]}
        alpha = math.log(full[200] / full[100]) / math.log(2.0)
        est = full[200] * (N / 200) ** alpha
        prefix = new.supports[:len(old.supports)] == old.supports
        row.update(dense_s=est, dense_alpha=alpha, dense_events=old.n_events,
                   dense_ms_per_event=1e3 * est / new.n_events,
                   dense_prefix_ms_per_event=1e3 * t_old / max(old.n_events, 1),
                   dense_extrapolated=True, same_supports=bool(prefix), max_time_diff=None,
                   max_final_state_diff=None)
    row["speedup"] = row["dense_s"] / t_new
    return row


def main() -> None:
    skip_dense = os.environ.get("SWARM_SKIP_DENSE") is not None
    load0 = os.getloadavg()
    _run(triangle_strip_system(30), "sparse")  # warm-up: imports, caches
    _run(triangle_strip_system(30), "queue")
    rows = []
    for N in SIZES:
        S = triangle_strip_system(N)
        new, t_new = _run(S, "sparse")
        qst: dict = {}
        qu, t_qu = _run(S, "queue", stats=qst)
        aq = _agree(new, qu)
        row = {"N": N, "events": new.n_events, "status": new.status, "sparse_s": t_new,
               "sparse_ms_per_event": 1e3 * t_new / max(new.n_events, 1),
               "velocities_changed_per_event": _locality(new),
               "queue_s": t_qu, "queue_ms_per_event": 1e3 * t_qu / max(qu.n_events, 1),
               "queue_vs_global_speedup": t_new / t_qu, "queue_same_as_global": aq["same"],
               "queue_max_time_diff": aq["max_time_diff"], "queue_time_scale": aq["time_scale"],
               "queue_max_final_state_diff": aq["max_final_state_diff"],
               "queue_window_agents_per_event": qst.get("window_agents", 0) / max(qst.get("queue_events", 1), 1),
               "queue_full_events": qst.get("full_events", 0), "dense_extrapolated": False}
        if not skip_dense:
            row.update(_dense_columns(S, N, new, t_new, rows))
        rows.append(row)
        print(json.dumps(row), flush=True)
    srows = sampled_rows() if os.environ.get("SWARM_SKIP_SAMPLED") is None else []
    load1 = os.getloadavg()
    by = {r["N"]: r for r in rows}
    BIG = max(SIZES)
    ratio = by[BIG]["sparse_s"] / by[100]["sparse_s"]
    qratio = by[BIG]["queue_s"] / by[100]["queue_s"]
    ev_ratio = by[BIG]["events"] / by[100]["events"]
    out = {"rows": rows, "sampled": srows, "cost_ratio_1000_100": ratio, "event_ratio_1000_100": ev_ratio,
           "queue_cost_ratio_1000_100": qratio,
           "per_event_ratio_1000_100": by[BIG]["sparse_ms_per_event"] / by[100]["sparse_ms_per_event"],
           "queue_per_event_ratio_1000_100": by[BIG]["queue_ms_per_event"] / by[100]["queue_ms_per_event"],
           "load_avg_start": load0, "load_avg_end": load1, "cpus": os.cpu_count(),
           "targets": {"N1000_under_60s": by[BIG]["queue_s"] < 60.0, "cost_ratio_le_15": qratio <= 15.0}}
    if not skip_dense:
        out["pergroup_cost_ratio_1000_100"] = by[BIG]["pergroup_s"] / by[100]["pergroup_s"]
    res = ROOT / "results"
    res.mkdir(exist_ok=True)
    (res / "swarm.json").write_text(json.dumps(out, indent=2) + "\n")
    lines = _markdown(rows, out, srows, skip_dense)
    (res / "swarm.md").write_text("\n".join(lines))
    print("\n".join(lines))


def _markdown(rows, out, srows, skip_dense: bool) -> list[str]:
    load0, load1 = out["load_avg_start"], out["load_avg_end"]
    by = {r["N"]: r for r in rows}
    BIG = max(SIZES)
    qratio, ratio, ev_ratio = out["queue_cost_ratio_1000_100"], out["cost_ratio_1000_100"], out["event_ratio_1000_100"]
    lines = [
        "## Swarm-scale event-driven consensus (event-queue engine vs global sparse engine)",
        "",
        "Triangle strip, U_i = triangle set of radius 1/N (theta = 0), x0 ~ N(0, I) with seed 0, run to Psi.",
        (f"Baseline: the global sparse engine (`engine=\"sparse\"`) on the same systems in the same run; CPU seconds "
         f"of this process. Machine: {os.cpu_count()} cores, load average {load0[0]:.1f} at start, {load1[0]:.1f} at "
         "end (shared; a load above the core count slows every column, the ratios within a row are comparable)."),
        "",
        ("| N | events | global s | global ms/event | queue s | queue ms/event | queue vs global | same supports "
         "| max time diff / (1 + max t) | agents with new weights per event | full events |"),
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        td = r["queue_max_time_diff"]
        tds = f"{td / r['queue_time_scale']:.1e}" if td is not None else "-"
        lines.append(f"| {r['N']} | {r['events']} | {r['sparse_s']:.2f} | {r['sparse_ms_per_event']:.2f} | "
                     f"{r['queue_s']:.2f} | {r['queue_ms_per_event']:.2f} | {r['queue_vs_global_speedup']:.2f} | "
                     f"{'yes' if r['queue_same_as_global'] else 'NO'} | {tds} | "
                     f"{r['queue_window_agents_per_event']:.0f} | {r['queue_full_events']} |")
    loc = ", ".join(f"N = {r['N']}: {r['velocities_changed_per_event']:.0f}" for r in rows)
    lines += [
        "",
        (f"cost(N=1000) / cost(N=100), queue engine: **{qratio:.1f}** (global sparse: {ratio:.1f}; events "
         f"x{ev_ratio:.1f}, per event x{out['queue_per_event_ratio_1000_100']:.2f} resp. "
         f"x{out['per_event_ratio_1000_100']:.2f}); target <= 15: {'met' if qratio <= 15 else 'NOT met'}. "
         f"N = 1000 to Psi: {by[BIG]['queue_s']:.1f} s (target < 60 s: {'met' if by[BIG]['queue_s'] < 60 else 'NOT met'})."),
        "",
        ("Agents with new weights per event: the agents of the windows of the sliding correction (a window ends where "
         "the correction is below 2^-60 of its largest entry, or holds whole groups) whose raw weights changed, over an "
         "event's pivot steps. Full events: "
         "events the queue engine hands to the sparse engine's full per-event code (every agent tied, where the "
         f"velocity is recentred globally). Agents whose velocity changes by more than 1e-12 per event: {loc}."),
    ]
    if not skip_dense:
        lines += _dense_lines(rows)
    lines += [
        "",
        (f"Sampled (zero-order hold, h = {SAMPLED_STEP:g}, same strips and x0, a fixed number of steps): incidence as a dense "
         "matmul (baseline) vs indexing + sparse product."),
        "",
        "| N | steps | dense us/step | sparse us/step | speed-up | same actions at every step | final state diff |",
        "|---|---|---|---|---|---|---|",
    ] if srows else []
    for r in srows:
        lines.append(f"| {r['N']} | {r['steps']} | {r['dense_us_per_step']:.0f} | {r['sparse_us_per_step']:.0f} | "
                     f"{r['speedup']:.1f} | {'yes' if r['same_actions'] else 'NO'} | {r['max_state_diff']:.1e} |")
    lines.append("")
    return lines


def _dense_lines(rows) -> list[str]:
    lines = [
        "",
        "Scalar engine (`engine=\"dense\"`) and per-group sparse engine against the global sparse engine:",
        "",
        ("| N | dense s | dense ms/event | per-group s | per-group ms/event | global vs dense | global vs per-group "
         "| same supports (dense; per-group) |"),
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        x = r["dense_extrapolated"]
        mark = "~" if x else ""
        same = ("yes" if r["same_supports"] else "NO") + (f" (first {r['dense_events']} events)" if x else "")
        dms = f"~{r['dense_ms_per_event']:.1f} (first {r['dense_events']}: {r['dense_prefix_ms_per_event']:.1f})" if x \
            else f"{r['dense_ms_per_event']:.2f}"
        same += "; " + ("yes" if r["same_as_pergroup"] else "NO")
        lines.append(f"| {r['N']} | {mark}{r['dense_s']:.2f} | {dms} | {r['pergroup_s']:.2f} | "
                     f"{r['pergroup_ms_per_event']:.2f} | {mark}{r['speedup']:.1f} | "
                     f"{r['global_vs_pergroup_speedup']:.2f} | {same} |")
    alpha = next((r["dense_alpha"] for r in rows if r["dense_extrapolated"]), float("nan"))
    lines += ["", (f"~ extrapolated: dense total t(200) (N/200)^{alpha:.2f}, the exponent fitted to the full dense runs "
                   f"at N = 100 and 200; the dense engine ran only its first {DENSE_BOUNDED_EVENTS} events there.")]
    return lines


if __name__ == "__main__":
    main()
