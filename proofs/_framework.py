"""The proof-obligation framework shared by every module of :mod:`proofs`.

A module states one claim of the paper (or one step of a proof) as the paper writes it,
formalises it as a predicate and *decides* it by computation. It exposes ``OBLIGATIONS``, a list
of :class:`Obligation`. ``Obligation.decide`` receives a :class:`Context` and returns a
:class:`Verdict`; nothing here lets a verdict be written in by hand: ``Verdict.fails`` requires a
counterexample that the module's exact ``recheck`` accepted, ``Verdict.holds_under`` a
condition whose own proof was decided.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

VerdictKind = Literal["holds", "fails", "holds-under"]


@dataclass(frozen=True)
class Context:
    """What a decision procedure may use: a seed and the quick flag. There is deliberately no
    time budget: every search is bounded by counts, so a verdict depends on the seed only."""

    seed: int = 0
    quick: bool = False

    def rng(self, salt: int = 0) -> np.random.Generator:
        return np.random.default_rng([self.seed, salt])


class Inconclusive(Exception):
    """A decision procedure could not decide its claim (e.g. a symbolic step did not verify).

    The audit records it as an error of that obligation (exit code 1); it is never turned into
    a verdict.
    """


@dataclass(frozen=True)
class Verdict:
    """Outcome of one obligation (SPEC ``audit`` claim object, plus ``details``)."""

    id: str
    statement: str
    verdict: VerdictKind
    method: str
    condition: str | None = None
    counterexample: dict[str, Any] | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in ("holds", "fails", "holds-under"):
            raise Inconclusive(f"{self.id}: {self.verdict!r} is not a verdict")
        if self.verdict == "fails" and not (isinstance(self.counterexample, dict) and self.counterexample):
            raise Inconclusive(f"{self.id}: 'fails' needs a concrete, exactly re-checked counterexample")
        if self.verdict == "holds-under" and not self.condition:
            raise Inconclusive(f"{self.id}: 'holds-under' needs the condition it holds under")

    def as_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "statement": self.statement,
            "verdict": self.verdict,
            "condition": self.condition,
            "counterexample": self.counterexample,
            "method": self.method,
            "details": self.details,
        }


@dataclass(frozen=True)
class Obligation:
    """One claim: its SPEC id, the paper's statement, and the procedure that decides it."""

    id: str
    statement: str
    decide: Callable[[Context], Verdict]
    paper_result: bool = False  # True for lemma1..prop2 (the paper's numbered results)
