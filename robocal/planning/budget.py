"""The planner's resource estimate, made before any work starts: memory and time.

:func:`estimate` predicts, from the problem and the options alone (nothing is computed):

* **memory** (bytes): the candidate pool holds, per candidate (a configuration times a load),
  the raw and the whitened rows (``2 r p`` numbers: r rows per experiment, p parameters), the
  chain kinematics the rows are made from (about ``12 n`` numbers for n joints) and the exchange's
  per-candidate blocks over the s test poses (``2 s``), 8 bytes each, plus a fixed overhead. The
  counts were fitted to :mod:`tracemalloc` peaks of :func:`~robocal.plan_experiments` (2R arm,
  N = 6 144 and 49 152: 9.8 and 64 MB; KR 270 combined, N = 1 400 and 4 200: 7.7 and 14 MB) and
  err on the high side.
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
    100 iterations (26 of 28 joint runs did): ``100 (1.9e-3 + V (9.5e-5 + 1e-6 r p)
    + 1.9e-10 V^3)`` (the cube from joint runs at V = 540 and 900: 12 and 35 s); the
    block-coordinate refinement of larger designs (:mod:`~robocal.planning.refine_blocks`)
    runs at most ``2 m 15`` iterations of ``2.6e-4 nv`` each;
  - exact: :func:`robocal.planning.exact.exact_seconds` (exchange starts as the planner runs
    them, :func:`~robocal.planning.exact.small_pool_starts`).

  Fitted on 19 cases (2R paper arm N = 3 072 and 24 576; KR 270 combined N = 3 328 and 13 312,
  its drilling cell with collisions and a tracker, the spar on its track; UR10 geometric and
  combined, 200 test poses, N = 2 000, 5 000 and 20 000 at m = 30, N = 5 000 at m = 10 and 100,
  N = 10 000 at m = 20 and 50, N = 3 000 at m = 20): the estimates are 1.0x to 2.2x the
  measured CPU time of every stage of more than 1 s, 1.15x to 1.8x the whole run, and up to
  3.5x for shorter stages (the bound of a pool with loads that converges early); e.g. UR10
  combined, N = 20 000, m = 30, measured pool 0.2, bound 2.8, exchange 3.8, refine 3.5 s,
  estimated 0.2, 3.2, 5.8, 5.6 s (before these rates: 2, 3.8, 43, 85 s). They are the order
  of magnitude, not a promise; they decide only what is absurd.

:func:`check_budget` refuses (:class:`~robocal.errors.InvalidInput`), naming the scenario key to
lower, when the memory exceeds what the machine has available now (``MemAvailable`` of
``/proc/meminfo``, else ``os.sysconf``) or the time exceeds :data:`MAX_SECONDS`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

MAX_SECONDS = 24 * 3600.0
"""Estimated planning times above this (a day) are refused as absurd."""
OVERHEAD_BYTES = 200 * 2**20
"""Memory of the interpreter, numpy and Pinocchio besides the pool, bytes."""
SWEEPS_PER_START = 8
"""Exchange sweeps a start typically runs (surrogate and criterion; measured 4 to 8)."""
BOUND_ITERATIONS = (1500, 800)
"""Iterations the bound typically runs to its tolerance: pools without loads, with loads."""
BOUND_TIME_LIMIT = 60.0
"""The bound's time limit, s (:func:`robocal.planning.bound.relaxation_bound`)."""
REFINE_ITERATIONS = 100
"""SLSQP iterations of the joint refinement (its cap, which it usually reaches)."""

