"""The planner: choose m experiments (configuration and calibration force) for a criterion.

1. A candidate pool (:mod:`robocal.planning.candidates`): a seeded Sobol draw that keeps the
   problem's constraints, or the user's configurations.
2. For a criterion with a certified bound (test-pose: the convex relaxation of
   :mod:`robocal.planning.bound`), a lower bound and weights whose m largest seed the first start.
3. Several seeded starts improved by exchange (:mod:`robocal.planning.exchange`), first for the
   criterion's smooth surrogate if it has one; they may run on a caller's
   ``concurrent.futures`` executor.
4. Continuous refinement of the best design (:mod:`robocal.planning.refine`).
5. An exact evaluation of every measure (:func:`robocal.evaluation.evaluate`).
6. The execution order from the home pose and back, moves checked against the cell
   (:mod:`robocal.planning.ordering`).

With a laser tracker (``problem.line_of_sight``) the pool leaves out poses where no target is
seen and zeroes the rows of hidden targets; the refinement keeps each experiment's seen targets
in sight and is re-checked exactly (:mod:`robocal.planning.visibility`).

The criterion is an object of :mod:`robocal.criteria` (a name is converted once, in
:class:`PlannerOptions`); nothing here depends on which one it is.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..criteria import Criterion
from ..errors import InvalidInput, UnidentifiableParameters
from ..evaluation import Evaluation, evaluate
from ..models import IdentificationModel
from ..progress import Reporter, reporting
from .bound import RelaxationBound
from .budget import check_budget
from .candidates import CandidatePool, build_pool
from .exact import prove_on_pool, small_pool_starts, start_random_first
from .exchange import ExchangeResult, exchange, greedy_start
from .problem import PlannerOptions, Problem

if TYPE_CHECKING:
    from ..program import OrderResult
from .refine import refine
from .visibility import sight_keeping

SURROGATE_SWEEPS = 4
"""Exchange sweeps on the weighted-sum surrogate before the exchange on the criterion itself."""


@dataclass(frozen=True)
class LowerBound:
    """Certified lower bound of the max RMS error over designs drawn from the candidate pool
    (the Sobol draw or the user's poses), from :meth:`robocal.criteria.Criterion.lower_bound`
    (test-pose: the convex relaxation of :mod:`robocal.planning.bound`).

    Attributes:
        max_rms_error: sqrt of the bound on max_j eta_j, m.
        gap: plan's max RMS error / bound - 1 (negative when refinement left the pool's grid).
        gap_eta: the same on eta (m^2).
        relaxed_max_rms_error: max RMS error of the relaxed (weighted) design found, m.
    """

    max_rms_error: float
    gap: float
    gap_eta: float
    relaxed_max_rms_error: float

    @property
    def below_pool_bound(self) -> bool:
        return self.gap < 0


@dataclass(frozen=True)
class Diagnostics:
    pool_size: int
    starts_run: int
    start_values: tuple[float, ...]
    sweeps: int
    exchange_value: float
    refined: bool
    refine_gain: float
    interrupted: bool
    seconds: float
    stage_seconds: dict[str, float] = field(default_factory=dict)
    user_pool: bool = False
    """The pool is the user's configurations (``candidates=``), not a Sobol draw: the lower
    bound holds over those poses."""
    optimal: bool = False
    """The exchange's design was proven best over the pool (:mod:`robocal.planning.exact`)."""
    optimality_note: str = ""
    """What the exact search proved ("optimal over the pool (proven: ...)"), or "" if not run."""


@dataclass(frozen=True)
class Plan:
    """The chosen experiments and everything known about them."""

    problem: Problem
    options: PlannerOptions
    q: np.ndarray
    wrench_world: np.ndarray
    evaluation: Evaluation
    lower_bound: LowerBound | None
    diagnostics: Diagnostics
    order: OrderResult | None = None
    """Execution order from the home pose and back (:mod:`robocal.planning.ordering`)."""


