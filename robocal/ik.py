"""Inverse kinematics of the working tool point, one target or a whole Cartesian path.

The target is a world position of the first tool point of the :class:`~robocal.robot.Robot` (the
working point, see :mod:`robocal.conventions`), optionally with the rotation of the tool frame in
the world. The solver is damped least squares (Levenberg-Marquardt damping
``lambda² = |e|² + damping²``: robust far from the target, Newton-fast near it) with joint limits
handled by projection: every step is clamped into ``robot.lower, robot.upper`` and the joints
resting on a limit and pushed outward are left out of the step (active set). Continuous joints
wrap into [-pi, pi) instead. Redundancy (more joints than target rows, e.g. a position target on
a 6-joint arm) is resolved by staying close to the seed: the null-space part of every step pulls
back towards it.

:func:`follow_path` solves a path node by node, each node seeded with the previous solution, so the
branch picked by the seed of node 0 is followed continuously; it reports every node it cannot
reach, that is singular or where the branch jumps, by raising
:class:`~robocal.errors.UnreachablePoses`, and the nodes solved to the progress bar
(:func:`robocal.progress.tick`, unit ``node``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .checks import check_count, check_matrix, check_positive, check_vector
from .errors import InvalidInput, UnreachablePoses
from .progress import tick
from .robot import Robot, _point_jacobians

_MAX_STEP = 0.5  # rad or m, largest joint change of one solver iteration
_SUBDIVISIONS = (4, 16, 64)  # intermediate targets tried between two nodes when tracking a branch
_MAX_ITERATIONS = 100  # solver iterations per target (solve_ik's default)
_DAMPING = 1e-6  # m, smallest damping (solve_ik's default)


@dataclass(frozen=True)
class IkResult:
    """Outcome of :func:`solve_ik`.

    Attributes:
        q: the configuration found (rad or m, ``Robot.joint_names`` order), inside the joint limits;
            the last iterate when ``success`` is False.
        success: True when both errors are within the tolerances.
        position_error: distance of the working point from the target at ``q``, m.
        rotation_error: angle between the tool orientation at ``q`` and the target, rad (0 when no
            orientation was asked for).
        iterations: solver iterations used.
        sigma_min: smallest singular value of the 3×n position Jacobian of the working point at
            ``q``, m/rad (0 at a singularity).
        status: ``"converged"`` or a sentence saying why not.
    """

    q: np.ndarray
    success: bool
    position_error: float
    rotation_error: float
    iterations: int
    sigma_min: float
    status: str


@dataclass(frozen=True)
class PathIk:
    """Outcome of :func:`follow_path` (every node reached).

    Attributes:
        q: configurations, shape (s, n), rad or m.
        sigma_min: smallest singular value of the position Jacobian at each node, (s,), m/rad.
        joint_step: largest joint change from the previous node, (s,), rad or m (0 for node 0).
    """

    q: np.ndarray
    sigma_min: np.ndarray
    joint_step: np.ndarray


def _position_sigma_min(J: np.ndarray) -> float:
    return float(np.linalg.svd(J[:3], compute_uv=False)[-1])


def solve_ik(
    robot: Robot,
    position_world,
    rotation_world=None,
    q_seed=None,
    *,
    tol: float = 1e-9,
    tol_rotation: float = 1e-9,
    max_iterations: int = _MAX_ITERATIONS,
    damping: float = _DAMPING,
) -> IkResult:
    """Configuration placing the working tool point at ``position_world``.

    Args:
        robot: the arm.
        position_world: target of the first tool point, shape (3,), m, world frame.
        rotation_world: target rotation of the tool frame in the world (3×3), or None for a
            position-only target.
        q_seed: start of the iterations, (n,), rad or m; picks the solution branch and, for a
            redundant arm, the solution (the one near the seed). Default: the middle of the limits.
        tol: position tolerance, m.
        tol_rotation: orientation tolerance, rad.
        max_iterations: iteration budget.
        damping: smallest damping of the least-squares steps, m (keeps steps finite at
            singularities).

    Returns:
        An :class:`IkResult`; it is not an error when the target is unreachable (check
        ``success``).
    """
    target_p = check_vector(position_world, 3, "position_world (x, y, z of the tool point, m)")
    target_R = None if rotation_world is None else _check_rotation(rotation_world, "rotation_world")
    q_ref = 0.5 * (robot.lower + robot.upper) if q_seed is None else robot.check_q(q_seed, "q_seed")
    check_positive(tol, "tol")
    check_positive(tol_rotation, "tol_rotation")
    check_count(max_iterations, "max_iterations")
    return _solve(_Kinematics(robot), target_p, target_R, q_ref, tol, tol_rotation,
                  max_iterations, damping)


class _Kinematics:
    """The working point's position and world-aligned Jacobian (6 x n) and the tool's rotation
    at q (m, rad), as :meth:`Robot.point_jacobians` and :meth:`Robot.transform_tool_to_world`
    compute them, bit for bit, with one Pinocchio data reused and no per-call checks: a
    solver's inputs are checked once, and the per-call checks, data and frame look-up were
    most of a path node's cost."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self.model, self.data = robot.model, robot.model.createData()
        self.frame = robot.tool_frame_id
        self.point = robot.tool_points[:1]
        self.continuous = np.array([k == "continuous" for k in robot.joint_kinds])
        self.plain = (not self.continuous.any() and robot.model.nq == robot.dof
                      and [int(i) for i in robot.model.idx_qs[1:]] == list(range(robot.dof)))
        self._rotation = (None, None)  # the last target rotation and its orthonormal form
        self._at = (None, None)  # the last configuration (bytes) and its kinematics

    def orthonormal(self, R: np.ndarray) -> np.ndarray:
        """:func:`_orthonormal` of R, computed once for a path's repeated target rotations."""
        if self._rotation[0] is None or not np.array_equal(R, self._rotation[0]):
            self._rotation = (R.copy(), _orthonormal(R))
        return self._rotation[1]

    def at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Working point (3,), Jacobian (6, n) and tool rotation (3, 3) at q (rad or m), read
        only; the last configuration's are kept (a node starts where the previous one ended)."""
        key = q.tobytes()
        if key != self._at[0]:
            q_pin = np.array(q, dtype=float) if self.plain else self.robot.to_pinocchio(q)
            positions, jacobians = _point_jacobians(self.model, self.data, self.frame, q_pin,
                                                    self.point)
            out = (positions[0], jacobians[0], self.data.oMf[self.frame].rotation.copy())
            for a in out:
                a.setflags(write=False)
            self._at = (key, out)
        return self._at[1]


