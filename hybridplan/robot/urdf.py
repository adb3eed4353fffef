"""URDF robots: link boxes from the collision elements.

The collision checker encloses every moving link in rectangular prisms (paper eq. 13; its
certificate needs boxes). Here each collision element of a URDF (a mesh, box, cylinder, sphere
or capsule, loaded by Pinocchio through coal) becomes the smallest of two boxes enclosing it in
its joint's frame: the box aligned with the joint frame and the one along the principal axes of
the element's points. Boxes enclose their elements, so a certified clearance between boxes is a
certified clearance between the real collision geometry, conservatively. Elements fixed to the
world (a base link) never move and are left out, as the PUMA560's pedestal is.
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike

import coal
import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from ._native import native_stderr, quoted
from .links import LinkBox
from .model import Robot


def _element_points(geometry: object, scale: np.ndarray) -> np.ndarray:
    """Points ``(k, 3)`` in the element's own frame whose convex hull contains it."""
    if isinstance(geometry, coal.BVHModelBase):
        return np.asarray(geometry.vertices(), dtype=float) * scale
    if isinstance(geometry, coal.Box):
        half = np.asarray(geometry.halfSide, dtype=float)
    elif isinstance(geometry, coal.Sphere):
        half = np.full(3, geometry.radius)
    elif isinstance(geometry, coal.Cylinder):
        half = np.array([geometry.radius, geometry.radius, geometry.halfLength])
    elif isinstance(geometry, coal.Capsule):
        half = np.array([geometry.radius, geometry.radius, geometry.halfLength + geometry.radius])
    else:
        raise InvalidInput(
            f"collision element of type {type(geometry).__name__} is not supported (meshes, "
            "boxes, spheres, cylinders and capsules are)"
        )
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return corners * half


def enclosing_box(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half extents ``(3,)`` and pose ``(4, 4)`` of a box enclosing ``points`` ``(k, 3)``: the
    smaller of the axis-aligned box and the box along the points' principal axes."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] == 0:
        raise InvalidInput(f"points must have shape (k, 3) with k >= 1, got {points.shape}")
    best: tuple[np.ndarray, np.ndarray] | None = None
    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    for axes in (np.eye(3), vectors):
        local = points @ axes
        low, high = local.min(axis=0), local.max(axis=0)
        half = np.maximum(0.5 * (high - low), 1e-6)  # a flat element still gets a thin box
        if best is None or np.prod(half) < np.prod(best[0]):
            pose = np.eye(4)
            pose[:3, :3] = axes
            pose[:3, 3] = axes @ (0.5 * (low + high))
            best = (half, pose)
    assert best is not None  # the loop always tries two frames
    return best


def urdf_link_boxes(
    robot: Robot,
    path: str | PathLike[str],
    package_dirs: Sequence[str | PathLike[str]] = (),
    required: bool = True,
) -> tuple[LinkBox, ...]:
    """One :class:`LinkBox` per collision element of the URDF ``path`` that moves with a joint.

    ``robot`` must be the URDF's own kinematic model (:meth:`Robot.from_urdf`, with the same
    locked joints); ``package_dirs`` resolve ``package://`` mesh URIs. A URDF without a
    collision element on a moving link is refused, or gives ``()`` when not ``required``.
    """
    error: Exception | None = None
    with native_stderr() as said:
        try:
            geometry = pin.buildGeomFromUrdf(
                robot.model,
                str(path),
                pin.GeometryType.COLLISION,
                package_dirs=[str(d) for d in package_dirs],
            )
        except (RuntimeError, ValueError) as exc:
            error = exc
    if error is not None:
        reason = " ".join(str(error).split())
        raise InvalidInput(
            f"could not load the collision geometry of {str(path)!r}: {reason}"
            f"{quoted(said, 'assimp')}"
        ) from None
    boxes = []
    for element in geometry.geometryObjects:
        joint = int(element.parentJoint) - 1
        if joint < 0:
            continue  # fixed to the world
        scale = np.asarray(element.meshScale, dtype=float)
        points = _element_points(element.geometry, scale)
        placement = element.placement.homogeneous
        in_joint = points @ placement[:3, :3].T + placement[:3, 3]
        half, pose = enclosing_box(in_joint)
        link = str(robot.model.frames[element.parentFrame].name)
        boxes.append(LinkBox(str(element.name), joint, half, pose, link))
    if not boxes and required:
        raise InvalidInput(f"{str(path)!r} has no collision element on a moving link")
    return tuple(boxes)
