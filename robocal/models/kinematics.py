"""Batched kinematic quantities that every identification model is assembled from.

The robot's chain is evaluated for a whole batch of configurations at once, in numpy, one joint
after the other; the models then combine these arrays with any number of wrenches without
calling Pinocchio again.

Every number is the one Pinocchio computes (``computeJointJacobians``, ``updateFramePlacements``,
``getFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` and ``SE3`` products), bit for bit: each product
repeats the floating-point operations of Pinocchio's compiled Eigen code in the same order (a
3×3 product sums rows 0 and 1 as ``(a0 b0 + a1 b1) + a2 b2`` and row 2 as
``a0 b0 + (a1 b1 + a2 b2)``; no fused multiply-adds), and the joint transforms are Pinocchio's
(``TransformRevolute``, ``toRotationMatrix``, ``TransformPrismatic``). tests/test_kinematics.py
checks the arrays against Pinocchio for every shipped robot and every joint type.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..robot import Robot


@dataclass(frozen=True)
class ChainKinematics:
    """Kinematics of a batch of N configurations.

    Attributes:
        q: configurations, shape (N, n), rad or m.
        point_position_world: tool point positions, shape (N, k, 3), m.
        point_jacobian_world: world-aligned 6×n Jacobians of each tool point, shape (N, k, 6, n).
        joint_origin_world: origin of each chain joint's placement frame (the joint frame at zero
            joint motion, where the geometric errors act), shape (N, n, 3), m.
        joint_rotation_world: its rotation, shape (N, n, 3, 3).
        tool_rotation_world: rotation of the tool frame, shape (N, 3, 3).
    """

    q: np.ndarray
    point_position_world: np.ndarray
    point_jacobian_world: np.ndarray
    joint_origin_world: np.ndarray
    joint_rotation_world: np.ndarray
    tool_rotation_world: np.ndarray


_AXIS = {"X": 0, "Y": 1, "Z": 2}
_KINDS = {"JointModelRX": ("revolute", 0), "JointModelRY": ("revolute", 1),
          "JointModelRZ": ("revolute", 2), "JointModelRUBX": ("revolute", 0),
          "JointModelRUBY": ("revolute", 1), "JointModelRUBZ": ("revolute", 2),
          "JointModelRevoluteUnaligned": ("revolute", None),
          "JointModelRevoluteUnboundedUnaligned": ("revolute", None),
          "JointModelPX": ("prismatic", 0), "JointModelPY": ("prismatic", 1),
          "JointModelPZ": ("prismatic", 2), "JointModelPrismaticUnaligned": ("prismatic", None)}
"""Pinocchio's chain joints: kind and axis index (None: an unaligned axis). An unbounded
(continuous) joint is computed as a bounded one: the cos and sin Pinocchio reads from its
configuration are the numbers its sincos gives."""


@dataclass(frozen=True)
class _Chain:
    """The constant part of a chain: per joint its kind, axis and placement ``[R | t]``."""

    parents: tuple[int, ...]  # chain index of each joint's parent, -1 for the root
    prismatic: np.ndarray  # (n,) bool
    axis_index: tuple[int | None, ...]  # 0, 1, 2 for axis-aligned joints, None for unaligned
    axis: np.ndarray  # (n, 3) the axis in the joint frame (motion subspace)
    placement: np.ndarray  # (n, 3, 4, 1) jointPlacement
    tool_parent: int  # chain index of the tool frame's joint
    tool_placement: np.ndarray  # (3, 4, 1) the tool frame's placement in that joint's frame
    groups: tuple[tuple[bool, int | None, list[int]], ...]  # joints of one kind and axis


_CHAINS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _chain(robot: Robot) -> _Chain:
    """The robot's :class:`_Chain`, read from its model once (a Robot's model is not changed
    after loading: parameter values are applied to a copy, :mod:`robocal.models.applied`)."""
    chain = _CHAINS.get(robot)
    if chain is None:
        chain = _CHAINS[robot] = _read_chain(robot)
    return chain


def _read_chain(robot: Robot) -> _Chain:
    model = robot.model
    kinds, axis_index, axes, placements = [], [], [], []
    for j in range(1, model.njoints):
        short = model.joints[j].shortname()
        if short not in _KINDS:  # load_robot refuses other joints
            raise ValueError(f"chain_kinematics: joint type {short} is not supported")
        kind, a = _KINDS[short]
        S = np.array(model.joints[j].createData().S).reshape(6)  # [linear; angular]
        kinds.append(kind == "prismatic")
        axis_index.append(a)
        axes.append(S[:3] if kind == "prismatic" else S[3:])
        placements.append(_matrix(model.jointPlacements[j]))
    groups: dict = {}
    for j, key in enumerate(zip(kinds, axis_index)):
        groups.setdefault(key, []).append(j)
    frame = model.frames[robot.tool_frame_id]
    return _Chain(tuple(p - 1 for p in model.parents[1:]), np.array(kinds), tuple(axis_index),
                  np.array(axes), np.array(placements), frame.parentJoint - 1,
                  _matrix(frame.placement), tuple((*key, idx) for key, idx in groups.items()))


def _matrix(M: pin.SE3) -> np.ndarray:
    return np.concatenate([M.rotation, M.translation[:, None]], axis=1)[..., None]


def chain_kinematics(robot: Robot, qs: np.ndarray) -> ChainKinematics:
    """Evaluate the chain at every configuration of ``qs`` (shape (N, n))."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    chain = _chain(robot)
    N, n = len(qs), robot.dof
    # transforms [R | t] as (..., 3, 4, N) arrays: the batch last, each operation on N numbers
    liMi = _joint_transforms(chain, qs.T)  # jointPlacement * M(q), (n, 3, 4, N)
    oMi = np.empty((n, 3, 4, N))  # each joint's frame: data.oMi
    for j, parent in enumerate(chain.parents):
        oMi[j] = liMi[j] if parent < 0 else _compose(oMi[parent], liMi[j])
    # each joint's placement frame, data.oMi[parent] * jointPlacement (the root's parent: identity)
    with_root = np.concatenate([oMi, np.broadcast_to(np.eye(3, 4)[..., None], (1, 3, 4, N))])
    oMp = _compose(with_root[list(chain.parents)], chain.placement)
    oMt = _compose(oMi[chain.tool_parent], chain.tool_placement)  # data.oMf of the tool frame
    t_tool = oMt[:, 3]
    # world-frame Jacobian columns (oMi.act(S)), then shifted to the tool frame's origin
    direction = np.empty((n, 3, N))  # each joint's axis in the world
    for j, a in enumerate(chain.axis_index):
        direction[j] = oMi[j, :, a] if a is not None else _matvec(oMi[j, :, :3], chain.axis[j])
    prismatic = chain.prismatic[:, None, None]
    J_ang = np.where(prismatic, 0.0, direction)  # (n, 3, N)
    J_lin = np.where(prismatic, direction, _cross(oMi[:, :, 3], direction))
    J_lin -= _cross(t_tool, J_ang)
    J_lin, J_ang = J_lin.transpose(2, 1, 0), np.ascontiguousarray(J_ang.transpose(2, 1, 0))
    R_tool = np.ascontiguousarray(oMt[:, :3].transpose(2, 0, 1))
    t_tool = t_tool.T
    # the tool points as robot._point_jacobians computes them (numpy's matmul, slice by slice)
    points = robot.tool_points
    pos = np.matmul(points, np.ascontiguousarray(R_tool.transpose(0, 2, 1))) + t_tool[:, None, :]
    r_cross = skew(pos - t_tool[:, None, :])
    jac = np.empty((N, len(points), 6, n))
    jac[:, :, :3] = J_lin[:, None] - np.matmul(r_cross, J_ang[:, None])
    jac[:, :, 3:] = J_ang[:, None]
    o_joint = np.ascontiguousarray(oMp[:, :, 3].transpose(2, 0, 1))
    R_joint = np.ascontiguousarray(oMp[:, :, :3].transpose(3, 0, 1, 2))
    for arr in (pos, jac, o_joint, R_joint, R_tool):
        arr.setflags(write=False)
    qs = qs.copy()
    qs.setflags(write=False)
    return ChainKinematics(qs, pos, jac, o_joint, R_joint, R_tool)


