"""Atomic output folders for reports: a lock per folder, a staging folder, one rename (private).

:func:`staged_output` is the only way a report touches its output folder ``DIR``:

1. ``DIR.parent/.DIR.lock`` is locked (``fcntl.flock``, released by the kernel if the process
   dies) and holds the writer's pid; a second writer gets :class:`InvalidInput` naming it;
2. the report is built in a fresh ``DIR.parent/.DIR.tmp-XXXX`` folder;
3. when it is complete, the staging folder takes ``DIR``'s place in one ``renameat2`` exchange
   (Linux; elsewhere two renames) and the previous report is deleted.

An exception, an interrupt or SIGTERM (through :mod:`nnverify.lifecycle`) removes the staging folder and leaves the previous report as it was: never a mix of two runs. An existing
``DIR`` is replaced only when it holds nothing but a previous report's files, so ``--out`` can
never delete a user's folder.
"""

from __future__ import annotations

import ctypes
import errno
import fnmatch
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from nnverify.errors import InvalidInput
from nnverify.lifecycle import cleanup_on_terminate

__all__ = ["REPORT_FILES", "check_output_folder", "folder_lock", "staged_output"]

#: What a report folder may contain; a folder with anything else is never replaced.
REPORT_FILES = ("report.md", "report.pdf", "data.json", "*.png")
#: ... and the sub-folders a report writes (the audit's standalone confirmation scripts), which
#: may hold only Python scripts
REPORT_DIRS = {"audit_scripts": ("*.py",)}


def _is_report_entry(p: Path) -> bool:
    if p.is_file() and not p.is_symlink():
        return any(fnmatch.fnmatch(p.name, pat) for pat in REPORT_FILES)
    pats = REPORT_DIRS.get(p.name)
    if pats is None or not p.is_dir() or p.is_symlink():
        return False
    return all(q.is_file() and not q.is_symlink() and any(fnmatch.fnmatch(q.name, pat) for pat in pats)
               for q in p.iterdir())


def check_output_folder(out: Path) -> Path:
    """Validate an output folder before any work; returns it with symbolic links resolved.

    Raises
    ------
    InvalidInput
        ``out`` is a file, holds files that are not a previous report's, or its parent cannot be
        created or written.
    """
    out = Path(os.path.realpath(out))
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"output path {out} exists and is not a folder")
    if out.is_dir():
        foreign = sorted(p.name for p in out.iterdir() if not _is_report_entry(p))
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise InvalidInput(f"output folder {out} holds files that are not from a report ({shown}); "
                               "a report replaces its whole folder, so choose an empty or a new folder")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidInput(f"output folder {out}: cannot create {out.parent} ({exc.strerror or exc})") from None
    if not os.access(out.parent, os.W_OK | os.X_OK):
        raise InvalidInput(f"output folder {out}: cannot write in {out.parent} (permission denied)")
    return out


def _holder(path: Path) -> str:
    try:
        pid = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        pid = ""
    return f"process {pid}" if pid.isdigit() else "another process"


@contextmanager
def folder_lock(out: Path) -> Iterator[Path]:
    """Hold ``out.parent/.out.lock`` (with this pid inside) while the body runs."""
    import fcntl

    lock = out.parent / f".{out.name}.lock"
    for _ in range(10):  # retry if the file was replaced between open and flock
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise InvalidInput(f"output folder {out} is being written by {_holder(lock)} (lock file {lock}); "
                                   "wait for it to finish or choose another --out") from None
            raise
        try:
            same = os.fstat(fd).st_ino == os.stat(lock).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    else:  # pragma: no cover - a lock file replaced ten times in a row
        raise InvalidInput(f"output folder {out}: could not take the lock {lock}")
    def release() -> None:
        try:
            os.unlink(lock)
        except OSError:
            pass

    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        with cleanup_on_terminate(release):
            yield lock
    finally:
        release()
        os.close(fd)


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two existing paths (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


def _publish(staging: Path, out: Path) -> None:
    if not out.exists():
        os.rename(staging, out)
        return
    if _exchange(staging, out):  # out is now the new report, staging the old one
        shutil.rmtree(staging, ignore_errors=True)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    os.rename(out, old / "report")
    os.rename(staging, out)
    shutil.rmtree(old, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _remove_stale(out: Path) -> None:
    # staging folders of a killed run (SIGKILL, power loss); safe to delete: we hold the lock
    for pat in (f".{out.name}.tmp-*", f".{out.name}.old-*"):
        for p in out.parent.glob(pat):
            shutil.rmtree(p, ignore_errors=True)


@contextmanager
def staged_output(out: Path) -> Iterator[Path]:
    """Lock ``out``, yield an empty staging folder beside it, publish it as ``out`` on success."""
    out = check_output_folder(out)
    with folder_lock(out):
        check_output_folder(out)  # again, under the lock
        _remove_stale(out)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
        try:
            os.chmod(staging, 0o777 & ~_umask())  # mkdtemp's 0700 would hide the report from others
            with cleanup_on_terminate(lambda: shutil.rmtree(staging, ignore_errors=True)):
                yield staging
                _publish(staging, out)
        finally:
            if staging.exists():
                shutil.rmtree(staging, ignore_errors=True)
