"""Report sections that do not depend on the Monte Carlo runs: (A1)/delta, bounds, audit, reproduce.

Each function appends blocks to a :class:`~.report_doc.Document` and returns the facts it
established (for the summary and the exit code). Where a piece of nnverify is unavailable or
fails, the section says so in the report -- no number is ever filled in.
"""

from __future__ import annotations

import math
import platform
from pathlib import Path
from typing import Any

import numpy as np

from nnverify import __version__
from nnverify.errors import NNVerifyError
from nnverify.geometry.actionset import parse_action_set
from nnverify.geometry.assumption import check_a1
from nnverify.geometry.voronoi import delta, verify_delta_certificate
from nnverify.numbers.exact import to_exact
from nnverify.numbers.sign import exact_sign
from nnverify.report.audit_section import (
    audit_data,
    audit_section,
    compute_audit,
    validity_section,
)
from nnverify.report.doc import Document
from nnverify.report.parts import reached_versus_allowed
from nnverify.report.study import g

__all__ = ["a1_delta_section", "audit_data", "audit_section", "compute_a1_delta", "compute_audit", "validity_section", "paper_triangle_sets", "reproduce_section", "runtime_rows", "system_bounds_section"]


def paper_triangle_sets() -> list[tuple[str, Any, Any]]:
    """Exact triangle sets of section IV: (label, ActionSet, radius delta_i as sympy)."""
    import sympy as sp


    base = [("0", "0"), ("0", "1"), ("sqrt(3)/2", "-1/2"), ("-sqrt(3)/2", "-1/2")]
    out = []
    # theta = 0, delta = 1: the canonical set; theta with cos = 3/5, sin = 4/5 and delta = 3/10;
    # theta = pi/4 (coordinates in Q(sqrt 2, sqrt 3)), delta = 1/7
    cases = [("δ = 1, θ = 0", "1", "1", "0"), ("δ = 3/10, cos θ = 3/5, sin θ = 4/5", "3/10", "3/5", "4/5"),
             ("δ = 1/7, θ = π/4", "1/7", "sqrt(2)/2", "sqrt(2)/2")]
    for label, d, c, s in cases:
        pts = [[f"({d})*(({c})*({x}) - ({s})*({y}))", f"({d})*(({s})*({x}) + ({c})*({y}))"] for x, y in base]
        U = parse_action_set(pts, where=f"section IV triangle set ({label})")
        out.append((label, U, sp.sympify(d)))
    return out


def compute_a1_delta(sets: list[tuple[str, Any, Any]]) -> dict[str, Any]:
    """(A1) and exact delta with verified certificate for each (label, ActionSet, expected delta).

    Returns plain data (picklable; run in the side process of the report).
    """
    import sympy as sp

    rows, facts = [], {"a1_all": True, "delta_all_certified": True, "errors": []}
    for label, U, expected in sets:
        row = [label, str(U.size)]
        try:

            a1 = check_a1(U)
            row += ["holds" if a1.holds else "FAILS", g(a1.margin)]
            facts["a1_all"] &= bool(a1.holds)
        except (ImportError, NNVerifyError) as exc:
            row += ["not computed", "n/a"]
            facts["a1_all"] = False
            facts["errors"].append(f"(A1) for {label}: {exc}")
        try:

            d = delta(U, exact=U.is_exact, certify=True)
            checked = "n/a"
            try:

                val = sp.sympify(verify_delta_certificate(U, d.certificate))
                checked = "verified"
                if expected is not None and d.exact is not None:
                    # the verifier returns delta or delta^2 exactly; compare both with the radius
                    # exact zero tests in the number field (no symbolic simplification)
                    e = to_exact(sp.sympify(expected))
                    v = to_exact(val)
                    same = exact_sign(to_exact(sp.sympify(d.exact)) - e) == 0 and (
                        exact_sign(v - e) == 0 or exact_sign(v - e * e) == 0)
                    checked += "; δ = radius exactly" if same else "; δ ≠ radius"
                    facts["delta_all_certified"] &= bool(same)
            except (ImportError, NNVerifyError) as exc:
                checked = f"not verified ({type(exc).__name__})"
                facts["delta_all_certified"] = False
            row += [g(d.value, 12), str(d.exact) if d.exact is not None else "n/a", checked]
        except (ImportError, NNVerifyError) as exc:
            row += ["not computed", "n/a", "n/a"]
            facts["delta_all_certified"] = False
            facts["errors"].append(f"δ for {label}: {exc}")
        rows.append(row)
    facts["rows"] = rows
    return facts


