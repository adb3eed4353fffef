"""Tests of hybridplan.geometry: coal distances against closed forms, enclosing spheres against
sampled points, validation, and the PUMA560 link boxes against the robot's kinematics."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import coal
import numpy as np
import pinocchio as pin
import pytest
from conftest import random_configurations
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import optimize
from scipy.spatial.transform import Rotation

from hybridplan.collision.shapes import (
    Box,
    Capsule,
    ConvexHull,
    Cylinder,
    Sphere,
    Union,
    as_obstacles,
)
from hybridplan.errors import InvalidInput
from hybridplan.robot import LinkBox, link_geometry_model, puma560, puma560_link_boxes


def coal_distance(a, b) -> float:
    """Signed GJK/EPA distance between two convex obstacles, through their coal shapes/poses."""

    def tf(obstacle):
        T = obstacle.pose()
        return coal.Transform3s(T[:3, :3], T[:3, 3])

    result = coal.DistanceResult()
    coal.distance(
        a.coal_geometry(), tf(a), b.coal_geometry(), tf(b), coal.DistanceRequest(), result
    )
    return result.min_distance


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=rng).as_matrix()


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


# --- coal distances against closed forms ------------------------------------------------------


def test_sphere_sphere_distance():
    rng = np.random.default_rng(0)
    for _ in range(20):
        r1, r2 = rng.uniform(0.05, 0.5, 2)
        gap, direction = rng.uniform(0.01, 1.0), rng.normal(size=3)
        c1 = rng.uniform(-1, 1, 3)
        c2 = c1 + direction / np.linalg.norm(direction) * (r1 + r2 + gap)
        expected = np.linalg.norm(c1 - c2) - r1 - r2
        assert coal_distance(Sphere(r1, c1), Sphere(r2, c2)) == pytest.approx(expected, abs=1e-9)


def test_sphere_box_distance_by_clamping():
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(40):
        size = rng.uniform(0.1, 1.0, 3)
        R, c = random_rotation(rng), rng.uniform(-1, 1, 3)
        r, p = rng.uniform(0.05, 0.3), c + rng.uniform(-1.5, 1.5, 3)
        local = R.T @ (p - c)
        expected = np.linalg.norm(local - np.clip(local, -size / 2, size / 2)) - r
        if expected <= 1e-3:
            continue
        d = coal_distance(Sphere(r, p), Box(size, c, R))
        assert d == pytest.approx(expected, abs=1e-6)
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("separated_axes", [(0,), (1,), (2,), (0, 1), (1, 2), (0, 2)])
def test_axis_aligned_box_box_distance(separated_axes):
    rng = np.random.default_rng(2)
    for _ in range(5):
        size_a, size_b = rng.uniform(0.1, 1.0, 3), rng.uniform(0.1, 1.0, 3)
        reach = (size_a + size_b) / 2
        gaps = np.zeros(3)
        offset = rng.uniform(-0.5, 0.5, 3) * np.abs(size_a - size_b)  # overlapping in projection
        for axis in separated_axes:
            gaps[axis] = rng.uniform(0.01, 0.5)
            offset[axis] = rng.choice([-1, 1]) * (reach[axis] + gaps[axis])
        center = rng.uniform(-1, 1, 3)
        d = coal_distance(Box(size_a, center), Box(size_b, center + offset))
        assert d == pytest.approx(np.linalg.norm(gaps), abs=1e-6)


def test_capsule_sphere_distance():
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(40):
        radius, length = rng.uniform(0.02, 0.2), rng.uniform(0.1, 1.0)
        R, c = random_rotation(rng), rng.uniform(-1, 1, 3)
        a, b = c - R[:, 2] * length / 2, c + R[:, 2] * length / 2
        r, p = rng.uniform(0.02, 0.2), c + rng.uniform(-1.2, 1.2, 3)
        expected = point_segment_distance(p, a, b) - radius - r
        if expected <= 1e-3:
            continue
        d = coal_distance(Capsule(radius, length, c, R), Sphere(r, p))
        assert d == pytest.approx(expected, abs=1e-6)
        checked += 1
    assert checked >= 10


def test_cylinder_sphere_distance():
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(40):
        radius, length = rng.uniform(0.05, 0.3), rng.uniform(0.1, 1.0)
        R, c = random_rotation(rng), rng.uniform(-1, 1, 3)
        r, p = rng.uniform(0.02, 0.2), c + rng.uniform(-1.2, 1.2, 3)
        local = R.T @ (p - c)
        radial = max(np.hypot(local[0], local[1]) - radius, 0.0)
        axial = max(abs(local[2]) - length / 2, 0.0)
        expected = np.hypot(radial, axial) - r
        if expected <= 1e-3:
            continue
        d = coal_distance(Cylinder(radius, length, c, R), Sphere(r, p))
        assert d == pytest.approx(expected, abs=1e-6)
        checked += 1
    assert checked >= 10


def test_hull_of_box_corners_matches_the_box():
    rng = np.random.default_rng(5)
    size, R, c = np.array([0.3, 0.5, 0.2]), random_rotation(rng), np.array([0.2, -0.1, 0.4])
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    hull = ConvexHull(c + (signs * size / 2) @ R.T)
    box = Box(size, c, R)
    for _ in range(10):
        s = Sphere(0.05, c + rng.normal(size=3))
        assert coal_distance(hull, s) == pytest.approx(coal_distance(box, s), abs=1e-6)


def hull_distance(points: np.ndarray, q: np.ndarray) -> float:
    """Distance (m) from ``q`` to the convex hull of ``points``, independently of coal and
    Qhull: the nearest convex combination by non-negative least squares, the weights' sum held
    at 1 by a heavily weighted extra row."""
    heavy = 1e4
    A = np.vstack([points.T, heavy * np.ones(len(points))])
    weights, _ = optimize.nnls(A, np.append(q, heavy))
    return float(np.linalg.norm(points.T @ weights - q))


FLAT_HULL = "[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.5, 1e-8]]"


def test_a_nearly_flat_hull_neither_kills_the_process_nor_lies():
    # coal's own hull construction died with a segmentation fault on these points.
    code = (
        "import numpy as np, hybridplan as hp\n"
        f"hull = hp.ConvexHull(np.array({FLAT_HULL}, float))\n"
        "checker = hp.CollisionChecker(hp.puma560(), [hull])\n"
        "print(checker.distances(np.zeros((1, 6))).distance[0])\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, (done.returncode, done.stderr)
    assert np.isfinite(float(done.stdout))
    points = np.array(eval(FLAT_HULL), float)
    probe = np.array([0.3, 0.6, 0.4])
    d = coal_distance(ConvexHull(points), Sphere(0.01, probe)) + 0.01
    assert d == pytest.approx(hull_distance(points, probe), abs=1e-6)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(4, 12),
    st.floats(-12.0, -1.0),
    st.integers(0, 2**32 - 1),
)
def test_thin_hulls_are_refused_or_measured_right(count, log_thickness, seed):
    """Points on a 1 m plate, as thin as 1e-12 m: the hull is refused with InvalidInput, or its
    distances agree with an independent computation; the process never dies."""
    rng = np.random.default_rng(seed)
    R = random_rotation(rng)
    local = np.column_stack(
        [rng.uniform(-0.5, 0.5, (count, 2)), rng.uniform(0, 10.0**log_thickness, count)]
    )
    points = local @ R.T + rng.normal(size=3)
    try:
        hull = ConvexHull(points)
    except InvalidInput as error:
        assert "degenerate" in str(error)
        return
    for probe in points.mean(axis=0) + rng.normal(size=(3, 3)):
        radius = 1e-3
        d = coal_distance(hull, Sphere(radius, probe)) + radius
        expected = hull_distance(points, probe)
        if expected > 2 * radius:  # clear of the hull: GJK's distance, not EPA's depth
            assert d == pytest.approx(expected, abs=1e-6)


# --- bounding spheres ------------------------------------------------------------------------


def sample_inside(shape, rng: np.random.Generator, n: int = 2000) -> np.ndarray:
    """Points inside ``shape`` (world frame), drawn from its analytic description, plus the
    extreme points that make the enclosing sphere tight."""
    if isinstance(shape, Sphere):
        u = rng.normal(size=(n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        return shape.center + u * shape.radius * rng.uniform(0, 1, (n, 1)) ** (1 / 3)
    if isinstance(shape, ConvexHull):
        weights = rng.dirichlet(np.ones(len(shape.points)), n)
        return np.vstack([weights @ shape.points, shape.points])
    if isinstance(shape, Box):
        half = shape.size / 2
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        local = np.vstack([rng.uniform(-half, half, (n, 3)), signs * half])
    elif isinstance(shape, Cylinder):
        rho, phi = shape.radius * np.sqrt(rng.uniform(0, 1, n)), rng.uniform(0, 2 * np.pi, n)
        z = rng.uniform(-shape.length / 2, shape.length / 2, n)
        local = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
        local = np.vstack([local, [[shape.radius, 0, shape.length / 2]]])
    else:  # Capsule: rejection from its bounding box, plus the two tips
        h = np.array([shape.radius, shape.radius, shape.length / 2 + shape.radius])
        cand = rng.uniform(-h, h, (4 * n, 3))
        z = np.clip(cand[:, 2], -shape.length / 2, shape.length / 2)
        inside = np.hypot(np.hypot(cand[:, 0], cand[:, 1]), cand[:, 2] - z) <= shape.radius
        local = np.vstack([cand[inside], [[0, 0, h[2]], [0, 0, -h[2]]]])
    return shape.center + local @ shape.rotation.T


def shapes(rng: np.random.Generator):
    R, c = random_rotation(rng), rng.uniform(-1, 1, 3)
    return [
        Sphere(0.3, c),
        Box([0.2, 0.5, 0.1], c, R),
        Cylinder(0.1, 0.6, c, R),
        Capsule(0.1, 0.6, c, R),
        ConvexHull(rng.normal(size=(12, 3)) * [0.3, 0.2, 0.1] + c),
    ]


@pytest.mark.parametrize("index", range(5))
def test_bounding_sphere_contains_and_touches_the_shape(index):
    rng = np.random.default_rng(6)
    shape = shapes(rng)[index]
    center, radius = shape.bounding_sphere()
    dist = np.linalg.norm(sample_inside(shape, rng) - center, axis=1)
    assert np.all(dist <= radius + 1e-12)
    assert dist.max() >= 0.99 * radius  # tight: an extreme point reaches it


@pytest.mark.parametrize("index", range(5))
def test_convex_parts_and_pose(index):
    shape = shapes(np.random.default_rng(7))[index]
    assert shape.convex_parts() == (shape,)
    T = shape.pose()
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)


def test_fields_are_read_only_and_frozen():
    box = Box([1, 2, 3], rotation=np.eye(3))
    assert not box.size.flags.writeable and not box.rotation.flags.writeable
    with pytest.raises(ValueError):
        box.size[0] = 5.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        box.size = np.ones(3)  # type: ignore[misc]
    np.testing.assert_array_equal(Cylinder(1, 1).rotation, np.eye(3))


# --- validation ------------------------------------------------------------------------------

_REFLECTION = np.diag([1.0, 1.0, -1.0])
_SHEARED = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Sphere(0.0), r"Sphere\.radius must be strictly positive"),
        (lambda: Sphere(-1.0), r"Sphere\.radius"),
        (lambda: Sphere(np.nan), r"Sphere\.radius must be finite"),
        (lambda: Sphere(1.0, (0, 0)), r"Sphere\.center must have shape \(3,\)"),
        (lambda: Box([1, 0, 1]), r"Box\.size must be strictly positive"),
        (lambda: Box([1, 1]), r"Box\.size must have shape \(3,\) but has shape \(2,\)"),
        (lambda: Box([1, 1, np.inf]), r"Box\.size must be finite"),
        (lambda: Box([1, 1, 1], rotation=np.eye(4)), r"Box\.rotation must have shape \(3, 3\)"),
        (lambda: Box([1, 1, 1], rotation=_SHEARED), r"Box\.rotation must be orthonormal"),
        (lambda: Box([1, 1, 1], rotation=_REFLECTION), r"determinant \+1"),
        (lambda: Box([1, 1, 1], rotation=2 * np.eye(3)), r"orthonormal"),
        (lambda: Cylinder(0.1, 0.0), r"Cylinder\.length must be strictly positive"),
        (lambda: Cylinder(-0.1, 1.0), r"Cylinder\.radius"),
        (lambda: Cylinder(0.1, 1.0, rotation=_REFLECTION), r"Cylinder\.rotation"),
        (lambda: Capsule(0.1, -1.0), r"Capsule\.length"),
        (lambda: Capsule(0.0, 1.0), r"Capsule\.radius"),
        (lambda: Capsule(0.1, 1.0, center=[np.nan, 0, 0]), r"Capsule\.center must be finite"),
        (lambda: Capsule("a", 1.0), r"Capsule\.radius must be real numbers, got text: 'a'"),
        (lambda: ConvexHull(np.eye(3)), r"at least 4 points.*got 3"),
        (lambda: ConvexHull(np.zeros((5, 2))), r"ConvexHull\.points must have shape \(any, 3\)"),
        (lambda: ConvexHull([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]), "degenerate"),
        (lambda: ConvexHull([[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]), "degenerate"),
        (lambda: ConvexHull(np.ones((6, 3))), "degenerate"),
        (lambda: ConvexHull([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1e-12]]), "degenerate"),
    ],
)
def test_invalid_shapes_are_rejected(make, match):
    with pytest.raises(InvalidInput, match=match):
        make()


def test_rotation_tolerance_accepts_rounding_noise():
    R = Rotation.from_euler("xyz", [0.1, 0.2, 0.3]).as_matrix()
    Box([1, 1, 1], rotation=np.round(R, 15))  # does not raise


def test_thin_but_solid_hull_is_accepted():
    ConvexHull([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1e-3]])  # does not raise


def test_union_flattens_nested_unions():
    a, b, c = Sphere(1.0), Box([1, 1, 1]), Capsule(0.1, 1.0)
    u = Union([a, Union((b, c))])
    assert u.parts == (a, b, c)
    assert all(p1 is p2 for p1, p2 in zip(u.convex_parts(), (a, b, c)))


@pytest.mark.parametrize(
    ("parts", "match"),
    [
        ([], "at least one obstacle"),
        ([Sphere(1.0), 3.0], r"Union\.parts\[1\] must be an obstacle.*got float"),
        (Sphere(1.0), "got a single Sphere"),
        (None, "got NoneType"),
        ("box", "got str"),
    ],
)
def test_union_validation(parts, match):
    with pytest.raises(InvalidInput, match=match):
        Union(parts)


def test_as_obstacles_flattens():
    a, b, c = Sphere(1.0), Box([1, 1, 1]), Capsule(0.1, 1.0)
    assert as_obstacles(a) == (a,)
    assert as_obstacles(Union([a, b])) == (a, b)
    assert as_obstacles([a, Union([b, c])]) == (a, b, c)
    assert as_obstacles(()) == ()


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ([Sphere(1.0), Box([1, 1, 1]), "sphere"], r"obstacles\[2\] must be an obstacle.*got str"),
        ((Sphere(1.0), None), r"obstacles\[1\].*got NoneType"),
        ([[Sphere(1.0)]], r"obstacles\[0\].*got list"),
        (3.0, "obstacle or a sequence of obstacles, got float"),
        (coal.Sphere(1.0), "got Sphere"),
    ],
)
def test_as_obstacles_errors(value, match):
    with pytest.raises(InvalidInput, match=match):
        as_obstacles(value)


# --- link boxes --------------------------------------------------------------------------------

# Frames of puma560().forward_kinematics: joint1..joint6 (0..5), then the tool (6). Each
# segment between consecutive frame origins must lie in the named box.
SEGMENT_BOX = {
    (0, 1): "shoulder",
    (1, 2): "upper_arm",
    (2, 3): "upper_arm",
    (3, 4): "forearm",
    (4, 5): "wrist",
    (5, 6): "wrist",
}


def test_link_boxes_contain_the_kinematic_chain():
    robot, boxes = puma560(), {b.name: b for b in puma560_link_boxes()}
    assert set(SEGMENT_BOX.values()) == set(boxes)
    s = np.linspace(0.0, 1.0, 21)[:, None]
    for q in random_configurations(robot, np.random.default_rng(8), 50, with_zero=True):
        T = robot.forward_kinematics(q)
        for (i, j), name in SEGMENT_BOX.items():
            box = boxes[name]
            points = (1 - s) * T[i][:3, 3] + s * T[j][:3, 3]
            W = T[box.joint] @ box.placement  # world pose of the box
            local = (points - W[:3, 3]) @ W[:3, :3]
            assert np.all(np.abs(local) <= box.half_extents + 1e-12), (name, q)


def test_link_boxes_have_real_arm_proportions():
    boxes = {b.name: b for b in puma560_link_boxes()}
    for box in boxes.values():
        cross_section = np.sort(2 * box.half_extents)[:2]
        assert np.all((cross_section >= 0.1) & (cross_section <= 0.3)), box.name
        assert box.bounding_radius == pytest.approx(np.linalg.norm(box.half_extents))
    # The long links are not much longer than their DH lengths plus their housings.
    assert 2 * boxes["upper_arm"].half_extents.max() < 0.4318 + 0.25
    assert 2 * boxes["forearm"].half_extents.max() < 0.4318 + 0.25


def test_link_box_corners_in_world():
    robot, box = puma560(), puma560_link_boxes()[1]
    T = robot.forward_kinematics(np.array([0.3, -0.5, 1.0, 0.4, -0.7, 2.0]))
    corners = box.corners(T[box.joint])
    W = T[box.joint] @ box.placement
    np.testing.assert_allclose(corners.mean(axis=0), W[:3, 3], atol=1e-12)
    local = (corners - W[:3, 3]) @ W[:3, :3]
    np.testing.assert_allclose(np.abs(local), np.broadcast_to(box.half_extents, (8, 3)))
    assert len({tuple(np.sign(p)) for p in local}) == 8


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": ""}, "non-empty string"),
        ({"joint": -1}, "joint must be >= 0"),
        ({"joint": True}, "joint must be an int, got bool"),
        ({"joint": 1.0}, "joint must be an int, got float"),
        ({"half_extents": [0.1, 0.0, 0.1]}, "half_extents must be strictly positive"),
        ({"half_extents": [0.1, 0.1]}, r"half_extents must have shape \(3,\)"),
        ({"placement": np.eye(3)}, r"placement must have shape \(4, 4\)"),
        ({"placement": np.diag([1.0, 1.0, -1.0, 1.0])}, "determinant"),
        ({"placement": np.diag([1.0, 1.0, 1.0, 2.0])}, r"last row \[0, 0, 0, 1\]"),
    ],
)
def test_invalid_link_boxes_are_rejected(kwargs, match):
    args = {"name": "link", "joint": 0, "half_extents": [0.1, 0.1, 0.1], "placement": np.eye(4)}
    with pytest.raises(InvalidInput, match=match):
        LinkBox(**{**args, **kwargs})


def test_link_box_coal_geometry_has_full_sizes():
    box = LinkBox("b", 0, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(box.coal_geometry().halfSide, [0.1, 0.2, 0.3])


def test_link_geometry_model_placements_match_forward_kinematics():
    robot, boxes = puma560(), puma560_link_boxes()
    gmodel = link_geometry_model(robot, boxes)
    assert [g.name for g in gmodel.geometryObjects] == [b.name for b in boxes]
    gdata, data = gmodel.createData(), robot.model.createData()
    for q in random_configurations(robot, np.random.default_rng(9), 10, with_zero=True):
        pin.updateGeometryPlacements(robot.model, data, gmodel, gdata, q)
        T = robot.forward_kinematics(q)
        for k, box in enumerate(boxes):
            np.testing.assert_allclose(
                gdata.oMg[k].homogeneous, T[box.joint] @ box.placement, atol=1e-12
            )
            geom = gmodel.geometryObjects[k].geometry
            np.testing.assert_allclose(geom.halfSide, box.half_extents)


def test_link_geometry_model_errors():
    robot, ok = puma560(), LinkBox("a", 0, [0.1, 0.1, 0.1])
    with pytest.raises(InvalidInput, match=r"joint 6 but robot puma560 has 6 joints"):
        link_geometry_model(robot, [LinkBox("b", 6, [0.1, 0.1, 0.1])])
    with pytest.raises(InvalidInput, match="repeats the name 'a'"):
        link_geometry_model(robot, [ok, ok])
    with pytest.raises(InvalidInput, match=r"boxes\[1\] must be a LinkBox, got Box"):
        link_geometry_model(robot, [ok, Box([1, 1, 1])])
    with pytest.raises(InvalidInput, match="must be a hybridplan Robot"):
        link_geometry_model(robot.model, [ok])


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (lambda: Sphere(1e300, [0, 0, 0]), r"Sphere\.radius must be within 10000 m, got 1e\+300"),
        (lambda: Sphere(0.1, [2e4, 0, 0]), r"Sphere\.center must be within 10000 m, got 20000"),
        (lambda: Box([1e5, 1, 1]), r"Box\.size must be within 10000 m"),
        (lambda: Cylinder(0.1, 1e9), r"Cylinder\.length must be within"),
        (lambda: Capsule(0.1, 1.0, [0, 0, -1e300]), r"Capsule\.center must be within"),
        (
            lambda: ConvexHull(np.random.default_rng(0).normal(size=(8, 3)) * 1e200),
            r"ConvexHull\.points must be within",
        ),
    ],
)
def test_shapes_beyond_any_robot_cell_are_refused(make, pattern):
    # Numbers this large overflow the distance computations (a 1e300 m sphere was reported
    # -0 m from the arm).
    with pytest.raises(InvalidInput, match=pattern):
        make()
