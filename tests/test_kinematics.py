"""robocal.models.kinematics.chain_kinematics against Pinocchio itself (every registered robot and
every chain joint type), finite differences, and batch invariance."""

import numpy as np
import pinocchio as pin
import pytest

import robocal
from robocal.models.kinematics import chain_kinematics
from robocal.registry import available_robots

# every chain joint type Pinocchio builds from a URDF: PrismaticUnaligned, RUBX, RUBY,
# RevoluteUnboundedUnaligned, PY, PZ, RevoluteUnaligned, RX (the registered robots add RY, RZ,
# RUBZ, PX)
EXOTIC = """<robot name="exotic">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="l5"/><link name="l6"/><link name="l7"/><link name="l8"/><link name="tip"/>
  <joint name="j1" type="prismatic"><parent link="base"/><child link="l1"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.1 0.2 0.3"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-1" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0.1 0.4" rpy="0.5 -0.2 0.1"/><axis xyz="1 0 0"/></joint>
  <joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0.1" rpy="-0.3 0.2 1.1"/><axis xyz="0 1 0"/></joint>
  <joint name="j4" type="continuous"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.2 0.1 0" rpy="0.7 0.4 -0.9"/><axis xyz="0.48 0.6 0.64"/></joint>
  <joint name="j5" type="prismatic"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.2" rpy="0.2 0.3 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="j6" type="prismatic"><parent link="l5"/><child link="l6"/>
    <origin xyz="0.1 0 0.2" rpy="-0.2 0.3 -0.4"/><axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="j7" type="revolute"><parent link="l6"/><child link="l7"/>
    <origin xyz="0.1 0.3 0.2" rpy="1.2 0.3 -0.4"/><axis xyz="0 0.6 -0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j8" type="revolute"><parent link="l7"/><child link="l8"/>
    <origin xyz="0.1 0 0.25" rpy="0.2 -1.3 0.4"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="fix" type="fixed"><parent link="l8"/><child link="tip"/>
    <origin xyz="0.05 0.02 0.15" rpy="0.3 0.2 0.1"/></joint>
</robot>"""

POINTS = [[0.0, 0.0, 0.0], [0.05, -0.03, 0.12], [-0.2, 0.1, 0.3]]


def _robots():
    for name in available_robots():
        yield name, robocal.load_robot(name, tool_points=POINTS)
    yield "exotic", robocal.load_robot(urdf_string=EXOTIC, tool_points=POINTS)


ROBOTS = dict(_robots())


def test_exotic_chain_has_every_joint_type():
    model = ROBOTS["exotic"].model
    assert [model.joints[j].shortname() for j in range(1, model.njoints)] == [
        "JointModelPrismaticUnaligned", "JointModelRUBX", "JointModelRUBY",
        "JointModelRevoluteUnboundedUnaligned", "JointModelPY", "JointModelPZ",
        "JointModelRevoluteUnaligned", "JointModelRX"]


def _pinocchio(robot, q):
    """Tool point positions, their world-aligned Jacobians, the joints' placement frames and the
    tool rotation, straight from Pinocchio."""
    model, data, fid = robot.model, robot.model.createData(), robot.tool_frame_id
    J = pin.computeFrameJacobian(model, data, robot.to_pinocchio(q), fid, pin.LOCAL_WORLD_ALIGNED)
    pin.updateFramePlacements(model, data)
    oMt = data.oMf[fid]
    pos = robot.tool_points @ oMt.rotation.T + oMt.translation
    jac = np.empty((len(pos), 6, robot.dof))
    for k, p in enumerate(pos):
        lever = p - oMt.translation  # v_point = v_frame + w x lever
        jac[k, :3] = J[:3] + np.cross(J[3:].T, lever).T
        jac[k, 3:] = J[3:]
    frames = [data.oMi[model.parents[j]] * model.jointPlacements[j] for j in range(1, model.njoints)]
    return (pos, jac, np.array([f.translation for f in frames]),
            np.array([f.rotation for f in frames]), oMt.rotation)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_chain_kinematics_matches_pinocchio(name):
    robot = ROBOTS[name]
    qs = robot.random_configurations(40, np.random.default_rng(7))
    qs[:5] *= 2.5  # beyond the limits too: the kinematics do not depend on them
    kin = chain_kinematics(robot, qs)
    for a, q in enumerate(qs):
        pos, jac, o_joint, R_joint, R_tool = _pinocchio(robot, q)
        np.testing.assert_allclose(kin.point_position_world[a], pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.point_jacobian_world[a], jac, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.joint_origin_world[a], o_joint, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.joint_rotation_world[a], R_joint, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.tool_rotation_world[a], R_tool, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["ur10", "kuka_kr270_r2700_track", "kinova", "exotic"])
