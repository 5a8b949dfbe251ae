"""Identification from simulated tracker measurements: a known truth recovered, the plan's
prediction met, the tracker frame found, outliers named, cross-validation, the calibrated URDF."""

import json
import shutil
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import robocal
from robocal.cli import main
from robocal.identification import MeasurementFileError, write_measurements
from robocal.identification.cli import write_identification
from robocal.identification.identify import IdentificationError, identify
from robocal.identification.residuals import ResidualModel
from robocal.identification.simulate import perturbed_values, simulate_measurements
from robocal.measurements import Distance
from robocal.models import build_model

SIGMA = 3e-5
POINTS = [[0.0, 0.0, 0.0], [0.08, 0.0, -0.05], [0.0, 0.07, -0.05]]
TRACKER = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 2.0), np.array([3.0, -1.0, 0.5]))


def _experiments(robot, count, rng, force=1000.0):
    q = robot.random_configurations(count, rng)
    w = np.zeros((count, 6))
    f = rng.normal(size=(count, 3))
    w[:, :3] = force * f / np.linalg.norm(f, axis=1, keepdims=True)
    return q, w


@pytest.fixture(scope="module")
def kuka():
    """KR 270, combined model, a perturbed truth (~1 mm, 1 mrad, compliances +-20 %), 25
    experiments with 1000 N forces, 8 test poses."""
    robot = robocal.load_robot("kuka_kr270_r2700", tool_points=POINTS)
    model = build_model(robot, "combined", force=1000.0)
    rng = np.random.default_rng(0)
    truth = perturbed_values(model, rng)
    q, w = _experiments(robot, 25, rng)
    tq = robot.random_configurations(8, rng)
    tw = np.tile([0.0, 0.0, -300.0, 0.0, 0.0, 0.0], (8, 1))
    return dict(robot=robot, model=model, truth=truth, applied=model.apply(truth), q=q, w=w,
                tq=tq, tw=tw)


def _tracker_positions(applied, frame, q, w):
    """Working-point positions in the tracker frame."""
    p = applied.measure(q, w)[:, 0]
    return (p - frame.translation) @ frame.rotation


# -- residuals ------------------------------------------------------------------------------
@pytest.mark.parametrize("kind, measurement", [("combined", "position"), ("geometric", "pose"),
                                               ("elastostatic", "position"),
                                               ("elastostatic", "distance")])
def test_jacobian_matches_finite_differences(kuka, kind, measurement):
    robot = kuka["robot"]
    meas = Distance((2.0, 0.5, 0.3)) if measurement == "distance" else measurement
    model = build_model(robot, kind, meas, force=1000.0)
    rng = np.random.default_rng(1)
    q, w = _experiments(robot, 3, rng)
    truth = perturbed_values(model, rng)
    table = simulate_measurements(model.apply(truth), q, w, SIGMA, rng, TRACKER, 1e-5)
    frames = () if measurement == "distance" else (TRACKER * pin.exp6(rng.normal(size=6) * 1e-3),)
    R = ResidualModel(model, table, SIGMA, 1e-5, frames, tool_offsets=kind == "elastostatic")
    theta = np.concatenate([rng.normal(size=R.n_frame) * 1e-3, truth, rng.normal(size=R.n_tool) * 1e-4])
    f, J = R.evaluate(theta)
    for c in range(R.size):
        h = 1e-10 if R.groups[c] in ("rad/Nm", "m/N") else 1e-7
        e = np.zeros(R.size)
        e[c] = h
        fd = (R.evaluate(theta + e, jacobian=False)[0] - R.evaluate(theta - e, jacobian=False)[0]) / (2 * h)
        scale = np.abs(fd).max()
        # frame columns are exact; tool offsets neglect the moved load point's effect on the
        # deflection; model columns are B on the applied robot, first order in the errors
        tol = 1e-6 if c < R.n_frame else 2e-3 if c >= R.size - R.n_tool else 2e-2
        assert np.abs(J[:, c] - fd).max() <= tol * scale + 1e-9, R.names[c]


