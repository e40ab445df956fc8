"""Tests of ``nnverify simulate`` (SPEC section 4): JSON keys, initial states, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from nnverify.cli.main import main

SPEC_KEYS = ["problem", "method", "seed", "version", "final_state", "final_error", "max_error",
             "switches", "sliding_intervals", "reached_psi", "t_reached", "t_end"]

K3 = {"name": "k3", "dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2], [0, 2]],
      "actions": [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]], "distances": [1, 1, 1]}


@pytest.fixture()
def k3(tmp_path: Path) -> Path:
    p = tmp_path / "k3.json"
    p.write_text(json.dumps(K3))
    return p


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_has_exactly_the_spec_keys(capsys, k3):
    code, out, err = _run(capsys, "simulate", str(k3), "--json", "--seed", "4")
    assert code == 0
    data = json.loads(out)
    assert list(data) == SPEC_KEYS
    assert data["seed"] == 4 and data["problem"] == "consensus" and data["method"] == "event"
    assert len(data["final_state"]) == 3 and data["reached_psi"] is True
    assert data["t_reached"] <= data["t_end"] == 100.0
    assert data["final_error"] <= data["max_error"]


def test_default_seed_and_x0_file_override(capsys, k3, tmp_path):
    _, out0, _ = _run(capsys, "simulate", str(k3), "--json")
    assert json.loads(out0)["seed"] == 0
    x0 = tmp_path / "x0.json"
    x0.write_text(json.dumps({"x0": [[0, 0], [3, 0], ["1/2", 4]]}))
    _, out1, _ = _run(capsys, "simulate", str(k3), "--json", "--x0", str(x0))
    d1 = json.loads(out1)
    assert d1["seed"] is None
    x0.write_text(json.dumps([[0, 0], [3, 0], ["1/2", 4]]))
    _, out2, _ = _run(capsys, "simulate", str(k3), "--json", "--x0", str(x0), "--exact")
    d2 = json.loads(out2)
    assert d2["t_reached"] == pytest.approx(d1["t_reached"], rel=1e-12)
    # the system file's own x0 is used when no --x0/--seed is given
    sysx = dict(K3, x0=[[0, 0], [3, 0], ["1/2", 4]])
    p = tmp_path / "withx0.json"
    p.write_text(json.dumps(sysx))
    _, out3, _ = _run(capsys, "simulate", str(p), "--json")
    assert np.allclose(json.loads(out3)["final_state"], d1["final_state"], atol=1e-12)


def test_sampled_and_formation_and_plot(capsys, k3, tmp_path):
    png = tmp_path / "traj.png"
    code, out, _ = _run(capsys, "simulate", str(k3), "--json", "--method", "sampled", "--step", "0.01",
                        "--t-end", "5", "--problem", "formation", "--plot", str(png))
    assert code == 0
    d = json.loads(out)
    assert d["method"] == "sampled" and d["problem"] == "formation" and d["t_end"] == 5.0
    assert png.stat().st_size > 1000 and png.read_bytes()[:4] == b"\x89PNG"
    code, out, _ = _run(capsys, "simulate", str(k3), "--t-end", "3")
    assert code == 0 and "switches" in out


def test_zeno_guard_exit_1(capsys, k3):
    code, out, _ = _run(capsys, "simulate", str(k3), "--json", "--max-events", "1", "--seed", "1")
    assert code == 1 and json.loads(out)["reached_psi"] is False


BAD = [
    ["simulate", "MISSING.json"],
    ["simulate", "{k3}", "--method", "sampled"],
    ["simulate", "{k3}", "--step", "0.1"],
    ["simulate", "{k3}", "--method", "sampled", "--step", "-1"],
    ["simulate", "{k3}", "--t-end", "-2"],
    ["simulate", "{k3}", "--problem", "swarm"],
    ["simulate", "{k3}", "--x0", "{bad_x0}"],
    ["simulate", "{k3}", "--x0", "{k3}", "--seed", "2"],
    ["simulate", "{nodist}", "--problem", "formation"],
    ["simulate", "{k3}", "--method", "sampled", "--step", "0.1", "--exact"],
]


@pytest.mark.parametrize("argv", BAD)
def test_bad_input_exit_2_without_traceback(capsys, k3, tmp_path, argv):
    bad = tmp_path / "bad_x0.json"
    bad.write_text(json.dumps([[0, 0], [1, "nan"]]))
    nodist = tmp_path / "nodist.json"
    nodist.write_text(json.dumps({k: v for k, v in K3.items() if k != "distances"}))
    args = [a.format(k3=k3, bad_x0=bad, nodist=nodist) for a in argv]
    code, out, err = _run(capsys, *args)
    assert code == 2
    assert "Traceback" not in err and err.startswith("nnverify: error:")
    assert out == ""


def test_console_script_subprocess(k3):
    p = subprocess.run([sys.executable, "-m", "nnverify", "simulate", str(k3), "--json"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert list(json.loads(p.stdout)) == SPEC_KEYS
