"""Batches of scenarios and plans on Dask distributed: the same plan bytes as a local run."""

from __future__ import annotations

from pathlib import Path

import pytest

from robocal.batch import plan_executor, run_batch
from robocal.cli import main
from robocal.errors import RobocalError

EXAMPLES = Path(__file__).resolve().parents[1] / "scripts" / "examples"
SCENARIOS = [EXAMPLES / "paper_2r_five.toml", EXAMPLES / "paper_2r_one.toml"]


def _local(tmp_path):
    folder = tmp_path / "local"
    folder.mkdir()
    run_batch(SCENARIOS, folder, echo=lambda *a: None)
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_batch_writes_one_plan_per_scenario_and_refuses_a_missing_folder(tmp_path, capsys):
    assert main(["batch", *map(str, SCENARIOS), "-o", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper_2r_five.plan.json",
                                                          "paper_2r_one.plan.json"]
    assert "max RMS error" in capsys.readouterr().out
    assert main(["batch", str(SCENARIOS[0]), "-o", str(tmp_path / "nowhere")]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_batch_and_plan_on_a_local_dask_cluster_are_byte_identical(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = _local(tmp_path)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        folder = tmp_path / "dask"
        folder.mkdir()
        run_batch(SCENARIOS, folder, scheduler=cluster.scheduler_address, echo=lambda *a: None)
        assert {p.name: p.read_bytes() for p in folder.iterdir()} == local
        out = tmp_path / "plan.json"  # one plan, its starts on the cluster
        assert main(["plan", str(SCENARIOS[0]), "-q", "-o", str(out), "--scheduler",
                     cluster.scheduler_address]) == 0
        assert out.read_bytes() == local["paper_2r_five.plan.json"]
        with plan_executor(scheduler=cluster.scheduler_address) as (executor, workers):
            assert executor.submit(pow, 2, 5).result() == 32 and workers == 1


def test_an_unreachable_scheduler_is_one_line(tmp_path):
    pytest.importorskip("distributed")
    with pytest.raises(RobocalError, match="cannot reach the Dask scheduler"):
        with plan_executor(scheduler="tcp://127.0.0.1:1", timeout=2):
            pass
