"""Several tracker stations: per-station row blocks and the frames of stations 2..k.

Checks: the station columns against finite differences of the measured point re-expressed in a
moved station frame (position and orientation); the model's rows are the wrapped model's per
station plus those columns; a two-station design's information is the sum of each station's
visible blocks; the reduction keeps the wrapped model's set, adds the station frames and reports
a redundant one (a rotation about the line every measured point lies on); a two-station plan
runs end to end, its plan file lists the station parameters and identification recovers the
second station's frame; one station changes nothing.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robocal
from robocal.criteria import information_matrix
from robocal.errors import InvalidInput
from robocal.identification import identify, simulate_measurements
from robocal.identification.table import MeasurementTable
from robocal.models import build_model
from robocal.models.stations import (
    StationModel,
    robot_model,
    station_columns,
    station_model,
    station_parameters,
)
from robocal.planning.exact import SMALL_POOL
from robocal.planning.visibility import mask_rows, row_mask
from robocal.scenario import scenario_from_dict

sys.path.insert(0, str(Path(__file__).parent))
from test_cell_planning import _raw  # noqa: E402

STATIONS = [[0.95, 0.0, 2.0], [-1.0, 1.0, 1.5]]
POINTS = [[0.0, 0.0, 0.05], [-0.1, 0.0, 0.05], [0.0, 0.08, 0.05]]


def _measured(T: pin.SE3, p_world, R_world):
    """What a station of frame ``T`` (transform_tracker_to_world) reads of a point and frame."""
    Ti = T.inverse()
    return Ti.act(p_world), Ti.rotation @ R_world


@pytest.mark.parametrize("orient", [False, True])
def test_station_columns_are_the_derivative_of_the_reading_in_a_moved_frame(orient):
    rng = np.random.default_rng(3)
    c = np.array([1.2, -0.4, 1.7])
    T0 = pin.SE3(np.eye(3), c)  # a [tracker] station: world-aligned at xyz
    p = rng.normal(size=(4, 2, 3))
    R = [pin.exp3(rng.normal(size=3)) for _ in range(2)]
    cols = station_columns(p, c, orient)  # (4, 2 * r, 6)
    r = 6 if orient else 3
    h = 1e-6
    for a in range(4):
        for t in range(2):
            y0, Ry0 = _measured(T0, p[a, t], R[t])
            for j in range(6):
                xi = np.zeros(6)
                xi[j] = h
                yp, Rp = _measured(T0 * pin.exp6(pin.Motion(xi)), p[a, t], R[t])
                ym, Rm = _measured(T0 * pin.exp6(pin.Motion(-xi)), p[a, t], R[t])
                block = cols[a, r * t : r * t + r, j]
                np.testing.assert_allclose(block[:3], (yp - ym) / (2 * h), atol=1e-8)
                if orient:  # world-aligned rotation of the reading
                    d = (pin.log3(Rp @ Ry0.T) - pin.log3(Rm @ Ry0.T)) / (2 * h)
                    np.testing.assert_allclose(block[3:], d, atol=1e-8)


def _planar(kind="geometric", measurement="position"):
    robot = robocal.load_robot("planar2r", tool_points=POINTS)
    return build_model(robot, kind, measurement, seed=0, force=100.0)


@pytest.mark.parametrize("kind,measurement", [("geometric", "position"), ("combined", "pose"),
                                              ("elastostatic", "position")])
def test_rows_are_the_model_per_station_and_the_frames_of_stations_2_on(kind, measurement):
    inner = _planar(kind, measurement)
    model = StationModel(inner, STATIONS + [[0.0, -1.5, 1.0]])
    rng = np.random.default_rng(0)
    q = inner.robot.random_configurations(5, rng)
    w = np.zeros((5, 6))
    w[:, 1] = 100.0
    B = model.rows(q, w)
    B_in = inner.rows(q, w)
    p_in, r = B_in.shape[2], B_in.shape[1]
    assert B.shape == (5, 3 * r, p_in + 12) and model.rows_per_experiment == 3 * r
    assert model.parameter_names == inner.parameter_names + tuple(
        f"tracker{s}.{c}" for s in (2, 3) for c in ("tx", "ty", "tz", "rx", "ry", "rz"))
    pts = inner.kinematics(q).point_position_world
    for s in range(3):
        rows = B[:, s * r : (s + 1) * r]
        np.testing.assert_array_equal(rows[:, :, :p_in], B_in)
        for o in range(1, 3):
            expect = station_columns(pts, model.station_xyz[o], measurement == "pose") \
                if o == s else 0.0
            np.testing.assert_array_equal(rows[:, :, p_in + 6 * (o - 1) : p_in + 6 * o], expect)
    # the test pose error is the robot's: station columns are zero there
    G = model.test_rows(q, w)
    np.testing.assert_array_equal(G[:, :, :p_in], inner.test_rows(q, w))
    assert not G[:, :, p_in:].any()
    np.testing.assert_array_equal(model.row_sigma(1e-4, 1e-5),
                                  np.tile(inner.row_sigma(1e-4, 1e-5), 3))
    # values: the robot carries the model's share, station frames do not move it
    v = rng.normal(size=len(model.parameters)) * 1e-4
    if kind != "geometric":
        v[[i for i, p in enumerate(model.parameters) if p.kind == "compliance"]] = 1e-6
    np.testing.assert_allclose(model.apply(v).measure(q, w),
                               inner.apply(v[:p_in]).measure(q, w))


def test_two_station_information_is_the_sum_of_each_stations_visible_blocks():
    inner = _planar()
    model = StationModel(inner, STATIONS)
    rng = np.random.default_rng(1)
    q = inner.robot.random_configurations(12, rng)
    visible = rng.random((12, 2, 3)) < 0.6
    B = mask_rows(model.rows(q), visible, per_station=True)
    M = information_matrix(B)
    # each station separately: the wrapped model's rows of the targets it sees, and its frame
    pts = inner.kinematics(q).point_position_world
    B_in = inner.rows(q)
    p = B.shape[2]
    total = np.zeros((p, p))
    for s in range(2):
        cols = np.zeros(B_in.shape[:2] + (6,)) if s == 0 else station_columns(
            pts, STATIONS[s], False)
        Bs = np.concatenate([B_in, cols], axis=2)
        seen = np.repeat(visible[:, s], 3, axis=1)
        total += np.einsum("nri,nrj->ij", Bs * seen[:, :, None], Bs * seen[:, :, None])
    np.testing.assert_allclose(M, total, rtol=1e-12, atol=1e-12 * np.abs(total).max())
    # the mask is the tracker's row order (station, target, row); one station: target-major
    assert row_mask(visible, 18, per_station=True).tolist() == np.repeat(
        visible.reshape(12, -1), 3, axis=1).tolist()
    np.testing.assert_array_equal(row_mask(visible[:, :1], 9), row_mask(visible[:, :1], 9, True))


def test_the_reduction_keeps_the_models_set_adds_the_frames_and_reports_a_redundant_one(tmp_path):
    for kind in ("geometric", "combined", "elastostatic"):
        inner = _planar(kind)
        model = StationModel(inner, STATIONS)
        assert model.parameter_names[: len(inner.parameter_names)] == inner.parameter_names
        assert [p.name for p in model.station_parameters] == [
            p.name for p in station_parameters(2)]
        assert model.dropped == inner.dropped  # nothing more is redundant
        assert "2 tracker stations: 6 of 6 station frame parameters" in model.describe()
    # two slides along x: every measured point lies on the x axis, so a rotation of station 2 about
    # it moves every reading alike: a translation (the reduction says which)
    urdf = tmp_path / "slider.urdf"
    urdf.write_text("""<robot name="slider">
      <link name="base"/><link name="carriage"/><link name="ram"/><link name="tip"/>
      <joint name="track" type="prismatic"><parent link="base"/><child link="carriage"/>
        <axis xyz="1 0 0"/><limit lower="0" upper="3" effort="1" velocity="1"/></joint>
      <joint name="ram" type="prismatic"><parent link="carriage"/><child link="ram"/>
        <axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
      <joint name="fix" type="fixed"><parent link="ram"/><child link="tip"/>
        <origin xyz="0.5 0 0"/></joint></robot>""")
    slider = build_model(robocal.load_robot(urdf), "geometric", "position")
    model = StationModel(slider, [[0.0, 0.0, 2.0], [1.0, 2.0, 1.0]])
    extra = [d for d in model.dropped if d not in slider.dropped]
    assert [d.name for d in extra] == ["tracker2.rx"]
    assert extra[0].reason.startswith("linear combination of kept parameters")
    assert "tracker2.ty" in extra[0].reason and "tracker2.tz" in extra[0].reason
    assert {"tracker2.tx", "tracker2.ty", "tracker2.tz", "tracker2.ry",
            "tracker2.rz"} <= set(model.parameter_names)


def test_one_station_or_a_distance_measurement_keeps_the_model():
    inner = _planar()
    los = robocal.cell.LineOfSight((robocal.cell.TrackerStation(STATIONS[0]),))
    assert station_model(inner, los) is inner and station_model(inner, None) is inner
    two = robocal.cell.LineOfSight(tuple(robocal.cell.TrackerStation(s) for s in STATIONS))
    wrapped = station_model(inner, two)
    assert isinstance(wrapped, StationModel) and robot_model(wrapped) is inner
    dist = build_model(inner.robot, "geometric",
                       robocal.measurements.Distance(pivot_world=(0.2, 0.0, 0.0)))
    assert station_model(dist, two) is dist
    with pytest.raises(InvalidInput, match="two or more station"):
        StationModel(inner, STATIONS[:1])


def _two_station_raw(**calibration):
    raw = _raw(calibration={"model": "geometric", "experiments": 8, **calibration})
    raw["robot"]["tool_points"] = POINTS
    # a pool above SMALL_POOL: one exchange start and no proof of optimality (on a small pool the
    # planner runs 24 starts and a branch and bound, 15-20 s here), these tests are not about them
    raw["planner"] = {"candidates": SMALL_POOL + 16, "starts": 1, "refine": False}
    raw["test_path"].update(start=[-0.6, 0.4, 0.05], end=[0.6, 0.4, 0.05])
    raw["tracker"] = [{"xyz": STATIONS[0]}, {"xyz": STATIONS[1], "range": [0.5, 2.3]}]
    return raw


def test_a_two_station_plan_identifies_the_second_stations_frame(tmp_path):
    sc = scenario_from_dict(_two_station_raw(), tmp_path)
    model = sc.problem.model
    assert isinstance(model, StationModel)
    plan = robocal.plan_experiments(sc.problem, sc.options)
    names = plan.evaluation.parameters
    assert names[-6:] == tuple(p.name for p in station_parameters(2))
    vis = plan.evaluation.cell.visibility.visible
    assert not vis[:, 1].all() and vis[:, 1].any()  # station 2's range hides some targets
    # the plan's information is that of the rows each station sees
    from robocal.evaluation import evaluate

    ev_all = evaluate(model, plan.q, plan.wrench_world, sc.problem.test_q,
                      sc.problem.test_wrench_world, sc.problem.sigma)
    assert plan.evaluation.max_rms_error > ev_all.max_rms_error  # hidden rows count for nothing
    path = tmp_path / "two.plan.json"
    robocal.plan_file.write_plan(plan, path)
    data = json.loads(path.read_text())
    assert data["parameters"][-6:] == list(names[-6:])
    assert len(data["experiments"][0]["visible"]) == 6  # per station and tool point
    # measurements from both stations in their own frames; station 2 turned and moved
    truth = model.inner.apply(np.random.default_rng(5).normal(size=len(model.inner.parameters))
                              * 2e-4)
    frames = [pin.SE3(np.eye(3), np.array(STATIONS[0])),
              pin.SE3(pin.rpy.rpyToMatrix(0.02, -0.01, 0.4), np.array(STATIONS[1]))]
    tables = [simulate_measurements(truth, plan.q, plan.wrench_world, 1e-7,
                                    np.random.default_rng(s), transform_tracker_to_world=T)
              for s, T in enumerate(frames)]
    keep = [(s, e) for s in range(2) for e in range(len(tables[s]))
            if vis[int(tables[s].experiment[e]) - 1, s, tables[s].target[e]]]
    pick = lambda f: [f(tables[s], e) for s, e in keep]  # noqa: E731
    table = MeasurementTable(
        "position", tables[0].joint_names, tuple(pick(lambda t, e: t.experiment[e])),
        pick(lambda t, e: t.repeat[e]), tuple(str(s + 1) for s, _ in keep),
        pick(lambda t, e: t.q[e]), pick(lambda t, e: t.wrench_world[e]),
        pick(lambda t, e: t.target[e]), position_tracker=pick(lambda t, e: t.position_tracker[e]),
        source="simulated")
    ident = identify(model, table, sc.problem.sigma, cross_validate=False)
    assert ident.stations == ("1", "2")
    # the frames absorb the base errors alike: station 2 relative to station 1 is exact
    rel = ident.frames[0].inverse() * ident.frames[1]
    true_rel = frames[0].inverse() * frames[1]
    np.testing.assert_allclose(pin.log6(rel.inverse() * true_rel).vector, 0.0, atol=1e-5)
    assert np.all(ident.frame_std[1] > 0)


def test_a_station_that_sees_nothing_is_refused(tmp_path):
    raw = _two_station_raw()
    raw["tracker"][1]["range"] = [9.0, 10.0]
    sc = scenario_from_dict(raw, tmp_path)
    with pytest.raises(InvalidInput, match="tracker 2.*sees no target.*cannot be identified"):
        robocal.plan_experiments(sc.problem, sc.options)


def test_one_station_plans_are_unchanged(tmp_path):
    raw = _two_station_raw()
    raw["tracker"] = raw["tracker"][0]
    sc = scenario_from_dict(raw, tmp_path)
    assert not isinstance(sc.problem.model, StationModel)
    assert not any(n.startswith("tracker") for n in sc.problem.model.parameter_names)


def test_the_sheet_of_a_two_station_plan_has_a_line_per_station_and_target_seen(tmp_path):
    from robocal.identification.sheet import write_sheet

    sc = scenario_from_dict(_two_station_raw(experiments=6), tmp_path)
    plan = robocal.plan_experiments(sc.problem, sc.options)
    path = tmp_path / "two.plan.json"
    robocal.plan_file.write_plan(plan, path)
    sheet = write_sheet(robocal.read_plan(path), tmp_path / "sheet.csv")
    lines = [x.split(",") for x in sheet.read_text().splitlines() if not x.startswith("#")]
    head, rows = lines[0], lines[1:]
    assert head[:3] == ["experiment", "repeat", "station"]
    vis = plan.evaluation.cell.visibility.visible  # (m, s, k), plan order = file order
    expect = [[str(e + 1), "1", str(s + 1), str(t)] for e in range(len(vis))
              for s, t in np.argwhere(vis[e])]
    assert [[r[0], r[1], r[2], r[head.index("target")]] for r in rows] == expect
    # one station: no station column, every target
    raw = _two_station_raw(experiments=6)
    raw["tracker"] = raw["tracker"][0]
    one = scenario_from_dict(raw, tmp_path)
    p1 = robocal.plan_experiments(one.problem, one.options)
    robocal.plan_file.write_plan(p1, tmp_path / "one.plan.json")
    text = write_sheet(robocal.read_plan(tmp_path / "one.plan.json"),
                       tmp_path / "one.csv").read_text()
    assert "station" not in text.splitlines()[5] and text.count("\n") == 5 + 1 + 6 * 3
