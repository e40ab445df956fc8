"""``nnverify montecarlo``: the paper's Monte Carlo study (section IV), or one for your system.

Exit codes (SPEC section 4): 0 when no sample contradicts a bound; 1 when some sample's final
error exceeds a bound, or a certified worst case over Psi (its lower end, backed by an exactly
checked witness) exceeds the paper's bound, or the bounds cannot be computed (an action set fails
(A1)); 2 bad input (including a ``--scheduler`` that cannot be reached).

A study split over jobs: ``--samples-range A:B --json`` runs samples A..B-1 (with the seeds they
have in the whole study) and adds a ``parts`` key; ``--merge PART.json ...`` merges such outputs
into the study they split, equal to the unsplit run field by field.
"""

from __future__ import annotations

import argparse
import json
import sys
from contextlib import ExitStack
from typing import Any

from nnverify import __version__
from nnverify.cli.common import EXIT_FAILS, EXIT_OK, emit_json, fmt, show_progress
from nnverify.cli.shared_study import add_study_arguments, study_executor, study_problems, study_source
from nnverify.errors import InvalidInput
from nnverify.io import read_text_file
from nnverify.study.montecarlo import run_montecarlo, run_part
from nnverify.study.parts import merge_parts
from nnverify.study.result import violations

#: Size cap of one part file of --merge (a part holds every sample's piecewise solution).
MAX_PART_BYTES = 1024 * 1024 * 1024


def _samples_range(text: str) -> tuple[int, int]:
    a, sep, b = text.partition(":")
    try:
        lo, hi = int(a), int(b)
    except ValueError:
        lo = hi = -1
    if not sep or lo < 0 or hi <= lo:
        raise argparse.ArgumentTypeError(f"--samples-range must be A:B with 0 <= A < B, got {text!r}")
    return lo, hi


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--problem", choices=["consensus", "formation", "both"], default="both",
                        help="which study to run (default: both)")
    add_study_arguments(parser)
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.add_argument("--curves", action="store_true", help="include every sample's error curve in the JSON")
    parser.add_argument("--no-per-sample", action="store_true", help="omit the per-sample list from the JSON")
    parser.add_argument("--samples-range", metavar="A:B", type=_samples_range, default=None,
                        help="run only samples A..B-1 of the --samples study (same seeds); with --json the "
                             "output is a part for --merge")
    parser.add_argument("--merge", metavar="PART", nargs="+", default=None,
                        help="merge the --json outputs of --samples-range runs into the whole study")
    parser.add_argument("--method", choices=["auto", "event", "sampled"], default="auto",
                        help="trajectories: event-driven (formation with the validated replay, certified per "
                             "sample; the default, 'auto') or sampled-data (zero-order hold, period --step)")
    parser.add_argument("--step", type=float, default=None,
                        help="sampling period h of --method sampled (default 0.01)")


def run(args: argparse.Namespace) -> int:

    parts: dict[str, Any] = {}
    if args.merge is not None:
        results = _merge(args)
    else:
        system = study_source(args)
        if args.samples_range is not None and args.samples_range[1] > args.samples:
            raise InvalidInput(f"--samples-range {args.samples_range[0]}:{args.samples_range[1]} ends after "
                               f"--samples {args.samples}")
        results = {}
        with ExitStack() as stack:
            executor = study_executor(args, stack)
            for p in study_problems(args.problem, system):
                kw = dict(samples=args.samples, seed=args.seed, workers=args.workers, system=system,
                          t_end=args.t_end, grid_points=args.grid_points, bounds=not args.no_bounds,
                          progress=show_progress(args) and args.samples >= 20, executor=executor,
                          method=args.method, step=args.step)
                if args.samples_range is None:
                    results[p] = run_montecarlo(p, **kw)
                else:
                    results[p], parts[p] = run_part(p, samples_range=args.samples_range, **kw)
    bad = {p: violations(r.counts) for p, r in results.items()}
    if args.json:
        emit_json({
            "seed": next(iter(results.values())).seed,
            "samples": next(iter(results.values())).samples,
            "version": __version__,
            "workers": next(iter(results.values())).workers,
            "problems": list(results),
            "holds": not any(bad.values()),
            "studies": {p: r.as_json(curves=args.curves, per_sample=not args.no_per_sample)
                        for p, r in results.items()},
            **({"samples_range": list(args.samples_range), "parts": parts} if parts else {}),
        })
    else:
        out = sys.stdout
        for p, r in results.items():
            c = r.counts
            out.write(f"{p}: {r.samples} samples ({r.source}), seed {r.seed}, {r.seconds:.1f} s, {r.method}\n")
            out.write(f"  reached Psi: {c['reached_psi']}/{r.samples}; max final {r.error_symbol}: "
                      f"{fmt(c['max_final_error'])}\n")
            out.write(f"  final error > paper bound: {c['final_exceeds_paper']}/{c['with_paper_bound']}; "
                      f"> corrected: {c['final_exceeds_corrected']}/{c['with_corrected_bound']}\n")
            out.write(f"  certified worst case > paper bound: {c['worst_lower_exceeds_paper']}/"
                      f"{c['with_worst_case_lower']} (max ratio {fmt(c['max_worst_lower_over_paper'])}); "
                      f"paper bound not certified (upper > paper): {c['worst_upper_exceeds_paper']}\n")
            for note in r.notes[:5]:
                out.write(f"  note: {note}\n")
            for v in bad[p]:
                out.write(f"  DOES NOT HOLD: {v}\n")
    return EXIT_FAILS if any(bad.values()) else EXIT_OK


def _merge(args: argparse.Namespace) -> dict[str, Any]:
    """problem -> merged MonteCarloResult from the ``parts`` of the --merge files."""
    by_problem: dict[str, list[tuple[str, Any]]] = {}
    for path in args.merge:
        try:
            doc = json.loads(read_text_file(path, max_bytes=MAX_PART_BYTES))
        except json.JSONDecodeError as exc:
            raise InvalidInput(f"{path}: not JSON ({exc})") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("parts"), dict) or not doc["parts"]:
            raise InvalidInput(f"{path}: no 'parts' (write it with nnverify montecarlo --samples-range A:B --json)")
        for p, part in doc["parts"].items():
            by_problem.setdefault(p, []).append((path, part))
    return {p: merge_parts([x for _, x in got], names=[f"{n} ({p})" for n, _ in got])
            for p, got in by_problem.items()}
