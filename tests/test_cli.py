"""The command line, called as ``main([...])``: plan files hold the documented keys and reproduce
their predictions, user mistakes give one error line and exit status 2."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from problems import EXAMPLES

from robocal.cli import main
from robocal.criteria import CRITERIA
from robocal.evaluation import evaluate
from robocal.planning import bound as bound_module
from robocal.scenario import load_scenario

SMALL = "[planner]\ncandidates = 32\nforce_directions = 8\n"

TOP_KEYS = {"format", "robocal_version", "robot", "model", "measurement", "sigma", "sigma_rot",
            "criterion", "seed", "force_max", "parameters", "dropped_parameters", "constraints",
            "experiments", "test_poses", "predicted", "lower_bound", "criteria", "search",
            "gravity", "warnings", "order", "home", "unmodelled_error", "accuracy_floor"}


def _small_scenario(folder):
    """The paper's five-experiment scenario with a small candidate pool, written to folder."""
    text = (EXAMPLES / "paper_2r_five.toml").read_text()
    text = re.sub(r"\[planner\]\n(.+\n)+", SMALL, text)
    assert "candidates = 32" in text
    path = folder / "paper.toml"
    path.write_text(text)
    return path


@pytest.fixture
def scenario(tmp_path):
    """The small scenario in the test's own folder (tests may edit it)."""
    return _small_scenario(tmp_path)


@pytest.fixture(scope="module")
def planned(tmp_path_factory, cli):
    """(plan file, its run's stdout and stderr) of ``robocal plan`` on the small scenario, planned
    once for the tests of this file that read it (none writes it)."""
    scenario = _small_scenario(tmp_path_factory.mktemp("planned"))
    out = scenario.with_name("paper.plan.json")
    status, stdout, stderr = cli(["plan", scenario, "-q"], inputs=[scenario])
    assert status == 0, stderr  # default output: SCENARIO.plan.json
    return out, SimpleNamespace(out=stdout, err=stderr)


def _user_error(capsys, argv) -> str:
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 2, (rc, cap)
    lines = cap.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("robocal: error: "), cap.err
    assert "Traceback" not in cap.err
    return lines[0]


def test_plan_writes_the_documented_file(planned):
    out, cap = planned
    data = json.loads(out.read_text())
    assert set(data) == TOP_KEYS
    assert data["format"] == "robocal.plan/1"
    assert set(data["robot"]) == {"source", "tool_frame", "tool_points", "joint_names"}
    assert data["robot"]["joint_names"] == ["joint1", "joint2"]
    assert (data["model"], data["measurement"], data["criterion"]) == ("elastostatic", "position",
                                                                      "test-pose")
    assert data["sigma"] == 1e-4 and data["sigma_rot"] is None and data["force_max"] == 100.0
    assert data["parameters"] == ["joint1.k", "joint2.k"]
    assert data["constraints"] == []  # the paper's arm has no [cell]
    exps = data["experiments"]
    assert len(exps) == 5
    for e in exps:
        assert set(e) == {"q", "wrench", "margins"} and len(e["q"]) == 2 and len(e["wrench"]) == 6
        assert e["margins"] == {}
        assert np.linalg.norm(e["wrench"][:3]) <= 100.0 * (1 + 1e-12)
    assert len(data["test_poses"]) == 61
    pred = data["predicted"]
    rms, cov = np.array(pred["rms_error"]), np.array(pred["covariance"])
    assert rms.shape == (61,) and cov.shape == (61, 3, 3)
    np.testing.assert_allclose(np.trace(cov, axis1=1, axis2=2), rms**2, rtol=1e-12)
    np.testing.assert_allclose(cov, cov.transpose(0, 2, 1), rtol=1e-12, atol=0)
    assert pred["max_rms_error"] == rms.max()
    assert data["criteria"]["max_rms_error"] == rms.max()
    assert data["criteria"]["test-pose"] == pytest.approx(rms.max() ** 2, rel=1e-12)
    lb = data["lower_bound"]
    assert set(lb) == {"max_rms_error", "gap", "gap_eta", "relaxed_max_rms_error",
                       "below_pool_bound", "note"}
    assert lb["gap"] == pytest.approx(rms.max() / lb["max_rms_error"] - 1, rel=1e-9)
    assert lb["below_pool_bound"] == (lb["gap"] < 0)
    assert set(data["search"]) == {"pool_size", "starts", "sweeps", "refined", "refine_gain",
                                   "interrupted", "pool", "optimal", "optimality_note"}
    assert data["search"]["pool"] == "sobol"
    assert data["search"]["optimal"] is False  # 256 candidates: no proof attempted
    assert data["unmodelled_error"] == 0.0 and data["accuracy_floor"] == 0.0
    np.testing.assert_array_equal(pred["noise_rms_error"], rms)  # nothing unmodelled assumed
    np.testing.assert_array_equal(pred["unmodelled_rms_error"], 0.0)
    assert lb["note"] == "certified: no design drawn from the candidate pool can do better" or (
        lb["below_pool_bound"] and "below the bound of the candidate pool" in lb["note"])
    assert data["search"]["pool_size"] == 32 * 8 and data["search"]["interrupted"] is False
    # the summary prints millimetres
    assert f"max {rms.max() * 1e3:.4f} mm" in cap.out
    assert f"plan written to {out}" in cap.out
    assert cap.err == ""


