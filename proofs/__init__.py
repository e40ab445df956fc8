"""Executable proof obligations: one module per claim of the paper (see ``_framework``).

``all_obligations()`` collects the ``OBLIGATIONS`` of every module listed in ``MODULES``.
"""

from __future__ import annotations

import importlib

MODULES: list[str] = []  # filled in as obligation modules land, e.g. "lemma1", "prop1"


def all_obligations():
    out = []
    for name in MODULES:
        mod = importlib.import_module(f"proofs.{name}")
        out.extend(mod.OBLIGATIONS)
    return out
