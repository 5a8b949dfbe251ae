"""The planner's resource estimate (robocal.planning.budget): the memory model's arithmetic, the
refusals naming the key to lower, and the progress display."""

from __future__ import annotations

import io
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from problems import TtyBuffer

from robocal.criteria.test_pose import sub_block
from robocal.errors import InvalidInput
from robocal.planning import budget as budget_module
from robocal.planning.budget import (
    BOUND_ITERATIONS,
    BOUND_TIME_LIMIT,
    MAX_SECONDS,
    OVERHEAD_BYTES,
    QUANTILE_PASSES,
    REFINE_ITERATIONS,
    SWEEPS_PER_START,
    available_memory,
    check_budget,
    estimate,
    loads_per_configuration,
    memory_of_test_poses,
)
from robocal.planning.exact import small_pool_starts
from robocal.planning.planner import plan_experiments
from robocal.progress import StageProgress
from robocal.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def paper():
    return load_scenario(ROOT / "scripts/examples/paper_2r_five.toml")


def test_memory_is_linear_in_the_pool_with_the_documented_words(paper):
    """memory = 8 N (2 r p + 24 n + 510) + the test poses' bytes + overhead, N = configurations
    x loads."""
    model = paper.problem.model
    r, p, n = model.rows_per_experiment, len(model.parameter_names), 2
    loads = loads_per_configuration(model, paper.options)
    assert loads == paper.options.force_directions  # elasto-static: no unloaded measurement
    tests = memory_of_test_poses(paper.problem, paper.options)
    for configurations in (10, 1000):
        opt = replace(paper.options, candidates=configurations)
        b = estimate(paper.problem, opt, available=10**12)
        assert b.candidates == configurations * loads
        assert b.test_pose_bytes == tests
        assert b.memory_bytes == pytest.approx(
            8 * b.candidates * (2 * r * p + 24 * n + 510) + tests + OVERHEAD_BYTES, rel=1e-12)


