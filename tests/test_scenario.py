"""Scenario files: every error path names what is valid, test poses are assembled in file order,
URDF paths are relative to the file, a geometric scenario needs no calibration force, [cell]
gives the problem's constraints, [planner] candidates_file the user's pool, and the scenario is
a thin parser (path, robot source, problem, options, candidates)."""

from __future__ import annotations

import shutil
import textwrap
from dataclasses import replace

import numpy as np
import pytest

import robocal
from robocal import scenario as scenario_module
from robocal.constraints import FloorClearance, JointMargin
from robocal.errors import ScenarioError
from robocal.planning.planner import plan_experiments
from robocal.scenario import Scenario, load_scenario

BASE = {
    "robot": 'source = "planar2r"',
    "calibration": textwrap.dedent("""\
        model = "elastostatic"
        sigma = 1.0e-4
        experiments = 2
        force_max = 80.0"""),
    "test_poses": textwrap.dedent("""\
        q = [0.5, -1.2]
        wrench = [0.0, 100.0, 0.0, 0.0, 0.0, 0.0]"""),
}


ARRAYS = {"test_poses": "[[test_poses]]", "test_path_list": "[[test_path]]"}


def _text(tables: dict) -> str:
    """TOML text of {table: body}; a list body repeats the table; None leaves it out."""
    parts = []
    for name, body in tables.items():
        if body is None:
            continue
        header = ARRAYS.get(name, f"[{name}]")
        for chunk in body if isinstance(body, list) else [body]:
            parts.append(f"{header}\n{chunk}\n")
    return "\n".join(parts)


def _write(tmp_path, name="scenario.toml", **tables):
    path = tmp_path / name
    path.write_text(_text({**BASE, **tables}))
    return path


def _load(tmp_path, **tables):
    return load_scenario(_write(tmp_path, **tables))


def _name(criterion) -> str:
    return getattr(criterion, "name", criterion)


def test_valid_scenario(tmp_path):
    s = _load(tmp_path)
    p = s.problem
    assert s.robot is p.model.robot and s.robot.name == "planar2r"
    assert p.model.kind == "elastostatic" and p.model.measurement.name == "position"
    assert p.sigma == 1e-4 and p.sigma_rot is None and p.constraints == ()
    assert s.candidates is None
    opt = s.options
    assert (opt.experiments, _name(opt.criterion), opt.seed, opt.force_max) == (
        2, "test-pose", 0, 80.0)
    np.testing.assert_array_equal(p.test_q, [[0.5, -1.2]])
    np.testing.assert_array_equal(p.test_wrench_world, [[0, 100.0, 0, 0, 0, 0]])
    # working point of the planar arm: l1 = 0.6 m, l2 = 0.4 m
    x = 0.6 * np.cos(0.5) + 0.4 * np.cos(-0.7)
    y = 0.6 * np.sin(0.5) + 0.4 * np.sin(-0.7)
    np.testing.assert_allclose(p.test_position_world, [[x, y, 0.0]], atol=1e-12)
    assert not p.test_q.flags.writeable


def test_the_scenario_is_thin(tmp_path):
    """No field restates the problem; the model is built once, while loading."""
    from dataclasses import fields

    assert [f.name for f in fields(Scenario)][:6] == ["path", "robot_source", "problem", "options",
                                                      "candidates", "input_files"]
    s = _load(tmp_path)
    assert s.problem is s.problem and s.problem.model is s.problem.model
    with pytest.raises(AttributeError):
        s.problem = None


def test_force_max_defaults_to_the_robot(tmp_path):
    s = _load(tmp_path, calibration='model = "elastostatic"\nsigma = 1e-4\nexperiments = 2')
    assert s.options.force_max == robocal.load_robot("planar2r").force_max == 100.0


# -- unknown tables and keys --------------------------------------------------------------------

def test_unknown_table_lists_valid_tables(tmp_path):
    with pytest.raises(ScenarioError, match=r"unknown key\(s\) \['solver'\]; valid keys: robot, "
                                            r"calibration, cell, planner, test_poses, test_path, "
                                            r"workpiece"):
        _load(tmp_path, solver="x = 1")


