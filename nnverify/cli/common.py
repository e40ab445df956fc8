"""Helpers shared by the sub-commands: JSON output, exit codes, number formatting."""

from __future__ import annotations

import errno
import json
import os
import sys
from typing import Any

from nnverify.numbers.jsonable import jsonable

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILS", "EXIT_INTERNAL", "EXIT_OK", "EXIT_UNDECIDED", "emit_json", "fmt",
           "jsonable", "os_error_message", "quiet", "set_verbosity", "show_progress"]

EXIT_OK = 0
EXIT_FAILS = 1
EXIT_BAD_INPUT = 2
EXIT_UNDECIDED = 3
EXIT_INTERNAL = 4

_VERBOSITY = {"quiet": False, "verbose": False}


def set_verbosity(*, quiet: bool, verbose: bool) -> None:
    """Record the global ``--quiet`` / ``-v`` flags (read by :func:`quiet`)."""
    _VERBOSITY["quiet"] = bool(quiet)
    _VERBOSITY["verbose"] = bool(verbose)


def quiet() -> bool:
    """True when ``--quiet`` was given: no progress bars, no notes on stderr."""
    return _VERBOSITY["quiet"]


def show_progress(args: Any) -> bool:
    """Progress bars on: not ``--quiet``, not ``--no-progress``, and stderr is a terminal."""
    if quiet() or getattr(args, "no_progress", False):
        return False
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty()) if callable(isatty) else False


_OS_WHAT = {
    errno.ENOSPC: "no space left on the device",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EROFS: "read-only file system",
    errno.ENOENT: "no such file or folder",
    errno.ELOOP: "a symbolic link loop (too many levels of symbolic links)",
    errno.EISDIR: "is a folder",
    errno.ENOTDIR: "a part of the path is not a folder",
    errno.EDQUOT: "disk quota exceeded",
    errno.EMFILE: "too many open files",
    errno.ENAMETOOLONG: "file name too long",
}


def os_error_message(exc: OSError) -> str:
    """One line naming the file and what the system refused (ENOSPC, EACCES, ...)."""
    what = _OS_WHAT.get(exc.errno or -1) or exc.strerror or os.strerror(exc.errno or 0) or str(exc)
    name = exc.filename if exc.filename is not None else "a file"
    extra = f" -> {exc.filename2}" if getattr(exc, "filename2", None) else ""
    return f"{name}{extra}: cannot read or write it ({what})"


def emit_json(payload: dict[str, Any]) -> None:
    """Write one JSON object on stdout and nothing else."""
    sys.stdout.write(json.dumps(jsonable(payload), indent=2, sort_keys=False))
    sys.stdout.write("\n")


def fmt(x: float | None, digits: int = 6) -> str:
    """Human-readable float, 'n/a' for None."""
    if x is None:
        return "n/a"
    return f"{x:.{digits}g}"