# rates, s (CPU time of one thread; see the module docstring)
_POOL_FIXED = 0.02
_POOL_PER_CONFIGURATION_JOINT = 9e-6
_POOL_PER_CANDIDATE_ENTRY = 6e-8  # per number of the pool's rows (r p per candidate)
_POOL_PER_SLOW_CHECK = 1.5e-4  # per configuration drawn for collisions or line of sight
_BOUND_PER_TEST_ENTRY = 1.05e-8  # per iteration and s p^2
_BOUND_PER_CANDIDATE_ENTRY = 9e-10  # per iteration and N r p
_BOUND_PER_CONFIGURATION_ENTRY = 6.5e-9  # per iteration and c r p (the active set)
_EXCHANGE_PER_CANDIDATE_ENTRY = 1.3e-6  # per start and N r p
_EXCHANGE_PER_POSITION_CANDIDATE = 3e-8  # per position visited and candidate
_EXCHANGE_PER_POSITION_CUBE = 6e-8  # per position visited and p^3
_REFINE_PER_ITERATION = (1.9e-3, 9.5e-5, 1e-6, 1.9e-10)  # joint: 1, V, V r p, V^3
_REFINE_BLOCK_PER_ITERATION_VARIABLE = 2.6e-4


@dataclass(frozen=True)
class Budget:
    """What a planning run will take, estimated before it starts.

    Attributes:
        configurations: configurations in the pool (Sobol or the user's).
        candidates: configurations times loads (the pool size N).
        rows, parameters, test_poses: r, p and s of the memory and time models.
        memory_bytes: estimated peak memory, bytes.
        stage_seconds: estimated seconds of ``pool``, ``bound``, ``exchange``, ``refine``.
        available_bytes: memory available on this machine now (None: unknown).
    """

    configurations: int
    candidates: int
    rows: int
    parameters: int
    test_poses: int
    memory_bytes: float
    stage_seconds: dict[str, float] = field(default_factory=dict)
    available_bytes: int | None = None

    @property
    def seconds(self) -> float:
        """Estimated total seconds."""
        return float(sum(self.stage_seconds.values()))

    def describe(self) -> str:
        """One line for people: ``"estimated 1.2 GB of memory and 3 min (...)"``."""
        stages = ", ".join(f"{k} {_duration(v)}" for k, v in self.stage_seconds.items() if v >= 1)
        return (f"estimated {_size(self.memory_bytes)} of memory and {_duration(self.seconds)}"
                + (f" ({stages})" if stages else "") + f" for {self.candidates} candidates")


