"""robocal.viz: plans in (file, PlanFile, Plan), the meshcat scene, the HTML report in real
Chromium, plots, CLI.

The plans are tests/data/viz_planar2r.json (the paper's 2-link arm, path A(-600, 400) to
B(600, 400) mm, 5 experiments) and tests/data/viz_ur10.json (3 tool points, a moment in one
experiment); tests/data/viz_make_plans.py regenerates them.
"""

from __future__ import annotations

import argparse
import base64
import copy
import json
import re
import shutil
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal import read_plan
from robocal.errors import InvalidInput, RobocalError, ScenarioError
from robocal.viz import add_plot_parser, add_view_parser, export_html, plot_errors
from robocal.viz.report import record_scene
from robocal.viz.shapes import nice_floor, nice_round

DATA = Path(__file__).parent / "data"
PLANAR = DATA / "viz_planar2r.json"
UR10 = DATA / "viz_ur10.json"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _plan_dict(path=PLANAR) -> dict:
    return json.loads(path.read_text())


def _objects(commands, prefix: str) -> dict[str, dict]:
    """set_object commands whose path starts with /meshcat/robocal/<prefix>, by path."""
    root = f"/meshcat/robocal/{prefix}"
    return {c["path"]: c for c in commands
            if c["type"] == "set_object" and c["path"].startswith(root)}


def _transforms(commands) -> dict[str, np.ndarray]:
    return {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in commands
            if c["type"] == "set_transform"}


def _groups(paths, depth: int) -> set[str]:
    """Distinct path prefixes of ``depth`` components after /meshcat/robocal."""
    return {"/".join(p.split("/")[3:3 + depth]) for p in paths}


@pytest.fixture(scope="module")
def planar_scene():
    recorder, summary, view, _ = record_scene(PLANAR)
    return recorder.commands(), summary, view


@pytest.fixture(scope="module")
def ur10_scene():
    recorder, summary, view, _ = record_scene(UR10)
    return recorder.commands(), summary, view


# -- importing -----------------------------------------------------------------------------------
def test_importing_robocal_loads_neither_meshcat_nor_matplotlib():
    code = ("import sys, robocal, robocal.viz; "
            "print([m for m in sys.modules if m.split('.')[0] in ('meshcat', 'matplotlib')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# -- reading plans -------------------------------------------------------------------------------
def test_read_plan_gives_si_arrays():
    view = read_plan(PLANAR)
    assert view.experiment_count == 5 and view.test_q.shape == (13, 2)
    assert view.label == "test-pose, 5 exp."
    assert view.max_rms_error == pytest.approx(view.rms_error.max())
    np.testing.assert_allclose(view.test_position_world[[0, -1], :2], [[-0.6, 0.4], [0.6, 0.4]],
                               atol=1e-12)
    # rms_error is sqrt(trace(covariance)) in the file
    np.testing.assert_allclose(np.sqrt(np.trace(view.covariance, axis1=1, axis2=2)),
                               view.rms_error, rtol=1e-12)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.update(format="robocal.scenario/1"), "format must be 'robocal.plan/1'"),
        (lambda d: d.pop("experiments"), "missing key 'experiments'"),
        (lambda d: d["robot"].pop("source"), "missing key 'robot.source'"),
        (lambda d: d["predicted"].pop("rms_error"), "missing key 'predicted.rms_error'"),
        (lambda d: d["experiments"][1].update(q=[0.1, 0.2, 0.3]),
         r"experiments\[1\].q must have shape \(2\)"),
        (lambda d: d["test_poses"][0].update(wrench=[0, 1]), r"test_poses\[0\].wrench"),
        (lambda d: d["predicted"].update(rms_error=[1e-4]), r"predicted.rms_error .* shape \(13\)"),
        (lambda d: d["predicted"].update(covariance=[[[1.0]]]), r"predicted.covariance"),
        (lambda d: d.update(experiments=[]), "experiments must be a non-empty list"),
        (lambda d: d["experiments"][0].update(q=[0.1, "x"]), "must hold numbers"),
        (lambda d: d["experiments"][0].update(q=[0.1, float("nan")]), "NaN"),
        (lambda d: d["lower_bound"].update(max_rms_error="small"), "must be a finite number"),
        (lambda d: d.update(criteria=[1, 2]), "criteria must be an object"),
        (lambda d: d["criteria"].update(D="big"), "criteria.D must be a finite number"),
    ],
)
def test_malformed_plans_raise_scenario_error(edit, match):
    data = copy.deepcopy(_plan_dict())
    edit(data)
    with pytest.raises(ScenarioError, match=match):
        read_plan(data)


