"""The planner's progress reports (robocal.progress): the three-argument reports as before, the
work counted inside the stages against what the stages really did, the rate limit, the plan
unchanged by reporting, interrupts from inside a stage, and the bar's text."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from problems import TtyBuffer, paper_scenario

from robocal import progress as progress_module
from robocal.plan_file import dumps_plan, plan_to_dict
from robocal.planning import bound as bound_module
from robocal.planning.planner import plan_experiments
from robocal.progress import Reporter, StageProgress, Work, reporting, tick


@pytest.fixture(scope="module")
def small():
    scenario = paper_scenario(5)
    return scenario, replace(scenario.options, candidates=32, force_directions=8)


def _boundaries(starts: int) -> list[tuple]:
    return ([("bound", 0, 1), ("bound", 1, 1)] + [("exchange", k, starts)
                                                  for k in range(1, starts + 1)]
            + [("refine", 0, 1), ("refine", 1, 1)])


def test_three_argument_callables_get_the_same_reports_as_before(small):
    scenario, options = small
    seen = []
    plan = plan_experiments(scenario.problem, options, progress=lambda s, d, t: seen.append((s, d, t)))
    assert seen == _boundaries(plan.diagnostics.starts_run)


def test_work_counts_are_what_the_stages_did(small, monkeypatch):
    """Every tick forwarded (no rate limit): the bound's last iteration is the iterations it
    ran, the exchange visited m positions per sweep, the refinement counts 1, 2, ... ."""
    scenario, options = small
    monkeypatch.setattr(progress_module, "MIN_INTERVAL", 0.0)
    runs = []
    original = bound_module.relaxation_bound

    def recorded(*a, **k):
        runs.append(original(*a, **k))
        return runs[-1]

    monkeypatch.setattr(bound_module, "relaxation_bound", recorded)
    seen = []
    plan = plan_experiments(scenario.problem, options,
                            progress=lambda s, d, t, w=None: seen.append((s, d, t, w)))
    m, starts = options.experiments, plan.diagnostics.starts_run
    assert [x[:3] for x in seen if x[3] is None and x[:3] not in (("exchange", 0, starts),
                                                                  ("exact", 0, 1))] \
        == _boundaries(starts)
    bound = [x[3] for x in seen if x[0] == "bound" and x[3] is not None]
    assert [w.done for w in bound] == list(range(1, runs[0].iterations + 1))
    assert all(w.unit == "iteration" and w.upper and w.total == options.bound_iterations
               for w in bound)
    positions = [x for x in seen if x[0] == "exchange" and x[3] is not None]
    assert len(positions) == plan.diagnostics.sweeps * m  # no sweep is cut short
    assert all(1 <= w.done <= w.total == m and w.within.startswith("sweep ")
               for *_, w in positions)
    for k in range(starts):  # the positions of start k are reported with k starts done
        done = [w.done for s, d, t, w in positions if d == k]
        assert done == list(range(1, m + 1)) * (len(done) // m) and done
    refine = [x[3].done for x in seen if x[0] == "refine" and x[3] is not None]
    assert refine == list(range(1, len(refine) + 1)) and 0 < len(refine) <= 100


def test_reporting_does_not_change_the_plan(small, monkeypatch):
    scenario, options = small
    quiet = dumps_plan(plan_to_dict(plan_experiments(scenario.problem, options), "planar2r"))
    monkeypatch.setattr(progress_module, "MIN_INTERVAL", 0.0)
    loud = plan_experiments(scenario.problem, options, progress=lambda *a: None)
    assert dumps_plan(plan_to_dict(loud, "planar2r")) == quiet


@pytest.mark.parametrize("stage", ["bound", "exchange", "refine"])
def test_interrupt_inside_a_stage_keeps_a_valid_plan(small, monkeypatch, stage):
    scenario, options = small
    monkeypatch.setattr(progress_module, "MIN_INTERVAL", 0.0)

    def progress(s, d, t, work=None):
        if s == stage and work is not None and work.done == 2:
            raise KeyboardInterrupt

    try:
        plan = plan_experiments(scenario.problem, options, progress=progress)
    except KeyboardInterrupt:  # would stop the pytest session
        pytest.fail(f"KeyboardInterrupt inside the {stage} propagated out of the planner")
    assert plan.diagnostics.interrupted and not plan.diagnostics.refined
    assert len(plan.q) == options.experiments and np.isfinite(plan.evaluation.max_rms_error)


def test_ticks_are_rate_limited_and_go_nowhere_without_a_reporter(monkeypatch):
    clock = iter([0.0, 0.05, 0.099, 0.1, 0.15, 0.31])
    monkeypatch.setattr(progress_module.time, "monotonic", lambda: next(clock))
    seen = []
    reporter = Reporter(lambda s, d, t, w: seen.append((s, d, t, w)))
    tick("iteration", 99)  # no reporter installed: nothing, and no clock read
    with reporting(reporter):
        reporter("bound", 0, 1)
        for it in range(1, 7):
            tick("iteration", it, 50, upper=True)
    tick("iteration", 7)
    assert seen[0] == ("bound", 0, 1, None)
    assert [w.done for *_, w in seen[1:]] == [1, 4, 6]  # at 0, 0.1 and 0.31 s
    assert Reporter(lambda s, d, t: None).takes_work is False
    assert Reporter(lambda *a: None).takes_work and Reporter(None).takes_work is False


def test_work_describes_itself():
    assert Work("iteration", 140, 3000, upper=True).describe() == "iteration 140 of <= 3000"
    assert Work("position", 12, 30, within="sweep 3").describe() == "sweep 3, position 12/30"
    assert Work("iteration", 7).describe() == "iteration 7"


def test_the_bar_shows_the_count_the_fraction_and_the_estimate():
    out = TtyBuffer()
    bars = StageProgress({"bound": 40.0, "exchange": 5.0}, stream=out)
    bars("bound", 0, 1, Work("iteration", 750, 3000, upper=True))
    assert bars.bars["bound"].n == 750 and bars.bars["bound"].total == 3000  # real fraction
    bars("exchange", 1, 3, Work("position", 4, 5, within="sweep 2"))
    assert bars.bars["exchange"].n == 1 and bars.bars["exchange"].total == 3  # starts
    bars.close()
    text = out.getvalue()
    assert "25%" in text and "750/3000 iterations, at most; 0 s of ~40 s est." in text
    assert "1/3 starts, start 2: sweep 2, position 4/5; 0 s of ~5 s est." in text
