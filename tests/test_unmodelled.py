"""unmodelled_error and accuracy_floor: the error split in every prediction (closed forms), the
scenario and robot.toml keys, and the estimate of robocal identify against simulated robots with
errors the model lacks (link sag, joint-periodic gear/encoder errors)."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import tomllib
from problems import load_script

import robocal
from robocal.errors import RobocalError
from robocal.evaluation import evaluate
from robocal.identification import identify, simulate_measurements
from robocal.identification.calibrated import robot_toml_text
from robocal.measurements import get_measurement
from robocal.models import build_model
from robocal.registry import _load_shipped
from robocal.scenario import scenario_from_dict
from robocal.simulation.source import get_source
from robocal.simulation.truth import draw_truth, reference_model

SIGMA = 2e-5
ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "scripts" / "examples" / "paper_2r_five.toml"


@pytest.fixture(scope="module")
def arm():
    robot = robocal.load_robot("fanuc_m710ic_50")
    model = build_model(robot, "geometric", get_measurement("position"), 0, 1.0)
    return robot, model


def draw(robot, rng, n):
    return robot.lower + (robot.upper - robot.lower) * rng.random((n, robot.dof))


def zeros(q):
    return np.zeros((len(q), 6))


def test_split_closed_form(arm):
    robot, model = arm
    rng = np.random.default_rng(0)
    q, tq = draw(robot, rng, 15), draw(robot, rng, 5)
    u, f = 3e-5, 4e-5
    plain = evaluate(model, q, zeros(q), tq, zeros(tq), SIGMA)
    ev = evaluate(model, q, zeros(q), tq, zeros(tq), SIGMA, unmodelled_error=u, accuracy_floor=f)
    # position rows only: the parameter error scales with sigma_eff^2 = sigma^2 + u^2
    scale = (SIGMA**2 + u**2) / SIGMA**2
    np.testing.assert_allclose(ev.eta, plain.eta * scale + f**2, rtol=1e-10)
    np.testing.assert_allclose(ev.noise_rms_error, plain.rms_error, rtol=1e-10)
    np.testing.assert_allclose(ev.unmodelled_rms_error**2, plain.eta * u**2 / SIGMA**2 + f**2,
                               rtol=1e-10)
    np.testing.assert_allclose(ev.noise_rms_error**2 + ev.unmodelled_rms_error**2,
                               ev.rms_error**2, rtol=1e-10)
    np.testing.assert_allclose(np.trace(ev.covariance, axis1=1, axis2=2), ev.eta, rtol=1e-12)
    # defaults: the classic prediction, the same bytes
    assert plain.rms_error.tobytes() == np.sqrt(plain.eta).tobytes()
    np.testing.assert_array_equal(plain.unmodelled_rms_error, 0.0)
    with pytest.raises(RobocalError, match="unmodelled_error must be a number >= 0"):
        evaluate(model, q, zeros(q), tq, zeros(tq), SIGMA, unmodelled_error=-1e-5)


def test_scenario_and_robot_toml_keys(tmp_path):
    sc = robocal.load_scenario(EXAMPLE)
    assert sc.problem.unmodelled_error == 0.0 and sc.problem.accuracy_floor == 0.0
    text = robot_toml_text(sc.robot, sc.robot, sc.robot.tool_points, error_terms=(1e-4, 2e-4))
    assert "unmodelled_error = 0.0001" in text and "accuracy_floor = 0.0002" in text
    (tmp_path / "robot.toml").write_text(text)
    entry = _load_shipped(tmp_path)
    assert entry.unmodelled_error == 1e-4 and entry.accuracy_floor == 2e-4


def test_pure_noise_shows_nothing_beyond_the_model(arm):
    robot, model = arm
    ref = reference_model(model)
    sources = (get_source("placement"), get_source("tool_point"))
    rng = np.random.default_rng(3)
    q = draw(robot, rng, 30)
    truth = draw_truth(ref, sources, 7, 0)
    table = simulate_measurements(truth, q, zeros(q), SIGMA, np.random.default_rng(1), repeats=2)
    est = identify(model, table, SIGMA).unmodelled
    assert not est.significant
    assert est.unmodelled_error < 0.3 * SIGMA + 3 * est.unmodelled_error_std
    assert est.from_repeats and est.repeatability == pytest.approx(SIGMA, rel=0.2)


def test_repeated_targets_share_the_unmodelled_error(arm):
    """A pose-to-pose error the model lacks, the same at every repeat of a target (white over
    targets, u per coordinate): the fit absorbs a repeated error more than a white one, and the
    repeat-group correction recovers u; the floor is E|d|^2 = 3 u^2 (module closed forms)."""
    import dataclasses

    robot, model = arm
    ref = reference_model(model)
    truth = draw_truth(ref, (get_source("placement"), get_source("tool_point")), 4, 0)
    u_true, repeats = 5e-5, 10
    found, floors = [], []
    for seed in range(4):
        rng = np.random.default_rng([seed, 9])
        q = draw(robot, rng, 30)
        table = simulate_measurements(truth, q, zeros(q), SIGMA, rng, repeats=repeats)
        d = np.repeat(u_true * rng.normal(size=(len(q), 3)), repeats, axis=0)
        table = dataclasses.replace(table, position_tracker=table.position_tracker + d)
        est = identify(model, table, SIGMA, workspace_reference=False).unmodelled
        assert est.from_repeats and est.repeatability == pytest.approx(SIGMA, rel=0.1)
        assert est.significant
        found.append((est.unmodelled_error**2 - u_true**2) / (2 * est.unmodelled_error
                                                                * est.unmodelled_error_std))
        floors.append((est.accuracy_floor**2 - 3 * u_true**2) / (2 * est.accuracy_floor
                                                                 * est.accuracy_floor_std))
    # in units of the stated standard errors, mean of 4 (sd 0.5 if unbiased): +0.39 and +0.13
    # measured; the uncorrected s^2 - r^2 (repeats counted as independent) gives -1.7
    assert abs(np.mean(found)) < 1.0 and max(abs(x) for x in found) < 3.5, found
    assert abs(np.mean(floors)) < 1.0 and max(abs(x) for x in floors) < 3.5, floors


def test_identify_predicts_its_parts(arm):
    """identify's own prediction: total^2 = noise^2 + unmodelled^2 at every test pose, the
    unmodelled part at least the floor; the report carries the parts."""
    from robocal.identification.report import format_report, report_dict

    robot, model = arm
    ref = reference_model(model)
    sources = tuple(get_source(n) for n in ("placement", "tool_point", "link_sag",
                                            "joint_periodic"))
    rng = np.random.default_rng(8)
    q, tq = draw(robot, rng, 30), draw(robot, rng, 6)
    table = simulate_measurements(draw_truth(ref, sources, 2, 0), q, zeros(q), SIGMA, rng)
    ident = identify(model, table, SIGMA, test_q=tq, test_wrench_world=zeros(tq))
    total, noise, unm = (ident.predicted_rms_error, ident.predicted_noise_rms_error,
                         ident.predicted_unmodelled_rms_error)
    np.testing.assert_allclose(noise**2 + unm**2, total**2, rtol=1e-10)
    assert np.all(unm >= ident.unmodelled.accuracy_floor) and np.all(unm > 3 * noise)
    data = report_dict(ident, "fanuc")
    np.testing.assert_allclose(data["predicted"]["unmodelled_rms_error"], unm, rtol=1e-12)
    assert data["unmodelled_significant"] is True
    assert "the data show errors the model does not have" in format_report(ident, "fanuc")


@pytest.mark.parametrize("robot_name, seeds", [("fanuc_m710ic_50", 15),
                                                ("abb_irb6700_200_260", 10)])
def test_next_calibration_predicted_within_25_percent(robot_name, seeds):
    """Truths with link sag and joint-periodic errors; u and f estimated by identify from one
    calibration (30 random poses; the floor from the joint errors of known form fitted to its
    residuals, robocal.identification.joint_errors); the next calibration (30 other poses,
    run_trial) predicted at 200 held-out poses against its realised RMS, per robot.

    Measured (scripts/bench_unmodelled.py, seeds 0-29): FANUC M-710iC ratio predicted/realised
    mean 0.997, sd 0.097, 29 of 30 within 25 % (0.80-1.25; seed 20 at 1.251: the floor 12 %
    high and the next calibration's test poses 8 % below the workspace's); ABB IRB 6700 mean
    1.006, sd 0.073, 30 of 30 (0.85-1.21). A perfect estimate (the truth's own unmodelled error)
    still scatters by sd 0.074 / 0.054 (the next calibration's own parameter error and poses).
    Before the fitted joint errors (the residual scatter referred to the workspace by a
    regression): 28 and 27 of 30, sd 0.12 and 0.14. Here seeds 0-14 (FANUC: 0.80-1.14, mean
    0.975, sd 0.090) and 0-9 (ABB: 0.92-1.12, mean 1.015, sd 0.075): all within 25 %, mean
    within 6 % and sd below 0.12."""
    bench = load_script("bench_unmodelled")  # the experiment its figures were measured with
    robot = robocal.load_robot(robot_name)
    model = build_model(robot, "geometric", get_measurement("position"), 0, 1.0)
    ref = reference_model(model)
    sources = tuple(get_source(n) for n in bench.SOURCES)
    ratios, noise_only = [], []
    for seed in range(seeds):
        r = bench.one_seed(model, ref, sources, seed, 30, 200, SIGMA, estimators=("ws",))
        assert r["est"]["ws"].significant  # the data show errors the model lacks
        assert r["est"]["ws"].joint_error_floor is not None  # the fitted joint errors' floor
        ratios.append(r["ratio"]["ws"])
        noise_only.append(r["noise_ratio"]["ws"])
    ratios = np.array(ratios)
    assert np.all(np.abs(ratios - 1) <= 0.25), ratios.round(2)
    assert abs(np.mean(ratios) - 1) < 0.06 and np.std(ratios) < 0.12, ratios.round(2)
    assert max(noise_only) < 0.3  # without the terms: far too low


def test_a_calibrated_folder_gives_the_scenario_its_terms(tmp_path):
    folder = tmp_path / "calibrated"
    shutil.copytree(ROOT / "robots" / "planar2r", folder)
    text = (folder / "robot.toml").read_text()
    (folder / "robot.toml").write_text(text.replace(
        "[calibration]", "[calibration]\nunmodelled_error = 5e-5\naccuracy_floor = 1e-4", 1))
    with open(EXAMPLE, "rb") as f:
        raw = tomllib.load(f)
    raw["robot"]["source"] = str(folder)
    base = (tmp_path / "..").resolve()
    sc = scenario_from_dict(raw, base)
    assert (sc.problem.unmodelled_error, sc.problem.accuracy_floor) == (5e-5, 1e-4)
    raw["calibration"]["unmodelled_error"] = 0.0  # the scenario's own value wins
    sc = scenario_from_dict(raw, base)
    assert (sc.problem.unmodelled_error, sc.problem.accuracy_floor) == (0.0, 1e-4)
    raw["calibration"]["accuracy_floor"] = -1.0
    with pytest.raises(RobocalError, match="accuracy_floor must be a number >= 0"):
        scenario_from_dict(raw, base)
