"""``nnverify montecarlo``: the paper's Monte Carlo study (section IV), or one for your system.

Exit codes (SPEC section 4): 0 when no sample contradicts a bound; 1 when some sample's final
error exceeds a bound, or a certified worst case over Psi (its lower end, backed by an exactly
checked witness) exceeds the paper's bound, or the bounds cannot be computed (an action set fails
(A1)); 2 bad input.
"""

from __future__ import annotations

import argparse
import sys

from nnverify import __version__
from nnverify.cli.common import EXIT_FAILS, EXIT_OK, emit_json, fmt, show_progress
from nnverify.cli.shared_study import add_study_arguments, study_problems, study_source
from nnverify.study.montecarlo import run_montecarlo
from nnverify.study.result import violations


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--problem", choices=["consensus", "formation", "both"], default="both",
                        help="which study to run (default: both)")
    add_study_arguments(parser)
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.add_argument("--curves", action="store_true", help="include every sample's error curve in the JSON")
    parser.add_argument("--no-per-sample", action="store_true", help="omit the per-sample list from the JSON")


def run(args: argparse.Namespace) -> int:

    system = study_source(args)
    problems = study_problems(args.problem, system)
    results = {}
    for p in problems:
        results[p] = run_montecarlo(
            p, samples=args.samples, seed=args.seed, workers=args.workers, system=system,
            t_end=args.t_end, grid_points=args.grid_points, bounds=not args.no_bounds,
            progress=show_progress(args) and args.samples >= 20,
        )
    bad = {p: violations(r.counts) for p, r in results.items()}
    if args.json:
        emit_json({
            "seed": args.seed,
            "samples": args.samples,
            "version": __version__,
            "workers": args.workers,
            "problems": list(results),
            "holds": not any(bad.values()),
            "studies": {p: r.as_json(curves=args.curves, per_sample=not args.no_per_sample)
                        for p, r in results.items()},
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
