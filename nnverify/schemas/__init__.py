"""JSON Schemas of the input files, shipped with the package (bottom floor).

``actions.json`` (action-set file) and ``system.json`` (system file) describe the structure;
the loaders add what a schema cannot say (a common dimension, the zero action, exact constants,
a connected graph). :func:`check_structure` validates a parsed document against a schema before
the loader's exact-number parsing; see docs/formats.md for the formats in words.

This package imports only :mod:`nnverify.errors` (and ``jsonschema`` when validating).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from functools import cache
from importlib import resources
from typing import Any

from nnverify.errors import InvalidInput

__all__ = ["SCHEMAS", "check_structure", "reduced", "schema", "schema_errors", "schema_text"]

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
        # (a literal longer than Python's int-string limit is checked as a float: its size is
        # judged, with a clear message, by the exact-number parser's limits)
        return int(text) if _INT.fullmatch(text) and len(text) <= 4000 else float(text)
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
    """Structural violations of ``data`` against schema ``name``, as "path: message" lines.

    The decision is made on :func:`reduced` (a small document that the schema accepts exactly
    when it accepts ``data``), so a system of thousands of agents is checked in milliseconds;
    only a document that fails is walked in full for the messages.
    """
    plain = _plain(data)
    small = reduced(plain)
    if name == "actions" and _plain_action_file(small):  # decided without importing jsonschema
        return []
    v = _validator(name)
    if v.is_valid(small):
        return []
    errs = sorted(v.iter_errors(plain), key=lambda e: (list(map(str, e.absolute_path)), e.message))
    return [f"{_path(e.absolute_path)}: {e.message}" for e in errs]


def _plain_action_file(doc: Any) -> bool:
    """True for an action-set document that the "actions" schema plainly accepts: an object
    whose "name" (if any) is a string and whose "actions" is a non-empty list of non-empty lists
    of integers, finite floats and strings of 1 to 1000 characters.  False means "ask the
    schema" (jsonschema then decides and words the message); it never means invalid."""
    if not isinstance(doc, dict) or not isinstance(doc.get("name", ""), str):
        return False
    pts = doc.get("actions")
    if not isinstance(pts, list) or not pts:
        return False
    for p in pts:
        if not isinstance(p, list) or not p:
            return False
        for c in p:
            if type(c) is int or (type(c) is float and math.isfinite(c)):
                continue
            if type(c) is str and 1 <= len(c) <= 1000:
                continue
            return False
    return True


# --- the reduction --------------------------------------------------------------------------
# The schemas constrain a coordinate only by its type and, for a string, its length; an edge
# index only by being an integer >= 0; and the long arrays (points, edges, x0, distances,
# agent_actions) only item by item, with at most "minItems: 1". Replacing each coordinate and
# index by a representative with the same verdict, and then dropping repeated items, therefore
# keeps the schema's verdict and leaves a handful of items.

def _canon_coordinate(c: Any) -> Any:
    if isinstance(c, bool) or c is None or isinstance(c, (list, dict)):
        return c
    if isinstance(c, (int, float)):
        return 0
    if isinstance(c, str):
        return "" if not c else ("s" if len(c) <= 1000 else "s" * 1001)
    return c


def _canon_index(i: Any) -> Any:
    if isinstance(i, bool) or not isinstance(i, (int, float)):
        return _canon_coordinate(i) if not isinstance(i, str) else "s"
    if isinstance(i, float) and not math.isfinite(i):
        return i
    integral = float(i).is_integer()
    sign = -1 if i < 0 else 1
    if isinstance(i, int):
        return 0 if sign > 0 else -1
    return (0.0 if sign > 0 else -1.0) if integral else 0.5 * sign


def _unique(items: list[Any]) -> list[Any]:
    seen: dict[str, Any] = {}
    for it in items:
        seen.setdefault(json.dumps(it, sort_keys=True, default=repr), it)
    return list(seen.values())


def _canon_point(p: Any) -> Any:
    return [_canon_coordinate(c) for c in p] if isinstance(p, list) else p


def _canon_points(ps: Any) -> Any:
    return _unique([_canon_point(p) for p in ps]) if isinstance(ps, list) else ps


def _canon_set(a: Any) -> Any:
    if isinstance(a, dict) and "actions" in a:
        return {**a, "actions": _canon_points(a["actions"])}
    return _canon_points(a)


def reduced(doc: Any) -> Any:
    """A small document with the same schema verdict as ``doc`` (an action-set or system file)."""
    if not isinstance(doc, dict):
        return doc
    out = dict(doc)
    if "actions" in out:
        out["actions"] = _canon_points(out["actions"])
    if isinstance(out.get("agent_actions"), list):
        out["agent_actions"] = _unique([_canon_set(a) for a in out["agent_actions"]])
    if isinstance(out.get("edges"), list):
        out["edges"] = _unique([[_canon_index(i) for i in e] if isinstance(e, list) else e for e in out["edges"]])
    if isinstance(out.get("distances"), list):
        out["distances"] = _unique([_canon_coordinate(c) for c in out["distances"]])
    if isinstance(out.get("x0"), list):
        out["x0"] = _unique([_canon_point(p) for p in out["x0"]])
    return out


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
