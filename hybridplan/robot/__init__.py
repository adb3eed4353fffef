"""The robot: kinematics (a thin wrapper of a Pinocchio model) and the boxes enclosing its links.

- :mod:`.model`: :class:`Robot`, serial chains of revolute and prismatic joints.
- :mod:`.links`: :class:`LinkBox`, the rectangular prisms of the paper's eq. (13).
- :mod:`.puma560`: the paper's arm from its DH table, with estimated link boxes.
- :mod:`.joints`: the joint kinds (revolute, continuous, prismatic; any axis).
- :mod:`.locking`, :mod:`.srdf`: locked joints (mimic joints follow), an SRDF's disabled pairs.
- :mod:`.urdf`: robots from URDF files, their collision elements enclosed in boxes.
- :mod:`.catalogue`: the arms of ``example-robot-data`` by name (Panda, UR3/5/10, xArm7, ...).
"""

from .catalogue import ARMS, example_robot, ur5
from .joints import JointAxis
from .links import LinkBox, link_geometry_model
from .model import Robot
from .puma560 import puma560, puma560_link_boxes
from .urdf import enclosing_box, urdf_link_boxes

__all__ = [
    "ARMS",
    "JointAxis",
    "LinkBox",
    "Robot",
    "enclosing_box",
    "example_robot",
    "link_geometry_model",
    "puma560",
    "puma560_link_boxes",
    "ur5",
    "urdf_link_boxes",
]
