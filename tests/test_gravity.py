"""The arm's own weight in the elasto-static and combined models (robocal.models.gravity).

The rows' gravity term is checked against finite differences of the nonlinear deflection of
robots with perturbed compliances (dq = K (J^T W - g(q + dq))), the sign convention against a
point mass's weight written as a wrench, and gravity off against the reference model.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robocal
from robocal.errors import InvalidInput, ScenarioError
from robocal.loads import weight_wrench_world
from robocal.models import build_model
from robocal.models.gravity import G, arm_mass, gravity_load
from robocal.scenario import scenario_from_dict

POINTS = [[0.0, 0.0, 0.0], [0.06, -0.04, -0.05]]


@pytest.fixture(scope="module")
def kr270():
    return robocal.load_robot("kuka_kr270_r2700", tool_points=POINTS)


def _central_difference(model, qs, w, values, eps):
    """(measure(+eps values) - measure(-eps values)) / (2 eps): the first-order term, with the
    even (second-order) terms of the nonlinear deflection cancelled."""
    plus = model.apply(eps * values).measure(qs, w)
    minus = model.apply(-eps * values).measure(qs, w)
    return ((plus - minus) / (2 * eps)).reshape(len(qs), -1)


@pytest.mark.parametrize("kind", ["elastostatic", "combined"])
@pytest.mark.parametrize("loaded", [False, True])
def test_gravity_rows_match_finite_differences_of_the_deflection(kr270, kind, loaded):
    model = build_model(kr270, kind, "position", gravity=True)
    rng = np.random.default_rng(5)
    qs = kr270.random_configurations(4, rng)
    w = np.zeros((4, 6))
    if loaded:
        w[:, :3] = rng.normal(size=(4, 3)) * 300.0
        w[:, 3:] = rng.normal(size=(4, 3)) * 30.0
    B = model.rows(qs, w)
    compliance = [i for i, p in enumerate(model.parameters) if p.kind == "compliance"]
    values = np.zeros(len(model.parameters))
    values[compliance] = kr270.nominal_compliance[[model.parameters[i].index for i in compliance]]
    linear = np.einsum("arp,p->ar", B, values)
    fd = _central_difference(model, qs, w, values, 1e-3)
    assert np.abs(linear).max() > 1e-4  # the arm's weight alone deflects it by about a mm
    assert np.abs(fd - linear).max() < 1e-6 * np.abs(linear).max()


def test_gravity_test_rows_match_finite_differences(kr270):
    model = build_model(kr270, "elastostatic", gravity=True)
    qs = kr270.random_configurations(3, np.random.default_rng(8))
    values = np.array([kr270.nominal_compliance[p.index] for p in model.parameters])
    B0 = model.test_rows(qs)
    eps = 1e-3
    # the working point's position under the arm's weight only: deflect, then read
    plus = model.apply(eps * values)
    minus = model.apply(-eps * values)
    moved = [(plus.robot.tool_point_positions(q + plus.deflection(q, np.zeros(6)))[0]
              - minus.robot.tool_point_positions(q + minus.deflection(q, np.zeros(6)))[0])
             / (2 * eps) for q in qs]
    assert np.abs(B0 @ values).max() > 1e-4
    assert np.abs(np.array(moved) - B0 @ values).max() < 1e-6 * np.abs(B0 @ values).max()


def test_no_gravity_no_unloaded_rows(kr270):
    """Without gravity an unloaded experiment tells nothing about compliances; with it, the
    compliance columns of the joints the weight loads are the weight's torques times J."""
    qs = kr270.random_configurations(3, np.random.default_rng(1))
    off = build_model(kr270, "elastostatic").rows(qs)
    on = build_model(kr270, "elastostatic", gravity=True)
    assert np.all(off == 0)
    tau = gravity_load(kr270, qs)
    _, J = zip(*(kr270.point_jacobians(q) for q in qs))
    full = np.stack(J)[:, :, :3] * tau[:, None, None, :]  # (N, k, 3, n)
    kept = [p.index for p in on.parameters]
    np.testing.assert_allclose(on.rows(qs), full.reshape(3, -1, 6)[:, :, kept], rtol=1e-12,
                               atol=1e-18)


def test_gravity_off_is_the_reference_model(kr270):
    rng = np.random.default_rng(3)
    qs = kr270.random_configurations(5, rng)
    w = np.zeros((5, 6))
    w[:, :3] = rng.normal(size=(5, 3)) * 500
    a = build_model(kr270, "combined")
    b = build_model(kr270, "combined", gravity=False)
    assert np.array_equal(a.rows(qs, w), b.rows(qs, w))
    assert np.array_equal(a.column_scale, b.column_scale)
    assert a.apply(np.zeros(len(a.parameters))).gravity is None


