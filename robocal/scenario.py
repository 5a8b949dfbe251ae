"""Scenario files: the robot, the calibration set-up and the test poses, in TOML.

Keys (unknown keys are rejected with the valid ones listed; units SI)::

    [robot]
    source = "planar2r"              # robots/ name, example-robot-data name, or URDF path
                                     # (relative to the scenario file)
    tool_frame = "tool"              # optional: default is the robot's tool frame
    tool_points = [[0.0, 0.0, 0.0]]  # optional, m, in the tool frame; the first is the
                                     # working point (wrenches act there, accuracy is predicted there)
    gravity = false                  # optional: true loads the joints with the arm's own weight
                                     # too (elasto-static, combined; robocal.models.gravity)

    [calibration]
    model = "elastostatic"           # geometric | elastostatic | combined
    measurement = "position"         # position | pose | distance (see robocal.measurements)
    pivot = [1.0, 0.0, 0.5]          # m, world: nominal pivot of the distance sensor (distance
                                     # only; its 3 coordinates are identified too)
    sigma = 1.0e-4                   # m, tracker position noise (standard deviation)
    sigma_rot = 1.0e-5               # rad, orientation noise (pose measurement only)
    experiments = 5                  # m, number of measurement poses, or instead...
    target_rms_error = 2.0e-5        # ...m: the fewest experiments whose plan reaches this max
                                     # RMS error at every test pose (robocal.planning.target)
    quantile = 0.95                  # level of the predicted error quantile per test pose
    unmodelled_error = 0.0           # m, RMS per measured coordinate of what the model cannot
                                     # express; adds in quadrature to sigma in every row
    accuracy_floor = 0.0             # m, RMS error at any pose calibration cannot remove
                                     # (both default to the robot's robot.toml [calibration]
                                     # values, written by robocal identify, else 0)
    force_max = 100.0                # N, calibration force magnitude bound (default: the
                                     # robot's force_max from its robot.toml; above that limit
                                     # only with force_limit_override = true, recorded in the plan)
    force_limit_override = false     # true: you know the arm takes more than its robot.toml says
    criterion = "test-pose"          # test-pose | D | A | E | condition | O1
    seed = 0                         # every random draw derives from it
    loads = "force"                  # "force" (a free force up to force_max) | "weights":
    masses = [25.0, 50.0]            # kg, hung weights to choose from (weights only), and the
    load_com = [0.0, 0.0, 0.15]      # m, load's centre of mass in the tool frame (robocal.loads)

    [cell]                           # optional: constraints on the measurement poses
    floor_z = 0.0                    # m, world z of the floor: joint origins and tool points of
    clearance = 0.1                  # every measurement pose stay above floor_z + clearance (m)
    joint_margin = 0.05              # rad or m: every joint (but continuous ones) stays that far
                                     # inside its limits

    [planner]                        # optional: search effort
    candidates = 256                 # configurations in the (Sobol) candidate pool, or...
    candidates_file = "poses.csv"    # ...the user's configurations (relative to the scenario;
                                     # format in robocal.candidates_file): the planner picks
                                     # among them, and the bound holds over them
    force_directions = 12            # calibration force directions per configuration
    starts = 3                       # exchange starts
    refine = true                    # continuous refinement of the best design
    max_sweeps = 50                  # exchange sweeps per start at most
    bound_iterations = 3000          # relaxation iterations at most (lower bound)

    [[test_poses]]                   # explicit test poses in joint space (any number)...
    q = [0.5, -1.2]                  # rad or m, one per joint, within the limits
    wrench = [0.0, 100.0, 0.0, 0.0, 0.0, 0.0]   # N, N·m, world axes at the working point

    [test_path]                      # ...and/or a Cartesian path (see robocal.paths);
                                     # [[test_path]] gives several paths
    [workpiece]                      # optional placement of the part the path is given in
    [simulation]                     # optional: the true robots of robocal simulate (trials,
                                     # error sources and sizes; robocal.simulation.settings)

The test poses are the explicit ones followed by the nodes of each path, in file order.
The [cell] entries become the problem's constraints (:mod:`robocal.constraints`): the floor
(``FloorClearance(floor_z + clearance)``) first, then ``JointMargin(joint_margin)``, then
``CollisionClearance`` with the cell's obstacles. The cell's collision keys, ``[[cell.obstacles]]``,
``[cell] home``, ``[tracker]`` and ``[robot] tool_normals`` are described in
:mod:`robocal.cell.scenario_cell`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .candidates_file import read_candidates_csv
from .cell import scenario_cell as cell_keys
from .checks import check_finite_number, check_positive, check_vector, check_wrench
from .constraints import Constraint, FloorClearance, JointMargin
from .errors import InputFileNotFound, InvalidInput, RobocalError, ScenarioError, as_scenario_error
from .files import read_text_file
from .force_limit import check_force_max
from .loads import loads_from_table
from .measurements import MEASUREMENTS, get_measurement
from .models import MODELS, build_model
from .models.gravity import check_inertias
from .models.stations import station_model
from .planning.planner import PlannerOptions, Problem
from .planning.problem import SIGMA_RANGE
from .planning.target import calibration_experiments
from .registry import resolve_robot_source
from .robot import Robot, load_robot
from .simulation.settings import SimulationSettings, simulation_settings

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TABLES = ("robot", "calibration", "cell", "planner", "test_poses", "test_path", "workpiece",
          "tracker", "simulation")
CELL_KEYS = ("floor_z", "clearance", "joint_margin") + cell_keys.CELL_KEYS
ROBOT_KEYS = ("source", "tool_frame", "tool_points", "gravity") + cell_keys.ROBOT_KEYS
CALIBRATION_KEYS = ("model", "measurement", "pivot", "sigma", "sigma_rot", "experiments",
                    "force_max", "force_limit_override", "criterion", "seed", "loads", "masses",
                    "load_com", "quantile", "target_rms_error", "unmodelled_error",
                    "accuracy_floor")
EFFORT_KEYS = ("candidates", "force_directions", "starts", "refine", "max_sweeps",
               "bound_iterations")
PLANNER_KEYS = EFFORT_KEYS + ("candidates_file",)
TEST_POSE_KEYS = ("q", "wrench")


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file: what to plan, and how hard to search.

    Attributes:
        path: the file (None when built in code).
        robot_source: the robot source as written in the file (paths resolved against the file).
        problem: the model (built once, while loading), noise, test poses and constraints.
        options: planner options (experiments, criterion, force_max, seed, effort).
        candidates: the user's candidate configurations, (N, n), rad or m, from
            ``[planner] candidates_file``; None: the planner draws its own pool.
    """

    path: Path | None
    robot_source: str
    problem: Problem
    options: PlannerOptions
    candidates: np.ndarray | None = None
    input_files: tuple[Path, ...] = ()
    """Every file the scenario reads (itself, the URDF, the candidates and path files): a
    command never writes over one of them (:func:`robocal.files.check_output`)."""
    simulation: SimulationSettings | None = None
    """The ``[simulation]`` table (:mod:`robocal.simulation.settings`); None without one."""
    target_rms_error: float | None = None
    """``[calibration] target_rms_error`` (m): plan the fewest experiments reaching it
    (:mod:`robocal.planning.target`); None: ``experiments`` is given."""

    @property
    def robot(self) -> Robot:
        return self.problem.model.robot