def _joint_transforms(chain: _Chain, q: np.ndarray) -> np.ndarray:
    """``jointPlacement * M(q)`` of every chain joint as Pinocchio forms it, shape (n, 3, 4, N),
    for the joint values q (n, N): joints of one kind and axis in one pass."""
    n, N = q.shape
    c, s = np.cos(q), np.sin(q)  # Pinocchio: sincos
    out = np.empty((n, 3, 4, N))
    for prismatic, a, idx in chain.groups:
        jMp = chain.placement[idx]  # (k, 3, 4, 1)
        if a is None:  # M = [R(axis, q) | 0] or [I | axis q], multiplied as SE3
            axis = chain.axis[idx]
            M = np.zeros((len(idx), 3, 4, N))
            if prismatic:
                M[:, :, :3] = np.eye(3)[..., None]
                M[:, :, 3] = axis[..., None] * q[idx, None]
            else:
                M[:, :, :3] = _axis_rotation(axis, c[idx], s[idx])
            out[idx] = _compose(jMp, M)
        elif prismatic:  # TransformPrismatic::se3Action
            block = np.repeat(jMp, N, axis=-1)
            block[:, :, 3] += jMp[:, :, a] * q[idx, None]
            out[idx] = block
        else:  # TransformRevolute::se3Action: column b <- c b + s e, then e = a x b
            b, e = (a + 1) % 3, (a + 2) % 3
            block = np.empty((len(idx), 3, 4, N))
            block[:, :, a], block[:, :, 3] = jMp[:, :, a], jMp[:, :, 3]
            block[:, :, b] = c[idx, None] * jMp[:, :, b] + s[idx, None] * jMp[:, :, e]
            block[:, :, e] = _cross(block[:, :, a], block[:, :, b])
            out[idx] = block
    return out


