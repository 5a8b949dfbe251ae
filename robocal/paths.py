"""Test poses from the machining task: a Cartesian path of the working tool point and its load.

The path is given in *part* coordinates; a workpiece placement (the frame of the part in the world)
maps it to the world, with no placement the part frame is the world frame. Positions are in m,
angles in rad, forces in N and moments in N·m (see :mod:`robocal.conventions`). The wrench acts at
the working point (the first tool point); given in part axes, it is rotated into world axes.
Every node is solved by :func:`robocal.ik.follow_path`, which follows the branch picked by the seed.

Scenario file keys
------------------

``[test_path]``

- ``kind``: ``"segment"`` (the default when ``start`` and ``end`` are given), ``"polyline"``,
  ``"arc"`` or ``"csv"``.
- ``start``, ``end`` (segment): first and last node ``[x, y, z]``, m; ``nodes`` equally spaced
  nodes, both ends included.
- ``nodes``: number of nodes, >= 2 (segment, arc: required; polyline: optional, the nodes are then
  equally spaced along the length, both ends included, corners not necessarily nodes).
- ``points`` (polyline): the corners ``[[x, y, z], ...]``, m, at least 2. With neither ``nodes``
  nor ``spacing`` the points themselves are the nodes.
- ``spacing`` (polyline, instead of ``nodes``): largest distance between neighbouring nodes, m;
  each segment is split into equal parts no longer than it, corners are nodes.
- ``center`` (arc): centre of the circle ``[x, y, z]``, m.
- ``start`` (arc): first node ``[x, y, z]``, m; the radius is its distance from ``center``.
- ``normal`` (arc): axis of the circle ``[nx, ny, nz]`` (any nonzero length), perpendicular to
  ``start - center``.
- ``sweep`` (arc): angle turned from ``start`` about ``normal``, rad, right-hand rule (negative:
  the other way), 0 < abs(sweep) <= 2 pi; ``nodes`` equally spaced, both ends included.
- ``file`` (csv): the path file, relative to the folder of the scenario file (format below).
- ``wrench``: load at the working point ``[fx, fy, fz, mx, my, mz]``, N and N·m, part axes: one
  wrench for every node, or one per node ``[[...], ...]``. Default: no load.
- ``orientation_rpy``: optional fixed tool orientation ``[roll, pitch, yaw]``, rad: the tool frame
  in the part frame, R = Rz(yaw) Ry(pitch) Rx(roll) as in URDF. Without it (and without CSV
  orientations) only the position of the working point is imposed.
- ``ik_seed``: optional configuration (one value per joint, rad or m, within the joint limits)
  picking the IK branch of the first node; the branch is then followed along the path. Default:
  the middle of the joint limits.

``[workpiece]`` (optional; without it the part frame is the world frame)

- ``xyz``: origin of the part frame in the world ``[x, y, z]``, m. Default ``[0, 0, 0]``.
- ``rpy``: orientation of the part frame in the world ``[roll, pitch, yaw]``, rad, same
  convention. Default ``[0, 0, 0]``.

Path points, orientations and wrenches are all given in part coordinates and mapped to the world:
``p_world = R p + xyz``, ``R_tool_world = R R_tool_part``, force and moment rotated by R.

CSV path file: comma-separated, one header line naming the columns, one node per line, blank lines
and lines starting with ``#`` ignored. Columns ``x, y, z`` (m, part frame) are required; optional
``roll, pitch, yaw`` (rad, tool orientation in the part frame, all three or none) and
``fx, fy, fz, mx, my, mz`` (N and N·m, part axes, all six or none), in any order. Give the wrench
or the orientation either in the file or in ``[test_path]``, not both.

Example, the reference paper's segment::

    [test_path]
    start = [-0.6, 0.4, 0.0]
    end = [0.6, 0.4, 0.0]
    nodes = 61
    wrench = [0.0, 100.0, 0.0, 0.0, 0.0, 0.0]
    ik_seed = [0.5, -1.2]

The shapes are computed by :mod:`robocal.path_shapes` (segment, polyline, arc) and the CSV file
is read by :mod:`robocal.path_file`; both are re-exported here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .checks import check_finite, check_matrix, check_vector
from .errors import InvalidInput, ScenarioError, UnreachablePoses, as_scenario_error
from .ik import follow_path
from .path_file import CSV_ORIENTATION, CSV_POSITION, CSV_WRENCH, CsvPath, read_path_csv
from .path_shapes import MAX_NODES, _readonly, arc, polyline, segment
from .robot import Robot

KINDS = ("segment", "polyline", "arc", "csv")
_COMMON_KEYS = ("kind", "wrench", "orientation_rpy", "ik_seed")
_KIND_KEYS = {
    "segment": ("start", "end", "nodes"),
    "polyline": ("points", "nodes", "spacing"),
    "arc": ("center", "start", "normal", "sweep", "nodes"),
    "csv": ("file",),
}
_REQUIRED = {**_KIND_KEYS, "polyline": ("points",)}
WORKPIECE_KEYS = ("rpy", "xyz")


@dataclass(frozen=True)
class TestPoses:
    """Test poses of a machining task (read-only arrays).

    Attributes:
        q: configurations, shape (s, n), rad or m, ``Robot.joint_names`` order.
        wrench_world: machining wrench at the working point, (s, 6), N and N·m, world axes.
        position_world: the working point at each node, (s, 3), m, world frame.
    """

    __test__ = False  # not a pytest test class despite the name

    q: np.ndarray
    wrench_world: np.ndarray
    position_world: np.ndarray


# -- placement and test poses ------------------------------------------------------------------
def transform_part_to_world(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> pin.SE3:
    """Placement of the part frame in the world: origin ``xyz`` (m), orientation ``rpy`` (rad)."""
    t = check_vector(xyz, 3, "xyz (origin of the part frame [x, y, z], m)")
    r = check_vector(rpy, 3, "rpy (orientation of the part frame [roll, pitch, yaw], rad)")
    return pin.SE3(pin.rpy.rpyToMatrix(*r), t.copy())


def test_poses(robot: Robot, position_part, wrench_part, rotation_part=None, *,
               transform_part_to_world: pin.SE3 | None = None, q_seed=None) -> TestPoses:
    """Test poses along a path given in part coordinates.

    Args:
        robot: the arm.
        position_part: nodes of the working point, (s, 3), m, part frame.
        wrench_part: wrench at the working point, (6,) for all nodes or (s, 6), N and N·m, part
            axes.
        rotation_part: tool orientations in the part frame, (3, 3) for all nodes, (s, 3, 3) or None.
        transform_part_to_world: placement of the part (default: the part frame is the world).
        q_seed: configuration picking the IK branch of node 0.

    Raises:
        UnreachablePoses: with every failing node (positions in part coordinates).
    """
    P = check_matrix(position_part, 3, "position_part (one [x, y, z] per node, m)")
    s = P.shape[0]
    W = np.broadcast_to(_wrench(wrench_part, s, "wrench_part"), (s, 6))
    oMp = pin.SE3.Identity() if transform_part_to_world is None else transform_part_to_world
    R = oMp.rotation
    rot_world = None
    if rotation_part is not None:
        try:
            Rp = np.array(rotation_part, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidInput(f"rotation_part must be numeric 3x3 rotation matrices: {err}") from err
        if Rp.shape in ((3, 3), (s, 3, 3)):
            check_finite(Rp, "rotation_part")
        if Rp.shape not in ((3, 3), (s, 3, 3)):
            raise InvalidInput(f"rotation_part must have shape (3, 3) or ({s}, 3, 3), "
                               f"got shape {Rp.shape}")
        rot_world = np.einsum("ij,sjk->sik", R, np.broadcast_to(Rp, (s, 3, 3)))
    position_world = P @ R.T + oMp.translation
    wrench_world = np.hstack([W[:, :3] @ R.T, W[:, 3:] @ R.T])
    try:
        path_ik = follow_path(robot, position_world, rot_world, q_seed)
    except UnreachablePoses as err:
        if transform_part_to_world is None:
            raise
        raise UnreachablePoses(
            (i, np.round(P[i], 6).tolist(), f"{why}; position in part coordinates")
            for i, _, why in err.failures
        ) from err
    return TestPoses(path_ik.q, _readonly(wrench_world), _readonly(position_world))


test_poses.__test__ = False  # not a pytest test despite the name


@dataclass(frozen=True)
class PathTask:
    """A ``[test_path]`` table read and its nodes placed, before their IK (:func:`path_task`).

    Attributes:
        position_part: nodes (s, 3), m, part frame.
        wrench_part: wrench (6,) or (s, 6), N and N·m, part axes.
        rotation_part: tool orientation (3, 3) or (s, 3, 3) in the part frame, or None.
        transform_part_to_world: placement of the part, or None (the part frame is the world).
        q_seed: configuration picking the IK branch of node 0, or None.
        fewer: what gives fewer nodes, for people ("lower [test_path] nodes (now 61)").
    """

    position_part: np.ndarray
    wrench_part: np.ndarray
    rotation_part: np.ndarray | None
    transform_part_to_world: pin.SE3 | None
    q_seed: np.ndarray | None
    fewer: str

    @property
    def nodes(self) -> int:
        """Nodes of the path (test poses it makes)."""
        return int(self.position_part.shape[0])

    @property
    def rows(self) -> int:
        """Rows of each node's IK target: 3 (position) or 6 (position and orientation)."""
        return 3 if self.rotation_part is None else 6

    def solve(self, robot: Robot) -> TestPoses:
        """The test poses: every node solved by :func:`robocal.ik.follow_path`
        (:func:`test_poses`)."""
        return test_poses(robot, self.position_part, self.wrench_part, self.rotation_part,
                          transform_part_to_world=self.transform_part_to_world,
                          q_seed=self.q_seed)


