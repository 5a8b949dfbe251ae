"""Joint errors of known form fitted to a calibration's residuals (robocal.identification.
joint_errors): the columns against finite differences, terms a model has left out, a truth whose
only unmodelled error is such a term recovered, and the fallbacks."""

import numpy as np
import pytest
from problems import load_script

import robocal
from robocal.identification import identify, simulate_measurements
from robocal.identification.joint_errors import basis, independent, terms
from robocal.identification.report import format_report, report_dict
from robocal.measurements import get_measurement
from robocal.models import build_model
from robocal.models.gravity import GravityTorques
from robocal.simulation.source import get_source
from robocal.simulation.truth import draw_truth, reference_model

SIGMA = 2e-5


@pytest.fixture(scope="module")
def arm():
    robot = robocal.load_robot("fanuc_m710ic_50")
    return robot, build_model(robot, "geometric", get_measurement("position"), 0, 1.0)


def zeros(q):
    return np.zeros((len(q), 6))


def test_columns_are_the_displacement_of_each_joint_error(arm):
    """Each column is d p / d(size): the tool point moved by the joint error of that term
    (central differences of the forward kinematics, the joint moved by 1e-6 rad)."""
    robot, _ = arm
    q = robot.random_configurations(4, np.random.default_rng(11))
    names = terms(robot)
    S = basis(robot, q)
    tau = GravityTorques.of(robot).load(q)
    assert S.shape == (4, 3, len(names)) and names[0].startswith("sag.")
    assert sum(n.startswith("sin1.") for n in names) == robot.dof  # every joint revolute
    for c, name in enumerate(names):
        kind, joint = name.split(".")
        j = robot.joint_names.index(joint)
        for i, qi in enumerate(q):
            x = {"sag": tau[i, j], "sin1": np.sin(qi[j]), "cos1": np.cos(qi[j])}[kind]
            h = 1e-6 / abs(x)
            dq = np.zeros(robot.dof)
            dq[j] = h * x
            fd = (robot.tool_point_positions(qi + dq)[0]
                  - robot.tool_point_positions(qi - dq)[0]) / (2 * h)
            np.testing.assert_allclose(S[i, :, c], fd, rtol=1e-5, atol=1e-7)


def test_terms_the_model_has_are_left_out(arm):
    """A combined model with gravity has each joint's sag (its compliance columns at zero
    wrench): those terms are in its span and left out; a geometric model keeps them all; a
    repeated column is kept once."""
    robot, geometric = arm
    q = robot.random_configurations(40, np.random.default_rng(5))
    S = basis(robot, q).reshape(3 * len(q), -1)
    names = terms(robot)
    kinds = [n.split(".")[0] for n in names]
    # the tool point lies on joint 6's axis: its once-per-turn error moves nothing
    on_axis = [c for c, n in enumerate(names) if n.endswith(".joint_6")]
    assert on_axis and np.linalg.norm(S[:, on_axis]) < 1e-6 * np.linalg.norm(S)
    wanted = [n for c, n in enumerate(names) if c not in on_axis]
    combined = build_model(robot, "combined", get_measurement("position"), 0, 1.0, gravity=True)
    kept = independent(combined.rows(q, zeros(q)).reshape(len(S), -1), S, kinds)
    assert [names[c] for c in kept] == [n for n in wanted if not n.startswith("sag.")]
    B = geometric.rows(q, zeros(q)).reshape(len(S), -1)
    assert [names[c] for c in independent(B, S, kinds)] == wanted
    doubled = np.concatenate([S, 2 * S[:, :1]], axis=1)
    assert list(independent(B, doubled, kinds + kinds[:1])) == \
        [c for c in range(len(names)) if c not in on_axis]


def test_a_truth_with_only_link_sag_gets_its_floor(arm):
    """A truth whose only error beyond the model is link sag (exactly a fitted term): the floor
    converges to the truth's own (noise-free fit over 300 poses, error at 1000 others: 2-4 %
    above the best fit over the workspace) as the noise goes, all of it the fitted terms' share,
    and at the tracker's noise it is within three stated standard errors."""
    robot, model = arm
    bench = load_script("bench_unmodelled")
    ref = reference_model(model)
    sources = tuple(get_source(n) for n in ("placement", "tool_point", "link_sag"))
    for seed in (1, 2):
        q = robot.random_configurations(30, np.random.default_rng([seed, 1]))
        truth = draw_truth(ref, sources, seed, 0)
        oracle = np.sqrt(bench.oracle_floor(model, ref, sources, seed, SIGMA))
        for sigma, rel in ((SIGMA / 100, 0.05), (SIGMA, 0.15)):
            table = simulate_measurements(truth, q, zeros(q), sigma, np.random.default_rng(seed))
            est = identify(model, table, sigma).unmodelled
            assert est.workspace and est.joint_error_terms[0].startswith("sag.")
            assert est.accuracy_floor == pytest.approx(oracle, rel=rel), (est.accuracy_floor,
                                                                          oracle)
            assert abs(est.accuracy_floor - oracle) < 3 * est.accuracy_floor_std + 0.04 * oracle
            assert est.unmodelled_error == pytest.approx(est.accuracy_floor / np.sqrt(3),
                                                         rel=1e-12)
            if sigma < SIGMA:  # nothing is left beyond the sag: all the fitted terms' share
                assert est.joint_error_floor == pytest.approx(est.accuracy_floor, rel=0.02)


def test_fallbacks_and_report(arm):
    """With fewer rows the sag terms alone, then none (the residual-scatter estimate); without
    the workspace reference none; the report names the share."""
    robot, model = arm
    ref = reference_model(model)
    sources = tuple(get_source(n) for n in ("placement", "tool_point", "link_sag",
                                            "joint_periodic"))
    truth = draw_truth(ref, sources, 4, 0)
    found = {}
    for n in (30, 20, 12):
        q = robot.random_configurations(n, np.random.default_rng([4, n]))
        table = simulate_measurements(truth, q, zeros(q), SIGMA, np.random.default_rng(n))
        found[n] = identify(model, table, SIGMA)
    wanted = [n for n in terms(robot) if not n.endswith("1.joint_6")]  # tool point on its axis
    assert list(found[30].unmodelled.joint_error_terms) == wanted
    assert found[20].unmodelled.joint_error_terms and all(
        t.startswith("sag.") for t in found[20].unmodelled.joint_error_terms)
    assert found[12].unmodelled.joint_error_floor is None
    assert found[12].unmodelled.accuracy_floor is not None  # the residual-scatter estimate
    q = found[30].table.q
    plain = identify(model, found[30].table, SIGMA, workspace_reference=False).unmodelled
    assert plain.joint_error_floor is None and not plain.workspace and len(q) == 30
    data = report_dict(found[30], "fanuc")
    assert data["joint_error_floor"]["value"] == found[30].unmodelled.joint_error_floor
    assert data["joint_error_floor"]["terms"] == wanted
    assert report_dict(found[12], "fanuc")["joint_error_floor"] is None
    text = format_report(found[30], "fanuc")
    assert "from joint errors of known form" in text and "once-per-turn" in text