def test_unreadable_and_non_json_files(tmp_path):
    with pytest.raises(ScenarioError, match="plan file .*missing.json does not exist"):
        read_plan(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "robocal.plan/1", ')
    with pytest.raises(ScenarioError, match=r"bad.json is not valid JSON: .* line 1"):
        read_plan(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(ScenarioError, match="the plan must be a JSON object, got list"):
        read_plan(bad)
    with pytest.raises(ScenarioError, match="must be a path .* or its dict, got int"):
        read_plan(3)
    assert issubclass(ScenarioError, RobocalError)


def test_plan_joints_must_match_the_robot(tmp_path):
    data = _plan_dict()
    data["robot"]["joint_names"] = ["joint2", "joint1"]
    with pytest.raises(ScenarioError, match=r"joint_names \['joint2', 'joint1'\] do not match the "
                       r"robot's \['joint1', 'joint2'\]"):
        read_plan(data).load_robot()
    with pytest.raises(ScenarioError, match="joint_names .* do not match"):
        export_html(data, tmp_path / "unused.html")
    data = _plan_dict()
    data["robot"]["source"] = "no_such_robot"
    with pytest.raises(robocal.RobotNotFound):
        export_html(data, tmp_path / "unused.html")
    assert not list(tmp_path.iterdir())


# -- the scene -----------------------------------------------------------------------------------
def test_nice_scales():
    assert [nice_floor(x) for x in (950.0, 3.3, 1.0, 0.00016)] == [500.0, 2.0, 1.0, 0.0001]
    assert [nice_round(x) for x in (950.0, 3.3, 1.4, 0.00016)] == [1000.0, 5.0, 1.0, 0.0002]


@pytest.mark.parametrize("which", ["planar", "ur10"])
def test_scene_holds_one_ghost_arrow_and_point_set_per_experiment(which, planar_scene, ur10_scene):
    commands, summary, view = planar_scene if which == "planar" else ur10_scene
    m, t, k = view.experiment_count, view.test_pose_count, view.robot.tool_points.shape[0]
    np.testing.assert_array_equal(view.robot.tool_points, view.tool_points)  # the plan's points
    ghosts = _objects(commands, "experiments")
    assert _groups(ghosts, 2) == {f"experiments/e{i:02d}" for i in range(m)}
    forces = _objects(commands, "forces")
    n_forces = int(np.count_nonzero(np.linalg.norm(view.wrench_world[:, :3], axis=1)))
    assert len(_groups(forces, 2)) == n_forces and len(forces) == 2 * n_forces  # shaft + head
    assert len(_objects(commands, "tool_points")) == m * k
    labels = _objects(commands, "labels")
    assert [c["object"]["textures"][0]["text"] for c in labels.values()] == [
        str(i + 1) for i in range(m)]  # from 1, as the measurement sheet and robot program
    assert len(_objects(commands, "path/nodes")) == t
    assert len(_objects(commands, "path/tube")) == t - 1
    assert len(_objects(commands, "path/line")) == 1
    assert len(_objects(commands, "ellipsoids")) == t
    from robocal.viz.robot_geometry import robot_geometry

    geometry = robot_geometry(view.robot)
    robot = _objects(commands, "robot/visuals")
    assert len(robot) == geometry.visual_model.ngeoms
    ghost_geoms = (geometry.visual_model if summary.ghost_geometry == "visual"
                   else geometry.collision_model).ngeoms
    assert all(len(_objects(commands, f"experiments/e{i:02d}/")) == ghost_geoms for i in range(m))
    animation = [c for c in commands if c["type"] == "set_animation"]
    assert len(animation) == 1
    assert {a["path"] for a in animation[0]["animations"]} == set(robot)
    keys = animation[0]["animations"][0]["clip"]["tracks"][0]["keys"]
    assert len(keys) == 2 * m  # arrive and hold at each experiment
    assert summary.experiment_count == m and summary.test_pose_count == t


def test_planar_scene_geometry_matches_kinematics(planar_scene):
    commands, summary, view = planar_scene
    robot = view.robot
    T = _transforms(commands)
    experiments = zip(view.q, view.wrench_world, strict=True)
    for i, (q, w) in enumerate(experiments):
        p = robot.tool_point_positions(q)[0]
        # measured tool point sphere at the working point
        np.testing.assert_allclose(T[f"/meshcat/robocal/tool_points/e{i:02d}/p0"][:3, 3], p,
                                   atol=1e-12)
        # ghost of the tool link sits at the tool frame
        tool = [path for path in T if path.startswith(f"/meshcat/robocal/experiments/e{i:02d}/")
                and "tool" in path.rsplit("/", 1)[-1]]
        assert len(tool) == 1
        np.testing.assert_allclose(T[tool[0]][:3, 3], p, atol=1e-12)
        # the arrow starts at the working point and ends at p + F * scale
        f = w[:3]
        d = f / np.linalg.norm(f)
        head = _objects(commands, f"forces/e{i:02d}/head")[f"/meshcat/robocal/forces/e{i:02d}/head"]
        height = head["object"]["geometries"][0]["height"]
        tip = T[f"/meshcat/robocal/forces/e{i:02d}/head"][:3, 3] + d * height / 2
        np.testing.assert_allclose(tip, p + f * summary.force_scale_m_per_n, atol=1e-12)
        np.testing.assert_allclose(T[f"/meshcat/robocal/forces/e{i:02d}/head"][:3, 1], d,
                                   atol=1e-12)
    # 100 N at 5 mm/N: half a metre on a 1 m arm
    assert summary.force_scale_m_per_n == 0.005
    assert summary.moment_scale_m_per_nm is None
    # the path nodes are the test positions; colours run from low (purple) to high (yellow)
    for j, pos in enumerate(view.test_position_world):
        np.testing.assert_allclose(T[f"/meshcat/robocal/path/nodes/t{j:03d}"][:3, 3], pos)
    nodes = _objects(commands, "path/nodes")
    colours = {j: nodes[f"/meshcat/robocal/path/nodes/t{j:03d}"]["object"]["materials"][0]["color"]
               for j in range(view.test_pose_count)}
    lo, hi = int(np.argmin(view.rms_error)), int(np.argmax(view.rms_error))
    assert colours[lo] == 0x440154 and colours[hi] == 0xFDE725  # viridis ends
    assert summary.error_range_mm == pytest.approx(
        (1000 * view.rms_error.min(), 1000 * view.rms_error.max()))


def test_ellipsoids_are_the_magnified_covariance(ur10_scene):
    commands, summary, view = ur10_scene
    T = _transforms(commands)
    mag = summary.ellipsoid_magnification
    eig = [np.linalg.eigh(C) for C in view.covariance]
    largest = max(np.sqrt(w.max()) for w, _ in eig)
    radii_max = []
    for j, (w, V) in enumerate(eig):
        path = f"/meshcat/robocal/ellipsoids/t{j:03d}"
        obj = _objects(commands, f"ellipsoids/t{j:03d}")[path]["object"]["object"]
        radii = np.diag(np.array(obj["matrix"]).reshape(4, 4).T)[:3]
        R = T[path][:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        # 1-sigma semi-axes times the magnification; flat axes are drawn 3 % of the largest
        expected = np.maximum(mag * np.sqrt(np.clip(w, 0, None)), 0.03 * mag * largest)
        np.testing.assert_allclose(R @ np.diag(radii**2) @ R.T, V @ np.diag(expected**2) @ V.T,
                                   atol=1e-9 * (mag * largest) ** 2)
        if expected.min() > 0.03 * mag * largest * 1.001:  # not floored: exactly mag^2 C
            np.testing.assert_allclose(R @ np.diag(radii**2) @ R.T, mag**2 * view.covariance[j],
                                       atol=1e-9 * (mag * largest) ** 2)
        np.testing.assert_allclose(T[path][:3, 3], view.test_position_world[j])
        radii_max.append(radii.max())
    assert 0.02 < max(radii_max) < 0.3  # "a few cm" on a 2-3 m scene
    assert mag == nice_round(mag)


def test_ur10_scene_draws_moments_and_collision_ghosts(ur10_scene):
    commands, summary, view = ur10_scene
    moments = _objects(commands, "moments")
    assert _groups(moments, 2) == {"moments/e02"}  # only experiment 2 has a moment
    assert summary.moment_scale_m_per_nm is not None
    assert summary.ghost_geometry == "collision"  # 8.7 MB of visual meshes per ghost is too much
    ghost = next(iter(_objects(commands, "experiments/e00").values()))
    material = ghost["object"]["materials"][0]
    assert material["transparent"] and material["opacity"] == pytest.approx(0.3)


def test_collada_ghosts_are_transparent():
    """Pinocchio draws .dae meshes with their own materials; ghosts must take the ghost colour."""
    import meshcat
    import pinocchio as pin

    from robocal.viz.ghosts import draw_ghosts
    from robocal.viz.recorder import SceneRecorder
    from robocal.viz.robot_geometry import RobotGeometry, robot_geometry

    robot = robocal.load_robot("ur10")
    g = robot_geometry(robot)
    recorder = SceneRecorder()
    used = draw_ghosts(meshcat.Visualizer(window=recorder),
                        RobotGeometry(g.model, g.visual_model, pin.GeometryModel()),
                        [pin.neutral(g.model)])
    assert used == "visual"
    objs = _objects(recorder.commands(), "experiments/e00")
    assert len(objs) == g.visual_model.ngeoms
    for c in objs.values():
        assert c["object"]["geometries"][0]["format"] == "dae"
        assert c["object"]["materials"][0]["opacity"] == pytest.approx(0.3)


def test_panda_geometry_is_reduced_like_the_robot():
    from robocal.viz.robot_geometry import robot_geometry

    robot = robocal.load_robot("panda")
    g = robot_geometry(robot)
    assert robot.locked_joints and tuple(g.model.names[1:]) == robot.joint_names
    assert g.visual_model.ngeoms > 0


# -- the HTML report ------------------------------------------------------------------------------
def _embedded_commands(html_text: str) -> list[dict]:
    import umsgpack

    array = re.search(r"var robocalCommands = \[(.*?)\];", html_text, re.S).group(1)
    blobs = re.findall(r'"([A-Za-z0-9+/=]+)"', array)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


@pytest.fixture(scope="module")
def planar_html(tmp_path_factory):
    path = tmp_path_factory.mktemp("report") / "report.html"
    summary = export_html(PLANAR, path)
    return path, summary


def test_html_report_is_self_contained_with_header(planar_html):
    path, summary = planar_html
    text = path.read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]+src=", text) and "<link" not in text  # opens offline
    for expected in ("planar2r", "elastostatic", "test-pose", "0.0848 mm", "0.08225 mm",
                     "gap 3 %", "<th>experiments</th><td>5</td>", "5 mm per N", "D 1, A 1,",
                     f"magnified x{summary.ellipsoid_magnification:g}"):
        assert expected in text, expected
    commands = _embedded_commands(text)
    assert _groups(_objects(commands, "experiments"), 2) == {f"experiments/e{i:02d}"
                                                            for i in range(5)}
    assert len(_groups(_objects(commands, "forces"), 2)) == 5
    assert len(_objects(commands, "path/nodes")) == 13
    assert not _objects(commands, "legend")  # the header holds the legend
    assert [p.name for p in path.parent.iterdir()] == ["report.html"]  # no temporary left


def _find_chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    pytest.skip("chromium not found on PATH: install Debian's chromium "
                "(apt-get install -y chromium) to render the HTML report")


def _screenshot(url: str, out: Path, profile: Path, budget_ms: int = 2000) -> np.ndarray:
    """A 1280x800 screenshot of url after budget_ms of virtual time (it stands still while the
    page and its meshes load; every report here is drawn after 200 ms)."""
    from matplotlib.image import imread

    cmd = [_find_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={profile}", "--use-gl=angle",
           "--use-angle=swiftshader", "--enable-unsafe-swiftshader", f"--screenshot={out}",
           "--window-size=1280,800", f"--virtual-time-budget={budget_ms}", url]
    for _ in range(2):  # headless Chromium rarely exits without a screenshot; try once more
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        if out.is_file():
            break
        shutil.rmtree(profile, ignore_errors=True)
    assert out.is_file(), (
        f"chromium wrote no screenshot (exit {run.returncode}): {run.stderr[-2000:]}"
    )
    assert out.read_bytes()[:8] == PNG_MAGIC
    return imread(out)[:, :, :3]


def _colourful(image: np.ndarray) -> np.ndarray:
    """Pixels with saturated colour: robot, ghosts, arrows, path (the background is grey)."""
    return (image.max(axis=2) - image.min(axis=2)) > 0.2


def _check_rendered_scene(image: np.ndarray, left: int) -> None:
    scene = image[:, left:]
    colourful = _colourful(scene)
    assert colourful.mean() > 0.005, f"canvas looks blank: {colourful.mean():.4%} coloured pixels"
    # meshcat's default background is a saturated blue gradient; ours is grey, so a mostly
    # colourful canvas means the scene commands did not run
    assert colourful.mean() < 0.3, "the robocal background is missing"
    red = (scene[..., 0] > 0.6) & (scene[..., 1] < 0.3) & (scene[..., 2] < 0.3)
    assert red.sum() > 100, "no force arrow (red) rendered"
    bins = {tuple(c) for c in (scene[colourful] * 4).astype(int)}
    assert len(bins) >= 6, f"only {len(bins)} colours: {sorted(bins)}"


def test_html_report_renders_in_chromium(planar_html, tmp_path):
    path, _ = planar_html
    image = _screenshot(path.as_uri(), tmp_path / "shot.png", tmp_path / "profile")
    assert image.shape == (800, 1280, 3)
    _check_rendered_scene(image, left=420)  # right of the header box
    header = image[20:200, 10:380]
    assert (header.mean(axis=2) < 0.3).mean() > 0.01, "header text missing"


def test_ur10_report_renders_meshes_in_chromium(tmp_path):
    html = tmp_path / "ur10.html"
    export_html(UR10, html)
    image = _screenshot(html.as_uri(), tmp_path / "shot.png", tmp_path / "profile")
    assert image.shape == (800, 1280, 3)
    _check_rendered_scene(image, left=420)  # asserts: not blank, our background, arrows, colours


def test_live_view_serves_on_loopback_and_renders(tmp_path):
    from robocal.viz import show_plan

    live = show_plan(PLANAR, open_browser=False)
    try:
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", live.url)
        with urllib.request.urlopen(live.url, timeout=10) as page:
            assert b"meshcat" in page.read().lower()
        if shutil.which("chromium") or shutil.which("chromium-browser"):
            # a live page (websocket to the server): the original 8 s of virtual time; 2 s hung
            # Chromium once in six runs here (timeout 120 s)
            image = _screenshot(live.url, tmp_path / "live.png", tmp_path / "profile",
                                budget_ms=8000)
            _check_rendered_scene(image, left=0)
    finally:
        live.close()
    assert live.process.poll() is not None


# -- plots ----------------------------------------------------------------------------------------
def test_plot_errors_draws_one_curve_per_plan(tmp_path):
    out = tmp_path / "errors.png"
    result = plot_errors([PLANAR, UR10], out)
    assert out.read_bytes()[:8] == PNG_MAGIC
    from matplotlib.image import imread

    assert imread(out).shape[:2] == (504, 840)
    assert [label for label, _, _ in result.curves] == ["test-pose, 5 exp.", "D, 4 exp."]
    ax = result.figure.axes[0]
    data_lines = [line for line in ax.get_lines() if line.get_marker() == "o"]
    assert len(data_lines) == 2
    assert [t.get_text() for t in ax.get_legend().get_texts()][:1] == ["test-pose, 5 exp."]
    label, x, y = result.curves[0]
    # the paper's path runs 1200 mm from A to B in 100 mm steps
    np.testing.assert_allclose(x, np.linspace(0.0, 1200.0, 13), atol=1e-9)
    np.testing.assert_allclose(y, 1000 * read_plan(PLANAR).rms_error)
    assert "mm" in ax.get_xlabel() and "mm" in ax.get_ylabel()
    assert [p.name for p in tmp_path.iterdir()] == ["errors.png"]


def test_plot_errors_by_index_and_errors(tmp_path):
    data = _plan_dict()
    for t in data["test_poses"]:
        del t["position"]
    result = plot_errors(data, None, x_axis="index")
    np.testing.assert_array_equal(result.curves[0][1], np.arange(13))
    with pytest.raises(InvalidInput, match="no test_poses.*position.*x_axis='index'"):
        plot_errors(data, None)
    with pytest.raises(InvalidInput, match="x_axis must be one of arclength, index"):
        plot_errors(PLANAR, None, x_axis="time")
    with pytest.raises(RobocalError, match="folder .* does not exist"):
        plot_errors(PLANAR, tmp_path / "no" / "errors.png")


# -- command line --------------------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robocal")
    sub = parser.add_subparsers(dest="command", required=True)
    add_view_parser(sub)
    add_plot_parser(sub)
    return parser


def _run(argv) -> int:
    args = _parser().parse_args(argv)
    return args.func(args)


def test_cli_plot_and_view_html(tmp_path, capsys):
    out = tmp_path / "cmp.png"
    assert _run(["plot", str(PLANAR), "--compare", str(UR10), "-o", str(out)]) == 0
    assert "2 curve(s): test-pose, 5 exp.; D, 4 exp." in capsys.readouterr().out
    html = tmp_path / "r.html"
    assert _run(["view", str(PLANAR), "--html", str(html)]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {html}" in printed and "force arrows: 5 mm per N" in printed
    assert html.stat().st_size > 100_000


def test_cli_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "something/else"}))
    with pytest.raises(ScenarioError, match="format must be 'robocal.plan/1'"):
        _run(["view", str(bad), "--html", str(tmp_path / "r.html")])
    with pytest.raises(ScenarioError, match="plan file .*none.json does not exist"):
        _run(["plot", str(tmp_path / "none.json"), "-o", str(tmp_path / "x.png")])
    assert not (tmp_path / "r.html").exists() and not (tmp_path / "x.png").exists()
    with pytest.raises(SystemExit):
        _parser().parse_args(["plot", str(PLANAR)])  # -o is required
    assert "-o" in capsys.readouterr().err


