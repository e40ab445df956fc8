"""Fuzz of the command line: random argv and small generated files, in-process through main().

Whatever the input, the command line must end with an exit code of SPEC section 4 (0-4) and
never print a traceback. Internal errors (exit 4) are reported separately: the fuzz also
asserts that none occurs, since each one is a defect to fix.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnverify.cli.main import main

NUM = st.one_of(st.integers(-3, 3), st.sampled_from([0.5, -0.25, 1e-9, 1e300, "1/2", "sqrt(2)", "-sqrt(3)/2",
                                                    "x", "nan", "", "1/0", True, None, [1], {"a": 1}]))
POINT = st.lists(NUM, min_size=0, max_size=3)
GOOD_POINT = st.lists(st.integers(-2, 2), min_size=2, max_size=2)
ACTIONS = st.one_of(
    st.lists(GOOD_POINT, min_size=1, max_size=5).map(lambda ps: [[0, 0], *ps]),
    st.lists(POINT, max_size=4),
    NUM,
)
EDGES = st.one_of(st.just([[0, 1], [1, 2], [0, 2]]), st.just([[0, 1], [1, 2]]),
                  st.lists(st.lists(st.integers(-1, 3), min_size=0, max_size=3), max_size=4), NUM)
SYSTEM = st.fixed_dictionaries(
    {"agents": st.one_of(st.just(3), st.integers(-1, 4), NUM), "edges": EDGES},
    optional={"actions": ACTIONS, "agent_actions": st.lists(ACTIONS, max_size=3), "dimension": st.one_of(st.just(2), NUM),
              "distances": st.lists(NUM, max_size=3), "x0": st.lists(POINT, max_size=3), "name": st.one_of(st.text(max_size=4), NUM)},
)
GOOD_SYSTEM = st.builds(
    lambda acts, edges, x0, dist: {"agents": 3, "edges": edges, "actions": acts,
                                   **({"x0": x0} if x0 else {}), **({"distances": (dist * 3)[: len(edges)]} if dist else {})},
    st.one_of(st.lists(GOOD_POINT, min_size=2, max_size=5).map(lambda ps: [[0, 0], *ps]),
              st.sampled_from([[[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1]],
                               [[0, 0], [0, 1], ["sqrt(3)/2", "-1/2"], ["-sqrt(3)/2", "-1/2"]],
                               [[0, 0], [2, 1], [-1, 1], [0, -1]]])),
    st.sampled_from([[[0, 1], [1, 2], [0, 2]], [[0, 1], [1, 2]], [[1, 0], [2, 1], [2, 0]]]),
    st.one_of(st.none(), st.lists(GOOD_POINT, min_size=3, max_size=3)),
    st.one_of(st.none(), st.lists(st.sampled_from([1, "1/2", 2, "sqrt(2)"]), min_size=1, max_size=3)),
)
GOOD_ACTIONS = st.builds(lambda ps: {"actions": [[0, 0], *ps]}, st.lists(GOOD_POINT, min_size=1, max_size=6))
DOCUMENT = st.one_of(
    GOOD_SYSTEM, GOOD_SYSTEM, GOOD_ACTIONS, GOOD_ACTIONS,
    st.fixed_dictionaries({"actions": ACTIONS}, optional={"name": st.one_of(st.text(max_size=4), NUM)}),
    SYSTEM,
    st.recursive(NUM, lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=3), c, max_size=3), max_leaves=6),
)
RAW = st.one_of(DOCUMENT.map(lambda d: json.dumps(d).encode()), st.binary(max_size=40),
                st.sampled_from([b"", b"{", b'{"actions": [[0, 0], [NaN, 1]]}', b"\xff\xfe{", b'{"actions": [[0,0]]}' * 2]))
KIND = st.sampled_from(["file", "file", "file", "missing", "dir", "fifo", "loop", "devnull"])
JUNK = st.lists(st.sampled_from([
    "--json", "--json", "-q", "-v", "--quiet", "--bogus", "--solver", "highs", "--solver", "nope",
    "--problem", "formation", "--problem", "consensus", "--method", "sampled", "--step", "0.5", "--step", "1e-300",
    "--step", "-1", "--t-end", "2", "--t-end", "0", "--t-end", "inf", "--seed", "1", "--seed", "-1",
    "--exact", "--max-events", "0", "--x0", "--mode", "fast", "--mode", "sdp", "--initial-error", "1",
    "--initial-error", "-1", "--samples", "0", "--workers", "0",
]), max_size=3)
VALID = {
    "check": ["--json", "-q", "--solver", "highs"],
    "simulate": ["--json", "-q", "--problem", "formation", "--method", "sampled", "--step", "0.5", "--seed", "1",
                 "--exact", "--t-end", "3"],
    "bound": ["--json", "-q", "--problem", "formation", "--initial-error", "1"],
}
OPTIONS = st.one_of(JUNK, st.sampled_from(sorted(VALID)).flatmap(
    lambda c: st.lists(st.sampled_from([VALID[c][i:i + 2] if VALID[c][i + 1:i + 2] and not VALID[c][i + 1].startswith("-")
                                        else VALID[c][i:i + 1] for i in range(len(VALID[c])) if VALID[c][i].startswith("-")]),
                       max_size=3).map(lambda groups: [t for g in groups for t in g])))
COMMAND = st.sampled_from(["check", "check", "simulate", "simulate", "bound", "schema", "montecarlo", "report",
                           "nope", "--version", "--help"])


def _materialise(tmp: Path, kind: str, raw: bytes, k: int) -> str:
    p = tmp / f"in{k}.json"
    for q in (p, tmp / f"loop{k}"):
        if q.is_symlink() or q.exists():
            q.unlink() if not q.is_dir() or q.is_symlink() else os.rmdir(q)
    if kind == "file":
        p.write_bytes(raw)
    elif kind == "dir":
        p.mkdir()
    elif kind == "fifo" and hasattr(os, "mkfifo"):
        os.mkfifo(p)
    elif kind == "loop":
        p.symlink_to(tmp / f"loop{k}")
        (tmp / f"loop{k}").symlink_to(p)
    elif kind == "devnull":
        return os.devnull
    return str(p)


def _argv(command: str, path: str, opts: list[str], tmp: Path) -> list[str]:
    if command in ("--version", "--help", "nope"):
        return [command, *opts]
    if command == "schema":
        return ["schema", path if opts[:1] == ["--bogus"] else "actions", *opts]
    out = list(opts)
    if "--x0" in out:
        out[out.index("--x0")] = f"--x0={path}"
    if command == "simulate":  # keep each example short: the Zeno guard and the horizon bounded
        out += ["--max-events", "300", "--t-end", "5"] if "--max-events" not in out else []
        out += ["--plot", str(tmp / "p.png")] if "-v" in out else []
    if command == "bound":
        out += ["--mode", "fast"]
    if command in ("montecarlo", "report"):  # only their argument checks: no study is started
        return [command, "--system", path, "--samples", "0", *out]
    return [command, path, *out]


@settings(max_examples=120, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(COMMAND, RAW, KIND, OPTIONS)
def test_cli_fuzz_never_tracebacks(tmp_path, capsys, command, raw, kind, opts):
    path = _materialise(tmp_path, kind, raw, 0)
    argv = _argv(command, path, opts, tmp_path)
    try:
        code = main(argv)
    except SystemExit as exc:  # --help / --version: argparse's own exit
        code = exc.code
    out, err = capsys.readouterr()
    assert code in (0, 1, 2, 3, 4), (argv, code, err)
    assert "Traceback" not in err and "Traceback" not in out, (argv, err)
    assert code != 4, f"internal error for {argv!r} on {raw[:80]!r}: {err}"
    if "--json" in argv and code in (0, 1) and out and command not in ("--version", "--help"):
        json.loads(out)  # --json: one JSON object on stdout, nothing else


def _valid_options(command: str) -> st.SearchStrategy[list[str]]:
    toks = VALID[command]
    groups = [toks[i:i + 2] if i + 1 < len(toks) and not toks[i + 1].startswith("-") else toks[i:i + 1]
              for i in range(len(toks)) if toks[i].startswith("-")]
    return st.lists(st.sampled_from(groups), max_size=3, unique_by=lambda g: g[0]).map(lambda gs: [t for g in gs for t in g])


RUNS = st.one_of(
    st.tuples(st.just("check"), GOOD_ACTIONS, _valid_options("check")),
    st.tuples(st.just("simulate"), GOOD_SYSTEM, _valid_options("simulate")),
    st.tuples(st.just("bound"), GOOD_SYSTEM, _valid_options("bound")),
)


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(RUNS)
def test_cli_fuzz_valid_files_reach_a_verdict(tmp_path, capsys, run):
    """Valid files with valid options: the analysis runs (0, 1 or 3), --json prints one object."""
    command, doc, opts = run
    path = _materialise(tmp_path, "file", json.dumps(doc).encode(), 0)
    argv = _argv(command, path, opts, tmp_path)
    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in err and code != 4, (argv, doc, err)
    if code == 2:  # only what the format rules out beyond the generator (e.g. formation without distances)
        assert "distances" in err or "--exact" in err or "--step" in err or "disconnected" in err \
            or "connected" in err or "--initial-error" in err, (argv, doc, err)
        return
    assert code in (0, 1, 3), (argv, err)
    if "--json" in argv:
        assert isinstance(json.loads(out), dict)
