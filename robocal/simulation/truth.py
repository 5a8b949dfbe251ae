"""A drawn "true" robot: what the tracker sees and where the working point really is.

:func:`draw_truth` lets every error source (:mod:`robocal.simulation.source`) write into a
:class:`~robocal.simulation.source.TruthDraft` and freezes it into a :class:`TrueRobot`:

* the reference model (combined: every joint placement error, tool-point offset and joint
  compliance; the scenario's measurement) applied with the drawn full values
  (:class:`~robocal.models.AppliedModel`);
* joint position errors ``e(q_command)`` (rad or m) added to the command;
* extra joint torques ``tau(robot, q)`` (N·m or N) the joints deflect under besides the wrench;
* tool frame errors ``e(q_command, oMt)``: the frame the tracker sees instead of the true one.

The joints of the true robot sit at ``q = q_command + sum e(q_command) + dq`` with the deflection
``dq = K (J_load(q)^T W - g(q) + sum tau(robot, q))`` solved by fixed-point iteration (K the true
compliances, W the wrench at the working point, N and N·m, world axes; ``g`` the true arm's
generalized gravity, only when the model's ``gravity`` is on, as the identification assumes). World
= the robot's nominal base frame; the tracker's frame is the world (simulations place no unknown
tracker). With several stations (:meth:`TrueRobot.station_frames`) the first stands at its
``[[tracker]]`` place ``c_1`` with world axes, station s at ``(I, c_s) exp6(xi_s)``
(``station_errors``).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from ..models import AppliedModel, CombinedModel, IdentificationModel
from ..models.applied import joint_deflection
from .source import ErrorSource, TruthDraft


@dataclass(frozen=True, eq=False)
class TrueRobot:
    """A true robot (see the module docstring).

    Attributes:
        applied: the reference model carrying the drawn placement, tool-point and compliance
            values.
        joint_errors, joint_torques: the drawn joint position errors and extra torques.
        notes: what each source drew (JSON-friendly).
        frame_errors: the drawn tool frame errors (applied in order after the kinematics).
        station_errors: (k - 1, 6) frame errors ``[t; r]`` of tracker stations 2..k, m and rad.
    """

    applied: AppliedModel
    joint_errors: tuple = ()
    joint_torques: tuple = ()
    notes: dict | None = None
    frame_errors: tuple = ()
    station_errors: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))

    def station_frames(self, stations_xyz) -> tuple[pin.SE3, ...]:
        """``transform_tracker_to_world`` of each station, from their ``[[tracker]]`` places
        (k, 3), m: the first's axes the world's, station s's moved by ``exp6(xi_s)``."""
        xyz = np.asarray(stations_xyz, dtype=float)
        if len(xyz) != len(self.station_errors) + 1:
            raise InvalidInput(f"the truth was drawn for {len(self.station_errors) + 1} tracker "
                               f"stations, got {len(xyz)} station places")
        frames = [pin.SE3(np.eye(3), xyz[0])]
        for c, xi in zip(xyz[1:], self.station_errors):
            frames.append(pin.SE3(np.eye(3), c) * pin.exp6(pin.Motion(xi)))
        return tuple(frames)

    @property
    def robot(self):
        """The true robot (:class:`~robocal.Robot`; placements, tool points, compliances)."""
        return self.applied.robot

    @property
    def measurement(self):
        """The measurement (:mod:`robocal.measurements`) the tracker makes."""
        return self.applied.measurement

    def joint_positions(self, q_command, wrench_world=None) -> np.ndarray:
        """True joint positions of one command under a wrench (rad or m, shape (n,))."""
        robot = self.robot
        q0 = np.array(q_command, dtype=float)
        for e in self.joint_errors:
            q0 = q0 + e(np.asarray(q_command, dtype=float))
        w = np.zeros(6) if wrench_world is None else np.asarray(wrench_world, dtype=float)
        extra, gravity = None, self.applied.gravity  # the arm's weight, with the model's gravity
        if self.joint_torques or gravity is not None:
            def extra(q):
                tau = np.zeros(robot.dof) if gravity is None else gravity.load_one(q)
                for load in self.joint_torques:
                    tau = tau + load(robot, q)
                return tau
        return q0 + joint_deflection(robot, q0, w, extra, what="the true robot's joint deflection")

    def _frames(self, qs, ws):
        robot = self.robot
        data = robot.model.createData()
        for q, w in zip(qs, ws):
            pin.framesForwardKinematics(robot.model, data,
                                        robot.to_pinocchio(self.joint_positions(q, w)))
            oMt = data.oMf[robot.tool_frame_id]
            for e in self.frame_errors:
                oMt = e(np.asarray(q, dtype=float), oMt)
            yield oMt

    def measure(self, qs, wrench_world=None) -> np.ndarray:
        """What the measurement reads at each command (its ``read`` form; world = tracker)."""
        qs, ws = _commands(qs, wrench_world, self.robot.dof)
        return self.applied.read_frames(self._frames(qs, ws), len(qs))

    def working_point(self, qs, wrench_world=None) -> np.ndarray:
        """World position of the working tool point (the first) at each command, (N, 3), m."""
        qs, ws = _commands(qs, wrench_world, self.robot.dof)
        p = self.robot.tool_points[0]
        return np.array([oMt.rotation @ p + oMt.translation for oMt in self._frames(qs, ws)])


