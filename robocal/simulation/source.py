"""The error-source family of a virtual calibration: what makes a "true" robot differ from nominal.

A true robot (:class:`~robocal.simulation.truth.TrueRobot`) is drawn by letting every enabled
source write into one :class:`TruthDraft` (a mutable workspace, like
:class:`~robocal.models.blocks.RobotEdit`). A source may

* add to ``draft.full_values``: values of the *reference* model's full parameter set
  (``draft.reference.full_parameters``: every joint placement error, tool-point offset and joint
  compliance the complete model knows, physical units: m, rad, rad/(N·m), m/N; compliances start at
  the robot's nominal ones, everything else at zero);
* append to ``draft.joint_errors`` a function ``e(q_command) -> dq`` (rad or m per chain joint,
  shape (n,)): the true joint positions are ``q_command + sum(e(q_command))`` (transmission,
  encoder or joint-periodic errors);
* append to ``draft.joint_torques`` a function ``tau(robot, q) -> tau`` (N·m or N per chain joint,
  shape (n,)) of the true robot (:class:`~robocal.Robot`, placement errors applied) at its deflected
  joint positions ``q``: extra static loads the joints deflect under, ``dq = K (J^T W + sum tau)``
  (link weights, cable forces);
* append to ``draft.frame_errors`` a function ``e(q_command, oMt) -> oMt`` of the command and the
  true tool frame (:class:`pinocchio.SE3`, world): the frame the tracker sees instead (errors of
  the tool's place that no joint position expresses, such as a thermal scale of the links);
* add to ``draft.station_errors``, (k - 1, 6), the frame errors ``xi_s = [t; r]`` (m, rad) of
  tracker stations 2..k (:mod:`robocal.models.stations`; empty with one station).

Each source is a frozen dataclass whose fields are its sizes (SI; the defaults are what a
calibration engineer would assume for a serviced industrial arm), with a class-level ``name`` (its
key in ``[simulation]`` and on the command line), ``description``, ``enabled_by_default`` and
``min_stations`` (a source that needs several tracker stations, 2, is left out of a problem with
fewer by :func:`robocal.simulate`).
:func:`register_source` adds a class to :data:`SOURCES`; every module of
:mod:`robocal.simulation.sources` is imported when the registry is first used, so a new source is
one new file there::

    @register_source
    @dataclass(frozen=True)
    class EncoderOffsets(ErrorSource):
        name: ClassVar[str] = "encoder_offset"
        description: ClassVar[str] = "constant joint offsets (rad)"
        enabled_by_default: ClassVar[bool] = False
        angle: float = 1e-4          # rad, standard deviation

        def draw(self, draft, rng):
            offsets = self.angle * rng.normal(size=draft.robot.dof)
            draft.joint_errors.append(lambda q: offsets)

Every source draws from its own generator (derived from the seed, the trial and the source's
name), so enabling one source does not change what the others draw.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..errors import ScenarioError

JointError = Callable[[np.ndarray], np.ndarray]
"""``e(q_command) -> dq``: joint position error (rad or m per chain joint) at a command."""

JointTorque = Callable[[object, np.ndarray], np.ndarray]
"""``tau(robot, q) -> tau``: extra joint torque (N·m or N per chain joint) of the true robot at
its deflected joint positions."""

FrameError = Callable[[np.ndarray, object], object]
"""``e(q_command, oMt) -> oMt``: the tool frame (:class:`pinocchio.SE3`, world) the tracker sees
at a command instead of the true robot's ``oMt``."""


@dataclass
class TruthDraft:
    """A true robot being drawn (mutable workspace of :func:`~robocal.simulation.draw_truth`).

    Attributes:
        reference: the complete identification model of the robot and measurement (combined:
            placements, tool points, compliances; its ``full_parameters`` index ``full_values``).
        full_values: values of ``reference.full_parameters`` (physical units), writable.
        joint_errors: joint position error functions (see the module docstring).
        joint_torques: extra joint torque functions (see the module docstring).
        frame_errors: tool frame error functions (see the module docstring).
        station_errors: (k - 1, 6) frame errors ``[t; r]`` of tracker stations 2..k, m and rad,
            writable (zeros; (0, 6) with one station).
        notes: what each source drew, for reports (JSON-friendly values).
    """

    reference: object
    full_values: np.ndarray
    joint_errors: list[JointError] = field(default_factory=list)
    joint_torques: list[JointTorque] = field(default_factory=list)
    frame_errors: list[FrameError] = field(default_factory=list)
    notes: dict = field(default_factory=dict)
    station_errors: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))

    @property
    def robot(self):
        """The nominal robot (:class:`~robocal.Robot`)."""
        return self.reference.robot

    def indices(self, kind: str) -> np.ndarray:
        """Indices into ``full_values`` of the full parameters of one ``kind`` (placement,
        tool_point, compliance, pivot)."""
        return np.array([i for i, p in enumerate(self.reference.full_parameters)
                         if p.kind == kind], dtype=int)


