"""Formation section of bench_large_n.py: the certified minimally rigid bound at large N.

Families (M = 2N - 3, every agent's U_i the triangle set of radius a = 1/N, theta = 0):

* ``lattice``: :func:`nnverify.loop.lattice.lattice_patch_graph` (triangular-lattice patch, d_k = 1),
  x0 = lattice positions + 1e-10 cos(k) per coordinate;
* ``strip``: the triangle strip (edges (i, i+1), (i, i+2)) on the zigzag positions, x0 likewise
  with 1e-13 (its sigma_min ~ 4e-5 at N = 1000 needs r < s^2 / Lam ~ 2e-10).

For each: :func:`nnverify.bounds.formation_cert.rigid_certificate` with the large-N steps (sparse
Gauss-Newton, shift-invert Lanczos, verified float Cholesky), which re-checks its certificate;
baseline in the same run: the same certificate with exact banded elimination (``large=False``, the
only exact test the package had at this size) up to ``--exact-up-to`` agents. Reported: the
certified sigma_min(R(p~)) >= s, the lower bound s_lo on the neighbourhood, r = ||e(x0)||, the
bound sqrt(sum delta_i^2) / s_lo for a = 1/N and the largest action radius a* for which the bound
(linear in a) is below r, and wall seconds by stage.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator

import numpy as np

import nnverify.bounds.formation_cert as fc
import nnverify.bounds.formation_exact as X
from nnverify.bounds.formation_geom import FormationData
from nnverify.bounds.wc_cells import cell_data
from nnverify.loop.graphs import triangle_strip_graph
from nnverify.loop.lattice import lattice_patch_graph
from nnverify.loop.system import make_system
from nnverify.study.design import triangle_actions

_STAGES = {"realise": "gauss_newton_realisation", "eig_guess": "_eig_guesses", "pd_s2": "_lower_s_sq",
           "pd_lam": "_upper_lam", "exact_e": "_exact_errors", "recheck": "verify_rigid"}


def _problem(family: str, N: int):
    if family == "lattice":
        G, P = lattice_patch_graph(N)
        d, noise = [1] * G.n_edges, 1e-10
    else:
        G = triangle_strip_graph(N)
        P = np.array([[i / 2, (i % 2) * np.sqrt(3) / 2] for i in range(N)])
        d, noise = [float(np.linalg.norm(P[i] - P[j])) for i, j in G.edges], 1e-13
    x0 = P + noise * np.cos(np.arange(2 * N)).reshape(N, 2)
    S = make_system(G, triangle_actions(1.0 / N, 0.0), distances=d, x0=x0)
    F = FormationData(n=N, m=2, tails=np.asarray(S.graph.tails), heads=np.asarray(S.graph.heads),
                      B=np.asarray(S.incidence, dtype=float), d2=np.asarray(S.distances, dtype=float) ** 2)
    d2 = [X.exact_num(v) for v in S.distances_squared_exact]
    x0e = X.q_vec(np.asarray(S.x0, dtype=float))
    e, _, _ = X.error_and_force(N, 2, list(zip(F.tails.tolist(), F.heads.tolist())), d2, x0e)
    dsum = cell_data(S.action_sets[0], where="bench").delta_sq_upper * N
    return S, F, d2, x0e, X.sq_norm(e), dsum


@contextlib.contextmanager
def _stage_timer(acc: dict[str, float]) -> Iterator[None]:
    saved = {k: getattr(fc, v) for k, v in _STAGES.items()}

    def wrap(key, fn):
        def timed(*a, **kw):
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                acc[key] = acc.get(key, 0.0) + time.perf_counter() - t0
        return timed

    for k, v in _STAGES.items():
        setattr(fc, v, wrap(k, saved[k]))
    try:
        yield
    finally:
        for k, v in _STAGES.items():
            setattr(fc, v, saved[k])


def _run(family: str, N: int, large: bool) -> dict:
    S, F, d2, x0e, r_sq, dsum = _problem(family, N)
    stages: dict[str, float] = {}
    t0 = time.perf_counter()
    with _stage_timer(stages):
        c, why = fc.rigid_certificate(F, np.asarray(S.x0, float), r_sq, dsum, d2_exact=d2, x0_exact=x0e, large=large)
    sec = time.perf_counter() - t0
    row = {"family": family, "N": N, "large": large, "seconds": sec, "reason": why,
           "stages": {k: round(v, 3) for k, v in stages.items()}}
    if c is not None:
        r = float(r_sq) ** 0.5
        per_a = float(dsum) ** 0.5 * N  # sqrt(sum delta_i^2) / a (delta_i is linear in a = 1/N)
        row.update({"s": X.sqrt_down(c.s_sq), "s_lo": c.s_lo, "lam": float(c.lam), "r": r, "rho_minus": c.rho_minus,
                    "bound": c.bound, "a_star": r * c.s_lo / per_a, "r_max": float(c.s_sq / c.lam)})
    return row


def formation_rows(sizes: list[int], exact_up_to: int) -> dict:
    """Run the families; returns the JSON part (rows, machine load)."""
    _run("lattice", 10, True)  # warm-up: imports
    load0 = os.getloadavg()
    rows = []
    for family, Ns in (("lattice", sizes), ("strip", [max(sizes)])):
        for N in Ns:
            row = _run(family, N, True)
            if N <= exact_up_to:
                row["exact"] = _run(family, N, False)
            rows.append(row)
            print(row, flush=True)
    return {"rows": rows, "load_avg_start": load0, "load_avg_end": os.getloadavg(), "cpus": os.cpu_count()}


def formation_lines(part: dict) -> list[str]:
    """The Markdown section."""
    l0, l1 = part["load_avg_start"], part["load_avg_end"]
    lines = [
        "## Certified minimally rigid formation bound at large N (verified float Cholesky vs exact elimination)",
        "",
        ("`rigid_certificate` with the large-N steps (sparse Gauss-Newton, shift-invert Lanczos, positive definiteness "
         "of R R^T - s^2 I and Lam I - L proven by a verified float Cholesky: an a-posteriori residual bound decided "
         "over Q), certificate re-checked. Baseline in the same run: the same certificate with exact banded "
         "elimination over Q (`large=False`). U_i = triangle set of radius a = 1/N. s: certified sigma_min(R(p~)); "
         "s_lo: on the certified neighbourhood; r = ||e(x0)||; bound = sqrt(sum delta_i^2) / s_lo for a = 1/N; "
         "a*: the action radius below which the bound is < r (the bound is linear in a); r_max = s^2 / Lam: the chain "
         "admits initial errors r + eps < r_max only (Lam >= lambda_max(L) certified). Wall seconds; machine: "
         f"{part['cpus']} cores, load average {l0[0]:.1f} at start, {l1[0]:.1f} at end (shared)."),
        "",
        "| family | N | s (certified) | s_lo | r | r_max | bound (a = 1/N) | a* | s | exact baseline s | baseline / float |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in part["rows"]:
        ex = r.get("exact")
        base = (f"{ex['seconds']:.1f} | {ex['seconds'] / r['seconds']:.1f}" if ex else "not run | ")
        if r.get("reason"):
            lines.append(f"| {r['family']} | {r['N']} | no certificate: {r['reason']} | | | | | | {r['seconds']:.1f} | "
                         f"{base} |")
            continue
        lines.append(f"| {r['family']} | {r['N']} | {r['s']:.4g} | {r['s_lo']:.4g} | {r['r']:.3g} | {r['r_max']:.3g} | {r['bound']:.4g} | "
                     f"{r['a_star']:.3g} | {r['seconds']:.1f} | {base} |")
    big = max(part["rows"], key=lambda r: (r["family"] == "lattice", r["N"]))
    lines += [
        "",
        (f"Stages of the lattice run at N = {big['N']} (s): "
         + ", ".join(f"{k} {v}" for k, v in big["stages"].items()) + " (pd_s2 includes the failed back-off steps)."),
        "",
    ]
    return lines
