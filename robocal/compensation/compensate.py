"""Compensation of a machining path: joint commands that put the calibrated robot on the targets.

For every node of the path (a target position of the working point, m, world = the robot's base
frame; a target orientation of the tool frame; the machining wrench there, N and N·m, world axes at
the working point) :func:`compensate` solves for the joint command ``q`` such that the *calibrated*
robot (identified placements, tool points and compliances), deflected under the node's wrench,
``q + dq`` with ``dq = K J(q + dq)^T W`` (fixed-point iteration; ``- K g(q + dq)`` too, the arm's
own weight, for a calibration whose model had ``gravity`` on: its compliances were identified with that
sag apart), has its working point on the target and its tool frame in the target orientation
(position only for arms with fewer than 6 joints). Gauss-Newton steps with the calibrated robot's
frame Jacobian at the deflected configuration, damped least squares (minimal change for redundant
arms), from the nominal solution, until the residual is below ``TOL`` m (and rad).

The command is what the controller receives: a joint command for its nominal model. To program
Cartesian targets instead, use ``corrected_position_world``: where the *nominal* model puts the
working point at that command (the target moved by the geometric and compliance correction).

Both geometric errors and deflection are compensated: ``geometric_correction`` is the part the
rigid calibrated robot needs, ``deflection`` the deflection under the wrench it anticipates (m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from ..robot import _point_jacobians

TOL = 1e-10
"""Residual (m, rad) at which the command is accepted."""

MAX_ITERATIONS = 50
DAMPING = 1e-9


class CompensationFailed(InvalidInput):
    """A node whose command did not converge (out of reach, singular, beyond the joint limits)."""


@dataclass(frozen=True, eq=False)
class CompensatedPath:
    """The compensated commands of a path (SI units; see the module docstring).

    Attributes:
        q_command: (s, n) joint commands, rad or m.
        q_nominal: (s, n) the nominal commands (nominal inverse kinematics, no compensation).
        target_position_world: (s, 3) m. target_rotation_world: (s, 3, 3).
        wrench_world: (s, 6) N, N·m.
        corrected_position_world: (s, 3) m: the nominal model's working point at the command.
        correction: (s,) m, |corrected - target|: how far the command moves the point.
        deflection: (s,) m: the calibrated robot's deflection under the wrench at the command
            (and under its weight with ``gravity``).
        residual: (s,) m: the calibrated robot's remaining distance to the target (solver).
        uncompensated_error: (s,) m: where the calibrated robot would be with the nominal command.
        predicted_rms_error, predicted_quantile_error: (s,) m, the calibration's predicted
            remaining error at the nodes (None when not known). quantile: its level.
    """

    q_command: np.ndarray
    q_nominal: np.ndarray
    target_position_world: np.ndarray
    target_rotation_world: np.ndarray
    wrench_world: np.ndarray
    corrected_position_world: np.ndarray
    correction: np.ndarray
    deflection: np.ndarray
    residual: np.ndarray
    uncompensated_error: np.ndarray
    predicted_rms_error: np.ndarray | None = None
    predicted_quantile_error: np.ndarray | None = None
    quantile: float = 0.95


def deflection(robot, q, wrench_world, weight=None) -> np.ndarray:
    """Joint deflection ``dq = K (J_load(q + dq)^T W - g(q + dq))`` of ``robot`` (its
    ``nominal_compliance``: for a calibrated robot the identified ones), rad or m; the weight's
    term ``g`` only with ``weight`` (:class:`~robocal.models.gravity.GravityTorques` of it)."""
    from ..models.applied import joint_deflection

    return joint_deflection(robot, q, wrench_world,
                            None if weight is None else weight.load_one,
                            what="the deflection under the wrench")


def _pose(robot, data, q):
    """(working point position, tool rotation, 6 x n Jacobian of [point; rotation], world)."""
    positions, J = _point_jacobians(robot.model, data, robot.tool_frame_id, robot.to_pinocchio(q),
                                    robot.tool_points[:1])
    return positions[0], data.oMf[robot.tool_frame_id].rotation.copy(), J[0]


def _node(robot, q0, p_target, R_target, w, orientation: bool, weight=None):
    data = robot.model.createData()
    q = np.array(q0, dtype=float)
    for _ in range(MAX_ITERATIONS):
        dq = deflection(robot, q, w, weight)
        p, R, J = _pose(robot, data, q + dq)
        err = np.concatenate([p_target - p, pin.log3(R_target @ R.T)]) if orientation \
            else p_target - p
        if np.max(np.abs(err)) < TOL:
            return q, float(np.linalg.norm(p_target - p)), dq
        A = J if orientation else J[:3]
        step = A.T @ np.linalg.solve(A @ A.T + DAMPING * np.eye(len(A)), err)
        q = q + step
    p = _pose(robot, data, q + deflection(robot, q, w, weight))[0]
    raise CompensationFailed(f"the compensated command did not converge (residual "
                             f"{np.linalg.norm(p_target - p) * 1e3:.3g} mm)")


def compensate(calibrated, nominal, q_nominal, wrench_world=None, target_position_world=None,
               target_rotation_world=None, predicted_covariance=None,
               quantile: float = 0.95, gravity: bool = False) -> CompensatedPath:
    """Compensated joint commands of a path (see the module docstring).

    Args:
        calibrated: the calibrated :class:`~robocal.Robot` (``load_robot("calibrated/")``).
        nominal: the nominal robot (the controller's model; the same joints).
        q_nominal: (s, n) the path's nominal commands (e.g. ``scenario.problem.test_q``).
        wrench_world: (s, 6) machining wrench per node (None: zeros).
        target_position_world: (s, 3) m (default: the nominal working point at ``q_nominal``).
        target_rotation_world: (s, 3, 3) (default: the nominal tool orientation there).
        predicted_covariance: (s, 3, 3) m^2, the calibration's predicted error covariance at the
            nodes (``report.json``'s ``predicted.covariance``), or None.
        quantile: level of ``predicted_quantile_error``.
        gravity: the calibration's model had ``gravity`` on: the calibrated robot also sags
            under its own weight (from its URDF's link inertias), and the commands anticipate it.

    Raises:
        InvalidInput: mismatched robots or shapes; CompensationFailed: a node does not converge
            (its index is named).
    """
    from ..quantile import error_norm_quantile

    if list(calibrated.joint_names) != list(nominal.joint_names):
        raise InvalidInput(f"the calibrated robot's joints {list(calibrated.joint_names)} are not "
                           f"the nominal robot's {list(nominal.joint_names)}")
    qn = np.atleast_2d(np.asarray(q_nominal, dtype=float))
    s = len(qn)
    w = np.zeros((s, 6)) if wrench_world is None else np.atleast_2d(np.asarray(wrench_world, float))
    if w.shape != (s, 6):
        raise InvalidInput(f"got {len(w)} wrenches for {s} nodes")
    data = nominal.model.createData()
    nominal_pose = [_pose(nominal, data, q)[:2] for q in qn]
    p_t = (np.array([p for p, _ in nominal_pose]) if target_position_world is None
           else np.atleast_2d(np.asarray(target_position_world, float)))
    R_t = (np.array([R for _, R in nominal_pose]) if target_rotation_world is None
           else np.asarray(target_rotation_world, float).reshape(s, 3, 3))
    orientation = calibrated.dof >= 6
    weight = None
    if gravity:
        from ..models.gravity import GravityTorques, check_inertias

        check_inertias(calibrated)
        weight = GravityTorques.of(calibrated)
    out_q, residual, defl, corrected, unc = [], [], [], [], []
    cdata = calibrated.model.createData()
    for k in range(s):
        try:
            q, res, dq = _node(calibrated, qn[k], p_t[k], R_t[k], w[k], orientation, weight)
        except (CompensationFailed, np.linalg.LinAlgError) as err:
            raise CompensationFailed(f"node {k} (target {np.round(p_t[k], 4).tolist()} m): {err}"
                                     ) from err
        calibrated.check_q(q, f"compensated command of node {k}", within_limits=True)
        out_q.append(q)
        residual.append(res)
        p_rigid = _pose(calibrated, cdata, q)[0]
        p_loaded = _pose(calibrated, cdata, q + dq)[0]
        defl.append(float(np.linalg.norm(p_loaded - p_rigid)))
        corrected.append(_pose(nominal, data, q)[0])
        unc.append(float(np.linalg.norm(
            _pose(calibrated, cdata, qn[k] + deflection(calibrated, qn[k], w[k], weight))[0]
            - p_t[k])))
    corrected = np.array(corrected)
    rms = q_err = None
    if predicted_covariance is not None:
        C = np.asarray(predicted_covariance, dtype=float)
        if C.shape != (s, 3, 3):
            raise InvalidInput(f"predicted_covariance must be ({s}, 3, 3) m^2, got {C.shape}")
        rms = np.sqrt(np.trace(C, axis1=1, axis2=2))
        q_err = np.atleast_1d(error_norm_quantile(C, quantile))
    return CompensatedPath(np.array(out_q), qn, p_t, R_t, w, corrected,
                           np.linalg.norm(corrected - p_t, axis=1), np.array(defl),
                           np.array(residual), np.array(unc), rms, q_err, float(quantile))


__all__ = ["CompensatedPath", "CompensationFailed", "compensate", "deflection"]
