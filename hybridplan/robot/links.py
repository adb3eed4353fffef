"""The boxes enclosing a robot's links (paper eq. 13): the robot's side of every distance.

A :class:`LinkBox` is a rectangular prism fixed to a joint frame, optionally with its edges and
corners rounded off (the box intersected with a rounded box about the same centre: a box
swept by a sphere); a :class:`~hybridplan.Robot`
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


# A box's corners are these signs times its half extents, index 4 ix + 2 iy + iz.
CORNER_SIGNS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)


def box_corners(half: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """The 8 corners ``(8, 3)`` of the box of half extents ``half`` at ``pose`` ``(4, 4)``, in
    :data:`CORNER_SIGNS` order."""
    return (CORNER_SIGNS * half) @ pose[:3, :3].T + pose[:3, 3]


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
        Rounding, metres, >= 0. With a radius, the link's shape is the box intersected with
        the rounded box of the same centre and axes: the points within ``radius`` of the box
        of half extents ``core`` (coal's swept-sphere radius). The rounded box cuts the box's
        edges and corners where a rounded link leaves them empty
        (:func:`hybridplan.robot.urdf.rounded_core`), and the intersection is inside the box,
        so every obstacle is at least as far from it. 0, the default, is the plain box.
    core : array_like, shape (3,), optional
        Half extents of the rounded box's own box, metres, each > 0; required with a radius.

    Distances to the intersection are bounded from below by the larger of the distances to
    its two parts (each contains it), and equal the box's where the box's closest point lies
    inside the rounded box.
    """

    name: str
    joint: int
    half_extents: np.ndarray
    placement: np.ndarray = field(default_factory=lambda: np.eye(4))
    link: str = ""
    radius: float = 0.0
    core: np.ndarray | None = None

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
        if self.radius > 0.0:
            if self.core is None:
                raise InvalidInput(f"LinkBox {self.name!r}: a radius needs core half extents")
            core = as_float_array(f"LinkBox {self.name!r} core", self.core, (3,), positive=True)
            object.__setattr__(self, "core", core)
        elif self.core is not None:
            raise InvalidInput(f"LinkBox {self.name!r}: core half extents need a radius > 0")

    @cached_property  # asked for per box at every batch of samples by the motion bounds
    def bounding_radius(self) -> float:
        """Metres: the radius of a sphere about the centre enclosing the box and, with a
        radius, the rounded box too (the distance bound moves no faster than either part)."""
        half = float(np.linalg.norm(self.half_extents))
        if self.core is None:
            return half
        return max(half, float(np.linalg.norm(self.core)) + self.radius)

    @property
    def inner_radius(self) -> float:
        """The radius of a sphere about the centre inside the shape, metres."""
        inner = float(np.min(self.half_extents))
        if self.core is None:
            return inner
        return min(inner, float(np.min(self.core)) + self.radius)

    def coal_geometry(self) -> coal.Box:
        """A new coal box with full side lengths ``2 * half_extents`` (the box part)."""
        return coal.Box(*(2.0 * self.half_extents))

    def rounded_geometry(self) -> coal.Box | None:
        """A new coal box of half extents ``core`` swept by a sphere of ``radius`` (the rounded
        part), or ``None`` for a plain box."""
        if self.core is None:
            return None
        box = coal.Box(*(2.0 * self.core))
        box.setSweptSphereRadius(self.radius)
        return box

    def contains(self, points: object, joint_pose: object) -> np.ndarray:
        """Whether each world point ``(k, 3)`` lies in the shape (to 1e-12 m), given the world
        pose of the carrying joint frame: ``(k,)`` booleans."""
        T = as_float_array("joint_pose", joint_pose, (4, 4)) @ self.placement
        local = np.abs((np.asarray(points, dtype=float).reshape(-1, 3) - T[:3, 3]) @ T[:3, :3])
        inside = np.all(local <= self.half_extents + 1e-12, axis=1)
        if self.core is not None:
            excess = np.maximum(local - self.core, 0.0)
            inside &= np.einsum("ij,ij->i", excess, excess) <= (self.radius + 1e-12) ** 2
        return inside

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
        T = as_float_array("joint_pose", joint_pose, (4, 4)) @ self.placement
        return box_corners(self.half_extents, T)

    def surface(self, joint_pose: object) -> tuple[np.ndarray, np.ndarray]:
        """Vertices ``(n, 3)`` (world, metres) and triangles ``(m, 3)`` of a polyhedron drawing
        the shape, for pictures: the box itself without a radius, else the convex hull of the
        rounded box's corners pushed out by ``radius`` along 7 directions of each corner's
        octant and clamped into the box (points of the shape, so the drawing lies inside it)."""
        if self.core is None:
            return self.corners(joint_pose), _BOX_TRIANGLES
        local = (CORNER_SIGNS * self.core)[:, None, :] + self.radius * _OCTANT_DIRECTIONS
        local = np.clip(local.reshape(-1, 3), -self.half_extents, self.half_extents)
        T = as_float_array("joint_pose", joint_pose, (4, 4)) @ self.placement
        points = local @ T[:3, :3].T + T[:3, 3]
        return points, ConvexHull(points).simplices


# Per corner (signs s), the unit directions s * m for the masks m of {0, 1}^3 except 0.
_MASKS = np.array([[a, b, c] for a in (0, 1) for b in (0, 1) for c in (0, 1)][1:], float)
_OCTANT_DIRECTIONS = (
    CORNER_SIGNS[:, None, :] * _MASKS[None] / np.linalg.norm(_MASKS, axis=1)[None, :, None]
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
