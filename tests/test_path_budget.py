"""The test path's IK is estimated before it starts and reports its nodes: the estimate's
arithmetic (robocal.planning.budget.path_ik_seconds, path_ik_bytes), its refusal at the
planner's limits with the key to change (library and command line, before any node is solved),
the nodes counted to a progress callable, and follow_path's reused kinematics against the
checked solve_ik of every node."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from problems import TtyBuffer

import robocal
from robocal import paths
from robocal import progress as progress_module
from robocal.errors import InvalidInput, ScenarioError
from robocal.ik import _check_rotation, follow_path, solve_ik
from robocal.planning import budget
from robocal.planning.budget import (
    IK_SECONDS_PER_NODE,
    IK_SECONDS_PER_NODE_JOINT,
    check_path_budget,
    path_ik_bytes,
    path_ik_seconds,
)
from robocal.progress import StageProgress
from robocal.scenario import load_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "scripts" / "examples" / "paper_2r_five.toml"


def paper_file(tmp_path, path_table: str) -> Path:
    """The paper's five-experiment scenario with another ``[test_path]`` table."""
    head, table = EXAMPLE.read_text(encoding="utf-8").split("[test_path]")
    assert "\n[" not in table  # the file's last table
    out = tmp_path / "scenario.toml"
    out.write_text(head + path_table, encoding="utf-8")
    return out


SEGMENT = """[test_path]
start = [-0.6, 0.4, 0.0]
end = [0.6, 0.4, 0.0]
nodes = {nodes}
ik_seed = [0.5, -1.2]
"""


# -- the estimate's arithmetic -----------------------------------------------------------------
def test_the_estimate_is_linear_in_the_nodes_and_uses_the_rows_and_joints():
    for joints, rows in ((2, 3), (6, 6), (6, 3), (7, 6)):
        one = path_ik_seconds(1, joints, rows)
        assert path_ik_seconds(0, joints, rows) == 0.0
        assert path_ik_seconds(12_345, joints, rows) == pytest.approx(12_345 * one, rel=1e-15)
    # as many target rows as joints (or more): one rate whatever the arm
    assert path_ik_seconds(1000, 2, 3) == path_ik_seconds(1000, 6, 6) == 1000 * IK_SECONDS_PER_NODE
    # fewer rows than joints (redundant: the null-space pull): per joint
    assert path_ik_seconds(1000, 6, 3) == pytest.approx(1000 * 6 * IK_SECONDS_PER_NODE_JOINT)
    assert path_ik_seconds(1000, 7, 6) == pytest.approx(1000 * 7 * IK_SECONDS_PER_NODE_JOINT)
    assert path_ik_seconds(1000, 7, 6) > path_ik_seconds(1000, 6, 3) > path_ik_seconds(1000, 6, 6)
    # memory: 56 + 2 n numbers of 8 bytes per node
    assert path_ik_bytes(1000, 6) == 8.0 * 1000 * 68
    assert path_ik_bytes(2000, 7) - path_ik_bytes(2000, 6) == 8.0 * 2000 * 2


def test_the_check_sums_the_paths_and_refuses_at_the_planners_limits(monkeypatch):
    paths_ = [(1000, 3), (3000, 6)]
    seconds = check_path_budget(paths_, 6, "fewer", available=10**12)
    assert seconds == pytest.approx(path_ik_seconds(1000, 6, 3) + path_ik_seconds(3000, 6, 6))
    monkeypatch.setattr(budget, "MAX_SECONDS", 0.9 * seconds)
    with pytest.raises(InvalidInput, match=r"inverse kinematics of 4000 test path nodes \(2 "
                       r"paths\) for 6 joints would take about .* more than the .* robocal "
                       r"accepts; lower \[test_path\] nodes \(now 3000\)$"):
        check_path_budget(paths_, 6, "lower [test_path] nodes (now 3000)", available=10**12)
    monkeypatch.setattr(budget, "MAX_SECONDS", 1.1 * seconds)
    assert check_path_budget(paths_, 6, "fewer", available=10**12) == seconds
    need = path_ik_bytes(4000, 6)
    with pytest.raises(InvalidInput, match=r"would need about .* of memory, more than the .* "
                       r"available on this machine; fewer$"):
        check_path_budget(paths_, 6, "fewer", available=int(need) - 1)
    assert check_path_budget(paths_, 6, "fewer", available=int(need) + 1) == seconds


