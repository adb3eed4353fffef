"""URDF robots: link boxes from the collision elements.

The collision checker encloses every moving link in rectangular prisms (paper eq. 13; its
certificate needs boxes). Here each collision element of a URDF (a mesh, box, cylinder, sphere
or capsule, loaded by Pinocchio through coal) becomes the smallest of two boxes enclosing it in
its joint's frame: the box aligned with the joint frame and the one along the principal axes of
the element's points. With ``geometry="rounded"`` each box also gets a rounded part (a box
swept by a sphere, about the same centre and axes, :func:`rounded_core`) that cuts off the
edges and corners the element leaves empty; the link's shape is then their intersection. Boxes
enclose their elements, so a certified clearance between them is a certified clearance between
the real collision geometry, conservatively. Elements fixed to the world (a base link) never
move and are left out, as the PUMA560's pedestal is.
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
from .links import CORNER_SIGNS, LinkBox
from .model import Robot


def _element_balls(geometry: object, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``(k, 3)`` in the element's own frame and radii ``(k,)`` of balls whose convex
    hull contains the element (mesh vertices and box corners are balls of radius 0)."""
    if isinstance(geometry, coal.BVHModelBase):
        points = np.asarray(geometry.vertices(), dtype=float) * scale
        return points, np.zeros(points.shape[0])
    if isinstance(geometry, coal.Box):
        return CORNER_SIGNS * np.asarray(geometry.halfSide, dtype=float), np.zeros(8)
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
        rims = [np.column_stack([ring, np.full(16, z)]) for z in (-1, 1)]
        return np.concatenate(rims) * [1.0, 1.0, geometry.halfLength], np.zeros(32)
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
    return CORNER_SIGNS * half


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
    """Ipopt on the convex program of :func:`rounded_core`, built once: the balls (centres and
    radii, :data:`_FIT_POINTS` of them) are its parameters."""
    k = _FIT_POINTS
    h, r = ca.SX.sym("h", 3), ca.SX.sym("r")
    e = ca.SX.sym("e", k, 3)  # each ball centre's excess over the core along each axis
    P, rho = ca.SX.sym("P", k, 3), ca.SX.sym("rho", k)
    ones = ca.DM.ones(k, 1)
    g = ca.vertcat(
        ca.vec(e - (P - ones @ h.T)),  # >= 0
        ca.vec(e - (-P - ones @ h.T)),  # >= 0
        (r * ones - rho) ** 2 - ca.sum2(e * e),  # >= 0: each ball inside, with r >= rho:
        r * ones - rho,  # >= 0
    )
    return ca.nlpsol(
        "rounded_core",
        "ipopt",
        {
            "x": ca.vertcat(h, r, ca.vec(e)),
            "p": ca.vertcat(ca.vec(P), rho),
            "f": ca.sum1(h) + 2.0 * r,
            "g": g,
        },
        {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-10},
    )


def _least_wide(local: np.ndarray, radii: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Core half extents ``(3,)``, at most ``half``, of the rounded box about the origin that
    holds the balls (centres ``local`` ``(k, 3)``, k <= :data:`_FIT_POINTS`, radii ``(k,)``)
    with the least mean width."""
    # Repeating the first ball fills the program's places without changing it.
    fill = np.r_[np.arange(local.shape[0]), np.zeros(_FIT_POINTS - local.shape[0], int)]
    local, radii = local[fill], radii[fill]
    h0, r0 = 0.7 * half, 0.3 * float(half.min())
    e0 = np.maximum(np.abs(local) - h0, 0.0)
    sol = _width_program()(
        x0=np.r_[h0, r0, e0.T.ravel()],
        p=np.r_[local.T.ravel(), radii],
        lbx=np.r_[np.full(3, 1e-6), 0.0, np.zeros(3 * _FIT_POINTS)],
        ubx=np.r_[half, np.full(1 + 3 * _FIT_POINTS, np.inf)],
        lbg=0.0,
        ubg=np.inf,
    )
    return np.clip(np.asarray(sol["x"]).ravel()[:3], 1e-6, half)


# The convex program sees at most this many balls, spread out over the hull (its time grows
# quickly with them); the radius is then computed from all of them.
_FIT_POINTS = 40
_EXCHANGES, _SWAP = 12, 8  # rounds of the exchange loop, balls swapped per round
# A rounded part is kept only where it cuts the box's corners by at least this much (m): each
# costs a second GJK call per pair the broad phase leaves open.
CUT = 0.005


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


def rounded_core(
    points: np.ndarray, half: np.ndarray, pose: np.ndarray, radii: np.ndarray | None = None
) -> tuple[np.ndarray | None, float]:
    """The rounded part of a link box with rounded edges: core half extents ``(3,)`` and radius
    (m) of the rounded box about the centre and axes of the box ``half``, ``pose`` that holds
    the balls of centres ``points`` ``(k, 3)`` and ``radii`` ``(k,)`` (points when ``None``),
    or ``(None, 0.0)`` where it would cut less than :data:`CUT` off the box's corners.

    Of those rounded boxes, the one of least mean width ``h_x + h_y + h_z + 2 r`` (a convex
    program in the core and the radius, solved by Ipopt through CasADi on at most
    :data:`_FIT_POINTS` balls at a time, exchanged until none sticks out: no library here
    fits rounded boxes). The radius is then recomputed from all the balls, so the rounded box
    holds them whatever the solver's tolerance. The link's shape, the box intersected with it,
    holds them too and is never larger than the box.
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] == 0:
        raise InvalidInput(f"points must have shape (k, 3) with k >= 1, got {points.shape}")
    radii = np.zeros(points.shape[0]) if radii is None else np.asarray(radii, dtype=float)
    if radii.shape != points.shape[:1] or not np.all(radii >= 0.0):
        raise InvalidInput(f"radii must be {points.shape[0]} numbers >= 0, got {radii!r:.80}")
    half = np.asarray(half, dtype=float)
    pose = np.asarray(pose, dtype=float)
    if half.shape != (3,) or not np.all(half > 0.0) or pose.shape != (4, 4):
        raise InvalidInput(
            f"half must be 3 positive numbers and pose a (4, 4) transform, got {half!r:.60} "
            f"and shape {pose.shape}"
        )
    if not radii.any():
        try:  # only the hull's vertices can decide what holds the points
            points = points[ConvexHull(points).vertices]
            radii = radii[: points.shape[0]]
        except QhullError:
            pass  # flat or too few points: all of them
    local = (points - pose[:3, 3]) @ pose[:3, :3]
    chosen = _spread_out(local, radii)
    for _ in range(_EXCHANGES):
        core = _least_wide(local[chosen], radii[chosen], half)
        need = _box_gap(local, np.zeros(3), core) + radii  # the radius each ball needs
        out = np.flatnonzero(need > float(np.max(need[chosen])) + 1e-10)
        if out.size == 0:
            break
        # The balls sticking out replace those with the most room to spare.
        worst = out[np.argsort(-need[out], kind="stable")][:_SWAP]
        roomy = np.argsort(need[chosen], kind="stable")[: worst.size]
        chosen = chosen.copy()
        chosen[roomy] = worst
    radius = float(np.max(_box_gap(local, np.zeros(3), core) + radii))
    cut = float(np.linalg.norm(np.maximum(half - core, 0.0))) - radius  # off each corner
    if cut < CUT:
        return None, 0.0
    return core, radius


