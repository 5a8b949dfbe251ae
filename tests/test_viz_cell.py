"""robocal.viz with a cell: obstacles, tracker stations, beams, tour, the operator's table and the
pose control of the HTML report, checked against the kinematics and the cell geometry.

The plan is built here: a KR 270 with three reflectors in the panel-drilling cell (table, panel,
a column), one tracker; eight poses chosen from seeded random configurations so that some see
all three targets, some two or one, and some have a beam blocked; visibility and clearances come
from robocal.cell (LineOfSight, CollisionClearance), as the planner writes them.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal import read_plan
from robocal.viz import export_html
from robocal.viz.cell import BEAM_COLOURS, tour_points
from robocal.viz.cell_layout import BLOCKED, OUT_OF_VIEW, cell_layout
from robocal.viz.report import record_scene, report_text

TOOL_POINTS = [[0.0, 0.0, 0.0], [0.12, 0.0, -0.15], [0.0, 0.12, -0.15]]
NORMALS = [[0.0, 0.0, 1.0], [0.342, 0.0, 0.94], [0.0, 0.342, 0.94]]
PART = np.array([0.9, -0.8, 0.9])
HOME = [0.0, -np.pi / 2, np.pi / 2, 0.0, 0.0, 0.0]


def _cell():
    from robocal.cell import LineOfSight, TrackerStation, make_obstacle
    from robocal.constraints.collision import CollisionClearance

    obstacles = (
        make_obstacle("box", [1.8, 1.0, 0.888], PART + [0.8, 0.4, -0.452], name="fixture table"),
        make_obstacle("box", [1.6, 0.8, 0.004], PART + [0.8, 0.4, -0.002], name="panel"),
        make_obstacle("cylinder", [0.15, 1.8], [-1.2, 1.2, 0.9], rpy=[0.3, 0.0, 0.0],
                      name="column"),
    )
    station = TrackerStation((3.5, -1.5, 1.5), (0.8, 20.0), name="tracker")
    return LineOfSight((station,), NORMALS, obstacles), CollisionClearance(0.05, obstacles)


def cell_plan() -> dict:
    """A plan dict with every cell key of robocal.cell.plan_keys."""
    robot = robocal.load_robot("kuka_kr270_r2700", tool_points=TOOL_POINTS)
    los, collision = _cell()
    q = robot.random_configurations(400, np.random.default_rng(3))
    v = los.check(robot, q)
    seen = v.visible.reshape(len(q), -1).sum(axis=1)
    blocked = np.flatnonzero(np.any(v.reason == 3, axis=(1, 2)))
    pick = [*np.flatnonzero(seen == 3)[:3], *np.flatnonzero(seen == 2)[:2],
            *np.flatnonzero(seen == 1)[:1], *blocked[:2]]
    q = q[pick]
    v = los.check(robot, q)
    distance, pair = collision.closest(robot, q)
    test_q = robot.random_configurations(5, np.random.default_rng(4))
    m = len(q)
    wrench = np.zeros((m, 6))
    wrench[:, 2] = -np.linspace(200.0, 900.0, m)
    wrench[1, 3] = 50.0
    experiments = []
    for i in range(m):
        experiments.append({
            "q": q[i].tolist(), "wrench": wrench[i].tolist(),
            "clearance": float(distance[i]), "clearance_pair": pair[i],
            "visible": v.visible[i].ravel().tolist(), "hidden_by": v.hidden_by(i),
            "tracker_distance": v.distance[i].ravel().tolist(),
            "incidence_angle": v.incidence_angle[i].ravel().tolist()})
    rms = [1e-5 * (1.0 + 0.1 * j) for j in range(len(test_q))]
    order = [3, 0, 7, 5, 1, 6, 2, 4]
    return {
        "format": "robocal.plan/1",
        "robot": {"source": "kuka_kr270_r2700", "tool_frame": "tool", "tool_points": TOOL_POINTS,
                  "joint_names": list(robot.joint_names)},
        "model": "combined", "measurement": "position", "sigma": 3e-5, "criterion": "test-pose",
        "constraints": [collision.describe()], "tracker": los.describe(),
        "experiments": experiments,
        "test_poses": [{"q": t.tolist(), "position": robot.tool_point_positions(t)[0].tolist()}
                       for t in test_q],
        "predicted": {"rms_error": rms, "max_rms_error": max(rms)},
        "order": order, "home": HOME,
    }


@pytest.fixture(scope="module")
def plan_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("cell") / "cell.json"
    path.write_text(json.dumps(cell_plan()), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def scene(plan_path):
    recorder, summary, view, _ = record_scene(plan_path, animate=False)
    return recorder.commands(), summary, view


def _objects(commands, prefix: str) -> dict[str, dict]:
    root = f"/meshcat/robocal/{prefix}"
    return {c["path"]: c for c in commands
            if c["type"] == "set_object" and c["path"].startswith(root)}


def _transforms(commands) -> dict[str, np.ndarray]:
    return {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in commands
            if c["type"] == "set_transform"}


def _colour(command) -> int:
    return command["object"]["materials"][0]["color"]


def test_the_fixture_has_every_kind_of_beam(plan_path):
    layout = cell_layout(read_plan(plan_path))
    seen, blocked, out = layout.beam_counts
    assert seen > 0 and blocked > 0 and out > 0
    assert seen + blocked + out == 8 * 3


def test_obstacles_are_drawn_where_the_cell_places_them(scene):
    commands, summary, view = scene
    los, _ = _cell()
    T = _transforms(commands)
    drawn = _objects(commands, "obstacles")
    assert summary.cell.obstacle_count == len(drawn) == len(los.obstacles) == 3
    for j, obstacle in enumerate(los.obstacles):
        path = f"/meshcat/robocal/obstacles/o{j:02d}"
        geometry = drawn[path]["object"]["geometries"][0]
        placement = obstacle.placement.homogeneous
        if obstacle.kind == "box":
            assert [geometry["width"], geometry["height"], geometry["depth"]] == pytest.approx(
                list(obstacle.dimensions))
            np.testing.assert_allclose(T[path], placement, atol=1e-12)
        else:  # meshcat's cylinder axis is its y: drawn y must be the obstacle's z
            assert geometry["height"] == pytest.approx(obstacle.dimensions[1])
            assert geometry["radiusTop"] == pytest.approx(obstacle.dimensions[0])
            np.testing.assert_allclose(T[path][:3, 1], placement[:3, 2], atol=1e-12)
            np.testing.assert_allclose(T[path][:3, 3], placement[:3, 3], atol=1e-12)


def test_beams_join_the_station_and_the_targets_and_are_coloured_by_visibility(scene):
    commands, summary, view = scene
    robot = view.robot
    T = _transforms(commands)
    beams = _objects(commands, "beams")
    visible = np.asarray(view.visible).reshape(8, 1, 3)
    station = np.array(view.tracker["stations"][0]["xyz"])
    colours = {c: 0 for c in BEAM_COLOURS.values()}
    for i, q in enumerate(view.q):
        targets = robot.tool_point_positions(q)
        for k in range(3):
            path = f"/meshcat/robocal/beams/e{i:02d}/s0_t{k}"
            length = beams[path]["object"]["geometries"][0]["height"]
            axis, centre = T[path][:3, 1], T[path][:3, 3]
            np.testing.assert_allclose(centre - axis * length / 2, station, atol=1e-9)
            np.testing.assert_allclose(centre + axis * length / 2, targets[k], atol=1e-9)
            why = view.hidden_by[i][k]
            expected = BEAM_COLOURS["" if visible[i, 0, k] else
                                    BLOCKED if "blocked" in why else OUT_OF_VIEW]
            assert _colour(beams[path]) == expected
            colours[_colour(beams[path])] += 1
    assert colours[BEAM_COLOURS[""]] == summary.cell.beams_visible == int(visible.sum())
    blocked = sum("blocked" in (w or "") for row in view.hidden_by for w in row)
    assert colours[BEAM_COLOURS[BLOCKED]] == summary.cell.beams_blocked == blocked
    assert summary.cell.station_count == 1 and len(_objects(commands, "stations/s0/head")) == 1


def test_tour_runs_through_the_poses_in_order_from_home_and_back(scene):
    commands, summary, view = scene
    robot = view.robot
    T = _transforms(commands)
    assert summary.cell.tour_moves == 9  # home, 8 poses, home
    layout = cell_layout(view)
    stops = [np.array(HOME), *(view.q[i] for i in view.order), np.array(HOME)]
    pts = tour_points(robot, layout.legs)
    for j, move in enumerate(pts):
        np.testing.assert_allclose(move[0], robot.tool_point_positions(stops[j])[0], atol=1e-12)
        np.testing.assert_allclose(move[-1], robot.tool_point_positions(stops[j + 1])[0],
                                   atol=1e-12)
        first = T[f"/meshcat/robocal/tour/m{j:02d}/s000"]
        length = _objects(commands, f"tour/m{j:02d}/s000")[
            f"/meshcat/robocal/tour/m{j:02d}/s000"]["object"]["geometries"][0]["height"]
        np.testing.assert_allclose(first[:3, 3] - first[:3, 1] * length / 2, move[0], atol=1e-9)
    np.testing.assert_allclose(T["/meshcat/robocal/tour/home/marker"][:3, 3],
                               robot.tool_point_positions(np.array(HOME))[0], atol=1e-12)
    # experiment labels count from 1, as the measurement sheet and the robot program do
    labels = _objects(commands, "labels")
    assert sorted(c["object"]["textures"][0]["text"] for c in labels.values()) == sorted(
        str(i + 1) for i in range(8))


def test_header_and_table_follow_the_plan(plan_path):
    text, summary = report_text(plan_path)
    view = read_plan(plan_path)
    assert "collision clearance</th><td>50 mm required (obstacles: fixture table, panel, column" \
        in text
    i = int(np.argmin(view.clearance))
    assert (f"{1000 * view.clearance[i]:.4g} mm at experiment {i + 1}, "
            f"{view.clearance_pair[i]}") in text
    body = re.search(r'<table id="robocal-table">.*?<tbody>(.*?)</tbody>', text, re.S).group(1)
    rows = re.findall(r"<tr>(.*?)</tr>", body)
    assert len(rows) == 8
    for j, row in enumerate(rows):
        cells = re.findall(r"<td[^>]*>(.*?)</td>", row)
        i = view.order[j]
        assert cells[:2] == [str(j + 1), str(i + 1)]
        # KUKA counts A1..A6 like the URDF (sign 1, offset 0): degrees of q
        np.testing.assert_allclose([float(c) for c in cells[2:8]], np.degrees(view.q[i]),
                                   atol=0.006)
        f = view.wrench_world[i, :3]
        assert f[:2].tolist() == [0.0, 0.0] and f[2] < 0
        assert cells[8].startswith(f"{np.linalg.norm(f):.0f} N down")
        seen = int(np.sum(view.visible[i]))
        lost = [f"<small>{k + 1}: " for k in range(3) if not view.visible[i][k]]
        assert cells[9].startswith(f"{seen}/3") and all(x in cells[9] for x in lost)
        assert cells[9].count("<small>") == 3 - seen
        assert cells[10] == (f"{1000 * view.clearance[i]:.0f} mm<br><small>"
                             f"{view.clearance_pair[i]}</small>")
    assert "<small>50 N·m (+1.00, +0.00, +0.00)</small>" not in text  # +x is said in words
    assert "<small>50 N·m +x</small>" in rows[view.order.index(1)]  # the moment of experiment 1
    steps = json.loads(re.search(r"var robocalSteps = (\{.*?\});\n", text).group(1))
    assert steps["order"] == list(view.order)
    # the tour's time: synchronous PTP moves at the controller's axis speeds, home and back
    from robocal.program.controller import controller_for
    from robocal.program.transitions import travel_times

    robot = view.load_robot()
    stops = np.array([HOME, *(view.q[i] for i in view.order), HOME])
    times = travel_times(stops, controller_for(robot).max_speed)
    total = sum(times[j, j + 1] for j in range(len(stops) - 1))
    assert f"; {total:.1f} s of travel at full axis speed" in text


# -- rendered in Chromium ------------------------------------------------------------------------
def _chromium(args: list[str], profile: Path, timeout: int = 120) -> subprocess.CompletedProcess:
    from test_viz import _find_chromium

    cmd = [_find_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={profile}", "--use-gl=angle",
           "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--window-size=1280,800",
           *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


_PROBE = """<pre id="probe"></pre><script>
(function () {
  var out = {};
  [0, 4].forEach(function (j) {
    robocalShow(j);
    var exp = robocalSteps.order[j], state = {shown: [], beams: [], robot: []};
    for (var i = 0; i < robocalSteps.colours.length; i++) {
      var p = "e" + (i < 10 ? "0" : "") + i;
      if (viewer.scene_tree.find(["meshcat", "robocal", "forces", p]).object.visible)
        state.shown.push(i);
      if (viewer.scene_tree.find(["meshcat", "robocal", "beams", p]).object.visible)
        state.beams.push(i);
    }
    robocalSteps.paths.forEach(function (path) {
      var o = viewer.scene_tree.find(path.split("/").filter(function (s) { return s; })).object;
      o.updateMatrix();
      state.robot.push(Array.from(o.matrix.elements));
    });
    state.current = document.querySelector("#robocal-table tr.current td").textContent;
    state.text = document.getElementById("robocal-step-text").textContent;
    out[j] = state;
  });
  document.getElementById("probe").textContent = JSON.stringify(out);
})();
</script>"""


def test_pose_control_switches_the_shown_pose(plan_path, tmp_path):
    """In Chromium: robocalShow(j) shows only experiment order[j] and puts the robot there."""
    text, _ = report_text(plan_path)
    page = tmp_path / "probe.html"
    page.write_text(text.replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    run = _chromium(["--dump-dom", "--virtual-time-budget=2000", page.as_uri()],
                    tmp_path / "profile")
    found = re.search(r'<pre id="probe">(.*?)</pre>', run.stdout, re.S)
    assert found and found.group(1), f"no probe output: {run.stderr[-1500:]}"
    state = json.loads(found.group(1).replace("&quot;", '"'))
    view = read_plan(plan_path)
    from robocal.viz.ghosts import robot_placements
    from robocal.viz.robot_geometry import robot_geometry

    robot = view.load_robot()
    geometry = robot_geometry(robot)
    for j in (0, 4):
        exp = view.order[j]
        s = state[str(j)]
        assert s["shown"] == [exp] and s["beams"] == [exp]
        assert s["current"] == str(j + 1)
        assert s["text"] == f"pose {j + 1} of 8: experiment {exp + 1}"
        _, poses = robot_placements(geometry, [robot.to_pinocchio(view.q[exp])])
        np.testing.assert_allclose(np.array(s["robot"]), poses[0], atol=1e-5)  # float32


def test_report_renders_the_cell_in_chromium(plan_path, tmp_path):
    from test_viz import _colourful, _screenshot

    html = tmp_path / "cell.html"
    summary = export_html(plan_path, html)
    image = _screenshot(html.as_uri() + "#pose=1", tmp_path / "one.png", tmp_path / "p1")
    scene = image[:, 660:]
    assert 0.005 < _colourful(scene).mean() < 0.4
    green = (scene[..., 1] > 0.45) & (scene[..., 0] < 0.3) & (scene[..., 2] < 0.45)
    assert green.sum() > 30, "no visible beam (green) rendered"
    panel = image[:, :630]
    assert (panel.mean(axis=2) < 0.4).mean() > 0.01, "panel text missing"
    assert summary.cell.obstacle_count == 3
    other = _screenshot(html.as_uri() + "#pose=5", tmp_path / "five.png", tmp_path / "p5")
    changed = np.abs(other[:, 660:] - scene).max(axis=2) > 0.1
    assert changed.mean() > 0.002, "pose 5 looks like pose 1"


def test_mesh_obstacles_and_two_stations(tmp_path):
    """A mesh obstacle is drawn from its file with its scale; every station gets its beams."""
    import trimesh

    from robocal.cell import LineOfSight, TrackerStation, make_obstacle

    mesh = tmp_path / "fixture.stl"
    trimesh.creation.box(extents=[400.0, 300.0, 200.0]).export(mesh)  # a CAD file in mm
    fixture = make_obstacle("mesh", 0.001, [1.0, 1.5, 0.1], rpy=[0.0, 0.0, 0.5], name="fixture",
                            file=mesh)
    data = cell_plan()
    robot = robocal.load_robot("kuka_kr270_r2700", tool_points=TOOL_POINTS)
    stations = (TrackerStation((3.5, -1.5, 1.5), name="front"),
                TrackerStation((-2.0, 3.0, 1.2), name="side"))
    los = LineOfSight(stations, NORMALS, (fixture,))
    q = np.array([e["q"] for e in data["experiments"]])
    v = los.check(robot, q)
    for i, e in enumerate(data["experiments"]):
        e.update(visible=v.visible[i].ravel().tolist(), hidden_by=v.hidden_by(i),
                 tracker_distance=v.distance[i].ravel().tolist(),
                 incidence_angle=v.incidence_angle[i].ravel().tolist())
    data["constraints"] = [{"name": "collision", "clearance": 0.0,
                            "obstacles": [fixture.describe()]}]
    data["tracker"] = los.describe()
    recorder, summary, view, _ = record_scene(data, animate=False)
    commands = recorder.commands()
    (obj,) = _objects(commands, "obstacles").values()
    assert obj["object"]["geometries"][0]["format"] == "stl"
    T = _transforms(commands)["/meshcat/robocal/obstacles/o00"]
    np.testing.assert_allclose(T, fixture.placement.homogeneous @ np.diag([1e-3] * 3 + [1.0]),
                               atol=1e-12)
    beams = _objects(commands, "beams")
    assert len(beams) == 8 * 2 * 3 and summary.cell.station_count == 2
    for s in range(len(stations)):
        for i in range(8):
            for k in range(3):
                c = beams[f"/meshcat/robocal/beams/e{i:02d}/s{s}_t{k}"]
                assert (_colour(c) == BEAM_COLOURS[""]) == bool(v.visible[i, s, k])
    text, _ = report_text(data)
    first = data["order"][0]  # the first row: counts per station, named
    front, side = (int(v.visible[first, s].sum()) for s in (0, 1))
    cell = re.search(rf'<td class="text">(front {front}/3.*?)</td>', text).group(1)
    assert f"side {side}/3" in cell


def test_a_cell_plan_from_the_planner(tmp_path):
    """kr270_panel_drilling_cell.toml with a small search: the Plan in memory and its file draw the
    same cell, and the beams follow the planner's own visibility of each target."""
    from dataclasses import replace

    scenario = robocal.load_scenario(Path(__file__).parents[1] / "scripts" / "examples"
                                     / "kr270_panel_drilling_cell.toml")
    options = replace(scenario.options, candidates=32, force_directions=4, starts=1,
                      refine=False)
    plan = robocal.plan_experiments(scenario.problem, options)
    path = tmp_path / "cell.json"
    robocal.write_plan(plan, path)
    _, from_plan, view, _ = record_scene(plan, animate=False)
    _, from_file, _, _ = record_scene(path, animate=False)
    assert from_plan == from_file
    seen = plan.evaluation.cell.visibility.visible
    assert from_file.cell.beams_visible == int(seen.sum())
    assert (from_file.cell.beams_visible + from_file.cell.beams_blocked
            + from_file.cell.beams_out_of_view) == seen.size
    assert from_file.cell.obstacle_count == 2 and from_file.cell.station_count == 1
    assert from_file.cell.tour_moves == len(plan.q) + 1  # home, every pose, home
    assert from_file.required_clearance_m == pytest.approx(0.05)


def test_hung_weights_are_what_the_table_says_to_hang():
    data = cell_plan()
    masses = [0.0, 50.0, 100.0, 50.0, 0.0, 100.0, 50.0, 100.0]
    data["loads"] = {"kind": "weights", "masses": [50.0, 100.0], "load_com": [0.0, 0.0, 0.1]}
    for e, m in zip(data["experiments"], masses, strict=True):
        e["mass"] = m
        e["wrench"] = [0.0, 0.0, -9.81 * m, 0.0, 0.0, 0.0]
    text, _ = report_text(data)
    body = re.search(r"<tbody>(.*?)</tbody>", text, re.S).group(1)
    loads = [re.findall(r'<td class="text">(.*?)</td>', row)[0]
             for row in re.findall(r"<tr>(.*?)</tr>", body)]
    assert loads == [f"hang {masses[i]:g} kg" if masses[i] else "none" for i in data["order"]]