def test_plan_file_reproduces_its_predictions(scenario, planned):
    """eq. (12) recomputed from the file's experiments and test poses alone."""
    data = json.loads(planned[0].read_text())
    s = load_scenario(scenario)
    q = np.array([e["q"] for e in data["experiments"]])
    w = np.array([e["wrench"] for e in data["experiments"]])
    tq = np.array([t["q"] for t in data["test_poses"]])
    tw = np.array([t["wrench"] for t in data["test_poses"]])
    np.testing.assert_array_equal(tq, s.problem.test_q)
    ev = evaluate(s.problem.model, q, w, tq, tw, data["sigma"])
    np.testing.assert_allclose(ev.rms_error, data["predicted"]["rms_error"], rtol=1e-12)
    pos = np.array([t["position"] for t in data["test_poses"]])
    np.testing.assert_allclose(pos[:, :2], np.stack([np.linspace(-0.6, 0.6, 61),
                                                     np.full(61, 0.4)], axis=1), atol=1e-9)


def test_evaluate_reproduces_the_plan(scenario, planned, capsys):
    data = json.loads(planned[0].read_text())
    assert main(["evaluate", str(scenario), str(planned[0])]) == 0
    out = capsys.readouterr().out
    assert f"max RMS position error   {data['predicted']['max_rms_error'] * 1e3:.4f} mm" in out
    assert f"test-pose                {data['criteria']['test-pose']:.6g} m^2" in out
    assert f"D                        {data['criteria']['D']:.6g}" in out
    for key, value in data["criteria"].items():  # every measure of the plan, as in the file
        if key != "max_rms_error":
            assert f"  {key:<24} {value:.6g}" in out
    assert "warning: experiment" not in out and "exceed force_max" not in out


def test_plan_twice_gives_the_same_bytes(scenario, planned, capsys):
    again = scenario.with_name("again.json")
    assert main(["plan", str(scenario), "-o", str(again)]) == 0  # with the progress callback
    capsys.readouterr()
    assert again.read_bytes() == planned[0].read_bytes()


def test_plan_file_is_the_plan_dictionary(scenario, planned):
    """The written bytes parse back to plan_to_dict of the same plan made in Python."""
    from robocal.plan_file import plan_to_dict
    from robocal.planning.planner import plan_experiments

    s = load_scenario(scenario)
    plan = plan_experiments(s.problem, s.options)
    data = plan_to_dict(plan, s.robot_source)
    assert json.loads(planned[0].read_text()) == data
    assert plan_to_dict(plan) == data  # robot.source


def test_dumps_plan_keeps_strings():
    from robocal.plan_file import dumps_plan

    data = {"format": "robocal.plan/1",
            "robot": {"source": "/robots/arm[v2,final]/arm.urdf", "tool_points": [[0.0, 0.1]]}}
    assert json.loads(dumps_plan(data)) == data


HAND = {"format": "robocal.plan/1", "robot": {"source": "planar2r"},
        "experiments": [{"q": [0.3, 1.2], "wrench": [0, 100, 0, 0, 0, 0]},
                        {"q": [0.9, -1.0], "wrench": [100, 0, 0, 0, 0, 0]}]}