def test_poses_from_table(robot: Robot, table: dict, base_dir: Path,
                          workpiece: dict | None = None) -> TestPoses:
    """Test poses of the ``[test_path]`` table of a scenario file (keys in the module docstring),
    the IK's estimate checked before it starts
    (:func:`robocal.planning.budget.check_path_budget`).

    Args:
        robot: the arm.
        table: the parsed ``[test_path]`` table.
        base_dir: folder that CSV file names are relative to (the scenario file's folder).
        workpiece: the parsed ``[workpiece]`` table, or None (the part frame is the world).

    Raises:
        ScenarioError: unknown keys or bad values, with the valid ones; an IK that would take
            longer or more memory than the planner accepts.
        UnreachablePoses: every node the arm cannot reach, with index and position.
    """
    from .planning.budget import check_path_budget

    task = path_task(robot, table, base_dir, workpiece)
    _scenario(lambda: check_path_budget([(task.nodes, task.rows)], robot.dof, task.fewer))
    return task.solve(robot)


test_poses_from_table.__test__ = False  # not a pytest test despite the name


def path_task(robot: Robot, table: dict, base_dir: Path,
              workpiece: dict | None = None) -> PathTask:
    """The ``[test_path]`` table read and checked, its nodes placed, nothing solved yet (the
    arguments of :func:`test_poses_from_table`).

    Raises:
        ScenarioError: unknown keys or bad values, with the valid ones; more than
            :data:`MAX_NODES` nodes.
    """
    if not isinstance(table, dict):
        raise ScenarioError(f"[test_path] must be a table, got {table!r}")
    kind = table.get("kind", "segment" if "start" in table and "end" in table else None)
    if kind is None:
        raise ScenarioError('[test_path] needs kind = "segment", "polyline", "arc" or "csv" '
                            "(or start and end, which make a segment)")
    if kind not in KINDS:
        raise ScenarioError(f"[test_path] kind = {kind!r} is not a path kind; give kind = one of "
                            + ", ".join(f'"{k}"' for k in KINDS))
    valid = sorted(set(_COMMON_KEYS + _KIND_KEYS[kind]))
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise ScenarioError(f"[test_path] unknown key(s) {unknown} for kind = \"{kind}\"; "
                            f"valid keys: {', '.join(valid)}")
    missing = [k for k in _REQUIRED[kind] if k not in table]
    if missing:
        raise ScenarioError(f"[test_path] kind = \"{kind}\" needs the key(s) {missing} "
                            f"(keys of this kind: {', '.join(_KIND_KEYS[kind])})")
    oMp = _workpiece(workpiece)
    g = {k: table[k] for k in _KIND_KEYS[kind] if k in table}
    rotation = wrench = None
    if kind == "segment":
        position = _scenario(lambda: segment(g["start"], g["end"], g["nodes"]))
    elif kind == "polyline":
        position = _scenario(lambda: polyline(g["points"], g.get("nodes"), g.get("spacing")))
    elif kind == "arc":
        position = _scenario(
            lambda: arc(g["center"], g["start"], g["normal"], g["sweep"], g["nodes"])
        )
    else:
        if not isinstance(g["file"], str):
            raise ScenarioError(f"[test_path] file must be a file name, got {g['file']!r}")
        data = read_path_csv(Path(base_dir) / g["file"])
        position, rotation, wrench = data.position_part, data.rotation_part, data.wrench_part
        for key, given in (("wrench", wrench), ("orientation_rpy", rotation)):
            if given is not None and key in table:
                raise ScenarioError(
                    f"[test_path] {key} is given both in {g['file']} and in the table; keep one"
                )
    s = position.shape[0]
    fewer = _fewer(kind, table, s)
    if s > MAX_NODES:  # a polyline's points (nodes, spacing and CSV lines: refused before)
        raise ScenarioError(f"[test_path] has {s} nodes, more than the supported {MAX_NODES}; "
                            + fewer)
    if wrench is None:
        wrench = _scenario(lambda: _wrench(table.get("wrench", [0.0] * 6), s, "wrench"))
    if "orientation_rpy" in table:
        rpy = _scenario(lambda: check_vector(table["orientation_rpy"], 3,
                                             "orientation_rpy ([roll, pitch, yaw], rad)"))
        rotation = pin.rpy.rpyToMatrix(*rpy)
    seed = None
    if "ik_seed" in table:
        seed = _scenario(lambda: robot.check_q(table["ik_seed"], "ik_seed", within_limits=True))
    return PathTask(position, wrench, rotation, oMp, seed, fewer)