def _solve(kin: _Kinematics, target_p, target_R, q_ref, tol, tol_rotation, max_iterations,
           damping) -> IkResult:
    """:func:`solve_ik` of checked inputs (target_R already a rotation matrix, or None)."""
    robot, continuous = kin.robot, kin.continuous
    q = _project(q_ref, robot, continuous)
    rows = 3 if target_R is None else 6
    it = 0
    while True:
        position, J, rotation = kin.at(q)
        e = np.empty(rows)
        e[:3] = target_p - position
        if target_R is not None:
            e[3:] = pin.log3(target_R @ rotation.T)
        p_err = float(np.linalg.norm(e[:3]))
        r_err = float(np.linalg.norm(e[3:])) if target_R is not None else 0.0
        done = p_err <= tol and r_err <= tol_rotation
        if it >= max_iterations or (done and rows >= robot.dof):
            break
        dq = _step(J[:rows], e, q, q_ref, robot, continuous, damping)
        q_new = _project(q + dq, robot, continuous)
        moved = float(np.max(np.abs(_joint_difference(q_new, q, continuous))))
        q = q_new
        it += 1
        if moved <= 1e-10 and (done or moved <= 1e-14):
            break  # at the target and as close to the seed as it gets, or stuck short of it
    q.setflags(write=False)
    sigma = _position_sigma_min(kin.at(q)[1])  # kept from the loop when it stopped at q
    if done:
        status = "converged"
    else:
        why = [f"position error {p_err:.3g} m"]
        if target_R is not None:
            why.append(f"orientation error {r_err:.3g} rad")
        status = (f"not reached: {', '.join(why)} after {it} iterations; the target may be out of "
                  "reach or outside the joint limits, or the seed too far from it")
    return IkResult(q, done, p_err, r_err, it, sigma, status)


