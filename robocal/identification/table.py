"""Measured data in memory: :class:`MeasurementTable` (SI units), the columns of the file format.

The file format itself is documented in :mod:`robocal.identification.measurements_file`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError

KINDS = ("position", "pose", "distance")
WRENCH_COLUMNS = ("fx", "fy", "fz", "mx", "my", "mz")
MASS_COLUMN = "mass"
POSITION_COLUMNS = ("x", "y", "z")
ROTATION_COLUMNS = ("rx", "ry", "rz")
DISTANCE_COLUMN = "distance"
UNITS = {
    "length": {"m": 1.0, "mm": 1e-3},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "force": {"N": 1.0, "kN": 1e3},
    "moment": {"Nm": 1.0, "kNm": 1e3},
    "mass": {"kg": 1.0},
}
class MeasurementFileError(ScenarioError):
    """A measurement file or measurement sheet cannot be read; the message gives the line."""


@dataclass(frozen=True)
class MeasurementTable:
    """Measured targets, one entry per measured line of the file (SI units).

    Attributes:
        kind: ``"position"``, ``"pose"`` or ``"distance"`` (from the columns present).
        joint_names: chain joints, the column order of ``q``.
        experiment: experiment id of each entry (text).
        repeat: repeat number of each entry, (N,) int.
        station: tracker station id of each entry (text; ``"1"`` when the file has none).
        q: joint values, (N, n), rad or m.
        wrench_world: applied wrench, (N, 6), N and N·m, world axes at the working point.
        target: tool-point index, (N,) int.
        position_tracker: measured target positions in the tracker frame, (N, 3), m, or None
            for distance measurements.
        rotation_tracker: rotation vectors of the target frame in the tracker frame, (N, 3), rad,
            or None unless the kind is ``"pose"``.
        distance: measured pivot-to-target distances, (N,), m, or None.
        line: line number in the file of each entry, (N,) int (0 for tables built in code).
        source: the file name (for messages).
        mass: the mass hung at the tool, (N,), kg (0: unloaded), for hung weights (the wrench is
            then its weight), or None.
    """

    kind: str
    joint_names: tuple[str, ...]
    experiment: tuple[str, ...]
    repeat: np.ndarray
    station: tuple[str, ...]
    q: np.ndarray
    wrench_world: np.ndarray
    target: np.ndarray
    position_tracker: np.ndarray | None = None
    rotation_tracker: np.ndarray | None = None
    distance: np.ndarray | None = None
    line: np.ndarray | None = None
    source: str = "measurements"
    mass: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise MeasurementFileError(f"measurement kind must be one of {KINDS}, got {self.kind!r}")
        N = len(self.experiment)
        for name in ("repeat", "target", "line"):
            value = getattr(self, name)
            arr = np.zeros(N, dtype=int) if value is None else np.asarray(value, dtype=int).copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        for name in ("q", "wrench_world", "position_tracker", "rotation_tracker", "distance",
                     "mass"):
            value = getattr(self, name)
            if value is not None:
                arr = np.array(value, dtype=float)
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)
        object.__setattr__(self, "experiment", tuple(str(e) for e in self.experiment))
        object.__setattr__(self, "station", tuple(str(s) for s in self.station))
        need = {"position": ("position_tracker",), "pose": ("position_tracker", "rotation_tracker"),
                "distance": ("distance",)}[self.kind]
        for name in need:
            if getattr(self, name) is None:
                raise MeasurementFileError(f"a {self.kind} measurement table needs {name}")
        shapes = {"q": (N, len(self.joint_names)), "wrench_world": (N, 6), "target": (N,),
                  "repeat": (N,), "line": (N,), "position_tracker": (N, 3),
                  "rotation_tracker": (N, 3), "distance": (N,), "mass": (N,)}
        for name, shape in shapes.items():
            value = getattr(self, name)
            if value is not None and value.shape != shape:
                raise MeasurementFileError(f"{name} must have shape {shape}, got {value.shape}")
        if len(self.station) != N:
            raise MeasurementFileError(f"station must hold {N} ids, got {len(self.station)}")

    def __len__(self) -> int:
        return len(self.experiment)

    @property
    def experiments(self) -> tuple[str, ...]:
        """Distinct experiment ids, in order of first appearance."""
        return tuple(dict.fromkeys(self.experiment))

    @property
    def stations(self) -> tuple[str, ...]:
        """Distinct station ids, in order of first appearance."""
        return tuple(dict.fromkeys(self.station))

    def where(self, k: int) -> str:
        """``file, line L`` (or ``entry k``) for messages about entry k."""
        n = int(self.line[k])
        return f"{self.source}, line {n}" if n > 0 else f"{self.source}, entry {k + 1}"

    def subset(self, mask) -> MeasurementTable:
        """The entries selected by a boolean mask or an index array."""
        idx = np.arange(len(self))[mask]

        def pick(a):
            return None if a is None else a[idx]

        return MeasurementTable(
            self.kind, self.joint_names, tuple(self.experiment[i] for i in idx), self.repeat[idx],
            tuple(self.station[i] for i in idx), self.q[idx], self.wrench_world[idx],
            self.target[idx], pick(self.position_tracker), pick(self.rotation_tracker),
            pick(self.distance), self.line[idx], self.source, pick(self.mass))


def measured_columns(kind: str) -> tuple[str, ...]:
    return {"position": POSITION_COLUMNS, "pose": POSITION_COLUMNS + ROTATION_COLUMNS,
            "distance": (DISTANCE_COLUMN,)}[kind]



__all__ = ["DISTANCE_COLUMN", "KINDS", "MASS_COLUMN", "POSITION_COLUMNS", "ROTATION_COLUMNS",
           "UNITS", "WRENCH_COLUMNS", "MeasurementFileError", "MeasurementTable",
           "measured_columns"]
