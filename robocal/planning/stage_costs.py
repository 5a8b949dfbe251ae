"""The planner's cost model: the memory and the seconds of each stage, from fitted rates.

:func:`robocal.planning.budget.estimate` predicts with it, from the problem and the options alone
(nothing is computed):

* **memory** (bytes): the candidate pool holds, per candidate (a configuration times a load),
  the raw and the whitened rows (``2 r p`` numbers: r rows per experiment, p parameters), the
  chain kinematics the rows are made from (``24 n`` numbers for n joints) and 510 numbers
  of per-candidate work, 8 bytes each, plus a fixed overhead. The counts were fitted to
  :mod:`tracemalloc` peaks of :func:`~robocal.plan_experiments` (2R arm, N = 6 144 and 49 152:
  9.8 and 64 MB; KR 270 combined, N = 1 400 and 4 200: 7.7 and 14 MB; 200 test poses) and err on
  the high side. The s test poses (:func:`memory_of_test_poses`) add their rows (``2 r0 p + p^2``
  numbers each, r0 = 3) and the largest of the arrays the stages hold one at a time: the
  exchange's product of a sub-block of b candidates with every test pose (``2 b r r0 s``, b from
  64 down to 8 as s grows), the refinement's Jacobians of every test pose's error
  (``3 m nv r r0 s``) and the quantiles' blocks of 256
  test poses times 4 096 directions (8 of them: 67 MB from 256 test poses on). Nothing in the
  estimate is a candidates x test poses array: none is held (the exchange works in blocks).
* **time** (s) per stage, from per-unit rates fitted to the CPU time (``time.process_time``) of
  single-threaded runs (one BLAS thread, ``workers = 1``) of the code as it is, on a 2-core
  machine loaded by other work: CPU time, not wall time, so that the load enters the fit less
  (it still does: the same run took 1.3x to 2x more CPU time at a load of 5 than of 3; each
  case was run twice and the smaller time kept). A loaded machine's wall time is longer. With N
  candidates of r rows and p parameters, c configurations of n joints, s test poses, m
  experiments, K starts:

  - pool: ``0.02 + 9e-6 c n + 6e-8 N r p``, with constraints twice the configurations checked
    (overdrawn), and ``1.5e-4`` per configuration drawn (8 c at most) for cell collisions or a
    tracker's line of sight;
  - bound: iterations x ``(1.05e-8 s p^2 + 9e-10 N r p + 6.5e-9 c r p)``, at most its time
    limit (60 s). The iterations to the tolerance are not known before: 1 350 to 1 450 were
    measured on pools without loads (UR10 geometric), 300 to 1 200 with loads; the estimate
    takes 1 500 and 800 (capped by ``bound_iterations``), and the progress bar counts them
    against the cap;
  - exchange: ``K (1.3e-6 N r p + S m (3e-8 N + 6e-8 p^3))`` with S = 8 sweeps per start
    (measured 4 to 8, surrogate and criterion): the screened exchange evaluates few candidates,
    so its cost is a pass over the pool per start and per position, not m N evaluations;
  - refine: a joint SLSQP of V = m nv variables (nv = n, plus 3 with a free force) runs its
    100 iterations (26 of 28 joint runs did): ``100 (3.8e-4 + V (1.9e-5 + 2e-7 r p)
    + 3.6e-10 V^3)``; the block-coordinate refinement of larger designs
    (:mod:`~robocal.planning.refine_blocks`) runs at most ``2 m 15`` iterations of
    ``1.7e-4 nv`` each. Refitted when the chain kinematics became batched (8-15x faster at a
    refinement's 390 configurations): on UR10 geometric and combined (m = 10-100) and the KR
    270 on its track (m = 20-100), N = 5 000, 200 test poses, the estimate is 0.96x to 2.0x
    the measured refinement (before the refit 1.5x to 5.2x); SLSQP's own solver is now most of
    a joint refinement, hence the larger cube;
  - exact: :func:`robocal.planning.exact.exact_seconds` (exchange starts as the planner runs
    them, :func:`~robocal.planning.exact.small_pool_starts`);
  - the test poses, for the criteria evaluated at each of them (test-pose, test-pose-mean):
    the bound's iterations cost ``1.7e-6 p^2 + s (2e-9 p^2 + 9e-8)`` (instead of a rate of s
    p^2 fitted at s = 200 alone), the exchange ``(1.2e-5 + 6e-6 p) s`` per start, the joint
    refinement's epigraph (one constraint per test pose) ``(5e-7 + 2.9e-7 V) s`` per iteration;
  - evaluate: the plan's evaluation at the test poses (``3e-5 s``) and its error quantiles,
    ``1.8e-3 s`` (:data:`QUANTILE_PASSES`: computed once per plan, the plan file and the
    summary share them; the table below was measured when they were computed twice).


  Not in this estimate: loading the scenario, where a path's nodes are solved by inverse
  kinematics before it can run; :func:`~robocal.planning.budget.check_path_budget` estimates that
  IK (:mod:`robocal.planning.path_costs`).

  Fitted on 19 cases (2R paper arm N = 3 072 and 24 576; KR 270 combined N = 3 328 and 13 312,
  its drilling cell with collisions and a tracker, the spar on its track; UR10 geometric and
  combined, 200 test poses, N = 2 000, 5 000 and 20 000 at m = 30, N = 5 000 at m = 10 and 100,
  N = 10 000 at m = 20 and 50, N = 3 000 at m = 20): the estimates are 1.0x to 2.2x the
  measured CPU time of every stage of more than 1 s, 1.15x to 1.8x the whole run, and up to
  3.5x for shorter stages (the bound of a pool with loads that converges early); e.g. UR10
  combined, N = 20 000, m = 30, measured pool 0.2, bound 2.8, exchange 3.8, refine 3.5 s,
  estimated 0.2, 3.2, 5.8, 5.6 s (before these rates: 2, 3.8, 43, 85 s); after the batched
  kinematics and the refine refit, measured refine 2.4 s, estimated 3.3 s. They are the order
  of magnitude, not a promise; they decide only what is absurd.

  The test poses' rates were fitted on the 2R paper arm (N = 3 072, m = 5, p = 2) and the KR
  270 drilling cell (N = 3 328, m = 24, p = 30) with ``[test_path] nodes`` = 200, 1 000, 5 000
  and 20 000 (CPU time of each stage, peak RSS of plan, plan file and summary by
  ``/usr/bin/time -v``; a loaded 2-core machine). Estimated / measured:

  ======  ==========  ==========  ==========  ==========  ==========  ============
  s       bound       exchange    refine      evaluate    whole       peak memory
  ======  ==========  ==========  ==========  ==========  ==========  ============
  2R arm
  1 000   0.10/0.10   0.16/0.16   1.2/0.61    3.6/3.6     5.1/4.5     291/218 MB
  5 000   0.41/0.39   0.44/0.37   4.3/2.1     18/17       23/20       291/225 MB
  20 000  1.6/1.1     1.5/1.3     16/8.6      73/40       92/50       411/316 MB
  KR 270
  1 000   3.1/1.3     1.8/1.2     11/5.2      3.6/2.8     19/10       308/223 MB
  5 000   9.1/6.4     3.4/1.9     36/22       18/12       67/43       508/352 MB
  20 000  32/29       9.1/8.4     131/121     73/47       244/206     1 338/881 MB
  ======  ==========  ==========  ==========  ==========  ==========  ============

  100 000 nodes on the 2R arm (``robocal plan``, two quantile passes): estimated 1.16 GB and
  7.6 min, measured 918 MB and 345 s of CPU time including the 45 s load (before the quantiles
  were computed in blocks: more than 20 GB, killed). The load's IK has since become 2-4x faster
  (2R arm: 0.18 ms a node, 4.3 s at 20 000 nodes), and the refinement column was measured
  before the batched chain kinematics (the refinement's rates above are refitted).

:func:`robocal.planning.budget.check_budget` refuses an estimate beyond the machine's memory or
:data:`robocal.planning.budget.MAX_SECONDS`.
"""

