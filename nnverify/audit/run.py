"""Decide every claim of the paper by computation (SPEC ``audit``).

:func:`run_audit` runs every proof obligation listed in :data:`proofs.MODULES` (one module per
claim: Lemma 1-3, Propositions 1-2 and the proof steps they rely on) and collects their
verdicts: "holds", "fails" (with a counterexample re-checked exactly) or "holds-under" (with a
proven condition). Nothing here writes a verdict; each comes from its obligation's decision
procedure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import warnings

from nnverify import __version__
from nnverify.errors import InvalidInput
from proofs import all_obligations
from proofs._framework import Context

__all__ = ["AuditResult", "run_audit"]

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
    """

    claims: list
    seed: int
    quick: bool
    seconds: dict = field(default_factory=dict)
    errors: dict = field(default_factory=dict)
    paper_ids: frozenset = frozenset()

    @property
    def paper_claims_fail(self) -> list[str]:
        """Ids of the paper's numbered results that fail as the paper states them."""
        return [v.id for v in self.claims if v.id in self.paper_ids and v.verdict == "fails"]

    def as_json(self) -> dict[str, Any]:
        """SPEC ``audit`` object: {"claims": [...], "seed": S, "version": V} plus extras."""

        claims = []
        for v in self.claims:
            d = v.as_json()
            d["paper_result"] = v.id in self.paper_ids
            d["seconds"] = self.seconds.get(v.id)
            claims.append(d)
        return {"claims": claims, "seed": self.seed, "version": __version__, "quick": self.quick,
                "errors": dict(self.errors), "total_seconds": sum(self.seconds.values())}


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
    ctx = Context(seed=seed, quick=bool(quick), budget_seconds=20.0 if quick else 60.0)
    claims, seconds, errors, paper = [], {}, {}, set()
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
        except Exception as exc:  # an obligation that cannot decide is reported, never given a verdict
            errors[ob.id] = f"{type(exc).__name__}: {exc}"
            seconds[ob.id] = time.perf_counter() - t0
            continue
        seconds[ob.id] = time.perf_counter() - t0
        claims.append(v)
    return AuditResult(claims=claims, seed=seed, quick=bool(quick), seconds=seconds, errors=errors,
                       paper_ids=frozenset(paper))
