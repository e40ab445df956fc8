"""The ``nnverify`` command line: a thin layer over the Python API (SPEC section 4).

Sub-commands live in :mod:`nnverify.cli` and are imported only when used, so that
``nnverify check`` on a small file starts fast. Exit codes (one place: :func:`exit_code_for`):

- 0 the analysis ran and everything verified holds;
- 1 the analysis ran and something does not hold (returned by the sub-command);
- 2 bad input or usage (:class:`~nnverify.errors.InvalidInput`, a file that cannot be read or
  written: missing, refused, permission denied, disk full);
- 3 valid input, but the decision could not be certified (``Undecided``,
  :class:`~nnverify.errors.SolverFailure`, :class:`~nnverify.errors.NotCertified`); with
  ``--json`` the JSON object says why and carries any enclosure the error holds;
- 4 internal error (any other exception): one paragraph asking to report it, the traceback
  only with ``-v``.

No traceback ever escapes. An interrupt (Ctrl-C, SIGTERM) or a closed output pipe runs the
clean-ups and then ends the process by that signal (the shell shows 130 / 143 / 141): a process
killed by a signal has no exit code, so it can never be read as a verdict.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import textwrap
import traceback
from collections.abc import Sequence
from typing import Any

from nnverify import __version__
from nnverify.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_UNDECIDED,
    emit_json,
    os_error_message,
    set_verbosity,
)
from nnverify.errors import CertificateRejected, InvalidInput, NotCertified, SolverFailure, Undecided
from nnverify.lifecycle import run_cleanups

# sub-command name -> module under nnverify.cli and one-line help
COMMANDS: dict[str, tuple[str, str]] = {
    "check": ("check", "verify one action set: (A1), its margin and certificates, the exact delta"),
    "simulate": ("simulate", "simulate the nearest-neighbor closed loop (exact event-driven or sampled)"),
    "bound": ("bound", "certified steady-state error bounds of a system (consensus or formation)"),
    "audit": ("audit", "decide every claim of the paper by computation"),
    "montecarlo": ("montecarlo", "the paper's Monte Carlo study, or one for your system"),
    "report": ("report", "write the Markdown + PDF report (default: reproduce the paper)"),
    "design": ("design", "design certified action sets (min delta/margin) or per-agent budgets for a target error"),
    "schema": ("schema", "print the JSON Schema of a file format (actions or system)"),
    "sweep": ("sweep", "a grid of small studies over N, graphs, set scales and shapes: bound tightness"),
}

# --- exit 3: valid input, decision not certified --------------------------------------------
# ``Undecided``: a sign or zero decision no exact method settles (transcendental input);
# ``SolverFailure`` / ``NotCertified``: no certified answer could be built. A
# ``CertificateRejected`` (a checker refused our own certificate) is a defect: exit 4.
UNDECIDED_ERRORS: tuple[type[BaseException], ...] = (Undecided, SolverFailure, NotCertified)

_ISSUE_TEXT = ("This is a defect of nnverify {version}, not of your input. Please report it with the "
               "command line, the input files and this message{hint}.")


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse would print usage and exit 2 itself
        raise _UsageError(f"{self.prog}: {message}")


def _add_global_flags(p: argparse.ArgumentParser, *, top: bool) -> None:
    # accepted before and after the sub-command; SUPPRESS keeps a sub-parser from resetting them
    default: Any = False if top else argparse.SUPPRESS
    p.add_argument("-q", "--quiet", action="store_true", default=default,
                   help="no progress bars on stderr (errors and warnings are still printed)")
    p.add_argument("-v", "--verbose", action="store_true", default=default,
                   help="print the traceback of an internal error (exit 4)")


def _build_parser(selected: str | None) -> argparse.ArgumentParser:
    parser = _Parser(
        prog="nnverify",
        description="Verify and bound nearest-neighbor control of multi-agent systems.",
        epilog="exit codes: 0 holds, 1 something does not hold, 2 bad input or usage, "
               "3 valid input but undecided (solver failure, not certified), 4 internal error",
    )
    parser.add_argument("--version", action="version", version=f"nnverify {__version__}")
    _add_global_flags(parser, top=True)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (module, help_text) in COMMANDS.items():
        if name != selected:
            sub.add_parser(name, help=help_text)
            continue
        p = sub.add_parser(name, help=help_text, description=help_text)
        _add_global_flags(p, top=False)
        mod = importlib.import_module(f"nnverify.cli.{module}")
        mod.add_parser(p)
        p.set_defaults(_run=mod.run)
    return parser


def _say_error(message: str) -> None:
    text = " ".join(str(message).split())
    # never break inside a word: a file path must stay greppable on one line
    sys.stderr.write(textwrap.fill(f"nnverify: error: {text}", width=100, break_on_hyphens=False,
                                   break_long_words=False) + "\n")


def exit_code_for(exc: BaseException) -> int:
    """The SPEC exit code of an exception that ended a command (2, 3 or 4)."""
    if isinstance(exc, (_UsageError, InvalidInput)):
        return EXIT_BAD_INPUT
    if isinstance(exc, CertificateRejected):
        return EXIT_INTERNAL  # an independent checker rejected our own certificate: a defect, not the input
    if isinstance(exc, UNDECIDED_ERRORS):
        return EXIT_UNDECIDED
    if isinstance(exc, OSError) and exc.errno is not None:
        return EXIT_BAD_INPUT  # the environment refused a file: missing, permission, disk full
    if isinstance(exc, MemoryError):
        return EXIT_BAD_INPUT  # an input too large for this machine
    return EXIT_INTERNAL


def _undecided_json(exc: BaseException, command: str | None) -> dict[str, Any]:
    enclosure = getattr(exc, "enclosure", None)
    return {
        "command": command, "undecided": True, "error": type(exc).__name__, "reason": str(exc),
        "status": getattr(exc, "status", None),
        "enclosure": enclosure.as_json() if hasattr(enclosure, "as_json") else enclosure,
        "enclosures": getattr(exc, "enclosures", None),
        "version": __version__,
    }


def _report(exc: BaseException, *, verbose: bool, json_out: bool, command: str | None) -> int:
    code = exit_code_for(exc)
    if isinstance(exc, _UsageError):
        _say_error(f"{exc} (see 'nnverify --help')")
    elif isinstance(exc, InvalidInput):
        _say_error(str(exc))
    elif code == EXIT_UNDECIDED:
        _say_error(f"undecided ({type(exc).__name__}): {exc}")
        if json_out:
            try:
                emit_json(_undecided_json(exc, command))
            except Exception:  # noqa: BLE001, S110 - the stderr message is already out
                pass
    elif isinstance(exc, OSError) and code == EXIT_BAD_INPUT:
        _say_error(os_error_message(exc))
    elif isinstance(exc, MemoryError):
        _say_error("ran out of memory: the input is too large for this machine")
    else:
        hint = "" if verbose else " (run again with -v to add the traceback)"
        _say_error(f"internal error: {type(exc).__name__}: {exc}. " + _ISSUE_TEXT.format(version=__version__, hint=hint))
        if verbose:
            sys.stderr.write("".join(traceback.format_exception(exc)))
    return code


_SIGNAL_EXIT = {signal.SIGINT: (130, "interrupted"), signal.SIGTERM: (143, "terminated (SIGTERM)")}  # shell status


def _on_stop_signal(signum: int, frame: Any) -> None:
    # not an exception: one raised here can land in a __del__ or an at-fork hook and be
    # swallowed with an "Exception ignored" traceback (nnverify.lifecycle)
    _, what = _SIGNAL_EXIT.get(signum, (143, "stopped"))
    run_cleanups()
    try:
        _say_error(what)
        sys.stderr.flush()
    finally:
        _die_by(signum)


def _die_by(signum: int) -> None:
    """End the process by the signal itself (default action), after the clean-ups: the caller
    sees "killed by SIGTERM" (or SIGINT, SIGPIPE), never an exit code that could be read as a
    verdict (SPEC exit codes 0-4 are for commands that ran to an answer)."""
    try:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
    finally:
        os._exit(4)  # only if the signal did not end the process


def _safe_streams() -> None:
    # a lone surrogate in a user's string (a JSON "\ud800") must print, not crash the summary
    for s in (sys.stdout, sys.stderr):
        reconf = getattr(s, "reconfigure", None)
        if reconf is not None:
            try:
                reconf(errors="backslashreplace")
            except (ValueError, OSError, TypeError):  # pragma: no cover - exotic streams
                pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code (0-4, SPEC section 4)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    selected = next((a for a in args_list if not a.startswith("-")), None)  # global flags take no value
    if selected not in COMMANDS:
        selected = None
    verbose = "-v" in args_list or "--verbose" in args_list
    json_out = "--json" in args_list
    _safe_streams()
    previous: dict[int, Any] = {}
    try:
        for sig in _SIGNAL_EXIT:
            previous[sig] = signal.signal(sig, _on_stop_signal)
    except ValueError:  # not the main thread: leave signals alone
        pass
    try:
        parser = _build_parser(selected)
        args = parser.parse_args(args_list)
        verbose = bool(getattr(args, "verbose", verbose))
        set_verbosity(quiet=bool(getattr(args, "quiet", False)), verbose=verbose)
        if getattr(args, "_run", None) is None:
            parser.print_help(sys.stderr)
            return EXIT_BAD_INPUT
        code = int(args._run(args))
        sys.stdout.flush()
    except BrokenPipeError:
        # the reader went away (`nnverify audit --json | head -1`): end as the pipe's writer
        # does, by SIGPIPE, rather than with an exit code that could claim a verdict
        run_cleanups()
        _die_by(signal.SIGPIPE)
    except Exception as exc:  # noqa: BLE001 - every exception becomes an exit code, never a traceback
        return _report(exc, verbose=verbose, json_out=json_out, command=selected)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        set_verbosity(quiet=False, verbose=False)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
