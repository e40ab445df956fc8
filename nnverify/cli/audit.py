"""``nnverify audit [--json] [--quick] [--seed S]``: decide every claim of the paper.

Exit 1 if any of the paper's numbered results (lemma1..prop2) fails as the paper states it, or
if some obligation could not be decided; 0 otherwise (SPEC section 4).
"""

from __future__ import annotations

import argparse
import sys
import textwrap

from nnverify.audit.run import run_audit
from nnverify.cli.common import EXIT_FAILS, EXIT_OK, emit_json, show_progress
from nnverify.errors import InvalidInput
from nnverify.progress import phase


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.add_argument("--quick", action="store_true", help="shorter searches (well under 30 s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the searches (default 0)")
    parser.add_argument("--only", action="append", default=None, metavar="ID",
                        help="run only this claim (and its steps); repeatable")


def run(args: argparse.Namespace) -> int:
    if args.seed < 0:
        raise InvalidInput(f"--seed must be >= 0, got {args.seed}")
    with phase("audit" + (" (quick)" if args.quick else ""), enabled=show_progress(args)):
        res = run_audit(seed=args.seed, quick=args.quick, only=args.only)
    if args.json:
        emit_json(res.as_json())
    else:
        _table(res)
    return EXIT_FAILS if (res.paper_claims_fail or res.errors) else EXIT_OK


def _table(res) -> None:
    out = [f"{'claim':<22} {'verdict':<12} {'time':>7}  method / condition / counterexample"]
    out.append("-" * 100)
    for v in res.claims:
        star = "*" if v.id in res.paper_ids else " "
        extra = v.condition if v.verdict == "holds-under" else v.method
        if v.counterexample:
            g = v.counterexample.get("graph")
            if isinstance(g, dict):
                extra = f"counterexample on a graph with {g.get('agents')} agents; " + str(v.method)
        text = textwrap.shorten(str(extra), width=70, placeholder="...")
        out.append(f"{star}{v.id:<21} {v.verdict:<12} {res.seconds.get(v.id, 0):6.1f}s  {text}")
    for k, e in res.errors.items():
        out.append(f" {k:<21} {'ERROR':<12} {res.seconds.get(k, 0):6.1f}s  {textwrap.shorten(e, 70)}")
    out.append("-" * 100)
    fails = res.paper_claims_fail
    out.append("* = numbered result of the paper. " + (
        f"Fails as stated: {', '.join(fails)}." if fails else "No numbered result fails as stated."))
    out.append(f"seed {res.seed}{' (quick)' if res.quick else ''}; total {sum(res.seconds.values()):.1f} s")
    sys.stdout.write("\n".join(out) + "\n")
