"""The measurement file (CSV): what the tracker saw, one line per measured target.

Format (UTF-8, a byte-order mark is tolerated; ``#`` lines and blank lines are comments; the first
other line is the header, required; columns in any order)::

    experiment        an id (any text): lines of one experiment share it (the plan's 1, 2, ...)
    repeat            optional: repeat number (default: 1, 2, ... in file order per experiment
                      and target)
    station           optional: tracker station id (default: one station); each station has
                      its own unknown frame
    <joint names>     one column per chain joint, named as in the URDF: rad (revolute) or m
                      (prismatic)
    fx fy fz mx my mz optional (missing: 0): N and N·m, world-aligned axes at the working point
    mass              optional (hung weights, written by the sheet of such a plan): the mass
                      hung at the tool, kg, 0 for an unloaded line; the line's force fx, fy, fz
                      must then be its weight [0, 0, -mass G] (G = 9.80665 m/s², world z up;
                      within 1e-6 of m G, or 1e-9 N for 0), else the line is refused
    target            tool-point index (0 is the working point)
    x y z             m, the target in the tracker's own frame (position and pose measurement)
    rx ry rz          rad, rotation vector of the target frame in the tracker frame (pose)
    distance          m, pivot-to-target distance (distance measurement)
    note              optional free text, ignored

A unit suffix in the header changes the unit of a column: ``x_mm``, ``distance_mm``, ``q1_deg``
(revolute joints and rx, ry, rz: ``_rad`` or ``_deg``; lengths and prismatic joints: ``_m`` or
``_mm``; forces ``_N`` or ``_kN``; moments ``_Nm`` or ``_kNm``; the mass ``_kg``). A line whose
measurement cells are all empty is a target that was not seen and is skipped (the sheet written
by :mod:`.sheet` has such lines until the operator fills them in). Anything else (an unknown
column or unit, a text where a number belongs, a NaN, a joint outside its limits, a half-filled
line, a mass below 0 or whose weight is not the line's force) is refused with the line number.
Inside, everything is SI (m, rad, N, N·m, kg).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..files import data_lines
from ..models.gravity import G
from .table import (
    DISTANCE_COLUMN,
    MASS_COLUMN,
    POSITION_COLUMNS,
    ROTATION_COLUMNS,
    UNITS,
    WRENCH_COLUMNS,
    MeasurementFileError,
    MeasurementTable,
    measured_columns,
)

LIMIT_TOLERANCE = 1e-6
"""Joint values this far (rad or m) outside the limits are accepted (controller round-off)."""

WEIGHT_TOLERANCE = 1e-6
"""A line's force may differ from the weight of its mass by this fraction of m G (1e-9 N for an
unloaded line)."""


def _quantities(joint_names, joint_kinds) -> dict[str, str]:
    """Physical quantity of every numeric column (for the unit suffixes)."""
    out = {name: ("length" if kind == "prismatic" else "angle")
           for name, kind in zip(joint_names, joint_kinds)}
    out.update({c: "length" for c in POSITION_COLUMNS + (DISTANCE_COLUMN,)})
    out.update({c: "angle" for c in ROTATION_COLUMNS})
    out.update({c: "force" for c in WRENCH_COLUMNS[:3]})
    out.update({c: "moment" for c in WRENCH_COLUMNS[3:]})
    out[MASS_COLUMN] = "mass"
    return out


_TEXT_COLUMNS = ("experiment", "repeat", "station", "target", "note")


def _parse_header(cells, joint_names, joint_kinds, where: str) -> list[tuple[str, float]]:
    """(column, factor to SI) for each header cell."""
    quantities = _quantities(joint_names, joint_kinds)
    out: list[tuple[str, float]] = []
    for raw in cells:
        name = raw.strip()
        if name in joint_names or name.lower() in _TEXT_COLUMNS or name.lower() in quantities:
            key = name if name in joint_names else name.lower()
            out.append((key, 1.0))
            continue
        base, _, unit = name.rpartition("_")
        key = base if base in joint_names else base.lower()
        if base and key in quantities:
            units = UNITS[quantities[key]]
            if unit not in units:
                raise MeasurementFileError(
                    f"{where}: column {name!r}: unit {unit!r} is not accepted for a "
                    f"{quantities[key]}; use {' or '.join(f'{key}_{u}' for u in units)} "
                    f"(or {key}: SI)")
            out.append((key, units[unit]))
            continue
        valid = ["experiment", "repeat", "station", *joint_names, *WRENCH_COLUMNS, MASS_COLUMN,
                 "target",
                 *POSITION_COLUMNS, *ROTATION_COLUMNS, DISTANCE_COLUMN, "note"]
        raise MeasurementFileError(
            f"{where}: unknown column {name!r}; valid columns: {', '.join(valid)} (joint columns "
            "are named as the URDF joints; a unit suffix such as _mm or _deg may follow)")
    seen = [k for k, _ in out]
    twice = sorted({k for k in seen if seen.count(k) > 1})
    if twice:
        raise MeasurementFileError(f"{where}: column(s) {twice} given twice")
    return out


def _kind_of(columns, where: str) -> str:
    has = set(columns)
    if DISTANCE_COLUMN in has:
        if has & set(POSITION_COLUMNS + ROTATION_COLUMNS):
            raise MeasurementFileError(f"{where}: a distance file has no x, y, z, rx, ry, rz columns")
        return "distance"
    kind = "pose" if has & set(ROTATION_COLUMNS) else "position"
    missing = [c for c in measured_columns(kind) if c not in has]
    if missing:
        raise MeasurementFileError(
            f"{where}: the header lacks the measurement column(s) {missing} (position: x, y, z; "
            "pose: x, y, z, rx, ry, rz; distance: distance)")
    return kind


# -- reading -----------------------------------------------------------------------------------
def read_measurements(path: str | Path, robot, kind: str | None = None) -> MeasurementTable:
    """Read a measurement file (format in the module docstring) for ``robot``.

    Args:
        path: the CSV file.
        robot: the :class:`~robocal.robot.Robot` measured (joint names, kinds, limits, tool points).
        kind: expected measurement (``"position"``, ``"pose"`` or ``"distance"``); None: any.

    Raises:
        MeasurementFileError: with the file and line number of the first problem.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError as err:
        raise MeasurementFileError(f"measurement file {path} does not exist") from err
    except (OSError, UnicodeDecodeError) as err:
        raise MeasurementFileError(f"cannot read the measurement file {path}: {err}") from err
    return parse_measurements(text, robot, kind, source=str(path))


