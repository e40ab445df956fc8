"""JSON Schemas of the input files, shipped with the package (bottom floor).

``actions.json`` (action-set file) and ``system.json`` (system file) describe the structure;
the loaders add what a schema cannot say (a common dimension, the zero action, exact constants,
a connected graph). :func:`check_structure` validates a parsed document against a schema before
the loader's exact-number parsing; see docs/formats.md for the formats in words.

This package imports only :mod:`nnverify.errors` (and ``jsonschema`` when validating).
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from functools import cache
from importlib import resources
from typing import Any

from nnverify.errors import InvalidInput

__all__ = ["SCHEMAS", "check_structure", "schema", "schema_errors", "schema_text"]

#: The shipped schemas: name -> file in this package.
SCHEMAS = {"actions": "actions.json", "system": "system.json"}

_INT = re.compile(r"-?[0-9]+")


def schema_text(name: str) -> str:
    """The JSON text of schema ``name`` ("actions" or "system"), as shipped."""
    if name not in SCHEMAS:
        raise InvalidInput(f"unknown schema {name!r}; choose one of {', '.join(SCHEMAS)}")
    return resources.files(__name__).joinpath(SCHEMAS[name]).read_text(encoding="utf-8")


@cache
def schema(name: str) -> dict[str, Any]:
    """Schema ``name`` as a dict (cached; do not modify it)."""
    return json.loads(schema_text(name))


@cache
def _validator(name: str) -> Any:
    import jsonschema

    cls = jsonschema.validators.validator_for(schema(name))
    return cls(schema(name))


def _plain(obj: Any) -> Any:
    # the loaders keep a JSON number as its literal text (a str subclass, for exactness); the
    # schema sees it as the number it spells
    if isinstance(obj, str) and type(obj) is not str:
        text = str(obj)
        return int(text) if _INT.fullmatch(text) else float(text)
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_plain(v) for v in obj]
    return obj


def _path(parts: Any) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "the top level"


def schema_errors(data: Any, name: str) -> list[str]:
    """Structural violations of ``data`` against schema ``name``, as "path: message" lines."""
    v = _validator(name)
    errs = sorted(v.iter_errors(_plain(data)), key=lambda e: (list(map(str, e.absolute_path)), e.message))
    return [f"{_path(e.absolute_path)}: {e.message}" for e in errs]


def check_structure(data: Any, name: str, *, where: str, explain: Callable[[], object] | None = None) -> None:
    """Validate a parsed document against schema ``name`` before its exact parsing.

    When the document violates the schema, ``explain()`` (the loader's own parser) is called
    first: its message names the entry in the terms of the format (``"edges[2] = [1, 1] is a
    self-loop"``). If it raises nothing, the schema's first violation is the message.

    Raises
    ------
    InvalidInput
        The message names ``where`` (the file) and the entry.
    """
    errors = schema_errors(data, name)
    if not errors:
        return
    if explain is not None:
        explain()
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    raise InvalidInput(f"{where}: {errors[0]}{more} (see 'nnverify schema {name}')")
