"""Helpers shared by the sub-commands: JSON output, exit codes, number formatting."""

from __future__ import annotations

import json
import sys
from typing import Any
from nnverify.numbers.jsonable import jsonable

EXIT_OK = 0
EXIT_FAILS = 1
EXIT_BAD_INPUT = 2


def emit_json(payload: dict[str, Any]) -> None:
    """Write one JSON object on stdout and nothing else."""
    sys.stdout.write(json.dumps(jsonable(payload), indent=2, sort_keys=False))
    sys.stdout.write("\n")


def fmt(x: float | None, digits: int = 6) -> str:
    """Human-readable float, 'n/a' for None."""
    if x is None:
        return "n/a"
    return f"{x:.{digits}g}"
