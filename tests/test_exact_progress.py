"""The exact search's counts on the progress bar (robocal.planning.exact through
robocal.progress.tick): the subsets enumerated of C(N, m), the branch and bound's nodes of its
cap with the completions, monotone and ending at what the search did; the same results with
and without a reporter; three-argument callables still get only the stage boundaries."""

from __future__ import annotations

from dataclasses import replace

import pytest
from problems import paper_scenario, planar_pool_rows, planar_reflector_problem

from robocal import progress as progress_module
from robocal.criteria import get_criterion
from robocal.planning import exact
from robocal.planning.planner import plan_experiments
from robocal.progress import Reporter, reporting


@pytest.fixture(scope="module")
def rows():
    """Rows of a pool of 18 random configurations of the planar arm with three reflectors."""
    setup = planar_reflector_problem(5)
    return planar_pool_rows(setup, 18, 5)[1], setup[2].scaled_test_rows()


def recorded(search, monkeypatch):
    """``search()`` under a reporter forwarding every tick: its result and the works seen."""
    monkeypatch.setattr(progress_module, "MIN_INTERVAL", 0.0)
    seen = []
    reporter = Reporter(lambda s, d, t, w=None: seen.append(w))
    reporter.begin("exact", 0, 1)
    with reporting(reporter):
        result = search()
    return result, [w for w in seen if w is not None]


def same(a: exact.ExactResult, b: exact.ExactResult) -> bool:
    return (a.design, a.value, a.proven, a.method, a.subsets, a.nodes) == \
        (b.design, b.value, b.proven, b.method, b.subsets, b.nodes)


@pytest.mark.parametrize("name", ["D", "A", "test-pose"])
def test_enumeration_counts_every_subset(rows, monkeypatch, name):
    R, G = rows
    crit = get_criterion(name).bind(G)
    m = 4
    result, works = recorded(lambda: exact.exhaustive_search(R, crit, m), monkeypatch)
    total = exact.subset_count(len(R), m)  # 3 060: three batches
    done = [w.done for w in works]
    assert all(w.unit == "subset" and w.total == total and not w.upper for w in works)
    assert done == sorted(done) and done[-1] == total and len(done) == -(-total // exact.BATCH)
    assert same(result, exact.exhaustive_search(R, crit, m))  # no reporter: the same


@pytest.mark.parametrize("max_subsets", [200, exact.BRANCH_MAX_SUBSETS])
def test_branch_and_bound_counts_its_nodes_of_the_cap(rows, monkeypatch, max_subsets):
    R, G = rows
    crit = get_criterion("D").bind(G)

    def search():
        return exact.branch_and_bound(R, crit, 4, max_subsets=max_subsets)

    result, works = recorded(search, monkeypatch)
    nodes = [w.done for w in works]
    completions = [int(w.within.split("/")[0]) for w in works]
    assert all(w.unit == "node" and w.total == exact.BRANCH_MAX_NODES and w.upper
               and w.within.endswith(f"/{max_subsets} completions") for w in works)
    assert nodes == sorted(nodes) and nodes[-1] == result.nodes > 0
    assert completions == sorted(completions) and completions[-1] <= max_subsets + 512
    assert result.proven == (max_subsets == exact.BRANCH_MAX_SUBSETS)
    assert same(result, search())


def test_the_planners_exact_stage_ticks_and_three_argument_callables_get_the_same(monkeypatch):
    """A pool the exact search enumerates: a four-argument callable sees its subsets counted
    to C(N, m); a three-argument one gets the stage boundaries it always got; the plan is the
    same with either and with none."""
    scenario = paper_scenario(5)
    options = replace(scenario.options, candidates=16, force_directions=1, exact=True)
    monkeypatch.setattr(progress_module, "MIN_INTERVAL", 0.0)
    four, three = [], []
    plan4 = plan_experiments(scenario.problem, options,
                             progress=lambda s, d, t, w=None: four.append((s, d, t, w)))
    plan3 = plan_experiments(scenario.problem, options,
                             progress=lambda s, d, t: three.append((s, d, t)))
    plan0 = plan_experiments(scenario.problem, options)
    starts = plan0.diagnostics.starts_run
    assert three == ([("bound", 0, 1), ("bound", 1, 1)]
                     + [("exchange", k, starts) for k in range(1, starts + 1)]
                     + [("refine", 0, 1), ("refine", 1, 1)])
    works = [w for s, _, _, w in four if s == "exact" and w is not None]
    total = exact.subset_count(16, 5)  # 4 368: five batches
    assert works and [w.done for w in works][-1] == total and all(w.total == total for w in works)
    assert plan0.diagnostics.optimal and len(works) == 5
    for plan in (plan3, plan4):
        assert plan.q.tobytes() == plan0.q.tobytes()
        assert plan.wrench_world.tobytes() == plan0.wrench_world.tobytes()