def parse_measurements(text: str, robot, kind: str | None = None,
                       source: str = "measurements") -> MeasurementTable:
    """Parse the text of a measurement file (see :func:`read_measurements`)."""
    text = text.lstrip("\ufeff")
    lines = data_lines(text)
    if not lines:
        raise MeasurementFileError(
            f"{source} is empty: give a header line such as experiment,"
            f"{','.join(robot.joint_names)},target,x,y,z, then one measured target a line")
    n_head, head = lines[0]
    columns = _parse_header(next(csv.reader([head])), robot.joint_names, robot.joint_kinds,
                            f"{source}, line {n_head}")
    names = [c for c, _ in columns]
    where_head = f"{source}, line {n_head}"
    missing = [c for c in ("experiment", *robot.joint_names, "target") if c not in names]
    if missing:
        raise MeasurementFileError(f"{where_head}: the header lacks the column(s) {missing}")
    found = _kind_of(names, where_head)
    if kind is not None and found != kind:
        raise MeasurementFileError(
            f"{where_head}: the columns are those of a {found} measurement, but the scenario "
            f"measures {kind} ({', '.join(measured_columns(kind))})")
    index = {c: i for i, c in enumerate(names)}
    factor = {c: f for c, f in columns}
    measured = measured_columns(found)
    n_points = len(robot.tool_points)
    out: dict[str, list] = {k: [] for k in ("experiment", "repeat", "station", "q", "w", "target",
                                            "meas", "line", "mass")}
    counts: dict[tuple, int] = {}
    for n, line in lines[1:]:
        where = f"{source}, line {n}"
        cells = next(csv.reader([line]))
        if len(cells) != len(names):
            raise MeasurementFileError(
                f"{where}: {len(cells)} values, but the header names {len(names)} columns")
        cells = [c.strip() for c in cells]
        values = [cells[index[c]] for c in measured]
        if all(v == "" for v in values):
            continue  # a target not seen
        def number(col, _cells=cells, _where=where):
            raw = _cells[index[col]]
            try:
                x = float(raw) * factor[col]
            except ValueError:
                raise MeasurementFileError(
                    f"{_where}: column {col!r} holds {raw!r}, not a number") from None
            if not math.isfinite(x):
                raise MeasurementFileError(f"{_where}: column {col!r} holds {raw!r}: give a "
                                           "finite number")
            return x
        for col in ("experiment", "target"):
            if cells[index[col]] == "":
                raise MeasurementFileError(f"{where}: column {col!r} is empty")
        q = np.array([number(c) for c in robot.joint_names])
        bad = np.flatnonzero((q < robot.lower - LIMIT_TOLERANCE) | (q > robot.upper + LIMIT_TOLERANCE))
        if bad.size:
            j = int(bad[0])
            raise MeasurementFileError(
                f"{where}: joint {robot.joint_names[j]!r} = {q[j]:.6g} is outside its limits "
                f"[{robot.lower[j]:.6g}, {robot.upper[j]:.6g}] (rad or m; a unit suffix such as "
                f"{robot.joint_names[j]}_deg in the header changes the unit)")
        w = np.array([number(c) if c in index else 0.0 for c in WRENCH_COLUMNS])
        mass = (_mass(cells[index[MASS_COLUMN]], factor[MASS_COLUMN], w, where)
                if MASS_COLUMN in index else None)
        target = _integer(cells[index["target"]], "target", where)
        if not 0 <= target < n_points:
            raise MeasurementFileError(
                f"{where}: target {target} does not exist: the scenario has {n_points} tool "
                f"point(s), indices 0..{n_points - 1}")
        empty = [c for c in measured if cells[index[c]] == ""]
        if empty:
            raise MeasurementFileError(
                f"{where}: measurement column(s) {empty} are empty but others are filled; "
                "fill all of them, or none for a target that was not seen")
        meas = [number(c) for c in measured]
        experiment = cells[index["experiment"]]
        station = cells[index["station"]] if "station" in index and cells[index["station"]] else "1"
        key = (experiment, target, station)
        if "repeat" in index and cells[index["repeat"]] != "":
            repeat = _integer(cells[index["repeat"]], "repeat", where)
        else:
            repeat = counts.get(key, 0) + 1
        counts[key] = max(counts.get(key, 0), repeat)
        for k, v in (("experiment", experiment), ("repeat", repeat), ("station", station),
                     ("q", q), ("w", w), ("target", target), ("meas", meas), ("line", n),
                     ("mass", mass)):
            out[k].append(v)
    if not out["line"]:
        raise MeasurementFileError(
            f"{source} holds no measured target (every measurement cell is empty): fill in the "
            "sheet with what the tracker measured")
    seen: dict[tuple, int] = {}
    for e, r, s, t, n in zip(out["experiment"], out["repeat"], out["station"], out["target"],
                             out["line"]):
        if (e, r, s, t) in seen:
            raise MeasurementFileError(
                f"{source}, line {n}: experiment {e}, repeat {r}, target {t} was already measured "
                f"on line {seen[(e, r, s, t)]}")
        seen[(e, r, s, t)] = n
    meas = np.array(out["meas"], dtype=float)
    return MeasurementTable(
        kind=found, joint_names=tuple(robot.joint_names), experiment=tuple(out["experiment"]),
        repeat=np.array(out["repeat"]), station=tuple(out["station"]),
        q=np.array(out["q"]), wrench_world=np.array(out["w"]), target=np.array(out["target"]),
        position_tracker=meas[:, :3] if found != "distance" else None,
        rotation_tracker=meas[:, 3:6] if found == "pose" else None,
        distance=meas[:, 0] if found == "distance" else None,
        line=np.array(out["line"]), source=source,
        mass=np.array(out["mass"]) if MASS_COLUMN in index else None)