def test_unloaded_single_experiment_plan(tmp_path):
    """A geometric plan: no wrenches, one experiment, no covariance, no lower bound."""
    data = _plan_dict()
    data.update(model="geometric", criterion="D", lower_bound=None)
    data["experiments"] = [{"q": [0.3, 1.9]}]
    for t in data["test_poses"]:
        t.pop("wrench")
    del data["predicted"]["covariance"]
    recorder, summary, view, _ = record_scene(data)
    commands = recorder.commands()
    assert summary.force_scale_m_per_n is None and summary.ellipsoid_magnification is None
    assert not _objects(commands, "forces") and not _objects(commands, "ellipsoids")
    assert len(_groups(_objects(commands, "experiments"), 2)) == 1
    assert not [c for c in commands if c["type"] == "set_animation"]
    assert summary.legend_lines()[0] == "no forces: every experiment is unloaded"
    html = tmp_path / "geo.html"
    export_html(data, html)
    text = html.read_text(encoding="utf-8")
    assert "none (only for the test-pose criterion)" in text and "none (unloaded" in text


def test_camera_looks_at_the_scene_centre(planar_scene):
    """meshcat's orbit controls look at the three.js origin: the scene is moved by -target."""
    commands, summary, _ = planar_scene
    T = _transforms(commands)
    target = np.array(summary.camera_target)
    for node in ("/meshcat", "/Grid", "/Axes"):
        np.testing.assert_allclose(T[node][:3, 3], -target)
    (camera,) = [c for c in commands if c["type"] == "set_property"
                 and c["path"] == "/Cameras/default/rotated/<object>"]
    offset = np.array(summary.camera_position) - target
    np.testing.assert_allclose(camera["value"], [offset[0], offset[2], -offset[1]])
    # the report frames the scene right of its header: the target is left of the robot base
    assert np.linalg.norm(target) > 0.1