def _with_test_poses(problem, s):
    """The problem with s test poses: its path's configurations repeated (no inverse kinematics)."""
    k = -(-s // len(problem.test_q))
    return replace(problem, test_q=np.tile(problem.test_q, (k, 1))[:s],
                   test_wrench_world=np.tile(problem.test_wrench_world, (k, 1))[:s])


def test_the_test_poses_enter_memory_and_time_as_the_model_says(paper):
    """The test poses' memory: their rows (2 r0 p + p^2 words each) and the largest of the arrays
    held one at a time: the quantiles' blocks (8 x 256 x 4 096 words) up to about 7 000 test
    poses, beyond them the exchange's or the refinement's words per test pose; bound, exchange,
    refine and evaluate are affine in s with the documented rates, and the part that grows with s
    is reported per stage (none for the pool)."""
    model, opt = paper.problem.model, paper.options
    r, p, m, nv, r0 = model.rows_per_experiment, len(model.parameter_names), opt.experiments, 5, 3

    def words(s):  # the documented model: rows, then the largest array held at once
        return s * (2 * r0 * p + p * p) + max(2 * sub_block(r, r0, s) * r * r0 * s,
                                              3 * m * nv * r * r0 * s, 8 * min(s, 256) * 64**2)

    budgets = [estimate(_with_test_poses(paper.problem, s), opt, available=10**12)
               for s in (10_000, 11_000, 12_000, 100_000, 1000, 100)]
    a, b, c, big, small, tiny = budgets
    for s, budget in zip((10_000, 11_000, 12_000, 100_000, 1000, 100), budgets):
        assert budget.test_pose_bytes == pytest.approx(8 * words(s), rel=1e-12)
    # the exchange's sub-block: 64 candidates with few test poses, down to 8 with many
    assert sub_block(r, r0, 10) == 64 and sub_block(r, r0, 10_000) == 8
    assert 8 < sub_block(3, 3, 200) < 64
    rows = 2 * r0 * p + p * p
    assert small.test_pose_bytes == pytest.approx(8 * (1000 * rows + 8 * 256 * 64**2), rel=1e-12)
    assert tiny.test_pose_bytes == pytest.approx(8 * 100 * (rows + 8 * 64**2), rel=1e-12)
    per_test_pose = {  # s / second of each stage (module docstring)
        "bound": BOUND_ITERATIONS[1] * (p * p * 2e-9 + 9e-8),
        "exchange": small_pool_starts(a.candidates, opt.starts, m, opt.exact) * (1.2e-5 + 6e-6 * p),
        "refine": REFINE_ITERATIONS * (5e-7 + 2.9e-7 * m * nv),
        "evaluate": 3e-5 + QUANTILE_PASSES * 1.8e-3}
    for stage, rate in per_test_pose.items():
        assert b.stage_seconds[stage] - a.stage_seconds[stage] == pytest.approx(1000 * rate,
                                                                                rel=1e-9)
        assert c.test_pose_seconds[stage] == pytest.approx(12_000 * rate, rel=1e-9)
    assert c.test_pose_seconds["pool"] == 0.0
    assert estimate(_with_test_poses(paper.problem, 1), opt).test_pose_seconds["evaluate"] > 0
    # 100 000 test poses on the 2R arm: about half a GB (the refinement's Jacobians) and minutes,
    # mostly the test poses
    assert 0.4e9 < big.test_pose_bytes < big.memory_bytes < 1e9
    assert big.test_pose_seconds["evaluate"] > 0.5 * big.seconds


def test_the_time_model_is_affine_in_the_pool_and_linear_in_the_starts(paper):
    """The documented rates: pool, bound (below its time limit) and exchange affine in the
    configurations (the loads fixed), exchange proportional to the starts on a large pool."""
    def seconds(**changes):
        return estimate(paper.problem, replace(paper.options, **changes),
                        available=10**12).stage_seconds

    a, b, c = (seconds(candidates=k) for k in (100, 200, 300))
    for stage in ("pool", "bound", "exchange"):
        assert 0 < a[stage] < b[stage] < c[stage]
        assert c[stage] - b[stage] == pytest.approx(b[stage] - a[stage], rel=1e-9)
    assert seconds(candidates=200, starts=8)["exchange"] == pytest.approx(
        2 * seconds(candidates=200, starts=4)["exchange"], rel=1e-12)
    assert seconds(candidates=200, bound_iterations=45)["bound"] == pytest.approx(
        b["bound"] * 45 / BOUND_ITERATIONS[1], rel=1e-12)  # below the typical count: the cap
    assert seconds(candidates=10**6)["bound"] == BOUND_TIME_LIMIT  # the bound's time limit
    assert seconds(refine=False)["refine"] == 0.0


def test_a_real_run_does_no_more_work_than_the_estimate_counts(paper, monkeypatch):
    """The work counts behind the time model, against a real run (counts, not seconds): the
    bound's iterations, the exchange's sweeps per start and the refinement's iterations."""
    from robocal.planning import bound as bound_module
    from robocal.planning import planner as planner_module

    runs = {}
    originals = (bound_module.relaxation_bound, planner_module.refine)

    def bound(*a, **k):
        runs["bound"] = originals[0](*a, **k)
        return runs["bound"]

    def refine(*a, **k):
        runs["refine"] = originals[1](*a, **k)
        return runs["refine"]

    monkeypatch.setattr(bound_module, "relaxation_bound", bound)
    monkeypatch.setattr(planner_module, "refine", refine)
    plan = plan_experiments(paper.problem, paper.options)
    loads = loads_per_configuration(paper.problem.model, paper.options)
    assert 0 < runs["bound"].iterations <= BOUND_ITERATIONS[0 if loads == 1 else 1]
    assert plan.diagnostics.sweeps <= SWEEPS_PER_START * plan.diagnostics.starts_run
    assert 0 < runs["refine"].iterations <= REFINE_ITERATIONS


def test_the_estimate_is_above_the_measured_peak(paper):
    """tracemalloc's peak of a real run stays below the estimate (it errs on the high side)."""
    import tracemalloc

    opt = replace(paper.options, candidates=64, starts=1, refine=False)
    tracemalloc.start()
    plan_experiments(paper.problem, opt)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < estimate(paper.problem, opt).memory_bytes


@pytest.mark.parametrize("changes, match", [
    ({"candidates": 50_000_000}, r"memory for 1200000000 candidates .* lower \[planner\] "
                                 r"candidates \(now 50000000\) or force_directions \(now 24\)"),
    ({"force_directions": 1_000_000}, r"more than the .* available on this machine; lower "
                                      r"\[planner\] candidates \(now 128\) or force_directions"),
])
def test_absurd_pools_are_refused_before_any_work(paper, changes, match):
    opt = replace(paper.options, **changes)
    t = time.perf_counter()
    with pytest.raises(InvalidInput, match=match):
        plan_experiments(paper.problem, opt)
    assert time.perf_counter() - t < 5  # refused, not started (a generous bound, not a target)


def test_absurd_time_names_the_stage_and_key(paper):
    opt = replace(paper.options, candidates=2000, starts=10**6)
    with pytest.raises(InvalidInput, match=r"would take about .* \(exchange: .*more than the 1 day "
                                           r"robocal accepts; .*starts \(now 1000000\)"):
        check_budget(paper.problem, opt, available=10**15)
    assert estimate(paper.problem, replace(paper.options, refine=False)).stage_seconds["refine"] == 0
    assert MAX_SECONDS == 86400


def test_too_many_test_poses_are_refused_naming_the_path_nodes(paper):
    """Memory that the test poses take, more than is available: the refusal says so and names
    [test_path] nodes (and spacing, [[test_poses]]) instead of the pool's keys."""
    big = _with_test_poses(paper.problem, 100_000)
    b = estimate(big, paper.options, available=10**12)
    with pytest.raises(InvalidInput, match=r"and 100000 test poses \(.* of it for the test poses\), "
                                           r"more than the .* available on this machine; use fewer "
                                           r"test poses: lower \[test_path\] nodes or raise its "
                                           r"spacing.*\(now 100000 test poses\)"):
        check_budget(big, paper.options, available=int(b.memory_bytes / 2))
    with pytest.raises(InvalidInput, match=r"lower \[planner\] candidates"):  # the pool's fault
        check_budget(paper.problem, replace(paper.options, candidates=10**6),
                     available=int(OVERHEAD_BYTES * 1.5))



def test_too_long_for_the_test_poses_names_the_path_nodes(paper, monkeypatch):
    """A time limit the test poses' evaluation exceeds (the limit lowered to a minute: 100 000
    test poses are estimated at minutes): the refusal names the stage and [test_path] nodes."""
    big = _with_test_poses(paper.problem, 100_000)
    monkeypatch.setattr(budget_module, "MAX_SECONDS", 60.0)
    with pytest.raises(InvalidInput, match=r"would take about .* \(evaluate: .*\), more than the "
                                           r"1 min robocal accepts; use fewer test poses: lower "
                                           r"\[test_path\] nodes .*\(now 100000 test poses\)"):
        check_budget(big, paper.options, available=10**15)


def test_robocal_plan_refuses_a_long_path_up_front(tmp_path, monkeypatch, capsys):
    """``robocal plan`` on the 2R example with ``[test_path] nodes = 5000`` on a machine with
    less memory than the estimate (291 MB; 250 MB made available here): refused before the
    pool is drawn, the message naming [test_path] nodes; nothing written. (100 000 nodes are
    refused the same way on a machine with less than about 1.2 GB, but their IK alone takes
    about 40 s.)"""
    from robocal import cli
    from robocal.planning import candidates as candidates_module

    text = (ROOT / "scripts/examples/paper_2r_five.toml").read_text()
    assert "nodes = 61" in text
    scenario = tmp_path / "long_path.toml"
    scenario.write_text(text.replace("nodes = 61", "nodes = 5000"))
    monkeypatch.setattr(budget_module, "available_memory", lambda: 250 * 10**6)

    def no_pool(*a, **k):  # the refusal comes before any planning work
        raise AssertionError("the pool was drawn")

    monkeypatch.setattr(candidates_module, "build_pool", no_pool)
    from robocal.planning import planner as planner_module
    monkeypatch.setattr(planner_module, "build_pool", no_pool)
    code = cli.main(["plan", "-q", str(scenario), "-o", str(tmp_path / "plan.json")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USER_ERROR
    assert "5000 test poses" in err and "[test_path] nodes" in err and "250 MB available" in err
    assert not (tmp_path / "plan.json").exists()


def test_available_memory_is_positive():
    assert available_memory() is None or available_memory() > 0


def test_progress_shows_the_running_stage_with_the_estimate():
    out = TtyBuffer()
    bars = StageProgress({"pool": 30.0, "exchange": 50.0}, stream=out)
    time.sleep(0.7)  # the heartbeat refreshes the pool bar, which gets no report
    bars("exchange", 1, 3)
    bars.close()
    text = out.getvalue()
    assert "pool" in text and "of ~30 s est." in text and "1/3" in text and "start" in text
    quiet = io.StringIO()  # not a terminal: nothing is drawn
    StageProgress({"pool": 3.0}, stream=quiet).close()
    assert quiet.getvalue() == ""


@pytest.mark.parametrize("s", [257, 600, 1025])
def test_the_quantiles_blocks_give_the_numbers_of_one_block(s):
    """The quantile's distribution function in blocks of 256 test poses (bounded memory: the
    estimate counts one block) equals the single (s, 4 096) computation bit for bit, density
    included, with a last block of one row folded into the one before."""
    from threadpoolctl import threadpool_limits

    from robocal import quantile

    rng = np.random.default_rng(7)
    lam = rng.uniform(0.0, 1.0, size=(s, 3))
    lam[: s // 5, 2] = 0.0  # planar errors: a zero eigenvalue
    x = rng.uniform(0.5, 8.0, size=s)
    with threadpool_limits(limits=1, user_api="blas"):
        whole = quantile._cdf_squared_block(x, lam, True)
        blocked = quantile._cdf_squared(x, lam, True)
    assert quantile.BLOCK_ROWS == 256 < s
    assert np.array_equal(whole[0], blocked[0]) and np.array_equal(whole[1], blocked[1])
    assert np.all((0 <= blocked[0]) & (blocked[0] <= 1))
