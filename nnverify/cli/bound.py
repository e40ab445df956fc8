"""``nnverify bound SYSTEM_FILE [--problem consensus|formation] [--json] [--initial-error r] [--period h]``.

Prints the paper's bound, the proven corrected bound and the certified enclosure of the worst
case over the invariant set Psi. Exit 1 iff ``paper_bound_holds`` is false (the certified
worst case exceeds the paper's bound) or an action set fails (A1); 3 when the paper's bound is
defined but the enclosure contains it (undecided: ``undecided_reason`` in the JSON); 0
otherwise (also when the paper's bound is undefined for the system); 2 on bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from nnverify import __version__
from nnverify.bounds.cells_ball import a1_holds_ball
from nnverify.bounds.consensus import consensus_bounds
from nnverify.bounds.formation import formation_bounds
from nnverify.cli.common import (
    EXIT_FAILS,
    EXIT_OK,
    EXIT_UNDECIDED,
    emit_json,
    fmt,
    show_progress,
)
from nnverify.errors import InvalidInput
from nnverify.progress import phase
from nnverify.geometry.assumption import check_a1, verify_a1
from nnverify.loop.system import load_system


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("system", metavar="SYSTEM_FILE", help="system file (SPEC section 3)")
    parser.add_argument("--problem", choices=["consensus", "formation"], default="consensus",
                        help="which closed loop to bound (default: consensus)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")
    parser.add_argument("--initial-error", type=float, default=None, metavar="r",
                        help="formation: radius r of the sublevel set {||e|| <= r} (default ||e(x0)||)")
    parser.add_argument("--mode", choices=["auto", "fast", "sdp", "exact"], default="auto",
                        help="consensus worst-case engine (default auto)")
    parser.add_argument("--period", type=float, default=None, metavar="h",
                        help="also bound limsup of the error for the zero-order-hold loop with sampling period h "
                             "(adds 'sampled_data')")


def _payload(args: argparse.Namespace, S: Any) -> dict[str, Any]:
    if args.period is not None and not (math.isfinite(args.period) and args.period > 0):
        raise InvalidInput(f"--period must be a finite number > 0, got {args.period!r}")
    if args.problem == "consensus":
        return consensus_bounds(S, mode=args.mode, period=args.period).as_json()
    if args.initial_error is not None and not (math.isfinite(args.initial_error) and args.initial_error > 0):
        raise InvalidInput(f"--initial-error must be a finite number > 0, got {args.initial_error!r}")
    return formation_bounds(S, initial_error=args.initial_error, period=args.period).as_json()


def _a1_failures(S: Any) -> list[int]:
    """Agents whose action set fails (A1), decided exactly (each distinct set checked once)."""
    verdict: dict[int, bool] = {}
    failing = []
    for i, U in enumerate(S.action_sets):
        if id(U) not in verdict:
            # algebraic sets: a ball-arithmetic proof of (A1) first (exact symbolic simplex takes minutes);
            # 'not proven' falls back on the exact decision
            proven = U.arithmetic == "algebraic" and a1_holds_ball(U.field_points(), U.points)
            if not proven:
                res = check_a1(U, margin=False)
                verify_a1(U, res, raise_on_failure=True)  # the verdict decides exit 1: re-checked independently
                proven = res.holds
            verdict[id(U)] = proven
        if not verdict[id(U)]:
            failing.append(i)
    return failing


def run(args: argparse.Namespace) -> int:
    S = load_system(args.system)
    if args.problem == "formation" and S.x0 is None and args.initial_error is None:
        raise InvalidInput(f"{args.system}: formation bounds hold on the sublevel set ||e|| <= r; give the initial "
                           "state x0 in the file or the radius with --initial-error r")
    with phase("bound: (A1) of the action sets", enabled=show_progress(args)):
        failing = _a1_failures(S)
    if failing:
        # SPEC: exit 1 when the analysis ran and something does not hold, e.g. (A1) fails; the
        # Voronoi cells are then unbounded and no bound of the paper applies
        msg = (f"{args.system}: (A1) fails for the action set of agent(s) {failing}: their Voronoi cells "
               "V_U(0) are unbounded, so delta_i and every bound are undefined")
        if args.json:
            emit_json({"problem": args.problem, "agents": S.n_agents, "edges": S.n_edges, "dimension": S.dimension,
                       "lambda2": None, "delta_i": None, "paper_bound": None, "corrected_bound": None,
                       "corrected_reason": "(A1) fails", "worst_case": {"lower": None, "upper": None,
                                                                       "reason": "(A1) fails"},
                       "witness": None, "paper_bound_holds": None, "a1_fails_for_agents": failing,
                       "version": __version__})
        sys.stderr.write(f"nnverify: {msg}\n")
        return EXIT_FAILS
    with phase(f"bound: {args.problem} worst case over Psi", enabled=show_progress(args)):
        out = _payload(args, S)
    holds = out.get("paper_bound_holds")
    undecided = holds is None and out.get("paper_bound") is not None
    if undecided:  # SPEC exit 3: the JSON says why; worst_case is the certified enclosure
        out["undecided_reason"] = _verdict(out)
    if args.json:
        emit_json(out)
    else:
        _human(out, args.system)
    if holds is False:
        return EXIT_FAILS
    return EXIT_UNDECIDED if undecided else EXIT_OK


def _verdict(out: dict[str, Any]) -> str:
    """The last line: what the enclosure says about the paper's bound, in plain words."""
    holds = out.get("paper_bound_holds")
    if out.get("paper_bound") is None:
        why = out.get("paper_reason")
        return "not applicable: the paper's bound is undefined for this system" + (f" ({why})" if why else "")
    if holds is True:
        return "holds (certified upper <= paper bound)"
    if holds is False:
        return "VIOLATED (a state in Psi, checked exactly, exceeds the paper bound)"
    wc = out.get("worst_case") or {}
    if wc.get("upper") is None:
        return "undecided (no certified upper end of the worst case" + (f": {wc['reason']}" if wc.get("reason") else "") + ")"
    return (f"undecided (the certified worst case [{fmt(wc.get('lower'))}, {fmt(wc.get('upper'))}] contains "
            f"the paper bound {fmt(out.get('paper_bound'))})")


