"""Arguments and input handling shared by ``nnverify montecarlo`` and ``nnverify report``."""

from __future__ import annotations

import argparse
from contextlib import ExitStack
from typing import Any

from nnverify.errors import InvalidInput
from nnverify.loop.system import load_system
from nnverify.study.cluster import DEFAULT_CONNECT_TIMEOUT, scheduler_executor


def _number(name: str, cast: type, ok, requirement: str, noun: str | None = None):  # noqa: ANN202
    """An argparse ``type=``: ``cast(text)`` that must satisfy ``ok``, else a message naming ``name``."""
    noun = noun or ("an integer" if cast is int else "a number")

    def parse(text: str):  # noqa: ANN202
        try:
            v = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {noun}, got {text!r}") from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"{name} must be {requirement}, got {text!r}")
        return v

    return parse


def _positive_int(name: str):  # noqa: ANN202
    return _number(name, int, lambda v: v >= 1, ">= 1")


def _positive_float(name: str):  # noqa: ANN202
    return _number(name, float, lambda v: 0 < v < float("inf"), "finite and > 0")


_seed = _number("--seed", int, lambda v: v >= 0, "a non-negative integer", noun="a non-negative integer")


def add_study_arguments(parser: argparse.ArgumentParser, *, default_samples: int = 1000) -> None:
    parser.add_argument("--samples", type=_positive_int("--samples"), default=default_samples,
                        help=f"number of Monte Carlo samples K per study (default {default_samples})")
    parser.add_argument("--seed", type=_seed, default=0, help="master seed (default 0)")
    parser.add_argument("--workers", type=_positive_int("--workers"), default=2,
                        help="worker processes (results do not depend on it; default 2)")
    parser.add_argument("--system", metavar="FILE", default=None,
                        help="study random initial states of this system file instead of the paper's design")
    parser.add_argument("--t-end", type=_positive_float("--t-end"), default=None,
                        help="simulation horizon and end of the common time grid")
    parser.add_argument("--grid-points", type=_positive_int("--grid-points"), default=241,
                        help="points of the common time grid (default 241)")
    parser.add_argument("--no-bounds", action="store_true", help="skip the per-sample bounds")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_scheduler_arguments(parser)


def add_scheduler_arguments(parser: argparse.ArgumentParser) -> None:
    """``--scheduler ADDRESS`` and ``--connect-timeout SECONDS`` (montecarlo, report, sweep)."""
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="run the samples on this running Dask scheduler (e.g. tcp://127.0.0.1:8786; "
                             "needs nnverify[dask]); default: local worker processes, nothing to start")
    parser.add_argument("--connect-timeout", metavar="SECONDS", type=_positive_int("--connect-timeout"),
                        default=DEFAULT_CONNECT_TIMEOUT,
                        help=f"seconds to wait for the scheduler when connecting (default {DEFAULT_CONNECT_TIMEOUT}; "
                             "the connection only)")


def study_executor(args: argparse.Namespace, stack: ExitStack) -> Any:
    """The Dask executor of ``--scheduler`` (closed with ``stack``), or None for the local pool."""
    if getattr(args, "scheduler", None) is None:
        return None
    return stack.enter_context(scheduler_executor(args.scheduler, connect_timeout=args.connect_timeout))


def study_source(args: argparse.Namespace) -> Any:
    """The loaded system of ``--system`` (or None for the paper's design)."""
    if args.system is None:
        return None

    return load_system(args.system)


def study_problems(choice: str, system: Any) -> list[str]:
    """Problems to run; 'both' on a system without distances runs consensus only."""
    if choice == "both":
        if system is not None and system.distances is None:
            return ["consensus"]
        return ["consensus", "formation"]
    if choice == "formation" and system is not None and system.distances is None:
        raise InvalidInput(f"{system.label}: --problem formation needs 'distances' in the system file")
    return [choice]
