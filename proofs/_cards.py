"""Claim cards: what a referee needs to check one verdict of the audit by hand.

A card holds the paper's sentence (quoted, with its equation/line label), the verdict, for a
failure its ``severity`` -- ``"theorem"`` (the stated result is false), ``"proof-step"`` (a step of
a proof is false; ``survives`` says whether the statement survives and under what condition),
``"slip"`` (typo-level: no conclusion changes) -- the kinds of evidence with their sizes, and the
counterexample (shrunk: fewest agents, then small numbers) with ``agents``, the exact ``state``,
``target_positions`` for formation instances and a standalone ``script``.

:func:`build_card` also checks, for every formation instance, that its target positions realise
its desired distances exactly, and runs the script: an unrealisable instance, a missing script
or a script that does not print ``VIOLATED`` is a defect of the audit (:class:`Inconclusive`),
never a verdict.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from typing import Any

from proofs._framework import Inconclusive, Verdict
from proofs._scripts import SCRIPT_IDS, script_for
from proofs.prop2_minimal import check_realisable

#: evidence kinds and what each means (the key printed in the report)
EVIDENCE_KINDS = {
    "symbolic proof": "an identity or inequality proven with sympy for all values of its symbols",
    "exact check": "a concrete instance decided in exact rational/integer arithmetic",
    "certified enclosure": "a number enclosed by rigorous ball arithmetic (arb) or an exactly re-verified "
                           "certificate; the comparison is decided by the enclosure",
    "exhaustive search": "every case of a finite family decided exactly (the family is named)",
    "bounded search": "a randomised or optimising search with a count budget (the count is given); "
                      "finding nothing is evidence, not proof",
}


@dataclass(frozen=True)
class ClaimInfo:
    """The paper's side of a claim: where it is, what it says, and how bad a failure is."""

    label: str
    quote: str
    severity: str | None = None  # for a failure: "theorem", "proof-step" or "slip"
    survives: str | None = None  # for proof-step/slip: does the statement survive, and under what
    evidence: tuple[str, ...] = ()
    problem: str | None = None  # "consensus" / "formation" (for the picture)


_P2_SURV = ("Proposition 2 as stated (some delta-bar > 0 exists) survives: ||e(t)|| <= ||e(0)|| (prop2.sublevel) "
            "gives delta-bar = ||e(0)||, and prop2.corrected_tree / prop2.corrected_rigid give explicit bounds")

