"""robocal simulate on Dask distributed: the same simulation.json as a local run, one error line
for an unreachable scheduler, the setup sent once, the progress reported."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal.cli import main
from robocal.simulation import SimulationSettings, get_source, simulate, simulation_budget
from robocal.simulation.dispatch import MIN_TASK_SECONDS, PROGRESS_TASKS, chunk_size

EXAMPLES = Path(__file__).resolve().parents[1] / "scripts" / "examples"
SOURCES = "placement,compliance,link_sag,joint_periodic"


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory):
    scenario = robocal.load_scenario(str(EXAMPLES / "paper_2r_five.toml"))
    plan = robocal.plan_experiments(scenario.problem, replace(scenario.options, refine=False))
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    robocal.write_plan(plan, path)
    return path


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        yield cluster


def _simulate(plan_file, folder, *extra):
    assert main(["simulate", str(plan_file), "--trials", "12", "--seed", "5", "-q",
                 "--sources", SOURCES, "-o", str(folder), *extra]) == 0
    return (folder / "simulation.json").read_bytes()


def test_simulate_on_a_local_dask_cluster_is_byte_identical(plan_file, cluster, tmp_path):
    """simulation.json holds no time: the file with --scheduler is the local -j 1 file, byte for
    byte (and so is the API on the Client and on client.get_executor())."""
    distributed = pytest.importorskip("distributed")
    local = _simulate(plan_file, tmp_path / "local", "-j", "1")
    assert b"seconds" not in local and b"elapsed" not in local
    assert _simulate(plan_file, tmp_path / "dask", "--scheduler",
                     cluster.scheduler_address) == local
    plan = robocal.read_plan(plan_file)
    problem = robocal.simulation.problem_from_plan(plan)
    settings = SimulationSettings(trials=8, sources=tuple(get_source(n) for n in
                                                          SOURCES.split(",")))
    here = simulate(problem, plan.q, plan.wrench_world, settings, seed=5)
    with distributed.Client(cluster.scheduler_address) as client:
        calls = []
        there = simulate(problem, plan.q, plan.wrench_world, settings, seed=5, executor=client,
                         progress=lambda *a: calls.append(a))
        again = simulate(problem, plan.q, plan.wrench_world, settings, seed=5,
                         executor=client.get_executor())
        assert not client.who_has()  # nothing left on the workers (the scattered setup neither)
    for other in (there, again):
        np.testing.assert_array_equal(other.error_norm, here.error_norm)
        np.testing.assert_array_equal(other.before_norm, here.before_norm)
        np.testing.assert_array_equal(other.noise_ratio, here.noise_ratio)
    # progress: from 0 to every trial, growing, in chunk steps
    assert calls[0] == ("trials", 0, 8) and calls[-1] == ("trials", 8, 8)
    done = [d for _, d, _ in calls]
    assert done == sorted(done) and len(calls) >= 3


def test_an_unreachable_scheduler_is_one_line_with_status_2(plan_file, tmp_path, monkeypatch,
                                                            capsys):
    pytest.importorskip("distributed")
    import robocal.batch

    monkeypatch.setattr(robocal.batch, "CONNECT_TIMEOUT", 2.0)
    assert main(["simulate", str(plan_file), "--trials", "4", "-q", "--scheduler",
                 "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach the Dask scheduler at 'tcp://127.0.0.1:1'" in err[0]


def test_the_work_is_estimated_and_chunked(plan_file):
    """trials x experiments, before anything runs; tasks that travel last MIN_TASK_SECONDS or
    more by the estimate, local chunks only pace the progress."""
    plan = robocal.read_plan(plan_file)
    model = robocal.simulation.problem_from_plan(plan).model
    budget = simulation_budget(model, plan.q, 1000, 2, len(plan.test_q))
    assert (budget.trials, budget.experiments, budget.repeats) == (1000, len(plan.q), 2)
    assert budget.rows == model.rows(plan.q[:1], np.zeros((1, 6))).shape[1]
    assert budget.seconds == pytest.approx(1000 * budget.seconds_per_trial)
    assert budget.wall_seconds(4) == pytest.approx(budget.seconds / 4)
    assert "1000 trials x 5 experiments" in budget.describe(4) and "4 workers" in budget.describe(4)
    assert chunk_size(budget, None) == -(-1000 // PROGRESS_TASKS)
    travel = chunk_size(budget, 2)
    assert travel * budget.seconds_per_trial >= MIN_TASK_SECONDS
    assert chunk_size(replace(budget, trials=3), 2) == 3  # never more than there are
    bigger = simulation_budget(model, np.repeat(plan.q, 4, axis=0), 10, 2, len(plan.test_q))
    assert bigger.seconds_per_trial > budget.seconds_per_trial  # more experiments, longer
