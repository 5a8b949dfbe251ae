"""The CSV path file of a ``[test_path]`` table with ``kind = "csv"``: one node a line.

:func:`read_path_csv` reads it into a :class:`CsvPath` in *part* coordinates: positions in m,
tool orientations as rotation matrices from ``roll, pitch, yaw`` in rad (R = Rz(yaw) Ry(pitch)
Rx(roll) as in URDF, the tool frame in the part frame), wrenches in N and N·m along part axes at
the working point (see :mod:`robocal.conventions`). The columns are documented with the scenario
keys in :mod:`robocal.paths`. A bad file raises one :class:`~robocal.errors.ScenarioError`
naming the file and the line; more than :data:`~robocal.path_shapes.MAX_NODES` nodes are refused.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import RobocalError, ScenarioError
from .files import data_lines, read_text_file
from .path_shapes import MAX_NODES, _readonly

CSV_POSITION = ("x", "y", "z")
CSV_ORIENTATION = ("roll", "pitch", "yaw")
CSV_WRENCH = ("fx", "fy", "fz", "mx", "my", "mz")


@dataclass(frozen=True)
class CsvPath:
    """A path read by :func:`read_path_csv`, part coordinates.

    Attributes:
        position_part: nodes (s, 3), m.
        rotation_part: tool orientations (s, 3, 3) or None when the file has no roll, pitch, yaw.
        wrench_part: wrenches (s, 6), N and N·m, part axes, or None when the file has none.
    """

    position_part: np.ndarray
    rotation_part: np.ndarray | None
    wrench_part: np.ndarray | None


def read_path_csv(path: str | Path) -> CsvPath:
    """Read a CSV path file (format in :mod:`robocal.paths`).

    Raises:
        ScenarioError: the file is missing, has unknown or incomplete columns, or a bad value.
    """
    path = Path(path)
    try:
        text = read_text_file(path, "path file")
    except RobocalError as err:
        raise ScenarioError(f"cannot read the path file: {err}") from err
    lines = data_lines(text)
    if not lines:
        raise ScenarioError(
            f"{path} is empty: give a header line such as x,y,z, then one node a line"
        )
    if len(lines) - 1 > MAX_NODES:
        raise ScenarioError(f"{path} has {len(lines) - 1} nodes, more than the supported "
                            f"{MAX_NODES}; give fewer lines")
    rows = list(csv.reader(line for _, line in lines))
    header = [h.strip().lower() for h in rows[0]]
    valid = CSV_POSITION + CSV_ORIENTATION + CSV_WRENCH
    unknown = [h for h in header if h not in valid]
    if unknown or len(set(header)) != len(header):
        what = f"unknown columns {unknown}" if unknown else "repeated columns"
        raise ScenarioError(
            f"{path}: {what} in the header {header}; valid columns: {', '.join(valid)}"
        )
    groups = {}
    for group, names, required in (("position", CSV_POSITION, True),
                                   ("orientation", CSV_ORIENTATION, False),
                                   ("wrench", CSV_WRENCH, False)):
        present = [h for h in names if h in header]
        if (present or required) and len(present) != len(names):
            missing = [h for h in names if h not in header]
            raise ScenarioError(f"{path}: the header lacks the {group} columns {missing} "
                                f"(give all of {', '.join(names)}{'' if required else ' or none'})")
        groups[group] = [header.index(h) for h in names] if present else None
    values = np.empty((len(rows) - 1, len(header)))
    for k, ((n, _), row) in enumerate(zip(lines[1:], rows[1:])):
        if len(row) != len(header):
            raise ScenarioError(
                f"{path}, line {n}: {len(row)} values, but the header names {len(header)} columns"
            )
        try:
            values[k] = [float(v) for v in row]
        except ValueError as err:
            raise ScenarioError(f"{path}, line {n}: {err}; give numbers (m, rad, N, N·m)") from err
        if not np.all(np.isfinite(values[k])):
            raise ScenarioError(f"{path}, line {n}: NaN or infinite value")
    if values.shape[0] == 0:
        raise ScenarioError(f"{path} has a header but no nodes")
    rot = None
    if groups["orientation"] is not None:
        rot = np.array([pin.rpy.rpyToMatrix(*v) for v in values[:, groups["orientation"]]])
    wrench = None if groups["wrench"] is None else _readonly(values[:, groups["wrench"]])
    return CsvPath(_readonly(values[:, groups["position"]]), _readonly(rot), wrench)


__all__ = ["CSV_ORIENTATION", "CSV_POSITION", "CSV_WRENCH", "CsvPath", "read_path_csv"]
