"""URDF robots: rounded link boxes fitted to the collision elements.

The collision checker encloses every moving link in (rounded) rectangular prisms: paper eq. (13)
uses boxes, and a box swept by a sphere keeps everything the certificate needs (an exact signed
distance to a point, a centre with an inner and an outer radius, a support function). By
default each link gets one rounded box fitted to all of its collision elements together (a
gripper's finger pads become one shape): :func:`rounded_box`, the one of least mean width (so
least clearance lost to an obstacle in an average direction) enclosing every element. A link
whose elements lie so far apart that one shape is wider than one per element keeps one per
element. ``rounded=False`` gives the plain boxes of the paper, one per element: the smaller of
the box aligned with the joint frame and the one along the element's principal axes
(:func:`enclosing_box`). Either way the shapes enclose their elements, so a certified clearance
between them is a certified clearance between the real collision geometry, conservatively.
Elements fixed to the world (a base link) never move and are left out, as the PUMA560's
pedestal is.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from os import PathLike

import casadi as ca
import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull, QhullError

from ..errors import InvalidInput
from ._native import native_stderr, quoted
from .links import LinkBox
from .model import Robot


def _element_balls(geometry: object, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``(k, 3)`` in the element's own frame and radii ``(k,)`` of balls whose convex
    hull contains the element (mesh vertices and box corners are balls of radius 0)."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    if isinstance(geometry, coal.BVHModelBase):
        points = np.asarray(geometry.vertices(), dtype=float) * scale
        return points, np.zeros(points.shape[0])
    if isinstance(geometry, coal.Box):
        return signs * np.asarray(geometry.halfSide, dtype=float), np.zeros(8)
    if isinstance(geometry, coal.Sphere):
        return np.zeros((1, 3)), np.array([geometry.radius])
    if isinstance(geometry, coal.Capsule):
        ends = np.array([[0.0, 0.0, -geometry.halfLength], [0.0, 0.0, geometry.halfLength]])
        return ends, np.full(2, geometry.radius)
    if isinstance(geometry, coal.Cylinder):
        # The two rims as 16-gons circumscribing the circles.
        turn = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        rim = geometry.radius / np.cos(np.pi / 16)
        ring = np.column_stack([rim * np.cos(turn), rim * np.sin(turn)])
        ends = [np.column_stack([ring, np.full(16, z)]) for z in (-1, 1)]
        return np.concatenate(ends) * [1.0, 1.0, geometry.halfLength], np.zeros(32)
    raise _unsupported(geometry)


def _unsupported(geometry: object) -> InvalidInput:
    return InvalidInput(
        f"collision element of type {type(geometry).__name__} is not supported (meshes, "
        "boxes, spheres, cylinders and capsules are)"
    )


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
        raise _unsupported(geometry)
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


def _box_gap(local: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Distances ``(k,)`` from points ``local`` ``(k, 3)`` to the box ``centre +- half``."""
    excess = np.maximum(np.abs(local - centre) - half, 0.0)
    return np.sqrt(np.einsum("ij,ij->i", excess, excess))


@cache
def _width_program() -> ca.Function:
    """Ipopt on the convex program of :func:`_least_wide`, built once: the balls (centres and
    radii, :data:`_FIT_POINTS` of them) are its parameters."""
    k = _FIT_POINTS
    c, h, r = ca.SX.sym("c", 3), ca.SX.sym("h", 3), ca.SX.sym("r")
    e = ca.SX.sym("e", k, 3)  # each ball centre's excess over the box along each axis
    P, rho = ca.SX.sym("P", k, 3), ca.SX.sym("rho", k)
    ones = ca.DM.ones(k, 1)
    g = ca.vertcat(
        ca.vec(e - (P - ones @ c.T - ones @ h.T)),  # >= 0
        ca.vec(e - (ones @ c.T - P - ones @ h.T)),  # >= 0
        (r * ones - rho) ** 2 - ca.sum2(e * e),  # >= 0: each ball inside, with r >= rho:
        r * ones - rho,  # >= 0
    )
    return ca.nlpsol(
        "rounded_box",
        "ipopt",
        {
            "x": ca.vertcat(c, h, r, ca.vec(e)),
            "p": ca.vertcat(ca.vec(P), rho),
            "f": ca.sum1(h) + 2.0 * r,
            "g": g,
        },
        {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-10},
    )


