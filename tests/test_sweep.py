"""nnverify sweep: grid cells, their bounds and the written table and figures."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from nnverify.cli.main import main
from nnverify.errors import InvalidInput
from nnverify.geometry.voronoi import delta
from nnverify.study.sweep import COMPLETE_MAX_N, cell_system, run_sweep
from nnverify.study.sweep_report import sweep_markdown

SMALL = dict(families=("path", "cycle", "complete"), distributions=("equal", "dirichlet"),
             shapes=("triangle", "hexagon"), samples=2, seed=4)


@pytest.fixture(scope="module")
def sweep():
    return run_sweep((3, 5), workers=1, worst_case_max_agents=3, **SMALL)


def test_cell_system_is_seeded_per_cell() -> None:
    a = cell_system(6, "strip", "dirichlet", "square", seed=1)
    b = cell_system(6, "strip", "dirichlet", "square", seed=1)
    c = cell_system(6, "strip", "dirichlet", "square", seed=2)
    pts = lambda S: np.concatenate([np.asarray(U.points, dtype=float) for U in S.action_sets])
    assert np.array_equal(pts(a), pts(b)) and not np.array_equal(pts(a), pts(c))
    assert a.n_agents == 6 and all(U.size == 5 for U in a.action_sets)
    # equal scales: every U_i is the same square up to rotation, so the same delta_i
    e = cell_system(5, "path", "equal", "hexagon")
    d = [delta(U, exact=False, certify=False).value for U in e.action_sets]
    assert max(d) - min(d) < 1e-9 and d[0] > 0


def test_sweep_cells_are_consistent_with_the_theory(sweep) -> None:
    assert len(sweep.cells) == 2 * 3 * 2 * 2
    for c in sweep.cells:
        # Proposition 1 (corrected, proven): every trajectory ends in Psi where ||z|| <= corrected
        assert c.max_final_error <= c.corrected_bound * (1 + 1e-9)
        assert c.counts["final_exceeds_corrected"] == 0 and c.counts["reached_psi"] == c.samples
        if c.worst_case:
            assert c.n_agents <= 3
            assert c.worst_lower <= c.worst_upper * (1 + 1e-12)
            assert c.max_final_error <= c.worst_upper * (1 + 1e-9)
        else:
            assert math.isnan(c.worst_upper) and "worst-case engine skipped" in c.notes[0]
    md = sweep_markdown(sweep)
    assert md.count("\n| 5 |") == 12 and "paper + corrected only" in md


def test_sweep_does_not_depend_on_workers_or_grid(sweep) -> None:
    two = run_sweep((5,), workers=2, worst_case_max_agents=3, **SMALL)
    five = [c for c in sweep.cells if c.n_agents == 5]
    assert [c.as_json() for c in two.cells] == [c.as_json() for c in five]


def test_sweep_skips_and_rejects() -> None:
    r = run_sweep((COMPLETE_MAX_N + 1,), families=("complete",), samples=1, workers=1)
    assert r.cells == [] and "complete graphs only" in r.skipped[0]
    with pytest.raises(InvalidInput, match="families"):
        run_sweep((4,), families=("tree",))
    with pytest.raises(InvalidInput, match="1000"):
        run_sweep((1001,))


def test_cli_sweep_writes_table_and_figures(tmp_path, capsys) -> None:
    out = tmp_path / "sw"
    code = main(["sweep", "--n", "3,4", "--families", "star", "--shapes", "square", "--deltas", "equal",
                 "--samples", "1", "--workers", "1", "--out", str(out), "--json", "-q"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["holds"] is True and len(doc["cells"]) == 2 and doc["seed"] == 0 and doc["version"]
    for name in ("sweep.md", "sweep.json", "tightness.png", "exceedances.png"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "sweep.json").read_text())["cells"] == doc["cells"]
    assert main(["sweep", "--families", "tree", "--out", str(out)]) == 2
    assert "--families" in capsys.readouterr().err
