"""The plan file: ``write_plan`` then ``read_plan`` gives back the Plan's arrays bit for bit, the
added keys (constraints, margins, search.pool, pivot) hold what they say, and no JSON value at
any key makes ``read_plan`` raise anything but a RobocalError with a message."""

from __future__ import annotations

import copy
import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robocal
from robocal.constraints import FloorClearance, JointMargin
from robocal.errors import RobocalError, ScenarioError
from robocal.measurements import Distance
from robocal.plan_file import dumps_plan, plan_to_dict, write_plan
from robocal.plan_reader import PlanBound, PlanFile, read_plan

SMALL = dict(candidates=32, force_directions=8, starts=2)


def _test_poses(robot, count=5):
    q = robot.random_configurations(count, np.random.default_rng(3))
    return q, np.tile([0.0, 100.0, 0.0, 0.0, 0.0, 0.0], (count, 1))


@pytest.fixture(scope="module")
def constrained_plan(planar):
    """Planar 2R, elasto-static, 3 experiments, a floor below the arm and a joint margin."""
    model = robocal.build_model(planar, "elastostatic")
    tq, tw = _test_poses(planar)
    problem = robocal.Problem(model, 1e-4, tq, tw,
                              constraints=(FloorClearance(-0.1), JointMargin(0.05)))
    return robocal.plan_experiments(problem, robocal.PlannerOptions(3, **SMALL))


@pytest.fixture(scope="module")
def written(constrained_plan, tmp_path_factory):
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    data = write_plan(constrained_plan, path)
    return path, data


def _same(a, b, what):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray), what
        assert a.dtype == b.dtype == np.float64 and a.shape == b.shape, what
        np.testing.assert_array_equal(a, b, err_msg=what)
    elif isinstance(a, dict) or hasattr(a, "keys"):
        assert list(a) == list(b), what
        for k in a:
            _same(a[k], b[k], f"{what}.{k}")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), what
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{what}[{i}]")
    else:
        assert a == b and type(a) is type(b), (what, a, b)


def test_read_plan_gives_back_the_plan(constrained_plan, written):
    """write_plan -> read_plan equals PlanFile.from_plan field by field, arrays bit for bit."""
    path, _ = written
    got, ref = read_plan(path), PlanFile.from_plan(constrained_plan)
    skip = {"name", "path", "robot"}
    for f in dataclasses.fields(PlanFile):
        if f.name not in skip:
            _same(getattr(got, f.name), getattr(ref, f.name), f.name)
    plan = constrained_plan
    np.testing.assert_array_equal(got.q, plan.q)
    np.testing.assert_array_equal(got.wrench_world, plan.wrench_world)
    np.testing.assert_array_equal(got.test_q, plan.problem.test_q)
    np.testing.assert_array_equal(got.test_wrench_world, plan.problem.test_wrench_world)
    np.testing.assert_array_equal(got.test_position_world, plan.problem.test_position_world)
    np.testing.assert_array_equal(got.covariance, plan.evaluation.covariance)
    assert got.name == "plan" and got.path == path and got.robot is None
    assert got.robot_source == "planar2r" and got.criterion == "test-pose"
    assert got.lower_bound == PlanBound(**{k: v for k, v in json.loads(path.read_text())[
        "lower_bound"].items()})
    for arr in (got.q, got.test_q, got.rms_error, got.margins["floor"]):
        assert not arr.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        got.q = None


def test_margins_are_the_constraint_values(constrained_plan, written, planar):
    """The arm lies in z = 0: its floor margin is 0.1 m; the joint margin is the closed form
    min(q - lower, upper - q) - 0.05 over the joints."""
    path, data = written
    got = read_plan(path)
    assert data["constraints"] == [{"name": "floor", "z_min_world": -0.1},
                                   {"name": "joint_margin", "margin": 0.05}]
    assert [dict(c) for c in got.constraints] == data["constraints"]
    np.testing.assert_allclose(got.margins["floor"], 0.1, atol=1e-12)
    q = constrained_plan.q
    closed = np.minimum(q - planar.lower, planar.upper - q).min(axis=1) - 0.05
    np.testing.assert_allclose(got.margins["joint_margin"], closed, atol=1e-12)
    assert all(set(e["margins"]) == {"floor", "joint_margin"} for e in data["experiments"])
    assert data["search"]["pool"] == "sobol"