def urdf_link_boxes(
    robot: Robot,
    path: str | PathLike[str],
    package_dirs: Sequence[str | PathLike[str]] = (),
    required: bool = True,
    geometry: str = "boxes",
) -> tuple[LinkBox, ...]:
    """The :class:`LinkBox` shapes enclosing the collision elements of the URDF ``path`` that
    move with a joint.

    One box per element, named after it: the smaller of the box aligned with the joint frame
    and the one along the element's principal axes (:func:`enclosing_box`). With
    ``geometry="rounded"``, each box has its edges and corners rounded off where its element
    leaves them empty (:func:`rounded_core`): never farther from the element than the plain
    box, and up to several centimetres closer at the corners, for a second GJK call on the
    pairs that need one (docs/performance.md has the numbers).

    ``robot`` must be the URDF's own kinematic model (:meth:`Robot.from_urdf`, with the same
    locked joints); ``package_dirs`` resolve ``package://`` mesh URIs. A URDF without a
    collision element on a moving link is refused, or gives ``()`` when not ``required``.
    """
    if geometry not in GEOMETRIES:
        raise InvalidInput(f"geometry must be one of {list(GEOMETRIES)}, got {geometry!r}")
    error: Exception | None = None
    with native_stderr() as said:
        try:
            elements = pin.buildGeomFromUrdf(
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
    for element in elements.geometryObjects:
        joint = int(element.parentJoint) - 1
        if joint < 0:
            continue  # fixed to the world
        scale = np.asarray(element.meshScale, dtype=float)
        M = element.placement.homogeneous
        points = _element_points(element.geometry, scale) @ M[:3, :3].T + M[:3, 3]
        centres, radii = _element_balls(element.geometry, scale)
        link = str(robot.model.frames[element.parentFrame].name)
        half, pose = enclosing_box(points)
        core, radius = None, 0.0
        if geometry == "rounded":
            core, radius = _rounded(centres @ M[:3, :3].T + M[:3, 3], radii, half, pose)
        boxes.append(LinkBox(str(element.name), joint, half, pose, link, radius, core))
    if not boxes and required:
        raise InvalidInput(f"{str(path)!r} has no collision element on a moving link")
    return tuple(boxes)


GEOMETRIES = ("boxes", "rounded")

# Fitted rounded parts by their inputs' bytes: a robot loaded again (tests, scenario files
# naming the same URDF) is not fitted again.
_FITTED: dict[bytes, tuple[np.ndarray | None, float]] = {}


def _rounded(
    centres: np.ndarray, radii: np.ndarray, half: np.ndarray, pose: np.ndarray
) -> tuple[np.ndarray | None, float]:
    key = b"".join(np.ascontiguousarray(a).tobytes() for a in (centres, radii, half, pose))
    if key not in _FITTED:
        _FITTED[key] = rounded_core(centres, half, pose, radii)
    core, radius = _FITTED[key]
    return (None if core is None else core.copy()), radius