@pytest.mark.parametrize("table, extra, valid", [
    ("robot", 'urdf = "a.urdf"', ", ".join(scenario_module.ROBOT_KEYS)),
    ("calibration", "noise = 1.0", ", ".join(scenario_module.CALIBRATION_KEYS)),
    ("planner", "threads = 4", "candidates, force_directions, starts, refine, max_sweeps, "
                               "bound_iterations, candidates_file"),
    ("cell", "ceiling = 3.0", ", ".join(scenario_module.CELL_KEYS)),
    ("test_poses", "force = 3.0", "q, wrench"),
])
def test_unknown_key_lists_valid_keys(tmp_path, table, extra, valid):
    body = BASE.get(table, "")
    tables = {table: (body + "\n" + extra).strip()}
    with pytest.raises(ScenarioError, match=rf"unknown key\(s\) \[.*\]; valid keys: {valid}$"):
        _load(tmp_path, **tables)


def test_errors_name_the_file(tmp_path):
    path = _write(tmp_path, calibration='model = "elastostatic"\nexperiments = 2')
    with pytest.raises(ScenarioError, match=rf"^{path}: \[calibration\] needs the key 'sigma'"):
        load_scenario(path)


@pytest.mark.parametrize("tables, message", [
    ({"robot": 'tool_frame = "tool"'}, r"\[robot\] needs the key 'source'"),
    ({"robot": None}, r"\[robot\] needs the key 'source'"),
    ({"calibration": "sigma = 1e-4\nexperiments = 1"}, r"\[calibration\] needs the key 'model'"),
    ({"calibration": 'model = "geometric"\nsigma = 1e-4'},
     r"\[calibration\] needs the key 'experiments'"),
    ({"test_poses": "wrench = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"},
     r"\[\[test_poses\]\] entry 1 needs q \(one value per joint of \['joint1', 'joint2'\]\)"),
])
def test_missing_required_keys(tmp_path, tables, message):
    with pytest.raises(ScenarioError, match=message):
        _load(tmp_path, **tables)


@pytest.mark.parametrize("line, message", [
    ('model = "rigid"', r"model = 'rigid'; valid: geometric, elastostatic, combined"),
    ('measurement = "laser"', r"measurement = 'laser'; valid: position, pose, distance"),
    ('criterion = "T"', r"criterion.*test-pose.*'T'"),
    ("sigma = 0.0", r"sigma \(m\) must be finite and > 0, got 0.0"),
    ("sigma = -1e-4", r"sigma \(m\) must be finite and > 0"),
    ('sigma = "small"', r"sigma must be a number, got 'small'"),
    ("experiments = 0", r"experiments must be an integer >= 1, got 0"),
    ("experiments = 2.5", r"experiments must be an integer, got 2.5"),
    ("force_max = -5.0", r"force_max \(N\) must be finite and > 0"),
    ('measurement = "pose"', r'measurement = "pose" needs sigma_rot \(rad\)'),
    ('measurement = "pose"\nsigma_rot = 0.0', r"sigma_rot \(rad\) must be finite and > 0"),
])
def test_bad_calibration_values(tmp_path, line, message):
    body = {}
    for kv in BASE["calibration"].splitlines() + line.splitlines():
        body[kv.split("=")[0].strip()] = kv
    with pytest.raises(ScenarioError, match=message):
        _load(tmp_path, calibration="\n".join(body.values()))


@pytest.mark.parametrize("line, message", [
    ("candidates = 0", r"candidates must be an integer >= 1"),
    ('refine = "yes"', r"\[planner\] refine must be true or false, got 'yes'"),
    ("starts = true", r"\[planner\] starts must be an integer, got True"),
])
def test_bad_planner_values(tmp_path, line, message):
    with pytest.raises(ScenarioError, match=message):
        _load(tmp_path, planner=line)


def test_pose_measurement_with_sigma_rot(tmp_path):
    s = _load(tmp_path, calibration=BASE["calibration"] + '\nmeasurement = "pose"\nsigma_rot = 2e-5')
    p = s.problem
    assert p.model.measurement.name == "pose" and p.sigma_rot == 2e-5
    np.testing.assert_array_equal(p.row_sigma, [1e-4, 1e-4, 1e-4, 2e-5, 2e-5, 2e-5])


# -- test poses ---------------------------------------------------------------------------------

@pytest.mark.parametrize("q, message", [
    ("[0.5, -1.2, 0.0]", r"must have shape \(2,\), got shape \(3,\)"),
    ("[0.5]", r"must have shape \(2,\), got shape \(1,\)"),
    ("[4.0, -1.2]", r"q\[0\] = 4 is outside the limits of joint 'joint1': \[-3.14159, 3.14159\]"),
    ("[0.5, -3.5]", r"q\[1\] = -3.5 is outside the limits of joint 'joint2'"),
])
def test_bad_test_pose_q(tmp_path, q, message):
    with pytest.raises(ScenarioError, match=r"\[\[test_poses\]\] entry 1 .*" + message):
        _load(tmp_path, test_poses=f"q = {q}")


