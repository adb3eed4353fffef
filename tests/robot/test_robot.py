"""Tests of hybridplan.robot against kinematics computed independently with plain numpy."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_configurations

from hybridplan.errors import InvalidInput
from hybridplan.robot import LinkBox, Robot, puma560, puma560_link_boxes

# PUMA560 standard DH table (Corke), written out again here so the test does not share it.
D = [0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0]
A = [0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0]
ALPHA = [math.pi / 2, 0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, 0.0]
LIMITS_DEG = [(-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266)]


def dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Textbook standard DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha), closed form."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def rz(theta: float) -> np.ndarray:
    return dh(theta, 0.0, 0.0, 0.0)


def reference_frames(q: np.ndarray) -> np.ndarray:
    """Joint frame i = DH frame i-1 rotated by q_i about its z (the joint axis); tool = frame 6."""
    frames, T = [], np.eye(4)
    for i in range(6):
        frames.append(T @ rz(q[i]))
        T = T @ dh(q[i], D[i], A[i], ALPHA[i])
    frames.append(T)
    return np.stack(frames)


@pytest.fixture(scope="module")
def robot() -> Robot:
    return puma560()


def test_puma_basic_properties(robot):
    assert robot.dof == 6
    assert robot.name == "puma560"
    assert robot.joint_names == tuple(f"joint{i}" for i in range(1, 7))
    assert "universe" not in robot.joint_names
    np.testing.assert_allclose(
        robot.position_limits, np.array(LIMITS_DEG) * math.pi / 180, rtol=0, atol=1e-15
    )
    assert robot.position_limits.shape == (6, 2)
    for i in range(1, 7):
        assert robot.model.existFrame(f"link{i}", pin.FrameType.BODY)


def test_fk_matches_independent_dh_product(robot):
    rng = np.random.default_rng(20240611)
    for q in random_configurations(robot, rng, 200):
        np.testing.assert_allclose(robot.forward_kinematics(q), reference_frames(q), atol=1e-12)


def test_fk_batch_matches_dh_product(robot):
    Q = random_configurations(robot, np.random.default_rng(7), 50)
    out = robot.forward_kinematics_batch(Q)
    assert out.shape == (50, 7, 4, 4)
    expected = np.stack([reference_frames(q) for q in Q])
    np.testing.assert_allclose(out, expected, atol=1e-12)
    assert robot.forward_kinematics_batch(np.empty((0, 6))).shape == (0, 7, 4, 4)


def test_zero_configuration_tool_position(robot):
    # Worked by hand from the DH table at q = 0 (theta_i = 0: each link is Tz(d) Tx(a) Rx(alpha)):
    #   frame 1: origin 0, Rx(+90deg) => x1 = x0, y1 = z0, z1 = -y0.
    #   frame 2: origin + a2 x1 = (0.4318, 0, 0); orientation unchanged (alpha2 = 0).
    #   frame 3: origin + d3 z2 + a3 x2 with z2 = -y0: (0.4318 + 0.0203, -0.15005, 0);
    #            orientation Rx(90) Rx(-90) = I, so frame 3 is aligned with the base.
    #   frame 4: origin + d4 z3 = (0.4521, -0.15005, 0.4318); frames 5, 6 only rotate
    #            (Rx(90) Rx(-90) = I again), so the tool frame is the base orientation.
    # So y = -d3, not +d3 as in the brief: the shoulder offset d3 lies along z1 = -y0. This
    # agrees with Corke's p560.fkine(qz) = [0.4521, -0.1500, 0.4318].
    T = robot.forward_kinematics(np.zeros(6))[-1]
    np.testing.assert_allclose(T[:3, 3], [0.4521, -0.15005, 0.4318], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)


def test_fk_frames_are_rigid_transforms(robot):
    Q = random_configurations(robot, np.random.default_rng(3), 20)
    T = robot.forward_kinematics_batch(Q)
    R = T[..., :3, :3]
    np.testing.assert_allclose(
        R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_array_equal(T[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], T[..., 3, :].shape))


def test_check_configuration_wrong_shape(robot):
    with pytest.raises(InvalidInput, match=r"q0 has shape \(5,\) but the robot puma560 has 6"):
        robot.check_configuration("q0", np.zeros(5))
    with pytest.raises(InvalidInput, match=r"\(2, 6\).*\(6,\)"):
        robot.check_configuration("q0", np.zeros((2, 6)))
    with pytest.raises(InvalidInput, match=r"Q has shape \(4, 5\).*6 joints"):
        robot.forward_kinematics_batch(np.zeros((4, 5)))


def test_check_configuration_limits(robot):
    q = np.zeros(6)
    q[1] = math.radians(230.0)  # joint2 upper limit is 225 deg
    with pytest.raises(InvalidInput) as info:
        robot.check_configuration("via", q)
    msg = str(info.value)
    assert "joint2" in msg and "via[1]" in msg
    assert "230 deg" in msg and "[-45, 225] deg" in msg
    assert f"{math.radians(225):.6g}" in msg  # interval also given in radians
    with pytest.raises(InvalidInput, match="finite"):
        robot.check_configuration("q", [0, 0, np.nan, 0, 0, 0])
    # Limits are inclusive, and a valid configuration comes back unchanged.
    upper = robot.position_limits[:, 1]
    np.testing.assert_array_equal(robot.check_configuration("q", upper), upper)


def test_rejects_multi_dof_joints_by_name():
    model = pin.Model()
    model.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), "xyz")  # nq=nv=3
    with pytest.raises(InvalidInput, match="'xyz' is a JointModelTranslation.*3 coordinates"):
        Robot(model, "gantry")


def test_a_continuous_joint_is_one_angle():
    model = pin.Model()
    model.addJoint(0, pin.JointModelRUBZ(), pin.SE3.Identity(), "wheel")  # nq=2, nv=1
    robot = Robot(model, "cart")
    assert robot.dof == 1 and robot.joints[0].continuous
    assert robot.position_limits.tolist() == [[-np.inf, np.inf]]
    # Independent: the joint frame is Rz(q), also for an angle beyond a turn.
    for q in (0.3, -2.0, 7.5):
        np.testing.assert_allclose(robot.forward_kinematics([q])[0], rz(q), atol=1e-12)
        np.testing.assert_allclose(robot.pinocchio_configuration([q]), [math.cos(q), math.sin(q)])


def test_unknown_link_frame():
    with pytest.raises(InvalidInput, match="nope"):
        Robot(puma560().model, "p", link_frames=("tool", "nope"))
    r = Robot(puma560().model, "p", link_frames=("link3", "tool"))
    assert r.forward_kinematics(np.zeros(6)).shape == (2, 4, 4)


URDF = """<?xml version="1.0"?>
<robot name="two_joint">
  <link name="base"/>
  <link name="arm"/>
  <link name="slider"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="2.0" effort="10" velocity="3"/>
  </joint>
  <joint name="extend" type="prismatic">
    <parent link="arm"/><child link="slider"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.3" effort="10" velocity="1"/>
  </joint>