from __future__ import annotations

from .bound import TIME_LIMIT

OVERHEAD_BYTES = 200 * 2**20
"""Memory of the interpreter, numpy and Pinocchio besides the pool, bytes."""
SWEEPS_PER_START = 8
"""Exchange sweeps a start typically runs (surrogate and criterion; measured 4 to 8)."""
BOUND_ITERATIONS = (1500, 800)
"""Iterations the bound typically runs to its tolerance: pools without loads, with loads."""
BOUND_TIME_LIMIT = TIME_LIMIT
"""The bound's time limit, s (:data:`robocal.planning.bound.TIME_LIMIT`)."""
REFINE_ITERATIONS = 100
"""SLSQP iterations of the joint refinement (its cap, which it usually reaches)."""

# rates, s (CPU time of one thread; see the module docstring)
_POOL_FIXED = 0.02
_POOL_PER_CONFIGURATION_JOINT = 9e-6
_POOL_PER_CANDIDATE_ENTRY = 6e-8  # per number of the pool's rows (r p per candidate)
_POOL_PER_SLOW_CHECK = 1.5e-4  # per configuration drawn for collisions or line of sight
_BOUND_PER_SQUARE = 1.7e-6  # per iteration and p^2 (fitted at s = 200 with the next two)
_BOUND_PER_TEST_ENTRY = 2e-9  # per iteration and s p^2
_BOUND_PER_CANDIDATE_ENTRY = 9e-10  # per iteration and N r p
_BOUND_PER_CONFIGURATION_ENTRY = 6.5e-9  # per iteration and c r p (the active set)
_EXCHANGE_PER_CANDIDATE_ENTRY = 1.3e-6  # per start and N r p
_EXCHANGE_PER_POSITION_CANDIDATE = 3e-8  # per position visited and candidate
_EXCHANGE_PER_POSITION_CUBE = 6e-8  # per position visited and p^3
_REFINE_PER_ITERATION = (3.8e-4, 1.9e-5, 2e-7, 3.6e-10)  # joint: 1, V, V r p, V^3
_REFINE_BLOCK_PER_ITERATION_VARIABLE = 1.7e-4
# the test poses' share (s: test poses), fitted on s = 200 .. 20 000 (module docstring)
_BOUND_PER_TEST_POSE = 9e-8  # per iteration and test pose, besides s p^2
_EXCHANGE_PER_TEST_POSE = (1.2e-5, 6e-6)  # per start and test pose: 1, p
_REFINE_PER_ITERATION_TEST_POSE = (5e-7, 2.9e-7)  # joint, per iteration and test pose: 1, V
_EVALUATE_PER_TEST_POSE = 3e-5  # the plan's evaluation (covariance at each test pose)
_QUANTILE_PER_TEST_POSE = 1.8e-3  # one error quantile per test pose (robocal.quantile)
QUANTILE_PASSES = 1
"""Times ``robocal plan`` computes the quantiles at every test pose (``Evaluation.quantile_error``
keeps them: the plan file and the summary share one pass)."""
TEST_ROWS_PER_POSE = 3
"""Rows r0 of a test pose's error (its position at the tool point)."""


