"""Decide every claim of the paper by computation (SPEC ``audit``).

:func:`run_audit` runs every proof obligation listed in :data:`proofs.MODULES` (one module per
claim: Lemma 1-3, Propositions 1-2 and the proof steps they rely on) and collects their
verdicts: "holds", "fails" (with a counterexample re-checked exactly) or "holds-under" (with a
proven condition). Nothing here writes a verdict; each comes from its obligation's decision
procedure.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Any

from nnverify import __version__
from nnverify.errors import InvalidInput
from proofs import EVIDENCE_KINDS, all_obligations, build_card, card_text
from proofs._framework import Context

__all__ = ["EVIDENCE_KINDS", "AuditResult", "run_audit"]

PAPER_IDS = ("lemma1", "lemma2", "lemma3", "prop1", "prop2")


@dataclass(frozen=True)
class AuditResult:
    """Verdicts of every obligation.

    Attributes
    ----------
    claims : list of proofs._framework.Verdict
    seed : int
    quick : bool
    seconds : dict[str, float]
        Wall time per obligation id.
    errors : dict[str, str]
        Obligations whose decision procedure raised (no verdict could be computed).
    paper_ids : set of str
        Ids of the paper's numbered results (``paper_result=True``).
    cards : dict[str, dict]
        The claim card of every decided obligation (:func:`proofs.build_card`): the paper's
        sentence and label, severity of a failure, evidence kinds, the counterexample with its
        confirmation script (run by the audit: it printed VIOLATED).
    """

    claims: list
    seed: int
    quick: bool
    seconds: dict = field(default_factory=dict)
    errors: dict = field(default_factory=dict)
    paper_ids: frozenset = frozenset()
    cards: dict = field(default_factory=dict)

    @property
    def paper_claims_fail(self) -> list[str]:
        """Ids of the paper's numbered results whose verdict is "fails" (as formalised)."""
        return [v.id for v in self.claims if v.id in self.paper_ids and v.verdict == "fails"]

    @property
    def failed(self) -> list[str]:
        """Ids of every claim that fails as formalised (numbered results and proof steps)."""
        return [v.id for v in self.claims if v.verdict == "fails"]

    def severity(self, claim_id: str) -> str | None:
        """"theorem", "proof-step" or "slip" for a failed claim, else None."""
        return (self.cards.get(claim_id) or {}).get("severity")

    @property
    def false_theorems(self) -> list[str]:
        """Ids of the claims whose stated result is false (severity "theorem")."""
        return [i for i in self.failed if self.severity(i) == "theorem"]

    def explain(self, claim_id: str) -> str:
        """The card of ``claim_id`` as text; InvalidInput if it was not decided in this run."""
        if claim_id not in self.cards:
            known = ", ".join(sorted(self.cards)) or "none"
            raise InvalidInput(f"--explain: no decided claim {claim_id!r} (decided: {known})")
        return card_text(self.cards[claim_id])

    def as_json(self) -> dict[str, Any]:
        """SPEC ``audit`` object: {"claims": [...], "seed": S, "version": V} plus extras."""

        claims = []
        for v in self.claims:
            d = v.as_json()
            d["paper_result"] = v.id in self.paper_ids
            d["seconds"] = self.seconds.get(v.id)
            card = self.cards.get(v.id) or {}
            d["severity"] = card.get("severity")
            d["card"] = {k: c for k, c in card.items() if k != "counterexample"}
            claims.append(d)
        return {"claims": claims, "seed": self.seed, "version": __version__, "quick": self.quick,
                "errors": dict(self.errors), "total_seconds": sum(self.seconds.values()),
                "false_theorems": self.false_theorems}


def run_audit(seed: int = 0, quick: bool = False, *, only: list[str] | None = None) -> AuditResult:
    """Run every proof obligation and collect the verdicts.

    Parameters
    ----------
    seed : int
        Seed of every randomised search (Hypothesis and optimisation starts).
    quick : bool
        Shorter searches (the report calls this; a few seconds per claim).
    only : list of str, optional
        Restrict to obligations whose id is in this list (or starts with one of them + ".").

    Returns
    -------
    AuditResult

    Raises
    ------
    InvalidInput
        If ``seed`` is not a non-negative int.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidInput(f"seed must be a non-negative integer, got {seed!r}")
    ctx = Context(seed=seed, quick=bool(quick))
    claims, seconds, errors, paper, cards = [], {}, {}, set(), {}
    for ob in all_obligations():
        if only and not any(ob.id == o or ob.id.startswith(o + ".") for o in only):
            continue
        if ob.paper_result:
            paper.add(ob.id)
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                v = ob.decide(ctx)
            cards[v.id] = build_card(v)  # realisability, severity and the script are checked here
        except Exception as exc:  # an obligation that cannot decide is reported, never given a verdict
            errors[ob.id] = f"{type(exc).__name__}: {exc}"
            seconds[ob.id] = time.perf_counter() - t0
            continue
        seconds[ob.id] = time.perf_counter() - t0
        claims.append(v)
    return AuditResult(claims=claims, seed=seed, quick=bool(quick), seconds=seconds, errors=errors,
                       paper_ids=frozenset(paper), cards=cards)