# -- refused before the IK starts ----------------------------------------------------------------
@pytest.fixture
def no_ik(monkeypatch):
    """follow_path replaced by one that records that it was called."""
    calls = []
    monkeypatch.setattr(paths, "follow_path", lambda *a, **k: calls.append(a) or 1 / 0)
    return calls


def test_a_path_too_long_to_solve_is_refused_naming_its_nodes(tmp_path, monkeypatch, no_ik):
    monkeypatch.setattr(budget, "MAX_SECONDS", 0.5 * path_ik_seconds(2000, 2, 3))
    with pytest.raises(ScenarioError, match=r"\[test_path\] the inverse kinematics of 2000 test "
                       r"path nodes for 2 joints would take about 0\.5 s, more than the 0\.25 s "
                       r"robocal accepts; lower \[test_path\] nodes \(now 2000\)"):
        load_scenario(paper_file(tmp_path, SEGMENT.format(nodes=2000)))
    polyline = ('[test_path]\nkind = "polyline"\npoints = [[-0.6, 0.4, 0.0], [0.6, 0.4, 0.0]]\n'
                "spacing = 0.0006\n")
    with pytest.raises(ScenarioError, match=r"raise \[test_path\] spacing \(now 0\.0006 m, 2001 "
                       r"nodes\)"):
        load_scenario(paper_file(tmp_path, polyline))
    assert no_ik == []  # refused before any node was solved


def test_several_paths_are_refused_together_before_any_is_solved(tmp_path, monkeypatch, no_ik):
    one = path_ik_seconds(1000, 2, 3)
    monkeypatch.setattr(budget, "MAX_SECONDS", 1.5 * one)  # each path alone fits
    table = SEGMENT.format(nodes=1000).replace("[test_path]", "[[test_path]]")
    with pytest.raises(ScenarioError, match=r"\[\[test_path\]\] 2 of 2: the inverse kinematics "
                       r"of 2000 test path nodes \(2 paths\)"):
        load_scenario(paper_file(tmp_path, table + "\n" + table))
    assert no_ik == []


def test_a_csv_path_of_more_than_max_nodes_lines_is_refused(tmp_path, planar):
    lines = ["x,y,z"] + ["0.5,0.4,0.0"] * (paths.MAX_NODES + 1)
    (tmp_path / "long.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match=rf"long\.csv has {paths.MAX_NODES + 1} nodes, more "
                       rf"than the supported {paths.MAX_NODES}; give fewer lines"):
        paths.path_task(planar, {"kind": "csv", "file": "long.csv"}, tmp_path)


def test_the_command_line_refuses_with_one_line_and_a_nonzero_status(tmp_path, monkeypatch,
                                                                    cli, no_ik):
    monkeypatch.setattr(budget, "MAX_SECONDS", 0.1)
    scenario = paper_file(tmp_path, SEGMENT.format(nodes=1000))
    status, out, err = cli(["plan", scenario, "-o", tmp_path / "plan.json", "-q"],
                           inputs=[scenario])
    assert status == 2 and not (tmp_path / "plan.json").exists()
    assert "robocal: error:" in err and "lower [test_path] nodes (now 1000)" in err
    assert "would take about 0.25 s, more than the 0.1 s robocal accepts" in err
    assert no_ik == []


# -- progress ------------------------------------------------------------------------------------
def test_the_nodes_are_counted_to_the_end_and_change_nothing(tmp_path, monkeypatch):
    monkeypatch.setattr(progress_module, "MIN_INTERVAL", 0.0)
    scenario = paper_file(tmp_path, SEGMENT.format(nodes=40))
    seen, boundaries = [], []
    loud = load_scenario(scenario, progress=lambda s, d, t, w=None: seen.append((s, d, t, w)))
    quiet = load_scenario(scenario, progress=lambda s, d, t: boundaries.append((s, d, t)))
    plain = load_scenario(scenario)
    assert seen[0] == ("path", 0, 1, None) and seen[-1] == ("path", 1, 1, None)
    work = [w for *_, w in seen[1:-1]]
    assert all(x[:3] == ("path", 0, 1) for x in seen[1:-1])
    assert [w.done for w in work] == list(range(41))  # monotone, from 0 to every node
    assert all(w.unit == "node" and w.total == 40 and not w.upper for w in work)
    assert boundaries == [("path", 1, 1)]  # a three-argument callable: the boundary only
    for a in (loud, quiet):
        assert a.problem.test_q.tobytes() == plain.problem.test_q.tobytes()


