"""Virtual calibration: the error-source family, the true robot, and simulate() against the
prediction."""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import robocal
from robocal.errors import ScenarioError
from robocal.planning.unmodelled import unmodelled_effects
from robocal.simulation import (
    SimulationSettings,
    default_sources,
    draw_truth,
    get_source,
    reference_model,
    simulate,
    simulation_settings,
    source_classes,
)
from robocal.simulation.truth import nominal_full_values

EXAMPLES = Path(__file__).resolve().parents[1] / "scripts" / "examples"


@pytest.fixture(scope="module")
def kr270():
    return robocal.load_robot("kuka_kr270_r2700")


@pytest.fixture(scope="module")
def combined(kr270):
    return robocal.build_model(kr270, "combined", force=1000.0)


def _design(robot, m, seed, force=1000.0):
    rng = np.random.default_rng(seed)
    q = robot.random_configurations(m, rng)
    f = rng.normal(size=(m, 3))
    w = np.hstack([force * f / np.linalg.norm(f, axis=1, keepdims=True), np.zeros((m, 3))])
    w[::4] = 0.0  # some unloaded experiments
    return q, w


def test_registry():
    names = set(source_classes())
    assert {"placement", "tool_point", "compliance"} <= names
    assert {s.name for s in default_sources()} >= {"placement", "tool_point", "compliance"}
    with pytest.raises(ScenarioError, match="unknown error source 'nope'; valid: .*placement"):
        get_source("nope")
    with pytest.raises(ScenarioError, match="unknown key.*'lenght'.*valid: \\['angle', 'length'\\]"):
        get_source("placement", {"lenght": 1e-3})
    with pytest.raises(ScenarioError, match="must be a number >= 0"):
        get_source("compliance", {"relative": -0.1})
    assert get_source("placement", {"length": 1e-3}).length == 1e-3


def test_settings_table():
    s = simulation_settings({"trials": 7, "sources": ["placement"], "placement": {"angle": 2e-4}})
    assert s.trials == 7 and [x.name for x in s.sources] == ["placement"]
    assert s.sources[0].angle == 2e-4 and s.sources[0].length == 5e-4
    with pytest.raises(ScenarioError, match="not in sources"):
        simulation_settings({"sources": ["placement"], "compliance": {"relative": 0.1}})
    with pytest.raises(ScenarioError, match="unknown key"):
        simulation_settings({"trails": 7})
    with pytest.raises(ScenarioError, match="trials must be a whole number >= 2"):
        simulation_settings({"trials": 1})


def test_sources_draw_independently(combined):
    ref = reference_model(combined)
    placement = get_source("placement")
    alone = draw_truth(ref, (placement,), seed=5, trial=2)
    both = draw_truth(ref, (placement, get_source("compliance")), seed=5, trial=2)
    kinds = np.array([p.kind for p in ref.full_parameters])
    a, b = alone.applied.full_values, both.applied.full_values
    np.testing.assert_array_equal(a[kinds == "placement"], b[kinds == "placement"])
    assert np.any(a[kinds == "compliance"] != b[kinds == "compliance"])
    # the sizes are the standard deviations of the draws
    many = np.concatenate([draw_truth(ref, (placement,), 5, t).applied.full_values[
        kinds == "placement"] for t in range(40)])
    groups = np.tile([p.group for p in ref.full_parameters if p.kind == "placement"], 40)
    assert np.std(many[groups == "m"]) == pytest.approx(5e-4, rel=0.1)


def test_true_robot_measures_like_the_applied_model(combined, kr270):
    ref = reference_model(combined)
    truth = draw_truth(ref, default_sources(), seed=0, trial=1)
    q, w = _design(kr270, 5, 1)
    np.testing.assert_allclose(truth.measure(q, w), truth.applied.measure(q, w), atol=1e-13)
    # zero sizes: the nominal robot (its nominal compliances)
    zero = draw_truth(ref, (get_source("placement", {"length": 0, "angle": 0}),), 0, 0)
    nominal = ref.apply(full_values=nominal_full_values(ref))
    np.testing.assert_allclose(zero.measure(q, w), nominal.measure(q, w), atol=1e-13)


def test_true_robot_hooks(combined, kr270):
    """A joint error is an offset of the command; an extra torque deflects by K tau."""
    ref = reference_model(combined)
    truth = draw_truth(ref, (), 0, 0)
    offset = np.linspace(1e-3, 6e-3, 6)
    shifted = replace(truth, joint_errors=(lambda q: offset,))
    q = kr270.random_configurations(3, np.random.default_rng(2))
    np.testing.assert_allclose(shifted.working_point(q), truth.working_point(q + offset),
                               atol=1e-13)
    tau = np.array([50.0, -200.0, 100.0, 10.0, -5.0, 2.0])
    loaded = replace(truth, joint_torques=(lambda robot, qq: tau,))
    K = truth.robot.nominal_compliance
    np.testing.assert_allclose(loaded.working_point(q), truth.working_point(q + K * tau),
                               atol=1e-13)


