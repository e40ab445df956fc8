"""Studies on a Dask LocalCluster give the same per-sample results as the local pool."""

from __future__ import annotations

import json

import pytest
from test_dask_parts import assert_same_study

from nnverify.cli.main import main
from nnverify.errors import InvalidInput
from nnverify.study.cluster import scheduler_executor
from nnverify.study.montecarlo import run_part, run_studies
from nnverify.study.parts import merge_parts
from nnverify.study.sweep import run_sweep

distributed = pytest.importorskip("distributed")

pytestmark = pytest.mark.slow  # a LocalCluster takes a few seconds to start


@pytest.fixture(scope="module")
def cluster():
    # loopback only: two worker processes, one thread each
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                                  host="127.0.0.1") as c:
        yield c


def test_dask_and_local_studies_are_identical(cluster) -> None:
    kw = dict(samples=6, seed=5, grid_points=41)
    local = run_studies(["consensus", "formation"], workers=1, **kw)
    with scheduler_executor(cluster.scheduler_address, connect_timeout=30) as ex:
        dask = run_studies(["consensus", "formation"], executor=ex, **kw)
    for p in local:
        assert_same_study(dask[p], local[p])


def test_parts_on_dask_merge_to_local_study(cluster) -> None:
    kw = dict(samples=5, seed=2, bounds=False)
    whole = run_studies(["consensus"], workers=2, **kw)["consensus"]
    with scheduler_executor(cluster.scheduler_address, connect_timeout=30) as ex:
        parts = [run_part("consensus", samples_range=c, executor=ex, **kw)[1] for c in ((0, 2), (2, 5))]
    assert_same_study(merge_parts(parts), whole)


def test_cli_scheduler_matches_local(cluster, capsys) -> None:
    argv = ["montecarlo", "--problem", "consensus", "--samples", "4", "--seed", "1", "--json", "-q"]
    assert main(argv) == 0
    local = json.loads(capsys.readouterr().out)
    assert main(argv + ["--scheduler", cluster.scheduler_address, "--connect-timeout", "30"]) == 0
    dask = json.loads(capsys.readouterr().out)
    strip = ("sim_seconds", "bound_seconds")
    a, b = local["studies"]["consensus"]["per_sample"], dask["studies"]["consensus"]["per_sample"]
    assert [{k: v for k, v in s.items() if k not in strip} for s in a] == \
           [{k: v for k, v in s.items() if k not in strip} for s in b]


def test_unreachable_scheduler_is_bad_input(capsys) -> None:
    # port 9 (discard) on loopback: nothing listens there
    code = main(["montecarlo", "--samples", "2", "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"])
    assert code == 2
    err = capsys.readouterr().err
    assert "tcp://127.0.0.1:9" in err and "cannot reach a Dask scheduler" in err and "Traceback" not in err


def test_connect_timeout_must_be_a_count() -> None:
    with pytest.raises(InvalidInput, match="positive integer"):
        with scheduler_executor("tcp://127.0.0.1:9", connect_timeout=0.5):  # type: ignore[arg-type]
            pass


def test_sweep_on_dask_matches_local(cluster) -> None:
    kw = dict(families=("path", "star"), shapes=("triangle",), samples=2, seed=1)
    local = run_sweep((4, 6), workers=1, **kw)
    with scheduler_executor(cluster.scheduler_address, connect_timeout=30) as ex:
        dask = run_sweep((4, 6), executor=ex, **kw)
    assert [c.as_json() for c in dask.cells] == [c.as_json() for c in local.cells]


def test_cli_report_on_scheduler_matches_local(cluster, tmp_path, capsys) -> None:
    base = ["report", "--samples", "2", "--grid-points", "11", "--no-audit", "--json", "-q"]
    assert main(base + ["--out", str(tmp_path / "local")]) == main(
        base + ["--out", str(tmp_path / "dask"), "--scheduler", cluster.scheduler_address])
    runs = [json.loads(x) for x in capsys.readouterr().out.replace("}\n{", "}\n\x00{").split("\x00")]
    assert runs[0]["counts"] == runs[1]["counts"]

    def per_sample(d):
        data = json.loads((tmp_path / d / "data.json").read_text())
        text = json.dumps(data)
        assert "final_error" in text
        return [{k: v for k, v in s.items() if not k.endswith("seconds")}
                for p in sorted(data["studies"]) for s in data["studies"][p]["per_sample"]]

    assert per_sample("local") == per_sample("dask")