def loads_per_configuration(model, options) -> int:
    """Loads (force directions, plus an unloaded measurement for combined models) per
    configuration; 1 for a model without wrenches."""
    if not model.uses_wrench:
        return 1
    return int(options.force_directions) + (1 if model.kind == "combined" else 0)


def pool_bytes(N: int, r: int, p: int, n: int) -> float:
    """Memory of a pool of N candidates of r rows and p parameters for an arm of n joints, bytes,
    besides the test poses and :data:`OVERHEAD_BYTES` (module docstring)."""
    return 8.0 * N * (2 * r * p + 24 * n + 510)


def memory_of_test_poses(problem, options, s: int | None = None) -> float:
    """Memory that grows with the s test poses, bytes: their rows (s r0 p, twice) and the bound's
    (s p^2), plus the largest of the arrays the stages hold one at a time: the exchange's product
    of a sub-block of b candidates with every test pose (``2 b r r0 s``, b from
    :func:`~robocal.criteria.test_pose.sub_block`: 64 down to 8), the refinement's
    Jacobians of every test pose's error (``3 m nv r r0 s``), and the quantiles' blocks of 256
    test poses times 4 096 directions (8 of them, :mod:`robocal.quantile`)."""
    from ..criteria.test_pose import sub_block
    from ..quantile import BLOCK_ROWS, SPHERE_NODES

    model = problem.model
    s = len(problem.test_q) if s is None else int(s)
    r0 = TEST_ROWS_PER_POSE
    r, p = int(model.rows_per_experiment), len(model.parameter_names)
    nv = _variables_per_experiment(model, options)
    tests = _uses_test_poses(options.criterion)
    exchange = 2 * sub_block(r, r0, s) * r * r0 * s if tests else 0
    refine = 3 * int(options.experiments) * nv * r * r0 * s if tests and options.refine else 0
    quantile = 8 * min(s, BLOCK_ROWS) * SPHERE_NODES**2
    return 8.0 * (s * (2 * r0 * p + p * p) + max(exchange, refine, quantile))


