"""Obstacles: convex shapes and their unions, in the world frame.

Obstacles are frozen dataclasses in the world frame (the robot base), metres. Each convex one
gives a coal shape in its own local frame (:meth:`coal_geometry`), the world pose of that frame
(:meth:`pose`) and an enclosing sphere for cheap culling (:meth:`bounding_sphere`). A non-convex
obstacle is a :class:`Union` of convex parts; :func:`as_obstacles` turns user input into the flat
tuple of convex parts the collision checker works on.

The robot's side of a distance, the boxes enclosing its links, is :mod:`hybridplan.robot.links`.

Dataclasses here hold numpy arrays, so they compare by identity (``eq=False``); the arrays are
read-only copies of the input.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np
import scipy.spatial

from .._validation import as_float_array, as_rotation, homogeneous
from ..errors import InvalidInput

__all__ = [
    "Box",
    "Capsule",
    "ConvexHull",
    "ConvexObstacle",
    "Cylinder",
    "Obstacle",
    "Sphere",
    "Union",
    "as_obstacles",
]

_DEGENERATE_TOL = 1e-9


# No cell a robot works in reaches this far (m): beyond it a shape's numbers overflow the
# distance computations rather than describe an obstacle.
MAX_EXTENT = 1e4


def _within_reach(name: str, arr: np.ndarray) -> np.ndarray:
    big = np.flatnonzero(np.abs(arr).ravel() > MAX_EXTENT)
    if big.size:
        raise InvalidInput(
            f"{name} must be within {MAX_EXTENT:g} m, got {float(arr.ravel()[big[0]]):g} (metres, "
            "world frame at the robot base)"
        )
    return arr


def _positive_scalar(owner: str, name: str, value: object) -> float:
    number = as_float_array(f"{owner}.{name}", value, (), positive=True)
    return float(_within_reach(f"{owner}.{name}", number))


def _point(name: str, value: object) -> np.ndarray:
    return _within_reach(name, as_float_array(name, value, (3,)))


class _Convex:
    """Shared behaviour of the convex obstacles (not part of the API)."""

    def convex_parts(self) -> tuple[ConvexObstacle, ...]:
        """The convex pieces of this obstacle: ``(self,)``."""
        return (self,)  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)
class Sphere(_Convex):
    """A ball.

    Parameters
    ----------
    radius : float
        Metres, > 0.
    center : array_like, shape (3,)
        World position of the centre, metres.
    """

    radius: float
    center: np.ndarray = (0.0, 0.0, 0.0)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive_scalar("Sphere", "radius", self.radius))
        object.__setattr__(self, "center", _point("Sphere.center", self.center))

    def coal_geometry(self) -> coal.Sphere:
        """A new coal sphere centred at the local origin."""
        return coal.Sphere(self.radius)

    def pose(self) -> np.ndarray:
        """``(4, 4)`` world transform of the local frame (a pure translation)."""
        return homogeneous(np.eye(3), self.center)

    def support(self, u: np.ndarray) -> np.ndarray:
        """The farthest points ``(k, 3)`` of the shape along directions ``u`` ``(k, 3)``."""
        length = np.linalg.norm(u, axis=1, keepdims=True)
        return self.center + self.radius * u / np.maximum(length, 1e-300)

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """``(center (3,), radius)``: the sphere itself."""
        return self.center.copy(), self.radius


@dataclass(frozen=True, eq=False)
class Box(_Convex):
    """A rectangular box.

    Parameters
    ----------
    size : array_like, shape (3,)
        Full edge lengths along the local x, y, z axes, metres, each > 0.
    center : array_like, shape (3,)
        World position of the centre, metres.
    rotation : array_like, shape (3, 3), optional
        World orientation of the local axes (columns); ``None`` is the identity.
    """

    size: np.ndarray
    center: np.ndarray = (0.0, 0.0, 0.0)  # type: ignore[assignment]
    rotation: np.ndarray | None = None

    def __post_init__(self) -> None:
        size = as_float_array("Box.size", self.size, (3,), positive=True)
        object.__setattr__(self, "size", _within_reach("Box.size", size))
        object.__setattr__(self, "center", _point("Box.center", self.center))
        object.__setattr__(self, "rotation", as_rotation("Box.rotation", self.rotation))

    def coal_geometry(self) -> coal.Box:
        """A new coal box centred at the local origin (coal takes full side lengths)."""
        return coal.Box(*self.size)

    def pose(self) -> np.ndarray:
        """``(4, 4)`` world transform of the local frame."""
        assert self.rotation is not None  # __post_init__ stores the identity for None
        return homogeneous(self.rotation, self.center)

    def support(self, u: np.ndarray) -> np.ndarray:
        """The farthest points ``(k, 3)`` of the shape along directions ``u`` ``(k, 3)``."""
        assert self.rotation is not None  # __post_init__ stores the identity for None
        return box_support(self.rotation, self.center, 0.5 * self.size, u)

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """``(center (3,), radius)``: the centre and the half diagonal."""
        return self.center.copy(), float(np.linalg.norm(self.size) / 2)


@dataclass(frozen=True, eq=False)
class _Axial(_Convex):
    """Fields, checks and pose shared by the shapes built around a local z axis."""

    radius: float
    length: float
    center: np.ndarray = (0.0, 0.0, 0.0)  # type: ignore[assignment]
    rotation: np.ndarray | None = None

    def __post_init__(self) -> None:
        name = type(self).__name__
        object.__setattr__(self, "radius", _positive_scalar(name, "radius", self.radius))
        object.__setattr__(self, "length", _positive_scalar(name, "length", self.length))
        object.__setattr__(self, "center", _point(f"{name}.center", self.center))
        object.__setattr__(self, "rotation", as_rotation(f"{name}.rotation", self.rotation))

    def pose(self) -> np.ndarray:
        """``(4, 4)`` world transform of the local frame."""
        assert self.rotation is not None  # __post_init__ stores the identity for None
        return homogeneous(self.rotation, self.center)


@dataclass(frozen=True, eq=False)
class Cylinder(_Axial):
    """A solid circular cylinder whose axis is the local z axis.

    Parameters
    ----------
    radius, length : float
        Metres, > 0; the cylinder spans ``z`` in ``[-length/2, length/2]`` locally.
    center : array_like, shape (3,)
        World position of the centre, metres.
    rotation : array_like, shape (3, 3), optional
        World orientation of the local axes; ``None`` is the identity.
    """

    def coal_geometry(self) -> coal.Cylinder:
        """A new coal cylinder along the local z axis."""
        return coal.Cylinder(self.radius, self.length)

    def support(self, u: np.ndarray) -> np.ndarray:
        """The farthest points ``(k, 3)`` of the shape along directions ``u`` ``(k, 3)``."""
        assert self.rotation is not None  # __post_init__ stores the identity for None
        local = u @ self.rotation  # R^T u, row by row
        rho = np.hypot(local[:, 0], local[:, 1])
        # Along the axis any rim point is as far: take the cap's centre, never a direction
        # made of rounding noise.
        flat = rho <= 1e-12 * np.linalg.norm(local, axis=1)
        scale = np.where(flat, 0.0, self.radius / np.where(flat, 1.0, rho))
        point = np.column_stack(
            [local[:, 0] * scale, local[:, 1] * scale, np.sign(local[:, 2]) * self.length / 2]
        )
        return self.center + point @ self.rotation.T

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """``(center (3,), radius)`` with radius ``sqrt(r**2 + (length/2)**2)``."""
        return self.center.copy(), float(np.hypot(self.radius, self.length / 2))


@dataclass(frozen=True, eq=False)
class Capsule(_Axial):
    """The points within ``radius`` of a segment of ``length`` along the local z axis.

    Parameters
    ----------
    radius, length : float
        Metres, > 0; the segment spans ``z`` in ``[-length/2, length/2]`` locally, and the
        hemispherical caps add ``radius`` at each end.
    center : array_like, shape (3,)
        World position of the segment's midpoint, metres.
    rotation : array_like, shape (3, 3), optional
        World orientation of the local axes; ``None`` is the identity.
    """

    def coal_geometry(self) -> coal.Capsule:
        """A new coal capsule along the local z axis."""
        return coal.Capsule(self.radius, self.length)

    def support(self, u: np.ndarray) -> np.ndarray:
        """The farthest points ``(k, 3)`` of the shape along directions ``u`` ``(k, 3)``."""
        assert self.rotation is not None  # __post_init__ stores the identity for None
        axis = self.rotation[:, 2]
        end = np.sign(u @ axis)[:, None] * (self.length / 2) * axis
        length = np.linalg.norm(u, axis=1, keepdims=True)
        return self.center + end + self.radius * u / np.maximum(length, 1e-300)

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """``(center (3,), radius)`` with radius ``length/2 + r`` (exact)."""
        return self.center.copy(), self.length / 2 + self.radius


@dataclass(frozen=True, eq=False)
class ConvexHull(_Convex):
    """The convex hull of world points.

    Parameters
    ----------
    points : array_like, shape (k, 3)
        World points, metres, ``k >= 4``, spanning a 3-D volume.

    Raises
    ------
    InvalidInput
        If there are fewer than 4 points or they are degenerate: coincident, collinear or
        coplanar (the smallest singular value of the centred points is below 1e-9 times the
        largest).
    """

    points: np.ndarray

    def __post_init__(self) -> None:
        pts = _within_reach(
            "ConvexHull.points", as_float_array("ConvexHull.points", self.points, (None, 3))
        )
        if pts.shape[0] < 4:
            raise InvalidInput(
                f"ConvexHull.points needs at least 4 points to enclose a volume, got {pts.shape[0]}"
            )
        sv = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        if sv[0] == 0.0 or sv[2] <= _DEGENERATE_TOL * sv[0]:
            raise InvalidInput(
                "ConvexHull.points are degenerate (coincident, collinear or coplanar): they must "
                f"span a 3-D volume, but the singular values of the centred points are "
                f"{sv.tolist()} (smallest must exceed {_DEGENERATE_TOL:g} x largest)"
            )
        _qhull(pts)  # a hull Qhull cannot build is refused here, not when distances are needed
        object.__setattr__(self, "points", pts)

    def coal_geometry(self) -> coal.ConvexBase:
        """A new coal convex polytope of the points' hull, in world coordinates (pose is the
        identity).

        The hull is computed by Qhull through scipy, where a degenerate input raises, and coal
        gets its vertices and triangles: coal's own hull construction crashes the process on
        nearly flat points (five points 1 m across, one of them 1e-8 m off the plane)."""
        hull = _qhull(self.points)
        index = {int(v): i for i, v in enumerate(hull.vertices)}
        vertices = coal.StdVec_Vec3s()
        for v in hull.vertices:
            vertices.append(self.points[v])
        triangles = coal.StdVec_Triangle()
        for a, b, c in hull.simplices:
            triangles.append(coal.Triangle(index[int(a)], index[int(b)], index[int(c)]))
        return coal.Convex(vertices, triangles)

    def pose(self) -> np.ndarray:
        """``(4, 4)`` identity: the coal hull is already in world coordinates."""
        return np.eye(4)

    def support(self, u: np.ndarray) -> np.ndarray:
        """The farthest points ``(k, 3)`` of the shape along directions ``u`` ``(k, 3)``."""
        return self.points[np.argmax(u @ self.points.T, axis=1)]

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """``(center (3,), radius)``: the centroid of the points and the farthest point."""
        c = self.points.mean(axis=0)
        return c, float(np.max(np.linalg.norm(self.points - c, axis=1)))


def box_support(R: np.ndarray, c: np.ndarray, half: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The farthest points ``(k, 3)`` along directions ``u`` ``(k, 3)`` of the box of half
    extents ``half`` ``(3,)`` centred at ``c`` with axes the columns of ``R``."""
    return c + (np.sign(u @ R) * half) @ R.T