# -- recovering a known truth ---------------------------------------------------------------
def test_recovers_the_truth_and_meets_the_plans_prediction(kuka):
    """Monte Carlo over the noise: the parameters are within their std, and the error at the
    test poses (tracker frame: where the part is registered) matches the plan's eta."""
    m, truth, ap = kuka["model"], kuka["truth"], kuka["applied"]
    ev = robocal.evaluate(m, kuka["q"], kuka["w"], kuka["tq"], kuka["tw"], SIGMA)
    y_true = _tracker_positions(ap, TRACKER, kuka["tq"], kuka["tw"])
    rng = np.random.default_rng(7)
    err2, z2, pred = [], [], []
    for _ in range(16):
        table = simulate_measurements(ap, kuka["q"], kuka["w"], SIGMA, rng, TRACKER)
        res = identify(m, table, SIGMA, test_q=kuka["tq"], test_wrench_world=kuka["tw"],
                       cross_validate=False)
        y = _tracker_positions(res.applied, res.frames[0], kuka["tq"], kuka["tw"])
        err2.append(np.sum((y - y_true) ** 2, axis=1))
        pred.append(res.predicted_rms_error ** 2 / res.noise_ratio**2)
        est = {p.name: p for p in res.parameters}
        z2 += [((est[p.name].value - t) / est[p.name].std) ** 2
               for p, t in zip(m.parameters, truth) if p.name in est]
        comp = [(est[p.name].value, t) for p, t in zip(m.parameters, truth) if p.kind == "compliance"
                and p.name in est]
        assert comp and all(abs(v - t) < 0.1 * t for v, t in comp)  # the 20 % error is found
    ratio = np.mean(err2, axis=0).sum() / ev.eta.sum()
    assert 0.7 < ratio < 1.45, ratio  # 16 replications x 8 poses: about 12 % standard error
    assert 0.75 < np.mean(z2) < 1.3
    # the report's prediction is the plan's eta (same information, frame and base reparametrised)
    np.testing.assert_allclose(np.mean(pred, axis=0), ev.eta, rtol=0.02)


def test_tracker_frame_is_found_from_any_start(kuka):
    """No initial guess: the closed form starts the fit wherever the tracker stands."""
    rng = np.random.default_rng(11)
    m, ap = kuka["model"], kuka["applied"]
    for _ in range(3):
        frame = pin.SE3(pin.SE3.Random().rotation, rng.uniform(-8, 8, size=3))
        table = simulate_measurements(ap, kuka["q"], kuka["w"], SIGMA, rng, frame)
        res = identify(m, table, SIGMA, test_q=kuka["tq"], test_wrench_world=kuka["tw"],
                       cross_validate=False)
        y = _tracker_positions(res.applied, res.frames[0], kuka["tq"], kuka["tw"])
        y_true = _tracker_positions(ap, frame, kuka["tq"], kuka["tw"])
        assert np.max(np.linalg.norm(y - y_true, axis=1)) < 5 * res.predicted_max_rms_error
        # the frame itself up to the base frame error it absorbs (~1 mm, 1 mrad)
        delta = pin.log6(frame.inverse() * res.frames[0]).vector
        assert np.abs(delta).max() < 0.02
        assert res.after.rms < 2 * SIGMA < res.before.rms


def test_two_stations_each_get_their_frame(kuka):
    rng = np.random.default_rng(12)
    ap = kuka["applied"]
    other = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.1, -1.0), np.array([-2.0, 3.0, 0.2]))
    a = simulate_measurements(ap, kuka["q"][:13], kuka["w"][:13], SIGMA, rng, TRACKER)
    b = simulate_measurements(ap, kuka["q"][13:], kuka["w"][13:], SIGMA, rng, other,
                              experiment_ids=[str(i) for i in range(14, 26)])
    both = replace(a, experiment=a.experiment + b.experiment, repeat=np.r_[a.repeat, b.repeat],
                   station=("A",) * len(a) + ("B",) * len(b), q=np.r_[a.q, b.q],
                   wrench_world=np.r_[a.wrench_world, b.wrench_world],
                   target=np.r_[a.target, b.target],
                   position_tracker=np.r_[a.position_tracker, b.position_tracker],
                   line=np.zeros(len(a) + len(b)))
    res = identify(kuka["model"], both, SIGMA, cross_validate=False)
    assert res.stations == ("A", "B")
    # the relative placement of the two stations is what the data fix exactly
    rel = res.frames[0].inverse() * res.frames[1]
    true_rel = TRACKER.inverse() * other
    assert np.linalg.norm(rel.translation - true_rel.translation) < 2e-4
    assert res.after.rms < 2 * SIGMA