def _start_task(rows, criteria: tuple[Criterion, ...], m: int, seed: int, seed_design,
                max_sweeps: int, workers: int = 1) -> ExchangeResult:
    """One start: a seeded (or given) start design improved by exchange for each criterion in
    turn (the last one is the criterion itself); ``workers`` threads over candidate blocks.

    BLAS runs on one thread here as in the planner itself, so that a start run on another
    process or machine (an executor's worker) gives the same bits as a local one."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _start(rows, criteria, m, seed, seed_design, max_sweeps, workers)


def _start(rows, criteria, m, seed, seed_design, max_sweeps, workers) -> ExchangeResult:
    rng = np.random.default_rng(seed)
    design = greedy_start(rows, m, rng, random_first=start_random_first(len(rows), m),
                          seed_design=seed_design)
    sweeps = evaluations = 0
    for k, criterion in enumerate(criteria):
        # the smooth surrogates only steer the start: a few sweeps are enough
        sweeps_here = max_sweeps if k == len(criteria) - 1 else min(max_sweeps, SURROGATE_SWEEPS)
        res = exchange(rows, criterion, design, sweeps_here, workers=workers)
        design, sweeps, evaluations = res.design, sweeps + res.sweeps, evaluations + res.evaluations
    return ExchangeResult(design, res.value, sweeps, evaluations)


def _refined(problem: Problem, options: PlannerOptions, pool: CandidatePool,
             criterion: Criterion, design) -> tuple[np.ndarray, np.ndarray, bool, float]:
    """The continuous refinement of ``design``: (q, wrench_world, refined, relative gain); the
    pool's poses unchanged if the refinement is not accepted (sight and collisions re-checked
    exactly). A function of its arguments only, whenever it runs."""
    model = problem.model
    q, w = pool.q[list(design)], pool.wrench_world[list(design)]
    sight = sight_keeping(problem, pool, design)
    res = refine(model, criterion, q, w, problem.row_sigma, options.force_max,
                 constraints=problem.constraints + sight.constraints,
                 row_mask=sight.row_mask, accept=sight.accept, backtrack=sight.backtrack,
                 wrench_of=None if options.loads is None else
                 options.loads.wrench_of(model.robot, w))
    if not (res.accepted and sight.holds(res.q)):  # exact re-check: sight and collisions
        return q, w, False, 0.0
    gain = (res.start_value - res.value) / abs(res.start_value) if res.start_value else 0.0
    return res.q, res.wrench_world, True, gain


def _check_rows_enough(model: IdentificationModel, m: int) -> None:
    p, r = len(model.parameter_names), model.rows_per_experiment
    if m * r < p:
        raise UnidentifiableParameters(
            model.parameter_names,
            f"{m} experiment(s) give {m * r} measurement rows for {p} parameters; "
            f"use at least {math.ceil(p / r)} experiments",
        )


def plan_experiments(problem: Problem, options: PlannerOptions, executor: Executor | None = None,
                     progress=None, blas_threads: int | None = 1,
                     candidates: np.ndarray | None = None, workers: int = 1) -> Plan:
    """Plan the calibration experiments.

    Args:
        problem: model, noise, test poses and constraints.
        options: number of experiments, criterion, search effort, seed.
        executor: optional ``concurrent.futures`` executor for the exchange starts after the
            first; this process runs the first (the bound seeds it: mostly the best) on
            ``workers`` threads, then refines its design while the others run on the executor
            (kept if it is the best one).
        progress: optional callable ``progress(stage: str, done: int, total: int)``, called at
            the stage boundaries; one that takes a fourth argument also gets the work done
            inside the stages (:class:`robocal.progress.Work`: the bound's and the
            refinement's iterations, the exchange's sweeps and positions; the tuples are
            listed in :mod:`robocal.progress`).
        candidates: the user's configurations (N, n), rad or m, to choose the experiments from
            instead of a Sobol draw (e.g. taught poses); each must be within the joint limits
            and keep every constraint. Force directions are still drawn per configuration.
            The experiments are then exactly some of those poses (the continuous refinement,
            which would move them, is skipped) and the certified bound holds over that pool
            (``plan.diagnostics.user_pool``).

    A KeyboardInterrupt during the search keeps the best design found so far
    (``plan.diagnostics.interrupted``).

    The planner's linear algebra works on small matrices, for which a multi-threaded BLAS
    spends more time synchronising than computing (8x slower measured on 2 cores under load):
    ``blas_threads`` (default 1; None leaves the BLAS alone) limits it while planning, and makes
    the plan independent of the machine's thread count. Parallelism comes from ``executor``
    (the starts: a process pool, or a Dask ``client.get_executor()``) and ``workers`` (threads
    over fixed candidate blocks in the bound and the exchange of the starts run here,
    :mod:`robocal.planning.parallel`): the plan is the same for any of them.
    """
    from threadpoolctl import threadpool_limits

    report = Reporter(progress)
    with reporting(report):  # the loops' counts (robocal.progress.tick) go to ``progress``
        if blas_threads is None:
            return _plan(problem, options, executor, report, candidates, workers)
        with threadpool_limits(limits=blas_threads, user_api="blas"):
            return _plan(problem, options, executor, report, candidates, workers)


def _plan(problem: Problem, options: PlannerOptions, executor, report: Reporter, candidates,
          workers: int = 1) -> Plan:
    t0 = time.perf_counter()
    stages: dict[str, float] = {}
    model, m = problem.model, options.experiments
    _check_rows_enough(model, m)
    check_budget(problem, options, candidates)  # memory and time, before any work (budget.py)
    rng = np.random.default_rng(options.seed)
    pool: CandidatePool = build_pool(model, options.candidates, options.force_directions,
                                     options.force_max, problem.row_sigma, rng,
                                     constraints=problem.constraints, candidates=candidates,
                                     loads=options.loads, line_of_sight=problem.line_of_sight)
    if m > len(pool):
        raise InvalidInput(f"{m} experiments requested from a pool of {len(pool)} candidates; "
                           "raise [planner] candidates")
    stages["pool"] = time.perf_counter() - t0
    criterion = options.criterion.bind(problem.scaled_test_rows())
    interrupted = False
    bound: RelaxationBound | None = None
    seeds = [int(s) for s in rng.integers(0, 2**31 - 1,
                                           size=small_pool_starts(len(pool), options.starts, m,
                                                                  options.exact))]
    seed_designs = [() for _ in seeds]
    t = time.perf_counter()
    if criterion.bounded:
        try:
            report("bound", 0, 1)
            bound = criterion.lower_bound(pool.rows, m, iterations=options.bound_iterations,
                                          workers=workers)
            seed_designs[0] = tuple(int(c) for c in np.argsort(-bound.weights, kind="stable")[:m])
            report("bound", 1, 1)
        except KeyboardInterrupt:
            interrupted = True
    stages["bound"] = time.perf_counter() - t
    # a criterion that is not smooth (the max over test poses) may steer the starts with a
    # smooth surrogate first (the weighted mean with the relaxation's dual weights)
    surrogate = criterion.surrogate(bound)
    criteria = (criterion,) if surrogate is None else (surrogate, criterion)
    t = time.perf_counter()
    results: list[ExchangeResult] = []
    refining = options.refine and candidates is None  # user poses stay as given
    early, early_seconds = None, 0.0  # (design, _refined(design)) of start 0, run meanwhile
    if not interrupted:
        try:
            report.begin("exchange", 0, len(seeds))
            if executor is None:
                for k, (seed, sd) in enumerate(zip(seeds, seed_designs)):
                    results.append(_start_task(pool.rows, criteria, m, seed, sd,
                                               options.max_sweeps, workers))
                    report("exchange", k + 1, len(seeds))
            else:  # start 0 here on ``workers`` threads, then starts 1.. on the executor
                # while this process refines start 0's design when the bound seeded it
                # (mostly the best then), muted
                results.append(_start_task(pool.rows, criteria, m, seeds[0], seed_designs[0],
                                           options.max_sweeps, workers))
                report("exchange", 1, len(seeds))
                futures = [executor.submit(_start_task, pool.rows, criteria, m, seed, sd,
                                           options.max_sweeps)
                           for seed, sd in zip(seeds[1:], seed_designs[1:])]
                if refining and seed_designs[0] and not all(f.done() for f in futures):
                    t_early = time.perf_counter()
                    with reporting(None):
                        early = (results[0].design,
                                 _refined(problem, options, pool, criterion, results[0].design))
                    early_seconds = time.perf_counter() - t_early
                for k, fut in enumerate(futures):
                    results.append(fut.result())
                    report("exchange", k + 2, len(seeds))
        except KeyboardInterrupt:
            interrupted = True
    if not results:  # interrupted before any start finished: the greedy design of start 0
        results.append(ExchangeResult(
            tuple(greedy_start(pool.rows, m, np.random.default_rng(seeds[0]),
                               seed_design=seed_designs[0])), float("nan"), 0, 0))
    stages["exchange"] = time.perf_counter() - t - early_seconds  # refine's share below
    values = [r.value for r in results]
    best = results[int(np.nanargmin(values))] if np.any(np.isfinite(values)) else results[0]
    exact = None
    if options.exact and not interrupted:  # small pools: the proven optimum
        t = time.perf_counter()
        report.begin("exact", 0, 1)
        best, exact = prove_on_pool(pool.rows, criterion, m, best, bound)
        stages["exact"] = time.perf_counter() - t
    q = pool.q[list(best.design)]
    w = pool.wrench_world[list(best.design)]
    refined, gain = False, 0.0
    t = time.perf_counter()
    if refining and not interrupted:
        try:
            report("refine", 0, 1)
            if early is not None and early[0] == best.design:  # refined during the exchange
                q, w, refined, gain = early[1]
            else:
                q, w, refined, gain = _refined(problem, options, pool, criterion, best.design)
            report("refine", 1, 1)
        except KeyboardInterrupt:
            interrupted = True
    stages["refine"] = time.perf_counter() - t + early_seconds
    order = np.lexsort(np.round(q, 12).T[::-1])  # canonical order: by q, lexicographically
    q, w = q[order].copy(), w[order].copy()
    for a in (q, w):
        a.setflags(write=False)
    ev = evaluate(model, q, w, problem.test_q, problem.test_wrench_world, problem.sigma,
                  problem.sigma_rot, constraints=problem.constraints,
                  line_of_sight=problem.line_of_sight, unmodelled_error=problem.unmodelled_error,
                  accuracy_floor=problem.accuracy_floor)
    lb = None
    if bound is not None and bound.lower_bound > 0:
        achieved = ev.criteria[criterion.name]  # the bound's measure (m^2) on the final plan
        lb_rms = math.sqrt(bound.lower_bound)
        lb = LowerBound(lb_rms, math.sqrt(achieved) / lb_rms - 1,
                        achieved / bound.lower_bound - 1, math.sqrt(bound.relaxed_value))
    from .ordering import order_experiments

    t = time.perf_counter()
    order = order_experiments(problem, q)
    stages["order"] = time.perf_counter() - t
    diag = Diagnostics(len(pool), len(results), tuple(values), sum(r.sweeps for r in results),
                       float(best.value), refined, float(gain), interrupted,
                       time.perf_counter() - t0, stages, candidates is not None,
                       exact is not None and exact.proven, "" if exact is None else exact.note)
    return Plan(problem, options, q, w, ev, lb, diag, order)


__all__ = ["Diagnostics", "LowerBound", "Plan", "PlannerOptions", "Problem", "plan_experiments"]
