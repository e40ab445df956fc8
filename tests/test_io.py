"""The single reader of user files (nnverify.io): bounded, regular files only, clear messages."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import nnverify.io as nio
from nnverify.cli.main import main
from nnverify.errors import InvalidInput
from nnverify.geometry.actionset import load_action_set
from nnverify.io import read_text_file
from nnverify.loop.system import load_system

TRI = {"actions": [[0, 0], [1, 0], [0, 1], [-1, -1]]}
REPO = Path(__file__).resolve().parents[1]


def test_regular_file_is_read(tmp_path):
    p = tmp_path / "a.json"
    p.write_text(json.dumps(TRI))
    assert json.loads(read_text_file(p)) == TRI
    assert load_action_set(p).size == 4


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_fifo_is_refused_without_blocking(tmp_path):
    f = tmp_path / "pipe.json"
    os.mkfifo(f)
    with pytest.raises(InvalidInput, match="FIFO"):
        read_text_file(f)
    with pytest.raises(InvalidInput, match="FIFO"):
        load_system(f)
    # the command line too, in a real process (a blocking open would hit the timeout)
    r = subprocess.run([sys.executable, "-m", "nnverify", "check", str(f)], capture_output=True, text=True, check=False,
                       timeout=60, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert r.returncode == 2 and "FIFO" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("dev", ["/dev/zero", "/dev/urandom", "/dev/null"])
def test_devices_are_refused_at_once(dev, capsys):
    if not os.path.exists(dev):
        pytest.skip(f"{dev} missing")
    with pytest.raises(InvalidInput, match="character device"):
        read_text_file(dev)
    assert main(["check", dev]) == 2
    assert dev in capsys.readouterr().err


def test_symlink_loop_is_named(tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.symlink_to(b)
    b.symlink_to(a)
    with pytest.raises(InvalidInput, match="symbolic link loop"):
        read_text_file(a)
    assert main(["check", str(a)]) == 2
    assert "symbolic link loop" in " ".join(capsys.readouterr().err.split())


def test_symlink_to_a_regular_file_is_followed(tmp_path):
    p = tmp_path / "real.json"
    p.write_text(json.dumps(TRI))
    link = tmp_path / "link.json"
    link.symlink_to(p)
    assert load_action_set(link).size == 4


def test_size_cap(tmp_path, monkeypatch, capsys):
    p = tmp_path / "big.json"
    p.write_text(json.dumps(TRI) + " " * 5000)
    with pytest.raises(InvalidInput, match="limited to 1,000 bytes"):
        read_text_file(p, max_bytes=1000)
    assert read_text_file(p, max_bytes=10_000).strip() == json.dumps(TRI)
    monkeypatch.setattr(nio, "MAX_INPUT_BYTES", 1000)  # read at call time
    assert main(["check", str(p)]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert str(p) in err and "5,0" in err and "limited" in err


def test_permission_denied_is_a_message(tmp_path, monkeypatch, capsys):
    p = tmp_path / "a.json"
    p.write_text(json.dumps(TRI))

    def deny(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied", str(p))

    monkeypatch.setattr(nio.os, "open", deny)
    with pytest.raises(InvalidInput, match="permission denied"):
        read_text_file(p)
    assert main(["check", str(p)]) == 2
    assert "permission denied" in " ".join(capsys.readouterr().err.split())


def test_directory_and_missing(tmp_path):
    with pytest.raises(InvalidInput, match="is a directory"):
        read_text_file(tmp_path)
    with pytest.raises(InvalidInput, match="no such file"):
        read_text_file(tmp_path / "nope.json")
    (tmp_path / "f").write_text("x")
    with pytest.raises(InvalidInput, match="no such file"):
        read_text_file(tmp_path / "f" / "g.json")


def test_not_utf8(tmp_path):
    p = tmp_path / "b.json"
    p.write_bytes(b"\xff\xfe{")
    with pytest.raises(InvalidInput, match="UTF-8"):
        read_text_file(p)