INFO: dict[str, ClaimInfo] = {
    "lemma1": ClaimInfo("Lemma 1 (lemma:1), (eq:bndVoronoi), (eq:defCv)",
                        "Consider a discrete set U ⊂ R^m that satisfies (A1). Then, there exists δ > 0 such that "
                        "V_U(0) ⊆ B_δ.", evidence=("symbolic proof", "bounded search")),
    "lemma1.iff": ClaimInfo("(A1) and Lemma 1 (converse, used by Prop. 1 and 2)",
                            "(not in the paper) V_U(0) is bounded iff U satisfies (A1).",
                            evidence=("exact check", "bounded search")),
    "lemma2": ClaimInfo("Lemma 2 (lem:phi_bndIneq), (eq:bndUpLowInnProd)",
                        "Then the inequality −‖u_j‖·‖y‖ ≤ ⟨u_j, y⟩ ≤ −½‖u_j‖² holds for all j ∈ J.",
                        evidence=("symbolic proof", "bounded search")),
    "lemma3": ClaimInfo("Lemma 3 (lem:main)",
                        "If both (B⊗I_m)z ∈ B^{Nm}_δ and z ∈ Im(B^⊤⊗I_m) hold then z ∈ B^{Mm}_δ.",
                        severity="theorem",
                        survives="true exactly when λ₂(L) ≥ 1 (lemma3.corrected); in general ‖z‖ ≤ δ/√λ₂",
                        evidence=("exhaustive search", "exact check", "bounded search"), problem="lemma3"),
    "lemma3.corrected": ClaimInfo("Lemma 3, corrected (the audit's)",
                                  "(not in the paper) Lemma 3 holds iff λ₂(L) ≥ 1; always ‖z‖ ≤ δ/√λ₂.",
                                  evidence=("symbolic proof", "exact check")),
    "lemma3.proof_kernel": ClaimInfo("proof of Lemma 3 (lem:main)",
                                     "Moreover, by definition Ker(B) ∩ Im(B^⊤) = ∅",
                                     severity="slip",
                                     survives="the intended fact Ker(B) ∩ Im(B^⊤) = {0} holds for every graph; "
                                              "∅ is a typo for {0} (no conclusion changes)",
                                     evidence=("exact check",), problem="kernel"),
    "prop1": ClaimInfo("Proposition 1 (prop:consensus)",
                       "Then for any initial condition z(0) = z_0, z(t) → B_δ as t → ∞ where δ = Σ_{i=1}^N δ_i.",
                       severity="theorem",
                       survives="true for N ≤ 5 agents (any graph, any (A1) sets); always true with "
                                "δ replaced by √(Σ δ_i² / λ₂) (prop1.corrected)",
                       evidence=("symbolic proof", "exhaustive search", "certified enclosure"), problem="consensus"),
    "prop1.corrected": ClaimInfo("Proposition 1, corrected (the audit's)",
                                 "(not in the paper) every z in the closed invariant set Ψ has ‖z‖ ≤ √(Σ δ_i²/λ₂).",
                                 evidence=("symbolic proof", "bounded search")),
    "prop1.vdot": ClaimInfo("proof of Proposition 1, case split of V̇",
                            "Hence, for any given time t ≥ 0, whenever −(b_i⊗I_m)z(t) ∉ int(V_{U_i}(0)) for some i, "
                            "we have V̇(z(t)) < 0 ... Otherwise V̇(z(t)) = 0.",
                            severity="proof-step",
                            survives="the case 0 ∈ W_i ≠ {0} (a request on the cell boundary) is missed; the "
                                     "argument survives with the closed set Ψ = {0 ∈ φ_i(−(Lx)_i) ∀i} "
                                     "(prop1.psi_closed)",
                            evidence=("exact check", "bounded search"), problem="consensus"),
    "prop1.psi": ClaimInfo("proof of Proposition 1, the invariant set",
                           "This implies that all Krasovskii solutions of (eq:cl_nnc_z) converge to the invariant set "
                           "Ψ = {z | −(b_i⊗I_m)z ∈ int(V_{U_i}(0)), ∀i}.",
                           severity="proof-step",
                           survives="true with the closed set Ψ (prop1.psi_closed); the bound on Ψ is unchanged "
                                    "since the cells are closed",
                           evidence=("exact check", "bounded search"), problem="consensus"),
    "prop1.psi_closed": ClaimInfo("proof of Proposition 1, corrected invariant set (the audit's)",
                                  "(not in the paper) V̇ < 0 outside the closed Ψ, 0 ∈ K(Φ) on it.",
                                  evidence=("exact check", "bounded search")),
    "prop1.triangle": ClaimInfo("proof of Proposition 1, triangle step",
                                "‖(B⊗I_m)z‖ ≤ Σ_i ‖(b_i⊗I_m)z‖ ≤ Σ_i δ_i = δ.",
                                evidence=("symbolic proof", "exact check")),
    "prop2": ClaimInfo("Proposition 2 (prop:formation), last line of its proof, and section IV",
                       "Hence we can conclude that in the invariant set Ψ, we have ‖e‖ ≤ (1/c_2)‖D_z e‖ ≤ δ/c_2. "
                       "(Section IV: the norm of the formation error vector converges to a ball that is smaller "
                       "than the upper bound as computed in Proposition 2.)",
                       severity="proof-step",
                       survives=_P2_SURV + "; the bound δ/c_2 of the proof and of section IV is false",
                       evidence=("exhaustive search", "exact check", "certified enclosure", "bounded search"),
                       problem="formation"),
    "prop2.edot": ClaimInfo("(eq:cl_e_cont)", "ė = D_z^⊤ ż = −D_z^⊤(B^⊤B⊗I_m)D_z e.",
                            severity="slip",
                            survives="the true derivative is ė = 2 D_z^⊤ ż; the factor 2 cancels in J = ¼⟨e, e⟩ "
                                     "(prop2.jdot), no conclusion changes",
                            evidence=("symbolic proof", "exact check"), problem="formation"),
    "prop2.jdot": ClaimInfo("proof of Proposition 2, first lines",
                            "J̇(e) = ⟨e, D_z^⊤(B^⊤⊗I_m)Φ(·)⟩ = ⟨(B⊗I_m)D_z e, Φ(·)⟩",
                            evidence=("symbolic proof",)),
    "prop2.sublevel": ClaimInfo("proof of Proposition 2",
                                "Using the radially unbounded function J(e(t)) which is non-increasing as a function "
                                "of t, ‖e(t)‖ ≤ ‖e(0)‖ for all t ≥ 0.", evidence=("symbolic proof", "bounded search")),
    "prop2.psi": ClaimInfo("proof of Proposition 2",
                           "‖(B⊗I_m)D_z e‖ ≤ Σ_i ‖(b_i⊗I_m)D_z e‖ ≤ Σ_i δ_i =: δ.",
                           evidence=("symbolic proof", "exact check")),
    "prop2.c2_positive": ClaimInfo("proof of Proposition 2",
                                   "‖z(t)‖² = Σ_k |e_k(t) + d_k²| ≥ Σ_k (d_k² − c_1) = c_2² > 0",
                                   severity="proof-step",
                                   survives=_P2_SURV + "; δ/c_2 is undefined whenever all d_k are equal "
                                            "(one edge, regular polygons on cycles)",
                                   evidence=("exact check", "bounded search"), problem="formation"),
    "prop2.lemma3_use": ClaimInfo("proof of Proposition 2",
                                  "we can conclude using Lemma 3 that both ‖(B⊗I_m)D_z e‖ ≤ δ and "
                                  "D_z e ∈ Im(B^⊤⊗I_m) imply that ‖D_z e‖ ≤ δ.",
                                  severity="proof-step",
                                  survives="true on trees (Ker B = {0}); on graphs with cycles D_z e need not lie "
                                           "in Im(B^⊤⊗I_m), and Lemma 3 itself needs λ₂ ≥ 1. " + _P2_SURV,
                                  evidence=("exhaustive search", "exact check"), problem="formation"),
    "prop2.dze_lower": ClaimInfo("proof of Proposition 2, (eq:norm_Dze)",
                                 "Combining this with (eq:norm_Dze), we get ‖D_z e‖ = √(e^⊤ D_z̃ e) ≥ c_2‖e‖.",
                                 severity="proof-step",
                                 survives="true with c_2² replaced by c_1 − ‖e‖ (prop2.dze_lower_corrected): "
                                          "‖D_z e‖² ≥ (c_1 − ‖e‖)‖e‖². " + _P2_SURV,
                                 evidence=("exhaustive search", "exact check"), problem="formation"),
    "prop2.dze_lower_corrected": ClaimInfo("proof of Proposition 2, corrected step (the audit's)",
                                           "(not in the paper) ‖D_z e‖² ≥ (c_1 − ‖e‖)‖e‖² whenever ‖e‖ < c_1.",
                                           evidence=("symbolic proof", "bounded search")),
    "prop2.corrected_tree": ClaimInfo("Proposition 2, corrected bound for trees (the audit's)",
                                      "(not in the paper) ‖e‖ ≤ √(Σ δ_i² / (λ₂ (c_1 − r))) in Ψ ∩ {‖e‖ ≤ r}.",
                                      evidence=("symbolic proof", "certified enclosure", "bounded search")),
    "prop2.corrected_rigid": ClaimInfo("Proposition 2, corrected bound for minimally rigid frameworks (the audit's)",
                                       "(not in the paper) ‖e‖ ≤ √(Σ δ_i²) / s_lo in Ψ near a realisation.",
                                       evidence=("symbolic proof", "certified enclosure", "bounded search")),
    "prop2.corrected_gram": ClaimInfo("Proposition 2, corrected bound for triangulated graphs (the audit's)",
                                      "(not in the paper) ‖e‖ ≤ √(Σ δ_i² / (s_0² − κ r)) on all of Ψ ∩ {‖e‖ ≤ r} "
                                      "(every flip and mirror image) when adjacent edges close triangles.",
                                      evidence=("symbolic proof", "certified enclosure", "bounded search")),
    "prop2.self_stress": ClaimInfo("over-braced graphs (the audit's)",
                                   "(not in the paper) over-braced graphs have self-stress equilibria for every "
                                   "action set (for desired distances chosen to make them so).",
                                   evidence=("symbolic proof", "exact check")),
}


