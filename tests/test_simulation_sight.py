"""``robocal simulate`` measures, and predicts for, exactly what the plan measures.

Checks: with one tracker station whose reflectors face different ways (about half the targets
hidden at the planned experiments) the prediction is the plan's own (``robocal evaluate`` with
the line of sight) and the simulated RMS error agrees with it within the Monte-Carlo tolerance,
while the every-target prediction does not; every trial measures exactly the targets the plan
measures; a plan file alone (its recorded ``tracker`` and ``visible``) gives the same problem,
prediction and trials as the scenario, for one station and for two; the recorded visibility
refuses every other configuration and a file that lacks it; the budget counts the rows a trial
measures (every station's, the targets seen), checked against the tables of a run.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import robocal
import robocal.identification
from robocal.errors import InvalidInput, ScenarioError
from robocal.evaluation import evaluate
from robocal.models.stations import StationModel, robot_model
from robocal.plan_reader import read_plan
from robocal.scenario import scenario_from_dict
from robocal.simulation import SimulationSettings, problem_from_plan, simulate, simulation_budget
from robocal.simulation.budget import T_ROW, T_TEST, T_TRIAL
from robocal.simulation.recorded_sight import RecordedSight
from robocal.simulation.stations import trial_visibility

sys.path.insert(0, str(Path(__file__).parent))
from test_stations import STATIONS, _two_station_raw  # noqa: E402

NORMALS = [[1.0, 0.0, 1.0], [-1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]
"""The three reflectors face different ways: at most poses the tracker sees one or two."""


def _one_station_raw():
    raw = _two_station_raw()
    # no test wrench: a geometric model does not predict the deflection under it
    raw["test_path"]["wrench"] = [0.0] * 6
    raw["tracker"] = {"xyz": STATIONS[0], "acceptance_angle": 0.7}
    raw["robot"]["tool_normals"] = NORMALS
    return raw


@pytest.fixture(scope="module")
def one_station(tmp_path_factory):
    folder = tmp_path_factory.mktemp("one")
    sc = scenario_from_dict(_one_station_raw(), folder)
    plan = robocal.plan_experiments(sc.problem, sc.options)
    robocal.write_plan(plan, folder / "one.plan.json")
    return sc, plan, folder / "one.plan.json"


@pytest.fixture(scope="module")
def two_station(tmp_path_factory):
    folder = tmp_path_factory.mktemp("two")
    raw = _two_station_raw()
    raw["test_path"]["wrench"] = [0.0] * 6
    sc = scenario_from_dict(raw, folder)
    plan = robocal.plan_experiments(sc.problem, sc.options)
    robocal.write_plan(plan, folder / "two.plan.json")
    return sc, plan, folder / "two.plan.json"


def _tables(monkeypatch):
    """The measurement table of every trial that runs while the returned list is recorded."""
    seen, identify = [], robocal.identification.identify

    def recording(model, table, *args, **kwargs):
        seen.append(table)
        return identify(model, table, *args, **kwargs)

    monkeypatch.setattr(robocal.identification, "identify", recording)
    return seen


def test_one_station_that_hides_targets_simulates_the_plans_prediction(one_station):
    sc, plan, _ = one_station
    problem = sc.problem
    vis = plan.evaluation.cell.visibility.visible  # (m, 1, 3)
    assert vis.shape[1] == 1 and 0.3 < (~vis).mean() < 0.7  # about half the targets hidden
    trials = 300
    result = simulate(problem, plan.q, plan.wrench_world, SimulationSettings(trials=trials),
                      seed=3)
    np.testing.assert_allclose(result.predicted_rms_error, plan.evaluation.rms_error,
                               rtol=1e-12)
    ev = evaluate(problem.model, plan.q, plan.wrench_world, problem.test_q,
                  problem.test_wrench_world, problem.sigma, line_of_sight=problem.line_of_sight)
    np.testing.assert_allclose(result.predicted_rms_error, ev.rms_error, rtol=1e-12)
    # Monte-Carlo: the pooled RMS ratio's relative standard error is about 1/sqrt(2 N) (the
    # test poses are correlated: no better than one pose); 3 standard errors
    pooled = np.sqrt(np.mean(result.error_norm**2) / np.mean(result.predicted_rms_error**2))
    tol = 3 / np.sqrt(2 * trials)
    assert abs(pooled - 1) < tol
    assert result.noise_ratio.mean() == pytest.approx(1.0, abs=0.05)
    # measuring every target would be another experiment: its prediction 40 % lower
    every = evaluate(problem.model, plan.q, plan.wrench_world, problem.test_q,
                     problem.test_wrench_world, problem.sigma)
    assert np.sqrt(np.mean(result.error_norm**2) / np.mean(every.rms_error**2)) - 1 > 3 * tol


def test_each_trial_measures_the_targets_the_plan_measures(one_station, two_station,
                                                           monkeypatch):
    tables = _tables(monkeypatch)
    for sc, plan, _ in (one_station, two_station):
        tables.clear()
        vis = plan.evaluation.cell.visibility.visible  # (m, k, t)
        simulate(sc.problem, plan.q, plan.wrench_world, SimulationSettings(trials=2, repeats=2),
                 seed=1)
        expect = [(str(e + 1), r, str(s + 1), int(t)) for e in range(len(vis)) for r in (1, 2)
                  for s, t in np.argwhere(vis[e])]
        assert len(tables) == 2
        for table in tables:
            assert list(zip(table.experiment, table.repeat, table.station, table.target)) \
                == expect


def test_a_plan_that_sees_every_target_simulates_as_without_a_tracker(tmp_path, monkeypatch):
    from robocal.cli import main

    raw = _one_station_raw()
    del raw["robot"]["tool_normals"]  # no angle test: the tracker sees every target
    sc = scenario_from_dict(raw, tmp_path)
    plan = robocal.plan_experiments(sc.problem, sc.options)
    problem = sc.problem
    assert plan.evaluation.cell.visibility.visible.all()
    assert trial_visibility(problem, plan.q) is None
    bare = robocal.Problem(problem.model, problem.sigma, problem.test_q,
                           problem.test_wrench_world)
    a = simulate(problem, plan.q, None, SimulationSettings(trials=3), seed=2)
    b = simulate(bare, plan.q, None, SimulationSettings(trials=3), seed=2)
    for name in ("predicted_rms_error", "error_norm", "before_norm", "noise_ratio"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    # the plan file with its tracker record and without: the same simulation.json, byte for byte
    robocal.write_plan(plan, tmp_path / "seen.plan.json")

    def no_cell(data):
        data.pop("tracker")
        for key in ("visible", "hidden_by", "tracker_distance", "incidence_angle"):
            _drop(key)(data)
    files = {"seen": tmp_path / "seen.plan.json",
             "bare": _edited(tmp_path / "seen.plan.json", tmp_path, no_cell)}
    out = {}
    for name, path in files.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "plan.json").write_bytes(path.read_bytes())
        monkeypatch.chdir(tmp_path / name)
        assert main(["simulate", "plan.json", "--trials", "3", "--seed", "2", "-q", "-o",
                     "sim"]) == 0
        out[name] = (tmp_path / name / "sim" / "simulation.json").read_bytes()
    assert out["seen"] == out["bare"]


@pytest.mark.parametrize("which", ["one_station", "two_station"])
def test_the_plan_file_alone_gives_the_scenarios_numbers(which, request, tmp_path):
    from robocal.cli import main

    sc, plan, path = request.getfixturevalue(which)
    problem = problem_from_plan(path)
    assert isinstance(problem.line_of_sight, RecordedSight)
    assert isinstance(problem.model, StationModel) == (which == "two_station")
    assert problem.model.parameter_names == sc.problem.model.parameter_names
    np.testing.assert_array_equal(problem.model.column_scale, sc.problem.model.column_scale)
    file = read_plan(path)
    np.testing.assert_array_equal(trial_visibility(problem, file.q),
                                  trial_visibility(sc.problem, plan.q))
    settings = SimulationSettings(trials=4)
    alone = simulate(problem, file.q, file.wrench_world, settings, seed=5)
    with_scenario = simulate(sc.problem, plan.q, plan.wrench_world, settings, seed=5)
    for name in ("predicted_rms_error", "predicted_covariance", "error_norm", "before_norm",
                 "noise_ratio"):
        np.testing.assert_array_equal(getattr(alone, name), getattr(with_scenario, name))
    np.testing.assert_allclose(alone.predicted_rms_error, plan.evaluation.rms_error, rtol=1e-12)
    # the command line, the plan file alone
    assert main(["simulate", str(path), "--trials", "4", "--seed", "5", "-q", "-o",
                 str(tmp_path / "sim")]) == 0
    data = json.loads((tmp_path / "sim" / "simulation.json").read_text())
    assert data["predicted_rms_error"] == with_scenario.predicted_rms_error.tolist()
    assert data["empirical_rms_error"] == with_scenario.empirical_rms_error.tolist()


def test_the_recorded_visibility_answers_only_the_plans_experiments(two_station):
    _, plan, path = two_station
    problem = problem_from_plan(path)
    sight, robot = problem.line_of_sight, problem.model.robot
    np.testing.assert_array_equal(sight.check(robot, plan.q).visible,
                                  plan.evaluation.cell.visibility.visible)
    ours, theirs = sight.check(robot, plan.q), plan.evaluation.cell.visibility
    np.testing.assert_array_equal(ours.reason, theirs.reason)
    assert [ours.hidden_by(i) for i in range(len(plan.q))] == \
        [theirs.hidden_by(i) for i in range(len(plan.q))]
    with pytest.raises(InvalidInput, match=r"records what the tracker sees at its 8 experiments "
                                           r"only, not at 8 other configurations.*--scenario"):
        sight.check(robot, plan.q + 1e-3)
    with pytest.raises(InvalidInput, match="not the cell's obstacles"):
        sight.cell(robot)
    with pytest.raises(InvalidInput, match="at 7 other configurations"):
        simulate(problem, plan.q[:-1], plan.wrench_world[:-1], SimulationSettings(trials=2))


def _edited(path: Path, tmp_path: Path, edit) -> Path:
    data = json.loads(path.read_text())
    edit(data)
    out = tmp_path / f"edited_{len(list(tmp_path.iterdir()))}.plan.json"
    out.write_text(json.dumps(data))
    return out


def _drop(key):
    def edit(data):
        for e in data["experiments"]:
            e.pop(key, None)
    return edit


def test_a_plan_file_without_the_record_asks_for_the_scenario(one_station, two_station,
                                                              tmp_path, capsys):
    from robocal.cli import main

    two = _edited(two_station[2], tmp_path, _drop("visible"))
    with pytest.raises(ScenarioError, match="measured from 2 tracker stations: give the "
                                            r"scenario.*--scenario.*experiments\[\*\]\.visible"):
        problem_from_plan(two)
    one = _edited(one_station[2], tmp_path, _drop("visible"))
    with pytest.raises(ScenarioError, match="measured from 1 tracker station: give the scenario"):
        problem_from_plan(one)
    assert main(["simulate", str(two), "--trials", "2", "-q"]) == 2
    err = capsys.readouterr().err
    assert "measured from 2 tracker stations" in err and "Traceback" not in err
    no_tracker = _edited(one_station[2], tmp_path, lambda d: d.pop("tracker"))
    with pytest.raises(ScenarioError, match=r"gives experiments\[\*\]\.visible but no tracker"):
        problem_from_plan(no_tracker)

    def narrow(data):
        for e in data["experiments"]:
            for key in ("visible", "hidden_by", "tracker_distance", "incidence_angle"):
                e[key] = e[key][:2]
    with pytest.raises(ScenarioError, match=r"visible must hold 6 booleans .*2 stations x 3 "
                                            "tool points\\), got 2"):
        problem_from_plan(_edited(two_station[2], tmp_path, narrow))

    def bad_station(data):
        data["tracker"]["stations"][1]["range"] = [3.0, 1.0]
    with pytest.raises(ScenarioError, match=r"tracker.stations\[1\]: tracker range must be"):
        problem_from_plan(_edited(two_station[2], tmp_path, bad_station))
    def no_cell(data):  # a plan without a tracker needs nothing of the kind
        data.pop("tracker")
        for key in ("visible", "hidden_by", "tracker_distance", "incidence_angle"):
            _drop(key)(data)
    assert problem_from_plan(_edited(one_station[2], tmp_path, no_cell)).line_of_sight is None


def test_the_budget_counts_the_rows_a_trial_measures(one_station, two_station, monkeypatch):
    """The estimate's formula with the rows of the tables of a run: every station's rows of the
    targets it sees (two stations: more than one station's), the targets seen (one station)."""
    tables = _tables(monkeypatch)
    counted = {}
    for name, (sc, plan, _) in (("one", one_station), ("two", two_station)):
        problem, repeats, trials = sc.problem, 2, 2
        model = robot_model(problem.model)
        tables.clear()
        simulate(problem, plan.q, plan.wrench_world,
                 SimulationSettings(trials=trials, repeats=repeats), seed=1)
        rows_per_target = 3  # position
        measured = len(tables[0]) * rows_per_target // repeats  # one repeat, every experiment
        assert all(len(t) == len(tables[0]) for t in tables)
        m, n = plan.q.shape
        s = len(problem.test_q)
        budget = simulation_budget(model, plan.q, trials, repeats, s,
                                   trial_visibility(problem, plan.q))
        assert budget.rows == 9 and budget.total_rows == measured
        assert budget.seconds_per_trial == pytest.approx(
            T_TRIAL + T_ROW * measured * n * (1 + 0.1 * (repeats - 1)) + T_TEST * s * n,
            rel=1e-12)
        one_station_all = simulation_budget(model, plan.q, trials, repeats, s)
        assert one_station_all.total_rows == m * 9
        counted[name] = (measured, one_station_all.total_rows)
    assert counted["one"][0] < counted["one"][1]  # hidden targets measure nothing
    assert counted["two"][0] > counted["two"][1]  # the second station's rows count
    with pytest.raises(InvalidInput, match=r"visible must be \(experiments, stations, targets\)"):
        simulation_budget(robot_model(two_station[0].problem.model), two_station[1].q, 2, 1, 3,
                          np.ones((3, 2, 3), dtype=bool))
