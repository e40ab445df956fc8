"""The exit-code contract of the command line (SPEC section 4): 0-4, never a traceback."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest

import nnverify.cli.check as check_cmd
import nnverify.cli.simulate as simulate_cmd
from nnverify.cli.main import exit_code_for, main
from nnverify.errors import CertificateRejected, InvalidInput, NotCertified, SolverFailure, Undecided

K3 = {"name": "k3", "dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2], [0, 2]],
      "actions": [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]}
TRI = {"name": "tri", "actions": [[0, 0], [1, 0], [0, 1], [-1, -1]]}


def _file(tmp_path: Path, name: str, obj: object) -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(obj) if not isinstance(obj, str) else obj)
    return p


def _boom(exc: BaseException):
    def f(*a, **k):
        raise exc

    return f


def test_exit_code_table():
    assert exit_code_for(InvalidInput("x")) == 2
    assert exit_code_for(SolverFailure("x")) == 3
    assert exit_code_for(NotCertified("x")) == 3
    assert exit_code_for(Undecided("sign of sin(1) - x not decided", enclosures=[])) == 3
    assert exit_code_for(CertificateRejected("a checker refused our own certificate")) == 4
    assert exit_code_for(OSError(errno.ENOSPC, "No space left on device", "f")) == 2
    assert exit_code_for(PermissionError(errno.EACCES, "Permission denied", "f")) == 2
    assert exit_code_for(ZeroDivisionError()) == 4
    assert exit_code_for(KeyError("k")) == 4


def test_internal_error_is_exit_4_one_paragraph_traceback_only_with_v(tmp_path, capsys, monkeypatch):
    f = _file(tmp_path, "tri.json", TRI)
    monkeypatch.setattr(check_cmd, "analyse", _boom(ZeroDivisionError("division by zero")))
    assert main(["check", str(f)]) == 4
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err and "internal error" in err and "report" in err
    assert "-v" in err and err.strip().count("\n\n") == 0
    for argv in (["-v", "check", str(f)], ["check", str(f), "-v"], ["check", "--verbose", str(f)]):
        assert main(argv) == 4
        _, err = capsys.readouterr()
        assert "Traceback" in err and "ZeroDivisionError" in err


@pytest.mark.parametrize("exc", [SolverFailure("HiGHS returned status INFEASIBLE", status="INFEASIBLE"),
                                 NotCertified("no certificate could be built for this set")])
def test_undecided_is_exit_3_with_the_reason_in_json(tmp_path, capsys, monkeypatch, exc):
    f = _file(tmp_path, "tri.json", TRI)
    monkeypatch.setattr(check_cmd, "analyse", _boom(exc))
    assert main(["check", str(f), "--json"]) == 3
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert d["undecided"] is True and d["reason"] == str(exc) and d["error"] == type(exc).__name__
    assert "enclosure" in d and d["version"] and "Traceback" not in err
    assert main(["check", str(f)]) == 3
    out, err = capsys.readouterr()
    assert out == "" and str(exc) in " ".join(err.split())


def test_lone_surrogate_name_prints(tmp_path, capsys):
    f = _file(tmp_path, "s.json", '{"name": "\\ud800", "actions": [[0,0],[1,0],[0,1],[-1,-1]]}')
    assert main(["check", str(f)]) == 0
    out, err = capsys.readouterr()
    assert "\\ud800" in out and err == ""


def test_plot_format_checked_before_any_work(tmp_path, capsys, monkeypatch):
    f = _file(tmp_path, "k3.json", K3)
    monkeypatch.setattr(simulate_cmd, "simulate", _boom(AssertionError("simulated although the plot is bad")))
    monkeypatch.setattr(simulate_cmd, "load_system", _boom(AssertionError("loaded although the plot is bad")))
    assert main(["simulate", str(f), "--plot", str(tmp_path / "x.txt")]) == 2
    _, err = capsys.readouterr()
    assert "x.txt" in err and ".png" in err and not (tmp_path / "x.txt").exists()
    assert main(["simulate", str(f), "--plot", str(tmp_path / "missing" / "x.png")]) == 2


def test_plot_refuses_a_symlink(tmp_path, capsys):
    f = _file(tmp_path, "k3.json", K3)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    link = tmp_path / "p.png"
    link.symlink_to(victim)
    assert main(["simulate", str(f), "--plot", str(link)]) == 2
    assert victim.read_text() == "keep me" and "symbolic link" in capsys.readouterr().err


def test_plot_written_atomically_and_enospc_is_exit_2(tmp_path, capsys, monkeypatch):
    f = _file(tmp_path, "k3.json", K3)
    target = tmp_path / "p.png"
    assert main(["simulate", str(f), "--plot", str(target), "--json"]) == 0
    capsys.readouterr()
    good = target.read_bytes()
    assert good[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.figure

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        _boom(OSError(errno.ENOSPC, "No space left on device")))
    assert main(["simulate", str(f), "--plot", str(target)]) == 2
    _, err = capsys.readouterr()
    assert "No space left" in err and "Traceback" not in err
    assert target.read_bytes() == good  # the old plot is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k3.json", "p.png"]  # no temp file left


def test_tiny_sampling_step_is_bad_input(tmp_path, capsys):
    f = _file(tmp_path, "k3.json", K3)
    assert main(["simulate", str(f), "--method", "sampled", "--step", "1e-300"]) == 2
    _, err = capsys.readouterr()
    assert "--step" in err and "sampling periods" in err


def test_enospc_on_stdout_is_exit_2(tmp_path, capsys, monkeypatch):
    f = _file(tmp_path, "tri.json", TRI)
    monkeypatch.setattr(check_cmd, "emit_json", _boom(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "<stdout>")))
    assert main(["check", str(f), "--json"]) == 2
    _, err = capsys.readouterr()
    assert "no space left" in err and "<stdout>" in err


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0, reason="root reads every file")
def test_unreadable_file_is_exit_2(tmp_path, capsys):
    f = _file(tmp_path, "tri.json", TRI)
    f.chmod(0)
    try:
        assert main(["check", str(f)]) == 2
        _, err = capsys.readouterr()
        assert str(f) in err and "ermission" in err
    finally:
        f.chmod(0o644)


def test_quiet_and_verbose_flags_anywhere(tmp_path, capsys):
    f = _file(tmp_path, "tri.json", TRI)
    for argv in (["-q", "check", str(f)], ["check", "-q", str(f)], ["--quiet", "-v", "check", str(f)]):
        assert main(argv) == 0
    capsys.readouterr()
    assert main(["--bogus"]) == 2


def test_bound_verdict_lines_say_what_happened():
    from nnverify.cli.bound import _verdict

    base = {"worst_case": {"lower": 1.0, "upper": 3.0}, "paper_bound": 2.0}
    assert _verdict({**base, "paper_bound": None, "paper_bound_holds": None,
                     "paper_reason": "c_2 = 0"}).startswith("not applicable")
    assert "contains the paper bound 2" in _verdict({**base, "paper_bound_holds": None})
    assert _verdict({**base, "paper_bound_holds": True}).startswith("holds")
    assert _verdict({**base, "paper_bound_holds": False}).startswith("VIOLATED")


def test_bound_straddling_enclosure_is_exit_3(tmp_path, capsys, monkeypatch):
    import nnverify.cli.bound as bound_cmd

    f = _file(tmp_path, "k3.json", K3)
    fake = {"problem": "consensus", "agents": 3, "edges": 3, "dimension": 2, "lambda2": 3.0, "delta_i": [1, 1, 1],
            "paper_bound": 2.0, "corrected_bound": 3.0, "worst_case": {"lower": 1.0, "upper": 3.0},
            "witness": None, "paper_bound_holds": None, "version": "x"}
    monkeypatch.setattr(bound_cmd, "_payload", lambda args, S: dict(fake))
    assert main(["bound", str(f), "--json"]) == 3
    d = json.loads(capsys.readouterr().out)
    assert d["worst_case"] == {"lower": 1.0, "upper": 3.0} and "contains the paper bound" in d["undecided_reason"]
    monkeypatch.setattr(bound_cmd, "_payload", lambda args, S: {**fake, "paper_bound": None})
    assert main(["bound", str(f)]) == 0
    assert "not applicable" in capsys.readouterr().out


def test_show_progress_follows_quiet_and_the_terminal(monkeypatch):
    import argparse
    import io
    import sys

    from nnverify.cli.common import set_verbosity, show_progress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", Tty())
    args = argparse.Namespace(no_progress=False)
    assert show_progress(args)
    set_verbosity(quiet=True, verbose=False)
    try:
        assert not show_progress(args)
    finally:
        set_verbosity(quiet=False, verbose=False)
    assert not show_progress(argparse.Namespace(no_progress=True))
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not show_progress(args)


def test_a_rejected_certificate_is_an_internal_error_not_undecided(tmp_path, monkeypatch, capsys):
    """A checker refusing nnverify's own certificate is a defect (exit 4), never 'undecided' (3)."""
    f = _file(tmp_path, "tri.json", TRI)
    monkeypatch.setattr(check_cmd, "analyse", _boom(CertificateRejected("forged for the test")))
    assert main(["check", str(f)]) == 4
    assert "internal error" in capsys.readouterr().err
