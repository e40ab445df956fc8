"""The ``nnverify report`` command: exit codes, JSON, bad input (SPEC section 4)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest

HAVE_SIM = importlib.util.find_spec("nnverify.loop.simulation") is not None


@pytest.mark.parametrize(
    "argv",
    [
        ["report", "--samples", "0"],
        ["report", "--samples", "x"],
        ["report", "--seed", "-2"],
        ["report", "--workers", "0"],
        ["report", "--grid-points", "1", "--no-audit", "--samples", "1"],
        ["report", "--system", "/nonexistent/system.json"],
        ["report", "--bogus-option"],
        ["report", "--no-bounds"],
    ],
)
def test_bad_input_exits_2_with_one_paragraph(argv, capsys, tmp_path):
    from nnverify.cli.main import main

    if "--grid-points" in argv:
        argv = argv + ["--out", str(tmp_path / "r")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("nnverify: error:") and "Traceback" not in err


def test_out_path_that_is_a_file_exits_2(tmp_path, capsys):
    from nnverify.cli.main import main

    f = tmp_path / "file.txt"
    f.write_text("x")
    assert main(["report", "--out", str(f), "--samples", "1", "--no-audit"]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_bad_system_file_exits_2_without_traceback(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text('{"dimension": 2, "agents": 3, "edges": [[0, 1], [1, 1]], "actions": [[0, 0], [1, 0]]}')
    out = subprocess.run([sys.executable, "-m", "nnverify", "report", "--system", str(f), "--no-audit"],
                         capture_output=True, text=True)
    assert out.returncode == 2
    assert "bad.json" in out.stderr and "Traceback" not in out.stderr
    assert out.stdout == ""


@pytest.mark.skipif(not HAVE_SIM, reason="nnverify.loop.simulation not available yet")
@pytest.mark.slow
def test_system_report_via_cli(tmp_path):
    import pypdf

    f = tmp_path / "k3.json"
    f.write_text(json.dumps({"name": "k3", "dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2], [0, 2]],
                             "actions": [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]],
                             "x0": [[0, 0], [3, 1], [1, 4]]}))
    out = subprocess.run([sys.executable, "-m", "nnverify", "report", "--system", str(f), "--samples", "3",
                          "--seed", "4", "--out", str(tmp_path / "rep"), "--no-audit", "--json"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode in (0, 1), out.stderr
    js = json.loads(out.stdout)
    assert js["seed"] == 4 and js["samples"] == 3 and js["version"]
    assert set(js["counts"]) == {"consensus"}  # no distances: consensus only
    assert js["holds"] == (out.returncode == 0)
    reader = pypdf.PdfReader(tmp_path / "rep" / "report.pdf")
    assert len(reader.pages) == js["pages"]
    text = "".join(p.extract_text() for p in reader.pages)
    assert "k3" in text and "Bounds" in text
    assert sum(len(p.images) for p in reader.pages) == len(js["figures"]) >= 3
    # the design section: the cross set (p = 4 in 2-D) is the square, which is proven optimal
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "How to improve this design" in md and "How to improve this design" in text
    assert "optimal" in md and (tmp_path / "rep" / "fig_design_pareto.png").is_file()
    assert any(f.endswith("fig_design_pareto.png") for f in js["figures"])


@pytest.mark.skipif(not HAVE_SIM, reason="nnverify.loop.simulation not available yet")
def test_montecarlo_cli_json(capsys):
    from nnverify.cli.main import main

    code = main(["montecarlo", "--problem", "consensus", "--samples", "3", "--seed", "2", "--workers", "1",
                 "--json", "--no-progress"])
    js = json.loads(capsys.readouterr().out)
    assert code == (0 if js["holds"] else 1)
    assert js["seed"] == 2 and js["samples"] == 3 and js["version"]
    st = js["studies"]["consensus"]
    assert len(st["per_sample"]) == 3 and st["statistics"]["samples"] == 3
    assert st["counts"]["samples"] == 3


@pytest.mark.skipif(not HAVE_SIM, reason="nnverify.loop.simulation not available yet")
def test_montecarlo_exits_1_when_a1_fails(tmp_path, capsys):
    from nnverify.cli.main import main

    f = tmp_path / "noa1.json"
    f.write_text(json.dumps({"dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2]],
                             "actions": [[0, 0], [1, 0], [0, 1]], "x0": [[0, 0], [1, 1], [2, 0]]}))
    assert main(["montecarlo", "--system", str(f), "--samples", "2", "--workers", "1", "--json"]) == 1
    js = json.loads(capsys.readouterr().out)
    assert js["holds"] is False and js["studies"]["consensus"]["counts"]["bounds_failed"] == 2


def test_reproduce_command_comes_from_the_arguments_not_sys_argv(monkeypatch):
    import argparse
    import shlex

    from nnverify.cli.report import add_parser, reproduce_command

    monkeypatch.setattr(sys, "argv", ["pytest", "report", "--samples", "999"])
    parser = argparse.ArgumentParser()
    add_parser(parser)
    args = parser.parse_args(["--samples", "7", "--seed", "3", "--system", "my sys.json", "--no-audit"])
    words = shlex.split(reproduce_command(args))
    assert words[:2] == ["nnverify", "report"]
    assert words[words.index("--samples") + 1] == "7" and words[words.index("--seed") + 1] == "3"
    assert words[words.index("--system") + 1] == "my sys.json" and "--no-audit" in words
    assert "999" not in words
    # the command parses back to the same study
    again = parser.parse_args(words[2:])
    assert (again.samples, again.seed, again.system, again.no_audit, again.grid_points) == (7, 3, "my sys.json", True, 241)