def _mass(raw: str, factor: float, wrench_world: np.ndarray, where: str) -> float:
    """The hung mass of a line, kg, checked against the line's force (its weight)."""
    try:
        m = float(raw) * factor
    except ValueError:
        m = math.nan
    if not math.isfinite(m) or m < 0:
        raise MeasurementFileError(
            f"{where}: column 'mass' holds {raw!r}: give the mass hung at the tool in kg, a "
            "number >= 0 (0 for an unloaded measurement)")
    expected = np.array([0.0, 0.0, -m * G]) + 0.0  # no -0 in the message
    found = wrench_world[:3]
    tolerance = WEIGHT_TOLERANCE * m * G if m > 0 else 1e-9
    if np.linalg.norm(found - expected) > tolerance:
        raise MeasurementFileError(
            f"{where}: mass {m:g} kg, but the force fx, fy, fz is [{found[0]:.6g}, "
            f"{found[1]:.6g}, {found[2]:.6g}] N; the weight of that mass is [0, 0, "
            f"{expected[2]:.6g}] N (world z up, G = {G} m/s²): correct the mass or the force "
            "(the sheet of the plan gives both)")
    return m


def _integer(raw: str, col: str, where: str) -> int:
    try:
        x = float(raw)
    except ValueError:
        raise MeasurementFileError(f"{where}: column {col!r} holds {raw!r}, not a whole "
                                   "number") from None
    if not math.isfinite(x) or x != int(x) or x < 0:
        raise MeasurementFileError(f"{where}: column {col!r} holds {raw!r}: give a whole "
                                   "number >= 0")
    return int(x)


__all__ = ["LIMIT_TOLERANCE", "parse_measurements", "read_measurements"]