def test_write_plan_two_and_three_arguments(constrained_plan, written, tmp_path):
    path, _ = written
    old = tmp_path / "old.json"
    write_plan(constrained_plan, "planar2r", old)
    assert old.read_bytes() == path.read_bytes()
    other = tmp_path / "other.json"
    write_plan(constrained_plan, "/robots/arm.urdf", other)
    assert read_plan(other).robot_source == "/robots/arm.urdf"
    assert dumps_plan(plan_to_dict(constrained_plan)) == path.read_text()


def test_a_user_pool_is_said_so(planar, tmp_path):
    model = robocal.build_model(planar, "elastostatic")
    tq, tw = _test_poses(planar)
    poses = planar.random_configurations(12, np.random.default_rng(7))
    plan = robocal.plan_experiments(robocal.Problem(model, 1e-4, tq, tw),
                                    robocal.PlannerOptions(2, **SMALL),
                                    candidates=poses)
    data = write_plan(plan, tmp_path / "user.json")
    assert data["search"]["pool"] == "user" and data["constraints"] == []
    assert "the user's candidate poses" in data["lower_bound"]["note"]
    chosen = {tuple(e["q"]) for e in data["experiments"]}
    assert chosen <= {tuple(p) for p in poses.tolist()}  # picked among them, not refined
    assert read_plan(tmp_path / "user.json").search["pool"] == "user"


def test_a_distance_plan_records_its_pivot(planar, tmp_path):
    model = robocal.build_model(planar, "geometric", Distance(pivot_world=(1.5, 0.2, 0.0)))
    tq, tw = _test_poses(planar)
    rows = model.rows_per_experiment
    m = math.ceil(len(model.parameter_names) / rows) + 2
    plan = robocal.plan_experiments(robocal.Problem(model, 1e-4, tq, tw * 0),
                                    robocal.PlannerOptions(m, criterion="D", exact=False, **SMALL))
    data = write_plan(plan, tmp_path / "distance.json")
    assert data["measurement"] == "distance" and data["pivot"] == [1.5, 0.2, 0.0]
    got = read_plan(tmp_path / "distance.json")
    assert got.measurement == "distance" and got.criterion == "D" and got.lower_bound is None
    np.testing.assert_array_equal(got.pivot_world, [1.5, 0.2, 0.0])
    assert {"pivot.px", "pivot.py", "pivot.pz"} & set(got.parameters + tuple(
        name for name, _ in got.dropped_parameters)) == {"pivot.px", "pivot.py", "pivot.pz"}


HAND = {"format": "robocal.plan/1", "robot": {"source": "planar2r"},
        "experiments": [{"q": [0.3, 1.2], "wrench": [0, 100, 0, 0, 0, 0]}, {"q": [0.9, -1.0]}]}


def test_a_hand_written_plan_has_none_for_what_it_lacks(planar):
    got = read_plan(HAND)
    np.testing.assert_array_equal(got.wrench_world, [[0, 100, 0, 0, 0, 0], [0] * 6])
    assert got.label == "plan, 2 exp." and got.test_pose_count == 0
    optional = [f.name for f in dataclasses.fields(PlanFile)
                if f.name not in ("name", "robot_source", "q", "wrench_world")]
    assert all(getattr(got, name) is None for name in optional), [
        name for name in optional if getattr(got, name) is not None]
    checked = read_plan(HAND, robot=planar)
    assert checked.robot is planar and got.load_robot().joint_names == planar.joint_names


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d["experiments"][0].update(q=[4.0, 0.0]),
         r"experiments\[0\].q\[0\] = 4 is outside the limits of joint 'joint1'"),
        (lambda d: d["experiments"][1].update(margins={"floor": 0.1}),
         r"experiments\[1\].margins: experiments\[0\] has no margins"),
        (lambda d: [e.update(margins={"floor": 0.1}) for e in d["experiments"]]
         and d["experiments"][1].update(margins={"wall": 0.1}),
         r"experiments\[1\].margins must name the constraints \['floor'\], got \['wall'\]"),
        (lambda d: [e.update(margins={"floor": "far"}) for e in d["experiments"]],
         r"experiments\[0\].margins.floor must be a finite number, got 'far'"),
        (lambda d: d.update(constraints=[{"z_min_world": 0.2}]),
         r"missing key 'constraints\[0\].name'"),
        (lambda d: d.update(search={"pool": "halton"}), "search.pool must be 'sobol' or 'user'"),
        (lambda d: d.update(pivot=[1.0, 2.0]), r"pivot \(\[x, y, z\], m\) must have shape \(3\)"),
        (lambda d: d.update(sigma=-1e-4), "sigma must be > 0"),
        (lambda d: d.update(seed=1.5), "seed must be a whole number >= 0"),
        (lambda d: d["robot"].update(tool_points=[]),
         r"robot.tool_points .* must have shape \(k, 3\), got shape \(0,\)"),
        (lambda d: d["experiments"][0].update(q=[True, 0.0]), "must hold numbers"),
        (lambda d: d["experiments"][0].update(q=[10**400, 0.0]),
         r"experiments\[0\].q holds a number too large to be finite"),
        (lambda d: d.update(test_poses=[{"q": [0, 1], "position": [0, 0, 0]}, {"q": [0, 1]}]),
         r"test_poses\[1\] lacks the position that test_poses\[0\] has"),
        (lambda d: d.update(predicted={"rms_error": [1e-4]}), "predicted needs the test_poses"),
        (lambda d: d["robot"].update(joint_names=["joint1", 2]),
         "robot.joint_names must be a list of names"),
    ],
)
def test_malformed_plans_name_the_key(edit, match, planar):
    data = copy.deepcopy(HAND)
    edit(data)
    with pytest.raises(ScenarioError, match=match):
        read_plan(data, robot=planar)


