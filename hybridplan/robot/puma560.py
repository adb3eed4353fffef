"""The Unimation PUMA560 of the paper: its standard DH kinematics and the boxes of its links."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .._validation import homogeneous
from .links import LinkBox
from .model import TOOL_FRAME, Robot

__all__ = ["puma560", "puma560_link_boxes"]


# Standard DH parameters of the PUMA560 (Corke, Robotics Toolbox, mdl_puma560), metres/radians.
_PUMA_D = (0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0)
_PUMA_A = (0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0)
_PUMA_ALPHA = (math.pi / 2, 0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, 0.0)
_PUMA_LIMITS_DEG = ((-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266))


def _dh_constant(d: float, a: float, alpha: float) -> pin.SE3:
    """The joint-independent part ``Tz(d) Tx(a) Rx(alpha)`` of a standard DH link transform."""
    rot = pin.utils.rotate("x", alpha)
    return pin.SE3(rot, np.array([a, 0.0, d]))


def puma560() -> Robot:
    """The Unimation PUMA560 from its standard Denavit–Hartenberg parameters.

    Joint ``i`` rotates about ``z_{i-1}`` of the DH convention, so the pinocchio frame of joint
    ``i`` is DH frame ``i-1`` rotated by ``q_i`` about its z axis. Body frame ``link{i}`` is DH
    frame ``i`` (fixed to joint ``i``, where link geometry is usually expressed) and the
    operational frame ``"tool"`` is DH frame 6. The base (world) frame is DH frame 0.
    Position limits are Corke's, converted from degrees; velocity and effort limits are left
    unbounded. The robot carries :func:`puma560_link_boxes` as its :attr:`Robot.links`.

    Returns
    -------
    Robot
        ``dof == 6``; :meth:`Robot.forward_kinematics` returns the 6 joint frames and the tool.
    """
    model = pin.Model()
    model.name = "puma560"
    unbounded = np.array([np.finfo(float).max])
    parent, placement = 0, pin.SE3.Identity()
    for i, (d, a, alpha, (lo, hi)) in enumerate(
        zip(_PUMA_D, _PUMA_A, _PUMA_ALPHA, _PUMA_LIMITS_DEG), start=1
    ):
        jid = model.addJoint(
            parent,
            pin.JointModelRZ(),
            placement,
            f"joint{i}",
            unbounded,
            unbounded,
            np.array([math.radians(lo)]),
            np.array([math.radians(hi)]),
        )
        jframe = model.addJointFrame(jid)
        link = _dh_constant(d, a, alpha)
        model.addBodyFrame(f"link{i}", jid, link, jframe)
        parent, placement = jid, link
    model.addFrame(
        pin.Frame(TOOL_FRAME, parent, model.getFrameId("link6"), placement, pin.FrameType.OP_FRAME)
    )
    return Robot(model, "puma560", links=puma560_link_boxes())


# --- PUMA560 link boxes ----------------------------------------------------------------------
# Lengths: Corke's standard DH table (Robotics Toolbox mdl_puma560, also hybridplan.robot):
# a2 = 0.4318 (shoulder -> elbow), a3 = 0.0203, d3 = 0.15005 (lateral shoulder/elbow offset),
# d4 = 0.4318 (elbow -> wrist centre). Frame geometry (from the DH convention, constant in the
# carrying frame): joint3 is at (a2, 0, 0) in frame joint2; joint4 at (a3, 0, d3) and the wrist
# centre (joints 5, 6 and the tool) at (a3, d4, d3) in frame joint3.
# Cross sections: ESTIMATES (no dimensioned drawing was available), chosen from the proportions
# of published PUMA 560 photographs and drawings: shoulder housing ~0.2 m, upper arm ~0.2 m deep,
# forearm ~0.12 m square, wrist ~0.12 m. The 0.056 m flange distance beyond the wrist centre is
# the commonly quoted PUMA 560 value (Corke's model keeps the tool at the wrist centre).
# The pedestal (the fixed column below the shoulder) is not included: it never moves, so it is
# better modelled as part of the environment.
_A2, _A3, _D3, _D4 = 0.4318, 0.0203, 0.15005, 0.4318
_SHOULDER_HALF = 0.10  # estimate
_UPPER_ARM_MARGIN = 0.10  # estimate: housing beyond the shoulder and elbow axes
_UPPER_ARM_HALF_DEPTH = 0.10  # estimate
_UPPER_ARM_SIDE_MARGIN = 0.06  # estimate: housing beside the shoulder axis segment [0, d3]
_FOREARM_HALF = 0.06  # estimate
_FOREARM_BEHIND_ELBOW = 0.08  # estimate: forearm housing behind joint 4's origin
_WRIST_HALF = 0.06  # estimate
_FLANGE = 0.056


def _translation(
    x: float | np.floating, y: float | np.floating, z: float | np.floating
) -> np.ndarray:
    return homogeneous(np.eye(3), np.array([x, y, z]))


def puma560_link_boxes() -> tuple[LinkBox, ...]:
    """Rectangular prisms enclosing the PUMA560's moving links, for :func:`hybridplan.puma560`.

    Returns
    -------
    tuple of LinkBox
        ``shoulder`` (joint 0), ``upper_arm`` (joint 1, also covering the elbow offset to
        joint 4's origin), ``forearm`` (joint 2: the housing does not roll with joint 4) and
        ``wrist`` (joint 5, the wrist centre to the flange). Lengths follow the DH table; cross
        sections are estimates (see the comments in the source). The static pedestal is not
        included.
    """
    # Frame joint2: x along the upper arm, z along the shoulder axis toward the elbow offset d3.
    # The elbow segment joint3 -> joint4 stays within x in [a2 - a3, a2 + a3], |y| <= a3,
    # z in [0, d3] for any q3, so this box covers it too.
    ua_x = (-_UPPER_ARM_MARGIN, _A2 + _UPPER_ARM_MARGIN)
    ua_z = (-_UPPER_ARM_SIDE_MARGIN, _D3 + _UPPER_ARM_SIDE_MARGIN)
    # Frame joint3: the forearm runs along +y from joint4 (a3, 0, d3) to the wrist (a3, d4, d3)
    # and its fork carries joint 5 around the wrist centre.
    fa_y = (-_FOREARM_BEHIND_ELBOW, _D4 + _FOREARM_HALF)
    # Frame joint6: origin at the wrist centre, z toward the flange.
    wr_z = (-_WRIST_HALF, _FLANGE)
    return (
        LinkBox("shoulder", 0, np.full(3, _SHOULDER_HALF), np.eye(4)),
        LinkBox(
            "upper_arm",
            1,
            np.array([np.ptp(ua_x) / 2, _UPPER_ARM_HALF_DEPTH, np.ptp(ua_z) / 2]),
            _translation(np.mean(ua_x), 0.0, np.mean(ua_z)),
        ),
        LinkBox(
            "forearm",
            2,
            np.array([_FOREARM_HALF, np.ptp(fa_y) / 2, _FOREARM_HALF]),
            _translation(_A3, np.mean(fa_y), _D3),
        ),
        LinkBox(
            "wrist",
            5,
            np.array([_WRIST_HALF, _WRIST_HALF, np.ptp(wr_z) / 2]),
            _translation(0.0, 0.0, np.mean(wr_z)),
        ),
    )
