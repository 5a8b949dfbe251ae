"""Compensation of the machining path against the truth model."""

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robocal
from robocal.compensation import CompensationFailed, compensate
from robocal.compensation.table_file import read_compensated_csv
from robocal.identification import identify, simulate_measurements
from robocal.simulation import default_sources, draw_truth, reference_model

EXAMPLES = Path(__file__).resolve().parents[1] / "scripts" / "examples"


@pytest.fixture(scope="module")
def scenario():
    return robocal.load_scenario(str(EXAMPLES / "kr270_panel_drilling.toml"))


def _design(robot, m, seed, force=1000.0):
    rng = np.random.default_rng(seed)
    q = robot.random_configurations(m, rng)
    f = rng.normal(size=(m, 3))
    w = np.hstack([force * f / np.linalg.norm(f, axis=1, keepdims=True), np.zeros((m, 3))])
    w[::4] = 0.0
    return q, w


def test_compensating_with_the_truth_hits_the_targets(scenario):
    """Calibrated = true robot: the compensated commands put the true working point on every
    target, in position and tool orientation, under the drilling wrench."""
    pb = scenario.problem
    truth = draw_truth(reference_model(pb.model), default_sources(), seed=0, trial=3)
    result = compensate(truth.robot, pb.model.robot, pb.test_q, pb.test_wrench_world)
    reached = truth.working_point(result.q_command, pb.test_wrench_world)
    np.testing.assert_allclose(reached, pb.test_position_world, atol=1e-9)
    robot = truth.robot
    data = robot.model.createData()
    for q, w, R in zip(result.q_command, pb.test_wrench_world, result.target_rotation_world):
        pin.framesForwardKinematics(robot.model, data,
                                    robot.to_pinocchio(truth.joint_positions(q, w)))
        assert np.linalg.norm(pin.log3(R.T @ data.oMf[robot.tool_frame_id].rotation)) < 1e-9
    # the nominal commands miss by millimetres; the deflection compensated is the drilling one
    assert result.uncompensated_error.min() > 0.3e-3
    assert 0.1e-3 < result.deflection.max() < 1e-3


def test_compensated_error_is_the_predicted_error(scenario):
    """On simulated truths, identified robots compensate the path down to the predicted error."""
    pb = scenario.problem
    robot = pb.model.robot
    q, w = _design(robot, 30, 11)
    ref = reference_model(pb.model)
    errors, predicted, before = [], [], []
    for trial in range(6):
        truth = draw_truth(ref, default_sources(), seed=4, trial=trial)
        table = simulate_measurements(truth, q, w, pb.sigma, np.random.default_rng(trial))
        ident = identify(pb.model, table, pb.sigma, test_q=pb.test_q,
                         test_wrench_world=pb.test_wrench_world, cross_validate=False)
        T = ident.frames[0]  # tracker (= true world) to the identified robot's world
        targets = pb.test_position_world @ T.rotation.T + T.translation
        result = compensate(ident.applied.robot, robot, pb.test_q, pb.test_wrench_world, targets)
        reached = truth.working_point(result.q_command, pb.test_wrench_world)
        errors.append(np.linalg.norm(reached - pb.test_position_world, axis=1))
        predicted.append(ident.predicted_rms_error)
        before.append(np.linalg.norm(truth.working_point(pb.test_q, pb.test_wrench_world)
                                     - pb.test_position_world, axis=1))
    rms = np.sqrt(np.mean(np.square(errors)))
    pred = np.sqrt(np.mean(np.square(predicted)))
    assert 0.6 < rms / pred < 1.5
    assert np.sqrt(np.mean(np.square(before))) > 30 * rms


def test_compensate_refuses(scenario):
    pb = scenario.problem
    other = robocal.load_robot("ur10")
    with pytest.raises(robocal.InvalidInput, match="joints"):
        compensate(other, pb.model.robot, pb.test_q)
    far = pb.test_position_world + np.array([10.0, 0.0, 0.0])
    with pytest.raises(CompensationFailed, match="node 0"):
        compensate(pb.model.robot, pb.model.robot, pb.test_q[:1], None, far[:1])


def test_cli_compensate(scenario, tmp_path, monkeypatch):
    from robocal.cli import main
    from robocal.identification.cli import write_identification

    pb = scenario.problem
    q, w = _design(pb.model.robot, 30, 12)
    truth = draw_truth(reference_model(pb.model), default_sources(), seed=1, trial=0)
    table = simulate_measurements(truth, q, w, pb.sigma, np.random.default_rng(0))
    ident = identify(pb.model, table, pb.sigma, test_q=pb.test_q,
                     test_wrench_world=pb.test_wrench_world, cross_validate=False)
    folder = tmp_path / "calibrated"
    write_identification(ident, folder, scenario.robot_source)
    scen = str(EXAMPLES / "kr270_panel_drilling.toml")
    out = tmp_path / "corrected.csv"
    assert main(["compensate", str(folder), scen, "-o", str(out)]) == 0
    cols = read_compensated_csv(out)
    assert len(cols["node"]) == len(pb.test_q)
    report = json.loads((folder / "report.json").read_text())
    np.testing.assert_allclose(cols["predicted_rms_error"], report["predicted"]["rms_error"],
                               rtol=1e-12)
    assert np.all(cols["predicted_quantile_error"] > cols["predicted_rms_error"])
    # the command in the file is the API's
    calibrated = robocal.load_robot(str(folder), tool_frame=pb.model.robot.tool_frame)
    api = compensate(calibrated, pb.model.robot, pb.test_q, pb.test_wrench_world)
    np.testing.assert_allclose(cols["joint_a1"], api.q_command[:, 0], atol=1e-12)
    krl = tmp_path / "corrected.src"
    assert main(["compensate", str(folder), scen, "-o", str(krl), "--format", "krl"]) == 0
    assert "PTP" in krl.read_text()
    assert main(["compensate", str(tmp_path / "missing"), scen, "-o", str(out)]) == 2
    # a folder named relative to the current one, without a separator, is still the folder
    monkeypatch.chdir(tmp_path)
    assert main(["compensate", "calibrated", scen, "-o", "relative.csv"]) == 0
    np.testing.assert_array_equal(read_compensated_csv(tmp_path / "relative.csv")["joint_a1"],
                                  cols["joint_a1"])


def test_a_calibration_with_gravity_compensates_the_weight_too(scenario):
    """``gravity = true``: the true robot sags under its weight as well as under the drilling
    wrench; with ``gravity`` the commands put its working point on the targets, without it they
    miss by that sag."""
    from robocal.models import build_model

    pb = scenario.problem
    model = build_model(pb.model.robot, "combined", "position", 0, 1000.0, gravity=True)
    truth = draw_truth(reference_model(model), default_sources(), seed=0, trial=3)
    with_weight = compensate(truth.robot, pb.model.robot, pb.test_q, pb.test_wrench_world,
                             gravity=True)
    reached = truth.working_point(with_weight.q_command, pb.test_wrench_world)
    np.testing.assert_allclose(reached, pb.test_position_world, atol=1e-9)
    without = compensate(truth.robot, pb.model.robot, pb.test_q, pb.test_wrench_world)
    missed = truth.working_point(without.q_command, pb.test_wrench_world)
    assert np.linalg.norm(missed - pb.test_position_world, axis=1).min() > 0.05e-3
    # the drilling thrust pushes the tool up and the weight pulls it down: the deflection
    # anticipated differs by the sag (here it mostly cancels the thrust's)
    assert np.abs(with_weight.deflection - without.deflection).max() > 0.05e-3
