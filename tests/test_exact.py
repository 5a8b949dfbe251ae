"""Exact designs on small pools (robocal.planning.exact): enumeration against brute force, branch
and bound against enumeration, the node bound's validity, the planner's proof, the time estimate
of the exact search, and the batteries of random small problems (planar; 6-axis geometric and
combined, from scripts/bench_exact.py) on which the exchange must find the optimum in >= 95 % of
cases."""

import itertools
import math

import numpy as np
import pytest
from problems import load_script, planar_pool_rows, planar_reflector_problem

import robocal
from robocal.criteria import CRITERIA, get_criterion
from robocal.plan_file import plan_to_dict
from robocal.planning import exact


@pytest.fixture(scope="module")
def setup():
    return planar_reflector_problem(1)


def pool_rows(setup, N, seed):
    return planar_pool_rows(setup, N, seed)


def criteria(problem):
    G = problem.scaled_test_rows()
    return [get_criterion(name).bind(G) for name in CRITERIA]


def brute_force(rows, criterion, m):
    best, design = np.inf, None
    for S in itertools.combinations(range(len(rows)), m):
        flat = rows[list(S)].reshape(-1, rows.shape[-1])
        v = criterion.value(flat.T @ flat)  # inf unless every parameter is identified
        if v < best:
            best, design = v, S
    return best, design


def test_subset_count():
    assert exact.subset_count(16, 6) == 8008
    assert exact.subset_count(40, 4) == 91390


def test_exhaustive_matches_brute_force(setup):
    _, rows = pool_rows(setup, 10, 3)
    for crit in criteria(setup[2]):
        res = exact.exhaustive_search(rows, crit, 3)
        best, design = brute_force(rows, crit, 3)
        assert res.proven and res.method == "exhaustive" and res.subsets == 120
        assert res.value == pytest.approx(best, rel=1e-9), crit.name
        assert res.design == design


def test_branch_and_bound_matches_enumeration(setup):
    _, rows = pool_rows(setup, 18, 5)
    for crit in criteria(setup[2]):
        if not exact.has_bound(crit):
            assert crit.name == "condition"  # not convex in the weights: no bound
            continue
        ex = exact.exhaustive_search(rows, crit, 4)
        bb = exact.branch_and_bound(rows, crit, 4)
        assert bb.proven and bb.method == "branch-and-bound"
        assert bb.value == pytest.approx(ex.value, rel=1e-9), crit.name


def test_node_bound_is_below_every_completion(setup):
    _, rows = pool_rows(setup, 14, 7)
    for crit in criteria(setup[2]):
        if not exact.has_bound(crit):
            continue
        fixed, free = [0, 5], np.arange(6, 14)
        M = np.einsum("crp,crq->pq", rows[fixed], rows[fixed])
        lb = exact.node_bound(crit, M, rows[free], 2)
        values = []
        for S in itertools.combinations(free, 2):
            flat = rows[fixed + list(S)].reshape(-1, rows.shape[-1])
            values.append(crit.value(flat.T @ flat))
        assert lb <= min(values) + 1e-12 * abs(min(values)), crit.name
        assert np.isfinite(lb)


def test_exact_search_gives_up_on_large_pools(setup):
    _, rows = pool_rows(setup, 80, 2)
    crit = get_criterion("condition")
    assert exact.exact_search(rows, crit, 6) is None  # no bound, too many subsets


def test_planner_proves_the_optimum_on_a_small_pool(setup):
    robot, model, problem = setup
    cand, rows = pool_rows(setup, 16, 11)
    plan = robocal.plan_experiments(problem, robocal.PlannerOptions(3, refine=False),
                                    candidates=cand)
    assert plan.diagnostics.optimal
    assert plan.diagnostics.optimality_note.startswith("optimal over the pool (proven")
    crit = get_criterion("test-pose").bind(problem.scaled_test_rows())
    best, _ = brute_force(rows, crit, 3)
    assert plan.evaluation.criteria["test-pose"] == pytest.approx(best, rel=1e-9)
    search = plan_to_dict(plan)["search"]
    assert search["optimal"] is True and "proven" in search["optimality_note"]


def test_battery_exchange_finds_the_exhaustive_optimum(setup):
    """Random problems: 16-40 candidates, m from the identifiability minimum to twice it, every
    criterion; the planner's exchange alone (``exact=False``) against enumeration. Only designs
    that identify every parameter count (``Criterion.value`` is inf otherwise)."""
    robot, model, problem = setup
    _, rows = pool_rows(setup, 4, 0)
    per_experiment = np.linalg.matrix_rank(rows[0])  # the planar arm's z rows are zero
    m_min = math.ceil(len(model.parameter_names) / per_experiment)
    rng = np.random.default_rng(2024)
    hits = total = 0
    misses = []
    for trial in range(5):
        N = int(rng.integers(16, 41))
        m = int(rng.integers(m_min, 2 * m_min + 1))
        while exact.subset_count(N, m) > 20_000:  # brute force stays quick
            N -= 1
        cand, rows = pool_rows(setup, N, 100 + trial)
        for crit in criteria(problem):
            optimum = exact.exhaustive_search(rows, crit, m).value
            if not np.isfinite(optimum):
                continue
            options = robocal.PlannerOptions(m, criterion=crit.name, exact=False, refine=False,
                                             bound_iterations=300)
            plan = robocal.plan_experiments(problem, options, candidates=cand)
            found = plan.diagnostics.exchange_value
            total += 1
            if found <= optimum + 1e-9 * abs(optimum):
                hits += 1
            else:
                misses.append((trial, N, m, crit.name, found, optimum))
    assert total >= 20
    assert hits >= 0.95 * total, misses


