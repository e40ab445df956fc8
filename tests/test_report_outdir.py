"""Report output folders: validation first, atomic replacement, one writer, no orphan children.

The fault tests use real files, real processes and real signals.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import nnverify.report.write as rw
from nnverify.cli.main import main
from nnverify.errors import InvalidInput
from nnverify.report.outdir import folder_lock, staged_output

REPO = Path(__file__).resolve().parents[1]
K3 = {"name": "k3", "dimension": 2, "agents": 3, "edges": [[0, 1], [1, 2], [0, 2]],
      "actions": [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]]}
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


@pytest.fixture()
def k3(tmp_path: Path) -> Path:
    p = tmp_path / "k3.json"
    p.write_text(json.dumps(K3))
    return p


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def _children(pid: int) -> set[int]:
    """Descendants of ``pid`` (Linux /proc)."""
    kids: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def _report_argv(system: Path, out: Path, *extra: str) -> list[str]:
    return ["report", "--system", str(system), "--samples", "2", "--no-audit", "--out", str(out), *extra]


# --- validation before any work ------------------------------------------------------------------
@pytest.mark.parametrize("kw,needle", [({"workers": 0}, "workers"), ({"grid_points": 1}, "grid_points"),
                                       ({"samples": 0}, "samples"), ({"executor": 3}, "Executor")])
def test_arguments_validated_before_anything_is_written(tmp_path, k3, kw, needle):
    out = tmp_path / "deep" / "new"
    with pytest.raises(InvalidInput, match=needle):
        rw.write_report(out, system=k3, audit=False, **kw)
    assert not (tmp_path / "deep").exists()


def test_a_folder_with_foreign_files_is_never_replaced(tmp_path, k3, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    assert main(_report_argv(k3, out)) == 2
    assert (out / "thesis.tex").read_text() == "years of work"
    assert "not from a report" in " ".join(capsys.readouterr().err.split())


# --- atomic replacement --------------------------------------------------------------------------
def test_staged_output_replaces_atomically_and_cleans_up_on_error(tmp_path):
    out = tmp_path / "rep"
    with staged_output(out) as w:
        (w / "report.md").write_text("one")
    assert (out / "report.md").read_text() == "one" and oct(out.stat().st_mode & 0o777) != "0o700"
    with pytest.raises(RuntimeError), staged_output(out) as w:
        (w / "report.md").write_text("two")
        (w / "data.json").write_text("{}")
        raise RuntimeError("crash in the middle")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no staging folder, no lock left
    assert [p.name for p in out.iterdir()] == ["report.md"] and (out / "report.md").read_text() == "one"
    with staged_output(out) as w:
        (w / "report.md").write_text("three")
    assert sorted(p.name for p in out.iterdir()) == ["report.md"] and (out / "report.md").read_text() == "three"


def test_enospc_while_writing_leaves_the_old_report(tmp_path, k3, capsys, monkeypatch):
    out = tmp_path / "rep"
    assert main(_report_argv(k3, out, "--workers", "1", "--json")) in (0, 1)
    capsys.readouterr()
    before = _digest(out)

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "x" / "report.pdf"))

    monkeypatch.setattr(rw, "render_pdf", full)
    assert main(_report_argv(k3, out, "--workers", "1", "--seed", "5")) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "no space left" in err and "Traceback" not in err
    assert _digest(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k3.json", "rep"]


def test_workers_1_starts_no_process(tmp_path, k3, monkeypatch):
    import multiprocessing.process

    def no_fork(*a, **k):
        raise AssertionError("a process was started with workers=1")

    monkeypatch.setattr(os, "fork", no_fork)
    monkeypatch.setattr(multiprocessing.process.BaseProcess, "start", no_fork)
    res = rw.write_report(tmp_path / "rep", system=k3, samples=2, audit=False, workers=1)
    assert res.pdf.is_file() and res.markdown.parent == (tmp_path / "rep").resolve()
    assert all(f.is_file() and f.parent == res.out_dir for f in res.figures)
    assert json.loads((tmp_path / "rep" / "data.json").read_text())["timings"]["pdf"] >= 0


# --- one writer per folder -----------------------------------------------------------------------
def test_a_second_writer_exits_2_naming_the_holder(tmp_path, k3, capsys):
    out = tmp_path / "rep"
    holder = subprocess.Popen(
        [sys.executable, "-c", ("import sys; from pathlib import Path; from nnverify.report.outdir import folder_lock\n"
                                f"with folder_lock(Path({str(out)!r})):\n    print('locked', flush=True); sys.stdin.read()")],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert main(_report_argv(k3, out, "--workers", "1")) == 2
        err = " ".join(capsys.readouterr().err.split())
        assert f"process {holder.pid}" in err and "being written" in err
        assert not out.exists()
    finally:
        holder.communicate("", timeout=60)
    with folder_lock(out.resolve()):  # released when the holder ended
        pass


# --- signals -------------------------------------------------------------------------------------
def _start_report(k3: Path, out: Path, seed: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "nnverify", *_report_argv(k3, out, "--workers", "2", "--seed", str(seed),
                                                                          "--samples", "40")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


def _wait_for_workers(p: subprocess.Popen, parent: Path, want: int = 2) -> set[int]:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        kids = _children(p.pid)
        staging = list(parent.glob(".rep.tmp-*"))
        if len(kids) >= want and staging:
            return kids
        assert p.poll() is None, p.communicate()
        time.sleep(0.05)
    raise AssertionError("the report never started its workers")


def _wait_dead(pids: set[int]) -> set[int]:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and any(_alive(c) for c in pids):
        time.sleep(0.05)
    return {c for c in pids if _alive(c)}


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_sigterm_during_a_report_keeps_the_old_one_and_leaves_no_children(tmp_path, k3):
    out = tmp_path / "rep"
    assert main(_report_argv(k3, out, "--workers", "1", "--json")) in (0, 1)
    before = _digest(out)
    p = _start_report(k3, out, seed=7)
    kids = _wait_for_workers(p, tmp_path)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == -signal.SIGTERM and "Traceback" not in err, err  # killed by the signal itself
    assert _wait_dead(kids) == set(), "orphan worker processes"
    assert _digest(out) == before  # the old report, whole
    assert sorted(q.name for q in tmp_path.iterdir()) == ["k3.json", "rep"]


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_workers_die_with_a_killed_parent_and_the_next_run_cleans_up(tmp_path, k3):
    out = tmp_path / "rep"
    assert main(_report_argv(k3, out, "--workers", "1", "--json")) in (0, 1)
    before = _digest(out)
    p = _start_report(k3, out, seed=8)
    kids = _wait_for_workers(p, tmp_path)
    p.kill()  # no handler can run: the kernel's parent-death signal must stop the workers
    p.communicate(timeout=60)
    assert _wait_dead(kids) == set(), "orphan worker processes"
    assert _digest(out) == before
    assert main(_report_argv(k3, out, "--workers", "1", "--json")) in (0, 1)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["k3.json", "rep"]  # stale staging removed


@pytest.mark.slow
def test_report_numbers_identical_for_any_executor(tmp_path, k3):
    """The studies in data.json depend on the input and the seed only, not on how they ran."""
    from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

    def studies(out: Path) -> dict:
        return json.loads((out / "data.json").read_text())["studies"]

    kw = dict(system=k3, samples=3, seed=2, audit=False)
    rw.write_report(tmp_path / "serial", workers=1, **kw)
    with ProcessPoolExecutor(2) as ex:
        rw.write_report(tmp_path / "procs", executor=ex, **kw)
    with ThreadPoolExecutor(2) as ex:
        rw.write_report(tmp_path / "threads", executor=ex, **kw)
    ref = studies(tmp_path / "serial")
    for name in ("procs", "threads"):
        got = studies(tmp_path / name)
        for p in ref:
            for key in ("per_sample", "counts", "statistics"):
                assert got[p][key] == ref[p][key], (name, p, key)


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_ctrl_c_during_a_report_keeps_the_old_one_and_leaves_no_children(tmp_path, k3):
    out = tmp_path / "rep"
    assert main(_report_argv(k3, out, "--workers", "1", "--json")) in (0, 1)
    before = _digest(out)
    p = _start_report(k3, out, seed=9)
    kids = _wait_for_workers(p, tmp_path)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == -signal.SIGINT and "Traceback" not in err, err
    assert _wait_dead(kids) == set(), "orphan worker processes"
    assert _digest(out) == before
    assert sorted(q.name for q in tmp_path.iterdir()) == ["k3.json", "rep"]


def test_a_previous_report_with_audit_scripts_may_be_replaced(tmp_path):
    """The audit writes audit_scripts/*.py beside the report: a re-run into the same folder must
    accept it; a foreign file inside that sub-folder still protects the folder."""
    from nnverify.errors import InvalidInput
    from nnverify.report.outdir import check_output_folder

    out = tmp_path / "rep"
    (out / "audit_scripts").mkdir(parents=True)
    (out / "report.md").write_text("old")
    (out / "audit_scripts" / "lemma3.py").write_text("print('VIOLATED')\n")
    assert check_output_folder(out) == out.resolve()
    (out / "audit_scripts" / "notes.txt").write_text("mine")
    with pytest.raises(InvalidInput, match="audit_scripts"):
        check_output_folder(out)
