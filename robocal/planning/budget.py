"""The planner's resource estimate, made before any work starts: memory and time.

:func:`estimate` predicts, from the problem and the options alone (nothing is computed), the peak
memory and the seconds of each stage of a planning run (:class:`Budget`) with the cost model of
:mod:`robocal.planning.stage_costs`, whose module docstring documents the fitted rates, how they
were measured and how far the estimates are from measured runs. :func:`path_ik_seconds` and
:func:`path_ik_bytes` estimate the inverse kinematics of the test paths, which run when a scenario
is loaded (:mod:`robocal.planning.path_costs`: their rates). Both modules' functions and constants
are re-exported here.

:func:`check_budget` refuses (:class:`~robocal.errors.InvalidInput`), naming the scenario key to
lower (the path's nodes or spacing when the test poses take most of the memory or of the
longest stage), when the memory exceeds what the machine has available now (``MemAvailable`` of
``/proc/meminfo``, else ``os.sysconf``) or the time exceeds :data:`MAX_SECONDS`.

:func:`check_path_budget`, called when a scenario is loaded before any ``[test_path]`` node is
solved, refuses the same way (the same limits, naming the path's ``nodes``, ``spacing``,
``points`` or CSV file) when the IK of the paths is estimated to exceed them. Both checks read
:data:`MAX_SECONDS` and :func:`available_memory` from this module when they run.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from .path_costs import IK_SECONDS_PER_NODE, IK_SECONDS_PER_NODE_JOINT, path_ik_bytes, path_ik_seconds
from .stage_costs import (
    BOUND_ITERATIONS,
    BOUND_TIME_LIMIT,
    OVERHEAD_BYTES,
    QUANTILE_PASSES,
    REFINE_ITERATIONS,
    SWEEPS_PER_START,
    TEST_ROWS_PER_POSE,
    loads_per_configuration,
    memory_of_test_poses,
    pool_bytes,
    stage_seconds,
)

MAX_SECONDS = 24 * 3600.0
"""Estimated planning times above this (a day) are refused as absurd."""


@dataclass(frozen=True)
class Budget:
    """What a planning run will take, estimated before it starts.

    Attributes:
        configurations: configurations in the pool (Sobol or the user's).
        candidates: configurations times loads (the pool size N).
        rows, parameters, test_poses: r, p and s of the memory and time models.
        memory_bytes: estimated peak memory, bytes.
        stage_seconds: estimated seconds of ``pool``, ``bound``, ``exchange``, ``exact``,
            ``refine``, ``evaluate`` (the plan's evaluation and error quantiles at the test
            poses, for the plan file and the summary).
        available_bytes: memory available on this machine now (None: unknown).
        test_pose_bytes: the part of ``memory_bytes`` that grows with the test poses.
        test_pose_seconds: the part of each stage's seconds that grows with the test poses.
    """

    configurations: int
    candidates: int
    rows: int
    parameters: int
    test_poses: int
    memory_bytes: float
    stage_seconds: dict[str, float] = field(default_factory=dict)
    available_bytes: int | None = None
    test_pose_bytes: float = 0.0
    test_pose_seconds: dict[str, float] = field(default_factory=dict)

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
        days = f"{s / 86400:.3g}"
        return f"{days} day" if days == "1" else f"{days} days"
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


def estimate(problem, options, candidates=None, available: int | None = None) -> Budget:
    """The :class:`Budget` of ``plan_experiments(problem, options, candidates=candidates)``.

    Args:
        available: memory available, bytes (default: :func:`available_memory`).

    The memory and the seconds of each stage are those of :mod:`robocal.planning.stage_costs`.
    """
    model = problem.model
    n = model.robot.dof
    r, p = int(model.rows_per_experiment), len(model.parameter_names)
    s = len(problem.test_q)
    configurations = len(candidates) if candidates is not None else int(options.candidates)
    N = configurations * loads_per_configuration(model, options)
    tests_bytes = memory_of_test_poses(problem, options, s)
    memory = pool_bytes(N, r, p, n) + tests_bytes + OVERHEAD_BYTES
    stages = stage_seconds(problem, options, candidates, configurations, N, s)
    without = stage_seconds(problem, options, candidates, configurations, N, 0)
    return Budget(configurations, N, r, p, s, memory, stages,
                  available_memory() if available is None else available, tests_bytes,
                  {k: v - without[k] for k, v in stages.items()})


def _pool_keys(budget: Budget, options, user_pool: bool) -> str:
    if user_pool:
        return f"use fewer poses in [planner] candidates_file (now {budget.configurations})"
    keys = f"lower [planner] candidates (now {options.candidates})"
    if budget.candidates > budget.configurations:
        keys += f" or force_directions (now {options.force_directions})"
    return keys


def _test_keys(budget: Budget) -> str:
    return (f"use fewer test poses: lower [test_path] nodes or raise its spacing, or give fewer "
            f"[[test_poses]] (now {budget.test_poses} test poses)")


def check_budget(problem, options, candidates=None, available: int | None = None) -> Budget:
    """:func:`estimate`, refused when it exceeds the machine's memory or :data:`MAX_SECONDS`.

    Raises:
        InvalidInput: naming the estimate, the limit and the key to lower.
    """
    from ..errors import InvalidInput

    budget = estimate(problem, options, candidates, available)
    user_pool = candidates is not None
    if budget.available_bytes is not None and budget.memory_bytes > budget.available_bytes:
        tests = budget.test_pose_bytes > 0.5 * (budget.memory_bytes - OVERHEAD_BYTES)
        raise InvalidInput(
            f"planning would need about {_size(budget.memory_bytes)} of memory for "
            f"{budget.candidates} candidates ({budget.rows} rows x {budget.parameters} parameters "
            f"each) and {budget.test_poses} test poses"
            + (f" ({_size(budget.test_pose_bytes)} of it for the test poses)" if tests else "")
            + f", more than the {_size(budget.available_bytes)} available on this machine; "
            + (_test_keys(budget) if tests else _pool_keys(budget, options, user_pool)))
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
                           f"{options.experiments})",
                 "evaluate": _test_keys(budget)}[worst]
        if worst != "evaluate" and budget.test_pose_seconds.get(worst, 0.0) > 0.5 * \
                budget.stage_seconds[worst]:  # the test poses make it long
            lower = _test_keys(budget) + "; or " + lower
        raise InvalidInput(
            f"planning would take about {_duration(budget.seconds)} ({worst}: "
            f"{_duration(budget.stage_seconds[worst])}), more than the "
            f"{_duration(MAX_SECONDS)} robocal accepts; {lower}")
    if not math.isfinite(budget.memory_bytes):  # pragma: no cover - counts are integers
        raise InvalidInput("the planning effort is not a finite number")
    return budget


def check_path_budget(paths, joints: int, fewer: str, available: int | None = None) -> float:
    """The estimated seconds of the IK of the test paths, refused before it starts when it
    exceeds :data:`MAX_SECONDS` or the memory available (the limits of :func:`check_budget`).

    Args:
        paths: (nodes, target rows) of each path.
        joints: the arm's joints.
        fewer: what the user can change, for the message (``"lower [test_path] nodes (now
            100000)"``).
        available: memory available, bytes (default: :func:`available_memory`).

    Raises:
        InvalidInput: naming the estimate, the limit and ``fewer``.
    """
    from ..errors import InvalidInput

    paths = [(int(nodes), int(rows)) for nodes, rows in paths]
    nodes = sum(n for n, _ in paths)
    seconds = sum(path_ik_seconds(n, joints, rows) for n, rows in paths)
    memory = path_ik_bytes(nodes, joints)
    available = available_memory() if available is None else available
    what = (f"the inverse kinematics of {nodes} test path nodes"
            + (f" ({len(paths)} paths)" if len(paths) > 1 else "") + f" for {joints} joints")
    if available is not None and memory > available:
        raise InvalidInput(f"{what} would need about {_size(memory)} of memory, more than the "
                           f"{_size(available)} available on this machine; {fewer}")
    if seconds > MAX_SECONDS:
        raise InvalidInput(f"{what} would take about {_duration(seconds)}, more than the "
                           f"{_duration(MAX_SECONDS)} robocal accepts; {fewer}")
    return seconds


__all__ = ["BOUND_ITERATIONS", "BOUND_TIME_LIMIT", "Budget", "IK_SECONDS_PER_NODE",
           "IK_SECONDS_PER_NODE_JOINT", "MAX_SECONDS", "OVERHEAD_BYTES", "QUANTILE_PASSES",
           "REFINE_ITERATIONS", "SWEEPS_PER_START", "TEST_ROWS_PER_POSE", "available_memory",
           "check_budget", "check_path_budget", "estimate", "loads_per_configuration",
           "memory_of_test_poses", "path_ik_bytes", "path_ik_seconds"]