def test_simulate_matches_the_prediction(combined, kr270):
    """Combined model, complete errors: the empirical RMS error agrees with sqrt(eta)."""
    q, w = _design(kr270, 24, 3)
    test_q = kr270.random_configurations(4, np.random.default_rng(4))
    test_w = np.tile([0.0, 0.0, 300.0, 0.0, 0.0, 2.0], (4, 1))
    problem = robocal.Problem(combined, 3e-5, test_q, test_w)
    result = simulate(problem, q, w, SimulationSettings(trials=40), seed=2)
    pooled = np.sqrt(np.mean(result.error_norm**2)) / np.sqrt(np.mean(
        result.predicted_rms_error**2))
    assert 0.8 < pooled < 1.2
    assert np.all(result.before_rms_error > 20 * result.predicted_rms_error)
    assert result.noise_ratio.mean() == pytest.approx(1.0, abs=0.1)
    # the same seed gives the same numbers on an executor
    with ThreadPoolExecutor(2) as ex:
        again = simulate(problem, q, w, SimulationSettings(trials=4), seed=2, executor=ex)
    first = simulate(problem, q, w, SimulationSettings(trials=4), seed=2)
    np.testing.assert_array_equal(again.error_norm, first.error_norm)
    np.testing.assert_array_equal(again.error_norm, result.error_norm[:4])


def test_geometric_plan_under_wrench_is_honest(kr270):
    """A geometric plan with machining wrenches warns, and the simulation shows the deflection."""
    model = robocal.build_model(kr270, "geometric")
    q, _ = _design(kr270, 20, 5)
    test_q = kr270.random_configurations(3, np.random.default_rng(6))
    test_w = np.tile([0.0, 0.0, 300.0, 0.0, 0.0, 2.0], (3, 1))
    problem = robocal.Problem(model, 3e-5, test_q, test_w)
    (effect,) = unmodelled_effects(problem)
    assert effect.name == "deflection" and "combined" in effect.message
    nominal = draw_truth(reference_model(model), (), 0, 0)  # nominal robot, nominal compliances
    expected = np.linalg.norm(nominal.working_point(test_q, test_w)
                              - nominal.working_point(test_q), axis=1)
    np.testing.assert_allclose(effect.per_test_pose, expected, rtol=1e-9)
    result = simulate(problem, q, None, SimulationSettings(trials=6), seed=1)
    assert np.all(result.empirical_rms_error > 0.5 * expected)
    assert np.all(result.empirical_rms_error > 3 * result.predicted_rms_error)
    assert result.warnings == (effect.message,)


