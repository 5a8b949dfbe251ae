"""The truth sources outside the family identify's joint errors fit (gravity backlash, a thermal
scale drifting from pose to pose): drawn from their seed alone, of the form and size their
docstrings state, and leaving the other sources' draws alone."""

from __future__ import annotations

import numpy as np
import pytest
from problems import load_script

import robocal
from robocal.errors import ScenarioError
from robocal.measurements import get_measurement
from robocal.models import build_model
from robocal.models.gravity import GravityTorques
from robocal.simulation.source import get_source
from robocal.simulation.truth import draw_truth, reference_model

SIGMA = 2e-5


@pytest.fixture(scope="module")
def reference():
    robot = robocal.load_robot("fanuc_m710ic_50")
    return reference_model(build_model(robot, "geometric", get_measurement("position"), 0, 1.0))


@pytest.mark.parametrize("robot_name, variant", [("fanuc_m710ic_50", "backlash"),
                                                 ("abb_irb6700_200_260", "harmonic2")])
def test_next_calibration_predicted_within_25_percent_outside_the_fitted_family(robot_name,
                                                                                variant):
    """Issue 14 point 4 on a truth with an error of a form identify does not fit (module
    docstring of scripts/bench_unmodelled.py), seeds 0-9: the realised error of the next
    calibration 15 % and more above the default truth's, every prediction within 25 % of it, the
    mean within 8 %. Bench, 30 seeds (same figures here for seeds 0-9): FANUC backlash mean 1.001
    sd 0.086, 30 of 30 (seeds 0-9: 0.83-1.12); ABB twice-per-turn 0.990 sd 0.088, 30 of 30
    (0.79-1.09); without the fitted joint errors 27 and 29 of 30, sd 0.12 and 0.11."""
    bench = load_script("bench_unmodelled")
    robot = robocal.load_robot(robot_name)
    model = build_model(robot, "geometric", get_measurement("position"), 0, 1.0)
    ref = reference_model(model)
    sources, default = bench.truth_sources(variant), bench.truth_sources("default")
    ratios, realised, realised_default = [], [], []
    for seed in range(10):
        r = bench.one_seed(model, ref, sources, seed, 30, 200, SIGMA, estimators=("ws",))
        assert r["est"]["ws"].joint_error_floor is not None
        ratios.append(r["ratio"]["ws"])
        realised.append(r["realised"])
        realised_default.append(bench.one_seed(model, ref, default, seed, 30, 200, SIGMA,
                                               estimators=())["realised"])
    ratios = np.array(ratios)
    assert np.mean(realised) > 1.15 * np.mean(realised_default)  # the variant's error counts
    assert np.all(np.abs(ratios - 1) <= 0.25), ratios.round(2)
    assert abs(np.mean(ratios) - 1) < 0.08, ratios.round(2)


def test_gravity_backlash_is_half_the_backlash_on_the_weights_flank(reference):
    robot = reference.robot
    source = get_source("gravity_backlash", {"angle": 2e-4})
    truth = draw_truth(reference, (source,), 5)
    b = np.array(truth.notes["gravity_backlash"]["half_backlash"])
    assert b[0] == 0.0 and np.all(b[1:4] > 0)  # the vertical first axis carries no weight
    weight = GravityTorques.of(robot)
    for q in robot.random_configurations(20, np.random.default_rng(1)):
        np.testing.assert_allclose(truth.joint_positions(q) - q,
                                   b * np.sign(weight.load_one(q)), rtol=0, atol=1e-15)
    # the same seed draws the same robot, another seed another; other sources are unchanged
    again = draw_truth(reference, (source,), 5).notes["gravity_backlash"]["half_backlash"]
    assert again == b.tolist()
    assert draw_truth(reference, (source,), 6).notes["gravity_backlash"]["half_backlash"] != again
    q = robot.random_configurations(5, np.random.default_rng(2))
    placement = get_source("placement")
    np.testing.assert_array_equal(
        draw_truth(reference, (placement,), 5).applied.full_values,
        draw_truth(reference, (placement, source), 5).applied.full_values)
    # half backlash: scale * |N(0, 1)|, mean scale * sqrt(2 / pi) over the loaded joints
    draws = np.array([draw_truth(reference, (source,), s).notes["gravity_backlash"]
                      ["half_backlash"] for s in range(300)])[:, 1:5]
    assert abs(draws.mean() / (2e-4 * np.sqrt(2 / np.pi)) - 1) < 0.06


def test_thermal_scale_moves_the_tool_point_radially_by_its_scale(reference):
    robot = reference.robot
    placement = get_source("placement")
    source = get_source("thermal_scale", {"scale": 1e-3})
    rigid = draw_truth(reference, (placement,), 3)
    truth = draw_truth(reference, (placement, source), 3)
    q = robot.random_configurations(2000, np.random.default_rng(4))
    p, p_t = rigid.working_point(q), truth.working_point(q)
    s = np.sum((p_t - p) * p, axis=1) / np.sum(p * p, axis=1)
    np.testing.assert_allclose(p_t - p, s[:, None] * p, rtol=0, atol=1e-12)  # along p: radial
    assert abs(np.sqrt(np.mean(s**2)) / 1e-3 - 1) < 0.05  # RMS scale as set
    assert abs(np.mean(s)) < 4 * 1e-3 / np.sqrt(len(s))  # no mean expansion
    assert abs(np.corrcoef(s[:-1], s[1:])[0, 1]) < 0.1  # drawn afresh at every pose
    # a repeat of a pose sees the same expansion, a new truth of the same seed too; the tracker
    # reads the expanded point
    np.testing.assert_array_equal(truth.working_point(q[:5]), p_t[:5])
    np.testing.assert_array_equal(draw_truth(reference, (placement, source), 3)
                                  .working_point(q[:5]), p_t[:5])
    np.testing.assert_allclose(truth.measure(q[:5]).reshape(5, -1)[:, :3], p_t[:5], atol=1e-12)
    other = draw_truth(reference, (placement, source), 4).working_point(q[:5]) - \
        draw_truth(reference, (placement,), 4).working_point(q[:5])
    assert not np.allclose(other, p_t[:5] - p[:5])


def test_outside_family_sources_refuse_bad_sizes():
    with pytest.raises(ScenarioError, match="thermal_scale.*unknown key.*valid: \\['scale'\\]"):
        get_source("thermal_scale", {"alpha": 1e-5})
    with pytest.raises(ScenarioError, match="gravity_backlash.angle must be a number >= 0"):
        get_source("gravity_backlash", {"angle": -1e-5})