def _step(J, e, q, q_ref, robot, continuous, damping) -> np.ndarray:
    """One damped least-squares step with the joints on a limit and pushed outward held still."""
    n = robot.dof
    free = np.ones(n, dtype=bool)
    lam2 = float(e @ e) + damping**2
    limit_tol = 1e-12
    for _ in range(n + 1):
        A = J[:, free]
        dq = np.zeros(n)
        dq[free] = np.linalg.solve(A.T @ A + lam2 * np.eye(A.shape[1]), A.T @ e)
        if A.shape[0] < A.shape[1]:  # redundant: pull towards the seed in the task's null space
            null = np.eye(A.shape[1]) - np.linalg.pinv(A, rcond=1e-10) @ A
            dq[free] += null @ _joint_difference(q_ref, q, continuous)[free]
        largest = float(np.max(np.abs(dq)))
        if largest > _MAX_STEP:
            dq *= _MAX_STEP / largest
        at_lower = (q <= robot.lower + limit_tol) & (dq < 0)
        at_upper = (q >= robot.upper - limit_tol) & (dq > 0)
        blocked = ~continuous & free & (at_lower | at_upper)
        if not blocked.any():
            return dq
        free &= ~blocked
        if not free.any():
            return np.zeros(n)
    return dq


def _project(q, robot, continuous) -> np.ndarray:
    out = np.clip(q, robot.lower, robot.upper)
    out[continuous] = (q[continuous] + math.pi) % (2 * math.pi) - math.pi
    return out


def _joint_difference(a, b, continuous) -> np.ndarray:
    """a - b, continuous joints taking the short way round."""
    d = np.asarray(a, dtype=float) - b
    d[continuous] = (d[continuous] + math.pi) % (2 * math.pi) - math.pi
    return d


def _check_rotation(value, what: str) -> np.ndarray:
    """A rotation matrix, re-orthonormalised (inputs rounded to ~1e-6 are accepted)."""
    R = check_matrix(value, 3, f"{what} (3×3 rotation matrix)", rows=3)
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise InvalidInput(
            f"{what} must be a rotation matrix (orthonormal, det +1), got {R.tolist()}"
        )
    return _orthonormal(R)


def _orthonormal(R: np.ndarray) -> np.ndarray:
    """The rotation nearest to R (U Vt of its SVD)."""
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