def test_hung_mass_wrench_is_the_gravity_of_a_point_mass(kr270):
    """J^T W of a hung weight's wrench equals the joint load -g(q) of that point mass alone
    (the URDF's inertias replaced by it): the sign convention and the moment of the offset."""
    mass, com_tool = 37.0, np.array([0.08, -0.05, 0.12])
    model = kr270.model.copy()
    for j in range(model.njoints):
        model.inertias[j] = pin.Inertia.Zero()
    frame = model.frames[kr270.tool_frame_id]
    com_joint = frame.placement.act(com_tool)
    model.inertias[frame.parentJoint] = pin.Inertia(mass, com_joint, np.zeros((3, 3)))
    point_mass_robot = replace(kr270, model=model)
    qs = kr270.random_configurations(4, np.random.default_rng(4))
    R = np.array([kr270.transform_tool_to_world(q).rotation for q in qs])
    W = weight_wrench_world(R, np.full(4, mass), com_tool, kr270.tool_points[0])
    tau_wrench = np.array([kr270.point_jacobians(q)[1][0].T @ w for q, w in zip(qs, W)])
    np.testing.assert_allclose(gravity_load(point_mass_robot, qs), tau_wrench, rtol=1e-10,
                               atol=1e-9)


def test_shipped_arms_weigh_what_their_data_sheets_say():
    # moving links only (the base is fixed): data-sheet mass minus the base's share
    for name, total in (("kuka_kr270_r2700", 1100), ("abb_irb6700_200_260", 1170),
                        ("fanuc_m710ic_50", 560)):
        robot = robocal.load_robot(name)
        assert 0.7 * total < arm_mass(robot) < total
        q = np.zeros(robot.dof)
        q[1] = -0.5  # upper arm tilted: the shoulder carries the arm's weight
        assert abs(gravity_load(robot, q[None])[0, 1]) > 50 * G


def test_gravity_without_inertias_is_refused(planar):
    with pytest.raises(InvalidInput, match="inertial"):
        build_model(planar, "elastostatic", gravity=True)
    raw = {"robot": {"source": "planar2r", "gravity": True},
           "calibration": {"model": "elastostatic", "sigma": 1e-4, "experiments": 2,
                           "force_max": 10.0},
           "test_poses": [{"q": [0.1, 0.2]}]}
    with pytest.raises(ScenarioError, match=r"\[robot\].*inertial"):
        scenario_from_dict(raw, Path("."))
    raw["robot"]["gravity"] = "yes"
    with pytest.raises(ScenarioError, match="gravity must be true or false"):
        scenario_from_dict(raw, Path("."))
    with pytest.raises(InvalidInput, match="gravity must be true or false"):
        build_model(planar, "elastostatic", gravity=1)


def test_gravity_false_plans_the_shipped_example_unchanged():
    """``[robot] gravity = false`` is the default: the same plan, byte for byte, and the plan
    file records it."""
    from robocal.plan_file import dumps_plan, plan_to_dict
    from robocal.scenario import tomllib

    path = Path(__file__).resolve().parent.parent / "scripts" / "examples" / "paper_2r_one.toml"
    raw = tomllib.loads(path.read_text())
    default = scenario_from_dict(raw, path.parent)
    raw["robot"]["gravity"] = False
    explicit = scenario_from_dict(raw, path.parent)
    a, b = (dumps_plan(plan_to_dict(robocal.plan_experiments(s.problem, s.options)))
            for s in (default, explicit))
    assert a == b and '"gravity": false' in a


def test_compliances_identified_from_the_arms_weight_alone():
    """Round trip with no external force: measurements of a perturbed KR 270 deflected by its own
    weight only identify the compliances the weight loads (A2-A5; A1 is vertical, A6 on the
    flange axis), each within 4 standard deviations of the truth."""
    from robocal.identification.identify import identify
    from robocal.identification.simulate import simulate_measurements
    from robocal.loads import HungWeights

    robot = robocal.load_robot("kuka_kr270_r2700", tool_points=[
        [0.0, 0.0, 0.0], [0.1, 0.05, -0.05], [-0.08, 0.06, -0.1]])
    # the pool of hung weights (vertical loads, like gravity) leaves A1 out
    model = build_model(robot, "elastostatic", gravity=True,
                        loads=HungWeights((1.0,), (0.0, 0.0, 0.1)))
    assert model.parameter_names == ("joint_a2.k", "joint_a3.k", "joint_a4.k", "joint_a5.k")
    true = np.array([robot.nominal_compliance[p.index] for p in model.parameters])
    true *= [1.2, 0.8, 1.3, 0.9]
    rng = np.random.default_rng(0)
    q = robot.random_configurations(30, rng)
    table = simulate_measurements(model.apply(true), q, None, 3e-5, rng)  # unloaded
    ident = identify(model, table, 3e-5, cross_validate=False)
    std = np.array([next(p.std for p in ident.parameters if p.name == n)
                    for n in model.parameter_names])
    assert np.all(np.abs(ident.values - true) < 4 * std)
    assert std[0] < 0.01 * true[0] and std[1] < 0.1 * true[1]  # the shoulder and elbow: well


def test_gravity_in_a_geometric_model_is_said_to_do_nothing(kr270):
    """A geometric model has no compliances to carry the weight: gravity = true is reported as
    having no effect (not silently kept), and not for the combined model, which models it."""
    from robocal.planning.problem import Problem
    from robocal.planning.unmodelled import unmodelled_effects

    q = kr270.random_configurations(2, np.random.default_rng(0))
    names = {}
    for kind in ("geometric", "combined"):
        for gravity in (False, True):
            model = build_model(kr270, kind, gravity=gravity)
            problem = Problem(model, 3e-5, q, np.zeros((2, 6)))
            names[kind, gravity] = [e.name for e in unmodelled_effects(problem)]
    assert "gravity" in names["geometric", True]
    assert all("gravity" not in names[k] for k in names if k != ("geometric", True))
