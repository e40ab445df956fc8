"""The one place nnverify reads a user's file: bounded, regular files only (bottom floor).

Every input file (action sets, systems, initial states) goes through :func:`read_text_file`.
It refuses, with a message naming the file, what cannot be a small text file:

- anything that is not a regular file (a FIFO would block forever, ``/dev/zero`` and
  ``/dev/urandom`` never end, a socket or a device is not a document), checked with
  ``os.stat`` before opening and again with ``os.fstat`` on the opened descriptor (opened
  non-blocking, so that a file swapped for a FIFO in between cannot block either);
- a file larger than :data:`MAX_INPUT_BYTES` (a clear message instead of a MemoryError);
- a symbolic link loop (reported as such, not as "no such file"), a missing file, a folder,
  a file the process may not read, bytes that are not UTF-8.

This module imports only :mod:`nnverify.errors`.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from nnverify.errors import InvalidInput

__all__ = ["MAX_INPUT_BYTES", "read_text_file"]

#: Largest input file accepted (bytes). The biggest realistic system file (thousands of agents
#: with per-agent action sets) is a few MB; 64 MiB leaves room without letting a mistaken path
#: exhaust the memory.
MAX_INPUT_BYTES = 64 * 1024 * 1024

_KIND = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    for test, name in _KIND:
        if test(mode):
            return name
    return "not a regular file"


def _os_failure(where: str, exc: OSError) -> InvalidInput:
    if exc.errno == errno.ENOENT:
        return InvalidInput(f"{where}: no such file")
    if exc.errno == errno.ELOOP:
        return InvalidInput(f"{where}: a symbolic link loop (too many levels of symbolic links)")
    if exc.errno in (errno.EACCES, errno.EPERM):
        return InvalidInput(f"{where}: cannot be read (permission denied)")
    if exc.errno == errno.ENOTDIR:
        return InvalidInput(f"{where}: no such file (a part of the path is not a folder)")
    if exc.errno == errno.ENAMETOOLONG:
        return InvalidInput(f"{where}: the file name is too long")
    return InvalidInput(f"{where}: cannot be read ({exc.strerror or exc})")


def _check_mode(where: str, st: os.stat_result) -> None:
    if stat.S_ISDIR(st.st_mode):
        raise InvalidInput(f"{where}: is a directory, not a JSON file")
    if not stat.S_ISREG(st.st_mode):
        raise InvalidInput(f"{where}: is {_kind(st.st_mode)}, not a regular file; refusing to read it")


def _too_big(where: str, size: int | None, limit: int) -> InvalidInput:
    got = "more than that" if size is None else f"{size:,} bytes"
    return InvalidInput(f"{where}: the file is {got}; input files are limited to {limit:,} bytes "
                        "(is this the right file?)")


def read_text_file(path: str | os.PathLike[str], *, max_bytes: int | None = None,
                   what: str = "JSON") -> str:
    """Read a user's UTF-8 text file, refusing special files and files above the size cap.

    Parameters
    ----------
    path : path-like
        The file; the messages name it as given.
    max_bytes : int, optional
        Size cap (default :data:`MAX_INPUT_BYTES`, read at call time).
    what : str
        What the file should contain, for the UTF-8 message.

    Returns
    -------
    str

    Raises
    ------
    InvalidInput
        Missing file, symbolic link loop, folder, FIFO or device, permission denied, larger than
        the cap, not UTF-8. The message names the file.
    """
    where = str(path)
    limit = MAX_INPUT_BYTES if max_bytes is None else int(max_bytes)
    try:
        _check_mode(where, os.stat(path))
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise _os_failure(where, exc) from None
    try:
        st = os.fstat(fd)
        _check_mode(where, st)  # the path may have been swapped between stat and open
        if st.st_size > limit:
            raise _too_big(where, st.st_size, limit)
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:  # the file grew while being read
            raise _too_big(where, None, limit)
    except OSError as exc:
        raise _os_failure(where, exc) from None
    finally:
        os.close(fd)
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError:
        raise InvalidInput(f"{where}: not a UTF-8 text file (expected {what})") from None


def is_regular_file(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` names (after symbolic links) an existing regular file."""
    try:
        return stat.S_ISREG(os.stat(Path(path)).st_mode)
    except OSError:
        return False