def test_planted_outliers_are_named(kuka):
    rng = np.random.default_rng(13)
    m, ap = kuka["model"], kuka["applied"]
    table = simulate_measurements(ap, kuka["q"], kuka["w"], SIGMA, rng, TRACKER, repeats=2)
    pos = np.array(table.position_tracker)
    # experiment 4, repeat 1, target 2: a reflector knocked by 0.6 mm
    knocked = [k for k in range(len(table)) if table.experiment[k] == "4" and table.repeat[k] == 1
               and table.target[k] == 2][0]
    pos[knocked] += [0.0, 6e-4, 0.0]
    # experiment 9, repeat 2: joint values mistyped (every target measured at the true pose)
    q = np.array(table.q)
    typo = [k for k in range(len(table)) if table.experiment[k] == "9" and table.repeat[k] == 2]
    q[typo, 3] += 0.01
    bad = replace(table, position_tracker=pos, q=q)
    for robust in (False, True):
        res = identify(m, bad, SIGMA, robust=robust, cross_validate=False)
        named = {(o.experiment, o.repeat, o.target): o for o in res.outliers}
        assert ("4", 1, 2) in named and "rigid tool" in named[("4", 1, 2)].reason
        assert {("9", 2, t) for t in range(3)} <= set(named)
        assert "joint values" in named[("9", 2, 0)].reason
        assert len(named) == 4, sorted(named)
    clean = identify(m, table, SIGMA, cross_validate=False)
    assert clean.outliers == ()
    # the robust fit is barely moved by the outliers, least squares is
    robust = identify(m, bad, SIGMA, robust=True, cross_validate=False)
    plain = identify(m, bad, SIGMA, cross_validate=False)
    d_robust = np.abs(robust.values - clean.values).max()
    d_plain = np.abs(plain.values - clean.values).max()
    assert d_robust < 0.3 * d_plain


def test_cross_validation_matches_refits(kuka):
    """One Gauss-Newton step per fold equals refitting without the experiment."""
    rng = np.random.default_rng(14)
    m = kuka["model"]
    table = simulate_measurements(kuka["applied"], kuka["q"][:14], kuka["w"][:14], SIGMA, rng, TRACKER)
    res = identify(m, table, SIGMA)
    errors = []
    for e in table.experiments:
        out = np.array([x == e for x in table.experiment])
        fit = identify(m, table.subset(~out), SIGMA, cross_validate=False)
        held = table.subset(out)
        R = ResidualModel(m, held, SIGMA, None, fit.frames)
        theta = np.concatenate([np.zeros(6), fit.values])
        errors.append(R.point_errors(R.evaluate(theta, jacobian=False)[0]))
    errors = np.concatenate(errors)
    assert res.cross_validated.rms == pytest.approx(np.sqrt(np.mean(errors**2)), rel=1e-2)
    assert res.cross_validated.max == pytest.approx(errors.max(), rel=2e-2)
    assert res.cross_validated.rms > res.after.rms  # held-out points are harder


def test_repeats_and_noise_ratio(kuka):
    rng = np.random.default_rng(15)
    table = simulate_measurements(kuka["applied"], kuka["q"], kuka["w"], 2 * SIGMA, rng, TRACKER,
                                  repeats=4)
    res = identify(kuka["model"], table, SIGMA, cross_validate=False)
    std, groups = res.repeatability
    assert groups == 25 * 3 and std == pytest.approx(2 * SIGMA, rel=0.1)
    assert res.noise_ratio == pytest.approx(2.0, rel=0.1) and res.p_value < 1e-3