def _axis_rotation(axis: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Pinocchio's toRotationMatrix(axis, cos, sin) for k axes (k, 3) and their angles' cos and
    sin (k, N), shape (k, 3, 3, N)."""
    axis = axis[..., None]
    sin_axis = s[:, None] * axis
    cos1_axis = (1.0 - c)[:, None] * axis
    R = np.empty(sin_axis.shape[:2] + (3,) + sin_axis.shape[2:])
    tmp = cos1_axis[:, 0] * axis[:, 1]
    R[:, 0, 1], R[:, 1, 0] = tmp - sin_axis[:, 2], tmp + sin_axis[:, 2]
    tmp = cos1_axis[:, 0] * axis[:, 2]
    R[:, 0, 2], R[:, 2, 0] = tmp + sin_axis[:, 1], tmp - sin_axis[:, 1]
    tmp = cos1_axis[:, 1] * axis[:, 2]
    R[:, 1, 2], R[:, 2, 1] = tmp - sin_axis[:, 0], tmp + sin_axis[:, 0]
    for i in range(3):
        R[:, i, i] = cos1_axis[:, i] * axis[:, i] + c
    return R


def _compose(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The SE3 products A * B of transforms [R | t] (..., 3, 4, N) with the floating-point
    operations of Pinocchio's ``R1 R2, t1 + R1 t2`` (Eigen: rows 0 and 1 of a 3×3 product summed
    as ``(a0 b0 + a1 b1) + a2 b2``, row 2 as ``a0 b0 + (a1 b1 + a2 b2)``)."""
    P = A[..., :, :3, None, :] * B[..., None, :, :, :]  # P[..., i, k, j, :] = A_ik B_kj
    out = P[..., 0, :, :] + P[..., 1, :, :]
    out += P[..., 2, :, :]
    out[..., 2, :, :] = P[..., 2, 0, :, :] + (P[..., 2, 1, :, :] + P[..., 2, 2, :, :])
    out[..., 3, :] += A[..., 3, :]
    return out


def _matvec(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A v for rotations A (3, 3, N) and a vector v (3,), in Eigen's order (see _compose)."""
    P = A * v[:, None]
    out = P[:, 0] + P[:, 1]
    out += P[:, 2]
    out[2] = P[2, 0] + (P[2, 1] + P[2, 2])
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched cross products a x b of vectors (..., 3, N), each component ``a_j b_k - a_k b_j``
    (Eigen's)."""
    return a[..., _NEXT, :] * b[..., _LAST, :] - a[..., _LAST, :] * b[..., _NEXT, :]


_NEXT, _LAST = np.array([1, 2, 0]), np.array([2, 0, 1])


def skew(v: np.ndarray) -> np.ndarray:
    """Batched skew-symmetric matrices: skew(v) @ x == cross(v, x); v has shape (..., 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


__all__ = ["ChainKinematics", "chain_kinematics", "pin", "skew"]
