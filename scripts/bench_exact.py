"""The 6-axis battery of issue 14: does the planner find the best design of a small pool?

Random small problems (a seed each): a UR10, KUKA KR 270 or FANUC M-710iC with 3 reflectors,
geometric or combined (geometric + joint compliances) model, position measurement, 16-40
candidates (the user's configurations; combined: configurations x (1 force direction + 1
unloaded)), m from the identifiability minimum (ceil(p / 9)) to twice it, every criterion. The
reference is the exhaustive optimum over the pool (:func:`robocal.planning.exact.exhaustive_search`,
which counts only designs that identify every parameter) when C(N, m) <= ``--reference-max``,
else the branch and bound when it proves the optimum, else the case is left out.

For each case it reports whether the exchange alone (``exact=False``) and the whole planner
(``exact=True``: enumeration or branch and bound on small pools) reach the reference, the gap of
a miss and whether the planner proved its design. Usage::

    python scripts/bench_exact.py --trials 10 --seed 2 --reference-max 40000 --no-planner

Measured (2 cores shared with other jobs, load 4-6; 70 cases of 16-23 candidates, the command
above): the exchange alone found the optimum in 62 of 70 cases from 24 starts (before issue 14;
misses: test-pose-mean 4, E 2, condition 2; mean gap 10 %, worst 30 %) and in 68 of 70 from the
budgeted 48 starts (misses: test-pose-mean 21 %, condition 0.07 %; 96 starts: the same 68) at
1.7x the exchange time. The planner itself enumerates all of these pools (C(N, m) <= 50 000),
so its plans are the proven optimum.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import defaultdict
from dataclasses import dataclass
from functools import cache

import numpy as np

import robocal
from robocal.criteria import CRITERIA, get_criterion
from robocal.criteria.d_optimality import DOptimality
from robocal.measurements import get_measurement
from robocal.models import build_model
from robocal.planning import exact
from robocal.planning.candidates import build_pool
from robocal.planning.exchange import exchange, greedy_start

ROBOTS = ("ur10", "kuka_kr270_r2700", "fanuc_m710ic_50")
TOOL_POINTS = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]
KINDS = ("geometric", "combined")
FORCE_DIRECTIONS = 1
"""Force directions per configuration of a combined case (plus one unloaded measurement)."""
FORCE_MAX = 500.0
"""Calibration force of a combined case, N."""
TEST_POSES = 6


@dataclass(frozen=True)
class Case:
    """One random small problem: the planner's inputs and the pool it builds from them."""

    label: str
    problem: robocal.Problem
    configurations: np.ndarray
    m: int
    rows: np.ndarray
    options: dict

    def criterion(self, name: str):
        return get_criterion(name).bind(self.problem.scaled_test_rows())


@cache
def _model(robot_name: str, kind: str):
    robot = robocal.load_robot(robot_name, None, TOOL_POINTS)
    return robot, build_model(robot, kind, get_measurement("position"), 0, FORCE_MAX)