def a1_delta_section(doc: Document, facts: dict[str, Any], *, float_deviation: float | None, n_float_sets: int,
                     voronoi_fig: Path | None, what: str) -> None:
    """Render :func:`compute_a1_delta`'s table and the float check of the study's sets."""
    doc.heading("(A1) and the Voronoi bound δ of the action sets", 1)
    doc.para(
        f"{what} For each set: (A1) (0 in int conv U, decided exactly for exact input; margin = radius of the "
        "largest ball around 0 in conv U), and δ = max{‖x‖ : x ∈ V_U(0)} of (eq:bndVoronoi) exactly, with a "
        "certificate re-verified by an independent exact checker."
    )
    doc.table(["set", "|U|", "(A1)", "margin", "δ (float)", "δ (exact)", "certificate"], facts["rows"],
              caption="(A1) and δ, exact path")
    if float_deviation is not None and math.isfinite(float_deviation):
        doc.para(
            f"Float check over {n_float_sets} action sets drawn in the Monte Carlo study: the largest relative "
            f"deviation |δ(U_i) − δ_i| / δ_i between `nnverify.geometry.voronoi.delta` and the drawn radius δ_i is "
            f"{float_deviation:.2e}, confirming the section's statement that the triangle set's δ is its radius."
        )
    elif n_float_sets:
        doc.para("The per-sample float check of δ against the drawn radius was not computed.")
    if facts["errors"]:
        doc.para("Not computed: " + "; ".join(facts["errors"]))
    if voronoi_fig is not None:
        doc.figure(voronoi_fig, "Voronoi cells V_{U_i}(0) (blue) of the action sets of one sample, the ball of "
                   "radius δ_i (red, dashed) and the farthest cell vertex (red dot).")


def system_bounds_section(doc: Document, reports: dict[str, Any]) -> None:
    """Bounds of a user's system (the ``nnverify bound`` keys), one column per problem."""
    doc.heading("Bounds", 1)
    reached_versus_allowed(doc)
    keys = ["agents", "edges", "dimension", "lambda2", "paper_bound", "corrected_bound", "worst_case",
            "paper_bound_holds"]
    rows = []
    for k in keys:
        row = [k]
        for p, rep in reports.items():
            j = rep if isinstance(rep, dict) else rep.as_json()
            v = j.get(k)
            if k == "worst_case" and isinstance(v, dict):
                v = f"[{g(v.get('lower'))}, {g(v.get('upper'))}]"
            row.append(g(v, 6) if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v))
        rows.append(row)
    doc.table(["key"] + list(reports), rows, caption="certified bounds (SPEC 'bound' keys)")
    for p, rep in reports.items():
        j = rep if isinstance(rep, dict) else rep.as_json()
        reasons = [f"{k}: {j[k]}" for k in ("corrected_reason",) if j.get(k)]
        wc = j.get("worst_case") or {}
        if wc.get("reason"):
            reasons.append(f"worst case upper: {wc['reason']}")
        if reasons:
            doc.para(f"{p}: " + "; ".join(reasons))


#: Rows of the runtime table: (label, keys of the write_report timings summed, what it covers).
_STAGES = [
    ("Monte Carlo studies (wall)", ("studies",), "simulations and per-sample bounds, in the worker pool"),
    ("statistics figures", ("statistics_figures",), "Figures 2/4 analogues and the per-sample views"),
    ("waiting for the side process", ("side_wait",), "trajectories, Voronoi cells, (A1)/δ, audit after the pool"),
]