def _least_wide(
    local: np.ndarray, radii: np.ndarray, plain: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Centre and half extents ``(3,)`` of the box, in the frame of the ball centres ``local``
    ``(k, 3)`` (k <= :data:`_FIT_POINTS`), that with the least rounding holding every ball
    (``radii (k,)``) has the least mean width; ``plain`` ``(3,)`` are the half extents of the
    plain box about the origin holding them (the start)."""
    # Repeating the first ball fills the program's places without changing it.
    fill = np.r_[np.arange(local.shape[0]), np.zeros(_FIT_POINTS - local.shape[0], int)]
    local, radii = local[fill], radii[fill]
    c0, h0 = np.zeros(3), 0.7 * plain
    r0 = 0.3 * float(plain.min())
    e0 = np.maximum(np.abs(local - c0) - h0, 0.0)
    lbx = np.r_[np.full(3, -np.inf), np.full(3, 1e-6), 0.0, np.zeros(3 * _FIT_POINTS)]
    sol = _width_program()(
        x0=np.r_[c0, h0, r0, e0.T.ravel()],
        p=np.r_[local.T.ravel(), radii],
        lbx=lbx,
        lbg=0.0,
        ubg=np.inf,
    )
    best = np.asarray(sol["x"]).ravel()
    return best[:3], np.maximum(best[3:6], 1e-6)


# The convex program sees at most this many balls, spread out over the hull (its time grows
# quickly with them); the rounding is then computed from all of them.
_FIT_POINTS = 40
_EXCHANGES, _SWAP = 12, 8  # rounds of the exchange loop, balls swapped per round


def _spread_out(points: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Indices of at most :data:`_FIT_POINTS` balls, each the farthest from those before it
    (the first the farthest from the centroid): a deterministic spread over the shape."""
    if points.shape[0] <= _FIT_POINTS:
        return np.arange(points.shape[0])
    reach = np.linalg.norm(points - points.mean(axis=0), axis=1) + radii
    chosen = [int(np.argmax(reach))]
    gap = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(_FIT_POINTS - 1):
        chosen.append(int(np.argmax(gap)))
        gap = np.minimum(gap, np.linalg.norm(points - points[chosen[-1]], axis=1))
    return np.array(chosen)


def rounded_box(
    points: np.ndarray, radii: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Half extents ``(3,)``, pose ``(4, 4)`` and rounding (m) of a rounded box holding the
    balls of centres ``points`` ``(k, 3)`` and ``radii`` ``(k,)`` (points when ``None``).

    The plain box holding the balls, along the axes :func:`enclosing_box` chooses for their
    centres, is rounded as far as the balls allow: of the rounded boxes inside it that hold
    them, the one of least mean width ``h_x + h_y + h_z + 2 r`` (mean width is what an obstacle
    in an average direction loses to the shape; a convex program in the centre, half extents
    and rounding). Inside the plain box, it is at least as far from every obstacle as the box
    is, and farther near the box's edges and corners. The rounding returned is recomputed from
    the balls themselves, so the shape holds them whatever the solver's tolerance; should that
    leave the plain box (by more than 1e-9 m), the plain box is returned. The program is
    written with CasADi and Ipopt because no library here fits rounded boxes to points.
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] == 0:
        raise InvalidInput(f"points must have shape (k, 3) with k >= 1, got {points.shape}")
    radii = np.zeros(points.shape[0]) if radii is None else np.asarray(radii, dtype=float)
    if radii.shape != points.shape[:1] or not np.all(radii >= 0.0):
        raise InvalidInput(f"radii must be {points.shape[0]} numbers >= 0, got {radii!r:.80}")
    if not radii.any():
        try:  # only the hull's vertices can decide what holds the points
            points = points[ConvexHull(points).vertices]
            radii = radii[: points.shape[0]]
        except QhullError:
            pass  # flat or too few points: all of them
    axes = enclosing_box(points)[1][:3, :3]
    local = points @ axes
    low, high = np.min(local - radii[:, None], axis=0), np.max(local + radii[:, None], axis=0)
    middle = 0.5 * (low + high)
    plain = np.maximum(0.5 * (high - low), 1e-6)
    local -= middle
    pose = np.eye(4)
    pose[:3, :3] = axes
    # An exchange loop: the program holds :data:`_FIT_POINTS` balls; the balls that stick out
    # of its solution replace those with the most room to spare, until none sticks out.
    chosen = _spread_out(points, radii)
    for _ in range(_EXCHANGES):
        centre, half = _least_wide(local[chosen], radii[chosen], plain)
        need = _box_gap(local, centre, half) + radii  # the rounding each ball needs
        rounding = float(np.max(need[chosen]))
        out = np.flatnonzero(need > rounding + 1e-10)
        if out.size == 0:
            break
        worst = out[np.argsort(-need[out], kind="stable")][:_SWAP]
        roomy = np.argsort(need[chosen], kind="stable")[: worst.size]
        chosen = chosen.copy()
        chosen[roomy] = worst
    # The rounding that holds every ball for this box, from the balls themselves.
    rounding = float(np.max(_box_gap(local, centre, half) + radii))
    if np.sum(half) + 2.0 * rounding >= np.sum(plain):
        pose[:3, 3] = axes @ middle
        return plain, pose, 0.0
    pose[:3, 3] = axes @ (middle + centre)
    return half, pose, rounding


def urdf_link_boxes(
    robot: Robot,
    path: str | PathLike[str],
    package_dirs: Sequence[str | PathLike[str]] = (),
    required: bool = True,
    geometry: str = "rounded",
) -> tuple[LinkBox, ...]:
    """The :class:`LinkBox` shapes enclosing the collision elements of the URDF ``path`` that
    move with a joint: one rounded box per link (:func:`rounded_box` of all its elements
    together, named after the link), or one per element where a link's elements lie so far
    apart that their own shapes are narrower together; with ``rounded=False``, one plain box per
    element (:func:`enclosing_box`, named after the element).

    ``robot`` must be the URDF's own kinematic model (:meth:`Robot.from_urdf`, with the same
    locked joints); ``package_dirs`` resolve ``package://`` mesh URIs. A URDF without a
    collision element on a moving link is refused, or gives ``()`` when not ``required``.
    """
    if geometry not in GEOMETRIES:
        raise InvalidInput(f"geometry must be one of {list(GEOMETRIES)}, got {geometry!r}")
    rounded = geometry != "boxes"
    error: Exception | None = None
    with native_stderr() as said:
        try:
            elements_model = pin.buildGeomFromUrdf(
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
    # Per (joint, link): each element's name and balls in the joint frame, in URDF order.
    links: dict[tuple[int, str], list[tuple[str, np.ndarray, np.ndarray]]] = {}
    for element in elements_model.geometryObjects:
        joint = int(element.parentJoint) - 1
        if joint < 0:
            continue  # fixed to the world
        scale = np.asarray(element.meshScale, dtype=float)
        placement = element.placement.homogeneous
        link = str(robot.model.frames[element.parentFrame].name)
        if not rounded:
            points = _element_points(element.geometry, scale)
            in_joint = points @ placement[:3, :3].T + placement[:3, 3]
            half, pose = enclosing_box(in_joint)
            boxes.append(LinkBox(str(element.name), joint, half, pose, link))
            continue
        centres, radii = _element_balls(element.geometry, scale)
        in_joint = centres @ placement[:3, :3].T + placement[:3, 3]
        links.setdefault((joint, link), []).append((str(element.name), in_joint, radii))
    for (joint, link), elements in links.items():
        fit = _fitted if geometry == "rounded" else _plain
        together = fit(
            np.concatenate([c for _, c, _ in elements]), np.concatenate([r for _, _, r in elements])
        )
        apart = [fit(c, r) for _, c, r in elements]
        if len(elements) == 1 or _width(together) <= sum(_width(part) for part in apart):
            boxes.append(LinkBox(link, joint, *together[:2], link, radius=together[2]))
        else:
            for (name, _, _), (half, pose, radius) in zip(elements, apart, strict=True):
                boxes.append(LinkBox(name, joint, half, pose, link, radius=radius))
    if not boxes and required:
        raise InvalidInput(f"{str(path)!r} has no collision element on a moving link")
    return tuple(boxes)


GEOMETRIES = ("rounded", "merged", "boxes")


def _plain(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    half, pose = enclosing_box(centres)
    return half + radii.max(), pose, 0.0


def _width(fit: tuple[np.ndarray, np.ndarray, float]) -> float:
    """Mean width (m) of a fitted rounded box ``(half, pose, radius)``."""
    return float(np.sum(fit[0])) + 2.0 * fit[2]


# Fitted shapes by their balls' bytes: a robot loaded again (tests, scenario files naming the
# same URDF) is not fitted again.
_FITTED: dict[bytes, tuple[np.ndarray, np.ndarray, float]] = {}


def _fitted(centres: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    key = np.ascontiguousarray(centres).tobytes() + np.ascontiguousarray(radii).tobytes()
    if key not in _FITTED:
        _FITTED[key] = rounded_box(centres, radii)
    half, pose, radius = _FITTED[key]
    return half.copy(), pose.copy(), radius