def test_bad_test_pose_wrench(tmp_path):
    with pytest.raises(ScenarioError, match=r"wrench .* must have shape \(6,\), got shape \(3,\)"):
        _load(tmp_path, test_poses="q = [0.5, -1.2]\nwrench = [0.0, 100.0, 0.0]")


def test_test_poses_must_be_an_array_of_tables(tmp_path):
    path = tmp_path / "table.toml"
    path.write_text(_text({**BASE, "test_poses": None}) + "\n[test_poses]\nq = [0.5, -1.2]\n")
    with pytest.raises(ScenarioError, match=r"test poses are given as \[\[test_poses\]\] entries"):
        load_scenario(path)


def test_no_test_poses(tmp_path):
    with pytest.raises(ScenarioError, match=r"no test poses: give \[\[test_poses\]\] or "
                                            r"\[test_path\]"):
        _load(tmp_path, test_poses=None)


PATH = textwrap.dedent("""\
    start = [-0.6, 0.4, 0.0]
    end = [0.6, 0.4, 0.0]
    nodes = 7
    wrench = [0.0, 100.0, 0.0, 0.0, 0.0, 0.0]
    ik_seed = [0.5, -1.2]""")


def _fk(q):
    return np.stack([0.6 * np.cos(q[:, 0]) + 0.4 * np.cos(q[:, 0] + q[:, 1]),
                     0.6 * np.sin(q[:, 0]) + 0.4 * np.sin(q[:, 0] + q[:, 1])], axis=1)


def test_explicit_poses_then_path_nodes_in_order(tmp_path):
    explicit = ["q = [0.1, 0.2]", "q = [-0.3, 1.0]\nwrench = [5.0, 0.0, 0.0, 0.0, 0.0, 0.0]"]
    s = _load(tmp_path, test_poses=explicit, test_path=PATH).problem
    assert len(s.test_q) == 2 + 7
    np.testing.assert_array_equal(s.test_q[:2], [[0.1, 0.2], [-0.3, 1.0]])
    np.testing.assert_array_equal(s.test_wrench_world[:2, 0], [0.0, 5.0])
    np.testing.assert_array_equal(s.test_wrench_world[2:], np.tile([0, 100.0, 0, 0, 0, 0], (7, 1)))
    nodes = np.stack([np.linspace(-0.6, 0.6, 7), np.full(7, 0.4)], axis=1)
    np.testing.assert_allclose(s.test_position_world[2:, :2], nodes, atol=1e-9)
    # every position is the working point of its configuration (IK solved the nodes)
    np.testing.assert_allclose(_fk(s.test_q), s.test_position_world[:, :2], atol=1e-9)


def test_several_paths_in_file_order(tmp_path):
    back = PATH.replace("start = [-0.6", "start = [0.6").replace("end = [0.6", "end = [-0.6")
    back = back.replace("nodes = 7", "nodes = 3")
    s = _load(tmp_path, test_poses=None, test_path_list=[PATH, back]).problem
    assert len(s.test_q) == 10
    np.testing.assert_allclose(s.test_position_world[7:, 0], [0.6, 0.0, -0.6], atol=1e-9)
    np.testing.assert_allclose(s.test_position_world[:7, 0], np.linspace(-0.6, 0.6, 7), atol=1e-9)


# -- URDF sources and geometric scenarios ------------------------------------------------------

GEOMETRIC_UR5 = {
    "robot": 'source = "arm/ur5.urdf"',
    "calibration": 'model = "geometric"\nsigma = 5e-5\nexperiments = 12',
    "test_poses": "q = [0.0, -1.0, 1.2, -0.5, 1.5, 0.0]",
    "planner": "candidates = 32\nstarts = 1\nrefine = false",
}


def test_urdf_path_relative_to_the_scenario_file(tmp_path, monkeypatch):
    (tmp_path / "arm").mkdir()
    shutil.copy(robocal.available_robots()["ur5"].urdf_path, tmp_path / "arm" / "ur5.urdf")
    path = tmp_path / "scenario.toml"
    path.write_text(_text(GEOMETRIC_UR5))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # relative to the file, not to the working directory
    s = load_scenario(path)
    assert s.robot_source == str((tmp_path / "arm" / "ur5.urdf").resolve())
    reference = robocal.load_robot("ur5")
    assert s.robot.dof == 6 and s.robot.joint_names == reference.joint_names
    q = s.problem.test_q[0]
    np.testing.assert_allclose(s.robot.tool_point_positions(q), reference.tool_point_positions(q),
                               atol=1e-12)
    # the UR5 of example-robot-data has no nominal calibration force: unused by geometric models
    assert s.robot.force_max is None and s.options.force_max > 0