# ---------------------------------------------------------------------------------------------
def follow_path(
    robot: Robot,
    positions_world,
    rotations_world=None,
    q_seed=None,
    *,
    max_joint_step: float = 0.25,
    min_singular_value: float = 1e-3,
    tol: float = 1e-9,
    tol_rotation: float = 1e-9,
) -> PathIk:
    """Solve the IK of every node of a path, following one branch.

    Node 0 is seeded with ``q_seed`` (which picks the branch), node i with the solution of node
    i - 1. When the joints move by more than ``max_joint_step`` between two nodes, the motion is
    re-tracked through 4, 16 then 64 intermediate targets (straight line in position, geodesic in
    orientation); a node where some intermediate step still exceeds ``max_joint_step`` is a
    *branch jump*.

    Args:
        robot: the arm.
        positions_world: targets of the working point, shape (s, 3), m, world frame.
        rotations_world: target rotations of the tool frame, (s, 3, 3), or None (position only).
        q_seed: configuration picking the branch, (n,); default the middle of the joint limits.
        max_joint_step: largest joint change of continuous tracking, rad or m.
        min_singular_value: a node whose position Jacobian has a smaller singular value is
            singular, m/rad.
        tol, tol_rotation: IK tolerances, m and rad.

    Raises:
        UnreachablePoses: listing every node (index, position) that is not reached, singular or
            where the branch jumps, with the reason.
    """
    P = check_matrix(positions_world, 3, "positions_world (one [x, y, z] per node, m)")
    if P.shape[0] == 0:
        raise InvalidInput("positions_world must hold at least one node")
    Rs = None
    if rotations_world is not None:
        Rs = np.array(rotations_world, dtype=float)
        if Rs.shape != (P.shape[0], 3, 3):
            raise InvalidInput(
                f"rotations_world must have shape ({P.shape[0]}, 3, 3), one rotation per node, "
                f"got shape {Rs.shape}"
            )
        checked = np.empty_like(Rs)
        for i, R in enumerate(Rs):  # a node with its predecessor's rotation reuses its check
            repeat = i > 0 and np.array_equal(R, Rs[i - 1])
            checked[i] = checked[i - 1] if repeat else _check_rotation(R, f"rotations_world[{i}]")
        Rs = checked
    check_positive(max_joint_step, "max_joint_step")
    check_positive(min_singular_value, "min_singular_value", allow_zero=True)
    if q_seed is None:
        q_prev = 0.5 * (robot.lower + robot.upper)
    else:
        q_prev = robot.check_q(q_seed, "q_seed")
    x_prev = (robot.tool_point_positions(q_prev)[0], robot.transform_tool_to_world(q_prev).rotation)
    kin = _Kinematics(robot)
    continuous = kin.continuous
    opts = dict(tol=tol, tol_rotation=tol_rotation)
    qs = np.empty((P.shape[0], robot.dof))
    sigma = np.empty(P.shape[0])
    steps = np.zeros(P.shape[0])
    failures = []
    for i, p in enumerate(P):
        tick("node", i, len(P))  # nodes solved so far (the progress bar's, robocal.progress)
        R = None if Rs is None else Rs[i]
        res, why = _track(kin, q_prev, x_prev, (p, R), max_joint_step, opts, i == 0)
        qs[i], sigma[i] = res.q, res.sigma_min
        if why is None and res.sigma_min < min_singular_value:
            why = (f"singular: smallest singular value of the position Jacobian "
                   f"{res.sigma_min:.3g} m/rad < {min_singular_value:.3g}; move the path away "
                   "from this singular configuration")
        if why is not None:
            failures.append((i, np.round(p, 6).tolist(), why))
        if not res.success:
            continue  # the next node is tracked from the last node reached
        if i > 0:
            steps[i] = float(np.max(np.abs(_joint_difference(res.q, q_prev, continuous))))
        q_prev = res.q
        x_prev = (p, R)
    tick("node", len(P), len(P))
    if failures:
        raise UnreachablePoses(failures)
    for arr in (qs, sigma, steps):
        arr.setflags(write=False)
    return PathIk(qs, sigma, steps)


def _track(kin, q_prev, x_prev, x_next, max_joint_step, opts, first):
    """IK of x_next from q_prev, re-tracked through intermediate targets if the joints jump.

    Returns the result and None, or the result and the reason the node fails.
    """
    continuous = kin.continuous

    def solve(p, R, q_seed):  # solve_ik of checked inputs (R re-orthonormalised as it does)
        return _solve(kin, p, None if R is None else kin.orthonormal(R), q_seed, opts["tol"],
                      opts["tol_rotation"], _MAX_ITERATIONS, _DAMPING)

    p1, R1 = x_next
    res = solve(p1, R1, q_prev)
    jump = float(np.max(np.abs(_joint_difference(res.q, q_prev, continuous))))
    if res.success and (first or jump <= max_joint_step):
        return res, None
    p0, R0 = x_prev
    reached, worst_reached = None, math.inf
    for m in _SUBDIVISIONS:
        q, sub, worst = q_prev, None, 0.0
        for t in np.linspace(0.0, 1.0, m + 1)[1:]:
            Rt = None if R1 is None else R0 @ pin.exp3(t * pin.log3(R0.T @ R1))
            sub = solve((1 - t) * p0 + t * p1, Rt, q)
            if not sub.success:
                break
            worst = max(worst, float(np.max(np.abs(_joint_difference(sub.q, q, continuous)))))
            q = sub.q
        if sub is None or not sub.success:
            continue
        if first or worst <= max_joint_step:
            return sub, None
        if worst < worst_reached:
            reached, worst_reached = sub, worst
    if res.success:
        reached, worst_reached = res, min(worst_reached, jump)
    if reached is None:
        return res, res.status
    if first:  # reached directly: the seed's branch is whatever the solver found from it
        return reached, None
    return reached, (
        f"branch jump: the joints move by {worst_reached:.3g} (rad or m) between neighbouring "
        f"targets, more than max_joint_step = {max_joint_step:.3g}; sample the path more finely "
        "here, move the path away from the singularity it crosses, or choose another ik_seed"
    )