def test_exhaustive_searches_share_one_enumeration(setup):
    """Several criteria in one enumeration give each criterion's own exhaustive optimum, and the
    certified lower bounds of the fast path are below every exact value."""
    _, rows = pool_rows(setup, 12, 4)
    crits = criteria(setup[2])
    together = exact.exhaustive_searches(rows, crits, 4)
    for crit, res in zip(crits, together):
        best, design = brute_force(rows, crit, 4)
        assert res.value == pytest.approx(best, rel=1e-9), crit.name
        if exact._monotone(crit):
            subsets = exact._combinations(range(len(rows)), 4)
            info = np.einsum("crp,crq->cpq", rows, rows)
            Ms = info[subsets].sum(axis=1)
            lower = exact._ridged_values(crit, Ms)
            values = np.array([crit.value(M) for M in Ms])
            finite = np.isfinite(values)
            assert np.all(lower[finite] <= values[finite] + 1e-12 * np.abs(values[finite])), crit.name
            np.testing.assert_allclose(lower[finite], values[finite], rtol=1e-6)


def test_small_pool_starts_budget():
    assert exact.small_pool_starts(500, 3, 8) == 3  # large pools: the user's starts
    assert exact.small_pool_starts(18, 3, 7) == exact.SMALL_POOL_MAX_STARTS  # N m = 126
    assert exact.small_pool_starts(40, 3, 10) == exact.SMALL_POOL_START_BUDGET // 400
    assert exact.small_pool_starts(64, 3, 12) == exact.SMALL_POOL_STARTS
    assert exact.small_pool_starts(64, 100, 12) == 100  # more asked: more run
    # a pool the planner enumerates: the enumeration decides, the starts stay few
    assert exact.subset_count(18, 7) <= exact.EXHAUSTIVE_MAX_SUBSETS
    assert exact.small_pool_starts(18, 3, 7, exact=True) == exact.SMALL_POOL_STARTS


def test_battery_6_axis_exchange_finds_the_exhaustive_optimum():
    """Issue 14: random 6-axis problems (UR10 / KR 270 / M-710iC, 3 reflectors; a geometric and
    a combined model; 16-40 candidates, m from the identifiability minimum to twice it), every
    criterion: the planner's exchange alone (``exact=False``; on these pools the planner itself
    enumerates) against the exhaustive optimum over designs that identify every parameter. The
    larger battery is ``scripts/bench_exact.py``."""
    bench = load_script("bench_exact")
    rng = np.random.default_rng(2024)
    hits = total = 0
    misses = []
    for kind in bench.KINDS:
        case = bench.battery_case(int(rng.integers(0, 2**31 - 1)), 5_000, kinds=(kind,))
        crits = [case.criterion(name) for name in CRITERIA]
        for crit, ref in zip(crits, exact.exhaustive_searches(case.rows, crits, case.m)):
            if not np.isfinite(ref.value):
                continue
            found = bench.planner_on_case(case, crit.name, exact_search=False)
            total += 1
            if found.diagnostics.exchange_value <= ref.value + 1e-9 * abs(ref.value):
                hits += 1
            else:
                misses.append((case.label, len(case.rows), case.m, crit.name,
                               found.diagnostics.exchange_value, ref.value))
    assert total >= 12
    assert hits >= 0.95 * total, misses


def test_budget_counts_the_exact_search(setup):
    """The planner's time estimate includes the enumeration of a small pool (per subset, growing
    as p^3) and the branch and bound's node and completion limits where that runs; nothing when
    exact is off."""
    from robocal.planning.budget import estimate

    robot, model, problem = setup
    cand, _ = pool_rows(setup, 16, 11)
    p = len(model.parameter_names)
    options = robocal.PlannerOptions(3, refine=False)
    est = estimate(problem, options, candidates=cand).stage_seconds["exact"]
    fixed, cubic = exact.ENUMERATION_SECONDS_PER_SUBSET
    assert est == pytest.approx(560 * (fixed + cubic * (p / 33) ** 3))  # C(16, 3) subsets
    off = robocal.PlannerOptions(3, refine=False, exact=False)
    assert estimate(problem, off, candidates=cand).stage_seconds["exact"] == 0.0
    big, _ = pool_rows(setup, 60, 3)  # C(60, 8) subsets: branch and bound for test-pose
    bb = robocal.PlannerOptions(8, refine=False)
    scale = (p / 33) ** 3
    assert estimate(problem, bb, candidates=big).stage_seconds["exact"] == pytest.approx(
        exact.BRANCH_MAX_SUBSETS * (fixed + cubic * scale)
        + exact.BRANCH_MAX_NODES * exact.BRANCH_SECONDS_PER_NODE * scale)
    cond = robocal.PlannerOptions(8, criterion="condition", refine=False)
    assert estimate(problem, cond, candidates=big).stage_seconds["exact"] == 0.0


def test_branch_and_bound_stops_at_its_counts_not_the_clock(setup):
    """The same inputs give the same (unproven) design whatever the machine's speed: the search
    stops after a number of completions, and reports that it did not finish."""
    _, rows = pool_rows(setup, 18, 5)
    crit = get_criterion("D")
    a = exact.branch_and_bound(rows, crit, 4, max_subsets=200)
    b = exact.branch_and_bound(rows, crit, 4, max_subsets=200)
    assert not a.proven and a.design == b.design and a.value == b.value
    assert "not proven" in a.note
    full = exact.branch_and_bound(rows, crit, 4)
    assert full.proven and full.value <= a.value
