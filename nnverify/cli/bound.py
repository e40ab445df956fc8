"""``nnverify bound SYSTEM_FILE [--problem consensus|formation] [--json] [--initial-error r] [--period h]``.

Prints the paper's bound, the proven corrected bound and the certified enclosure of the worst
case over the invariant set Psi. Exit 1 iff ``paper_bound_holds`` is false (the certified
worst case exceeds the paper's bound), 0 otherwise, 2 on bad input (SPEC section 4).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from nnverify.errors import InvalidInput
from nnverify.cli.common import EXIT_BAD_INPUT, EXIT_FAILS, EXIT_OK, emit_json, fmt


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
        from nnverify.bounds.consensus import consensus_bounds

        return consensus_bounds(S, mode=args.mode, period=args.period).as_json()
    try:
        from nnverify.bounds.formation import formation_bounds
    except ImportError:
        raise _Unavailable("formation bounds not available in this installation "
                           "(nnverify.bounds.formation is missing)") from None
    if args.initial_error is not None and not (math.isfinite(args.initial_error) and args.initial_error > 0):
        raise InvalidInput(f"--initial-error must be a finite number > 0, got {args.initial_error!r}")
    rep = formation_bounds(S, initial_error=args.initial_error, period=args.period)
    return rep.as_json() if hasattr(rep, "as_json") else dict(rep)


class _Unavailable(Exception):
    pass


def _version() -> str:
    from nnverify import __version__

    return __version__


def _a1_failures(S: Any) -> list[int]:
    """Agents whose action set fails (A1), decided exactly (each distinct set checked once)."""
    from nnverify.bounds.cells_ball import a1_holds_ball
    from nnverify.geometry.assumption import check_a1

    verdict: dict[int, bool] = {}
    failing = []
    for i, U in enumerate(S.action_sets):
        if id(U) not in verdict:
            # algebraic sets: a ball-arithmetic proof of (A1) first (exact symbolic simplex takes minutes);
            # 'not proven' falls back on the exact decision
            proven = U.arithmetic == "algebraic" and a1_holds_ball(U.sympy_points(), U.points)
            verdict[id(U)] = proven or check_a1(U, margin=False).holds
        if not verdict[id(U)]:
            failing.append(i)
    return failing


def run(args: argparse.Namespace) -> int:
    from nnverify.loop.system import load_system

    S = load_system(args.system)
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
                       "version": _version()})
        sys.stderr.write(f"nnverify: {msg}\n")
        return EXIT_FAILS
    try:
        out = _payload(args, S)
    except _Unavailable as exc:
        sys.stderr.write(f"nnverify: error: {exc}\n")
        return EXIT_BAD_INPUT
    holds = out.get("paper_bound_holds")
    if args.json:
        emit_json(out)
    else:
        _human(out, args.system)
    return EXIT_FAILS if holds is False else EXIT_OK


def _human(out: dict[str, Any], path: str) -> None:
    wc = out.get("worst_case") or {}
    lines = [
        f"{path}: {out['problem']} bounds, N = {out['agents']} agents, M = {out['edges']} edges, m = {out['dimension']}",
        f"  lambda_2                 {fmt(out.get('lambda2'))}",
        f"  delta_i                  {', '.join(fmt(d, 4) for d in out.get('delta_i', []))}",
        f"  paper bound              {fmt(out.get('paper_bound'))}",
        f"  corrected bound          {fmt(out.get('corrected_bound'))}"
        + ("" if out.get("corrected_bound") is not None else f"  ({out.get('corrected_reason')})"),
        f"  worst case over Psi      [{fmt(wc.get('lower'))}, {fmt(wc.get('upper'))}]"
        + (f"  via {out['worst_case_method']}, gap {fmt(out.get('worst_case_gap'), 4)}" if out.get("worst_case_method") else "")
        + ("" if wc.get("upper") is not None else f"  ({wc.get('reason')})"),
    ]
    sd = out.get("sampled_data")
    if sd is not None:
        lines.append(f"  sampled data, h = {sd['period']:g}   limsup <= {fmt(sd.get('upper'))}  ({sd.get('method')}"
                     + (f"; {sd['reason']}" if sd.get("reason") else "") + ")")
    holds = out.get("paper_bound_holds")
    verdict = {True: "holds (certified upper <= paper bound)",
               False: "VIOLATED (a state in Psi, checked exactly, exceeds the paper bound)",
               None: "undecided (the enclosure straddles the paper bound)"}[holds]
    lines.append(f"  paper bound              {verdict}")
    sys.stdout.write("\n".join(lines) + "\n")
