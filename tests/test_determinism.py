"""Determinism contract: every number of ``bound --json`` and of a Monte Carlo study is a function of
the input and the seed only, whatever the number of BLAS threads (timings excluded)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"

_STUDY = """
import json, sys, nnverify
out = {}
for problem in ("consensus", "formation"):
    r = nnverify.run_montecarlo(problem, samples=3, seed=7, workers=int(sys.argv[1]), t_end=30.0)
    out[problem] = r.as_json()
print(json.dumps(out, sort_keys=True, default=str))
"""


def _strip(obj):
    """Drop every timing (``timings``, ``*seconds*``) and the worker count, recursively."""
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if k not in ("timings", "workers") and "seconds" not in k}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _run(args: list[str], threads: int) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads),
               PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, cwd=REPO, timeout=600, check=False)
    assert p.returncode in (0, 1), p.stderr
    return _strip(json.loads(p.stdout))


def _diff(a, b, path=""):
    """Field-by-field differences (paths) between two JSON values."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}/{k}: only on one side" for k in set(a) ^ set(b)]
        for k in set(a) & set(b):
            out += _diff(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: lengths {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _diff(x, y, f"{path}/{i}")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def test_diff_finds_differences():
    assert _diff({"a": [1, {"b": 2}]}, {"a": [1, {"b": 3}]}) == ["/a/1/b: 2 != 3"]
    assert _strip({"timings": {"x": 1}, "n": {"bound_seconds": 2, "v": 1}}) == {"n": {"v": 1}}


@pytest.mark.slow
@pytest.mark.parametrize("name,problem", [("paper7_system", "consensus"), ("cycle4_system", "consensus"),
                                          ("paper4_formation", "formation"), ("triangle_formation", "formation")])
def test_bound_json_identical_across_blas_threads(name, problem):
    args = ["-m", "nnverify", "bound", str(EXAMPLES / f"{name}.json"), "--json", "--problem", problem,
            "--period", "0.02"]
    one, two = _run(args, 1), _run(args, 2)
    assert _diff(one, two) == []
    assert one["sampled_data"]["upper"] is not None


@pytest.mark.slow
def test_small_study_identical_across_blas_threads_and_workers():
    one, two = _run(["-c", _STUDY, "1"], 1), _run(["-c", _STUDY, "2"], 2)
    assert _diff(one, two) == []
    assert one["consensus"]["samples"] == 3