def test_pose_and_distance_measurements(kuka):
    robot, rng = kuka["robot"], np.random.default_rng(16)
    q, w = _experiments(robot, 20, rng)
    geo = build_model(robot, "geometric", "pose")
    truth = perturbed_values(geo, rng)
    table = simulate_measurements(geo.apply(truth), q, None, SIGMA, rng, TRACKER, 1e-5)
    res = identify(geo, table, SIGMA, 1e-5, cross_validate=False)
    est = {p.name: p for p in res.parameters}
    z = [(est[p.name].value - t) / est[p.name].std for p, t in zip(geo.parameters, truth)
         if p.name in est]
    assert np.sqrt(np.mean(np.square(z))) < 1.5 and res.noise_ratio == pytest.approx(1, abs=0.2)
    ela = build_model(robot, "elastostatic", Distance((2.0, 0.5, 0.3)), force=1000.0)
    truth = perturbed_values(ela, rng)
    table = simulate_measurements(ela.apply(truth), q, w, SIGMA, rng)
    res = identify(ela, table, SIGMA, cross_validate=False)
    assert res.stations == ("1",) and res.frames == ()
    est = {p.name: p for p in res.parameters}
    for p, t in zip(ela.parameters, truth):
        if p.name in est:
            assert abs(est[p.name].value - t) < 4.5 * est[p.name].std, p.name


def test_elastostatic_compliances_and_tool_offsets(kuka):
    """A model without tool-point parameters: the tool offsets are fitted beside the compliances."""
    robot, rng = kuka["robot"], np.random.default_rng(21)
    q, w = _experiments(robot, 20, rng)
    ela = build_model(robot, "elastostatic", force=1000.0)
    truth = perturbed_values(ela, rng)
    offsets = rng.normal(size=(3, 3)) * 5e-4
    applied = ela.apply(truth)
    moved = replace(applied, robot=replace(applied.robot, tool_points=applied.robot.tool_points
                                           + offsets))
    table = simulate_measurements(moved, q, w, SIGMA, rng, TRACKER, repeats=2)
    res = identify(ela, table, SIGMA, test_q=kuka["tq"], test_wrench_world=kuka["tw"])
    est = {p.name: p for p in res.parameters}
    for p, t in zip(ela.parameters, truth):
        assert abs(est[p.name].value - t) < 4.5 * est[p.name].std, p.name
    for i in range(3):
        for c, axis in enumerate("xyz"):
            name = f"tool_point{i}.p{axis}"
            if name in est:
                assert abs(est[name].value - offsets[i, c]) < 4.5 * est[name].std + 1e-12, name
    assert res.after.rms < 2 * SIGMA and res.before.rms > 5 * SIGMA
    assert res.predicted_rms_error.shape == (8,)


def test_refusals(kuka):
    rng = np.random.default_rng(17)
    table = simulate_measurements(kuka["applied"], kuka["q"][:2], kuka["w"][:2], SIGMA, rng)
    with pytest.raises(IdentificationError, match="rows for .* unknowns"):
        identify(kuka["model"], table, SIGMA)
    pose = build_model(kuka["robot"], "geometric", "pose")
    with pytest.raises(IdentificationError, match="position data"):
        identify(pose, table, SIGMA, 1e-5)
    q, _ = _experiments(kuka["robot"], 3, rng)
    poses = simulate_measurements(pose.apply(np.zeros(len(pose.parameters))), q, None, SIGMA, rng,
                                  sigma_rot=1e-5)
    with pytest.raises(IdentificationError, match="sigma_rot"):
        identify(pose, poses, SIGMA)



