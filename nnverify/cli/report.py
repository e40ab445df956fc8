"""``nnverify report``: write the Markdown + PDF report (default: reproduce the paper).

Exit codes (SPEC section 4): 0 when the report was written and nothing it checked fails;
1 when it was written and something does not hold (a sample exceeds a bound, the certified worst
case exceeds the paper's bound, or an audit claim fails as the paper states it); 2 bad input,
including an output folder that another report is writing (the message names its pid) or one
that holds files which are not a previous report's. The folder is replaced atomically when the
report is complete (:func:`nnverify.report.write.write_report`).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from contextlib import ExitStack

from nnverify.cli.common import EXIT_FAILS, EXIT_OK, emit_json, show_progress
from nnverify.cli.shared_study import add_study_arguments, study_executor
from nnverify.errors import InvalidInput
from nnverify.report.write import write_report


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="output folder (default reports/paper, or reports/<system name> with --system)")
    add_study_arguments(parser)
    parser.add_argument("--no-audit", action="store_true", help="skip the audit section")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout (paths, counts, verdicts)")


def reproduce_command(args: argparse.Namespace) -> str:
    """The ``nnverify report`` call that reproduces this one, from the parsed arguments.

    Built from ``args`` (not from ``sys.argv``, which is someone else's when the command runs
    through :func:`nnverify.cli.main` from Python): every option that changes a number is spelt
    out, so the line in "How to reproduce" stands on its own.
    """
    words = ["nnverify", "report"]
    if args.system is not None:
        words += ["--system", str(args.system)]
    if args.out is not None:
        words += ["--out", str(args.out)]
    words += ["--samples", str(args.samples), "--seed", str(args.seed)]
    if args.t_end is not None:
        words += ["--t-end", repr(float(args.t_end))]
    words += ["--grid-points", str(args.grid_points)]
    if args.no_audit:
        words.append("--no-audit")
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    if args.no_bounds:

        raise InvalidInput("nnverify report: --no-bounds is not supported (a report always shows the bounds)")
    with ExitStack() as stack:  # --scheduler: the samples run on Dask, figures are drawn here
        res = write_report(
            args.out, samples=args.samples, seed=args.seed, system=args.system, workers=args.workers,
            audit=not args.no_audit, t_end=args.t_end, grid_points=args.grid_points,
            progress=show_progress(args), command=reproduce_command(args), executor=study_executor(args, stack),
        )
    if args.json:
        emit_json(res.as_json())
    else:
        sys.stdout.write(f"wrote {res.markdown} and {res.pdf} ({res.pages} pages, {len(res.figures)} figures) "
                         f"in {res.seconds:.1f} s\n")
        for v in res.violations:
            sys.stdout.write(f"  does not hold: {v}\n")
    return EXIT_OK if res.holds else EXIT_FAILS