def test_chain_kinematics_repeats_pinocchios_arithmetic(name):
    """The module's claim: Pinocchio's own numbers, bit for bit (so plans computed before the
    vectorised chain keep their bytes). A Pinocchio built with fused multiply-adds would break
    this, not the kinematics: test_chain_kinematics_matches_pinocchio still holds."""
    robot = ROBOTS[name]
    model, data, fid = robot.model, robot.model.createData(), robot.tool_frame_id
    qs = robot.random_configurations(300, np.random.default_rng(11))
    kin = chain_kinematics(robot, qs)
    for a, q in enumerate(qs):
        pin.computeJointJacobians(model, data, robot.to_pinocchio(q))
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        oMt = data.oMf[fid]
        for j in range(1, model.njoints):
            oMp = data.oMi[model.parents[j]] * model.jointPlacements[j]
            assert kin.joint_origin_world[a, j - 1].tobytes() == oMp.translation.tobytes()
            assert kin.joint_rotation_world[a, j - 1].tobytes() == np.ascontiguousarray(
                oMp.rotation).tobytes()
        assert kin.tool_rotation_world[a].tobytes() == np.ascontiguousarray(oMt.rotation).tobytes()
        assert kin.point_jacobian_world[a, 0, 3:].tobytes() == np.ascontiguousarray(J[3:]).tobytes()
        pos = robot.tool_points @ oMt.rotation.T + oMt.translation
        assert kin.point_position_world[a].tobytes() == pos.tobytes()


def _tool_pose(robot, q):
    kin = chain_kinematics(robot, q[None])
    return kin.point_position_world[0], kin.tool_rotation_world[0]


@pytest.mark.parametrize("name", ["ur10", "kuka_kr270_r2700_track", "kinova", "exotic"])
def test_jacobians_match_finite_differences(name):
    robot = ROBOTS[name]
    h = 1e-6
    for q in robot.random_configurations(3, np.random.default_rng(2)):
        jac = chain_kinematics(robot, q[None]).point_jacobian_world[0]
        for k in range(robot.dof):
            dq = np.zeros(robot.dof)
            dq[k] = h
            (p1, R1), (p2, R2) = _tool_pose(robot, q + dq), _tool_pose(robot, q - dq)
            np.testing.assert_allclose(jac[:, :3, k], (p1 - p2) / (2 * h), rtol=0, atol=1e-8)
            w = pin.log3(R1 @ R2.T) / (2 * h)  # world-aligned angular velocity
            np.testing.assert_allclose(jac[:, 3:, k], np.broadcast_to(w, (len(p1), 3)), atol=1e-8)


def test_joint_frames_are_the_placements_at_zero_motion():
    """A joint's placement frame is its frame at zero joint motion: at q_j = 0 the joint frame
    and the placement frame coincide (revolute and prismatic joints alike)."""
    robot = ROBOTS["exotic"]
    q = robot.random_configurations(1, np.random.default_rng(4))[0]
    kin = chain_kinematics(robot, q[None])
    for j in range(robot.dof):
        q0 = q.copy()
        q0[j] = 0.0
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, robot.to_pinocchio(q0))
        frame = data.oMi[j + 1]
        kin0 = chain_kinematics(robot, q0[None])
        np.testing.assert_allclose(kin0.joint_origin_world[0, j], frame.translation, atol=1e-12)
        np.testing.assert_allclose(kin0.joint_rotation_world[0, j], frame.rotation, atol=1e-12)
        # and the placement frame does not depend on the joint's own value
        np.testing.assert_allclose(kin0.joint_origin_world[0, j], kin.joint_origin_world[0, j],
                                   atol=1e-12)


@pytest.mark.parametrize("name", ["panda", "exotic"])
def test_batch_is_each_configuration_by_itself(name):
    """Every row of a batch is the number that configuration gives alone, bit for bit (the
    refinement evaluates a design and its shifted copies in one batch)."""
    robot = ROBOTS[name]
    qs = robot.random_configurations(25, np.random.default_rng(9))
    kin = chain_kinematics(robot, qs)
    for a in (0, 7, 24):
        one = chain_kinematics(robot, qs[a : a + 1])
        for field in ("point_position_world", "point_jacobian_world", "joint_origin_world",
                      "joint_rotation_world", "tool_rotation_world"):
            assert getattr(one, field)[0].tobytes() == getattr(kin, field)[a].tobytes(), field


def test_arrays_are_read_only():
    robot = ROBOTS["ur10"]
    kin = chain_kinematics(robot, robot.random_configurations(4, np.random.default_rng(0)))
    for field in ("q", "point_position_world", "point_jacobian_world", "joint_origin_world",
                  "joint_rotation_world", "tool_rotation_world"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(kin, field)[0] = 1.0