def _commands(qs, wrench_world, dof):
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    if qs.shape[1] != dof:
        raise InvalidInput(f"configurations need {dof} joint values, got {qs.shape[1]}")
    ws = np.zeros((len(qs), 6)) if wrench_world is None else np.atleast_2d(
        np.asarray(wrench_world, dtype=float))
    if len(ws) == 1:
        ws = np.repeat(ws, len(qs), axis=0)
    if ws.shape != (len(qs), 6):
        raise InvalidInput(f"got {len(ws)} wrenches for {len(qs)} configurations")
    return qs, ws


def reference_model(model: IdentificationModel) -> IdentificationModel:
    """The complete (combined) model of ``model``'s robot and measurement: the parameter set a
    true robot's errors are drawn in; with ``model``'s gravity (the true arm sags under its weight
    when the model says so) and loads."""
    if model.kind == "combined":
        return model
    return CombinedModel(model.robot, model.measurement, model.seed, model.force,
                         model.gravity, model.loads)


def nominal_full_values(reference: IdentificationModel) -> np.ndarray:
    """The full values of the nominal robot: zeros, but compliances at the robot's nominal ones
    (zero: rigid, when the robot has none)."""
    full = np.zeros(len(reference.full_parameters))
    K = reference.robot.nominal_compliance
    for i, p in enumerate(reference.full_parameters):
        if p.kind == "compliance" and K is not None:
            full[i] = K[p.index]
    return full


def source_rng(seed: int, trial: int, source: ErrorSource) -> np.random.Generator:
    """The generator of one source in one trial (independent of the other sources)."""
    return np.random.default_rng([int(seed), int(trial), zlib.crc32(source.name.encode())])


def draw_truth(reference: IdentificationModel, sources, seed: int, trial: int = 0,
               stations: int = 1) -> TrueRobot:
    """One true robot: every source of ``sources`` drawn (seeded by ``seed`` and ``trial``).

    Args:
        reference: the complete model (:func:`reference_model`).
        sources: :class:`~robocal.simulation.source.ErrorSource` objects.
        seed, trial: integers >= 0 the draws derive from.
        stations: tracker stations (>= 1): the frames of stations 2..k are drawn too.
    """
    if isinstance(stations, bool) or not isinstance(stations, int) or stations < 1:
        raise InvalidInput(f"stations must be a whole number >= 1, got {stations!r}")
    draft = TruthDraft(reference, nominal_full_values(reference),
                       station_errors=np.zeros((stations - 1, 6)))
    for source in sources:
        source.draw(draft, source_rng(seed, trial, source))
    applied = reference.apply(full_values=draft.full_values)
    xi = np.array(draft.station_errors, dtype=float)
    xi.setflags(write=False)
    return TrueRobot(applied, tuple(draft.joint_errors), tuple(draft.joint_torques),
                     dict(draft.notes), tuple(draft.frame_errors), xi)


__all__ = ["TrueRobot", "draw_truth", "nominal_full_values", "reference_model", "source_rng"]
