"""The report's audit section: verdicts, claim cards with pictures and scripts, the validity map.

:func:`compute_audit` runs the quick audit and the validity map (plain data, picklable for the
report's side process); :func:`audit_section` renders a table of every verdict, the key of evidence
kinds, the corrected results as formulas, one card per failed claim (the paper's sentence, severity
and what survives, evidence, why the instance is a counterexample, the fewest agents, exact values,
a picture, the confirmation script written beside the report) and the validity map.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from nnverify.audit import EVIDENCE_KINDS, run_audit, validity_map
from nnverify.errors import NNVerifyError
from nnverify.report.doc import Document
from nnverify.report.doc import Figure as FigureBlock
from nnverify.report.study import g

__all__ = ["CORRECTED_RESULTS", "audit_data", "audit_section", "compute_audit", "validity_section"]


def compute_audit(seed: int) -> dict[str, Any]:
    """Run :func:`nnverify.audit.run_audit` (quick) and return plain JSON (picklable for a side process).

    ``fails`` lists the claims whose stated result is false (severity "theorem"), ``failed`` every
    claim that fails as formalised (theorems, proof steps, slips); ``claims`` carry their cards.
    """
    t0 = time.perf_counter()
    try:
        res = run_audit(seed=seed, quick=True)
    except (ImportError, NNVerifyError) as exc:
        return {"ran": False, "error": f"{type(exc).__name__}: {exc}", "fails": None, "claims": [],
                "seconds": time.perf_counter() - t0}
    out = audit_data(res, seconds=time.perf_counter() - t0)
    t1 = time.perf_counter()
    try:
        out["validity_map"] = validity_map().as_json()
    except (ImportError, NNVerifyError) as exc:
        out["validity_map"] = {"error": f"{type(exc).__name__}: {exc}"}
    out["validity_seconds"] = time.perf_counter() - t1
    return out


def audit_data(res: Any, *, seconds: float) -> dict[str, Any]:
    """Plain JSON of an :class:`nnverify.audit.AuditResult` for :func:`audit_section`."""
    j = json.loads(json.dumps(res.as_json(), default=_plain))
    items = j["claims"]
    for c in items:  # the card with its counterexample (as_json keeps the counterexample beside it)
        c["card"] = dict(c.get("card") or {}, counterexample=c.get("counterexample"))
    return {"ran": True, "claims": items, "fails": list(res.false_theorems), "failed": list(res.failed),
            "errors": {str(k): str(v) for k, v in res.errors.items()}, "seconds": seconds,
            "stage_seconds": {k: float(v) for k, v in res.seconds.items()}}


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (set, frozenset, tuple)):
        return list(v)
    return str(v)


_SEVERITY_WORDS = {"theorem": "the stated result is false", "proof-step": "a step of the proof is false",
                   "slip": "a typo-level slip (no conclusion changes)"}

CORRECTED_RESULTS = [
    "Lemma 3 holds exactly when λ₂(L) ≥ 1; in general ‖(B⊗I)z‖ ≤ δ and z ∈ Im(B^⊤⊗I) give ‖z‖ ≤ δ/√λ₂ "
    "(lemma3.corrected).",
    "Proposition 1 holds for every graph with N ≤ 5 agents (‖z‖² ≤ (N − 1)(Σ_i δ_i)²/4, from a spanning tree's "
    "flow), and for every N with δ replaced by √(Σ_i δ_i² / λ₂) (prop1.corrected).",
    "Proposition 2: ‖e(t)‖ ≤ ‖e(0)‖ (prop2.sublevel), so some δ̄ exists as stated; the proof's δ/c_2 is false. "
    "Proven replacements: trees, in Ψ ∩ {‖e‖ ≤ r} with r < c_1: ‖e‖ ≤ √(Σ_i δ_i² / (λ₂ (c_1 − r))) "
    "(prop2.corrected_tree); minimally rigid frameworks near a realisation: ‖e‖ ≤ √(Σ_i δ_i²) / s_lo, s_lo a "
    "certified lower bound of the smallest singular value of the rigidity matrix there (prop2.corrected_rigid); "
    "the triangle, on the whole sublevel set (every flip and mirror image): ‖e‖ ≤ √(Σ_i δ_i² / (s_0² − κ r)) "
    "(prop2.corrected_gram).",
    "The proof step ‖D_z e‖ ≥ c_2‖e‖ holds with c_2² replaced by c_1 − ‖e‖: ‖D_z e‖² ≥ (c_1 − ‖e‖)‖e‖² "
    "(prop2.dze_lower_corrected).",
]


def _fmt(v: Any) -> str:
    """Exact values as text with spaces (so that table cells wrap between numbers, never inside one)."""
    if isinstance(v, list):
        inner = ", ".join(_fmt(x) for x in v)
        return f"({inner})" if v and not isinstance(v[0], list) else f"[{inner}]"
    if isinstance(v, dict):
        return "; ".join(f"{k} = {_fmt(x)}" for k, x in v.items())
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


_HIDDEN = {"script", "graph", "agent_actions", "note", "minimality", "construction", "family", "search_hit",
           "second_search",
           "edge_vector_z", "in_interior_of_psi", "facts"}


def audit_section(doc: Document, aud: dict[str, Any], *, seed: int, fig_dir: Path | None = None) -> None:
    """The audit: a table of every verdict, then one card per failed claim (with a picture and the
    confirmation script, written beside the report under ``audit_scripts/``).

    ``fig_dir`` is where pictures and scripts go (the report's folder); by default the folder of
    the first figure already in ``doc``, and without one the cards have no pictures.
    """
    doc.heading("The audit: every claim of the paper, decided by computation", 1)
    if not aud.get("ran"):
        doc.para(f"The audit was not run ({aud.get('error', 'disabled')}). No verdicts are reported.")
        return
    if fig_dir is None:
        fig_dir = next((Path(b.path).parent for b in doc.blocks if isinstance(b, FigureBlock)), None)
    items = aud["claims"]
    failed = [c for c in items if c.get("verdict") == "fails"]
    sev = {k: sum(c.get("severity") == k for c in failed) for k in _SEVERITY_WORDS}
    doc.para(f"`nnverify audit --quick --seed {seed}` decided {len(items)} claims in {aud['seconds']:.1f} s: "
             f"{len(failed)} fail as formalised ({sev['theorem']} stated results are false, severity "
             f"theorem; {sev['proof-step']} proof steps are false, proof-step; {sev['slip']} are slips), "
             f"{sum(c.get('verdict') == 'holds-under' for c in items)} hold under a proven condition and "
             f"{sum(c.get('verdict') == 'holds' for c in items)} hold. Every counterexample below uses the fewest "
             "agents for which the claim fails, was re-checked exactly by the audit, and comes with a standalone "
             "Python script (standard library only) that rebuilds it from scratch and prints VIOLATED on its last "
             "line; the audit ran each script. `nnverify audit --explain ID` prints a card, "
             "`nnverify audit --json` all of them.")
    doc.para("**Key of evidence kinds.**")
    doc.bullets([f"**{k}**: {v}" for k, v in EVIDENCE_KINDS.items()])
    rows = []
    for c in items:
        card = c.get("card") or {}
        ev = ", ".join(e.get("kind", "?") for e in card.get("evidence", [])) or "-"
        sec = c.get("seconds")
        rows.append([c.get("id", "?"), c.get("verdict", "?"), c.get("severity") or "-", ev,
                     f"{sec:.1f}" if isinstance(sec, (int, float)) else "-"])
    doc.table(["claim", "verdict", "severity", "evidence", "seconds"], rows,
              caption="audit verdicts (one card per failure below; seconds: wall time of each decision, "
                      "including its confirmation script)")
    doc.para("**Corrected results** (proven by the audit; ids in parentheses):")
    doc.bullets(CORRECTED_RESULTS)
    if aud.get("errors"):
        doc.para("Obligations that could not be decided (a defect of the audit, no verdict from them): "
                 + "; ".join(f"{k}: {v}" for k, v in aud["errors"].items()))
    for c in failed:
        _card(doc, c, fig_dir)
    if aud.get("validity_map"):
        validity_section(doc, aud["validity_map"], fig_dir)
        if aud.get("validity_seconds") is not None:
            doc.para(f"The validity map took {aud['validity_seconds']:.1f} s.")


def validity_section(doc: Document, vm: dict[str, Any], fig_dir: Path | None) -> None:
    """Where Lemma 3 and Proposition 1 break, against N, λ₂ and the graph family (the study's design marked)."""
    doc.heading("Validity map: where the consensus claims break", 2)
    if vm.get("error"):
        doc.para(f"The validity map was not computed ({vm['error']}).")
        return
    rows = vm["rows"]
    doc.para("For paths, cycles, stars, triangle strips and complete graphs with N = "
             f"{min(vm['sizes'])}..{max(vm['sizes'])}: Lemma 3 holds iff λ₂ ≥ 1 (decided exactly); Proposition 1 is "
             "proven for N ≤ 5 and for λ₂ ≥ 1, refuted where the certified worst case over Ψ exceeds Σ_i δ_i for the "
             "uniform profile (every agent {0, ±e_1, ±e_2}) or the ends profile (the two agents of largest effective "
             "resistance {0, ±2e_1, ±2e_2}, the others scaled by 1/32), and open otherwise. Rows marked * are the "
             "study's own design (rigid triangle strips, N = 3..7)." + _study_note(rows))
    fails = [r for r in rows if r["prop1"].startswith("fails")]
    by_fam = {}
    for r in fails:
        by_fam.setdefault(r["family"], r["agents"])
    doc.para("Proposition 1 first fails (certified) at: " + (", ".join(f"{f} N = {n}" for f, n in by_fam.items())
                                                           or "no graph of the map") + ".")
    table = [[("*" if r["study_design"] else "") + r["family"], str(r["agents"]), g(r["lambda2"], 4),
              "holds" if r["lemma3_holds"] else "fails", r["prop1"].replace("lambda_2", "λ₂"),
              g(r["ratio_uniform"], 3), g(r["ratio_ends"], 3)] for r in rows]
    doc.table(["family", "N", "λ₂", "Lemma 3", "Prop. 1", "worst/paper (uniform)", "worst/paper (ends)"], table,
              caption="validity map (worst/paper: certified lower end of sup over Ψ of ‖z‖ divided by Σ_i δ_i)")
    form = vm.get("formation") or []
    if form:
        doc.para("**The bound δ/c_2 of Proposition 2's proof**, on the study's design for every family ("
                 + vm.get("formation_design", "") + "): c_2 = 0 exactly when all desired distances are equal (the "
                 "bound is undefined); otherwise the certified worst case over Ψ within the sublevel set is compared "
                 "with δ/c_2." + _study_note_formation(form))
        ftab = [[("*" if r["study_design"] else "") + r["family"], str(r["agents"]), g(r["lambda2"], 4),
                 "0" if r["c2_zero"] else "> 0", g(r["paper_bound"], 4) if r["paper_bound"] is not None else "undefined",
                 g(r["worst_lower"], 4) if r["worst_lower"] is not None else "-",
                 g(r["ratio"], 3) if r["ratio"] is not None else "-", r["prop2_bound"]] for r in form]
        doc.table(["family", "N", "λ₂", "c_2", "δ/c_2", "worst case", "worst/(δ/c_2)", "δ/c_2 bound"], ftab,
                  caption="validity map, formation (worst case: certified lower end of sup over Ψ ∩ {‖e‖ ≤ c_1/2} of ‖e‖)")
    if fig_dir is not None:
        pic = _validity_figure(vm, Path(fig_dir) / "validity_map.png")
        doc.figure(pic, "Validity map. Left: λ₂ against N per family; Lemma 3 holds above the dashed line λ₂ = 1. "
                   "Right: certified worst case over Ψ divided by the paper's bound Σ_i δ_i (ends profile); "
                   "Proposition 1 fails above 1; shaded: N ≤ 5, where it is proven. Right: the formation worst case "
                   "over Ψ ∩ {‖e‖ ≤ c_1/2} divided by δ/c_2 on the circle design (families where c_2 = 0 have no "
                   "point). Hollow black circles: the study's own design.", width_fraction=1.0)


def _study_note(rows: list[dict[str, Any]]) -> str:
    st = [r for r in rows if r["study_design"]]
    out = [r for r in st if not r["lemma3_holds"]]
    if not out:
        return " Every graph of the study's design has λ₂ ≥ 1, inside Lemma 3."
    return (" In the study's design " + ", ".join(f"N = {r['agents']} has λ₂ = {r['lambda2']:.3g} < 1" for r in out)
            + ": outside Lemma 3, where Proposition 1 is " + ", ".join(r["prop1"].split(" (")[0] for r in out)
            + " (a search over two profiles found no violation there).")


def _study_note_formation(form: list[dict[str, Any]]) -> str:
    st = [r for r in form if r["study_design"]]
    bad = [r for r in st if r["prop2_bound"] != "no violation found"]
    if not bad:
        return ""
    return (" In the study's own design: " + "; ".join(f"N = {r['agents']} {r['prop2_bound']}" for r in bad) + ".")


def _validity_figure(vm: dict[str, Any], path: Path) -> Path:
    import matplotlib.pyplot as plt

    form = vm.get("formation") or []
    fig, axes = plt.subplots(1, 3 if form else 2, figsize=(11.0 if form else 8.4, 3.3))
    a, b = axes[0], axes[1]
    colour = {fam: f"C{k}" for k, fam in enumerate(vm["families"])}  # one colour per family in every panel
    for fam in vm["families"]:
        rs = [r for r in vm["rows"] if r["family"] == fam]
        n = [r["agents"] for r in rs]
        a.plot(n, [r["lambda2"] for r in rs], marker="o", ms=3, label=fam, color=colour[fam])
        b.plot(n, [r["ratio_ends"] for r in rs], marker="o", ms=3, label=fam, color=colour[fam])
    st = [r for r in vm["rows"] if r["study_design"]]
    a.scatter([r["agents"] for r in st], [r["lambda2"] for r in st], s=90, facecolors="none", edgecolors="k",
              label="study design")
    b.scatter([r["agents"] for r in st], [r["ratio_ends"] for r in st], s=90, facecolors="none", edgecolors="k")
    a.axhline(1.0, ls="--", color="0.4", lw=1)
    b.axhline(1.0, ls="--", color="0.4", lw=1)
    b.axvspan(min(vm["sizes"]) - 0.5, 5.5, color="0.9", zorder=0)
    a.set_yscale("log")
    a.set_xlabel("N")
    a.set_ylabel("λ₂ (log scale)")
    b.set_xlabel("N")
    b.set_ylabel("worst case / Σ δ_i")
    a.legend(fontsize=7)
    if form:
        c = axes[2]
        for fam in vm["families"]:
            rs = [r for r in form if r["family"] == fam and r["ratio"] is not None]
            if rs:
                c.plot([r["agents"] for r in rs], [r["ratio"] for r in rs], marker="o", ms=3, label=fam,
                       color=colour[fam])
        fs = [r for r in form if r["study_design"] and r["ratio"] is not None]
        c.scatter([r["agents"] for r in fs], [r["ratio"] for r in fs], s=90, facecolors="none", edgecolors="k")
        c.axhline(1.0, ls="--", color="0.4", lw=1)
        c.set_xlabel("N")
        c.set_ylabel("formation worst case / (δ/c_2)")
    for ax in axes:
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _card(doc: Document, c: dict[str, Any], fig_dir: Path | None) -> None:
    card = c.get("card") or {}
    ce = card.get("counterexample") or c.get("counterexample") or {}
    cid = c["id"]
    severity = c.get("severity") or "?"
    doc.heading(f"{cid}: {_SEVERITY_WORDS.get(severity, severity)}", 2)
    doc.para(f"**The paper** ({card.get('label', '?')}): “{card.get('quote', '')}”")
    doc.para(f"**As checked**: {c.get('statement', '')}")
    doc.para(f"**Verdict**: fails (severity {severity}). " + (
        f"**Does the statement survive?** {card['survives']}" if card.get("survives") else ""))
    ev = "; ".join(e["kind"] + (f" ({e['size']})" if e.get("size") else "") for e in card.get("evidence", []))
    doc.para(f"**Evidence**: {ev}. **Method**: {c.get('method', '')}")
    why = ce.get("note")
    if why:
        doc.para(f"**Why this is a counterexample**: {why}")
    if ce.get("minimality"):
        doc.para(f"**Fewest agents**: {ce['minimality']}")
    if ce.get("second_search"):
        doc.para(f"**Second search**: {ce['second_search']}")
    rows = [[k, _fmt(v)] for k, v in ce.items() if k not in _HIDDEN]
    if isinstance(ce.get("facts"), dict):
        rows.append(["exact facts", _fmt(ce["facts"])])
    doc.table(["quantity", "exact value"], rows, caption=f"counterexample to {cid} ({ce.get('agents')} agents)")
    if fig_dir is not None:
        pic = _card_figure(cid, card.get("problem"), ce, Path(fig_dir) / f"audit_{_safe(cid)}.png")
        if pic is not None:
            doc.figure(pic, f"Counterexample to {cid}: " + (
                "state (filled) and target positions realising d (hollow, dashed), edges of the graph."
                if "target_positions" in ce else "the state, agents numbered, edges of the graph."),
                width_fraction=0.5)
        if ce.get("script"):
            sp = Path(fig_dir) / "audit_scripts" / f"{_safe(cid)}.py"
            sp.parent.mkdir(parents=True, exist_ok=True)
            sp.write_text(ce["script"], encoding="utf-8")
            doc.para(f"Confirmation script: `audit_scripts/{sp.name}` beside this report "
                     f"(run `python audit_scripts/{sp.name}`; its last line is VIOLATED).")


def _safe(cid: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in cid)


def _num(s: Any) -> float:
    from fractions import Fraction

    return float(Fraction(str(s)))


def _card_figure(cid: str, problem: str | None, ce: dict[str, Any], path: Path) -> Path | None:
    """A picture of a counterexample's configuration (PNG), or None if it has no positions."""
    import matplotlib.pyplot as plt

    state = ce.get("state")
    edges = ce.get("edges") or []
    if not state:
        return None
    X = np.array([[_num(v) for v in row] for row in state], dtype=float)
    if X.shape[1] == 1:  # 1-D states on a line
        X = np.column_stack([X[:, 0], np.zeros(len(X))])
    fig, ax = plt.subplots(figsize=(4.2, 3.0))
    if ce.get("target_positions"):
        P = np.array([[_num(v) for v in row] for row in ce["target_positions"]], dtype=float)
        for i, j in edges:
            ax.plot(P[[i, j], 0], P[[i, j], 1], ls="--", color="0.6", lw=1)
        ax.scatter(P[:, 0], P[:, 1], s=60, facecolors="none", edgecolors="tab:green", label="targets p")
    for i, j in edges:
        if np.allclose(X[:, 1], 0):  # 1-D: arcs, so that edges between far agents stay visible
            from matplotlib.patches import FancyArrowPatch

            ax.add_patch(FancyArrowPatch(X[i], X[j], connectionstyle="arc3,rad=0.4", arrowstyle="-", color="tab:blue"))
        else:
            ax.plot(X[[i, j], 0], X[[i, j], 1], color="tab:blue", lw=1.5)
    ax.scatter(X[:, 0], X[:, 1], s=40, color="tab:blue", zorder=3, label="state x")
    for k, (a, b) in enumerate(X):
        ax.annotate(str(k), (a, b), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.25)
    ax.set_title(f"{cid}: {ce.get('agents')} agents", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