def _sizes(v: Verdict) -> dict[str, str]:
    """How large each kind of evidence was, from the verdict's details (best effort, never invented)."""
    d = v.details or {}
    out = {}
    for key, kind in (("examples", "bounded search"), ("hypothesis_examples", "bounded search"),
                      ("examples_tried", "bounded search"), ("systems_searched", "bounded search"),
                      ("evaluations", "bounded search"), ("instances_tried", "exhaustive search"),
                      ("minimal_instances_tried", "exhaustive search"), ("vertices_checked", "exact check"),
                      ("blocks_checked", "exact check"), ("exact_instances", "exact check"),
                      ("systems", "bounded search"), ("certified", "certified enclosure")):
        if isinstance(d.get(key), (int, float)) and not isinstance(d.get(key), bool):
            out.setdefault(kind, f"{key.replace('_', ' ')}: {d[key]}")
    if isinstance(d.get("exhausted_connected_graphs_per_N"), dict):
        g = d["exhausted_connected_graphs_per_N"]
        out["exhaustive search"] = "connected graphs per N: " + ", ".join(f"N={k}: {n}" for k, n in g.items())
    if isinstance(d.get("small_n_proof"), dict):
        out["exhaustive search"] = f"all {d['small_n_proof'].get('graphs_checked')} connected graphs with N <= 5"
    return out


