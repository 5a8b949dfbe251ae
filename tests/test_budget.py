"""The planner's resource estimate (robocal.planning.budget): the memory model's arithmetic, the
refusals naming the key to lower, and the progress display."""

from __future__ import annotations

import io
import time
from dataclasses import replace
from pathlib import Path

import pytest

from robocal.errors import InvalidInput
from robocal.planning.budget import (
    BOUND_ITERATIONS,
    BOUND_TIME_LIMIT,
    MAX_SECONDS,
    OVERHEAD_BYTES,
    REFINE_ITERATIONS,
    SWEEPS_PER_START,
    available_memory,
    check_budget,
    estimate,
    loads_per_configuration,
)
from robocal.planning.planner import plan_experiments
from robocal.progress import StageProgress
from robocal.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def paper():
    return load_scenario(ROOT / "scripts/examples/paper_2r_five.toml")


def test_memory_is_linear_in_the_pool_with_the_documented_words(paper):
    """memory = 8 N (2 r p + 24 n + 2 s + 110) + overhead, N = configurations x loads."""
    model = paper.problem.model
    r, p, n, s = model.rows_per_experiment, len(model.parameter_names), 2, len(paper.problem.test_q)
    loads = loads_per_configuration(model, paper.options)
    assert loads == paper.options.force_directions  # elasto-static: no unloaded measurement
    for configurations in (10, 1000):
        opt = replace(paper.options, candidates=configurations)
        b = estimate(paper.problem, opt, available=10**12)
        assert b.candidates == configurations * loads
        assert b.memory_bytes == pytest.approx(
            8 * b.candidates * (2 * r * p + 24 * n + 2 * s + 110) + OVERHEAD_BYTES, rel=1e-12)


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
    with pytest.raises(InvalidInput, match=r"would take about .* \(exchange: .*more than the 1 days "
                                           r"robocal accepts; .*starts \(now 1000000\)"):
        check_budget(paper.problem, opt, available=10**15)
    assert estimate(paper.problem, replace(paper.options, refine=False)).stage_seconds["refine"] == 0
    assert MAX_SECONDS == 86400


def test_available_memory_is_positive():
    assert available_memory() is None or available_memory() > 0


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_shows_the_running_stage_with_the_estimate():
    out = _Tty()
    bars = StageProgress({"pool": 30.0, "exchange": 50.0}, stream=out)
    time.sleep(0.7)  # the heartbeat refreshes the pool bar, which gets no report
    bars("exchange", 1, 3)
    bars.close()
    text = out.getvalue()
    assert "pool" in text and "of ~30 s est." in text and "1/3" in text and "start" in text
    quiet = io.StringIO()  # not a terminal: nothing is drawn
    StageProgress({"pool": 3.0}, stream=quiet).close()
    assert quiet.getvalue() == ""
