"""Tool paths: shapes, workpiece placement, CSV files and the [test_path] table."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robocal
from robocal import paths
from robocal.errors import ScenarioError, UnreachablePoses

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PAPER = """
[test_path]                          # a straight Cartesian segment of the tool point
start = [-0.6, 0.4, 0.0]             # m, world frame (or part frame when [workpiece] is given)
end = [0.6, 0.4, 0.0]
nodes = 61
wrench = [0.0, 100.0, 0.0, 0.0, 0.0, 0.0]
ik_seed = [0.5, -1.2]                # picks the IK branch; the branch is followed along the path
"""


def paper_table() -> dict:
    return tomllib.loads(PAPER)["test_path"]


# -- shapes ------------------------------------------------------------------------------------
def test_segment_nodes_are_equally_spaced():
    P = paths.segment([0, 0, 0], [1, 2, 2], 4)
    assert np.allclose(P[0], 0) and np.allclose(P[-1], [1, 2, 2])
    assert np.allclose(np.linalg.norm(np.diff(P, axis=0), axis=1), 1.0)


def test_polyline_by_nodes_by_spacing_and_by_corners():
    corners = [[0, 0, 0], [1, 0, 0], [1, 0.5, 0]]
    P = paths.polyline(corners, nodes=4)  # length 1.5: nodes every 0.5 m of arc length
    assert np.allclose(P, [[0, 0, 0], [0.5, 0, 0], [1, 0, 0], [1, 0.5, 0]])
    P = paths.polyline(corners, nodes=7)
    arc_length = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    assert np.allclose(np.diff(arc_length), 0.25)
    P = paths.polyline(corners, spacing=0.3)  # 1 m -> 4 parts of 0.25, 0.5 m -> 2 of 0.25
    assert len(P) == 7
    assert any(np.allclose(p, [1, 0, 0]) for p in P)
    assert np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)) <= 0.3
    assert np.allclose(paths.polyline(corners), corners)
    with pytest.raises(robocal.InvalidInput, match=r"points\[2\] repeats points\[1\]"):
        paths.polyline([[0, 0, 0], [1, 0, 0], [1, 0, 0]])
    with pytest.raises(robocal.InvalidInput, match="not both"):
        paths.polyline(corners, nodes=3, spacing=0.1)


def test_arc_nodes_lie_on_the_circle():
    rng = np.random.default_rng(3)
    center = np.array([0.2, -0.1, 0.3])
    normal = rng.normal(size=3)
    u = np.cross(normal, rng.normal(size=3))
    u *= 0.25 / np.linalg.norm(u)
    sweep = 2.0
    P = paths.arc(center, center + u, normal, sweep, 9)
    n = normal / np.linalg.norm(normal)
    assert np.allclose(np.linalg.norm(P - center, axis=1), 0.25, atol=1e-12)
    assert np.allclose((P - center) @ n, 0.0, atol=1e-12)
    assert np.allclose(P[0], center + u)
    # equal angles, turning counter-clockwise about the normal
    v = P - center
    angles = [math.atan2(np.cross(a, b) @ n, a @ b) for a, b in zip(v[:-1], v[1:])]
    assert np.allclose(angles, sweep / 8)


def test_arc_quarter_turn_and_errors():
    P = paths.arc([0, 0, 0], [1, 0, 0], [0, 0, 2], math.pi / 2, 3)
    assert np.allclose(P, [[1, 0, 0], [math.sqrt(0.5), math.sqrt(0.5), 0], [0, 1, 0]])
    P = paths.arc([0, 0, 0], [1, 0, 0], [0, 0, 1], -math.pi / 2, 2)
    assert np.allclose(P[-1], [0, -1, 0])
    with pytest.raises(robocal.InvalidInput, match="perpendicular to normal"):
        paths.arc([0, 0, 0], [1, 0, 0.1], [0, 0, 1], 1.0, 5)
    with pytest.raises(robocal.InvalidInput, match=r"0 < \|sweep\| <= 2 pi"):
        paths.arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 7.0, 5)


# -- the [test_path] table ---------------------------------------------------------------------
def test_paper_table(planar):
    poses = paths.test_poses_from_table(planar, paper_table(), Path("."))
    assert poses.q.shape == (61, 2)
    x = np.linspace(-0.6, 0.6, 61)
    assert np.allclose(poses.position_world, np.column_stack([x, np.full(61, 0.4), np.zeros(61)]))
    assert np.allclose(poses.wrench_world, [0.0, 100.0, 0.0, 0.0, 0.0, 0.0])
    for q, p in zip(poses.q, poses.position_world):
        assert np.linalg.norm(planar.tool_point_positions(q)[0] - p) < 1e-9
    assert np.all(poses.q[:, 1] < 0)  # the elbow-down branch of the seed, all along
    for arr in (poses.q, poses.wrench_world, poses.position_world):
        assert not arr.flags.writeable


def test_unknown_key_lists_the_valid_ones(planar):
    table = dict(paper_table(), speed=0.1)
    with pytest.raises(ScenarioError, match=r"unknown key\(s\) \['speed'\].*valid keys: end, "
                       r"ik_seed, kind, nodes, orientation_rpy, start, wrench"):
        paths.test_poses_from_table(planar, table, Path("."))
    table = dict(paper_table(), kind="arc")
    with pytest.raises(ScenarioError, match=r"unknown key\(s\) \['end'\] for kind = \"arc\""):
        paths.test_poses_from_table(planar, table, Path("."))
    with pytest.raises(ScenarioError, match=r"\[workpiece\] unknown key\(s\) \['rot'\]; valid "
                       "keys: rpy, xyz"):
        paths.test_poses_from_table(planar, paper_table(), Path("."), {"rot": [0, 0, 1]})


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"kind": "spiral"}, 'kind = .spiral. is not a path kind; give kind = one of "segment"'),
        ({"nodes": 1}, "nodes must be an integer >= 2, got 1"),
        ({"nodes": 6.5}, "nodes must be an integer >= 2"),
        ({"end": [0.6, 0.4]}, r"end \(\[x, y, z\], m\) must have shape \(3,\)"),
        ({"end": [-0.6, 0.4, 0.0]}, "same point"),
        ({"wrench": [0, 100]}, r"wrench .* must have shape \(6,\)"),
        ({"wrench": [[0, 100, 0, 0, 0, 0]] * 3}, r"one .* per node, 61 nodes\) must have shape"),
        ({"ik_seed": [0.5]}, r"ik_seed .* must have shape \(2,\)"),
        ({"ik_seed": [4.0, 0.0]}, "ik_seed.0. = 4 is outside the limits of joint 'joint1'"),
        ({"orientation_rpy": [0, 0]}, r"orientation_rpy .* must have shape \(3,\)"),
    ],
)
def test_bad_values_are_explained(planar, change, match):
    with pytest.raises(ScenarioError, match=match):
        paths.test_poses_from_table(planar, dict(paper_table(), **change), Path("."))


def test_missing_keys_are_named(planar):
    with pytest.raises(ScenarioError, match="needs kind ="):
        paths.test_poses_from_table(planar, {"nodes": 3}, Path("."))
    table = {"kind": "arc", "center": [0, 0, 0], "start": [0.5, 0, 0], "nodes": 3}
    with pytest.raises(ScenarioError, match=r"\"arc\" needs the key\(s\) \['normal', 'sweep'\]"):
        paths.test_poses_from_table(planar, table, Path("."))


def test_per_node_wrench_and_arc_table(planar):
    table = {"kind": "arc", "center": [0.0, 0.0, 0.0], "start": [0.7, 0.0, 0.0],
             "normal": [0.0, 0.0, 1.0], "sweep": 1.0, "nodes": 3, "ik_seed": [0.0, -1.0],
             "wrench": [[1, 2, 3, 4, 5, 6], [0, 0, 0, 0, 0, 0], [-1, 0, 0, 0, 0, 1]]}
    poses = paths.test_poses_from_table(planar, table, Path("."))
    assert np.allclose(poses.wrench_world, table["wrench"])
    assert np.allclose(np.linalg.norm(poses.position_world, axis=1), 0.7)
    assert np.allclose(poses.position_world[-1], [0.7 * math.cos(1), 0.7 * math.sin(1), 0])


def test_unreachable_table_names_the_nodes_in_part_coordinates(planar):
    table = dict(paper_table(), start=[0.0, 0.0, 0.0], end=[2.0, 0.0, 0.0], nodes=5)
    workpiece = {"xyz": [0.0, 0.4, 0.0], "rpy": [0.0, 0.0, 0.0]}
    with pytest.raises(UnreachablePoses, match=r"node 3 at \[1\.5, 0\.0, 0\.0\].*part coordinates"):
        paths.test_poses_from_table(planar, table, Path("."), workpiece)


# -- workpiece placement -----------------------------------------------------------------------
def test_workpiece_placement_maps_points_and_wrenches(planar):
    """A part turned by 0.5 rad about z and shifted: the world path is the transformed one."""
    xyz, yaw = np.array([0.1, 0.2, 0.0]), 0.5
    table = {"start": [0.3, 0.1, 0.0], "end": [0.5, 0.4, 0.0], "nodes": 5,
             "wrench": [10.0, 0.0, 0.0, 0.0, 0.0, 2.0], "ik_seed": [0.5, -1.2]}
    poses = paths.test_poses_from_table(planar, table, Path("."), {"xyz": xyz.tolist(),
                                                                  "rpy": [0.0, 0.0, yaw]})
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    part = paths.segment(table["start"], table["end"], 5)
    assert np.allclose(poses.position_world, part @ R.T + xyz, atol=1e-12)
    assert np.allclose(poses.wrench_world, [10 * c, 10 * s, 0, 0, 0, 2.0], atol=1e-12)
    for q, p in zip(poses.q, poses.position_world):
        assert np.linalg.norm(planar.tool_point_positions(q)[0] - p) < 1e-9


def test_workpiece_round_trip_with_orientation(ur10):
    """A path built in the world, expressed in a tilted part frame, comes back to the world."""
    q0 = np.array([0.2, -1.3, 1.5, -1.6, -1.5, 0.3])
    oMt = ur10.transform_tool_to_world(q0)
    p0 = ur10.tool_point_positions(q0)[0]
    oMp = paths.transform_part_to_world([0.3, -0.2, 0.1], [0.2, -0.3, 0.9])
    world = p0 + np.linspace(0, 1, 11)[:, None] * np.array([0.05, 0.15, -0.1])
    part = (world - oMp.translation) @ oMp.rotation  # p_part = R^T (p_world - t)
    tool_in_part = oMp.rotation.T @ oMt.rotation
    wrench_part = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    table = {"kind": "polyline", "points": part.tolist(), "wrench": wrench_part.tolist(),
             "orientation_rpy": pin.rpy.matrixToRpy(tool_in_part).tolist(), "ik_seed": q0.tolist()}
    workpiece = {"xyz": [0.3, -0.2, 0.1], "rpy": [0.2, -0.3, 0.9]}
    poses = paths.test_poses_from_table(ur10, table, Path("."), workpiece)
    assert np.allclose(poses.position_world, world, atol=1e-12)
    R = oMp.rotation
    assert np.allclose(poses.wrench_world[:, :3], R @ wrench_part[:3], atol=1e-12)
    assert np.allclose(poses.wrench_world[:, 3:], R @ wrench_part[3:], atol=1e-12)
    for q, p in zip(poses.q, world):
        assert np.linalg.norm(ur10.tool_point_positions(q)[0] - p) < 1e-9
        R_tool = ur10.transform_tool_to_world(q).rotation
        assert np.linalg.norm(pin.log3(R_tool.T @ oMt.rotation)) < 1e-9


# -- CSV files ---------------------------------------------------------------------------------
def test_csv_with_orientation_and_wrench(tmp_path, ur10):
    q0 = np.array([0.2, -1.3, 1.5, -1.6, -1.5, 0.3])
    oMt = ur10.transform_tool_to_world(q0)
    p0 = ur10.tool_point_positions(q0)[0]
    rpy = pin.rpy.matrixToRpy(oMt.rotation)
    lines = ["# a machining path", "yaw,x,y,z,fx,fy,fz,mx,my,mz,pitch,roll", ""]
    for k in range(4):
        p = p0 + [0.0, 0.03 * k, 0.0]
        lines.append(",".join(f"{v:.17g}" for v in
                              [rpy[2], *p, 5.0 * k, 0, 0, 0, 0, 1.0, rpy[1], rpy[0]]))
    (tmp_path / "cut").mkdir()
    (tmp_path / "cut" / "path.csv").write_text("\n".join(lines) + "\n")
    data = paths.read_path_csv(tmp_path / "cut" / "path.csv")
    assert np.allclose(data.position_part[2], p0 + [0, 0.06, 0])
    assert np.allclose(data.rotation_part[1], oMt.rotation)
    assert np.allclose(data.wrench_part[3], [15.0, 0, 0, 0, 0, 1.0])
    poses = paths.test_poses_from_table(
        ur10, {"kind": "csv", "file": "cut/path.csv", "ik_seed": q0.tolist()}, tmp_path
    )
    assert np.allclose(poses.wrench_world, data.wrench_part)
    for q, p in zip(poses.q, data.position_part):
        assert np.linalg.norm(ur10.tool_point_positions(q)[0] - p) < 1e-9
        R_tool = ur10.transform_tool_to_world(q).rotation
        assert np.linalg.norm(pin.log3(R_tool.T @ oMt.rotation)) < 1e-9


def test_csv_positions_only(tmp_path, planar):
    (tmp_path / "p.csv").write_text("x, y, z\n0.5, 0.4, 0\n0.5, 0.3, 0\n")
    poses = paths.test_poses_from_table(
        planar, {"kind": "csv", "file": "p.csv", "wrench": [0, 50, 0, 0, 0, 0],
                 "ik_seed": [0.5, -1.2]}, tmp_path)
    assert np.allclose(poses.position_world, [[0.5, 0.4, 0], [0.5, 0.3, 0]])
    assert np.allclose(poses.wrench_world, [0, 50, 0, 0, 0, 0])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("x,y,z,speed\n0,0,0,1\n", r"unknown columns \['speed'\].*valid columns: x, y, z, roll"),
        ("x,y\n0,0\n", r"lacks the position columns \['z'\]"),
        ("x,y,z,roll,pitch\n0,0,0,0,0\n", r"lacks the orientation columns \['yaw'\].*or none"),
        ("x,y,z,fx\n0,0,0,0\n", r"lacks the wrench columns \['fy', 'fz', 'mx', 'my', 'mz'\]"),
        ("x,y,z\n0.5,0.4,0\n0.5,abc,0\n", r"line 3: .*abc.*give numbers"),
        ("x,y,z\n0.5,0.4\n", r"line 2: 2 values, but the header names 3 columns"),
        ("x,y,z,x\n0,0,0,0\n", "repeated columns"),
        ("# nothing\n", "is empty"),
        ("x,y,z\n", "has a header but no nodes"),
        ("x,y,z\n0.5,nan,0\n", "NaN"),
    ],
)
def test_bad_csv_files_are_explained(tmp_path, planar, text, match):
    (tmp_path / "bad.csv").write_text(text)
    with pytest.raises(ScenarioError, match=match):
        paths.test_poses_from_table(planar, {"kind": "csv", "file": "bad.csv"}, tmp_path)


def test_csv_conflicts_and_missing_file(tmp_path, planar):
    with pytest.raises(ScenarioError, match="cannot read the path file"):
        paths.test_poses_from_table(planar, {"kind": "csv", "file": "none.csv"}, tmp_path)
    (tmp_path / "w.csv").write_text("x,y,z,fx,fy,fz,mx,my,mz\n0.5,0.4,0,0,1,0,0,0,0\n")
    with pytest.raises(ScenarioError, match="wrench is given both in w.csv and in the table"):
        paths.test_poses_from_table(
            planar, {"kind": "csv", "file": "w.csv", "wrench": [0] * 6}, tmp_path
        )


@pytest.mark.parametrize("data, ok, match", [
    (b"\xef\xbb\xbfx,y,z\n0.5,0.4,0\n", True, None),  # Excel's UTF-8 with BOM
    ("# caf\xe9\nx,y,z\n0.5,0.4,0\n".encode("latin-1"), False,
     r"not UTF-8 text: byte 0xe9 at byte offset 5 \(line 1, column 6\)"),
    (b"\x89PNG\r\n\x1a\n" + bytes(40), False, "is a PNG image"),
    ("x,y,z\n0.5,0.4,0\n".encode("utf-16"), True, None),
])
def test_csv_encodings(tmp_path, planar, data, ok, match):
    (tmp_path / "p.csv").write_bytes(data)
    if ok:
        poses = paths.test_poses_from_table(planar, {"kind": "csv", "file": "p.csv"}, tmp_path)
        np.testing.assert_allclose(poses.position_world, [[0.5, 0.4, 0.0]])
    else:
        with pytest.raises(ScenarioError, match=match):
            paths.test_poses_from_table(planar, {"kind": "csv", "file": "p.csv"}, tmp_path)


def test_a_path_of_more_nodes_than_supported_is_refused_before_allocating():
    """nodes = 1e8 (or a spacing that gives as many) used to allocate until memory ran out."""
    from robocal.errors import InvalidInput

    big = paths.MAX_NODES + 1
    with pytest.raises(InvalidInput, match=f"nodes = {big} is more than the supported"):
        paths.segment([0, 0, 0], [1, 0, 0], big)
    with pytest.raises(InvalidInput, match="more than the supported"):
        paths.polyline([[0, 0, 0], [1, 0, 0]], nodes=10**8)
    with pytest.raises(InvalidInput, match="more than the supported"):
        paths.arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 1.0, 10**8)
    with pytest.raises(InvalidInput, match=r"spacing = 1e-09 m gives 1000000001 nodes .* raise spacing"):
        paths.polyline([[0, 0, 0], [1, 0, 0]], spacing=1e-9)
    # at the limit a spacing still works, with corners as nodes
    P = paths.polyline([[0, 0, 0], [1, 0, 0], [1, 1, 0]], spacing=1e-3)
    assert len(P) == 2001 and np.allclose(P[1000], [1, 0, 0])
