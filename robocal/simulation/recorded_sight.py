"""The tracker's view recorded in a plan file: ``robocal simulate PLAN.json`` without the scenario.

A plan planned with a laser tracker records its stations (``tracker``: name, xyz m, range m,
acceptance_angle rad, tool_normals) and, per experiment, which station sees which target
(``experiments[*].visible``, station-major, with ``hidden_by``, ``tracker_distance`` m and
``incidence_angle`` rad; :mod:`robocal.cell.report`). The cell's obstacles are not in the file,
so no other pose can be checked; but what the file records is exactly what the plan measures at
its experiments, and a virtual calibration asks about nothing else.

:class:`RecordedSight` is that record as a :class:`~robocal.cell.LineOfSight`: its
:meth:`~RecordedSight.check` of the plan's experiments returns the recorded
:class:`~robocal.cell.Visibility` (the reasons read back from ``hidden_by``), and any other
configuration is refused (InvalidInput naming the plan and asking for the scenario) instead of
being guessed. :func:`recorded_sight` reads it from a :class:`~robocal.plan_reader.PlanFile`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..cell import LineOfSight, TrackerStation, Visibility
from ..cell.tracker import ANGLE, BLOCKED, RANGE, VISIBLE
from ..errors import InvalidInput, ScenarioError

_BLOCKED_BY = " blocked by "


@dataclass(frozen=True, eq=False)
class RecordedSight(LineOfSight):
    """The line of sight a plan file records at its experiments (see the module docstring).

    Attributes:
        stations, tool_normals: the plan's ``tracker`` (as :class:`~robocal.cell.LineOfSight`;
            no obstacles: the file does not hold them).
        q: (m, n) the plan's experiments, rad or m. visibility: what the tracker sees there,
            (m, s, k). where: how messages name the plan.
    """

    q: np.ndarray | None = field(default=None, repr=False)
    visibility: Visibility | None = field(default=None, repr=False)
    where: str = "plan"

    def _refuse(self, what: str) -> InvalidInput:
        return InvalidInput(f"{self.where} records what the tracker sees at its {len(self.q)} "
                            f"experiments only, not {what}: give the scenario it was planned for "
                            "(--scenario), whose [tracker] and cell check any pose")

    def check(self, robot, q) -> Visibility:
        """The recorded visibility of the plan's experiments ``q`` (m, n), rad or m.

        Raises:
            InvalidInput: ``q`` are other configurations (or ``robot`` has other tool points).
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape != self.q.shape or not np.array_equal(q, self.q):
            raise self._refuse(f"at {len(q)} other configurations")
        k = self.visibility.visible.shape[2]
        if len(robot.tool_points) != k:
            raise self._refuse(f"for {len(robot.tool_points)} tool points (it has {k})")
        return self.visibility

    def cell(self, robot):
        raise self._refuse("the cell's obstacles")


def recorded_sight(plan, robot) -> RecordedSight | None:
    """The :class:`RecordedSight` of a :class:`~robocal.plan_reader.PlanFile` checked against
    ``robot`` (its tool points), or None when the plan has no tracker.

    Raises:
        ScenarioError: the file gives a tracker without ``experiments[*].visible`` (or the other
            way round), a malformed station, or ``visible`` lists that are not one boolean per
            station and tool point.
    """
    tracker, where = plan.tracker, plan.where
    if tracker is None:
        if plan.visible is not None:
            raise ScenarioError(f"{where} gives experiments[*].visible but no tracker (its "
                                "stations): give the scenario it was planned for (--scenario)")
        return None
    stations = _stations(tracker["stations"], where)
    s = len(stations)
    if plan.visible is None:
        raise ScenarioError(
            f"{where} is measured from {s} tracker station{'s' if s > 1 else ''}: give the "
            "scenario it was planned for (--scenario), whose [[tracker]] and cell give each "
            "experiment's line of sight (the file does not record which targets each station "
            "sees, experiments[*].visible)")
    m, k = len(plan.q), len(robot.tool_points)
    if plan.visible.shape != (m, s * k):
        raise ScenarioError(f"{where}: experiments[*].visible must hold {s * k} booleans (one per "
                            f"station and tool point, station-major: {s} stations x {k} tool "
                            f"points), got {plan.visible.shape[1]}")
    try:
        sight = RecordedSight(stations, tracker.get("tool_normals"), q=np.array(plan.q),
                              visibility=_visibility(plan, stations, k), where=where)
    except InvalidInput as err:
        raise ScenarioError(f"{where}: tracker.tool_normals: {err}") from err
    sight.q.setflags(write=False)
    return sight


def _stations(entries, where: str) -> tuple[TrackerStation, ...]:
    """The plan's ``tracker.stations`` (as :meth:`TrackerStation.describe` wrote them)."""
    out = []
    for i, st in enumerate(entries):
        if not isinstance(st, dict) or "xyz" not in st:
            raise ScenarioError(f"{where}: tracker.stations[{i}] must be {{name, xyz, range, "
                                f"acceptance_angle}} (xyz m, world), got {st!r:.60}")
        rng = st.get("range") or [0.0, None]
        try:
            if not isinstance(rng, list) or len(rng) != 2:
                raise InvalidInput(f"range must be [min, max] (m; max null: no limit), got "
                                   f"{rng!r:.40}")
            lo, hi = rng
            out.append(TrackerStation(st["xyz"], (lo, math.inf if hi is None else hi),
                                      st.get("acceptance_angle", math.radians(30.0)),
                                      str(st.get("name", f"tracker {i + 1}"))))
        except (InvalidInput, TypeError, ValueError) as err:
            raise ScenarioError(f"{where}: tracker.stations[{i}]: {err}") from err
    if not out:
        raise ScenarioError(f"{where}: tracker.stations is empty; give at least one station")
    return tuple(out)


def _visibility(plan, stations, k: int) -> Visibility:
    """The recorded :class:`~robocal.cell.Visibility` (m, s, k); the reason of a hidden target
    from ``hidden_by`` (range, angle, else blocked, by the shape it names)."""
    m, s = len(plan.q), len(stations)
    visible = np.array(plan.visible, dtype=bool).reshape(m, s, k)
    reason = np.where(visible, VISIBLE, BLOCKED)
    blocked = np.full((m, s, k), "", dtype=object)
    for i, why in enumerate(plan.hidden_by or ()):
        for j, text in enumerate(why[: s * k]):
            a, b = divmod(j, k)
            if visible[i, a, b] or not text:
                continue
            if text.startswith("out of range"):
                reason[i, a, b] = RANGE
            elif text.startswith("incidence angle"):
                reason[i, a, b] = ANGLE
            elif _BLOCKED_BY in text:
                blocked[i, a, b] = text.split(_BLOCKED_BY, 1)[1]
    nan = np.full((m, s, k), np.nan)
    distance, angle = (nan if a is None or a.shape != (m, s * k) else
                       np.array(a, dtype=float).reshape(m, s, k)
                       for a in (plan.tracker_distance, plan.incidence_angle))
    return Visibility(visible, reason, blocked, distance, angle,
                      tuple(st.name for st in stations))


__all__ = ["RecordedSight", "recorded_sight"]
