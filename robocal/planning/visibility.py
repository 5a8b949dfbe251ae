"""The laser tracker's line of sight in the planning: which rows each experiment measures.

An experiment measures the targets (tool points) a station sees (:mod:`robocal.cell.tracker`:
in range, facing it within the acceptance angle, beam clear of the arm and the cell). The rows
of a hidden target are zero: a zero row adds nothing to the information matrix ``M = B' B``, so
the bound, the exchange and every criterion stay exact for the rows actually measured. A pose
with 2 of 3 targets visible contributes the rows of those 2; a pose that sees none is not a
candidate.

Several stations (a position or pose measurement): each station measures in its own frame, so
the rows are one block per station (station, target, row: :mod:`robocal.models.stations`, whose
model adds the frames of stations 2..k); a block holds the rows of the targets that station
sees (``per_station=True``). A distance measurement (no station frame) counts a target as
measured when at least one station sees it.

The refinement keeps each experiment's set of seen (station, target) pairs fixed
(:class:`SightKeeping`: range, angle and beam margins of :func:`robocal.cell.sight_margins`
>= 0 for every pair seen at the start) and the planner checks the refined poses again exactly
(:func:`keeps_sight`). Units: m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..cell import LineOfSight, sight_margins
from ..constraints import Constraint
from ..constraints.base import as_configurations
from ..constraints.collision import CollisionClearance
from ..errors import InvalidInput
from ..robot import Robot

SLACK = 1.0
"""Value (m or rad) of the margins of a (station, target) pair the refinement does not keep."""

BACKTRACK = 8
"""Halvings of a refused refinement step back towards the start (the last keeps 1/256 of it)."""


def measured_targets(visible: np.ndarray) -> np.ndarray:
    """Targets measured at each pose, (N, k) bool, from (N, s, k) station visibility."""
    return np.asarray(visible, dtype=bool).any(axis=1)


def row_mask(visible: np.ndarray, rows_per_experiment: int, per_station: bool = False
             ) -> np.ndarray:
    """Which rows of each experiment are measured, (N, rows) bool, from (N, s, k) visibility;
    the rows are target-major (all rows of tool point 0, then tool point 1...), or with
    ``per_station`` station-major (station, target, row: each station's block its own)."""
    targets = (np.asarray(visible, dtype=bool).reshape(len(visible), -1) if per_station
               else measured_targets(visible))
    k = targets.shape[1]
    if rows_per_experiment % k:
        raise InvalidInput(f"{rows_per_experiment} rows per experiment do not split over {k} "
                           "targets")
    return np.repeat(targets, rows_per_experiment // k, axis=1)


def mask_rows(rows: np.ndarray, visible: np.ndarray | None, per_station: bool = False
              ) -> np.ndarray:
    """``rows`` (N, r, p) with the rows of hidden targets set to zero (unchanged when
    ``visible`` is None); ``per_station``: station-major rows (see :func:`row_mask`)."""
    if visible is None:
        return rows
    return rows * row_mask(visible, rows.shape[1], per_station)[:, :, None]


@dataclass(frozen=True, eq=False)
class AnyTargetSeen(Constraint):
    """Pool filter: at least one station sees at least one target (only ``feasible`` is used:
    the candidate pool keeps the configurations it accepts)."""

    line_of_sight: LineOfSight
    name = "line_of_sight"

    def feasible(self, robot: Robot, q, tol: float = 0.0) -> np.ndarray:
        q = as_configurations(robot, q)
        return self.line_of_sight.check(robot, q).visible.any(axis=(1, 2))

    def values(self, robot: Robot, q) -> np.ndarray:
        return np.where(self.feasible(robot, q), 1.0, -1.0)[:, None]

    def jacobian(self, robot: Robot, q) -> np.ndarray:
        return np.zeros((len(as_configurations(robot, q)), 1, robot.dof))

    def describe(self) -> dict:
        return {"name": self.name, **self.line_of_sight.describe()}

    def requirement(self) -> str:
        return "at least one tracker target in sight"


@dataclass(frozen=True, eq=False)
class SightKeeping(Constraint):
    """The refinement's constraint: experiment i (row i of q) keeps seeing every (station,
    target) pair of ``visible[i]``. Values (m, s * k * 3): the range (m), angle (rad) and beam
    (m) margins of the kept pairs, :data:`SLACK` elsewhere; q must hold the m experiments in
    the order of ``visible``."""

    line_of_sight: LineOfSight
    visible: np.ndarray
    name = "sight"
    _cache: dict = field(default_factory=dict, repr=False)

    def _margins(self, robot: Robot, q):
        q = as_configurations(robot, q)
        if q.shape[0] != self.visible.shape[0]:
            raise InvalidInput(f"sight keeping holds {self.visible.shape[0]} experiments, got "
                               f"{q.shape[0]} configurations")
        key = q.tobytes()
        if key not in self._cache:
            self._cache.clear()
            sm = sight_margins(self.line_of_sight, robot, q)
            keep = np.asarray(self.visible, dtype=bool)[..., None]  # (m, s, k, 1)
            values = np.where(keep, sm.values, SLACK).reshape(len(q), -1)
            jac = np.where(keep[..., None], sm.jacobian, 0.0).reshape(len(q), -1, robot.dof)
            self._cache[key] = (values, jac)
        return self._cache[key]

    def values(self, robot: Robot, q) -> np.ndarray:
        return self._margins(robot, q)[0]

    def jacobian(self, robot: Robot, q) -> np.ndarray:
        return self._margins(robot, q)[1]

    def describe(self) -> dict:
        return {"name": self.name, "kept": int(np.count_nonzero(self.visible))}

    def requirement(self) -> str:
        return "every target seen at the start stays in sight"


def stations_seen(visible: np.ndarray, line_of_sight: LineOfSight) -> None:
    """Refuse a pool where a station sees no target at any candidate: its frame (identified
    with several stations) would have no measured row.

    Raises:
        InvalidInput: naming the station.
    """
    seen = np.asarray(visible, dtype=bool).any(axis=(0, 2))
    for s in np.flatnonzero(~seen):
        st = line_of_sight.stations[int(s)]
        raise InvalidInput(f"tracker station {st.name!r} at {list(st.xyz)} sees no target at any "
                           f"of the {len(visible)} candidate configurations, so its frame cannot "
                           "be identified; move it (range, facing the reflectors) or remove it")


def seen_candidates(line_of_sight: LineOfSight, robot: Robot, qs: np.ndarray) -> np.ndarray:
    """The user's configurations (N, n) where a station sees at least one target.

    Raises:
        InvalidInput: no station sees any target at any of them.
    """
    keep = line_of_sight.check(robot, qs).visible.any(axis=(1, 2))
    if not keep.any():
        raise InvalidInput(f"no tracker station sees a target at any of the {len(qs)} candidate "
                           "configurations; move the tracker or check [robot] tool_normals")
    out = qs[keep]
    out.setflags(write=False)
    return out


def keeps_sight(line_of_sight: LineOfSight, robot: Robot, q, visible: np.ndarray) -> bool:
    """Whether every (station, target) pair of ``visible`` (m, s, k) is still seen at q (m, n)
    by the exact test."""
    now = line_of_sight.check(robot, np.asarray(q, dtype=float)).visible
    return bool(np.all(now | ~np.asarray(visible, dtype=bool)))


@dataclass(frozen=True, eq=False)
class SightRefinement:
    """What the refinement of a design needs from the cell: extra constraints, the fixed row
    mask, and the exact re-check of the refined poses.

    Attributes:
        robot: the robot. constraints: ``(SightKeeping,)`` with a tracker, else ().
        row_mask: (m, rows) bool rows measured by each experiment, or None (no tracker).
        line_of_sight, visible: the tracker and the (m, s, k) pairs seen at the start.
        problem_constraints: every constraint of the problem (re-checked exactly).
    """

    robot: Robot
    constraints: tuple[Constraint, ...] = ()
    row_mask: np.ndarray | None = None
    line_of_sight: LineOfSight | None = None
    visible: np.ndarray | None = None
    problem_constraints: tuple[Constraint, ...] = ()

    @property
    def cell(self) -> bool:
        """A tracker or a collision constraint takes part (non-smooth margins)."""
        return self.line_of_sight is not None or any(
            isinstance(c, CollisionClearance) for c in self.problem_constraints)

    @property
    def accept(self):
        """The refinement's exact acceptance test (:meth:`holds`), None without a cell."""
        return self.holds if self.cell else None

    @property
    def backtrack(self) -> int:
        """Halvings back towards the start the refinement may try (:data:`BACKTRACK` with a
        cell, else 0: plans without one are unchanged)."""
        return BACKTRACK if self.cell else 0

    def holds(self, q, tol: float = 1e-6) -> bool:
        """Refined configurations q (m, n) keep every constraint (within ``tol``, m or rad, as
        the refinement's acceptance) and every target seen at the start."""
        q = as_configurations(self.robot, q)
        if not all(bool(np.all(c.feasible(self.robot, q, tol)))
                   for c in self.problem_constraints):
            return False
        return self.line_of_sight is None or keeps_sight(self.line_of_sight, self.robot, q,
                                                         self.visible)


def sight_keeping(problem, pool, design) -> SightRefinement:
    """The :class:`SightRefinement` of experiments ``design`` (pool indices) of ``pool``."""
    robot = problem.model.robot
    los = problem.line_of_sight
    if los is None or pool.visible is None:
        return SightRefinement(robot, problem_constraints=problem.constraints)
    visible = np.asarray(pool.visible)[list(design)]
    mask = row_mask(visible, problem.model.rows_per_experiment,
                    getattr(problem.model, "per_station", False))
    return SightRefinement(robot, (SightKeeping(los, visible),), mask, los, visible,
                           problem.constraints)


__all__ = ["BACKTRACK", "SLACK", "AnyTargetSeen", "SightKeeping", "SightRefinement", "keeps_sight",
           "mask_rows", "measured_targets", "row_mask", "seen_candidates", "sight_keeping",
           "stations_seen"]
