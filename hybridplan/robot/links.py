"""The boxes enclosing a robot's links (paper eq. 13): the robot's side of every distance.

A :class:`LinkBox` is a rectangular prism fixed to a joint frame; a :class:`~hybridplan.Robot`
carries the boxes of its moving links (:attr:`Robot.links`), so the collision checker needs no
separate list. :func:`link_geometry_model` hands them to pinocchio.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from .._validation import as_float_array, as_transform
from ..errors import InvalidInput

if TYPE_CHECKING:
    from .model import Robot

__all__ = ["LinkBox", "link_geometry_model"]


@dataclass(frozen=True, eq=False)
class LinkBox:
    """A rectangular prism enclosing one robot link, fixed to a joint frame (paper eq. 13).

    Parameters
    ----------
    name : str
        Non-empty label used in reports.
    joint : int
        0-based index of the joint whose frame carries the box, so the box moves with
        ``q[0..joint]``. That frame is ``Robot.forward_kinematics(q)[joint]`` with the default
        link frames, which is also the pinocchio joint ``joint + 1``.
    half_extents : array_like, shape (3,)
        Half edge lengths along the box axes, metres, each > 0.
    placement : array_like, shape (4, 4)
        Pose of the box centre and axes in the joint frame, metres.
    link : str, optional
        The robot link the box encloses (a URDF link name; an SRDF's disabled pairs name
        them); by default ``name``.
    """

    name: str
    joint: int
    half_extents: np.ndarray
    placement: np.ndarray = field(default_factory=lambda: np.eye(4))
    link: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInput(f"LinkBox.name must be a non-empty string, got {self.name!r}")
        if isinstance(self.joint, bool) or not isinstance(self.joint, int | np.integer):
            raise InvalidInput(
                f"LinkBox {self.name!r}: joint must be an int, got {type(self.joint).__name__}"
            )
        if self.joint < 0:
            raise InvalidInput(f"LinkBox {self.name!r}: joint must be >= 0, got {self.joint}")
        object.__setattr__(self, "joint", int(self.joint))
        half = as_float_array(
            f"LinkBox {self.name!r} half_extents", self.half_extents, (3,), positive=True
        )
        object.__setattr__(self, "half_extents", half)
        placement = as_transform(f"LinkBox {self.name!r} placement", self.placement)
        object.__setattr__(self, "placement", placement)
        if not isinstance(self.link, str):
            raise InvalidInput(f"LinkBox {self.name!r}: link must be a string, got {self.link!r}")
        object.__setattr__(self, "link", self.link or self.name)

    @cached_property  # asked for per box at every batch of samples by the motion bounds
    def bounding_radius(self) -> float:
        """Half diagonal, metres: the radius of the sphere about the centre enclosing the box."""
        return float(np.linalg.norm(self.half_extents))

    def coal_geometry(self) -> coal.Box:
        """A new coal box with full side lengths ``2 * half_extents``."""
        return coal.Box(*(2.0 * self.half_extents))

    def corners(self, joint_pose: object) -> np.ndarray:
        """The 8 vertices in the world, given the world pose of the carrying joint frame.

        Parameters
        ----------
        joint_pose : array_like, shape (4, 4)
            World transform of joint frame ``joint``.

        Returns
        -------
        numpy.ndarray, shape (8, 3)
            Metres.
        """
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        T = as_float_array("joint_pose", joint_pose, (4, 4)) @ self.placement
        return (signs * self.half_extents) @ T[:3, :3].T + T[:3, 3]


def link_geometry_model(robot: Robot, boxes: Sequence[LinkBox]) -> pin.GeometryModel:
    """A pinocchio geometry model with one coal box per :class:`LinkBox`.

    Parameters
    ----------
    robot : Robot
        Its pinocchio joint ``box.joint + 1`` carries each box.
    boxes : sequence of LinkBox
        Names must be unique.

    Returns
    -------
    pinocchio.GeometryModel
        Geometry objects in the order of ``boxes``, named like them; after
        ``pin.updateGeometryPlacements`` their ``oMg`` equal
        ``forward_kinematics(q)[box.joint] @ box.placement`` (for the default link frames).

    Raises
    ------
    InvalidInput
        If an item is not a LinkBox, a joint index is out of range or a name repeats.
    """
    from .model import Robot

    if not isinstance(robot, Robot):
        raise InvalidInput(f"robot must be a hybridplan Robot, got {type(robot).__name__}")
    gmodel = pin.GeometryModel()
    seen: set[str] = set()
    for i, box in enumerate(boxes):
        if not isinstance(box, LinkBox):
            raise InvalidInput(f"boxes[{i}] must be a LinkBox, got {type(box).__name__}")
        if box.joint >= robot.dof:
            raise InvalidInput(
                f"boxes[{i}] ({box.name!r}) is on joint {box.joint} but robot {robot.name} has "
                f"{robot.dof} joints (valid: 0..{robot.dof - 1})"
            )
        if box.name in seen:
            raise InvalidInput(f"boxes[{i}] repeats the name {box.name!r}; names must be unique")
        seen.add(box.name)
        jid = box.joint + 1
        placement = pin.SE3(box.placement[:3, :3].copy(), box.placement[:3, 3].copy())
        obj = pin.GeometryObject(box.name, jid, placement, box.coal_geometry())
        jname = robot.model.names[jid]
        if robot.model.existFrame(jname, pin.FrameType.JOINT):
            obj.parentFrame = robot.model.getFrameId(jname, pin.FrameType.JOINT)
        gmodel.addGeometryObject(obj)
    return gmodel
