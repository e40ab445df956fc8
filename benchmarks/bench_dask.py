"""Benchmark: a Monte Carlo study on a Dask LocalCluster against the embedded local process pool.

Writes ``benchmarks/results/dask.md`` and ``.json``.

* baseline: :func:`nnverify.study.montecarlo.run_montecarlo` on the local pool (``workers=2``,
  a fork ProcessPoolExecutor, nothing to start);
* Dask: the same call with ``executor=client.get_executor()`` of a
  ``LocalCluster(n_workers=2, processes=True, threads_per_worker=1)`` on loopback (cluster start-up
  timed separately; it is paid once per cluster, not per study).

Rows: the 10,000-sample consensus study, simulation only (``bounds=False``; with the per-sample
bounds it takes ~4x longer, too long for this shared machine), and a smaller study with the
bounds. Every row also checks that the Dask and local per-sample results are identical field by
field (timings excluded). Overhead per sample = (Dask time - local time) / K.

Usage: ``python benchmarks/bench_dask.py [--samples K] [--bound-samples k]``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from nnverify.study.montecarlo import run_montecarlo

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"
TIMINGS = {"sim_seconds", "bound_seconds"}


def _same(a, b) -> bool:
    for x, y in zip(a.outcomes, b.outcomes, strict=True):
        for f in dataclasses.fields(x):
            if f.name in TIMINGS:
                continue
            u, v = getattr(x, f.name), getattr(y, f.name)
            if isinstance(u, np.ndarray) or isinstance(v, np.ndarray):
                if not (u is not None and v is not None and np.array_equal(u, v, equal_nan=True)):
                    return False
            elif isinstance(u, float) and isinstance(v, float):
                if not (u == v or (math.isnan(u) and math.isnan(v))):
                    return False
            elif u != v:
                return False
    return bool(np.array_equal(a.curves, b.curves)) and a.counts == b.counts


def _row(label: str, K: int, bounds: bool, ex) -> dict:
    kw = dict(samples=K, seed=0, bounds=bounds)
    t = time.perf_counter()
    local = run_montecarlo("consensus", workers=2, **kw)
    t_local = time.perf_counter() - t
    t = time.perf_counter()
    dask = run_montecarlo("consensus", executor=ex, **kw)
    t_dask = time.perf_counter() - t
    return {"study": label, "samples": K, "bounds": bounds, "local_s": t_local, "dask_s": t_dask,
            "ratio": t_dask / t_local, "overhead_ms_per_sample": 1e3 * (t_dask - t_local) / K,
            "identical": _same(local, dask)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=10_000)
    ap.add_argument("--bound-samples", type=int, default=200)
    a = ap.parse_args()
    from distributed import Client, LocalCluster

    load = os.getloadavg()
    t = time.perf_counter()
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                      host="127.0.0.1") as cluster, Client(cluster) as client:
        startup = time.perf_counter() - t
        ex = client.get_executor()
        rows = [_row(f"consensus, {a.samples} samples, simulation only", a.samples, False, ex),
                _row(f"consensus, {a.bound_samples} samples, with bounds", a.bound_samples, True, ex)]
    load_end = os.getloadavg()
    res = {"rows": rows, "cluster_startup_s": startup, "load_before": load, "load_after": load_end,
           "cpus": os.cpu_count(), "python": platform.python_version()}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "dask.json").write_text(json.dumps(res, indent=1) + "\n")
    lines = ["## Monte Carlo on Dask (LocalCluster) vs the local process pool", "",
             f"Baseline: the embedded local pool (2 worker processes), measured in the same run. Dask: "
             f"LocalCluster(n_workers=2, processes=True, threads_per_worker=1) on loopback; its start-up "
             f"({startup:.1f} s) is paid once per cluster and not included below. Machine: {os.cpu_count()} "
             f"cores shared with other jobs, load average {load[0]:.1f} before / {load_end[0]:.1f} after "
             "(timings are noisy).", "",
             "| study | local pool s | Dask s | Dask / local | overhead ms / sample | per-sample results identical |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['study']} | {r['local_s']:.1f} | {r['dask_s']:.1f} | {r['ratio']:.2f} | "
                     f"{r['overhead_ms_per_sample']:.2f} | {'yes' if r['identical'] else 'NO'} |")
    lines += ["", "The 10,000-sample row simulates only (bounds=False): with the per-sample bounds the same "
              "study takes about four times longer, more than fits on this shared machine. A negative "
              "overhead means the difference is within the noise of the shared machine."]
    (OUT / "dask.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