def _qhull(points: np.ndarray) -> scipy.spatial.ConvexHull:
    """Qhull's convex hull of ``points`` ``(k, 3)``, or :class:`InvalidInput` naming why not."""
    try:
        return scipy.spatial.ConvexHull(points)
    except scipy.spatial.QhullError as exc:
        reason = " ".join(str(exc).split())[:200]
        raise InvalidInput(
            f"ConvexHull.points are degenerate: Qhull cannot build their hull ({reason})"
        ) from None


ConvexObstacle = Sphere | Box | Cylinder | Capsule | ConvexHull


@dataclass(frozen=True, eq=False)
class Union:
    """A possibly non-convex obstacle: the union of convex obstacles.

    Parameters
    ----------
    parts : sequence of obstacles
        Non-empty. Nested unions are flattened, so :attr:`parts` holds only convex obstacles.
    """

    parts: tuple[ConvexObstacle, ...]

    def __post_init__(self) -> None:
        if isinstance(self.parts, _OBSTACLE_TYPES):
            raise InvalidInput(
                f"Union.parts must be a sequence of obstacles, got a single "
                f"{type(self.parts).__name__}; wrap it in a list"
            )
        flat = _flatten("Union.parts", self.parts)
        if not flat:
            raise InvalidInput("Union.parts must hold at least one obstacle, got none")
        object.__setattr__(self, "parts", flat)

    def convex_parts(self) -> tuple[ConvexObstacle, ...]:
        """The convex pieces, in order."""
        return self.parts


