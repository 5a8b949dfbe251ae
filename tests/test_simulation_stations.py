"""``robocal simulate`` with several tracker stations.

Checks: with two stations the simulated identification's RMS error at the test poses agrees with
the multi-station prediction (the plan's own, station frames and visible rows included) within
the Monte-Carlo tolerance, and that prediction is not the one-station one (position; pose
measurements with repeats agree too); every trial measures
exactly the (station, target) pairs the plan's visibility says, each in its station's drawn frame;
the drawn station frame errors are reproducible from the seed, have the documented sizes and do
not change what the other sources draw; a one-station problem gives the numbers it gave before
the stations existed (recorded from commit 3737b61 for a fixed seed) and leaves the station
source out; a plan file without its recorded visibility asks for the scenario.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robocal
from robocal.evaluation import evaluate
from robocal.models import build_model
from robocal.models.stations import StationModel, robot_model
from robocal.scenario import scenario_from_dict
from robocal.simulation import draw_truth, get_source, reference_model, simulate
from robocal.simulation.settings import SimulationSettings
from robocal.simulation.sources.station_frame import StationFrameErrors
from robocal.simulation.stations import station_measurements, station_visibility
from robocal.simulation.truth import source_rng

sys.path.insert(0, str(Path(__file__).parent))
from test_stations import POINTS, _two_station_raw  # noqa: E402


@pytest.fixture(scope="module")
def two_station(tmp_path_factory):
    raw = _two_station_raw()
    # no test wrench: a geometric model does not predict the deflection under it (an unmodelled
    # error that would bias the comparison, see test_simulation's honest-warning test)
    raw["test_path"]["wrench"] = [0.0] * 6
    sc = scenario_from_dict(raw, tmp_path_factory.mktemp("two"))
    plan = robocal.plan_experiments(sc.problem, sc.options)
    return sc, plan


def test_two_station_simulation_agrees_with_the_multi_station_prediction(two_station):
    sc, plan = two_station
    problem = sc.problem
    assert isinstance(problem.model, StationModel)
    vis = plan.evaluation.cell.visibility.visible
    assert vis[:, 1].any() and not vis[:, 1].all()  # station 2 sees some targets only
    trials = 300
    result = simulate(problem, plan.q, plan.wrench_world, SimulationSettings(trials=trials),
                      seed=3)
    assert "station_frame" in [n for n, _ in result.sources]
    # the prediction is the plan's (robocal evaluate's), station frames and visible rows
    np.testing.assert_allclose(result.predicted_rms_error, plan.evaluation.rms_error,
                               rtol=1e-12)
    # Monte-Carlo: the pooled RMS ratio has a relative standard error of about 1/sqrt(2 N)
    # (the test poses are correlated: no better than one pose); 3 standard errors
    pooled = np.sqrt(np.mean(result.error_norm**2) / np.mean(result.predicted_rms_error**2))
    tol = 3 / np.sqrt(2 * trials)
    assert abs(pooled - 1) < tol
    assert result.noise_ratio.mean() == pytest.approx(1.0, abs=0.05)
    assert np.all(result.before_rms_error > 5 * result.predicted_rms_error)
    # the one-station prediction of the same experiments (every target from one frame, 22 %
    # above) is outside this tolerance
    one = evaluate(robot_model(problem.model), plan.q, plan.wrench_world, problem.test_q,
                   problem.test_wrench_world, problem.sigma)
    assert abs(np.sqrt(np.mean(one.rms_error**2) / np.mean(result.predicted_rms_error**2))
               - 1) > tol


def test_two_station_pose_measurements_with_repeats_agree_too(tmp_path):
    raw = _two_station_raw(measurement="pose", sigma_rot=5e-5)
    raw["test_path"]["wrench"] = [0.0] * 6
    sc = scenario_from_dict(raw, tmp_path)
    plan = robocal.plan_experiments(sc.problem, sc.options)
    trials = 100
    result = simulate(sc.problem, plan.q, plan.wrench_world,
                      SimulationSettings(trials=trials, repeats=2), seed=4)
    # repeats average the noise: the plan's prediction over sqrt(2)
    np.testing.assert_allclose(result.predicted_rms_error,
                               plan.evaluation.rms_error / np.sqrt(2), rtol=1e-12)
    pooled = np.sqrt(np.mean(result.error_norm**2) / np.mean(result.predicted_rms_error**2))
    assert abs(pooled - 1) < 3 / np.sqrt(2 * trials)


def test_each_station_measures_what_it_sees_in_its_own_frame(two_station):
    sc, plan = two_station
    problem = sc.problem
    vis = station_visibility(problem, plan.q)
    np.testing.assert_array_equal(vis, plan.evaluation.cell.visibility.visible)
    xyz = problem.model.station_xyz
    ref = reference_model(robot_model(problem.model))
    truth = draw_truth(ref, (StationFrameErrors(),), seed=5, trial=0, stations=2)
    frames = truth.station_frames(xyz)
    np.testing.assert_array_equal(frames[0].rotation, np.eye(3))
    np.testing.assert_array_equal(frames[0].translation, xyz[0])
    moved = pin.SE3(np.eye(3), xyz[1]).inverse() * frames[1]
    np.testing.assert_allclose(pin.log6(moved).vector, truth.station_errors[0], atol=1e-15)
    table = station_measurements(truth, plan.q, plan.wrench_world, frames, vis, 1e-4,
                                 np.random.default_rng(0), repeats=2)
    expect = [(str(e + 1), r, str(s + 1), int(t)) for e in range(len(vis)) for r in (1, 2)
              for s, t in np.argwhere(vis[e])]
    assert list(zip(table.experiment, table.repeat, table.station, table.target)) == expect
    exact = station_measurements(truth, plan.q, plan.wrench_world, frames, vis, 0.0,
                                 np.random.default_rng(0))
    world = truth.measure(plan.q, plan.wrench_world)  # (m, k, 3)
    for i in range(len(exact)):
        e, s, t = int(exact.experiment[i]) - 1, int(exact.station[i]) - 1, exact.target[i]
        np.testing.assert_allclose(frames[s].act(exact.position_tracker[i]), world[e, t],
                                   atol=1e-12)


def test_station_frame_errors_are_seeded_and_of_the_documented_size():
    robot = robocal.load_robot("planar2r", tool_points=POINTS)
    ref = reference_model(build_model(robot, "geometric", "position", seed=0))
    source = get_source("station_frame")
    assert source.settings() == {"length": 5e-4, "angle": 1e-4}  # the documented defaults
    draws = np.array([draw_truth(ref, (source,), seed=11, trial=t, stations=3).station_errors
                      for t in range(400)])  # (400, 2, 6)
    assert draws.shape == (400, 2, 6)
    assert np.std(draws[..., :3]) == pytest.approx(5e-4, rel=0.06)   # 2400 draws: ~1.5 % se
    assert np.std(draws[..., 3:]) == pytest.approx(1e-4, rel=0.06)
    assert abs(np.mean(draws[..., :3])) < 4 * 5e-4 / np.sqrt(2400)
    again = draw_truth(ref, (source,), seed=11, trial=7, stations=3)
    np.testing.assert_array_equal(again.station_errors, draws[7])
    # the draw is the source's own generator: the seed, the trial and the source's name
    rng = source_rng(11, 7, source)
    np.testing.assert_array_equal(draws[7][:, :3], 5e-4 * rng.normal(size=(2, 3)))
    assert not np.array_equal(draws[7], draws[8])
    assert draw_truth(ref, (source,), seed=12, trial=7, stations=3).station_errors[0, 0] \
        != draws[7][0, 0]
    # sizes scale the draw; other sources draw what they drew without it
    big = draw_truth(ref, (StationFrameErrors(length=1e-3, angle=2e-4),), 11, 7, 3)
    np.testing.assert_allclose(big.station_errors, 2 * draws[7], rtol=1e-15)
    others = (get_source("placement"), get_source("tool_point"))
    with_it = draw_truth(ref, others + (source,), 11, 7, 3)
    without = draw_truth(ref, others, 11, 7, 3)
    np.testing.assert_array_equal(with_it.applied.full_values, without.applied.full_values)
    # one station: nothing to draw
    one = draw_truth(ref, (source,), 11, 7)
    assert one.station_errors.shape == (0, 6) and "station_frame" not in one.notes
    with pytest.raises(robocal.errors.InvalidInput, match="drawn for 1 tracker stations"):
        one.station_frames([[0, 0, 1], [1, 0, 1]])


def test_one_station_gives_the_numbers_it_gave_before():
    """Recorded with the code of commit 3737b61 (before several stations were simulated)."""
    robot = robocal.load_robot("planar2r", tool_points=POINTS)
    model = build_model(robot, "geometric", "position", seed=0, force=100.0)
    q = robot.random_configurations(8, np.random.default_rng(1))
    test_q = robot.random_configurations(3, np.random.default_rng(2))
    problem = robocal.Problem(model, 1e-4, test_q, np.zeros((3, 6)))
    result = simulate(problem, q, None, SimulationSettings(trials=3), seed=7)
    assert [n for n, _ in result.sources] == ["compliance", "placement", "tool_point"]
    np.testing.assert_allclose(result.error_norm, [
        [1.8430793975252846e-04, 1.9273859101927779e-04, 8.0064172715676367e-05],
        [1.2763476108604329e-04, 6.9089788100619367e-05, 1.9572774206680360e-04],
        [8.5145883243845384e-05, 1.3398913430668838e-04, 5.1800048382776544e-05]], rtol=1e-9)
    np.testing.assert_allclose(result.before_norm, [
        [0.00125311994954701, 0.00097072048597467, 0.00190423754722204],
        [0.00052527281314513, 0.00162339971542592, 0.00137866825760476],
        [0.00100964666595547, 0.00136642566672677, 0.0008987647641632]], rtol=1e-9)
    np.testing.assert_allclose(result.noise_ratio,
                               [0.9167982017724378, 1.0239708137229968, 1.0675441728683563],
                               rtol=1e-9)
    np.testing.assert_allclose(result.predicted_rms_error, [
        1.0199496627204359e-04, 9.7863777195472551e-05, 9.0537372331233665e-05], rtol=1e-12)


def test_a_multi_station_plan_file_without_visibility_asks_for_the_scenario(two_station,
                                                                           tmp_path):
    """With ``visible`` the file alone is enough (tests/test_simulation_sight.py); without it
    (a hand-written plan) the scenario is asked for."""
    import json

    from robocal.errors import ScenarioError
    from robocal.simulation import problem_from_plan

    _, plan = two_station
    robocal.write_plan(plan, tmp_path / "two.plan.json")
    assert isinstance(problem_from_plan(tmp_path / "two.plan.json").model, StationModel)
    data = json.loads((tmp_path / "two.plan.json").read_text())
    for e in data["experiments"]:
        del e["visible"]
    (tmp_path / "bare.plan.json").write_text(json.dumps(data))
    with pytest.raises(ScenarioError, match="measured from 2 tracker stations: give the "
                                            r"scenario.*--scenario"):
        problem_from_plan(tmp_path / "bare.plan.json")