def test_a_plan_written_by_the_planner(tmp_path):
    """The paper's 5-experiment example, planned by ``robocal plan``, then viewed and plotted."""
    scenario = Path(__file__).parents[1] / "scripts" / "examples" / "paper_2r_five.toml"
    if not scenario.is_file():
        pytest.skip(f"{scenario} is missing")
    from robocal.cli import main

    plan = tmp_path / "plan.json"
    assert main(["plan", str(scenario), "-o", str(plan), "-q"]) == 0
    view = read_plan(plan)
    html = tmp_path / "plan.html"
    assert main(["view", str(plan), "--html", str(html)]) == 0
    commands = _embedded_commands(html.read_text(encoding="utf-8"))
    assert len(_groups(_objects(commands, "experiments"), 2)) == view.experiment_count == 5
    assert len(_objects(commands, "path/nodes")) == view.test_pose_count
    assert main(["plot", str(plan), "-o", str(tmp_path / "plan.png")]) == 0
    # the paper: the maximum error along the path is reduced to 0.055 mm with five experiments
    assert view.max_rms_error * 1000 == pytest.approx(0.055, abs=0.002)


# -- the three kinds of input: a Plan, its PlanFile, the file written from it ---------------------
@pytest.fixture(scope="module")
def small_plan(tmp_path_factory):
    """The paper's five-experiment example with a small pool, as a Plan and as its file."""
    from dataclasses import replace

    from problems import EXAMPLES

    scenario = robocal.load_scenario(EXAMPLES / "paper_2r_five.toml")
    plan = robocal.plan_experiments(scenario.problem, replace(scenario.options, candidates=32,
                                                     force_directions=8))
    path = tmp_path_factory.mktemp("small") / "small.json"
    robocal.write_plan(plan, path)
    return plan, path