class ErrorSource(ABC):
    """Base class of an error source (a frozen dataclass; fields are its sizes, SI)."""

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    enabled_by_default: ClassVar[bool] = True
    min_stations: ClassVar[int] = 1

    @abstractmethod
    def draw(self, draft: TruthDraft, rng: np.random.Generator) -> None:
        """Write one random draw of this source into ``draft`` (see the module docstring)."""

    def describe(self) -> str:
        """One line: the source and its sizes."""
        sizes = ", ".join(f"{f.name} = {getattr(self, f.name):g}" for f in dataclasses.fields(self))
        return f"{self.name} ({self.description}){': ' + sizes if sizes else ''}"

    def settings(self) -> dict:
        """The sizes as a dict (what ``[simulation.<name>]`` holds)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_settings(cls, table: dict | None, where: str = "[simulation]") -> ErrorSource:
        """The source with the sizes of a ``[simulation.<name>]`` table (missing keys: defaults).

        Raises:
            ScenarioError: an unknown key, or a size that is not a finite number >= 0.
        """
        table = dict(table or {})
        valid = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(table) - set(valid))
        if unknown:
            raise ScenarioError(f"{where}: unknown key(s) {unknown} for source {cls.name!r}; "
                                f"valid: {sorted(valid)}")
        values = {}
        for key, value in table.items():
            default = getattr(cls, key, None)
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    raise ScenarioError(f"{where}.{key} must be true or false, got {value!r}")
                values[key] = value
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not np.isfinite(value) or value < 0:
                raise ScenarioError(f"{where}.{key} must be a number >= 0 (SI units), "
                                    f"got {value!r}")
            values[key] = float(value)
        return cls(**values)


SOURCES: dict[str, type[ErrorSource]] = {}
"""Every error source by name (filled by :func:`register_source`; see :func:`source_classes`)."""

_LOADED = False


def register_source(cls: type[ErrorSource]) -> type[ErrorSource]:
    """Class decorator: add an :class:`ErrorSource` subclass to :data:`SOURCES` by its name."""
    if not cls.name:
        raise TypeError(f"{cls.__name__} needs a class-level name")
    if cls.name in SOURCES and SOURCES[cls.name] is not cls:
        raise TypeError(f"two error sources are named {cls.name!r}")
    SOURCES[cls.name] = cls
    return cls


def source_classes() -> dict[str, type[ErrorSource]]:
    """:data:`SOURCES` after importing every module of :mod:`robocal.simulation.sources`, in
    name order."""
    global _LOADED
    if not _LOADED:
        from . import sources

        for info in sorted(pkgutil.iter_modules(sources.__path__), key=lambda i: i.name):
            if not info.name.startswith("_"):
                importlib.import_module(f"{sources.__name__}.{info.name}")
        _LOADED = True
    return dict(sorted(SOURCES.items()))


def get_source(name: str, settings: dict | None = None,
               where: str = "[simulation]") -> ErrorSource:
    """The source ``name`` with ``settings`` (a ``[simulation.<name>]`` table; None: defaults).

    Raises:
        ScenarioError: unknown name (the valid ones are listed) or bad settings.
    """
    classes = source_classes()
    if name not in classes:
        raise ScenarioError(f"{where}: unknown error source {name!r}; valid: {list(classes)}")
    return classes[name].from_settings(settings, f"{where}.{name}" if where else name)


def default_sources() -> tuple[ErrorSource, ...]:
    """Every source enabled by default, with its default sizes, in name order."""
    return tuple(cls() for cls in source_classes().values() if cls.enabled_by_default)


__all__ = ["ErrorSource", "FrameError", "JointError", "JointTorque", "SOURCES", "TruthDraft",
           "default_sources", "get_source", "register_source", "source_classes"]