def test_too_few_points_for_the_tracker_frame_say_how_many_are_needed():
    """Two experiments of one tool point give two points: the tracker's frame cannot be fitted,
    and the refusal says the station must measure at least three."""
    robot = robocal.load_robot("planar2r")
    model = build_model(robot, "elastostatic", force=100.0)
    rng = np.random.default_rng(0)
    q = robot.random_configurations(2, rng)
    w = np.zeros((2, 6))
    w[:, 0] = 100.0
    table = simulate_measurements(model.apply(np.zeros(len(model.parameters))), q, w, 1e-4, rng)
    with pytest.raises(IdentificationError, match=r"tracker station 1 .* got 2; it must measure "
                                                  r"at least 3"):
        identify(model, table, 1e-4)

# -- the calibrated model --------------------------------------------------------------------
def _chain_fk(full, robot, q):
    data = full.createData()
    qf = pin.neutral(full)
    for k, name in enumerate(robot.joint_names):
        jid = full.getJointId(name)
        qf[full.idx_qs[jid]] = q[k]
    pin.framesForwardKinematics(full, data, qf)
    return data.oMf[full.getFrameId(robot.tool_frame)]


def test_calibrated_urdf_round_trips(tmp_path, kuka):
    rng = np.random.default_rng(18)
    table = simulate_measurements(kuka["applied"], kuka["q"], kuka["w"], SIGMA, rng, TRACKER)
    res = identify(kuka["model"], table, SIGMA, cross_validate=False)
    out = tmp_path / "calibrated"
    report = write_identification(res, out, "kuka_kr270_r2700", "m.csv")
    assert {p.name for p in out.iterdir()} == {"robot.urdf", "robot.toml", "tracker.toml",
                                               "report.json"}
    full = pin.buildModelFromUrdf(str(out / "robot.urdf"))  # plain Pinocchio
    nominal = pin.buildModelFromUrdf(str(kuka["robot"].urdf_path))
    assert list(full.names) == list(nominal.names)
    np.testing.assert_array_equal(full.lowerPositionLimit, nominal.lowerPositionLimit)
    np.testing.assert_array_equal(full.upperPositionLimit, nominal.upperPositionLimit)
    for a, b in zip(full.inertias, nominal.inertias):
        assert a.mass == b.mass
        np.testing.assert_array_equal(a.inertia, b.inertia)
    loaded = robocal.load_robot(str(out) + "/")
    np.testing.assert_allclose(loaded.tool_points, res.applied.robot.tool_points, atol=1e-15)
    comp = {p.name: p.value for p in res.parameters if p.unit == "rad/(N·m)"}
    for name, c in zip(loaded.joint_names, loaded.nominal_compliance):
        if f"{name}.k" in comp and comp[f"{name}.k"] > 0:
            assert c == comp[f"{name}.k"]
    worst = 0.0
    for q in kuka["robot"].random_configurations(30, rng):
        identified = res.applied.robot.transform_tool_to_world(q)
        plain = _chain_fk(full, kuka["robot"], q)
        p_id = res.applied.robot.tool_points @ identified.rotation.T + identified.translation
        p_plain = loaded.tool_points @ plain.rotation.T + plain.translation
        p_loaded = loaded.tool_point_positions(q)
        worst = max(worst, np.abs(p_id - p_plain).max(), np.abs(p_id - p_loaded).max())
    assert worst < 1e-9
    tracker = (out / "tracker.toml").read_text()
    assert "[[station]]" in tracker and report["tracker_frames"][0]["id"] == "1"
    data = json.loads((out / "report.json").read_text())
    for key in ("before", "after", "cross_validated", "parameters", "correlations", "outliers",
                "tracker_frames", "noise_ratio", "predicted"):
        assert key in data
    assert set(data["parameters"][0]) >= {"name", "value", "std"}
    assert set(data["after"]) == {"rms", "max"}


