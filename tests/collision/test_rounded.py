"""Link boxes with rounded edges: a box intersected with a rounded box about the same centre.

The references are built here from the boxes' fields: coal on each part separately (a plain
coal box, and a coal box with a swept-sphere radius: test_checker's ``brute_force``), points
sampled inside the intersection (a grid of the box kept where it is within the radius of the
core), and the closed form of a sphere against a rounded box.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_configurations
from scipy.spatial.transform import Rotation
from test_checker import (
    H_BENCH,
    NEAR_PATH,
    RESOLUTION,
    VIA,
    ZERO_BOUNDARY,
    brute_force,
    dense_minimum,
)

import hybridplan as hp
from hybridplan import collision as col
from hybridplan.collision import shapes as g
from hybridplan.collision.depth import penetration
from hybridplan.errors import InvalidInput
from hybridplan.robot import LinkBox, puma560_link_boxes
from hybridplan.trajectory.spline import build_batch

ROBOT = hp.puma560()


def rounded(box: LinkBox) -> LinkBox:
    """The PUMA box with its edges rounded off: a core of half its size, rounded by 0.4 of
    its half diagonal, so the rounded box cuts every corner by a tenth of the half diagonal."""
    diagonal = float(np.linalg.norm(box.half_extents))
    return LinkBox(
        box.name,
        box.joint,
        box.half_extents,
        box.placement,
        radius=0.4 * diagonal,
        core=0.5 * box.half_extents,
    )


PLAIN = puma560_link_boxes()
ROUNDED = tuple(rounded(b) for b in PLAIN)


def scene(rng: np.random.Generator) -> list:
    return [
        g.Sphere(0.08, [0.35, 0.25, 0.3]),
        g.Sphere(0.05, [-0.3, -0.2, 0.55]),
        g.Box([1.6, 1.6, 0.04], [0.2, 0.1, -0.35]),  # a table: its own-side bracket
        g.Box([0.1, 0.06, 0.12], [0.4, -0.3, 0.2], Rotation.random(random_state=rng).as_matrix()),
        g.Cylinder(0.04, 0.3, [-0.35, 0.3, 0.1], Rotation.random(random_state=rng).as_matrix()),
    ]


def test_rounded_link_box_validates_and_reports_its_radii():
    box = LinkBox("b", 0, [0.1, 0.2, 0.3], radius=0.1, core=[0.05, 0.05, 0.05])
    # Hand-worked: the box's half diagonal sqrt(0.14) beats the rounded box's 0.0866 + 0.1;
    # the smaller inner radius is the box's 0.1 (the rounded box's is 0.05 + 0.1).
    assert box.bounding_radius == pytest.approx(np.sqrt(0.14))
    assert box.inner_radius == pytest.approx(0.1)
    assert LinkBox("p", 0, [0.1, 0.2, 0.3]).core is None
    with pytest.raises(InvalidInput, match="needs core"):
        LinkBox("b", 0, [0.1, 0.1, 0.1], radius=0.05)
    with pytest.raises(InvalidInput, match="radius must be finite and >= 0"):
        LinkBox("b", 0, [0.1, 0.1, 0.1], radius=-0.01, core=[0.1, 0.1, 0.1])
    with pytest.raises(InvalidInput, match="core"):
        LinkBox("b", 0, [0.1, 0.1, 0.1], radius=0.05, core=[0.1, 0.0, 0.1])
    with pytest.raises(InvalidInput, match="need a radius"):
        LinkBox("b", 0, [0.1, 0.1, 0.1], core=[0.1, 0.1, 0.1])
    # The drawing polyhedron lies inside the shape; its corners are cut.
    pose = np.eye(4)
    points, triangles = box.surface(pose)
    assert triangles.max() < len(points)
    assert np.all(box.contains(points, pose))
    corner = np.array([[0.1, 0.2, 0.3]])
    assert not box.contains(corner, pose)[0]
    assert LinkBox("p", 0, [0.1, 0.2, 0.3]).contains(corner, pose)[0]


def test_rounded_links_report_the_farther_part_within_brackets():
    rng = np.random.default_rng(31)
    obstacles = scene(rng)
    checker = col.CollisionChecker(ROBOT, obstacles, ROUNDED)
    plain = col.CollisionChecker(ROBOT, obstacles, PLAIN)
    Q = random_configurations(ROBOT, rng, 150)
    exact = brute_force(ROBOT, ROUNDED, obstacles, Q)
    lower, upper = checker.bound_pairs(checker.link_frames(Q))
    flat = exact.reshape(len(Q), -1)
    assert np.all(lower <= flat + 2e-6) and np.all(upper >= flat - 2e-6)
    found = checker.distances(Q)
    np.testing.assert_allclose(found.distance, flat.min(axis=1), rtol=0, atol=1e-6)
    # Never closer than the plain boxes, and farther on some configurations by > 5 mm.
    boxes = plain.distances(Q).distance
    assert np.all(found.distance >= boxes - 1e-9)
    assert np.sum(found.distance > boxes + 0.005) >= 5
    assert np.any(found.distance < 0)  # the sample includes penetrations


def test_rounded_links_keep_their_brackets_in_the_tree_broad_phase():
    rng = np.random.default_rng(34)
    obstacles = [
        g.Sphere(rng.uniform(0.01, 0.05), rng.uniform([-0.9, -0.9, -0.6], [0.9, 0.9, 0.9]))
        for _ in range(60)
    ]
    checker = col.CollisionChecker(ROBOT, obstacles, ROUNDED)
    assert checker._bounds.tree is not None
    Q = random_configurations(ROBOT, rng, 60)
    lower, upper = checker.bound_pairs(checker.link_frames(Q))
    exact = brute_force(ROBOT, ROUNDED, obstacles, Q).reshape(len(Q), -1)
    assert np.all(lower <= exact + 2e-6) and np.all(upper >= exact - 2e-6)
    np.testing.assert_allclose(checker.distances(Q).distance, exact.min(axis=1), atol=1e-6)


def test_the_farther_part_is_a_lower_bound_of_the_intersection():
    # Dense points of each link's intersection (a 31^3 grid of the box kept within the radius
    # of the core): their least distance to a sphere obstacle bounds the reported distance from
    # above, and equals it to within the grid's spacing where the closest point is on a face.
    rng = np.random.default_rng(32)
    sphere = g.Sphere(0.06, [0.3, -0.25, 0.45])
    checker = col.CollisionChecker(ROBOT, [sphere], ROUNDED)
    axis = np.linspace(-1.0, 1.0, 31)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    Q = random_configurations(ROBOT, rng, 40)
    frames = checker.link_frames(Q)
    value, _ = checker.pair_distances(frames, np.full(len(Q), np.inf), closest_only=False)
    gaps = []
    for k, q in enumerate(Q):
        fk = ROBOT.forward_kinematics(q)
        for i, box in enumerate(ROUNDED):
            local = grid * box.half_extents
            excess = np.maximum(np.abs(local) - box.core, 0.0)
            local = local[np.linalg.norm(excess, axis=1) <= box.radius]
            T = fk[box.joint] @ box.placement
            world = local @ T[:3, :3].T + T[:3, 3]
            sampled = np.min(np.linalg.norm(world - sphere.center, axis=1)) - sphere.radius
            if sampled > 0:
                assert value[k, i] <= sampled + 1e-9
                gaps.append(sampled - value[k, i])
    spacing = 2.0 / 30 * float(np.max([b.half_extents.max() for b in ROUNDED]))
    assert np.median(gaps) <= spacing


def test_rounded_links_certify_the_continuous_motion():
    capsule = g.Capsule(0.03, 0.2, [0.0, -0.45, 0.5], Rotation.from_euler("x", 1.0).as_matrix())
    obstacles = [NEAR_PATH, capsule]
    checker = col.CollisionChecker(ROBOT, obstacles, ROUNDED, resolution=RESOLUTION)
    built = build_batch(H_BENCH, VIA, ZERO_BOUNDARY, "free")
    clear = checker.clearance(built.coeffs, built.intervals)

    def measure(Q: np.ndarray) -> np.ndarray:  # the coal reference, pair by pair
        return brute_force(ROBOT, ROUNDED, obstacles, Q).reshape(len(Q), -1).min(axis=1)

    dense = np.array([dense_minimum(checker, h, 801, measure=measure) for h in H_BENCH])
    assert np.all(clear.certified <= dense + 1e-9)
    assert np.all(clear.certified >= dense - RESOLUTION)


def test_sphere_in_a_rounded_box_has_the_closed_form_depth():
    # A rounded box (core half extents h, radius r) and a sphere whose centre lies outside the
    # core: the depth is r + R less the distance from the centre to the core.
    rng = np.random.default_rng(33)
    for _ in range(30):
        core = rng.uniform(0.02, 0.1, 3)
        r = rng.uniform(0.01, 0.05)
        R = Rotation.random(random_state=rng).as_matrix()
        c = rng.normal(0.0, 0.05, 3)
        direction = rng.normal(size=3)
        local = core * np.sign(direction) + 0.5 * r * direction / np.linalg.norm(direction)
        sphere = g.Sphere(rng.uniform(0.02, 0.06), c + R @ local)
        gap = np.linalg.norm(np.maximum(np.abs(local) - core, 0.0))
        depth = r + sphere.radius - gap
        found = penetration(R, c, core, sphere, (), r)[0]
        assert found == pytest.approx(depth, abs=1e-7)


def test_pictures_draw_rounded_links_inside_their_shapes():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.collections import LineCollection

    from hybridplan.plotting import animation_figure, plot_path_3d

    robot = ROBOT.with_links(ROUNDED)
    spline = hp.ViaPointSpline(VIA, H_BENCH[0])
    figure = plot_path_3d(robot, ROUNDED, [(spline, "path")], instants=[0.0])
    arm = [c for c in figure.axes[0].collections if c.get_gid() == "arm"]
    assert len(arm) == 1 and isinstance(arm[0], LineCollection)
    # Every drawn edge's ends are points of a link's shape at t = 0 (or the skeleton's joints).
    poses = ROBOT.forward_kinematics(spline(0.0))
    ends = np.concatenate([np.asarray(seg) for seg in arm[0]._segments3d])
    inside = np.zeros(len(ends), bool)
    for box in ROUNDED:
        inside |= box.contains(ends, poses[box.joint])
    assert inside.mean() > 0.95
    mesh = animation_figure(robot, spline, frames=2).data[0]
    vertices = np.column_stack([mesh.x, mesh.y, mesh.z])
    inside = np.zeros(len(vertices), bool)
    for box in ROUNDED:
        inside |= box.contains(vertices, poses[box.joint])
    assert inside.all()