def test_the_bar_counts_the_nodes_and_draws_nothing_before(tmp_path, monkeypatch):
    monkeypatch.setattr(progress_module, "MIN_INTERVAL", 0.0)
    out = TtyBuffer()
    bars = StageProgress(stream=out, first=None)
    assert bars.enabled and not bars.bars and out.getvalue() == ""
    load_scenario(paper_file(tmp_path, SEGMENT.format(nodes=40)), progress=bars)
    bars.close()
    text = out.getvalue()
    assert "path:" in text and "20/40 nodes" in text and "40/40 nodes" in text
    assert "pool" not in text


def test_the_estimate_is_told_before_the_paths_begin_and_shown_beside_the_bar(tmp_path,
                                                                              monkeypatch):
    """A progress with ``expect`` hears the IK's estimate (that of check_path_budget: 2R arm,
    position rows, the per-node rate) before the path stage begins; the bar shows it."""
    from robocal.planning import path_costs

    monkeypatch.setattr(progress_module, "MIN_INTERVAL", 0.0)
    events = []

    class Recorder:
        def __call__(self, stage, done, total, work=None):
            events.append(("report", stage, done, total))

        def expect(self, stage, seconds):
            events.append(("expect", stage, seconds))

    scenario = paper_file(tmp_path, SEGMENT.format(nodes=40))
    load_scenario(scenario, progress=Recorder())
    assert events[0] == ("expect", "path", pytest.approx(path_ik_seconds(40, 2, 3), rel=1e-12))
    assert events[1] == ("report", "path", 0, 1)
    monkeypatch.setattr(path_costs, "IK_SECONDS_PER_NODE", 0.1)  # 40 nodes: about 4 s
    out = TtyBuffer()
    bars = StageProgress(stream=out, first=None)
    load_scenario(scenario, progress=bars)
    bars.close()
    assert bars.estimates["path"] == pytest.approx(4.0, rel=1e-12)
    assert "of ~4 s est." in out.getvalue()


# -- follow_path's kinematics --------------------------------------------------------------------
@pytest.mark.parametrize("name, rows", [("planar2r", 3), ("kuka_kr270_r2700", 6),
                                        ("kuka_kr270_r2700", 3), ("kuka_kr270_r2700_track", 6)])
def test_follow_path_is_solve_ik_node_after_node_bit_for_bit(name, rows):
    """follow_path reuses one Pinocchio data and the last configuration's kinematics; on a path
    fine enough that no node is re-tracked, each node is exactly the checked solve_ik (fresh
    data, every input checked) seeded with the previous node's solution."""
    robot = robocal.load_robot(name)
    rng = np.random.default_rng(7)
    q0 = robot.lower + (robot.upper - robot.lower) * (0.4 + 0.2 * rng.random(robot.dof))
    oMt = robot.transform_tool_to_world(q0)
    theta = np.linspace(0.0, math.pi / 3, 25)
    rise = 0.2 * theta if robot.dof > 2 else 0 * theta  # the planar arm stays in its plane
    P = robot.tool_point_positions(q0)[0] + 0.05 * np.column_stack(
        [np.cos(theta) - 1, np.sin(theta), rise])
    R = None if rows == 3 else np.broadcast_to(oMt.rotation, (len(P), 3, 3))
    path = follow_path(robot, P, R, q0)
    # follow_path checks (orthonormalises) the path's rotations once before the solver's check
    target = None if R is None else _check_rotation(R[0], "R")
    q = q0
    for i, p in enumerate(P):
        res = solve_ik(robot, p, target, q)
        assert res.success
        assert res.q.tobytes() == path.q[i].tobytes() and res.sigma_min == path.sigma_min[i]
        q = res.q
    assert np.max(path.joint_step) < 0.25  # no branch jump: no node was re-tracked