def test_mesh_paths_still_resolve(tmp_path):
    import yourdfpy

    ur10 = robocal.load_robot("ur10")
    src = tmp_path / "src"
    shutil.copytree(ur10.urdf_path.parents[1], src / "ur_description")
    urdf = src / "ur_description" / "urdf" / ur10.urdf_path.name
    text = urdf.read_text().replace("package://example-robot-data/robots/ur_description/", "../")
    urdf.write_text(text)
    robot = robocal.load_robot(urdf)
    model = build_model(robot, "geometric")
    applied = model.apply(perturbed_values(model, np.random.default_rng(0)))
    from robocal.identification.calibrated import write_calibrated

    out = write_calibrated(tmp_path / "cal", robot, applied.robot, applied.robot.tool_points)
    written = (out / "robot.urdf").read_text()
    assert 'filename="../src/ur_description/meshes/' in written  # relative to the new folder
    scene = yourdfpy.URDF.load(str(out / "robot.urdf"), load_meshes=True)
    assert len(scene.scene.geometry) > 0
    full = pin.buildModelFromUrdf(str(out / "robot.urdf"))
    geom = pin.buildGeomFromUrdf(full, str(out / "robot.urdf"), pin.GeometryType.VISUAL,
                                 package_dirs=[str(out)])
    assert geom.ngeoms > 0


# -- command line ----------------------------------------------------------------------------
def test_cli_sheet_and_identify(tmp_path, kuka, capsys):
    robot = kuka["robot"]
    plan = {"format": "robocal.plan/1", "model": "combined", "measurement": "position",
            "robot": {"source": "kuka_kr270_r2700", "tool_frame": robot.tool_frame,
                      "tool_points": POINTS, "joint_names": list(robot.joint_names)},
            "experiments": [{"q": q.tolist(), "wrench": w.tolist()}
                            for q, w in zip(kuka["q"], kuka["w"])]}
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    scenario = tmp_path / "cell.toml"
    scenario.write_text(
        '[robot]\nsource = "kuka_kr270_r2700"\ntool_points = ' + json.dumps(POINTS) + "\n"
        '[calibration]\nmodel = "combined"\nsigma = 3e-5\nexperiments = 25\nforce_max = 1000.0\n'
        "[[test_poses]]\nq = " + json.dumps(kuka["tq"][0].tolist()) + "\n")
    sheet = tmp_path / "sheet.csv"
    assert main(["sheet", str(tmp_path / "plan.json"), "-o", str(sheet), "--repeats", "2"]) == 0
    assert "25 experiments x 2 repeat(s) x 3 target(s) = 150 lines" in capsys.readouterr().out
    # the operator's work, simulated: same lines, measurement cells filled, mm units
    rng = np.random.default_rng(19)
    filled = simulate_measurements(kuka["applied"], kuka["q"], kuka["w"], SIGMA, rng, TRACKER,
                                   repeats=2)
    meas = tmp_path / "measurements.csv"
    write_measurements(filled, meas, robot.joint_kinds, units="mm-deg")
    out = tmp_path / "calibrated"
    assert main(["identify", str(scenario), str(meas), "-o", str(out), "--robust"]) == 0
    printed = capsys.readouterr().out
    assert "cross-validated" in printed and "calibrated robot written to" in printed
    data = json.loads((out / "report.json").read_text())
    assert data["robust"] is True and data["cross_validated"]["rms"] > data["after"]["rms"]
    assert data["predicted"]["max_rms_error"] > 0
    # a bad measurement file: one clear line with the line number, exit 2
    text = meas.read_text().splitlines()
    text[3] = text[3].replace(",", ",x", 1)
    meas.write_text("\n".join(text) + "\n")
    assert main(["identify", str(scenario), str(meas), "-o", str(out)]) == 2
    assert "line 4" in capsys.readouterr().err


def test_measurement_file_kind_mismatch(tmp_path, kuka):
    rng = np.random.default_rng(20)
    table = simulate_measurements(kuka["applied"], kuka["q"][:3], kuka["w"][:3], SIGMA, rng)
    path = tmp_path / "m.csv"
    write_measurements(table, path, kuka["robot"].joint_kinds)
    from robocal.identification import read_measurements

    with pytest.raises(MeasurementFileError, match="scenario measures pose"):
        read_measurements(path, kuka["robot"], "pose")
