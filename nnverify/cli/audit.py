"""``nnverify audit [--json] [--quick] [--seed S] [--only ID] [--explain ID]``: decide every claim.

``--explain ID`` prints that claim's card (the paper's sentence and label, verdict, severity,
evidence, the counterexample and its standalone confirmation script) instead of the table.
Exit 1 if any claim fails as the paper states it, or if some obligation could not be decided
(a defect of the audit, e.g. an unrealisable instance or a script that does not confirm); 0
otherwise (SPEC section 4).
"""

from __future__ import annotations

import argparse
import sys
import textwrap

from nnverify.audit.run import run_audit
from nnverify.cli.common import EXIT_FAILS, EXIT_INTERNAL, EXIT_OK, emit_json, show_progress
from nnverify.errors import InvalidInput
from nnverify.progress import phase
from nnverify.report.doc import typeset


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.add_argument("--quick", action="store_true", help="shorter searches (well under 30 s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the searches (default 0)")
    parser.add_argument("--only", action="append", default=None, metavar="ID",
                        help="run only this claim (and its steps); repeatable")
    parser.add_argument("--explain", default=None, metavar="ID",
                        help="print the claim card of ID (decides only ID unless --only is given)")


def run(args: argparse.Namespace) -> int:
    if args.seed < 0:
        raise InvalidInput(f"--seed must be >= 0, got {args.seed}")
    only = args.only or ([args.explain] if args.explain else None)
    with phase("audit" + (" (quick)" if args.quick else ""), enabled=show_progress(args)):
        res = run_audit(seed=args.seed, quick=args.quick, only=only)
    if args.explain:
        if args.explain in res.errors:
            sys.stdout.write(f"{args.explain}: could not be decided: {res.errors[args.explain]}\n")
            return EXIT_INTERNAL
        text = res.explain(args.explain)
        if args.json:
            emit_json(res.cards[args.explain])
        else:
            # one notation (Unicode: ‖z‖, ≤, δ, λ₂) in the card; the script is printed verbatim
            head, sep, script = text.partition("\nconfirmation script")
            sys.stdout.write("\n".join(typeset(ln) for ln in head.split("\n")) + sep + script + "\n")
        return EXIT_FAILS if (args.explain in res.failed) else EXIT_OK
    if args.json:
        emit_json(res.as_json())
    else:
        _table(res)
    if res.errors:  # an obligation raised: a defect of nnverify or of proofs/, not a verdict (SPEC: 4)
        sys.stderr.write(f"nnverify: internal error: {len(res.errors)} claim(s) could not be decided "
                         f"({', '.join(sorted(res.errors))}); please report it\n")
        return EXIT_INTERNAL
    return EXIT_FAILS if res.failed else EXIT_OK


def _table(res) -> None:
    out = [f"{'claim':<26} {'verdict':<12} {'severity':<11} {'time':>7}  condition / counterexample / method"]
    out.append("-" * 100)
    for v in res.claims:
        star = "*" if v.id in res.paper_ids else " "
        extra = v.condition if v.verdict == "holds-under" else v.method
        if v.counterexample:
            n = v.counterexample.get("agents")
            if n is not None:
                extra = f"counterexample with {n} agents; " + str(v.method)
        text = textwrap.shorten(str(extra), width=60, placeholder="...")
        sev = res.severity(v.id) or "-"
        out.append(f"{star}{v.id:<25} {v.verdict:<12} {sev:<11} {res.seconds.get(v.id, 0):6.1f}s  {text}")
    for k, e in res.errors.items():
        out.append(f" {k:<25} {'ERROR':<12} {'-':<11} {res.seconds.get(k, 0):6.1f}s  {textwrap.shorten(e, 60)}")
    out.append("-" * 120)
    false = res.false_theorems
    out.append("* = numbered result of the paper. " + (
        f"Stated results that are false: {', '.join(false)}." if false else "No stated result is false.")
        + " `nnverify audit --explain ID` prints a claim's card and confirmation script.")
    out.append(f"seed {res.seed}{' (quick)' if res.quick else ''}; total {sum(res.seconds.values()):.1f} s")
    sys.stdout.write("\n".join(out) + "\n")
