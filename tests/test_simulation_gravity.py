"""Virtual calibration with the arm's weight in the model (``[robot] gravity = true``): the true
robots sag under their weight as the model and the identification assume."""

from __future__ import annotations

import numpy as np
import pytest

import robocal
from robocal.identification import identify, simulate_measurements
from robocal.models import build_model
from robocal.simulation import SimulationSettings
from robocal.simulation.truth import draw_truth, nominal_full_values, reference_model


@pytest.fixture(scope="module", params=["combined", "elastostatic"])
def setup(request):
    robot = robocal.load_robot("kuka_kr270_r2700")
    model = build_model(robot, request.param, "position", 0, 1000.0, gravity=True)
    rng = np.random.default_rng(3)
    q = robot.random_configurations(20, rng)
    f = rng.normal(size=(20, 3))
    w = np.zeros((20, 6))
    w[:, :3] = 1000.0 * f / np.linalg.norm(f, axis=1, keepdims=True)
    return model, q, w


def test_a_truth_without_errors_reads_what_the_nominal_model_with_gravity_reads(setup):
    """No error source: the true robot is the nominal one, sagging under its weight and the
    wrench exactly as the applied model computes it (the truth once ignored the weight)."""
    model, q, w = setup
    ref = reference_model(model)
    truth = draw_truth(ref, (), seed=0, trial=0)
    nominal = ref.apply(full_values=nominal_full_values(ref))
    assert nominal.gravity is not None
    np.testing.assert_allclose(truth.measure(q, w), nominal.measure(q, w), rtol=0, atol=1e-12)
    np.testing.assert_allclose(truth.measure(q), nominal.measure(q), rtol=0, atol=1e-12)
    rigid = build_model(model.robot, "combined", "position", 0, 1000.0).apply(
        full_values=nominal_full_values(ref))
    sag = np.linalg.norm(truth.measure(q) - rigid.measure(q), axis=-1)
    assert sag.max() > 1e-4  # the weight alone moves the tool by more than 0.1 mm


def test_a_drawn_truth_is_identified_down_to_the_noise(setup):
    """The default error sources (the compliances only for the elasto-static model, which takes
    the geometry as known) drawn on the sagging arm: the fit's residuals are the tracker's noise
    (ratio near 1; 9 when the truth ignored the weight)."""
    model, q, w = setup
    ref = reference_model(model)
    sources = [s for s in SimulationSettings().sources  # those the model can express
               if model.kind == "combined" or s.name == "compliance"]
    truth = draw_truth(ref, sources, seed=1, trial=0)
    table = simulate_measurements(truth, q, w, 3e-5, np.random.default_rng(0))
    ident = identify(model, table, 3e-5, cross_validate=False)
    assert 0.8 < ident.noise_ratio < 1.2
