"""The boxes enclosing a robot's links (paper eq. 13): the robot's side of every distance.

A :class:`LinkBox` is a rectangular prism fixed to a joint frame, optionally rounded (every
point within a radius of the prism: a capsule when the prism is thin, a plain box at radius 0,
which the paper uses); a :class:`~hybridplan.Robot`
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
from scipy.spatial import ConvexHull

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
    radius : float, optional
        Rounding, metres, >= 0: the link's geometry is every point within ``radius`` of the
        box (the box swept by a sphere; coal's swept-sphere radius). 0, the default, is the
        plain box. A thin box with a radius is a capsule, which encloses a rounded link more
        tightly than any box (:func:`hybridplan.robot.urdf.rounded_box`).
    """

    name: str
    joint: int
    half_extents: np.ndarray
    placement: np.ndarray = field(default_factory=lambda: np.eye(4))
    link: str = ""
    radius: float = 0.0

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
        radius = self.radius
        if isinstance(radius, bool) or not isinstance(radius, int | float | np.floating):
            raise InvalidInput(
                f"LinkBox {self.name!r}: radius must be a number, got {type(radius).__name__}"
            )
        if not (np.isfinite(radius) and radius >= 0.0):
            raise InvalidInput(
                f"LinkBox {self.name!r}: radius must be finite and >= 0 m, got {radius!r}"
            )
        object.__setattr__(self, "radius", float(radius))

    @cached_property  # asked for per box at every batch of samples by the motion bounds
    def bounding_radius(self) -> float:
        """Half diagonal plus the rounding, metres: the radius of the sphere about the centre
        enclosing the (rounded) box."""
        return float(np.linalg.norm(self.half_extents)) + self.radius

    @property
    def inner_radius(self) -> float:
        """The radius of a sphere about the centre inside the (rounded) box, metres."""
        return float(np.min(self.half_extents)) + self.radius

    def coal_geometry(self) -> coal.Box:
        """A new coal box with full side lengths ``2 * half_extents``, swept by a sphere of
        ``radius`` when that is not 0."""
        box = coal.Box(*(2.0 * self.half_extents))
        if self.radius > 0.0:
            box.setSweptSphereRadius(self.radius)
        return box

    def corners(self, joint_pose: object) -> np.ndarray:
        """The 8 vertices of the box (without the rounding) in the world, given the world pose
        of the carrying joint frame.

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

    def surface(self, joint_pose: object) -> tuple[np.ndarray, np.ndarray]:
        """Vertices ``(n, 3)`` (world, metres) and triangles ``(m, 3)`` of a polyhedron drawing
        the (rounded) box: the box itself at radius 0, else the convex hull of its corners
        pushed out by ``radius`` along 7 directions of each corner's octant (inside the rounded
        box, within 30 % of the radius of its surface: for pictures, not for distances)."""
        corners = self.corners(joint_pose)
        if self.radius == 0.0:
            return corners, _BOX_TRIANGLES
        T = as_float_array("joint_pose", joint_pose, (4, 4)) @ self.placement
        points = (corners[:, None, :] + self.radius * (_OCTANT_DIRECTIONS @ T[:3, :3].T)).reshape(
            -1, 3
        )
        hull = ConvexHull(points)
        return points, hull.simplices


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
# Per corner (signs s), the unit directions s * m for the masks m of {0, 1}^3 except 0.
_MASKS = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)][1:], float)
_OCTANT_DIRECTIONS = (
    _SIGNS[:, None, :] * _MASKS[None] / np.linalg.norm(_MASKS, axis=1)[None, :, None]
)
# The 12 triangles of a box, its corners in corners() order (index 4 ix + 2 iy + iz).
_BOX_TRIANGLES = np.array(
    [
        [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # x = -1, x = +1
        [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # y = -1, y = +1
        [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # z = -1, z = +1
    ]
)  # fmt: skip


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
