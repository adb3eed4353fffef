"""The robot: kinematics (a thin wrapper of a Pinocchio model) and the boxes enclosing its links.

- :mod:`.model`: :class:`Robot`, serial chains of revolute and prismatic joints.
- :mod:`.links`: :class:`LinkBox`, the rectangular prisms of the paper's eq. (13).
- :mod:`.puma560`: the paper's arm from its DH table, with estimated link boxes.
- :mod:`.urdf`: robots from URDF files, their collision elements enclosed in boxes; the UR5.
"""

from .links import LinkBox, link_geometry_model
from .model import Robot
from .puma560 import puma560, puma560_link_boxes
from .urdf import enclosing_box, ur5, urdf_link_boxes

__all__ = [
    "LinkBox",
    "Robot",
    "enclosing_box",
    "link_geometry_model",
    "puma560",
    "puma560_link_boxes",
    "ur5",
    "urdf_link_boxes",
]
