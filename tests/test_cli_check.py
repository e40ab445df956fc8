"""Tests of ``nnverify check`` (SPEC section 4): keys, values, exit codes, bad input, no tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from _bad_action_files import BAD_FILES

from nnverify import __version__, load_action_set
from nnverify.cli.main import main

REPO = Path(__file__).resolve().parents[1]
EX = REPO / "examples"
SPEC_KEYS = ["dimension", "size", "a1", "a1_margin", "spanning_subset", "separating_direction", "delta",
             "delta_exact", "argmax_vertex", "cell_vertices"]


def run_json(capsys, path, *extra):
    code = main(["check", str(path), "--json", *extra])
    out, err = capsys.readouterr()
    return code, json.loads(out), err


def test_triangle_json(capsys):
    code, d, _ = run_json(capsys, EX / "triangle.json")
    assert code == 0
    assert set(SPEC_KEYS) <= set(d) and d["version"] == __version__
    assert (d["dimension"], d["size"], d["a1"]) == (2, 4, True)
    assert d["a1_margin"] == pytest.approx(0.5)
    assert d["delta"] == pytest.approx(1.0) and sp.sympify(d["delta_exact"]) == 1
    assert sorted(d["spanning_subset"]) == [1, 2, 3]
    assert d["separating_direction"] is None
    assert np.linalg.norm(d["argmax_vertex"]) == pytest.approx(d["delta"])
    V = np.array(d["cell_vertices"])
    assert V.shape == (3, 2)
    # counter-clockwise: positive signed area
    area = 0.5 * np.sum(V[:, 0] * np.roll(V[:, 1], -1) - np.roll(V[:, 0], -1) * V[:, 1])
    assert area > 0


def test_cross3_closed_forms(capsys):
    code, d, _ = run_json(capsys, EX / "cross3.json")
    assert code == 0
    assert sp.simplify(sp.sympify(d["delta_exact"]) - sp.sqrt(3) / 2) == 0
    assert d["a1_margin"] == pytest.approx(1 / np.sqrt(3))
    assert len(d["cell_vertices"]) == 8 and len(d["spanning_subset"]) == 6


def test_failing_set(capsys):
    code, d, _ = run_json(capsys, EX / "halfplane_fails.json")
    assert code == 1
    assert d["a1"] is False and d["a1_margin"] == 0
    for k in ("spanning_subset", "delta", "delta_exact", "argmax_vertex", "cell_vertices"):
        assert d[k] is None
    c = np.array(d["separating_direction"])
    assert np.linalg.norm(c) == pytest.approx(1.0)
    U = load_action_set(EX / "halfplane_fails.json")
    assert np.all(U.points @ c <= 1e-15)


def test_near_boundary_and_duplicates(capsys):
    code, d, _ = run_json(capsys, EX / "near_boundary.json")
    assert code == 0 and 0 < d["a1_margin"] < 1e-12 and d["delta"] > 1e11
    code, d, _ = run_json(capsys, EX / "hexagon.json")
    assert code == 0 and d["size"] == 7
    assert sp.simplify(sp.sympify(d["delta_exact"]) - 1 / sp.sqrt(3)) == 0
    assert all(0 <= i < 8 for i in d["spanning_subset"])


def test_human_summary(capsys):
    assert main(["check", str(EX / "triangle.json")]) == 0
    out = capsys.readouterr().out
    assert "HOLDS" in out and "delta" in out and "1/2" in out
    assert main(["check", str(EX / "halfplane_fails.json")]) == 1
    out = capsys.readouterr().out
    assert "FAILS" in out and "<c, u> <= 0" in out


def test_solver_option(capsys):
    for s in ("highs", "cvxpy"):
        code, d, _ = run_json(capsys, EX / "triangle.json", "--solver", s)
        assert code == 0 and d["a1"]


def test_peer_cases_cli(capsys, peer_cases):
    code, d, _ = run_json(capsys, peer_cases / "cdd_fail_ex1.json")
    assert code == 1 and not d["a1"]
    code, d, _ = run_json(capsys, peer_cases / "cdd_cube3.json")
    assert code == 0 and sp.sympify(d["delta_exact"]) == sp.sqrt(3) and d["a1_margin"] == pytest.approx(2 / np.sqrt(3))


def _write(tmp_path, name, content):
    p = tmp_path / f"{name}.json"
    if content is not None:
        p.write_bytes(content)
    return p


@pytest.mark.parametrize("name,content,needle", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_files_in_process(tmp_path, capsys, name, content, needle):
    p = _write(tmp_path, name, content)
    for extra in ([], ["--json"]):
        code = main(["check", str(p), *extra])
        out, err = capsys.readouterr()
        assert code == 2 and out == ""
        assert str(p) in " ".join(err.split()) and needle in " ".join(err.split())
        assert "Traceback" not in err and err.count("\n\n") == 0


def _cli(*args):
    exe = Path(sys.executable).with_name("nnverify")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "nnverify"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=120)


# the bad-input kinds named in issue 2, point 2, through the real console script
SUBPROCESS_CASES = ["nan-literal", "ragged", "no-zero", "empty-set", "unparsable-string", "boolean",
                    "actions-not-a-list", "missing-file", "not-json", "not-utf8"]


@pytest.mark.slow
def test_bad_files_subprocess(tmp_path):
    table = {b[0]: b for b in BAD_FILES}
    paths = [(_write(tmp_path, n, table[n][1]), table[n][2]) for n in SUBPROCESS_CASES]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda pn: _cli("check", str(pn[0]), "--json"), paths))
    for (p, needle), r in zip(paths, results):
        assert r.returncode == 2, (p, r.stderr)
        assert r.stdout == ""
        err = " ".join(r.stderr.split())
        assert str(p) in err and needle in err
        assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_usage_errors_and_success_subprocess():
    with ThreadPoolExecutor(max_workers=2) as pool:
        a, b, c, d = pool.map(lambda args: _cli(*args), [
            ("check",), ("check", str(EX / "triangle.json"), "--bogus"),
            ("check", str(EX / "triangle.json"), "--json"), ("check", str(EX / "halfplane_fails.json")),
        ])
    for r in (a, b):
        assert r.returncode == 2 and "Traceback" not in r.stderr and r.stdout == ""
    assert c.returncode == 0 and json.loads(c.stdout)["a1"] is True
    assert d.returncode == 1 and "FAILS" in d.stdout
