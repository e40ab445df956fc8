"""``nnverify check ACTIONS_FILE [--json] [--solver auto|highs|cvxpy]`` (SPEC section 4).

Verifies one action set: assumption (A1) with its margin and exact certificate
(:mod:`nnverify.geometry.assumption`), and delta of (eq:bndVoronoi)/(eq:defCv) with the vertices of the
Voronoi cell V_U(0) (:mod:`nnverify.geometry.voronoi`).  Every certificate is re-verified exactly before
anything is printed.  Exit 0 iff (A1) holds, 1 if it fails, 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from nnverify.cli.common import EXIT_FAILS, EXIT_OK, emit_json, fmt, show_progress
from nnverify.numbers.surd import exact_text
from nnverify.progress import phase
from nnverify import __version__
from nnverify.geometry.actionset import load_action_set
from nnverify.geometry.assumption import check_a1, verify_a1
from nnverify.geometry.voronoi import verify_delta_certificate
from nnverify.geometry.voronoi import delta


def add_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="ACTIONS_FILE", help="action-set file (SPEC section 2)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout (SPEC keys)")
    parser.add_argument("--solver", choices=["auto", "highs", "cvxpy"], default="auto",
                        help="LP solver guiding the exact (A1) decision (default auto = highs)")


def _field_str(obj: Any, name: str) -> str | None:
    """The text of an exact result field (its sympy form), without importing sympy when the
    field holds a deferred closed form whose text is decidable directly."""
    return exact_text(obj, name)


def analyse(path: str, *, solver: str = "auto") -> tuple[dict[str, Any], Any]:
    """Run the check and return (SPEC payload, details for the human summary)."""

    U = load_action_set(path)
    r = check_a1(U, solver=solver)
    verify_a1(U, r, raise_on_failure=True)
    payload: dict[str, Any] = {
        "dimension": U.dimension,
        "size": U.size,
        "a1": bool(r.holds),
        "a1_margin": float(r.margin),
        "spanning_subset": sorted(r.spanning_subset_input) if r.holds else None,
        "separating_direction": None if r.holds else [float(c) for c in r.separating_direction],
        "delta": None,
        "delta_exact": None,
        "argmax_vertex": None,
        "cell_vertices": None,
        "version": __version__,
        "name": U.name,
        "file": str(path),
        "arithmetic": U.arithmetic,
        "input_points": sum(len(ix) for ix in U.input_indices),
        "a1_margin_exact": _field_str(r, "margin_exact"),
        "a1_certified": True,
        "delta_certified": None,
    }
    d = None
    if r.holds:

        d = delta(U, exact=True)
        verify_delta_certificate(U, d.certificate)  # raises NotCertified if it does not re-verify
        payload.update(
            delta=float(d.value),
            delta_exact=_field_str(d, "exact"),
            argmax_vertex=[float(c) for c in d.argmax],
            cell_vertices=[[float(c) for c in v] for v in d.vertices],
            delta_certified=True,
        )
    return payload, (U, r, d)


def _vec(v) -> str:
    return "(" + ", ".join(fmt(float(c)) for c in v) + ")"


def _summary(p: dict[str, Any]) -> str:
    lines = [f"nnverify check {p['file']}" + (f"  ({p['name']})" if p["name"] else "")]
    dup = p["input_points"] - p["size"]
    lines.append(f"  actions   : {p['size']} distinct" + (f" ({dup} duplicate(s) merged)" if dup else "")
                 + f", dimension m = {p['dimension']}, {p['arithmetic']} arithmetic")
    if p["a1"]:
        lines.append("  (A1)      : HOLDS  - 0 is in the interior of conv(U) [exact certificate re-verified]")
        lines.append(f"  margin    : {fmt(p['a1_margin'])}  (exact {p['a1_margin_exact']})"
                     "  radius of the largest ball around 0 inside conv(U)")
        lines.append(f"  spanning  : input actions {p['spanning_subset']} (inclusion-minimal V, 0 in int conv V)")
        lines.append(f"  delta     : {fmt(p['delta'])}  (exact {p['delta_exact']})  max ||x|| over the Voronoi cell V_U(0)"
                     " [certificate re-verified]")
        lines.append(f"  attained  : at the vertex {_vec(p['argmax_vertex'])}")
        lines.append(f"  V_U(0)    : {len(p['cell_vertices'])} vertices")
    else:
        lines.append("  (A1)      : FAILS  - 0 is not in the interior of conv(U) [exact certificate re-verified]")
        lines.append(f"  direction : c = {_vec(p['separating_direction'])} has <c, u> <= 0 for every action u,")
        lines.append("              so V_U(0) is unbounded (delta does not exist) and the margin is 0")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    with phase("check: (A1) and delta, exactly", enabled=show_progress(args)):
        payload, _ = analyse(args.file, solver=args.solver)
    if args.json:
        emit_json(payload)
    else:
        sys.stdout.write(_summary(payload))
    return EXIT_OK if payload["a1"] else EXIT_FAILS