</robot>
"""


def test_from_urdf(tmp_path):
    path = tmp_path / "two_joint.urdf"
    path.write_text(URDF)
    r = Robot.from_urdf(path)
    assert r.name == "two_joint"
    assert r.dof == 2
    assert r.joint_names == ("shoulder", "extend")
    np.testing.assert_allclose(r.position_limits, [[-1.5, 2.0], [0.0, 0.3]])
    q1, q2 = 0.7, 0.2
    T = r.forward_kinematics([q1, q2])
    assert T.shape == (3, 4, 4)
    # Independent: base -> Tz(0.1) Rz(q1) -> Tx(0.5) Tx(q2). A joint frame includes its own
    # motion, so the prismatic joint frame and the slider link (default tool) coincide.
    c, s = math.cos(q1), math.sin(q1)
    shoulder = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0.1], [0, 0, 0, 1]])
    slider = shoulder @ np.array([[1, 0, 0, 0.5 + q2], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(T, np.stack([shoulder, slider, slider]), atol=1e-12)
    with pytest.raises(InvalidInput, match="extend"):
        r.check_configuration("q", [0.0, 0.5])


def test_from_urdf_takes_a_continuous_joint(tmp_path):
    path = tmp_path / "wheel.urdf"
    path.write_text(URDF.replace('type="revolute"', 'type="continuous"'))
    r = Robot.from_urdf(path)
    assert r.dof == 2 and r.model.nq == 3
    q1, q2 = 4.0, 0.2  # beyond the revolute joint's old limits: a continuous joint has none
    r.check_configuration("q", [q1, q2])
    c, s = math.cos(q1), math.sin(q1)
    shoulder = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0.1], [0, 0, 0, 1]])
    np.testing.assert_allclose(r.forward_kinematics([q1, q2])[0], shoulder, atol=1e-12)


GRIPPER = """<?xml version="1.0"?>
<robot name="gripper">
  <link name="base"/><link name="arm"/><link name="left"/><link name="right"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="finger_left" type="prismatic">
    <parent link="arm"/><child link="left"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/>
  </joint>
  <joint name="finger_right" type="prismatic">
    <parent link="arm"/><child link="right"/><origin xyz="0.3 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.08" effort="1" velocity="1"/>
    <mimic joint="finger_left" multiplier="2" offset="0.001"/>
  </joint>