def _check_keys(table, valid, where: str) -> dict:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where} must be a table with keys: {', '.join(valid)}")
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {unknown}; valid keys: {', '.join(valid)}")
    return table


def _get(table: dict, key: str, where: str, kind, default=None, required=False):
    if key not in table:
        if required:
            raise ScenarioError(f"{where} needs the key {key!r}")
        return default
    value = table[key]
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        name = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}[kind]
        raise ScenarioError(f"{where} {key} must be {name}, got {value!r}")
    return value


def load_scenario(path: str | Path, progress=None) -> Scenario:
    """Read and check a scenario file (TOML); paths in it are relative to its folder.

    Args:
        progress: ``progress(stage, done, total[, work])`` told of the IK of the test paths
            (stage ``"path"``, :mod:`robocal.progress`), or None.
    """
    from .progress import Reporter, reporting

    if progress is not None:
        with reporting(Reporter(progress)):
            return load_scenario(path)
    try:
        path = Path(path)
    except TypeError as err:
        raise ScenarioError(f"a scenario file path must be a str or Path, got {path!r}") from err
    try:
        text = read_text_file(path, "scenario file")  # UTF-8 with or without BOM; else named
    except InputFileNotFound as err:
        raise ScenarioError(f"scenario file {path} does not exist") from err
    except RobocalError as err:
        raise ScenarioError(str(err)) from err
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"scenario file {path} is not valid TOML: {err}") from err
    try:
        return scenario_from_dict(raw, path.resolve().parent, path)
    except ScenarioError as err:
        raise ScenarioError(f"{path}: {err}") from err
    except RobocalError:
        raise
    except (ValueError, TypeError, OverflowError) as err:  # a value no check named: still input
        raise ScenarioError(f"{path}: a value has the wrong type or range ({type(err).__name__}: "
                            f"{err}); the keys are listed in robocal.scenario") from err