def test_geometric_scenario_without_force_max_plans(tmp_path):
    (tmp_path / "arm").mkdir()
    shutil.copy(robocal.available_robots()["ur5"].urdf_path, tmp_path / "arm" / "ur5.urdf")
    path = tmp_path / "scenario.toml"
    path.write_text(_text(GEOMETRIC_UR5))
    s = load_scenario(path)
    plan = plan_experiments(s.problem, replace(s.options, exact=False))  # no 10 s branch and bound
    assert len(plan.q) == 12 and np.all(plan.wrench_world == 0)
    assert np.isfinite(plan.evaluation.max_rms_error) and plan.evaluation.max_rms_error > 0


def test_loaded_model_without_force_max_needs_one(tmp_path):
    (tmp_path / "arm").mkdir()
    shutil.copy(robocal.available_robots()["ur5"].urdf_path, tmp_path / "arm" / "ur5.urdf")
    tables = dict(GEOMETRIC_UR5, calibration='model = "elastostatic"\nsigma = 5e-5\nexperiments = 3')
    path = tmp_path / "scenario.toml"
    path.write_text(_text(tables))
    with pytest.raises(ScenarioError, match=r"\[calibration\] needs force_max \(N\): robot "
                                            r"'ur5' has no nominal calibration force"):
        load_scenario(path)


def test_missing_urdf_and_unknown_robot(tmp_path):
    with pytest.raises(robocal.RobocalError, match="missing.urdf"):
        _load(tmp_path, robot='source = "missing.urdf"')
    with pytest.raises(robocal.RobocalError, match=r"unknown robot 'r2d2'.*planar2r"):
        _load(tmp_path, robot='source = "r2d2"')


