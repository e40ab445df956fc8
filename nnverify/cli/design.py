"""``nnverify design`` (SPEC section 4): synthesise certified action sets and budgets.

* ``--dimension m --cardinality p [--max-norm R] [--include FILE] [--symmetric]``: an action set
  minimising delta / margin (:func:`nnverify.design_action_set`); exit 0 when certified.
* ``--system FILE --target-error eps [--problem consensus|formation] [--cost sum|max]``: per-agent
  scales (:func:`nnverify.design_budgets`); exit 0 when the certified worst case is <= eps.
* ``--pareto``: with ``--dimension``, delta / margin against p = m + 1 .. 32 (``--max-p``); with
  ``--system``, the error-vs-cost frontier; ``--figure PNG`` writes the figure.
Exit 3 when a design could not be certified exactly (the JSON says why).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from nnverify import __version__
from nnverify.cli.common import EXIT_FAILS, EXIT_OK, emit_json, fmt
from nnverify.design.budget import design_budgets
from nnverify.design.pareto import pareto_budget, pareto_ratio, plot_pareto, ratio_table
from nnverify.design.single import design_action_set
from nnverify.errors import InvalidInput, NotCertified
from nnverify.loop.system_file import load_system

EXIT_UNDECIDED = 3


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dimension", type=int, metavar="m", help="dimension m of the actions")
    parser.add_argument("--cardinality", type=int, metavar="p", help="number p of nonzero actions (kept ones included)")
    parser.add_argument("--max-norm", default=None, metavar="R", help="norm R of the designed actions (rational; default 1)")
    parser.add_argument("--include", default=None, metavar="FILE", help="action-set file of actions that must be kept")
    parser.add_argument("--symmetric", action="store_true", help="centrally symmetric set U = -U")
    parser.add_argument("--seed", type=int, default=0, help="seed of the multi-start search (default 0)")
    parser.add_argument("--starts", type=int, default=4, help="random starts besides the known designs (default 4)")
    parser.add_argument("--iterations", type=int, default=1000, help="gradient steps per start (default 1000)")
    parser.add_argument("--system", default=None, metavar="FILE", help="system file: design per-agent budgets")
    parser.add_argument("--target-error", type=float, default=None, metavar="eps", help="largest certified worst-case error")
    parser.add_argument("--problem", choices=["consensus", "formation"], default="consensus")
    parser.add_argument("--cost", choices=["sum", "max"], default="sum", help="fineness cost sum_i 1/delta_i or max_i")
    parser.add_argument("--weights", default=None, metavar="w1,w2,..",
                        help="--system: per-agent cost weights w_i (cost w_i / delta_i; default all 1)")
    parser.add_argument("--initial-error", type=float, default=None, metavar="r", help="formation: r (default ||e(x0)||)")
    parser.add_argument("--period", type=float, default=None, metavar="h",
                        help="--system: certify the sampled-data (zero-order-hold, period h) bound instead")
    parser.add_argument("--pareto", action="store_true", help="trade-off curve instead of one design")
    parser.add_argument("--max-p", type=int, default=32, help="--pareto: largest p (default 32)")
    parser.add_argument("--figure", default=None, metavar="PNG", help="--pareto: write the figure here")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _single_payload(r) -> dict[str, Any]:
    lb = r.lower_bound
    return {
        "actions": r.actions, "delta": r.delta, "margin": r.margin, "ratio": r.ratio,
        "certified": r.certified, "lower_bound": None if lb is None else lb.value,
        "optimal": r.optimal, "dimension": r.dimension, "cardinality": r.cardinality,
        "max_norm": str(r.max_norm), "symmetric": r.symmetric, "kept": r.kept,
        "delta_exact": str(r.delta_exact), "margin_exact": str(r.margin_exact),
        "ratio_exact": str(r.ratio_exact),
        "lower_bound_exact": None if lb is None or lb.exact is None else str(lb.exact),
        "lower_bound_method": None if lb is None else lb.method, "gap": r.gap,
        "source": r.source, "float_ratio": r.float_ratio, "seed": r.seed, "starts": r.starts,
        "iterations": r.iterations, "notes": r.notes, "version": __version__,
    }


def _single_summary(p: dict[str, Any]) -> str:
    tags = [p["source"]] + (["symmetric"] if p["symmetric"] else []) + ([f"{p['kept']} kept"] if p["kept"] else [])
    head = f"nnverify design: {p['cardinality']} actions of norm {p['max_norm']} in R^{p['dimension']}"
    lines = [f"{head} ({', '.join(tags)})"]
    for a in p["actions"][1:]:
        lines.append("  u = (" + ", ".join(a) + ")")
    lines.append(f"  delta     : {fmt(p['delta'])}  (exact {p['delta_exact']})  [certificate re-verified]")
    lines.append(f"  margin    : {fmt(p['margin'])}  (exact {p['margin_exact']})  [certificate re-verified]")
    lines.append(f"  ratio     : {fmt(p['ratio'], 10)}  delta / margin")
    if p["lower_bound"] is not None:
        which = " containing the kept ones" if p["lower_bound_method"] == "kept-arcs" else ""
        lines.append(f"  bound     : ratio >= {fmt(p['lower_bound'], 10)} for every set of {p['cardinality']} actions"
                     f" of one norm{which} ({p['lower_bound_method']} bound, proven)")
    lines.append("  optimal   : " + ("YES (the value meets the proven lower bound exactly)" if p["optimal"]
                                     else f"not proven (gap <= {fmt(p['gap'])})" if p["gap"] is not None else "not proven"))
    return "\n".join(lines) + "\n"


def _system_payload(r) -> dict[str, Any]:
    return {"system": r.system_json, "target_error": r.target, "problem": r.problem, "cost": r.cost,
            "certified_upper": r.certified_upper, "holds": r.certified_upper <= r.target,
            "scales": [str(s) for s in r.scales], "delta_i": r.delta_i, "convex_start": r.convex_start,
            "rounds": r.rounds, "certificate": r.report.as_json(), "notes": r.notes, "version": __version__}


def _weights(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise InvalidInput(f"--weights must be comma-separated numbers, got {text!r}") from None


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except NotCertified as exc:
        payload = {"certified": False, "reason": str(exc), "version": __version__}
        emit_json(payload) if args.json else sys.stderr.write(f"nnverify design: not certified: {exc}\n")
        return EXIT_UNDECIDED


def _run(args: argparse.Namespace) -> int:
    if args.system is not None:
        S = load_system(args.system)
        if args.pareto:
            curve = pareto_budget(S, problem=args.problem, initial_error=args.initial_error)
            if args.figure:
                plot_pareto(curve, path=args.figure)
            payload = {"pareto": curve.rows, "kind": curve.kind, "figure": args.figure, "version": __version__}
            emit_json(payload) if args.json else sys.stdout.write(ratio_table(curve) + "\n")
            return EXIT_OK
        if args.target_error is None:
            raise InvalidInput("--system needs --target-error eps (or --pareto)")
        r = design_budgets(S, args.target_error, problem=args.problem, cost=args.cost,
                           weights=_weights(args.weights), initial_error=args.initial_error, period=args.period)
        payload = _system_payload(r)
        if args.json:
            emit_json(payload)
        else:
            sys.stdout.write(f"nnverify design --system {args.system}: certified worst case "
                             f"{fmt(r.certified_upper)} <= target {fmt(r.target)}\n  delta_i: "
                             + ", ".join(fmt(d) for d in r.delta_i) + "\n")
        return EXIT_OK if payload["holds"] else EXIT_FAILS
    if args.dimension is None:
        raise InvalidInput("design needs --dimension m (with --cardinality p or --pareto) or --system FILE")
    if args.pareto:
        curve = pareto_ratio(args.dimension, max_p=args.max_p, seed=args.seed,
                             starts=args.starts, iterations=args.iterations)
        if args.figure:
            plot_pareto(curve, path=args.figure)
        if args.json:
            emit_json({"pareto": curve.rows, "dimension": curve.dimension, "figure": args.figure,
                       "seed": args.seed, "version": __version__})
        else:
            sys.stdout.write(ratio_table(curve) + "\n")
        return EXIT_OK
    if args.cardinality is None:
        raise InvalidInput("design needs --cardinality p with --dimension m")
    r = design_action_set(args.dimension, args.cardinality, max_norm=args.max_norm, include=args.include,
                          symmetric=args.symmetric, seed=args.seed, starts=args.starts,
                          iterations=args.iterations)
    payload = _single_payload(r)
    emit_json(payload) if args.json else sys.stdout.write(_single_summary(payload))
    return EXIT_OK
