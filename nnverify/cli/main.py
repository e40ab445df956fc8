"""The ``nnverify`` command line: a thin layer over the Python API (SPEC section 4).

Sub-commands live in :mod:`nnverify.cli` and are imported only when used, so that
``nnverify check`` on a small file starts fast. Exit codes: 0 everything verified holds,
1 something does not hold, 2 bad input or usage (one paragraph on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import textwrap
from collections.abc import Sequence

from nnverify import __version__
from nnverify.errors import InvalidInput, NNVerifyError, Undecided

# sub-command name -> module under nnverify.cli and one-line help
COMMANDS: dict[str, tuple[str, str]] = {
    "check": ("check", "verify one action set: (A1), its margin and certificates, the exact delta"),
    "simulate": ("simulate", "simulate the nearest-neighbor closed loop (exact event-driven or sampled)"),
    "bound": ("bound", "certified steady-state error bounds of a system (consensus or formation)"),
    "audit": ("audit", "decide every claim of the paper by computation"),
    "montecarlo": ("montecarlo", "the paper's Monte Carlo study, or one for your system"),
    "report": ("report", "write the Markdown + PDF report (default: reproduce the paper)"),
}


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse would print usage and exit 2 itself
        raise _UsageError(f"{self.prog}: {message}")


def _build_parser(selected: str | None) -> argparse.ArgumentParser:
    parser = _Parser(
        prog="nnverify",
        description="Verify and bound nearest-neighbor control of multi-agent systems.",
    )
    parser.add_argument("--version", action="version", version=f"nnverify {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (module, help_text) in COMMANDS.items():
        if name != selected:
            sub.add_parser(name, help=help_text)
            continue
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod = importlib.import_module(f"nnverify.cli.{module}")
        mod.add_parser(p)
        p.set_defaults(_run=mod.run)
    return parser


def _say_error(message: str) -> None:
    text = " ".join(str(message).split())
    # never break inside a word: a file path must stay greppable on one line
    sys.stderr.write(textwrap.fill(f"nnverify: error: {text}", width=100, break_on_hyphens=False,
                                   break_long_words=False) + "\n")


def _undecided(exc: Undecided, as_json: bool) -> int:
    if as_json:
        import json

        sys.stdout.write(json.dumps({"undecided": True, "reason": exc.reason, "enclosures": exc.enclosures}) + "\n")
    _say_error(f"undecided: {exc.reason}" + "".join(
        f"; {e.get('what')} in [{e.get('lower')!r}, {e.get('upper')!r}]" for e in exc.enclosures[:3]))
    return 3


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    selected = next((a for a in args_list if not a.startswith("-")), None)
    if selected not in COMMANDS:
        selected = None
    try:
        parser = _build_parser(selected)
        args = parser.parse_args(args_list)
        if getattr(args, "_run", None) is None:
            parser.print_help(sys.stderr)
            return 2
        code = int(args._run(args))
    except _UsageError as exc:
        _say_error(f"{exc} (see 'nnverify --help')")
        return 2
    except InvalidInput as exc:
        _say_error(str(exc))
        return 2
    except Undecided as exc:  # valid input, decision not certifiable (SPEC exit code 3)
        return _undecided(exc, "--json" in args_list)
    except NNVerifyError as exc:
        _say_error(f"{type(exc).__name__}: {exc}")
        return 2
    except KeyboardInterrupt:
        _say_error("interrupted")
        return 130
    except BrokenPipeError:
        return 0
    sys.stdout.flush()
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