def _human(out: dict[str, Any], path: str) -> None:
    wc = out.get("worst_case") or {}
    paper = fmt(out.get("paper_bound")) if out.get("paper_bound") is not None else "undefined" + (
        f"  ({out['paper_reason']})" if out.get("paper_reason") else "")
    lines = [
        f"{path}: {out['problem']} bounds, N = {out['agents']} agents, M = {out['edges']} edges, m = {out['dimension']}",
        f"  lambda_2                 {fmt(out.get('lambda2'))}",
        f"  delta_i                  {', '.join(fmt(d, 4) for d in out.get('delta_i', []))}",
        f"  paper bound              {paper}",
        f"  corrected bound          {fmt(out.get('corrected_bound'))}"
        + ("" if out.get("corrected_bound") is not None else f"  ({out.get('corrected_reason')})"),
        f"  worst case over Psi      [{fmt(wc.get('lower'))}, {fmt(wc.get('upper'))}]"
        + (f"  via {out['worst_case_method']}, gap {fmt(out.get('worst_case_gap'), 4)}" if out.get("worst_case_method") else "")
        + ("" if wc.get("upper") is not None else f"  ({wc.get('reason')})"),
        f"  verdict                  {_verdict(out)}",
    ]
    sd = out.get("sampled_data")
    if sd is not None:
        lines.insert(-1, f"  sampled data, h = {sd['period']:g}   limsup <= {fmt(sd.get('upper'))}  ({sd.get('method')}"
                     + (f"; {sd['reason']}" if sd.get("reason") else "") + ")")
    sys.stdout.write("\n".join(lines) + "\n")