def _write_json(tmp_path, data, name="hand.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_evaluate_hand_written_plan(scenario, tmp_path, capsys):
    path = _write_json(tmp_path, HAND)
    assert main(["evaluate", str(scenario), str(path)]) == 0
    out = capsys.readouterr().out
    s = load_scenario(scenario)
    q = [e["q"] for e in HAND["experiments"]]
    w = [e["wrench"] for e in HAND["experiments"]]
    pb = s.problem
    ev = evaluate(pb.model, q, w, pb.test_q, pb.test_wrench_world, pb.sigma)
    assert out.startswith(f"2 experiments of {path} on planar2r, elastostatic calibration, "
                          "sigma = 0.1 mm, 61 test poses")
    assert f"max RMS position error   {ev.max_rms_error * 1e3:.4f} mm" in out
    assert f"mean RMS position error  {np.mean(ev.rms_error) * 1e3:.4f} mm" in out


def test_evaluate_warns_about_forces_above_force_max(scenario, tmp_path, capsys):
    data = json.loads(json.dumps(HAND))
    data["experiments"][0]["wrench"] = [0, 250, 0, 0, 0, 0]
    assert main(["evaluate", str(scenario), str(_write_json(tmp_path, data))]) == 0
    assert "warning: forces up to 250.0 N exceed force_max = 100 N" in capsys.readouterr().out


def test_compare_prints_both_criteria(scenario, capsys):
    assert main(["compare", str(scenario), "--criteria", "test-pose", "D", "test-pose-mean",
                 "-q"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines()[2:]}
    assert set(rows) == {"test-pose", "D", "test-pose-mean"}
    # test-pose-mean minimises the mean of eta: the smallest mean RMS error (to rounding), not max
    assert float(rows["test-pose-mean"][2]) <= min(float(rows["test-pose"][2]),
                                                   float(rows["D"][2])) + 5e-4  # mm rounding
    assert float(rows["test-pose-mean"][1]) >= float(rows["test-pose"][1])
    tp, d = float(rows["test-pose"][1]), float(rows["D"][1])
    assert rows["test-pose"][3] == "+0.0%"
    assert float(rows["D"][3].rstrip("%")) / 100 == pytest.approx(d / tp - 1, abs=2e-3)  # mm rounding
    assert d > tp  # test-pose planning wins on its own measure (paper: 0.055 vs 0.069 mm)
    assert tp <= 0.060


def test_robots_lists_the_registry(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    lines = {line.split()[0]: line.split() for line in out.splitlines()[1:]}
    assert lines["planar2r"][1] == "2" and lines["planar2r"][2] == "1.000"  # l1 + l2 = 1 m
    assert lines["ur10"][1] == "6"
    assert "unloadable" not in out


def test_interrupted_plan_exits_130(scenario, tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(bound_module, "relaxation_bound", interrupted)
    out = tmp_path / "cut.json"
    assert main(["plan", str(scenario), "-o", str(out), "-q"]) == 130
    cap = capsys.readouterr()
    assert "interrupted: this is the best plan found before Ctrl-C" in cap.out
    data = json.loads(out.read_text())
    assert data["search"]["interrupted"] is True and data["lower_bound"] is None


# -- user mistakes ------------------------------------------------------------------------------

def test_missing_scenario(tmp_path, capsys):
    line = _user_error(capsys, ["plan", str(tmp_path / "none.toml")])
    assert "does not exist" in line


def test_bad_toml(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nsource = 'planar2r'\n")
    assert "is not valid TOML" in _user_error(capsys, ["plan", str(bad)])


def test_unknown_robot(scenario, capsys):
    scenario.write_text(scenario.read_text().replace('"planar2r"', '"r2d2"'))
    line = _user_error(capsys, ["plan", str(scenario), "-q"])
    assert "unknown robot 'r2d2'" in line and "planar2r" in line


def test_plan_with_wrong_joint_count(scenario, tmp_path, capsys):
    data = json.loads(json.dumps(HAND))
    for e in data["experiments"]:
        e["q"] = e["q"] + [0.2]
    line = _user_error(capsys, ["evaluate", str(scenario), str(_write_json(tmp_path, data))])
    assert ("experiments[*].q hold 3 values, robot 'planar2r' has 2 chain joints "
            "['joint1', 'joint2']") in line
    data["experiments"][0]["q"] = [0.3, 1.2]  # ragged: one experiment with 3 values
    line = _user_error(capsys, ["evaluate", str(scenario), str(_write_json(tmp_path, data))])
    assert "experiments[1].q must have shape (2), got shape (3,)" in line
    data = json.loads(json.dumps(HAND))
    data["robot"]["joint_names"] = ["shoulder", "elbow"]
    line = _user_error(capsys, ["evaluate", str(scenario), str(_write_json(tmp_path, data))])
    assert "the plan's joints ['shoulder', 'elbow'] are not the scenario's ['joint1', 'joint2']" in line
    data["robot"]["joint_names"] = ["shoulder", "elbow", "wrist"]
    line = _user_error(capsys, ["evaluate", str(scenario), str(_write_json(tmp_path, data))])
    assert ("experiments[0].q must have shape (3) (one value per joint of robot.joint_names), "
            "got shape (2,)") in line


def test_plan_outside_joint_limits(scenario, tmp_path, capsys):
    data = json.loads(json.dumps(HAND))
    data["experiments"][0]["q"] = [4.0, 0.0]
    line = _user_error(capsys, ["evaluate", str(scenario), str(_write_json(tmp_path, data))])
    assert "experiments[0].q[0] = 4 is outside the limits of joint 'joint1'" in line


def test_wrong_format_string(scenario, tmp_path, capsys):
    data = dict(HAND, format="robocal.plan/2")
    line = _user_error(capsys, ["evaluate", str(scenario), str(_write_json(tmp_path, data))])
    assert "format must be 'robocal.plan/1', got 'robocal.plan/2'" in line


def test_missing_and_broken_plan_files(scenario, tmp_path, capsys):
    assert "does not exist" in _user_error(capsys, ["evaluate", str(scenario),
                                                    str(tmp_path / "none.json")])
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    assert "is not valid JSON" in _user_error(capsys, ["evaluate", str(scenario), str(broken)])
    data = {k: v for k, v in HAND.items() if k != "experiments"}
    line = _user_error(capsys, ["evaluate", str(scenario), str(_write_json(tmp_path, data))])
    assert "missing key 'experiments'" in line


def test_unidentifying_plan(scenario, tmp_path, capsys):
    """Without forces an elasto-static experiment measures nothing."""
    data = json.loads(json.dumps(HAND))
    for e in data["experiments"]:
        del e["wrench"]
    line = _user_error(capsys, ["evaluate", str(scenario), str(_write_json(tmp_path, data))])
    assert "do not identify 2 parameter(s)" in line


def test_too_few_experiments(scenario, capsys):
    """Geometric planar 2R: 11 parameters, 3 rows per experiment: at least 4 experiments."""
    text = scenario.read_text().replace('"elastostatic"', '"geometric"')
    scenario.write_text(text.replace("experiments = 5", "experiments = 3"))
    line = _user_error(capsys, ["plan", str(scenario), "-q"])
    assert "3 experiment(s) give 9 measurement rows for 11 parameters; use at least 4" in line


def test_unknown_criterion_in_compare(scenario, capsys):
    line = _user_error(capsys, ["compare", str(scenario), "--criteria", "T", "-q"])
    assert f"unknown criterion 'T'; valid: {', '.join(CRITERIA)}" in line
    assert list(CRITERIA)[:1] == ["test-pose"] and "D" in CRITERIA


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2
    assert "invalid choice: 'fly'" in capsys.readouterr().err


def test_python_m_robocal_help():
    res = subprocess.run([sys.executable, "-m", "robocal", "--help"], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    for command in ("plan", "evaluate", "compare", "robots"):
        assert command in res.stdout
    assert res.stdout.startswith("usage: robocal")


def test_plan_in_two_processes_writes_the_same_file(scenario, planned, tmp_path, capsys):
    """``-j 2`` runs the exchange starts in worker processes: same bytes as one process."""
    two = tmp_path / "two.json"
    assert main(["plan", str(scenario), "-o", str(two), "-q", "-j", "2"]) == 0
    assert planned[0].read_bytes() == two.read_bytes()  # one process
    capsys.readouterr()
    with pytest.raises(SystemExit) as err:
        main(["plan", str(scenario), "-j", "0"])
    assert err.value.code == 2
    assert "--jobs takes a whole number >= 1" in capsys.readouterr().err


def test_plan_into_a_missing_folder_fails_before_planning(scenario, tmp_path, capsys, monkeypatch):
    import robocal.planning.planner as planner

    def never(*args, **kwargs):
        raise AssertionError("planned although the output folder does not exist")

    monkeypatch.setattr(planner, "plan_experiments", never)
    line = _user_error(capsys, ["plan", str(scenario), "-o", str(tmp_path / "no" / "p.json")])
    assert "folder" in line and "does not exist" in line


def test_evaluate_view_and_plot_one_plan(scenario, planned, tmp_path, capsys):
    """The three commands that read a plan file accept the one ``robocal plan`` wrote."""
    from robocal import read_plan

    plan = read_plan(planned[0])
    assert main(["evaluate", str(scenario), str(planned[0])]) == 0
    assert f"{plan.experiment_count} experiments of {planned[0]}" in capsys.readouterr().out
    html, png = tmp_path / "plan.html", tmp_path / "plan.png"
    assert main(["view", str(planned[0]), "--html", str(html)]) == 0
    assert f"wrote {html}: 5 experiments, 61 test poses" in capsys.readouterr().out
    assert main(["plot", str(planned[0]), "-o", str(png)]) == 0
    assert "1 curve(s): test-pose, 5 exp." in capsys.readouterr().out
    assert png.read_bytes()[:4] == b"\x89PNG" and html.stat().st_size > 100_000


def test_view_and_plot_errors_are_one_line(tmp_path, capsys):
    hand = _write_json(tmp_path, HAND)
    line = _user_error(capsys, ["view", str(hand), "--html", str(tmp_path / "r.html")])
    assert "missing key 'test_poses'" in line
    line = _user_error(capsys, ["plot", str(tmp_path / "none.json"), "-o", str(tmp_path / "x.png")])
    assert "none.json does not exist" in line


def test_constraints_in_the_summary_and_evaluate(scenario, tmp_path, capsys):
    """The planar arm lies in z = 0: a floor 0.1 m below leaves a 0.1 m margin; a floor 0.5 m
    above makes every hand-written experiment violate it by 0.5 m."""
    text = scenario.read_text()
    scenario.write_text(text + "\n[cell]\nfloor_z = -0.3\nclearance = 0.2\n")
    out = tmp_path / "floor.json"
    assert main(["plan", str(scenario), "-o", str(out), "-q"]) == 0
    printed = capsys.readouterr().out
    assert ("constraint floor (joint origins and tool points at or above z = -0.1 m): smallest "
            "margin 0.1\n") in printed
    data = json.loads(out.read_text())
    assert data["constraints"] == [{"name": "floor", "z_min_world": pytest.approx(-0.1)}]
    assert all(e["margins"]["floor"] == pytest.approx(0.1, abs=1e-12) for e in data["experiments"])
    scenario.write_text(text + "\n[cell]\nfloor_z = 0.5\n")
    assert main(["evaluate", str(scenario), str(_write_json(tmp_path, HAND))]) == 0
    assert ("warning: experiment(s) 1, 2 violate the floor constraint (joint origins and tool "
            "points at or above z = 0.5 m); smallest margin -0.5") in capsys.readouterr().out


def test_plan_among_the_users_poses(scenario, tmp_path, capsys):
    """[planner] candidates_file: the experiments are the user's poses (not refined away), the
    file says so."""
    poses = [[-1.2, 1.5], [-0.4, 2.1], [0.3, 1.9], [0.8, -1.6], [1.5, 0.9], [2.2, -0.7],
             [-2.0, -1.1], [0.0, 1.0], [1.1, 2.3], [-0.9, -2.2]]
    (tmp_path / "poses.csv").write_text("# taught\njoint2, joint1\n"
                                        + "".join(f"{b}, {a}\n" for a, b in poses))
    text = scenario.read_text().replace("candidates = 32\n", 'candidates_file = "poses.csv"\n')
    scenario.write_text(text)
    out = tmp_path / "user.json"
    assert main(["plan", str(scenario), "-o", str(out), "-q"]) == 0
    printed = capsys.readouterr().out
    assert "5 experiments for criterion test-pose chosen among the user's candidate poses" in printed
    assert "certified lower bound over the user's candidate poses" in printed
    data = json.loads(out.read_text())
    assert data["search"]["pool"] == "user"
    assert "the user's candidate poses" in data["lower_bound"]["note"]
    assert {tuple(e["q"]) for e in data["experiments"]} <= {tuple(p) for p in poses}
