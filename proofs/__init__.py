"""Executable proof obligations: one module per claim of the paper (see ``_framework``).

Each verdict gets a claim card (``build_card``, ``card_text``; see ``_cards``).

``all_obligations()`` collects the ``OBLIGATIONS`` of every module listed in ``MODULES``.
"""

from __future__ import annotations

import importlib

from proofs._cards import EVIDENCE_KINDS, build_card, card_text

MODULES: list[str] = [
    "lemma1",
    "lemma2",
    "lemma3",
    "prop1",
    "prop1_steps",
    "prop2",
    "prop2_steps",
    "prop2_lemma3",
    "prop2_corrected",
    "prop2_stress",
    "sampled",  # sampled-data (zero-order-hold) bounds, docs/sampled_data.md
]  # bounds-B appends its "prop2..." modules here


__all__ = ["EVIDENCE_KINDS", "MODULES", "all_obligations", "build_card", "card_text"]


def all_obligations():
    out = []
    for name in MODULES:
        mod = importlib.import_module(f"proofs.{name}")
        out.extend(mod.OBLIGATIONS)
    return out