def _script_data(v: Verdict) -> dict[str, Any]:
    ce = dict(v.counterexample or {})
    ce.pop("script", None)
    if "agents" not in ce and isinstance(ce.get("graph"), dict):
        ce["agents"] = ce["graph"].get("agents")
        ce["edges"] = ce["graph"].get("edges")
    return ce


def run_script(script: str, *, timeout: float = 120.0) -> tuple[bool, str]:
    """Run a confirmation script in a fresh interpreter; (last line == 'VIOLATED', last line)."""
    r = subprocess.run([sys.executable, "-I", "-c", script], capture_output=True, text=True, timeout=timeout,
                       check=False)
    lines = [ln for ln in r.stdout.strip().splitlines() if ln.strip()]
    last = lines[-1].strip() if lines else f"(no output; exit {r.returncode}: {r.stderr.strip()[-200:]})"
    return last == "VIOLATED", last


def build_card(v: Verdict, *, run: bool = True) -> dict[str, Any]:
    """The card of one verdict (see module doc); enriches v.counterexample in place with the script.

    Raises
    ------
    Inconclusive
        A failed claim without severity, an unrealisable formation instance, a missing script, or a
        script that does not confirm the violation.
    """
    info = INFO.get(v.id, ClaimInfo("(the audit's own claim)", v.statement))
    card: dict[str, Any] = {"id": v.id, "label": info.label, "quote": info.quote, "statement": v.statement,
                            "verdict": v.verdict, "condition": v.condition, "method": v.method,
                            "evidence": [{"kind": k, "size": _sizes(v).get(k)} for k in info.evidence],
                            "severity": None, "survives": None, "problem": info.problem}
    if v.verdict != "fails":
        return card
    if info.severity not in ("theorem", "proof-step", "slip"):
        raise Inconclusive(f"{v.id}: a failed claim without a severity")
    card["severity"], card["survives"] = info.severity, info.survives
    ce = v.counterexample
    data = _script_data(v)
    if info.problem == "formation":
        check_realisable(data, v.id)
    if v.id not in SCRIPT_IDS:
        raise Inconclusive(f"{v.id}: no confirmation script")
    script = script_for(v.id, data)
    ce.setdefault("agents", data.get("agents"))
    ce.setdefault("edges", data.get("edges"))
    ce["script"] = script
    if run:
        ok, last = run_script(script)
        if not ok:
            raise Inconclusive(f"{v.id}: the confirmation script did not confirm the violation (last line {last!r})")
        card["script_confirms"] = True
    card["counterexample"] = ce
    return card


def card_text(card: dict[str, Any]) -> str:
    """A card as plain text (``nnverify audit --explain ID``)."""
    import json
    import textwrap

    w = textwrap.TextWrapper(width=100, subsequent_indent="    ")
    out = [f"{card['id']}: {card['verdict'].upper()}" + (f"  (severity: {card['severity']})" if card["severity"] else "")]
    out += w.wrap(f"where: {card['label']}")
    out += w.wrap(f"paper: “{card['quote']}”")
    out += w.wrap(f"formalised: {card['statement']}")
    if card.get("condition"):
        out += w.wrap(f"condition: {card['condition']}")
    if card.get("survives"):
        out += w.wrap(f"does the statement survive: {card['survives']}")
    ev = "; ".join(e["kind"] + (f" ({e['size']})" if e.get("size") else "") for e in card["evidence"])
    out += w.wrap(f"evidence: {ev or 'none listed'}")
    out += w.wrap(f"method: {card['method']}")
    ce = card.get("counterexample")
    if ce:
        shown = {k: v for k, v in ce.items() if k not in ("script", "graph", "agent_actions")}
        out.append(f"counterexample ({ce.get('agents')} agents):")
        for k, v in shown.items():
            out += w.wrap(f"  {k}: {json.dumps(v, ensure_ascii=False)}")
        out.append("confirmation script (standalone; prints VIOLATED on its last line iff it confirms):")
        out.append(ce["script"])
    return "\n".join(out)