def scenario_from_dict(raw: dict, base_dir: Path, path: Path | None = None) -> Scenario:
    """A scenario from the parsed TOML tables (see the module docstring)."""
    _check_keys(raw, TABLES, "the scenario file")
    rob = _check_keys(raw.get("robot", {}), ROBOT_KEYS, "[robot]")
    source = _get(rob, "source", "[robot]", str, required=True)
    source = resolve_robot_source(source, base_dir)  # a path (.urdf, .xml, a/b) is made absolute
    tool_points = rob.get("tool_points")
    tool_frame = _get(rob, "tool_frame", "[robot]", str)
    robot = as_scenario_error(lambda: load_robot(source, tool_frame, tool_points), "[robot]")
    cal = _check_keys(raw.get("calibration", {}), CALIBRATION_KEYS, "[calibration]")
    kind = _get(cal, "model", "[calibration]", str, required=True)
    if kind not in MODELS:
        raise ScenarioError(f"[calibration] model = {kind!r}; valid: {', '.join(MODELS)}")
    measurement_name = _get(cal, "measurement", "[calibration]", str, "position")
    if measurement_name not in MEASUREMENTS:
        raise ScenarioError(f"[calibration] measurement = {measurement_name!r}; valid: "
                            + ", ".join(MEASUREMENTS))
    pivot = None
    if "pivot" in cal:
        if measurement_name != "distance":
            raise ScenarioError(f"[calibration] pivot is the distance sensor's; measurement = "
                                f"{measurement_name!r} takes none")
        pivot = as_scenario_error(lambda: check_vector(cal["pivot"], 3, "pivot ([x, y, z], m, "
                                                       "world)"), "[calibration]")
    measurement = as_scenario_error(lambda: get_measurement(
        measurement_name, **({"pivot_world": pivot} if measurement_name == "distance" else {})),
        "[calibration]")
    sigma_value = _get(cal, "sigma", "[calibration]", float, required=True)
    sigma = as_scenario_error(lambda: check_positive(sigma_value, "sigma (m)", minimum=SIGMA_RANGE[0],
                                                     maximum=SIGMA_RANGE[1], unit="m"),
                              "[calibration]")
    sigma_rot = _get(cal, "sigma_rot", "[calibration]", float)
    if measurement_name == "pose" and sigma_rot is None:
        raise ScenarioError("[calibration] measurement = \"pose\" needs sigma_rot (rad)")
    if sigma_rot is not None:
        sigma_rot = as_scenario_error(lambda: check_positive(
            sigma_rot, "sigma_rot (rad)", minimum=SIGMA_RANGE[0], maximum=SIGMA_RANGE[1], unit="rad"),
            "[calibration]")
    force_max = _get(cal, "force_max", "[calibration]", float, robot.force_max)
    if force_max is None:
        if kind == "geometric":
            force_max = 1.0  # unused: geometric experiments apply no force
        else:
            raise ScenarioError(f"[calibration] needs force_max (N): robot {robot.name!r} has no "
                                "nominal calibration force")
    override = _get(cal, "force_limit_override", "[calibration]", bool, False)
    force_max = as_scenario_error(lambda: check_force_max(force_max, robot, override, kind),
                                  "[calibration]")
    loads = loads_from_table(cal, robot, None if kind == "geometric" else force_max)
    gravity = _get(rob, "gravity", "[robot]", bool, False)
    if gravity and kind != "geometric":
        as_scenario_error(lambda: check_inertias(robot), "[robot]")
    experiments, target = calibration_experiments(cal)
    planner = _check_keys(raw.get("planner", {}), PLANNER_KEYS, "[planner]")
    effort = {k: _get(planner, k, "[planner]", bool if k == "refine" else int)
              for k in EFFORT_KEYS if k in planner}
    options = as_scenario_error(lambda: PlannerOptions(
        experiments=experiments,
        criterion=_get(cal, "criterion", "[calibration]", str, "test-pose"),
        force_max=force_max,
        seed=_get(cal, "seed", "[calibration]", int, 0),
        loads=loads, force_limit_override=override, **effort), "[calibration]")
    tq, tw, tp = _test_poses(raw, robot, base_dir)
    constraints = _constraints(_check_keys(raw.get("cell", {}), CELL_KEYS, "[cell]"), robot)
    setup = cell_keys.cell_setup(raw, robot, base_dir)
    constraints += setup.constraints
    candidates = None
    if "candidates_file" in planner:
        if "candidates" in planner:
            raise ScenarioError("[planner] gives both candidates (the size of a Sobol pool) and "
                                "candidates_file (the user's configurations): keep one")
        file = base_dir / _get(planner, "candidates_file", "[planner]", str)
        candidates = read_candidates_csv(file, robot, constraints)
    model = as_scenario_error(lambda: build_model(
        robot, kind, measurement, options.seed,
        options.force_max if loads is None else loads.largest_force, gravity, loads),
        "[calibration]")
    model = as_scenario_error(lambda: station_model(model, setup.line_of_sight), "[tracker]")
    problem = as_scenario_error(lambda: Problem(
        model, sigma, tq, tw, sigma_rot, tp, constraints=constraints,
        line_of_sight=setup.line_of_sight, home=setup.home,
        transition_constraints=setup.transition_constraints,
        quantile=_get(cal, "quantile", "[calibration]", float, 0.95),
        unmodelled_error=_get(cal, "unmodelled_error", "[calibration]", float,
                              getattr(robot.entry, "unmodelled_error", 0.0)),
        accuracy_floor=_get(cal, "accuracy_floor", "[calibration]", float,
                            getattr(robot.entry, "accuracy_floor", 0.0))), "[calibration]")
    simulation = None if "simulation" not in raw else simulation_settings(raw["simulation"])
    inputs = [path, robot.urdf_path, file if candidates is not None else None]
    inputs += [base_dir / t["file"] for t in paths_tables(raw)
               if isinstance(t, dict) and isinstance(t.get("file"), str)]
    return Scenario(path, source, problem, options, candidates,
                    tuple(Path(p) for p in inputs if p is not None), simulation, target)


