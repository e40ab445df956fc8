"""A Monte Carlo study split over jobs: parts of samples A..B-1, and their merge.

``run_montecarlo(..., samples_range=(A, B))`` runs samples A..B-1 of a K-sample study with the
seeds they have in the whole study (``SeedSequence(seed, spawn_key=(problem, k))``).
:func:`part_json` writes everything the study keeps of those samples -- every field of every
:class:`~nnverify.study.sample.SampleOutcome`, floats as exact JSON numbers (non-finite ones as
the strings ``"nan"``, ``"inf"``, ``"-inf"``) -- and :func:`merge_parts` rebuilds the whole study
from parts that cover 0..K-1 exactly once: the time grid, the statistics and the counts are
computed from all samples, so the merged result equals the unsplit one field by field (only the
wall times differ).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from nnverify.errors import InvalidInput
from nnverify.study.design import StudyDesign
from nnverify.study.result import MonteCarloResult
from nnverify.study.run import Plan, finish
from nnverify.study.sample import SampleOutcome

__all__ = ["PART_FORMAT", "merge_parts", "outcome_from_json", "outcome_to_json", "part_json"]

#: The ``format`` key of a part.
PART_FORMAT = "nnverify-montecarlo-part"

_ARRAYS = ("knots_t", "knots_x", "knots_v", "knots_err", "distances")
#: keys that must agree between the parts of one study
_SAME = ("problem", "samples", "seed", "npts", "horizon", "step", "method", "label", "design")


def _f(x: Any) -> Any:
    x = float(x)
    return x if math.isfinite(x) else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))


def _arr(a: np.ndarray | None) -> Any:
    if a is None:
        return None
    a = np.asarray(a, dtype=float)
    return {"shape": list(a.shape), "data": [_f(v) for v in a.ravel()]}


def _unarr(j: Any, where: str) -> np.ndarray | None:
    if j is None:
        return None
    try:
        return np.array([float(v) for v in j["data"]], dtype=float).reshape(j["shape"])
    except (TypeError, KeyError, ValueError) as exc:
        raise InvalidInput(f"{where}: not an encoded array ({exc})") from None


def outcome_to_json(o: SampleOutcome) -> dict[str, Any]:
    """Every field of ``o``, exactly (see the module docstring)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(o):
        v = getattr(o, f.name)
        if f.name in _ARRAYS or isinstance(v, np.ndarray):
            out[f.name] = _arr(v)
        elif f.name == "edges":
            out[f.name] = [[int(i), int(j)] for i, j in v]
        elif f.name == "deltas":
            out[f.name] = [_f(d) for d in v]
        elif isinstance(v, (float, np.floating)):
            out[f.name] = _f(v)
        elif isinstance(v, (bool, np.bool_)):
            out[f.name] = bool(v)
        elif isinstance(v, (int, np.integer)):
            out[f.name] = int(v)
        else:
            out[f.name] = v if not isinstance(v, list) else list(v)
    return out


def outcome_from_json(j: Any, where: str = "part") -> SampleOutcome:
    """The :class:`SampleOutcome` written by :func:`outcome_to_json`."""
    if not isinstance(j, dict):
        raise InvalidInput(f"{where}: a sample must be a JSON object")
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(SampleOutcome):
        if f.name not in j:
            if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING:
                continue  # a field added after the part was written: its default
            raise InvalidInput(f"{where}: sample misses {f.name!r}")
        v = j[f.name]
        try:
            if f.name in _ARRAYS or "ndarray" in str(f.type):
                kw[f.name] = _unarr(v, f"{where}: {f.name}")
            elif f.name == "edges":
                kw[f.name] = tuple((int(a), int(b)) for a, b in v)
            elif f.name == "deltas":
                kw[f.name] = [float(d) for d in v]
            elif str(f.type).startswith("float"):
                kw[f.name] = None if v is None else float(v)
            else:
                kw[f.name] = v
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"{where}: sample field {f.name!r}: {exc}") from None
    return SampleOutcome(**kw)


def part_json(r: MonteCarloResult, pl: Plan, exact: Sequence[SampleOutcome]) -> dict[str, Any]:
    """The part file of a study run on ``pl.samples_range`` (or the whole study)."""
    lo, hi = pl.samples_range if pl.samples_range is not None else (0, pl.K)
    return {
        "format": PART_FORMAT, "version": r.version, "problem": pl.problem, "samples": pl.K,
        "samples_range": [lo, hi], "seed": pl.seed, "npts": pl.npts, "horizon": _f(pl.T), "step": _f(pl.step),
        "method": pl.method, "label": pl.label, "design": r.design, "workers": pl.workers, "seconds": r.seconds,
        "outcomes": [outcome_to_json(o) for o in r.outcomes],
        "validation_outcomes": [outcome_to_json(o) for o in exact],
    }


def merge_parts(parts: Sequence[Any], *, names: Sequence[str] | None = None) -> MonteCarloResult:
    """The whole study from its parts (JSON objects of :func:`part_json`, in any order).

    Raises
    ------
    InvalidInput
        Not a part, parts of different studies, or ranges that overlap or leave a gap in 0..K-1
        (the message names the part).
    """
    names = list(names) if names is not None else [f"part {i + 1}" for i in range(len(parts))]
    if not parts:
        raise InvalidInput("merge: no parts given")
    for p, n in zip(parts, names):
        if not isinstance(p, dict) or p.get("format") != PART_FORMAT:
            raise InvalidInput(f"{n}: not a Monte Carlo part (expected \"format\": \"{PART_FORMAT}\"; "
                               "write one with --samples-range A:B --json)")
    first = parts[0]
    for p, n in zip(parts[1:], names[1:]):
        for key in _SAME:
            if p.get(key) != first.get(key):
                raise InvalidInput(f"{n}: {key} = {p.get(key)!r} differs from {names[0]}'s {first.get(key)!r}")
    K = int(first["samples"])
    spans = sorted(((int(p["samples_range"][0]), int(p["samples_range"][1]), n) for p, n in zip(parts, names)))
    end = 0
    for lo, hi, n in spans:
        if lo != end:
            what = "overlaps the previous part" if lo < end else f"leaves samples {end}..{lo - 1} missing"
            raise InvalidInput(f"{n}: range {lo}:{hi} {what}")
        end = hi
    if end != K:
        raise InvalidInput(f"merge: samples {end}..{K - 1} of {K} are in no part")
    outcomes = [outcome_from_json(o, n) for p, n in zip(parts, names) for o in p["outcomes"]]
    exact = [outcome_from_json(o, n) for p, n in zip(parts, names) for o in p.get("validation_outcomes", [])]
    if sorted(o.index for o in outcomes) != list(range(K)):
        raise InvalidInput("merge: the parts' samples are not exactly 0..K-1")
    pl = Plan(problem=first["problem"], K=K, seed=int(first["seed"]), workers=max(int(p["workers"]) for p in parts),
              npts=int(first["npts"]), T=float(first["horizon"]), step=float(first["step"]), method=first["method"],
              source=None, label=first["label"], design=StudyDesign(), tasks=[], val_tasks=[],
              design_json=first["design"])
    return finish(pl, exact, outcomes, float(sum(float(p["seconds"]) for p in parts)))