Obstacle = ConvexObstacle | Union
_OBSTACLE_TYPES = (Sphere, Box, Cylinder, Capsule, ConvexHull, Union)


def _flatten(name: str, value: object) -> tuple[ConvexObstacle, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise InvalidInput(
            f"{name} must be an obstacle or a sequence of obstacles, got {type(value).__name__}"
        )
    out: list[ConvexObstacle] = []
    for i, item in enumerate(value):
        if not isinstance(item, _OBSTACLE_TYPES):
            raise InvalidInput(
                f"{name}[{i}] must be an obstacle (Sphere, Box, Cylinder, Capsule, ConvexHull or "
                f"Union), got {type(item).__name__}"
            )
        out.extend(item.convex_parts())
    return tuple(out)


def as_obstacles(value: object) -> tuple[ConvexObstacle, ...]:
    """The flat tuple of convex parts of one obstacle or a sequence of obstacles.

    Parameters
    ----------
    value : obstacle or sequence of obstacles
        An empty sequence gives ``()`` (free space).

    Raises
    ------
    InvalidInput
        Naming the index and type of the first item that is not an obstacle.
    """
    if isinstance(value, _OBSTACLE_TYPES):
        return value.convex_parts()
    return _flatten("obstacles", value)


def obstacle_owners(value: object) -> np.ndarray:
    """For each convex part of :func:`as_obstacles` (unions split), the 0-based index ``(P,)``
    of the obstacle it belongs to in ``value`` (one obstacle or a sequence of them): how errors,
    plots and result.json number obstacles."""
    listed = value if isinstance(value, list | tuple) else (value,)
    return np.array([i for i, item in enumerate(listed) for _ in as_obstacles(item)], int)