def _constraints(cell: dict, robot: Robot) -> tuple[Constraint, ...]:
    """The constraints of the [cell] table: floor first, then the joint margin."""
    out: list[Constraint] = []
    if "floor_z" in cell:
        clearance = as_scenario_error(lambda: check_finite_number(
            _get(cell, "clearance", "[cell]", float, 0.0), "clearance", maximum=1e4, unit="m"),
            "[cell]")
        if clearance < 0:
            raise ScenarioError(f"[cell] clearance must be >= 0 m, got {clearance!r}")
        floor_z = as_scenario_error(lambda: check_finite_number(
            _get(cell, "floor_z", "[cell]", float), "floor_z", minimum=-1e4, maximum=1e4, unit="m"),
            "[cell]")
        out.append(FloorClearance(floor_z + clearance))
    elif "clearance" in cell:
        raise ScenarioError("[cell] clearance needs floor_z (m, world z of the floor)")
    if "joint_margin" in cell:
        margin = as_scenario_error(lambda: check_finite_number(
            _get(cell, "joint_margin", "[cell]", float), "joint_margin (rad or m)"), "[cell]")
        if margin < 0:
            raise ScenarioError(f"[cell] joint_margin must be >= 0 (rad or m), got {margin!r}")
        joint_margin = JointMargin(margin)
        as_scenario_error(lambda: joint_margin.check(robot), "[cell]")
        out.append(joint_margin)
    return tuple(out)


