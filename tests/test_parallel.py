"""-j N inside a plan: map_blocks and aside give the same numbers for any number of threads, and
the planner's executor path (start 0 refined while the others run) gives the serial plan."""

import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest
from problems import paper_scenario

from robocal.plan_file import dumps_plan, plan_to_dict
from robocal.planning import planner
from robocal.planning.parallel import aside, map_blocks


def _block_record(x):
    """fn(a, b) whose result says which block it came from: a different split would show."""

    def fn(a, b):
        sub = x[a:b]
        return np.full(b - a, a), np.array([sub.sum()]), np.cumsum(sub)

    return fn


@pytest.mark.parametrize("n, block", [(1, 4), (7, 4), (8, 4), (37, 4), (1000, 64)])
def test_same_blocks_for_any_workers(n, block):
    x = np.random.default_rng(0).normal(size=n)
    one = map_blocks(_block_record(x), n, block, 1)
    assert np.array_equal(one[0], np.repeat(np.arange(0, n, block), block)[:n])
    for workers in (2, 3, 5, 64):
        other = map_blocks(_block_record(x), n, block, workers)
        for a, b in zip(one, other):
            assert a.tobytes() == b.tobytes()


def test_caller_and_helper_share_the_blocks():
    names = {}
    helped = threading.Event()

    def fn(a, b):
        names[a] = threading.current_thread().name
        if names[a] != threading.main_thread().name:
            helped.set()
        elif a == 0:  # the caller's first block waits until a helper has done one
            assert helped.wait(30)
        return np.arange(a, b)

    out = map_blocks(fn, 40, 10, 2)
    assert np.array_equal(out, np.arange(40))
    assert names[0] == threading.main_thread().name
    assert any("robocal-block" in name for name in names.values())


def test_an_error_in_a_block_reaches_the_caller():
    def fn(a, b):
        if a == 30:
            raise ValueError("block 30")
        return np.arange(a, b)

    for workers in (1, 2):
        with pytest.raises(ValueError, match="block 30"):
            map_blocks(fn, 40, 10, workers)


def test_nested_maps_stay_on_their_thread():
    def inner(a, b):
        return np.array([threading.current_thread().name])

    def outer(a, b):
        names = map_blocks(inner, 6, 2, 2)
        here = threading.current_thread().name
        return np.array(["robocal-block" not in here or set(names) == {here}])

    assert map_blocks(outer, 8, 2, 2).all()  # a helper's own map runs on that helper


def test_aside_gives_the_value_here_or_on_a_helper():
    x = np.random.default_rng(1).normal(size=(50, 50))
    expected = np.linalg.qr(x)[0]
    for workers in (1, 2, 3):
        jobs = [aside(workers, lambda a: np.linalg.qr(a)[0], x) for _ in range(5)]
        for job in jobs:  # some ran on a helper, the rest (not started yet) here
            assert job.result().tobytes() == expected.tobytes()
    assert aside(1, threading.current_thread).result() is threading.current_thread()


@pytest.mark.parametrize("first_wins", [True, False])
def test_executor_plan_is_the_serial_one_whichever_start_wins(monkeypatch, first_wins):
    """With an executor, start 0 (the bound's) is refined while the others run; the plan is the
    serial one whether that refinement is kept or another start wins and is refined after."""
    scenario = paper_scenario(5)
    options = replace(scenario.options, candidates=32, force_directions=8, exact=False)
    start_task, refined = planner._start_task, planner._refined

    def start(rows, criteria, m, seed, seed_design, max_sweeps, workers=1):
        res = start_task(rows, criteria, m, seed, seed_design, max_sweeps, workers)
        worse = bool(seed_design) != first_wins  # the others, or start 0 itself
        return replace(res, value=10 * res.value) if worse else res

    designs = []

    def refine(problem, options, pool, criterion, design):
        designs.append(design)
        return refined(problem, options, pool, criterion, design)

    monkeypatch.setattr(planner, "_start_task", start)
    monkeypatch.setattr(planner, "_refined", refine)
    seq = planner.plan_experiments(scenario.problem, options)
    assert len(designs) == 1
    with ThreadPoolExecutor(max_workers=2) as pool:
        par = planner.plan_experiments(scenario.problem, options, executor=pool, workers=2)
    assert dumps_plan(plan_to_dict(par, "planar2r")) == dumps_plan(plan_to_dict(seq, "planar2r"))
    assert par.diagnostics.start_values == seq.diagnostics.start_values
    assert par.diagnostics.refined
    if first_wins:  # the design refined meanwhile is the one kept: no second refinement
        assert designs[1:] == designs[:1]
    else:  # start 0's refinement is dropped and the winner refined
        assert len(designs) == 3 and designs[2] == designs[0] != designs[1]
