"""Whole-command fuzz timing: generated documents near the action-set format through `nnverify check`.

The Hypothesis suites (tests/test_fuzz_numbers.py, tests/test_cli_fuzz.py) assert the outcomes;
this benchmark measures what a unit test must not: the time of every single document. Each
document is written to a file and run in-process through the CLI's ``main(["check", FILE,
"--json"])``, exactly as a user's command, and timed on its own.

Recorded per run: the exit codes (SPEC: 0 holds, 1 fails, 2 bad input, 3 undecided, 4 internal
error), tracebacks on stderr, exit 2 on a document drawn from the grammar of valid coordinates
(a defect), and the slowest documents (target: none over 5 s).

Documents come from a seeded ``random.Random`` (not Hypothesis), so the same seed gives the same
10,000 documents on every machine.

    python benchmarks/bench_fuzz.py [--documents 10000] [--seed 0]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import random
import sys
import tempfile
import time
from pathlib import Path

from nnverify.cli.main import main

RESULTS = Path(__file__).with_name("results")
LIMIT_SECONDS = 5.0

_VALID_ATOMS = ["0", "1", "2", "3", "-1", "1/2", "-3/7", "0.25", "1e-3", "sqrt(2)", "sqrt(3)/2", "-sqrt(3)/2",
                "cbrt(2)", "sqrt(2+sqrt(3))", "pi", "E", "log(2)", "sin(1/2)", "sinh(1)", "cos(10^400)"]
_JUNK = ["", "(", ")", "^", "**", "x", "9^9^9", "2^(2^30)", "1e999999999", "nan", "inf", "--", "1/0", "sqrt(-1)",
         "oo", "zoo", "I", "exp(exp(exp(100)))", "1/3^(10^7)", "exp(-10^10)", "9^9^9//9^9^9", "-" * 5000 + "1",
         "+".join(["1"] * 20000), "1" * 5000, "'", "\\", "null", "1 2", "[1]", "{}"]


def _trig_polygon(rng: random.Random) -> list[list[str]]:
    """A regular p-gon of radius r rotated by a rational multiple of pi, as sin/cos strings."""
    p = rng.randint(3, 12)
    r = rng.choice(["1", "3", "1/7", "sqrt(2)"])
    k, q = rng.randint(0, 9), rng.randint(1, 12)
    rot = f"{k}*pi/{q}"
    pts = [[0, 0]]
    for j in range(p):
        ang = f"{rot} + 2*pi*{j}/{p}"
        pts.append([f"({r})*cos({ang})", f"({r})*sin({ang})"])
    return pts


def _valid_expr(rng: random.Random, depth: int = 0) -> str:
    if depth >= 2 or rng.random() < 0.5:
        return rng.choice(_VALID_ATOMS)
    op = rng.choice(["+", "-", "*"])
    return f"({_valid_expr(rng, depth + 1)}){op}({_valid_expr(rng, depth + 1)})"


def _valid_document(rng: random.Random) -> dict:
    kind = rng.random()
    if kind < 0.4:
        return {"actions": _trig_polygon(rng)}
    m = rng.choice([1, 2, 2, 2, 3])
    pts = [[0] * m] + [[_valid_expr(rng) for _ in range(m)] for _ in range(rng.randint(1, 6))]
    return {"actions": pts}


def _junk_leaf(rng: random.Random):
    return rng.choice([None, True, 1e308, -0.0, float("inf"), 10**4000, rng.choice(_JUNK), rng.choice(_VALID_ATOMS),
                       [], {}, "a" * rng.randint(0, 50)])


def _near_document(rng: random.Random) -> object:
    kind = rng.random()
    if kind < 0.5:
        doc = _valid_document(rng)
        pts = doc["actions"]
        i = rng.randrange(len(pts))
        if pts[i]:
            pts[i][rng.randrange(len(pts[i]))] = _junk_leaf(rng)
        return doc
    if kind < 0.7:
        return {"actions": [[_junk_leaf(rng) for _ in range(rng.randint(0, 3))] for _ in range(rng.randint(0, 4))]}
    if kind < 0.85:
        return {rng.choice(["action", "actions", "Actions", ""]): _junk_leaf(rng)}
    return _junk_leaf(rng)


def _run_one(path: Path) -> tuple[int, float, bool]:
    err = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main(["check", str(path), "--json"])
        except SystemExit as exc:  # argparse exits; main itself returns
            code = int(exc.code or 0)
    seconds = time.perf_counter() - t0
    return int(code), seconds, "Traceback" in err.getvalue()


def run(documents: int, seed: int) -> dict:
    rng = random.Random(seed)
    codes: dict[str, int] = {}
    valid_exit2: list[str] = []
    tracebacks: list[str] = []
    slowest: list[tuple[float, str]] = []
    over = 0
    total = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.json"
        for k in range(documents):
            valid = rng.random() < 0.5
            doc = _valid_document(rng) if valid else _near_document(rng)
            try:
                text = json.dumps(doc, allow_nan=True)
            except (ValueError, OverflowError):
                text = repr(doc)
            path.write_text(text)
            code, seconds, tb = _run_one(path)
            total += seconds
            codes[str(code)] = codes.get(str(code), 0) + 1
            short = text if len(text) <= 160 else text[:150] + f"... ({len(text)} chars)"
            if valid and code == 2:
                valid_exit2.append(short)
            if tb or code == 4:
                tracebacks.append(short)
            if seconds > LIMIT_SECONDS:
                over += 1
            slowest.append((seconds, short))
            slowest = sorted(slowest, reverse=True)[:5]
    return {"documents": documents, "seed": seed, "exit_codes": codes, "valid_exit2": valid_exit2,
            "tracebacks_or_exit4": tracebacks, "over_limit": over, "limit_seconds": LIMIT_SECONDS,
            "total_seconds": total, "mean_ms": 1000 * total / max(documents, 1),
            "slowest": [{"seconds": s, "document": d} for s, d in slowest]}


def render(res: dict, load: tuple[float, float, float]) -> str:
    lines = ["## Fuzz timing: generated documents through `nnverify check` (`bench_fuzz.py`)", "",
             f"{res['documents']:,} documents from a seeded generator (seed {res['seed']}), half drawn from a grammar "
             "of valid coordinates (sin/cos polygons of up to 12 actions at rational multiples of pi, nested "
             "radicals, transcendental constants), half near the format (one entry broken, towers, 20,000-term "
             "sums, 4,000-digit integers, wrong shapes). Each runs in-process through the CLI and is timed alone. "
             f"Python {platform.python_version()}; load average {load[0]:.1f}, {load[1]:.1f}, {load[2]:.1f} (2 cores).", "",
             "| documents | exit codes | tracebacks / exit 4 | exit 2 on valid | over 5 s | mean ms | slowest s |",
             "|---|---|---|---|---|---|---|",
             f"| {res['documents']:,} | {', '.join(f'{k}: {v}' for k, v in sorted(res['exit_codes'].items()))} | "
             f"{len(res['tracebacks_or_exit4'])} | {len(res['valid_exit2'])} | {res['over_limit']} | "
             f"{res['mean_ms']:.1f} | {res['slowest'][0]['seconds']:.2f} |", "",
             "Slowest documents:", ""]
    for s in res["slowest"]:
        lines.append(f"- {s['seconds']:.2f} s: `{s['document'].replace('`', chr(39))}`")
    for key, title in (("valid_exit2", "Valid documents answered with exit 2"),
                       ("tracebacks_or_exit4", "Tracebacks or internal errors")):
        if res[key]:
            lines += ["", f"{title}:", ""] + [f"- `{d}`" for d in res[key][:10]]
    return "\n".join(lines) + "\n"


def cli() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--documents", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    load_before = os.getloadavg()
    res = run(args.documents, args.seed)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "fuzz.json").write_text(json.dumps(res, indent=1))
    (RESULTS / "fuzz.md").write_text(render(res, load_before))
    print(render(res, load_before))
    bad = res["tracebacks_or_exit4"] or res["valid_exit2"] or res["over_limit"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(cli())