def test_unreadable_files(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nsource = 1\n")
    with pytest.raises(ScenarioError, match="is not valid TOML"):
        load_scenario(bad)


# -- [cell]: the problem's constraints ----------------------------------------------------------

def test_cell_floor_and_joint_margin_are_the_constraints(tmp_path):
    s = _load(tmp_path, cell="floor_z = -0.2\nclearance = 0.15")
    assert s.problem.constraints == (FloorClearance(-0.2 + 0.15),)
    assert s.problem.constraints[0].z_min_world == pytest.approx(-0.05)
    s = _load(tmp_path, cell="joint_margin = 0.1\nfloor_z = -1.0")
    assert s.problem.constraints == (FloorClearance(-1.0), JointMargin(0.1))  # floor first
    assert _load(tmp_path, cell="joint_margin = 0").problem.constraints == (JointMargin(0.0),)


@pytest.mark.parametrize("cell, message", [
    ("clearance = 0.1", r"clearance needs floor_z"),
    ("floor_z = 0.0\nclearance = -0.1", r"clearance must be >= 0"),
    ("ceiling = 3.0", r"\[cell\]: unknown key\(s\) \['ceiling'\]"),
    ("joint_margin = -0.01", r"\[cell\] joint_margin must be >= 0 \(rad or m\), got -0.01"),
    ('joint_margin = "wide"', r"\[cell\] joint_margin must be a number, got 'wide'"),
    ("joint_margin = 3.2", r"\[cell\] joint margin 3.2 leaves no room in the range of joint\(s\) "
                           r"\['joint1', 'joint2'\]"),
])
def test_bad_cell_values(tmp_path, cell, message):
    with pytest.raises(ScenarioError, match=message):
        _load(tmp_path, cell=cell)


# -- [calibration] measurement = "distance" ------------------------------------------------------

def test_distance_measurement_with_its_pivot(tmp_path):
    cal = BASE["calibration"] + '\nmeasurement = "distance"\npivot = [1.0, 0.5, 0.0]'
    model = _load(tmp_path, calibration=cal).problem.model
    assert model.measurement.name == "distance"
    np.testing.assert_array_equal(model.measurement.pivot_world, [1.0, 0.5, 0.0])
    assert model.rows_per_experiment == len(model.robot.tool_points)  # one row per tool point
    named = set(model.parameter_names) | {d.name for d in model.dropped}
    assert {"pivot.px", "pivot.py", "pivot.pz"} <= named


@pytest.mark.parametrize("lines, message", [
    ('measurement = "distance"', r"\[calibration\] a distance measurement needs pivot_world"),
    ('measurement = "distance"\npivot = [1.0, 0.0]',
     r"\[calibration\] pivot \(\[x, y, z\], m, world\) must have shape \(3,\), got shape \(2,\)"),
    ('measurement = "distance"\npivot = [1.0, "a", 0.0]', r"\[calibration\] pivot .*numeric"),
    ("pivot = [1.0, 0.0, 0.0]", r"\[calibration\] pivot is the distance sensor's; measurement = "
                                r"'position' takes none"),
])
def test_bad_distance_settings(tmp_path, lines, message):
    with pytest.raises(ScenarioError, match=message):
        _load(tmp_path, calibration=BASE["calibration"] + "\n" + lines)


# -- [planner] candidates_file ------------------------------------------------------------------

POSES = "# taught poses, rad\njoint2, joint1\n-1.0, 0.3\n0.8, -0.4\n1.6, 0.9\n-2.2, 2.0\n"


def test_candidates_file_relative_to_the_scenario(tmp_path, monkeypatch):
    (tmp_path / "cell").mkdir()
    (tmp_path / "cell" / "poses.csv").write_text(POSES)
    path = _write(tmp_path, planner='candidates_file = "cell/poses.csv"')
    monkeypatch.chdir(tmp_path / "cell")  # relative to the scenario file, not the working dir
    s = load_scenario(path)
    np.testing.assert_array_equal(s.candidates, [[0.3, -1.0], [-0.4, 0.8], [0.9, 1.6],
                                                 [2.0, -2.2]])
    assert not s.candidates.flags.writeable


@pytest.mark.parametrize("text, planner, message", [
    (POSES.replace("0.8, -0.4", "0.8, x"), "", r"poses.csv, line 4: could not convert string to "
                                               r"float: 'x'"),
    (POSES.replace("0.8, -0.4", "0.8, -3.5"), "", r"poses.csv, line 4: joint 'joint1' = -3.5 is "
                                                  r"outside its limits"),
    (POSES.replace("joint2, joint1", "joint2, joint_1"), "", r"line 2: unknown columns "
                                                             r"\['joint_1'\]"),
    (POSES, "\ncandidates = 64", r"\[planner\] gives both candidates .* and candidates_file"),
])
def test_bad_candidates_files(tmp_path, text, planner, message):
    (tmp_path / "poses.csv").write_text(text)
    with pytest.raises(ScenarioError, match=message):
        _load(tmp_path, planner='candidates_file = "poses.csv"' + planner)


def test_candidates_file_checked_against_the_cell(tmp_path):
    (tmp_path / "poses.csv").write_text(POSES)
    with pytest.raises(ScenarioError, match=r"poses.csv, line 6: the configuration violates the "
                       r"'joint_margin' constraint"):  # joint1 = 2.0 is 1.14 rad from its stop
        _load(tmp_path, planner='candidates_file = "poses.csv"', cell="joint_margin = 1.2")


def test_missing_candidates_file(tmp_path):
    with pytest.raises(robocal.RobocalError, match=r"none.csv \(candidates file\)"):
        _load(tmp_path, planner='candidates_file = "none.csv"')


def test_user_pool_plan_uses_only_the_file_poses(tmp_path):
    (tmp_path / "poses.csv").write_text(POSES)
    s = _load(tmp_path, planner='candidates_file = "poses.csv"\nrefine = false\nstarts = 1')
    plan = plan_experiments(s.problem, s.options, candidates=s.candidates)
    assert plan.diagnostics.user_pool
    for q in plan.q:
        assert any(np.array_equal(q, c) for c in s.candidates), q
    sobol = plan_experiments(s.problem, s.options)
    assert not sobol.diagnostics.user_pool


def test_cli_plans_from_the_candidates_file(tmp_path, capsys):
    """`robocal plan` hands the file's poses to the planner; the plan file says so."""
    import json

    from robocal.cli import main

    (tmp_path / "poses.csv").write_text(POSES)
    path = _write(tmp_path, planner='candidates_file = "poses.csv"\nrefine = false\nstarts = 1',
                  cell="joint_margin = 0.1")
    out = tmp_path / "plan.json"
    assert main(["plan", str(path), "-o", str(out), "-q"]) == 0
    data = json.loads(out.read_text())
    assert data["search"]["pool"] == "user"
    assert data["constraints"] == [{"name": "joint_margin", "margin": 0.1}]
    rows = load_scenario(path).candidates
    for e in data["experiments"]:
        assert any(np.array_equal(e["q"], c) for c in rows), e["q"]
        assert e["margins"]["joint_margin"] >= 0