def test_file_errors(tmp_path):
    with pytest.raises(ScenarioError, match=r"plan file .*none.json does not exist"):
        read_plan(tmp_path / "none.json")
    (tmp_path / "nan.json").write_text(json.dumps(dict(HAND, sigma=float("nan"))))
    with pytest.raises(ScenarioError, match="sigma must be a finite number, got nan"):
        read_plan(tmp_path / "nan.json")
    (tmp_path / "bin.json").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match=r"plan file .*bin\.json starts with a UTF-16 byte-order "
                                            r"mark but is not valid UTF-16 at byte 2"):
        read_plan(tmp_path / "bin.json")
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ScenarioError, match="deep.json"):
        read_plan(tmp_path / "deep.json")


# -- fuzzing: any deletion or change of any key gives a PlanFile or a RobocalError --------------
JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.just(10**400)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=4),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                               max_size=3),
    max_leaves=6)


def _mutate(data, draw):
    """Walk down from the root to a random key or index; delete it or give it a random value."""
    node, depth = data, 0
    while True:
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        if not keys:
            return
        key = keys[draw(st.integers(0, len(keys) - 1))]
        child = node[key]
        if isinstance(child, (dict, list)) and child and draw(st.integers(0, 2)) and depth < 6:
            node, depth = child, depth + 1
            continue
        if draw(st.booleans()):
            del node[key]
        else:
            node[key] = draw(JSON)
        return


def _check_consistent(got: PlanFile):
    m, n = got.q.shape
    assert got.wrench_world.shape == (m, 6) and np.all(np.isfinite(got.q))
    if got.test_q is not None:
        assert got.test_q.shape[1] == n and got.test_wrench_world.shape == (len(got.test_q), 6)
    if got.rms_error is not None:
        assert got.rms_error.shape == (got.test_pose_count,) and np.all(got.rms_error >= 0)
    for v in (got.margins or {}).values():
        assert v.shape == (m,)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_fuzzed_plans_fail_only_with_a_message(written, planar, data):
    base = json.loads(written[0].read_text())
    plan = copy.deepcopy(base)
    for _ in range(data.draw(st.integers(1, 3))):
        _mutate(plan, data.draw)
    for robot in (None, planar):
        try:
            got = read_plan(plan, robot=robot)
        except RobocalError as err:
            assert str(err).startswith("plan") and len(str(err)) > 20
        else:
            _check_consistent(got)


@settings(max_examples=60, deadline=None)
@given(cut=st.integers(1, 10_000))
def test_truncated_files_fail_with_a_message(written, tmp_path_factory, cut):
    text = written[0].read_text()
    path = tmp_path_factory.getbasetemp() / "cut.json"
    path.write_text(text[:min(cut, len(text) - 2)])
    with pytest.raises(ScenarioError, match="is not valid JSON"):
        read_plan(path)
