"""``nnverify sweep``: a grid of small consensus studies (N, graph, set scales, set shapes).

Writes the table (``sweep.md``, ``sweep.json``) and the figures of bound tightness and
exceedances into ``--out`` (default ``reports/sweep``); ``--json`` prints the JSON on stdout.
``--scheduler ADDRESS`` runs the cells on an existing Dask cluster. Exit codes (SPEC section 4):
0 no sample contradicts a bound, 1 some cell has one (the montecarlo rule), 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack

from nnverify.cli.common import EXIT_FAILS, EXIT_OK, emit_json, show_progress
from nnverify.cli.shared_study import (
    _positive_int,
    _seed,
    add_scheduler_arguments,
    study_executor,
)
from nnverify.study.sweep import (
    DEFAULT_N,
    DISTRIBUTIONS,
    FAMILIES,
    SHAPES,
    WORST_CASE_MAX_AGENTS,
    run_sweep,
)
from nnverify.study.sweep_report import write_sweep


def _list(name: str, allowed: object = None, cast: type = str):
    def parse(text: str):
        items = [t.strip() for t in text.split(",") if t.strip()]
        try:
            vals = [cast(t) for t in items]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a comma-separated list of integers, got {text!r}") from None
        bad = [v for v in vals if allowed is not None and v not in allowed]  # type: ignore[operator]
        if not vals or bad:
            raise argparse.ArgumentTypeError(f"{name}: expected a comma-separated list of "
                                             f"{', '.join(map(str, allowed)) if allowed else 'values'}, got {text!r}")
        return vals
    return parse


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--n", type=_list("--n", cast=int), default=list(DEFAULT_N), metavar="N,N,...",
                        help=f"numbers of agents, 2..1000 (default {','.join(map(str, DEFAULT_N))})")
    parser.add_argument("--families", type=_list("--families", FAMILIES), default=list(FAMILIES),
                        metavar="F,...", help=f"graph families (default all: {','.join(FAMILIES)})")
    parser.add_argument("--deltas", type=_list("--deltas", DISTRIBUTIONS), default=list(DISTRIBUTIONS),
                        metavar="D,...", help="distributions of the set scales r_i (default equal,dirichlet)")
    parser.add_argument("--shapes", type=_list("--shapes", SHAPES), default=list(SHAPES), metavar="S,...",
                        help=f"action-set shapes (default {','.join(SHAPES)})")
    parser.add_argument("--samples", type=_positive_int("--samples"), default=2,
                        help="initial states per cell (default 2)")
    parser.add_argument("--seed", type=_seed, default=0, help="master seed (default 0)")
    parser.add_argument("--workers", type=_positive_int("--workers"), default=2,
                        help="worker processes (results do not depend on it; default 2)")
    parser.add_argument("--worst-case-max-agents", type=int, default=WORST_CASE_MAX_AGENTS, metavar="N",
                        help=f"above this N, paper and corrected bounds only (default {WORST_CASE_MAX_AGENTS})")
    parser.add_argument("--out", metavar="DIR", default="reports/sweep", help="output folder (default reports/sweep)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_scheduler_arguments(parser)


def run(args: argparse.Namespace) -> int:
    with ExitStack() as stack:
        res = run_sweep(args.n, families=args.families, distributions=args.deltas, shapes=args.shapes,
                        samples=args.samples, seed=args.seed, workers=args.workers,
                        executor=study_executor(args, stack), worst_case_max_agents=args.worst_case_max_agents,
                        progress=show_progress(args))
    paths = write_sweep(res, args.out)
    if args.json:
        emit_json(res.as_json() | {"files": {k: str(v) for k, v in paths.items()}})
    else:
        sys.stdout.write(f"sweep: {len(res.cells)} cells x {res.samples} samples in {res.seconds:.1f} s; "
                         f"wrote {paths['markdown']}, {paths['json']}, {paths['tightness']}, {paths['exceedances']}\n")
        for c in res.cells:
            for v in c.violations:
                sys.stdout.write(f"  N={c.n_agents} {c.family} {c.distribution} {c.shape}: does not hold: {v}\n")
    return EXIT_OK if res.holds else EXIT_FAILS
