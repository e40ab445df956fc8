"""A study split with samples_range and merged equals the unsplit study field by field."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from nnverify.errors import InvalidInput
from nnverify.study.montecarlo import run_part, run_studies
from nnverify.study.parts import merge_parts, outcome_from_json, outcome_to_json

#: wall times (and the worker count, which results do not depend on) differ between runs
TIMINGS = {"sim_seconds", "bound_seconds"}


def same_value(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return a is not None and b is not None and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def assert_same_outcomes(xs, ys) -> None:
    assert len(xs) == len(ys)
    for a, b in zip(xs, ys):
        for f in dataclasses.fields(a):
            if f.name not in TIMINGS:
                assert same_value(getattr(a, f.name), getattr(b, f.name)), (a.index, f.name)


def assert_same_study(r, s) -> None:
    assert_same_outcomes(r.outcomes, s.outcomes)
    assert np.array_equal(r.times, s.times) and np.array_equal(r.curves, s.curves)
    assert r.counts == s.counts
    ja, jb = r.as_json(per_sample=False), s.as_json(per_sample=False)
    for k in ("seconds", "workers"):
        ja.pop(k), jb.pop(k)
    if ja.get("validation"):
        for row in ja["validation"]["samples"] + jb["validation"]["samples"]:
            row.pop("event_seconds")
    assert ja == jb


@pytest.mark.parametrize("problem,K,cuts", [("consensus", 7, [(0, 3), (3, 4), (4, 7)]),
                                            ("formation", 5, [(2, 5), (0, 2)])])
def test_merged_parts_equal_unsplit(problem, K, cuts) -> None:
    kw = dict(samples=K, seed=3, workers=1, grid_points=31, bounds=problem == "consensus")
    whole = run_studies([problem], **kw)[problem]
    # through JSON text, as parts travel between jobs
    parts = [json.loads(json.dumps(run_part(problem, samples_range=c, **kw)[1])) for c in cuts]
    assert_same_study(merge_parts(parts), whole)


def test_part_keeps_seeds_of_whole_study() -> None:
    whole = run_studies(["consensus"], samples=5, seed=1, workers=1, bounds=False)["consensus"]
    res, _ = run_part("consensus", samples_range=(2, 4), samples=5, seed=1, workers=1, bounds=False)
    assert [o.index for o in res.outcomes] == [2, 3] and res.samples == 2 and res.samples_range == (2, 4)
    assert_same_outcomes(res.outcomes, whole.outcomes[2:4])


def test_outcome_json_round_trip_is_exact() -> None:
    r = run_studies(["consensus"], samples=2, seed=0, workers=1)["consensus"]
    for o in r.outcomes:
        o.notes.append("x")
        o.worst_upper = math.inf
        back = outcome_from_json(json.loads(json.dumps(outcome_to_json(o))))
        assert_same_outcomes([back], [o])
        assert back.worst_upper == math.inf


def test_merge_rejects_gaps_overlaps_and_mixed_studies() -> None:
    kw = dict(samples=4, seed=0, workers=1, bounds=False)
    a = run_part("consensus", samples_range=(0, 2), **kw)[1]
    b = run_part("consensus", samples_range=(1, 4), **kw)[1]
    c = run_part("consensus", samples_range=(3, 4), **kw)[1]
    other = run_part("consensus", samples_range=(2, 4), **dict(kw, seed=1))[1]
    with pytest.raises(InvalidInput, match="overlaps"):
        merge_parts([a, b])
    with pytest.raises(InvalidInput, match="missing"):
        merge_parts([a, c])
    with pytest.raises(InvalidInput, match="seed"):
        merge_parts([a, other])
    with pytest.raises(InvalidInput, match="not a Monte Carlo part"):
        merge_parts([{"format": "x"}])
    with pytest.raises(InvalidInput, match="samples_range"):
        run_part("consensus", samples_range=(3, 9), **kw)