def _size(b: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if b >= scale:
            return f"{b / scale:.3g} {unit}"
    return f"{b / 1e3:.3g} kB"


def _duration(s: float) -> str:
    if s >= 86400:
        return f"{s / 86400:.3g} days"
    if s >= 3600:
        return f"{s / 3600:.3g} h"
    if s >= 60:
        return f"{s / 60:.3g} min"
    return f"{s:.2g} s"


def available_memory() -> int | None:
    """Bytes of memory available now: ``MemAvailable`` of /proc/meminfo, else free pages
    (``os.sysconf``); None when neither can be read."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def loads_per_configuration(model, options) -> int:
    """Loads (force directions, plus an unloaded measurement for combined models) per
    configuration; 1 for a model without wrenches."""
    if not model.uses_wrench:
        return 1
    return int(options.force_directions) + (1 if model.kind == "combined" else 0)


def estimate(problem, options, candidates=None, available: int | None = None) -> Budget:
    """The :class:`Budget` of ``plan_experiments(problem, options, candidates=candidates)``.

    Args:
        available: memory available, bytes (default: :func:`available_memory`).
    """
    model = problem.model
    n = model.robot.dof
    r, p = int(model.rows_per_experiment), len(model.parameter_names)
    s = len(problem.test_q)
    m = int(options.experiments)
    configurations = len(candidates) if candidates is not None else int(options.candidates)
    N = configurations * loads_per_configuration(model, options)
    memory = 8.0 * N * (2 * r * p + 24 * n + 2 * s + 110) + OVERHEAD_BYTES
    from .exact import exact_seconds, small_pool_starts

    starts = small_pool_starts(N, options.starts, m, options.exact)  # more on small pools
    stages = {
        "pool": _pool_seconds(problem, configurations, N, r, p, candidates is not None),
        "bound": (_bound_seconds(N, configurations, r, p, s, options)
                  if options.criterion.bounded else 0.0),
        "exchange": starts * (N * r * p * _EXCHANGE_PER_CANDIDATE_ENTRY
                              + min(options.max_sweeps + 4, SWEEPS_PER_START) * m
                              * (N * _EXCHANGE_PER_POSITION_CANDIDATE
                                 + p**3 * _EXCHANGE_PER_POSITION_CUBE)),
        "exact": (exact_seconds(N, m, p, options.criterion) if options.exact else 0.0),
        "refine": (_refine_seconds(problem, options)
                   if options.refine and candidates is None else 0.0),
    }
    return Budget(configurations, N, r, p, s, memory, stages,
                  available_memory() if available is None else available)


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
    per_iteration = (s * p * p * _BOUND_PER_TEST_ENTRY + N * r * p * _BOUND_PER_CANDIDATE_ENTRY
                     + configurations * r * p * _BOUND_PER_CONFIGURATION_ENTRY)
    return min(BOUND_TIME_LIMIT, min(int(options.bound_iterations), typical) * per_iteration)


def _refine_seconds(problem, options) -> float:
    """The refinement: one joint SLSQP, or one experiment at a time for large designs without
    a discrete load or a tracker's sight (as :func:`robocal.planning.refine.refine` chooses)."""
    from . import refine_blocks

    model, m = problem.model, int(options.experiments)
    nv = model.robot.dof + (3 if model.uses_wrench and options.loads is None else 0)
    V = m * nv
    if (V > refine_blocks.JOINT_VARIABLES and options.loads is None
            and problem.line_of_sight is None):
        iterations = refine_blocks.PASSES * m * refine_blocks.BLOCK_ITERATIONS
        return iterations * nv * _REFINE_BLOCK_PER_ITERATION_VARIABLE
    r, p = int(model.rows_per_experiment), len(model.parameter_names)
    a, b, c, d = _REFINE_PER_ITERATION
    return REFINE_ITERATIONS * (a + V * (b + c * r * p) + d * V**3)


def _pool_keys(budget: Budget, options, user_pool: bool) -> str:
    if user_pool:
        return f"use fewer poses in [planner] candidates_file (now {budget.configurations})"
    keys = f"lower [planner] candidates (now {options.candidates})"
    if budget.candidates > budget.configurations:
        keys += f" or force_directions (now {options.force_directions})"
    return keys


def check_budget(problem, options, candidates=None, available: int | None = None) -> Budget:
    """:func:`estimate`, refused when it exceeds the machine's memory or :data:`MAX_SECONDS`.

    Raises:
        InvalidInput: naming the estimate, the limit and the key to lower.
    """
    from ..errors import InvalidInput

    budget = estimate(problem, options, candidates, available)
    user_pool = candidates is not None
    if budget.available_bytes is not None and budget.memory_bytes > budget.available_bytes:
        raise InvalidInput(
            f"planning would need about {_size(budget.memory_bytes)} of memory for "
            f"{budget.candidates} candidates ({budget.rows} rows x {budget.parameters} parameters "
            f"each), more than the {_size(budget.available_bytes)} available on this machine; "
            + _pool_keys(budget, options, user_pool))
    if budget.seconds > MAX_SECONDS:
        worst = max(budget.stage_seconds, key=budget.stage_seconds.get)
        lower = {"pool": _pool_keys(budget, options, user_pool),
                 "bound": f"lower [planner] bound_iterations (now {options.bound_iterations}) or "
                          + _pool_keys(budget, options, user_pool),
                 "exchange": _pool_keys(budget, options, user_pool)
                 + f", starts (now {options.starts}) or [calibration] experiments (now "
                   f"{options.experiments})",
                 "exact": _pool_keys(budget, options, user_pool),
                 "refine": f"set [planner] refine = false or lower [calibration] experiments (now "
                           f"{options.experiments})"}[worst]
        raise InvalidInput(
            f"planning would take about {_duration(budget.seconds)} ({worst}: "
            f"{_duration(budget.stage_seconds[worst])}), more than the "
            f"{_duration(MAX_SECONDS)} robocal accepts; {lower}")
    if not math.isfinite(budget.memory_bytes):  # pragma: no cover - counts are integers
        raise InvalidInput("the planning effort is not a finite number")
    return budget


__all__ = ["Budget", "MAX_SECONDS", "available_memory", "check_budget", "estimate",
           "loads_per_configuration"]