def _fewer(kind: str, table: dict, s: int) -> str:
    """What in ``table`` gives fewer nodes than its ``s``, for people."""
    if kind == "csv":
        return f"give fewer lines in the path file {table['file']} (now {s} nodes)"
    if kind == "polyline" and "spacing" in table:
        return f"raise [test_path] spacing (now {table['spacing']} m, {s} nodes)"
    if kind == "polyline" and "nodes" not in table:
        return f"give fewer [test_path] points or give nodes (now {s} points, each a node)"
    return f"lower [test_path] nodes (now {s})"


def _wrench(value, s: int, what: str) -> np.ndarray:
    """One wrench (6,) for all nodes or one per node (s, 6), N and N·m."""
    sequence = (list, tuple, np.ndarray)
    if not (isinstance(value, sequence) and len(value) and isinstance(value[0], sequence)):
        return check_vector(value, 6, f"{what} ([fx, fy, fz, mx, my, mz], N and N·m)")
    return check_matrix(value, 6, f"{what} (one [fx, fy, fz, mx, my, mz] per node, {s} nodes)",
                        rows=s)


def _workpiece(table) -> pin.SE3 | None:
    if table is None:
        return None
    if not isinstance(table, dict):
        raise ScenarioError(f"[workpiece] must be a table with keys {', '.join(WORKPIECE_KEYS)}")
    unknown = sorted(set(table) - set(WORKPIECE_KEYS))
    if unknown:
        raise ScenarioError(f"[workpiece] unknown key(s) {unknown}; "
                            f"valid keys: {', '.join(WORKPIECE_KEYS)}")
    xyz, rpy = table.get("xyz", (0.0, 0.0, 0.0)), table.get("rpy", (0.0, 0.0, 0.0))
    return _scenario(lambda: transform_part_to_world(xyz, rpy), "[workpiece]")


def _scenario(build: Callable, table: str = "[test_path]"):
    """Run ``build``, turning bad values into a ScenarioError about ``table``."""
    return as_scenario_error(build, table)


__all__ = ["CSV_ORIENTATION", "CSV_POSITION", "CSV_WRENCH", "CsvPath", "KINDS", "MAX_NODES", "PathTask",
           "TestPoses", "WORKPIECE_KEYS", "arc", "path_task", "polyline", "read_path_csv", "segment",
           "test_poses", "test_poses_from_table", "transform_part_to_world"]
