"""nnverify.tolerances: defaults, resolve(), override(), and every float tolerance named there."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from nnverify import tolerances
from nnverify.errors import InvalidInput

PACKAGE = Path(__file__).resolve().parents[1] / "nnverify"


@pytest.mark.parametrize("bad", [0, 0.0, -1e-12, float("nan"), float("inf"), "x", [1e-9]])
def test_resolve_rejects_what_is_not_a_positive_finite_number(bad):
    with pytest.raises(InvalidInput, match="tie_atol"):
        tolerances.resolve(bad, "tie_atol")


def test_resolve_passes_a_positive_value_and_reads_the_default_at_call_time():
    assert tolerances.resolve(1e-300, "tie_atol") == 1e-300
    assert tolerances.resolve(None, "tie_atol") == tolerances.current().tie_atol
    with tolerances.override(tie_atol=1e-7):
        assert tolerances.resolve(None, "tie_atol") == 1e-7
    assert tolerances.resolve(None, "tie_atol") == tolerances.Tolerances().tie_atol


def test_unknown_names_and_non_positive_defaults_are_refused():
    with pytest.raises(InvalidInput, match="unknown tolerance"):
        tolerances.resolve(1e-9, "no_such_tolerance")
    with pytest.raises(InvalidInput):
        tolerances.set_default(geometry_atol=0.0)
    assert tolerances.get("geometry_atol") > 0


def test_named_constants_are_positive_and_finite():
    names = [n for n in vars(tolerances) if n.isupper() and not n.startswith("_")]
    assert len(names) > 30
    for n in names:
        v = getattr(tolerances, n)
        for x in v if isinstance(v, tuple) else (v,):
            assert isinstance(x, float) and 0 < x < math.inf, n


def float_literals(src: str) -> list[tuple[int, float]]:
    """(line, value) of the float literals that look like tolerances: |v| <= 1e-3 or >= 1e6."""
    out = []
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.Constant) and type(node.value) is float:
            v = abs(node.value)
            if (0 < v <= 1e-3 or v >= 1e6) and v != math.inf:
                out.append((node.lineno, node.value))
    return out


def test_float_tolerances_are_named_in_tolerances_py():
    """Every tolerance-like literal outside tolerances.py says why it is not one (at most 10)."""
    unexplained, explained = [], []
    for f in sorted(PACKAGE.rglob("*.py")):
        if f == PACKAGE / "tolerances.py":
            continue
        lines = f.read_text(encoding="utf-8").split("\n")
        for line, v in float_literals("\n".join(lines)):
            context = lines[line - 1] + (lines[line - 2] if line > 1 else "")
            (explained if "not a tolerance" in context else unexplained).append(f"{f.name}:{line}: {v!r}")
    assert not unexplained, "name these in nnverify/tolerances.py: " + ", ".join(unexplained)
    assert len(explained) <= 10, explained


def test_the_literal_scan_can_fail():
    assert float_literals("x = 1e-9\ny = 0.5\nz = 1e8\nw = float('inf')\n") == [(1, 1e-9), (3, 1e8)]