def test_views_take_a_plan_its_plan_file_or_its_file(small_plan, tmp_path, monkeypatch):
    """Same scene and same curve from each; a Plan brings its robot (nothing is loaded)."""
    from robocal.plan_reader import PlanFile

    plan, path = small_plan
    from_file = record_scene(path)
    monkeypatch.setattr("robocal.robot.load_robot", _no_loading)
    inputs = {"plan": plan, "plan_file": PlanFile.from_plan(plan), "path": path}
    scenes = {k: record_scene(v) if k != "path" else from_file for k, v in inputs.items()}
    reference = _without_uuids(scenes["path"][0])
    for kind, (recorder, summary, view, _) in scenes.items():
        assert _without_uuids(recorder) == reference, kind
        assert summary == scenes["path"][1], kind
        np.testing.assert_array_equal(view.q, plan.q)
        np.testing.assert_array_equal(view.test_q, plan.problem.test_q)
    assert scenes["plan"][2].robot is plan.problem.model.robot  # the plan's own robot, no copy
    curves = [plot_errors(v, None).curves[0] for v in inputs.values()]
    for label, x, y in curves:
        assert label == "test-pose, 5 exp."
        np.testing.assert_array_equal(y, 1000 * plan.evaluation.rms_error)
        np.testing.assert_array_equal(x, curves[0][1])
    export_html(plan, tmp_path / "plan.html")
    assert "test-pose" in (tmp_path / "plan.html").read_text(encoding="utf-8")


def _without_uuids(recorder) -> list[bytes]:
    """The recorded command bytes, with meshcat's random object ids blanked."""
    uuid = rb"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}"
    return [re.sub(uuid, b"id", blob) for blob in recorder.command_blobs()]


def _no_loading(*args, **kwargs):
    raise AssertionError("the robot was loaded again")


def test_a_hand_written_plan_is_not_drawable(tmp_path):
    data = {"format": "robocal.plan/1", "robot": {"source": "planar2r"},
            "experiments": [{"q": [0.3, 1.2]}]}
    with pytest.raises(ScenarioError, match="missing key 'test_poses': the views draw"):
        plot_errors(data, None)
    data["test_poses"] = [{"q": [0.3, 1.2]}]
    with pytest.raises(ScenarioError, match="missing key 'predicted'"):
        export_html(data, tmp_path / "r.html")
    assert not list(tmp_path.iterdir())