def stage_seconds(problem, options, candidates, configurations: int, N: int,
                  s: int) -> dict[str, float]:
    """Seconds per stage (module docstring) with s test poses."""
    from .exact import exact_seconds, small_pool_starts

    model, m = problem.model, int(options.experiments)
    r, p = int(model.rows_per_experiment), len(model.parameter_names)
    tests = _uses_test_poses(options.criterion)
    starts = small_pool_starts(N, options.starts, m, options.exact)  # more on small pools
    return {
        "pool": _pool_seconds(problem, configurations, N, r, p, candidates is not None),
        "bound": (_bound_seconds(N, configurations, r, p, s, options)
                  if options.criterion.bounded else 0.0),
        "exchange": starts * (N * r * p * _EXCHANGE_PER_CANDIDATE_ENTRY
                              + min(options.max_sweeps + 4, SWEEPS_PER_START) * m
                              * (N * _EXCHANGE_PER_POSITION_CANDIDATE
                                 + p**3 * _EXCHANGE_PER_POSITION_CUBE)
                              + (s * (_EXCHANGE_PER_TEST_POSE[0] + _EXCHANGE_PER_TEST_POSE[1] * p)
                                 if tests else 0.0)),
        "exact": (exact_seconds(N, m, p, options.criterion) if options.exact else 0.0),
        "refine": (_refine_seconds(problem, options, s)
                   if options.refine and candidates is None else 0.0),
        "evaluate": s * (_EVALUATE_PER_TEST_POSE + QUANTILE_PASSES * _QUANTILE_PER_TEST_POSE),
    }


def _uses_test_poses(criterion) -> bool:
    """Whether the criterion's exchange and refinement work at every test pose (test-pose,
    test-pose-mean), not only on the information matrix."""
    from ..criteria.test_pose import TestRowsCriterion

    return isinstance(criterion, TestRowsCriterion)


def _variables_per_experiment(model, options) -> int:
    """Refined variables of one experiment: its joints, and its force with a free load."""
    return model.robot.dof + (3 if model.uses_wrench and options.loads is None else 0)


def _pool_seconds(problem, configurations: int, N: int, r: int, p: int, user_pool: bool) -> float:
    """The pool: chain kinematics per configuration (a Sobol draw with constraints is overdrawn:
    about twice the configurations checked), rows per candidate, and the slow checks (cell
    collisions, the tracker's line of sight) of every configuration that may be drawn."""
    from ..constraints.collision import CollisionClearance
    from .candidates import OVERDRAW

    n = problem.model.robot.dof
    constrained = bool(problem.constraints) or problem.line_of_sight is not None
    checked = configurations * (2 if constrained and not user_pool else 1)
    slow = (any(isinstance(c, CollisionClearance) for c in problem.constraints)
            or problem.line_of_sight is not None)
    return (_POOL_FIXED + checked * n * _POOL_PER_CONFIGURATION_JOINT
            + (configurations * (1 if user_pool else OVERDRAW) * _POOL_PER_SLOW_CHECK
               if slow else 0.0)
            + N * r * p * _POOL_PER_CANDIDATE_ENTRY)


def _bound_seconds(N: int, configurations: int, r: int, p: int, s: int, options) -> float:
    """The relaxation bound: typical iterations times the cost of one (module docstring)."""
    typical = BOUND_ITERATIONS[0 if N == configurations else 1]
    per_iteration = (p * p * _BOUND_PER_SQUARE
                     + s * (p * p * _BOUND_PER_TEST_ENTRY + _BOUND_PER_TEST_POSE)
                     + N * r * p * _BOUND_PER_CANDIDATE_ENTRY
                     + configurations * r * p * _BOUND_PER_CONFIGURATION_ENTRY)
    return min(BOUND_TIME_LIMIT, min(int(options.bound_iterations), typical) * per_iteration)


def _refine_seconds(problem, options, s: int) -> float:
    """The refinement: one joint SLSQP, or one experiment at a time for large designs without
    a discrete load or a tracker's sight (as :func:`robocal.planning.refine.refine` chooses)."""
    from . import refine_blocks

    model, m = problem.model, int(options.experiments)
    nv = _variables_per_experiment(model, options)
    V = m * nv
    if (V > refine_blocks.JOINT_VARIABLES and options.loads is None
            and problem.line_of_sight is None):
        iterations = refine_blocks.PASSES * m * refine_blocks.BLOCK_ITERATIONS
        return iterations * nv * _REFINE_BLOCK_PER_ITERATION_VARIABLE
    r, p = int(model.rows_per_experiment), len(model.parameter_names)
    a, b, c, d = _REFINE_PER_ITERATION
    s = s if _uses_test_poses(options.criterion) else 0
    e, f = _REFINE_PER_ITERATION_TEST_POSE  # the epigraph: one constraint per test pose
    return REFINE_ITERATIONS * (a + V * (b + c * r * p) + d * V**3 + s * (e + f * V))


__all__ = ["BOUND_ITERATIONS", "BOUND_TIME_LIMIT", "OVERHEAD_BYTES", "QUANTILE_PASSES",
           "REFINE_ITERATIONS", "SWEEPS_PER_START", "TEST_ROWS_PER_POSE", "loads_per_configuration",
           "memory_of_test_poses", "pool_bytes", "stage_seconds"]