def paths_tables(raw: dict) -> list:
    """The ``[test_path]`` table(s) of a parsed scenario, as a list."""
    paths = raw.get("test_path", [])
    return [paths] if isinstance(paths, dict) else paths if isinstance(paths, list) else [paths]


def _test_poses(raw: dict, robot: Robot, base_dir: Path):
    from .paths import path_task
    from .planning.budget import check_path_budget
    from .progress import begin, boundary, expect

    qs, ws, ps = [], [], []
    explicit = raw.get("test_poses", [])
    if not isinstance(explicit, list):
        raise ScenarioError("test poses are given as [[test_poses]] entries (an array of tables)")
    for k, entry in enumerate(explicit):
        where = f"[[test_poses]] entry {k + 1}"
        _check_keys(entry, TEST_POSE_KEYS, where)
        if "q" not in entry:
            raise ScenarioError(f"{where} needs q (one value per joint of {list(robot.joint_names)})")
        q_value, w_value = entry["q"], entry.get("wrench", [0.0] * 6)
        q = as_scenario_error(lambda: robot.check_q(q_value, "q", within_limits=True), where)  # noqa: B023
        w = as_scenario_error(lambda: check_wrench(w_value,  # noqa: B023
                                       "wrench ([fx, fy, fz, mx, my, mz], N and N·m)"), where)
        qs.append(q[None])
        ws.append(w[None])
        ps.append(robot.tool_point_positions(q)[:1])
    paths = paths_tables(raw)
    workpiece = raw.get("workpiece")
    tasks, seconds = [], 0.0
    for k, table in enumerate(paths):  # every path read, its IK estimated before any is solved
        where = "[test_path]" if len(paths) == 1 else f"[[test_path]] {k + 1} of {len(paths)}:"
        try:
            tasks.append(path_task(robot, table, base_dir, workpiece))
            seconds = check_path_budget([(t.nodes, t.rows) for t in tasks], robot.dof,
                                        max(tasks, key=lambda t: t.nodes).fewer)
        except InvalidInput as err:
            raise ScenarioError(f"{where} {err}") from err
    if tasks:
        expect("path", seconds)
        begin("path", 0, len(tasks))
    for k, task in enumerate(tasks):
        try:
            poses = task.solve(robot)
        except InvalidInput as err:
            raise ScenarioError(f"[test_path] {err}") from err
        boundary("path", k + 1, len(tasks))
        qs.append(poses.q)
        ws.append(poses.wrench_world)
        ps.append(poses.position_world)
    if not qs:
        raise ScenarioError("the scenario has no test poses: give [[test_poses]] or [test_path]")
    out = [np.concatenate(a) for a in (qs, ws, ps)]
    for a in out:
        a.setflags(write=False)
    return out


__all__ = ["Scenario", "load_scenario", "scenario_from_dict"]