def test_cli_simulate(tmp_path):
    from robocal.cli import main

    scenario = robocal.load_scenario(str(EXAMPLES / "paper_2r_five.toml"))
    plan = robocal.plan_experiments(scenario.problem, replace(scenario.options, refine=False))
    robocal.write_plan(plan, tmp_path / "plan.json")
    out = tmp_path / "sim"
    assert main(["simulate", str(tmp_path / "plan.json"), "--trials", "6", "-q", "-o", str(out),
                 "--sources", "compliance", "--seed", "3"]) == 0
    import json

    data = json.loads((out / "simulation.json").read_text())
    assert data["format"] == "robocal.simulation/1" and data["trials"] == 6
    assert data["quantile"] == 0.95 and len(data["empirical_rms_error"]) == 61
    for key in ("predicted_rms_error", "empirical_rms_error", "predicted_quantile_error",
                "empirical_quantile_error", "before_rms_error"):
        assert len(data[key]) == 61
    assert (out / "simulation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["simulate", str(tmp_path / "plan.json"), "--sources", "nope", "-q"]) == 2


def test_prediction_includes_the_unmodelled_error_and_the_floor(combined, kr270):
    """The predicted column is the plan's evaluate(...) with unmodelled_error and accuracy_floor;
    closed form for position rows (one sigma_eff for every row): the covariance scales by
    (sigma^2 / repeats + u^2) / sigma^2 and the floor adds f^2."""
    from robocal.evaluation import evaluate

    q, w = _design(kr270, 24, 3)
    test_q = kr270.random_configurations(4, np.random.default_rng(4))
    test_w = np.tile([0.0, 0.0, 300.0, 0.0, 0.0, 2.0], (4, 1))
    sigma, u, f = 3e-5, 7e-5, 2e-5
    plain = robocal.Problem(combined, sigma, test_q, test_w)
    ev0 = evaluate(combined, q, w, test_q, test_w, sigma)
    # truths with errors the model lacks: the fit's residual is above sigma and the error above
    # the noise-only prediction
    sources = tuple(get_source(n) for n in ("placement", "link_sag", "joint_periodic"))
    settings = SimulationSettings(trials=6, sources=sources)
    result = simulate(replace(plain, unmodelled_error=u, accuracy_floor=f), q, w, settings,
                      seed=1)
    assert result.noise_ratio.mean() > 1.5
    assert np.sqrt(np.mean(result.error_norm**2)) > 2 * np.sqrt(np.mean(ev0.rms_error**2))
    ev = evaluate(combined, q, w, test_q, test_w, sigma, unmodelled_error=u, accuracy_floor=f)
    np.testing.assert_array_equal(result.predicted_rms_error, ev.rms_error)
    np.testing.assert_array_equal(result.predicted_noise_rms_error, ev.noise_rms_error)
    np.testing.assert_array_equal(result.predicted_unmodelled_rms_error, ev.unmodelled_rms_error)
    np.testing.assert_array_equal(result.predicted_quantile_error, ev.quantile_error(0.95))
    assert (result.unmodelled_error, result.accuracy_floor) == (u, f)
    rms0 = ev0.rms_error
    np.testing.assert_allclose(result.predicted_noise_rms_error, rms0, rtol=1e-9)
    np.testing.assert_allclose(result.predicted_unmodelled_rms_error,
                               np.sqrt((rms0 * u / sigma) ** 2 + f**2), rtol=1e-9)
    # repeats average the tracker's noise, not the unmodelled error nor the floor
    rep = simulate(replace(plain, unmodelled_error=u, accuracy_floor=f), q, w,
                   replace(settings, trials=2, repeats=4), seed=1)
    np.testing.assert_allclose(rep.predicted_rms_error,
                               np.sqrt(rms0**2 / 4 + (rms0 * u / sigma) ** 2 + f**2), rtol=1e-9)
    np.testing.assert_allclose(rep.predicted_noise_rms_error, rms0 / 2, rtol=1e-9)
    # without them: the classic prediction, bit for bit
    zero = simulate(plain, q, w, replace(settings, trials=2, repeats=4), seed=1)
    np.testing.assert_array_equal(zero.predicted_rms_error, np.sqrt(np.trace(
        np.asarray(ev0.covariance) / 4, axis1=1, axis2=2)))
    np.testing.assert_array_equal(zero.predicted_unmodelled_rms_error, np.zeros(4))
    np.testing.assert_array_equal(zero.error_norm, rep.error_norm)  # the same trials


def test_cli_simulation_file_with_and_without_error_terms(tmp_path, monkeypatch, capsys):
    """A plan's unmodelled_error and accuracy_floor reach simulation.json (its predicted column
    is the plan's prediction); at 0 the file is the one of a plan written before the keys."""
    import json

    from robocal.cli import main
    from robocal.evaluation import evaluate
    from robocal.models.stations import robot_model

    scenario = robocal.load_scenario(str(EXAMPLES / "paper_2r_five.toml"))
    options = replace(scenario.options, refine=False)
    args = ["simulate", "plan.json", "--trials", "4", "--seed", "3", "-q", "-o", "sim",
            "--sources", "placement,link_sag,joint_periodic"]

    def run(folder, plan_data):
        folder.mkdir()
        (folder / "plan.json").write_text(json.dumps(plan_data))
        monkeypatch.chdir(folder)
        assert main(args) == 0
        return (folder / "sim" / "simulation.json").read_bytes()

    robocal.write_plan(robocal.plan_experiments(scenario.problem, options), tmp_path / "p0.json")
    zero = json.loads((tmp_path / "p0.json").read_text())
    assert zero["unmodelled_error"] == 0.0 and zero["accuracy_floor"] == 0.0
    old = {k: v for k, v in zero.items() if k not in ("unmodelled_error", "accuracy_floor")}
    text = run(tmp_path / "zero", zero)
    assert run(tmp_path / "old", old) == text
    assert b"unmodelled_error" not in text
    assert "unmodelled_error = 0 mm" in capsys.readouterr().out
    u, f = 2e-5, 1e-5
    problem = replace(scenario.problem, unmodelled_error=u, accuracy_floor=f)
    plan = robocal.plan_experiments(problem, options)
    robocal.write_plan(plan, tmp_path / "p1.json")
    data = json.loads(run(tmp_path / "terms", json.loads((tmp_path / "p1.json").read_text())))
    assert (data["unmodelled_error"], data["accuracy_floor"]) == (u, f)
    model = robot_model(problem.model)
    ev = evaluate(model, plan.q, plan.wrench_world if model.uses_wrench else None,
                  problem.test_q, problem.test_wrench_world, problem.sigma, problem.sigma_rot,
                  unmodelled_error=u, accuracy_floor=f)
    assert data["predicted_rms_error"] == ev.rms_error.tolist()
    assert data["predicted_noise_rms_error"] == ev.noise_rms_error.tolist()
    assert data["predicted_unmodelled_rms_error"] == ev.unmodelled_rms_error.tolist()
    np.testing.assert_allclose(data["predicted_rms_error"], plan.evaluation.rms_error, rtol=1e-12)
    assert min(data["predicted_unmodelled_rms_error"]) >= f
    assert data["summary"]["max_predicted_rms_error"] > max(
        json.loads(text)["predicted_rms_error"])
