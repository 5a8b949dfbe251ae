"""The planner's resource estimate, made before any work starts: memory and time.

:func:`estimate` predicts, from the problem and the options alone (nothing is computed):

* **memory** (bytes): the candidate pool holds, per candidate (a configuration times a load),
  the raw and the whitened rows (``2 r p`` numbers: r rows per experiment, p parameters), the
  chain kinematics the rows are made from (about ``12 n`` numbers for n joints) and the exchange's
  per-candidate blocks over the s test poses (``2 s``), 8 bytes each, plus a fixed overhead. The
  counts were fitted to :mod:`tracemalloc` peaks of :func:`~robocal.plan_experiments` (2R arm,
  N = 6 144 and 49 152: 9.8 and 64 MB; KR 270 combined, N = 1 400 and 4 200: 7.7 and 14 MB) and
  err on the high side.
* **time** (s) per stage from rates measured on a 2-core machine with one BLAS thread: pool
  building per configuration and per candidate, the relaxation bound per candidate (3000
  iterations at most), each exchange sweep per candidate and position (about 3 microseconds), the refinement
  per experiment (it grows with m and the joint count), the exact search on small pools
  (:func:`robocal.planning.exact.exact_seconds`; exchange starts as the planner runs them,
  :func:`~robocal.planning.exact.small_pool_starts`). The figures are the order of magnitude,
  not a promise; they decide only what is absurd.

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
SWEEPS_PER_START = 10
"""Exchange sweeps a start typically runs (surrogate and criterion; measured 4 to 8)."""

# rates, s (2-core machine, one BLAS thread; see the module docstring)
_POOL_PER_CONFIGURATION_JOINT = 3e-4
_POOL_PER_CANDIDATE = 3e-5
_BOUND_PER_CANDIDATE = 1e-4
_EXCHANGE_PER_EVALUATION = 3e-6
_REFINE_PER_EXPERIMENT = 0.035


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
        "pool": configurations * n * _POOL_PER_CONFIGURATION_JOINT + N * _POOL_PER_CANDIDATE,
        "bound": (_BOUND_PER_CANDIDATE * N * (1 + r * p / 100) * options.bound_iterations / 3000
                  if options.criterion.bounded else 0.0),
        "exchange": (starts * min(options.max_sweeps + 4, SWEEPS_PER_START) * m * N
                     * _EXCHANGE_PER_EVALUATION * (1 + r * p * (p + s) / 1e5)),
        "exact": (exact_seconds(N, m, p, options.criterion) if options.exact else 0.0),
        "refine": (_REFINE_PER_EXPERIMENT * m * (n + 3) ** 2
                   if options.refine and candidates is None else 0.0),
    }
    return Budget(configurations, N, r, p, s, memory, stages,
                  available_memory() if available is None else available)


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
