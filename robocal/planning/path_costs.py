"""The test path's inverse kinematics, estimated before any node is solved: seconds and memory.

The IK of a path (:func:`robocal.ik.follow_path`) costs ``2.5e-4`` s per node when the target has at
least as many rows as the arm has joints (a position on the 2R arm, a position and orientation on a
6-axis arm), ``1e-4 n`` s per node for an arm of n joints with fewer rows (a position on a 6-axis
arm, a pose on the KR 270 on its track: the null-space pull runs more iterations), and holds about
``56 + 2 n`` numbers per node until the test poses are built. CPU time of follow_path on the shipped
examples' paths resampled to 200 and 20 000 nodes (a 2-core machine at a load of 3): 2R arm
0.19-0.21 ms, KR 270 and IRB 6700 with orientation 0.17-0.28 ms, position only 0.37-0.46 ms, KR 270
on its track 0.55-0.76 ms (0.6-1.5x the estimate's rates).

:func:`robocal.planning.budget.check_path_budget` refuses, before any node is solved, paths whose
estimate exceeds the planner's limits.
"""

from __future__ import annotations

IK_SECONDS_PER_NODE = 2.5e-4
"""The test path's IK, s per node, of a target with at least as many rows as joints."""
IK_SECONDS_PER_NODE_JOINT = 1e-4
"""The test path's IK, s per node and joint, of a target with fewer rows than joints."""


def path_ik_seconds(nodes: int, joints: int, rows: int) -> float:
    """Estimated seconds of the IK of a path of ``nodes`` nodes for an arm of ``joints`` joints
    and targets of ``rows`` rows (3: position, 6: position and orientation); module docstring."""
    per_node = (IK_SECONDS_PER_NODE if rows >= joints else IK_SECONDS_PER_NODE_JOINT * joints)
    return int(nodes) * per_node


def path_ik_bytes(nodes: int, joints: int) -> float:
    """Estimated memory of the IK of ``nodes`` path nodes and the test poses made of them, bytes:
    the nodes, their rotations and wrenches in part and world coordinates, the joint solutions,
    about 56 + 2 n numbers per node for n joints."""
    return 8.0 * int(nodes) * (56 + 2 * int(joints))


__all__ = ["IK_SECONDS_PER_NODE", "IK_SECONDS_PER_NODE_JOINT", "path_ik_bytes", "path_ik_seconds"]
