"""Calibration loads (robocal.loads): hung weights against their closed form, the pool they make,
the plans that choose among them, and the scenario and plan-file keys."""

from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal.criteria import get_criterion
from robocal.errors import InvalidInput, ScenarioError
from robocal.loads import FreeForce, HungWeights, weight_wrench_world
from robocal.models import build_model
from robocal.models.gravity import G
from robocal.plan_file import plan_to_dict
from robocal.planning.candidates import build_pool
from robocal.planning.refine import refine
from robocal.scenario import scenario_from_dict

MASSES = (20.0, 50.0)
COM = (0.05, -0.02, 0.15)


@pytest.fixture(scope="module")
def kr270():
    return robocal.load_robot("kuka_kr270_r2700", tool_points=[[0.0, 0.0, 0.0],
                                                               [0.04, 0.03, -0.02]])


def _weights(robot):
    return HungWeights(MASSES, COM, tuple(robot.tool_points[0]))


def test_weight_wrench_closed_form():
    # tool frame turned 90 deg about world z: tool x is world y
    R = np.array([[[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]])
    w = weight_wrench_world(R, [10.0], load_com_tool=[0.3, 0.0, -0.1],
                            point_tool=[0.1, 0.0, 0.0])
    # r = R (com - p0) = R [0.2, 0, -0.1] = [0, 0.2, -0.1]; f = [0, 0, -10 G]
    # r x f = [0.2 * (-10 G) - 0, 0, 0] = [-2 G, 0, 0]
    np.testing.assert_allclose(w[0], [0, 0, -10 * G, -2 * G, 0, 0], atol=1e-12)
    assert weight_wrench_world(np.eye(3)[None], [0.0], [0.1, 0.2, 0.3], [0, 0, 0]).tolist() == [
        [0.0] * 6]  # unloaded: zeros, no -0.0 in plan files
    # a load whose centre of mass is the working point exerts no moment, in any orientation
    Rs = robocal.load_robot("ur10").transform_tool_to_world(np.ones(6)).rotation[None]
    assert np.all(weight_wrench_world(Rs, [3.0], [0.1, 0, 0], [0.1, 0, 0])[:, 3:] == 0)


def test_pool_holds_each_configuration_with_each_mass(kr270):
    model = build_model(kr270, "combined", loads=_weights(kr270))
    pool = build_pool(model, 16, 12, 1000.0, model.row_sigma(1e-4, None),
                      np.random.default_rng(0), loads=_weights(kr270))
    assert len(pool) == 16 * 3  # each configuration x (20 kg, 50 kg, unloaded)
    q = pool.q.reshape(16, 3, -1)
    assert np.all(q == q[:, :1])
    fz = pool.wrench_world[:, 2].reshape(16, 3)
    np.testing.assert_allclose(fz, np.tile([-20 * G, -50 * G, 0.0], (16, 1)), rtol=1e-15)
    assert np.all(pool.wrench_world[:, :2] == 0)  # straight down in the world
    for qa, wa in zip(pool.q, pool.wrench_world):
        R = kr270.transform_tool_to_world(qa).rotation
        r = R @ (np.array(COM) - kr270.tool_points[0])
        np.testing.assert_allclose(wa[3:], np.cross(r, wa[:3]), atol=1e-9)
    elastic = build_model(kr270, "elastostatic", loads=_weights(kr270))
    pool = build_pool(elastic, 8, 12, 1000.0, elastic.row_sigma(1e-4, None),
                      np.random.default_rng(0), loads=_weights(kr270))
    assert len(pool) == 16 and np.all(pool.wrench_world[:, 2] < 0)  # no unloaded candidate


def test_free_force_pool_is_todays(kr270):
    model = build_model(kr270, "combined")
    args = (model, 8, 5, 700.0, model.row_sigma(1e-4, None))
    a = build_pool(*args, np.random.default_rng(3))
    b = build_pool(*args, np.random.default_rng(3), loads=FreeForce(700.0, 5))
    assert np.array_equal(a.wrench_world, b.wrench_world) and np.array_equal(a.rows, b.rows)


def test_weights_leave_a_vertical_axis_unidentified(kr270):
    """Weights pull straight down: no experiment loads the vertical axis A1, whose compliance is
    dropped (a free force loads it)."""
    weights = build_model(kr270, "elastostatic", loads=_weights(kr270))
    free = build_model(kr270, "elastostatic")
    assert "joint_a1.k" in free.parameter_names
    assert "joint_a1.k" not in weights.parameter_names
    assert any(d.name == "joint_a1.k" and "structurally" in d.reason for d in weights.dropped)


def test_refine_moves_q_with_the_chosen_masses_fixed(kr270):
    loads = _weights(kr270)
    model = build_model(kr270, "elastostatic", loads=loads)
    rng = np.random.default_rng(2)
    q0 = kr270.random_configurations(8, rng)
    q0[:, 1] = np.clip(q0[:, 1], kr270.lower[1] + 0.1, kr270.upper[1] - 0.1)
    masses = np.array([20.0, 50.0] * 4)
    R = np.array([kr270.transform_tool_to_world(q).rotation for q in q0])
    w0 = loads.wrench_world(R, masses)
    res = refine(model, get_criterion("D"), q0, w0, model.row_sigma(1e-4, None), 1000.0,
                 max_iterations=5, wrench_of=loads.wrench_of(kr270, w0))
    assert res.accepted and np.abs(res.q - q0).max() > 1e-6
    np.testing.assert_array_equal(loads.hung_masses(res.wrench_world), masses)
    R = np.array([kr270.transform_tool_to_world(q).rotation for q in res.q])
    np.testing.assert_allclose(res.wrench_world, loads.wrench_world(R, masses), atol=1e-12)


def _raw(**calibration):
    cal = {"model": "elastostatic", "sigma": 5e-5, "experiments": 8, "loads": "weights",
           "masses": list(MASSES), "load_com": list(COM)}
    cal.update(calibration)
    return {"robot": {"source": "kuka_kr270_r2700"}, "calibration": cal,
            "planner": {"candidates": 32, "starts": 1, "bound_iterations": 200},
            "test_poses": [{"q": [0.2, -1.0, 0.5, 0.1, 0.6, 0.0]},
                           {"q": [-0.4, -1.4, 0.9, -0.3, -0.5, 0.4]}]}


def test_plan_with_weights_chooses_masses_from_the_list():
    scenario = scenario_from_dict(_raw(), Path("."))
    plan = robocal.plan_experiments(scenario.problem, scenario.options)
    data = plan_to_dict(plan)
    assert data["loads"] == {"kind": "weights", "masses": list(MASSES), "load_com": list(COM)}
    assert data["gravity"] is False
    masses = [e["mass"] for e in data["experiments"]]
    assert set(masses) <= set(MASSES)
    robot = scenario.robot
    for e in data["experiments"]:  # the recorded wrench is the recorded mass at the recorded q
        R = robot.transform_tool_to_world(e["q"]).rotation
        expected = weight_wrench_world(R[None], [e["mass"]], COM, robot.tool_points[0])[0]
        np.testing.assert_allclose(e["wrench"], expected, atol=1e-9)
    back = robocal.read_plan(data)
    assert back.loads["masses"] == MASSES and back.gravity is False
    np.testing.assert_array_equal(back.mass, masses)


def test_free_force_plan_file_has_no_mass():
    raw = _raw(loads="force")
    del raw["calibration"]["masses"], raw["calibration"]["load_com"]
    scenario = scenario_from_dict(raw, Path("."))
    data = plan_to_dict(robocal.plan_experiments(scenario.problem, scenario.options))
    assert "loads" not in data and all("mass" not in e for e in data["experiments"])
    assert robocal.read_plan(data).mass is None


@pytest.mark.parametrize("change, message", [
    ({"loads": "sandbags"}, "loads = 'sandbags'; valid: 'force', 'weights'"),
    ({"masses": None}, "needs masses"),
    ({"load_com": None}, "needs load_com"),
    ({"masses": [20.0, -5.0]}, "positive masses"),
    ({"masses": [20.0, 20.0]}, "distinct"),
    ({"masses": ["20 kg"]}, "list of numbers"),
    ({"load_com": [0.0, 150.0, 0.0]}, "within 10 m"),
    ({"masses": [20.0, 150.0]}, "150 kg, weighs 1471.0 N, more than force_max = 1000 N"),
    ({"loads": "force"}, "describe hung weights"),
])
def test_scenario_load_errors(change, message):
    raw = _raw()
    for k, v in change.items():
        if v is None:
            del raw["calibration"][k]
        else:
            raw["calibration"][k] = v
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(").replace("[", r"\[")):
        scenario_from_dict(raw, Path("."))


def test_hung_weights_checks():
    with pytest.raises(InvalidInput, match="load_com"):
        HungWeights((1.0,), (0.0, 0.0))
    with pytest.raises(InvalidInput, match="non-empty"):
        HungWeights((), (0.0, 0.0, 0.0))
    w = HungWeights((5.0, 10.0), (0.0, 0.0, 0.1))
    wrench = w.wrench_world(np.repeat(np.eye(3)[None], 3, axis=0), [10.0, 0.0, 5.0])
    assert w.hung_masses(wrench).tolist() == [10.0, 0.0, 5.0]


def test_weights_that_load_no_joint_are_refused_with_what_to_do():
    """The planar 2R arm's joints are vertical: hung weights (along -z) load neither, so its
    elasto-static model identifies nothing; the refusal names the parameters and the free
    force instead of failing later on an empty model."""
    robot = robocal.load_robot("planar2r")
    weights = HungWeights((5.0, 10.0), (0.0, 0.0, 0.05), tuple(robot.tool_points[0]))
    with pytest.raises(InvalidInput, match=r"identifies no parameter \(joint1.k structurally "
                                           r".*loads = \"force\""):
        build_model(robot, "elastostatic", force=weights.largest_force, loads=weights)
    assert build_model(robot, "elastostatic", force=100.0).parameter_names  # a free force does


@pytest.mark.parametrize("gravity, weights", [(False, True), (True, False), (True, True)])
def test_a_plan_file_alone_rebuilds_the_scenarios_model(gravity, weights):
    """``robocal simulate PLAN.json`` without the scenario: the model rebuilt from the file
    keeps the arm's weight (``gravity``) and the hung weights (``loads``), so its prediction is
    the scenario's, not that of a free force without gravity."""
    from robocal.evaluation import evaluate
    from robocal.simulation.plan_problem import problem_from_plan

    raw = _raw()
    raw["robot"]["gravity"] = gravity
    if not weights:
        raw["calibration"]["loads"] = "force"
        del raw["calibration"]["masses"], raw["calibration"]["load_com"]
    scenario = scenario_from_dict(raw, Path("."))
    plan = robocal.plan_experiments(scenario.problem, scenario.options)
    rebuilt = problem_from_plan(robocal.read_plan(plan_to_dict(plan)))
    a, b = scenario.problem, rebuilt
    assert b.model.parameter_names == a.model.parameter_names and b.model.gravity is gravity
    assert (b.model.loads is None) is (not weights)
    ea, eb = (evaluate(pb.model, plan.q, plan.wrench_world, pb.test_q, pb.test_wrench_world,
                       pb.sigma) for pb in (a, b))
    np.testing.assert_allclose(eb.rms_error, ea.rms_error, rtol=1e-12)