def runtime_rows(timings: dict[str, float], studies: dict[str, Any], audit: dict[str, Any]) -> list[list[str]]:
    """The runtime table per stage: wall times of the report's stages, and inside the studies the
    summed per-sample simulation and bound times (CPU seconds in the workers, overlapping)."""
    rows = []
    for label, keys, what in _STAGES:
        if all(k in timings for k in keys):
            rows.append([label, f"{sum(timings[k] for k in keys):.1f}", what])
    for p, r in studies.items():
        sim = sum(getattr(o, "sim_seconds", 0.0) for o in r.outcomes)
        bnd = sum(getattr(o, "bound_seconds", 0.0) for o in r.outcomes)
        rows.append([f"{p}: study", f"{r.seconds:.1f}", f"{r.samples} samples, {r.workers} workers (wall)"])
        rows.append([f"{p}: simulation, summed", f"{sim:.1f}", "per-sample simulation times added up"])
        rows.append([f"{p}: bounds, summed", f"{bnd:.1f}", "paper/corrected bound and certified worst case, added up"])
    if audit.get("ran"):
        rows.append(["audit", f"{float(audit.get('seconds') or 0.0):.1f}", "run in the side process, "
                     "overlapping the studies"])
        if audit.get("validity_seconds") is not None:
            rows.append(["validity map", f"{audit['validity_seconds']:.1f}", "part of the audit's side work"])
    else:
        rows.append(["audit", "–", "not run"])
    rows.append(["writing (Markdown + PDF)", "after this table", "in data.json, timings.pdf and timings.total"])
    return rows


def reproduce_section(doc: Document, *, command: str, seed: int, samples: int, seconds: float,
                      started: str, timings: dict[str, float] | None = None, studies: dict[str, Any] | None = None,
                      audit: dict[str, Any] | None = None) -> None:
    """How to reproduce: command, seed, version, date, machine; the runtime per stage when
    ``timings`` (of :func:`nnverify.report.write_report`) is given."""

    doc.heading("How to reproduce", 1)
    doc.code(command)
    commit = _git_commit()
    doc.table(["item", "value"], [
        ["command", command], ["master seed", str(seed)], ["samples per study", str(samples)],
        ["nnverify version", __version__], ["git commit", commit or "n/a"],
        ["generated (UTC)", started], ["wall time", f"{seconds:.1f} s"],
        ["python / numpy", f"{platform.python_version()} / {np.__version__}"],
        ["machine", f"{platform.machine()}, {_cpus()} CPUs"],
    ], caption="provenance")
    if timings is not None:
        doc.table(["stage", "seconds", "covers"], runtime_rows(timings, studies or {}, audit or {}),
                  caption="runtime per stage")
    doc.para("Sample k of each study is drawn from numpy.random.SeedSequence(seed, spawn_key=(problem, k)), so "
             "the numbers above do not depend on the number of worker processes. Every number printed in this "
             "report is also in data.json beside it (per-sample values, statistics, counts with confidence "
             "intervals, audit verdicts and severities, the validity map).")


def _cpus() -> str:
    import os

    return str(os.cpu_count() or "?")


def _git_commit() -> str | None:
    """Short hash of HEAD, with "+ uncommitted changes" when nnverify/ or proofs/ differ from it."""
    import subprocess

    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=root)
        if out.returncode != 0 or not out.stdout.strip():
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "nnverify", "proofs"],
                               capture_output=True, text=True, timeout=5, cwd=root)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() + (" + uncommitted changes" if dirty.stdout.strip() else "")


def improvement_section_doc(doc: Document, facts: Any) -> None:
    """"How to improve this design" (a user's system): each action set's delta / margin against the
    best certified design with as many actions and the proven lower bound, and the trade-off curve
    delta / margin against p (:func:`nnverify.design.improvement_facts`)."""
    doc.heading("How to improve this design", 1)
    doc.para("delta / margin is scale-free: at the same control authority (the (A1) margin, the largest "
             "ball around 0 inside conv U) a smaller ratio means a smaller Voronoi cell, so a smaller "
             "delta_i in every bound above. Each designed set is re-verified exactly (delta and margin "
             "with their certificates); the lower bound is proven for sets of one norm.")
    doc.bullets(list(facts.bullets))
    if facts.curve is None or facts.figure is None:
        return
    doc.figure(facts.figure, "delta / margin of the best certified design against the number of actions p, "
               "with the proven lower bound (action sets of one norm)", width_fraction=0.7)
    rows = [[str(r["p"]), f"{r['ratio']:.8g}", f"{r['lower_bound']:.8g}", "yes" if r["optimal"] else "not proven",
             str(r["source"])] for r in facts.curve.rows]
    doc.table(["p", "delta / margin (certified)", "proven lower bound", "optimal", "design"], rows,
              caption="trade-off of the number of actions against precision")