</robot>
"""


def test_locked_fingers_leave_the_configuration_and_the_mimic_follows(tmp_path):
    path = tmp_path / "gripper.urdf"
    path.write_text(GRIPPER)
    with pytest.raises(InvalidInput, match="'finger_right' mimics 'finger_left'.*lock"):
        Robot.from_urdf(path)
    with pytest.raises(InvalidInput, match="no_such_joint.*shoulder"):
        Robot.from_urdf(path, lock={"no_such_joint": 0.0})
    with pytest.raises(InvalidInput, match="'finger_left' is locked at 0.5, outside"):
        Robot.from_urdf(path, lock={"finger_left": 0.5})
    robot = Robot.from_urdf(path, lock={"finger_left": 0.01})
    assert robot.dof == 1 and robot.joint_names == ("shoulder",)
    # Independent: the right finger's link sits at x = 0.3, y = -(2 * 0.01 + 0.001) in the
    # shoulder's frame, which turns by q about z.
    q = 0.4
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.array([q]))
    right = data.oMf[robot.model.getFrameId("right")].translation
    local = np.array([0.3, -(2 * 0.01 + 0.001), 0.0])
    np.testing.assert_allclose(right, rz(q)[:3, :3] @ local, atol=1e-12)


SRDF = """<?xml version="1.0"?>
<robot name="gripper">
  <disable_collisions link1="left" link2="base" reason="Never"/>
  <disable_collisions link1="arm" link2="right" reason="Adjacent"/>
</robot>
"""


def test_an_srdf_names_the_disabled_pairs_and_is_checked(tmp_path):
    path, srdf = tmp_path / "gripper.urdf", tmp_path / "gripper.srdf"
    path.write_text(GRIPPER)
    srdf.write_text(SRDF)
    robot = Robot.from_urdf(path, lock={"finger_left": 0.0}, srdf=srdf)
    assert robot.disabled_pairs == {frozenset({"left", "base"}), frozenset({"arm", "right"})}
    srdf.write_text(SRDF.replace('link1="left"', 'link1="thumb"'))
    with pytest.raises(InvalidInput, match=r"gripper.srdf.*'thumb'"):
        Robot.from_urdf(path, lock={"finger_left": 0.0}, srdf=srdf)
    srdf.write_text("<robot>")
    with pytest.raises(InvalidInput, match="could not read SRDF"):
        Robot.from_urdf(path, lock={"finger_left": 0.0}, srdf=srdf)


def test_the_puma560_carries_its_link_boxes_and_with_links_copies(robot):
    assert [b.name for b in robot.links] == [b.name for b in puma560_link_boxes()]
    one = (LinkBox("tool", 5, [0.05, 0.05, 0.05]),)
    other = robot.with_links(one)
    assert other.links == one and len(robot.links) == 4  # the original keeps its own
    q = np.deg2rad([10, 20, -30, 40, 50, 60])
    np.testing.assert_array_equal(other.forward_kinematics(q), robot.forward_kinematics(q))
    copy = pickle.loads(pickle.dumps(other))
    assert [b.name for b in copy.links] == ["tool"] and copy.dof == robot.dof


@pytest.mark.parametrize(
    ("links", "pattern"),
    [
        ((LinkBox("far", 6, [0.1, 0.1, 0.1]),), r"links\[0\] must be a LinkBox on a joint in 0..5"),
        (("box",), r"links\[0\] must be a LinkBox"),
        (LinkBox("one", 0, [0.1, 0.1, 0.1]), r"links must be a sequence of LinkBox"),
        (
            (LinkBox("a", 0, [0.1, 0.1, 0.1]), LinkBox("a", 1, [0.1, 0.1, 0.1])),
            r"links\[1\] repeats the name 'a'",
        ),
    ],
)
def test_bad_link_boxes_are_refused_with_the_offending_one(robot, links, pattern):
    with pytest.raises(InvalidInput, match=pattern):
        robot.with_links(links)