def battery_case(seed: int, max_subsets: int, kinds=KINDS, min_subsets: int = 0) -> Case:
    """A random small problem of the battery drawn from ``seed``: robot, model kind, pool size N
    (16-40 candidates; combined: a multiple of the loads per configuration), m (from the
    identifiability minimum to twice it), test poses and the user's configurations. (N, m) are
    drawn again until ``min_subsets`` < C(N, m) <= ``max_subsets`` (brute force stays
    feasible)."""
    rng = np.random.default_rng(seed)
    robot_name = ROBOTS[int(rng.integers(len(ROBOTS)))]
    kind = kinds[int(rng.integers(len(kinds)))]
    robot, model = _model(robot_name, kind)
    loads = 1 if kind == "geometric" else FORCE_DIRECTIONS + 1
    m_min = identifiability_minimum(robot_name, kind)
    while True:
        configurations = int(rng.integers(math.ceil(16 / loads), 40 // loads + 1))
        m = int(rng.integers(m_min, 2 * m_min + 1))
        count = exact.subset_count(configurations * loads, m)
        if m <= configurations * loads and min_subsets < count <= max_subsets:
            break
    span = robot.upper - robot.lower
    test_q = robot.lower + span * rng.random((TEST_POSES, robot.dof))
    cand = robot.lower + span * rng.random((configurations, robot.dof))
    problem = robocal.Problem(model, 5e-5, test_q, np.zeros((TEST_POSES, 6)))
    options = dict(force_directions=FORCE_DIRECTIONS, force_max=FORCE_MAX, seed=int(seed % 1000))
    pool = build_pool(model, configurations, FORCE_DIRECTIONS, FORCE_MAX, problem.row_sigma,
                      np.random.default_rng(options["seed"]), candidates=cand)
    return Case(f"{robot_name} {kind}", problem, cand, m, np.array(pool.rows), options)


@cache
def identifiability_minimum(robot_name: str, kind: str) -> int:
    """The fewest experiments of which some design identifies every parameter: from ceil(p / r)
    up, the first m for which a D-optimal exchange on a 60-configuration pool finds one."""
    robot, model = _model(robot_name, kind)
    rng = np.random.default_rng(0)
    cand = robot.lower + (robot.upper - robot.lower) * rng.random((60, robot.dof))
    sigma = np.full(model.rows_per_experiment, 5e-5)
    rows = build_pool(model, 60, FORCE_DIRECTIONS, FORCE_MAX, sigma, rng, candidates=cand).rows
    m = math.ceil(len(model.parameter_names) / model.rows_per_experiment)
    crit = get_criterion("D")
    while True:
        for seed in range(4):
            start = greedy_start(rows, m, np.random.default_rng(seed), random_first=m)
            if np.isfinite(exchange(rows, crit, start).value):
                return m
        m += 1


def planner_on_case(case: Case, criterion: str, exact_search: bool):
    """The planner on the case's configurations (no refinement: the pool's design)."""
    options = robocal.PlannerOptions(case.m, criterion=criterion, exact=exact_search,
                                     refine=False, bound_iterations=300, **case.options)
    return robocal.plan_experiments(case.problem, options, candidates=case.configurations)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=12, help="random problems (x 7 criteria)")
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--reference-max", type=int, default=100_000,
                        help="largest C(N, m) of a case (the reference enumerates them)")
    parser.add_argument("--reference-min", type=int, default=0,
                        help="only cases with more subsets (e.g. 50000: pools the planner does "
                             "not enumerate)")
    parser.add_argument("--no-planner", action="store_true", help="the exchange alone only")
    parser.add_argument("--max-starts", type=int, default=exact.SMALL_POOL_MAX_STARTS,
                        help="exchange starts at most on a small pool (24: before issue 14's "
                             "budgeted starts)")
    args = parser.parse_args(argv)
    exact.SMALL_POOL_MAX_STARTS = args.max_starts
    rng = np.random.default_rng(args.seed)
    hits = defaultdict(lambda: [0, 0, 0, 0])  # exchange hits, planner hits, proven, cases
    gaps: list[float] = []
    t_ex = t_pl = t_ref = 0.0
    for trial in range(args.trials):
        case = battery_case(int(rng.integers(0, 2**31 - 1)), args.reference_max,
                            min_subsets=args.reference_min)
        print(f"trial {trial}: {case.label} N={len(case.rows)} m={case.m} "
              f"C={exact.subset_count(len(case.rows), case.m)}", flush=True)
        t = time.perf_counter()
        crits = [case.criterion(name) for name in CRITERIA]
        refs = exact.exhaustive_searches(case.rows, crits, case.m)
        t_ref += time.perf_counter() - t
        for name, crit, ref in zip(CRITERIA, crits, refs):
            if not np.isfinite(ref.value):
                print(f"  {name:15s} no design identifies every parameter")
                continue
            t = time.perf_counter()
            ex = planner_on_case(case, name, exact_search=False)
            t_ex += time.perf_counter() - t
            tol = 1e-9 * abs(ref.value)
            row = hits[name]
            row[3] += 1
            row[0] += ex.diagnostics.exchange_value <= ref.value + tol
            line = f"  {name:15s} ref {ref.value:.6g} exchange {ex.diagnostics.exchange_value:.6g}"
            if ex.diagnostics.exchange_value > ref.value + tol:
                gaps.append(_gap(crit, ex.diagnostics.exchange_value, ref.value,
                                 case.rows.shape[-1]))
                line += f" (gap {gaps[-1]:.2%})"
            if not args.no_planner:
                t = time.perf_counter()
                pl = planner_on_case(case, name, exact_search=True)
                t_pl += time.perf_counter() - t
                row[1] += pl.diagnostics.exchange_value <= ref.value + tol
                row[2] += pl.diagnostics.optimal
                line += (f" planner {pl.diagnostics.exchange_value:.6g}"
                         f"{' proven' if pl.diagnostics.optimal else ''}")
            print(line, flush=True)
    print("\ncriterion        exchange   planner   proven   cases")
    tot = [0, 0, 0, 0]
    for name in CRITERIA:
        row = hits[name]
        tot = [a + b for a, b in zip(tot, row)]
        print(_table_row(name, row, args.no_planner))
    print(_table_row("all", tot, args.no_planner))
    if gaps:
        print(f"misses of the exchange: mean gap {np.mean(gaps):.2%}, worst {np.max(gaps):.2%}")
    print(f"time: reference {t_ref:.1f} s, exchange-only plans {t_ex:.1f} s, "
          f"planner {t_pl:.1f} s")
    return 0


def _gap(criterion, found: float, best: float, parameters: int) -> float:
    """How far a design is from the best: D and O1 (value -log det M~) by the determinant's
    ratio per parameter, det(M_best)^(1/p) / det(M)^(1/p) - 1; the others by the minimised
    value's relative excess."""
    if isinstance(criterion, DOptimality):
        return math.expm1((found - best) / parameters)
    return (found - best) / abs(best)


def _table_row(name: str, row, no_planner: bool) -> str:
    planner = ("-", "-") if no_planner else (_rate(row[1], row[3]), _rate(row[2], row[3]))
    return f"{name:15s} {_rate(row[0], row[3]):>9s} {planner[0]:>9s} {planner[1]:>8s} {row[3]:6d}"


def _rate(a: int, n: int) -> str:
    return f"{a}/{n}" if n else "-"


if __name__ == "__main__":
    raise SystemExit(main())
