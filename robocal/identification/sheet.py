"""Writing measurement files: the empty sheet the operator fills in, and filled files.

``robocal sheet plan.json -o measurements.csv`` writes, in the plan's order, one line per
experiment, repeat and target with the joint values and the wrench to apply, and empty measurement
cells (format: :mod:`robocal.identification.measurements_file`). A plan with hung weights gets a
``mass`` column too (kg, 0 for an unloaded line, after the wrench columns): the technician hangs
that mass, and the wrench columns, its weight at the working point, stay for identify. Filled files (simulated
measurements, exports) are written by :func:`write_measurements` with full float precision, so
that reading them back gives the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..files import write_atomic
from .table import (
    MASS_COLUMN,
    ROTATION_COLUMNS,
    WRENCH_COLUMNS,
    MeasurementFileError,
    MeasurementTable,
    measured_columns,
)


def _fmt(x: float, factor: float) -> str:
    return repr(float(x) / factor)


def measurement_header(joint_names, joint_kinds, kind: str, units: str = "si",
                       with_station: bool = False, with_mass: bool = False
                       ) -> tuple[list[str], list[float]]:
    """Header cells and SI-to-cell divisors of a measurement file.

    ``units``: ``"si"`` (m, rad, N, N·m) or ``"mm-deg"`` (lengths in mm, angles in deg).
    ``with_mass``: a ``mass`` column (kg) after the wrench columns (hung weights).
    """
    if units not in ("si", "mm-deg"):
        raise MeasurementFileError(f"units must be 'si' or 'mm-deg', got {units!r}")
    human = units == "mm-deg"
    cells, factors = ["experiment", "repeat"], [1.0, 1.0]
    if with_station:
        cells.append("station")
        factors.append(1.0)
    for name, jk in zip(joint_names, joint_kinds):
        if human:
            cells.append(f"{name}_mm" if jk == "prismatic" else f"{name}_deg")
            factors.append(1e-3 if jk == "prismatic" else math.pi / 180)
        else:
            cells.append(name)
            factors.append(1.0)
    cells += list(WRENCH_COLUMNS) + ([MASS_COLUMN] if with_mass else []) + ["target"]
    factors += [1.0] * (8 if with_mass else 7)
    for c in measured_columns(kind):
        is_angle = c in ROTATION_COLUMNS
        if human:
            cells.append(f"{c}_deg" if is_angle else f"{c}_mm")
            factors.append(math.pi / 180 if is_angle else 1e-3)
        else:
            cells.append(c)
            factors.append(1.0)
    return cells, factors


def format_measurements(table: MeasurementTable, joint_kinds, units: str = "si",
                        comments: tuple[str, ...] = (), empty: bool = False) -> str:
    """CSV text of a table; ``empty`` leaves the measurement cells blank (a sheet to fill in).
    A table with ``mass`` (hung weights) gets the ``mass`` column."""
    with_station = len(table.stations) > 1 or (table.stations and table.stations[0] != "1")
    with_mass = table.mass is not None
    cells, factors = measurement_header(table.joint_names, joint_kinds, table.kind, units,
                                        with_station, with_mass)
    out = [f"# {c}" if c else "#" for c in comments]
    out.append(",".join(cells))
    for k in range(len(table)):
        row = [_csv_text(table.experiment[k]), str(int(table.repeat[k]))]
        if with_station:
            row.append(_csv_text(table.station[k]))
        f = iter(factors[len(row):])
        row += [_fmt(v, next(f)) for v in table.q[k]]
        row += [_fmt(v, next(f)) for v in table.wrench_world[k]]
        if with_mass:
            row.append(_fmt(table.mass[k], next(f)))
        next(f)
        row.append(str(int(table.target[k])))
        if table.kind == "distance":
            meas = [table.distance[k]]
        else:
            meas = list(table.position_tracker[k])
            if table.kind == "pose":
                meas += list(table.rotation_tracker[k])
        row += ["" if empty else _fmt(v, next(f)) for v in meas]
        out.append(",".join(row))
    return "\n".join(out) + "\n"


def _csv_text(value: str) -> str:
    if any(c in value for c in ',"\n\r') or value != value.strip():
        return '"' + value.replace('"', '""') + '"'
    return value


def write_measurements(table: MeasurementTable, path: str | Path, joint_kinds,
                       units: str = "si", comments: tuple[str, ...] = ()) -> Path:
    """Write a measurement file atomically (SI or mm-deg units, full float precision; the
    ``mass`` column when the table has masses, :func:`with_masses`)."""
    return write_atomic(path, format_measurements(table, joint_kinds, units, comments))


def with_masses(table: MeasurementTable, masses) -> MeasurementTable:
    """The table with the hung mass of each line, kg: ``masses`` (m,) gives that of each of the
    plan's experiments, whose ids are ``"1"``.. ``"m"`` (plan order, as the sheet and
    :func:`~robocal.identification.simulate_measurements` number them); None: the table."""
    if masses is None:
        return table
    masses = np.asarray(masses, dtype=float)
    ids = {str(k + 1): float(m) for k, m in enumerate(masses)}
    unknown = sorted(set(table.experiment) - set(ids))
    if unknown:
        raise MeasurementFileError(f"{table.source}: experiment id(s) {unknown[:5]} are not among "
                                   f"the plan's {len(masses)} experiments (1..{len(masses)})")
    return replace(table, mass=np.array([ids[e] for e in table.experiment]))


def sheet_table(q, wrench_world, joint_names, kind: str, targets: int,
                repeats: int = 1, visible=None, masses=None) -> MeasurementTable:
    """The lines of a measurement sheet: experiment (1-based, plan order) x repeat x target.

    Args:
        q: experiment configurations, (m, n), rad or m. wrench_world: (m, 6), N and N·m.
        joint_names: chain joints. kind: position | pose | distance. targets: tool points.
        repeats: measurements of every target per experiment.
        visible: (m, s, k) bool, the plan's visibility with s >= 2 stations (position or
            pose): then one line per experiment x repeat x station x target it sees, station
            ids ``"1"``, ``"2"``... (each station measures in its own frame).
        masses: (m,) kg, the mass hung in each experiment (hung weights), else None.
    """
    if kind not in ("position", "pose", "distance"):
        raise MeasurementFileError(f"measurement must be position, pose or distance, got {kind!r}")
    if not isinstance(repeats, int) or repeats < 1:
        raise MeasurementFileError(f"repeats must be a whole number >= 1, got {repeats!r}")
    seen = None
    if visible is not None and kind != "distance" and np.shape(visible)[1] >= 2:
        seen = np.asarray(visible, dtype=bool)
    exp, rep, st, tgt, qs, ws = [], [], [], [], [], []
    for e, (qe, we) in enumerate(zip(q, wrench_world), 1):
        for r in range(1, repeats + 1):
            for s, t in (np.argwhere(seen[e - 1]) if seen is not None else
                         ((0, t) for t in range(targets))):
                exp.append(str(e))
                rep.append(r)
                st.append(str(int(s) + 1))
                tgt.append(int(t))
                qs.append(qe)
                ws.append(we)
    N = len(exp)
    zeros3 = [[0.0, 0.0, 0.0]] * N
    table = MeasurementTable(
        kind, tuple(joint_names), tuple(exp), rep, tuple(st), qs, ws, tgt,
        position_tracker=None if kind == "distance" else zeros3,
        rotation_tracker=zeros3 if kind == "pose" else None,
        distance=[0.0] * N if kind == "distance" else None, source="sheet")
    return with_masses(table, masses)


def write_sheet(plan, path: str | Path, repeats: int = 1, units: str = "si") -> Path:
    """Write the measurement sheet of a plan.

    Args:
        plan: a :class:`~robocal.plan_reader.PlanFile` (:func:`robocal.read_plan`), a
            :class:`~robocal.planning.planner.Plan` or the path of a plan file.
        path: the CSV file to write (atomically).
        repeats: measurements of every target per experiment.
        units: ``"si"`` (m, rad) or ``"mm-deg"`` (mm, deg: the units of most pendants and
            tracker software).
    """
    from ..plan_reader import as_plan_file

    plan = as_plan_file(plan)
    names = plan.joint_names
    if not names:
        raise MeasurementFileError(f"{plan.name} lacks robot.joint_names: the sheet needs them")
    kind = plan.measurement or "position"
    points = [[0.0, 0.0, 0.0]] if plan.tool_points is None else plan.tool_points.tolist()
    kinds = _joint_kinds(plan, names) if units == "mm-deg" else ["revolute"] * len(names)
    visible = None
    if plan.visible is not None and plan.tracker and len(plan.tracker["stations"]) >= 2:
        visible = np.asarray(plan.visible).reshape(len(plan.q), len(plan.tracker["stations"]),
                                                   len(points))
    table = sheet_table(plan.q, plan.wrench_world, names, kind, len(points), repeats, visible,
                        plan.mass)
    measured = ", ".join(measured_columns(kind))
    comments = (
        f"robocal measurement sheet for plan {plan.name}: {len(plan.q)} experiments x {repeats} "
        f"repeat(s) x {len(points)} target(s), {kind} measurement, robot {plan.robot_source}",
        *_load_lines(plan),
        f"measure the target (tool point index) and fill in {measured} in the tracker's frame "
        + ("(m, rad)." if units == "si" else "(mm, deg)."),
        "Leave the measurement cells empty for a target that was not seen. Joint values may be "
        "replaced by those read back from the controller.",
        "tool points (tool frame, m): " + "; ".join(
            f"{k}: [{', '.join(f'{c:g}' for c in p)}]" for k, p in enumerate(points)),
    )
    if visible is not None:
        comments += (f"station: which of the {visible.shape[1]} tracker stations measures the "
                     "target (1 = the first [[tracker]]); each line holds what that station "
                     "reads, in its own frame.",)
    text = format_measurements(table, kinds, units, comments, empty=True)
    return write_atomic(path, text)


def _load_lines(plan) -> tuple[str, ...]:
    """The sheet's instruction about the load: the wrench to apply, or the mass to hang."""
    if plan.mass is None:
        return ("For each line: move to the joint values, apply the wrench (N, N·m, world axes "
                "at the working point),",)
    com = (plan.loads or {}).get("load_com")
    where = "" if com is None else (", its centre of mass at [" + ", ".join(
        f"{c:g}" for c in com) + "] m in the tool frame")
    return ("For each line: move to the joint values, hang the mass given in the mass column "
            f"(kg{where}; 0: no mass),",
            "(fx..mz are that mass's weight at the working point, N, N·m, world axes: leave "
            "them as they are; identify checks the force against the mass),")


def _joint_kinds(plan, names) -> list[str]:
    """Joint kinds of the plan's robot (loaded once, for the unit of each joint column)."""
    robot = plan.robot if plan.robot is not None else plan.load_robot()
    if list(robot.joint_names) != list(names):
        raise MeasurementFileError(f"the plan's joint_names {list(names)} differ from those of "
                                   f"robot {plan.robot_source!r}: {list(robot.joint_names)}")
    return list(robot.joint_kinds)


__all__ = ["format_measurements", "measurement_header", "sheet_table", "with_masses",
           "write_measurements", "write_sheet"]
