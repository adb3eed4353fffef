"""Tests of hybridplan.collision and of obstacles in the planner.

Every expected value comes from an independent computation: pinocchio's own forward kinematics,
a brute-force loop of coal distances over every link-obstacle pair, finite differences of the
box corners, dense sampling of the trajectory, or a construction made in the test (a thin
obstacle put where the arm will be between the samples of a fixed-rate check).
"""

from __future__ import annotations

from collections.abc import Callable

import coal
import numpy as np
import pinocchio as pin
import pytest
from conftest import random_configurations
from scipy.spatial.transform import Rotation

import hybridplan as hp
from hybridplan import collision as col
from hybridplan import paper
from hybridplan.collision import certificate, kinematics
from hybridplan.collision import shapes as g
from hybridplan.collision.broadphase import PairBounds
from hybridplan.collision.gradients import pair_distance_gradients
from hybridplan.errors import InvalidInput
from hybridplan.robot import LinkBox, puma560_link_boxes
from hybridplan.trajectory.spline import build_batch

ROBOT = hp.puma560()
LINKS = puma560_link_boxes()
VIA = paper.via()
LIMITS = paper.limits()
ZERO_BOUNDARY = np.zeros((2, 3, ROBOT.dof))
RESOLUTION = 0.01
SMALL_SWARM = hp.SwarmConfig(size=20, repository=20, iterations=8)
# Benchmark interval vectors (free mode: 5 intervals): balanced, lopsided, extreme ratios, slow.
H_BENCH = np.array(
    [
        [1.0, 2.0, 2.0, 2.0, 1.0],
        [0.5, 3.0, 1.0, 3.0, 0.5],
        [0.05, 4.0, 0.3, 2.5, 5.0],
        [2.0, 2.0, 2.0, 2.0, 2.0],
    ]
)
# A cube beside the benchmark path: about half of the random interval vectors clear it.
NEAR_PATH = g.Box(
    [0.1, 0.1, 0.1],
    [-0.45, -0.2, 0.6],
    rotation=Rotation.from_euler("xyz", [0.3, -0.2, 0.5]).as_matrix(),
)


def rot(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=rng).as_matrix()


def tf(pose: np.ndarray) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(pose[:3, :3]), np.ascontiguousarray(pose[:3, 3]))


def pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def coal_shape(part: object) -> tuple[object, np.ndarray]:
    """A coal shape and its world pose, built from the obstacle's parameters (not its methods)."""
    if isinstance(part, g.Sphere):
        return coal.Sphere(part.radius), pose(np.eye(3), part.center)
    if isinstance(part, g.Box):
        return coal.Box(*part.size), pose(part.rotation, part.center)
    if isinstance(part, g.Cylinder):
        return coal.Cylinder(part.radius, part.length), pose(part.rotation, part.center)
    if isinstance(part, g.Capsule):
        return coal.Capsule(part.radius, part.length), pose(part.rotation, part.center)
    assert isinstance(part, g.ConvexHull)
    vertices = coal.StdVec_Vec3s()
    for p in part.points:
        vertices.append(p)
    return coal.Convex.convexHull(vertices, False, ""), np.eye(4)


def brute_force(robot: hp.Robot, links, parts, Q: np.ndarray) -> np.ndarray:
    """``(k, L, O)`` signed coal distances, link poses from ``Robot.forward_kinematics``; for a
    box with rounded edges, the larger of the distances to its box and to its rounded box (a
    coal box with a swept-sphere radius), the coal shapes built here from the fields."""
    shapes = [coal_shape(p) for p in parts]
    out = np.empty((len(Q), len(links), len(parts)))
    request = coal.DistanceRequest()
    for k, q in enumerate(Q):
        fk = robot.forward_kinematics(q)
        for i, box in enumerate(links):
            link_geoms = [coal.Box(*(2.0 * box.half_extents))]
            if box.core is not None:
                link_geoms.append(coal.Box(*(2.0 * box.core)))
                link_geoms[-1].setSweptSphereRadius(box.radius)
            link_tf = tf(fk[box.joint] @ box.placement)
            for o, (shape, obs_pose) in enumerate(shapes):
                values = []
                for link_geom in link_geoms:
                    result = coal.DistanceResult()
                    coal.distance(link_geom, link_tf, shape, tf(obs_pose), request, result)
                    values.append(result.min_distance)
                out[k, i, o] = max(values)
    return out


def toy_robot(rng: np.random.Generator) -> hp.Robot:
    """A URDF-free 3-joint chain RX -> PZ -> RY with random placements and bounded stroke."""
    model = pin.Model()
    parent = 0
    big = np.array([1e3])
    for name, joint, (lo, hi) in [
        ("rx", pin.JointModelRX(), (-3.0, 3.0)),
        ("pz", pin.JointModelPZ(), (-0.3, 0.3)),
        ("ry", pin.JointModelRY(), (-3.0, 3.0)),
    ]:
        placement = pin.SE3(rot(rng), rng.uniform(-0.3, 0.3, 3))
        parent = model.addJoint(
            parent, joint, placement, name, big, big, np.array([lo]), np.array([hi])
        )
    return hp.Robot(model, "toy")


def tilted_robot(rng: np.random.Generator) -> hp.Robot:
    """A URDF chain of the joints that are not about x, y or z: a revolute and a prismatic joint
    about random unit axes, a continuous joint (cos/sin in Pinocchio) about y, a prismatic one
    along -y (the Panda's second finger) and a continuous one about a random axis."""
    joints = [
        ("tilted", "revolute", unit(rng), '<limit lower="-3" upper="3" effort="1" velocity="1"/>'),
        (
            "slanted",
            "prismatic",
            unit(rng),
            '<limit lower="-0.2" upper="0.3" effort="1" velocity="1"/>',
        ),
        ("wheel", "continuous", np.array([0.0, 1.0, 0.0]), ""),
        (
            "finger",
            "prismatic",
            np.array([0.0, -1.0, 0.0]),
            '<limit lower="0" upper="0.04" effort="1" velocity="1"/>',
        ),
        ("spinner", "continuous", unit(rng), ""),
    ]
    parts = ['<robot name="tilted"><link name="l0"/>']
    for i, (name, kind, axis, limit) in enumerate(joints, start=1):
        xyz = " ".join(f"{v:.17g}" for v in rng.uniform(-0.3, 0.3, 3))
        rpy = " ".join(f"{v:.17g}" for v in rng.uniform(-np.pi, np.pi, 3))
        direction = " ".join(f"{v:.17g}" for v in axis)
        parts.append(
            f'<link name="l{i}"/><joint name="{name}" type="{kind}"><parent link="l{i - 1}"/>'
            f'<child link="l{i}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{direction}"/>'
            f"{limit}</joint>"
        )
    parts.append("</robot>")
    return hp.Robot(pin.buildModelFromXML("".join(parts)), "tilted")


def unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def toy_links(rng: np.random.Generator, dof: int = 3) -> tuple[LinkBox, ...]:
    return tuple(
        LinkBox(f"box{j}", j, rng.uniform(0.02, 0.1, 3), pose(rot(rng), rng.uniform(-0.2, 0.2, 3)))
        for j in range(dof)
    )


def chain(which: str, rng: np.random.Generator) -> tuple[hp.Robot, tuple[LinkBox, ...]]:
    if which == "puma560":
        return ROBOT, LINKS
    robot = toy_robot(rng) if which == "toy" else tilted_robot(rng)
    return robot, toy_links(rng, robot.dof)


def sampled_limits(robot: hp.Robot) -> tuple[np.ndarray, np.ndarray]:
    """Position limits to draw configurations from (a continuous joint's are infinite)."""
    low, high = np.clip(robot.position_limits, -3.0, 3.0).T
    return low, high


def dense_minimum(
    checker: col.CollisionChecker,
    h: np.ndarray,
    samples: int,
    basins: int = 5,
    via: np.ndarray = VIA,
    measure: Callable[[np.ndarray], np.ndarray] | None = None,
) -> float:
    """The smallest exact distance along the motion of ``h`` through ``via``: ``samples``
    times spread evenly, then as many again spread over the step either side of each of the
    ``basins`` lowest local minima among them. The second pass pins each minimum down to a
    hundredth of the first grid's step, far closer than uniform sampling of the same cost.
    ``measure(Q)`` gives the distances ``(k,)`` at configurations ``Q`` (default: the
    checker's link-obstacle distances)."""
    if measure is None:
        measure = lambda Q: checker.distances(Q).distance  # noqa: E731
    spline = hp.ViaPointSpline(via, h)
    t = np.linspace(0.0, spline.duration, samples)
    d = measure(spline(t))
    padded = np.concatenate([[np.inf], d, [np.inf]])
    local = np.flatnonzero((d <= padded[:-2]) & (d <= padded[2:]))
    lowest = local[np.argsort(d[local])[:basins]]
    step = spline.duration / (samples - 1)
    per = max(samples // basins, 101)
    near = np.concatenate([np.linspace(t[i] - step, t[i] + step, per) for i in lowest])
    near = np.clip(near, 0.0, spline.duration)
    return float(min(d.min(), measure(spline(near)).min()))


# --- batched forward kinematics ----------------------------------------------------------------


def test_joint_poses_match_pinocchio_on_the_puma560():
    Q = random_configurations(ROBOT, np.random.default_rng(0), 50)
    expected = ROBOT.forward_kinematics_batch(Q)[:, : ROBOT.dof]
    np.testing.assert_allclose(kinematics.joint_poses(ROBOT, Q), expected, rtol=0, atol=1e-12)


def test_joint_poses_match_pinocchio_on_other_joint_axes():
    rng = np.random.default_rng(1)
    robot = toy_robot(rng)
    assert [robot.model.joints[j].shortname() for j in (1, 2, 3)] == [
        "JointModelRX",
        "JointModelPZ",
        "JointModelRY",
    ]
    Q = rng.uniform(-3.0, 3.0, (50, 3))  # also outside the stroke: kinematics ignore limits
    expected = robot.forward_kinematics_batch(Q)[:, : robot.dof]
    np.testing.assert_allclose(kinematics.joint_poses(robot, Q), expected, rtol=0, atol=1e-12)


def test_link_poses_are_the_boxes_on_their_joint_frames():
    checker = col.CollisionChecker(ROBOT, [], LINKS)
    Q = random_configurations(ROBOT, np.random.default_rng(2), 10)
    poses = checker.link_poses(Q)
    for k, q in enumerate(Q):
        fk = ROBOT.forward_kinematics(q)
        for i, box in enumerate(LINKS):
            np.testing.assert_allclose(poses[k, i], fk[box.joint] @ box.placement, atol=1e-12)


def test_joint_poses_match_pinocchio_on_unaligned_and_continuous_joints():
    rng = np.random.default_rng(11)
    robot = tilted_robot(rng)
    assert robot.dof == 5 and robot.model.nq == 7  # two continuous joints: cos and sin each
    assert [j.aligned for j in robot.joints] == [None, None, 1, None, None]
    assert [j.continuous for j in robot.joints] == [False, False, True, False, True]
    assert np.all(np.isinf(robot.position_limits[[2, 4]]))
    # Angles beyond a turn: a continuous joint's angle is not wrapped.
    Q = rng.uniform(-7.0, 7.0, (50, 5))
    expected = robot.forward_kinematics_batch(Q)[:, : robot.dof]
    np.testing.assert_allclose(kinematics.joint_poses(robot, Q), expected, rtol=0, atol=1e-12)
    # Independently of Pinocchio's cos/sin handling: a turn of 2 pi about the wheel changes nothing.
    turned = Q + 2.0 * np.pi * np.eye(5)[2]
    np.testing.assert_allclose(kinematics.joint_poses(robot, turned), expected, atol=1e-12)


def test_unsupported_joint_is_rejected_by_name():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(InvalidInput, match=r"joint 'ball' is a JointModelSpherical.*lock"):
        hp.Robot(model, "ball")


def test_distance_gradients_match_central_differences_on_unaligned_joints():
    rng = np.random.default_rng(12)
    robot, links = chain("tilted", rng)
    checker = col.CollisionChecker(robot, [g.Box([0.1, 0.2, 0.15], [0.4, 0.1, 0.2])], links)
    low, high = sampled_limits(robot)
    eps = 1e-6
    for q in rng.uniform(low + 1e-3, high - 1e-3, (8, robot.dof)):
        for link in range(len(links)):
            distance, gradient = pair_distance_gradients(checker, q[None], [(link, 0)])
            fd = [
                (checker.pair(q + eps * e, link, 0).distance)
                - checker.pair(q - eps * e, link, 0).distance
                for e in np.eye(robot.dof)
            ]
            np.testing.assert_allclose(gradient[0], np.array(fd) / (2 * eps), atol=1e-6)


# --- exact distances against a brute-force coal loop -------------------------------------------


def mixed_scene(rng: np.random.Generator) -> list[object]:
    hull_points = np.array([0.5, 0.05, 0.25]) + rng.uniform(-0.08, 0.08, (12, 3))
    return [
        g.Sphere(0.08, [0.35, 0.2, 0.3]),
        g.Box([0.1, 0.3, 0.05], [-0.3, 0.3, 0.4], rotation=rot(rng)),
        g.Cylinder(0.05, 0.3, [0.2, -0.4, 0.2], rotation=rot(rng)),
        g.Capsule(0.04, 0.25, [-0.2, -0.3, 0.6], rotation=rot(rng)),
        g.ConvexHull(hull_points),
        g.Union([g.Box([0.3, 0.05, 0.05], [0.0, 0.45, 0.1]), g.Sphere(0.06, [0.15, 0.45, 0.1])]),
    ]


def test_distances_match_a_brute_force_coal_loop():
    rng = np.random.default_rng(3)
    scene = mixed_scene(rng)
    parts = g.as_obstacles(scene)
    assert len(parts) == 7  # the union is split into its two parts
    checker = col.CollisionChecker(ROBOT, scene, LINKS, resolution=RESOLUTION)
    Q = random_configurations(ROBOT, rng, 80)
    brute = brute_force(ROBOT, LINKS, parts, Q)
    found = checker.distances(Q)
    expected = brute.reshape(len(Q), -1).min(axis=1)
    np.testing.assert_allclose(found.distance, expected, rtol=0, atol=1e-6)
    # The reported pair is one that attains the minimum.
    rows = np.arange(len(Q))
    np.testing.assert_allclose(brute[rows, found.link, found.obstacle], expected, atol=1e-6)
    # The sample is informative: clear and penetrating configurations, many closest parts.
    assert np.any(expected > 0.05) and np.any(expected < 0)
    assert len(set(found.obstacle.tolist())) >= 4


def test_witness_points_and_normal_are_consistent():
    rng = np.random.default_rng(4)
    scene = mixed_scene(rng)
    checker = col.CollisionChecker(ROBOT, scene, LINKS)
    Q = random_configurations(ROBOT, rng, 80)
    found = checker.distances(Q)
    with_witness = np.all(np.isfinite(found.point_link), axis=1) & (found.distance > 1e-6)
    assert with_witness.sum() >= 10
    gap = found.point_obstacle - found.point_link
    np.testing.assert_allclose(
        np.linalg.norm(gap[with_witness], axis=1), found.distance[with_witness], atol=1e-6
    )
    unit = gap[with_witness] / found.distance[with_witness, None]
    np.testing.assert_allclose(found.normal[with_witness], unit, atol=1e-5)
    # The link witness lies on the reported link's box.
    poses = checker.link_poses(Q)
    for k in np.flatnonzero(with_witness):
        T = poses[k, found.link[k]]
        local = T[:3, :3].T @ (found.point_link[k] - T[:3, 3])
        assert np.all(np.abs(local) <= LINKS[found.link[k]].half_extents + 1e-6)


def test_no_obstacles_is_free_space():
    checker = col.CollisionChecker(ROBOT, [], LINKS)
    found = checker.distances(VIA)
    assert np.all(found.distance == np.inf)
    built = build_batch(H_BENCH, VIA, ZERO_BOUNDARY, "free")
    clear = checker.clearance(built.coeffs, built.intervals)
    assert np.all(clear.certified == np.inf) and np.all(clear.sampled == np.inf)


# --- the speed bound behind the certificate ----------------------------------------------------


@pytest.mark.parametrize("which", ["puma560", "toy", "tilted"])
def test_lever_arms_bound_the_speed_of_every_box_corner(which):
    rng = np.random.default_rng(5)
    robot, links = chain(which, rng)
    R = kinematics.lever_arms(robot, links)
    assert R.shape == (robot.dof,) and np.all(np.isfinite(R)) and np.all(R > 0)
    eps = 1e-6
    low, high = sampled_limits(robot)
    worst = 0.0
    for _ in range(60):
        # Away from the limits by eps so the central difference stays in the valid range.
        q = rng.uniform(low + 1e-3, high - 1e-3)
        qdot = rng.normal(size=robot.dof) * rng.uniform(0.1, 3.0, robot.dof)
        if rng.uniform() < 0.3:  # one joint alone: the bound's terms one by one
            qdot = np.eye(robot.dof)[rng.integers(robot.dof)] * rng.choice([-1.0, 1.0])
        fk_plus = robot.forward_kinematics(q + eps * qdot)
        fk_minus = robot.forward_kinematics(q - eps * qdot)
        bound = np.abs(qdot) @ R
        for box in links:
            speed = np.linalg.norm(
                box.corners(fk_plus[box.joint]) - box.corners(fk_minus[box.joint]), axis=1
            ) / (2 * eps)
            assert np.all(speed <= bound * (1 + 1e-6) + 1e-9)
            worst = max(worst, float(speed.max() / bound))
    # Not vacuous: some corner reaches a sizeable part of the bound.
    assert worst > 0.3


@pytest.mark.parametrize("which", ["puma560", "toy", "tilted"])
def test_axis_distances_bound_each_box_corner_speed(which):
    # The lever arms of a configuration, per box: the speed of every corner of box l at q is at
    # most sum_j |qdot_j| A_lj(q), and A is never looser than the configuration-free arms.
    rng = np.random.default_rng(6)
    robot, links = chain(which, rng)
    arms = kinematics.link_lever_arms(robot, links)
    assert np.allclose(arms.max(axis=0), kinematics.lever_arms(robot, links))
    low, high = sampled_limits(robot)
    Q = rng.uniform(low + 1e-3, high - 1e-3, (60, robot.dof))
    (R, p), A = kinematics.axis_distances(robot, links, arms, Q)
    assert np.all(A <= arms + 1e-12) and np.all(A >= 0)
    R_plain, p_plain = kinematics.link_frames(robot, links, Q)
    np.testing.assert_allclose(R, R_plain)
    np.testing.assert_allclose(p, p_plain)
    eps, ratios = 1e-6, []
    for q, arm in zip(Q, A, strict=True):
        qdot = rng.normal(size=robot.dof)
        fk_plus = robot.forward_kinematics(q + eps * qdot)
        fk_minus = robot.forward_kinematics(q - eps * qdot)
        for i, box in enumerate(links):
            speed = np.linalg.norm(
                box.corners(fk_plus[box.joint]) - box.corners(fk_minus[box.joint]), axis=1
            ) / (2 * eps)
            bound = np.abs(qdot) @ arm[i]
            assert np.all(speed <= bound * (1 + 1e-6) + 1e-9)
            ratios.append(bound / (np.abs(qdot) @ arms[i]))
    # Not vacuous: the configuration's arms are tighter than the fixed ones somewhere.
    assert min(ratios) < 0.8


def test_joint_travel_bound_against_quadrature_of_the_rate():
    # Independent check: int |dq_j/du| du by dense quadrature of the span polynomials, on
    # random sub-intervals of every span of the benchmark's trajectories.
    built = build_batch(H_BENCH, VIA, ZERO_BOUNDARY, "free")
    m, n_spans = built.coeffs.shape[:2]
    rng = np.random.default_rng(5)
    k = 400
    cand, span = rng.integers(0, m, k), rng.integers(0, n_spans, k)
    x0 = rng.random(k)
    x1 = x0 + (1.0 - x0) * rng.choice([1.0, 0.5, 0.1, 1e-3], k)
    bound = certificate._rate_integral(built.coeffs, cand, span, x0, x1)  # (k, dof)
    u = np.linspace(0.0, 1.0, 20001)
    monotone, tighter = 0, 0
    for i in range(k):
        poly = built.coeffs[cand[i], span[i]]  # (6, dof): q(x) = sum_r poly[r] x^r
        xs = x0[i] + u * (x1[i] - x0[i])
        rate = sum(r * poly[r] * xs[:, None] ** (r - 1) for r in range(1, 6)) * (x1[i] - x0[i])
        speed = np.abs(rate)
        travel = (0.5 * (speed[1:] + speed[:-1])).sum(axis=0) * (u[1] - u[0])
        assert np.all(travel <= bound[i] * (1 + 1e-6) + 1e-12)
        one_signed = np.all(rate >= 0, axis=0) | np.all(rate <= 0, axis=0)
        # The Bernstein coefficients of a one-signed short stretch share its sign: the bound is
        # then the exact travel |q(x1) - q(x0)| (up to the quadrature's error).
        exact = one_signed & (x1[i] - x0[i] <= 1e-3)
        monotone += int(exact.sum())
        assert np.allclose(bound[i][exact], travel[exact], rtol=1e-6, atol=1e-12)
        tighter += int(np.sum(bound[i] < 0.9 * speed.max(axis=0)))
    assert monotone > 100  # the exact case was exercised
    # Below the true maximum rate on many (interval, joint) pairs, which no bound on the rate
    # (such as the hull max |b_i|) can be: where the rate varies, the mean is much tighter.
    assert tighter > k


def test_link_motion_bounds_every_corner_path_between_two_samples():
    # Independent check: the path length of every box corner, densely sampled, on sub-intervals
    # of every span of the benchmark's trajectories, against link_motion's bound for that box.
    checker = col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS)
    built = build_batch(H_BENCH[:2], VIA, ZERO_BOUNDARY, "free")
    m, n_spans = built.coeffs.shape[:2]
    pieces, fine = 8, 400
    cand = np.repeat(np.arange(m), n_spans * pieces)
    span = np.tile(np.repeat(np.arange(n_spans), pieces), m)
    x0 = np.tile(np.arange(pieces) / pieces, m * n_spans)
    x1 = x0 + 1 / pieces
    _, a0 = checker.motion_frames(certificate.positions(built.coeffs, cand, span, x0))
    _, a1 = checker.motion_frames(certificate.positions(built.coeffs, cand, span, x1))
    bound = certificate.link_motion(
        checker.link_lever_arms, built.coeffs, cand, span, x0, x1, a0, a1
    )
    u = np.linspace(0.0, 1.0, fine + 1)
    ratios = []
    for k in range(cand.size):
        xs = x0[k] + u * (x1[k] - x0[k])
        at = np.full(xs.size, cand[k]), np.full(xs.size, span[k])
        Q = certificate.positions(built.coeffs, *at, xs)
        fk = [ROBOT.forward_kinematics(q) for q in Q]
        for i, box in enumerate(LINKS):
            corners = np.array([box.corners(f[box.joint]) for f in fk])  # (n, 8, 3)
            path = np.linalg.norm(np.diff(corners, axis=0), axis=2).sum(axis=0).max()
            assert path <= bound[k, i] * (1 + 1e-9) + 1e-12
            ratios.append(path / bound[k, i])
    # Tighter than the configuration-free lever arms (about 4.5 times the true path on such
    # intervals): within a factor 3.3 for the median box.
    assert np.median(ratios) > 0.3


# --- certified clearance against dense sampling ------------------------------------------------


@pytest.fixture(scope="module")
def near_path_checker() -> col.CollisionChecker:
    capsule = g.Capsule(
        0.03, 0.2, [0.0, -0.45, 0.5], rotation=Rotation.from_euler("x", 1.0).as_matrix()
    )
    return col.CollisionChecker(ROBOT, [NEAR_PATH, capsule], LINKS, resolution=RESOLUTION)


def test_certified_clearance_is_a_tight_lower_bound_of_the_dense_minimum(near_path_checker):
    checker = near_path_checker
    built = build_batch(H_BENCH, VIA, ZERO_BOUNDARY, "free")
    clear = checker.clearance(built.coeffs, built.intervals)
    dense = np.array([dense_minimum(checker, h, 4001) for h in H_BENCH])
    assert np.all(np.abs(dense) < 0.1)  # the obstacles are near every path
    assert np.any(dense > 0) and np.any(dense < 0)  # some clear them, some do not
    assert np.all(clear.certified <= dense + 1e-9)
    # Within resolution / 2 of the truth by construction; the dense grid adds its own error.
    assert np.all(clear.certified >= dense - RESOLUTION)
    assert np.all(clear.sampled >= clear.certified)
    assert np.all(clear.sampled <= dense + RESOLUTION)
    # ``time`` is where the sampled minimum is, on the trajectory's own clock.
    for i, h in enumerate(H_BENCH):
        spline = hp.ViaPointSpline(VIA, h)
        assert 0.0 <= clear.time[i] <= spline.duration
        at = checker.distances(spline([clear.time[i]])).distance[0]
        np.testing.assert_allclose(at, clear.sampled[i], atol=1e-8)
    assert np.all(clear.samples > 0)


def test_fine_certificate_is_within_a_millimetre_below_a_centimetre():
    # A default resolution of 2 cm, bounds up to 1 cm loose; the fine mode bisects further only
    # where the bound is below Fine.below, down to Fine.resolution of arm motion.
    coarse = col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS, resolution=0.02)
    fine = col.certificate.Fine(below=0.01, resolution=0.002)
    built = build_batch(H_BENCH, VIA, ZERO_BOUNDARY, "free")
    plain = coarse.clearance(built.coeffs, built.intervals)
    tight = coarse.clearance(built.coeffs, built.intervals, fine=fine)
    dense = np.array([dense_minimum(coarse, h, 4001) for h in H_BENCH])
    assert np.all(tight.certified <= dense + 1e-9)  # still a lower bound
    assert np.all(tight.certified >= plain.certified - 1e-12)  # bisection only tightens
    small = dense < 0.01
    assert small.any()
    assert np.all(dense[small] - tight.certified[small] <= 0.001 + 1e-6)
    # Not vacuous: the plain certificate is looser than a millimetre somewhere.
    assert np.any(dense[small] - plain.certified[small] > 0.001)


def test_the_planner_certificate_is_within_a_millimetre_below_its_margin_plus_a_centimetre():
    # TrajectoryProblem resolves finely near its own margin, whatever the margin: with 2 cm it
    # must pin down the candidates whose true clearance lies between 1 and 3 cm too.
    coarse = col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS, resolution=0.02)
    built = build_batch(H_BENCH, VIA, ZERO_BOUNDARY, "free")
    plain = coarse.clearance(built.coeffs, built.intervals).certified
    dense = np.array([dense_minimum(coarse, h, 4001) for h in H_BENCH])
    for margin in (0.0, 0.02):
        problem = hp.TrajectoryProblem(VIA, LIMITS, collision=coarse, margin=margin)
        certified = problem.certified_clearance(H_BENCH)
        assert np.all(certified <= dense + 1e-9)  # a lower bound
        near = dense < margin + 0.01
        assert near.any()
        assert np.all(dense[near] - certified[near] <= 0.001 + 1e-6)
        # The swarm's evaluation decides with the same certificate: feasible exactly where the
        # truth clears the margin by more than the millimetre (none lies within it here).
        assert not np.any((dense > margin) & (dense <= margin + 0.001))
        found = problem.evaluate(H_BENCH)
        np.testing.assert_array_equal(found.collision == 0, dense - 0.001 > margin)
    # Not vacuous: above 1 cm the plain certificate is looser than a millimetre.
    between = (dense > 0.01) & (dense < 0.03)
    assert between.any() and np.all(dense[between] - plain[between] > 0.001)


# --- THE certification test: a thin obstacle between the samples of a naive check -------------


def thin_obstacle(kind: str, point: np.ndarray) -> object:
    if kind == "sphere":
        return g.Sphere(0.002, point)
    # A plate 5 mm thick, tilted.
    return g.Box(
        [0.005, 0.04, 0.04], point, Rotation.from_euler("zyx", [0.4, 0.9, -0.3]).as_matrix()
    )


def test_wildly_overshooting_spline_is_still_certified(near_path_checker):
    # A tiny interval beside long ones makes the spline swing far out: the travel bound of a
    # span is hundreds of metres, more than the first grid's interval cap covers, so the
    # certificate rests on bisection there.
    checker = near_path_checker
    H = np.array([[0.05, 5.0, 0.05, 5.0, 0.05], [0.05, 0.05, 5.0, 0.05, 0.05]])
    built = build_batch(H, VIA, ZERO_BOUNDARY, "free")
    travel = certificate.travel_bound(built.coeffs, checker.lever_arms).max(axis=1)
    assert np.all(
        travel > certificate._FIRST_GRID * certificate._FIRST_GRID_MAX * checker.resolution
    )
    full = checker.clearance(built.coeffs, built.intervals)
    stop = checker.clearance(built.coeffs, built.intervals, stop_above=0.0)
    dense = np.array([dense_minimum(checker, h, 4001) for h in H])
    assert np.all(full.certified <= dense + 1e-9)
    assert np.all(full.certified >= dense - RESOLUTION)
    assert np.all(stop.certified <= dense + 1e-9)
    # Both collide: the stopped search must say so too.
    assert np.all(dense < 0) and np.all(stop.certified <= 0.0)


@pytest.mark.parametrize("kind", ["sphere", "plate"])
def test_thin_obstacle_missed_by_fixed_rate_sampling_is_caught(kind):
    # Lopsided intervals: the naive midpoints are no simple fraction of the spline's spans, so
    # they do not coincide with the checker's own first grid.
    h = np.array([0.7, 2.3, 3.1, 1.9, 0.9])
    spline = hp.ViaPointSpline(VIA, h)
    t_naive = np.linspace(0.0, spline.duration, 20)  # a fixed-rate check, ~2.4 Hz here
    must_clear = np.concatenate([t_naive, spline.via_times])
    mids = 0.5 * (t_naive[:-1] + t_naive[1:])
    # Where the arm moves fastest, a link is far from where it is at the naive samples.
    mids = mids[np.argsort(-np.linalg.norm(spline(mids, 1), axis=1))[:5]]
    # Candidates: just inside a corner of a link box halfway between two naive samples. Keep the
    # one the naive check finds clearest, so the miss is not a near-miss of the naive check.
    best_naive, placement = 0.0, None
    for t_mid in mids:
        fk = ROBOT.forward_kinematics(spline(t_mid))
        for box in LINKS:
            centre = (fk[box.joint] @ box.placement)[:3, 3]
            for corner in box.corners(fk[box.joint]):
                point = centre + 0.95 * (corner - centre)
                checker = col.CollisionChecker(ROBOT, [thin_obstacle(kind, point)], LINKS)
                naive = checker.distances(spline(must_clear)).distance.min()
                if naive > best_naive:
                    best_naive, placement = naive, (t_mid, checker)
    assert placement is not None, "no placement between the naive samples was found"
    assert best_naive > 0.02
    t_mid, checker = placement
    # The naive check: every sample is clear.
    naive = checker.distances(spline(t_naive)).distance
    assert np.all(naive > 0)
    # The truth: the arm passes through the obstacle.
    assert checker.distances(spline([t_mid])).distance[0] < 0
    assert dense_minimum(checker, h, 4001) < 0
    # The certificate is not fooled, neither fully refined nor stopped at the margin 0.
    built = build_batch(h[None, :], VIA, ZERO_BOUNDARY, "free")
    assert checker.clearance(built.coeffs, built.intervals).certified[0] <= 0
    assert checker.clearance(built.coeffs, built.intervals, stop_above=0.0).certified[0] <= 0
    # Nor is the problem the swarm optimises: the candidate is infeasible.
    problem = hp.TrajectoryProblem(VIA, LIMITS, collision=checker, margin=0.0)
    evaluation = problem.evaluate(h[None, :])
    assert evaluation.collision[0] >= 1.0 and evaluation.violation[0] >= 1.0


def test_every_placement_missed_by_fixed_rate_sampling_is_caught():
    # The sweep behind the test above: every small sphere just inside a corner of a link box at
    # any naive midpoint that the naive check reports clear collides (by construction, at that
    # midpoint) and must be certified as colliding, also when refinement stops at margin 0.
    h = np.array([0.7, 2.3, 3.1, 1.9, 0.9])
    spline = hp.ViaPointSpline(VIA, h)
    built = build_batch(h[None, :], VIA, ZERO_BOUNDARY, "free")
    t_naive = np.linspace(0.0, spline.duration, 20)
    Q_naive = spline(t_naive)
    missed = 0
    for t_mid in 0.5 * (t_naive[:-1] + t_naive[1:]):
        fk = ROBOT.forward_kinematics(spline(t_mid))
        for box in LINKS[1:]:  # the shoulder box barely moves: a corner of it is never missed
            centre = (fk[box.joint] @ box.placement)[:3, 3]
            for corner in box.corners(fk[box.joint]):
                sphere = g.Sphere(0.001, centre + 0.97 * (corner - centre))
                checker = col.CollisionChecker(ROBOT, [sphere], LINKS, resolution=RESOLUTION)
                if checker.distances(Q_naive).distance.min() <= 0:
                    continue
                missed += 1
                assert checker.distances(spline([t_mid])).distance[0] < 0
                for stop in (np.inf, 0.0):
                    clear = checker.clearance(built.coeffs, built.intervals, stop_above=stop)
                    assert clear.certified[0] <= 0, (t_mid, box.name, stop)
    assert missed >= 20


# --- stopping once the margin is cleared -------------------------------------------------------


def test_stop_above_decides_like_the_full_refinement_with_fewer_samples(near_path_checker):
    checker = near_path_checker
    margin = 0.02
    rng = np.random.default_rng(6)
    H = np.exp(rng.uniform(np.log(0.05), np.log(5.0), (30, 5)))
    built = build_batch(H, VIA, ZERO_BOUNDARY, "free")
    full = checker.clearance(built.coeffs, built.intervals)
    stop = checker.clearance(built.coeffs, built.intervals, stop_above=margin)
    clearly = np.abs(full.certified - margin) > RESOLUTION
    assert clearly.sum() >= 20
    assert np.any(full.certified[clearly] > margin) and np.any(full.certified[clearly] < margin)
    np.testing.assert_array_equal(
        stop.certified[clearly] > margin, full.certified[clearly] > margin
    )
    # Still a lower bound of the distance along the motion: below the sampled distances of the
    # full refinement and of an independent dense sampling.
    assert np.all(stop.certified <= full.sampled + 1e-12)
    dense = np.array([dense_minimum(checker, h, 501) for h in H])
    assert np.all(stop.certified <= dense + 1e-12)
    assert np.all(stop.samples <= full.samples)
    assert stop.samples.sum() < full.samples.sum()
    # A per-trajectory stop level equal to the scalar one changes nothing.
    per = checker.clearance(built.coeffs, built.intervals, stop_above=np.full(len(H), margin))
    np.testing.assert_array_equal(per.certified, stop.certified)


# --- the planner with obstacles ----------------------------------------------------------------


def first_touched_via(parts, margin: float = 0.0) -> int | None:
    brute = brute_force(ROBOT, LINKS, parts, VIA).reshape(len(VIA), -1).min(axis=1)
    bad = np.flatnonzero(brute <= margin)
    return int(bad[0]) if bad.size else None


@pytest.mark.parametrize("k", range(len(VIA)))
def test_obstacle_on_a_via_configuration_is_rejected(k):
    kind = {0: "start", len(VIA) - 1: "end"}.get(k, "via")
    fk = ROBOT.forward_kinematics(VIA[k])
    # A point inside a link box of via[k] (its centre, or near a corner) that no earlier via
    # configuration touches, so via[k] is the first one in collision.
    candidates = []
    for box in LINKS:
        centre = (fk[box.joint] @ box.placement)[:3, 3]
        candidates.append(centre)
        candidates.extend(centre + 0.7 * (box.corners(fk[box.joint]) - centre))
    sphere = next(
        (s for s in (g.Sphere(0.01, c) for c in candidates) if first_touched_via([s]) == k), None
    )
    assert sphere is not None
    config = hp.PlannerConfig(swarm=SMALL_SWARM)
    with pytest.raises(InvalidInput, match=rf"{kind} configuration via\[{k}\]"):
        hp.plan(VIA, [sphere], limits=LIMITS, config=config)


def test_via_configuration_closer_than_the_margin_is_rejected():
    sphere = g.Sphere(0.03, [-0.133, -0.869, 0.934])
    assert first_touched_via([sphere]) is None
    margin = 0.8
    k = first_touched_via([sphere], margin)
    assert k is not None
    checker = col.CollisionChecker(ROBOT, [sphere], LINKS)
    with pytest.raises(InvalidInput, match=rf"via\[{k}\] \(margin 0.8 m\)"):
        hp.TrajectoryProblem(VIA, LIMITS, collision=checker, margin=margin)
    hp.TrajectoryProblem(VIA, LIMITS, collision=checker, margin=0.0)  # accepted without margin


@pytest.fixture(scope="module")
def near_path_plan() -> hp.PlanResult:
    config = hp.PlannerConfig(swarm=SMALL_SWARM, seed=1, margin=0.01)
    return hp.plan(VIA, [NEAR_PATH], limits=LIMITS, config=config)


def test_plan_front_is_collision_free_under_a_dense_check(near_path_plan):
    result = near_path_plan
    margin = result.config.margin
    checker = col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS)
    front = result.front
    assert result.success
    feasible = front.violation == 0
    assert feasible.any()
    dense = np.array([dense_minimum(checker, h, 1001) for h in front.intervals])
    assert np.all(dense[feasible] > margin)
    # The reported clearance is a certified lower bound for every member, feasible or not.
    assert np.all(front.clearance <= dense + 1e-9)
    assert np.all(front.clearance[feasible] > margin)
    # A member below the margin carries the collision term (>= 1) in its violation.
    assert np.all(front.violation[front.clearance <= margin] >= 1.0)
    assert result.clearance == front.clearance[result.selected]


def test_obstacle_matters_for_the_benchmark():
    # Without it the planner's fronts are not constrained by the cube: some paths hit it.
    checker = col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS)
    rng = np.random.default_rng(7)
    H = np.exp(rng.uniform(np.log(0.05), np.log(5.0), (20, 5)))
    built = build_batch(H, VIA, ZERO_BOUNDARY, "free")
    certified = checker.clearance(built.coeffs, built.intervals).certified
    assert np.any(certified <= 0) and np.any(certified > 0.01)


def test_unattainable_margin_gives_no_collision_free_trajectory():
    sphere = g.Sphere(0.03, [-0.133, -0.869, 0.934])
    via_distance = brute_force(ROBOT, LINKS, [sphere], VIA).min()
    # Every path passes the via configurations, where the margin is met; in between, every
    # interval vector tried (random and all 32 corners of the box of bounds) comes within
    # 0.65 m of the sphere.
    margin = float(via_distance) - 0.01
    assert margin > 0.65
    config = hp.PlannerConfig(swarm=SMALL_SWARM, seed=2, margin=margin)
    result = hp.plan(VIA, [sphere], limits=LIMITS, config=config)
    assert not result.success and result.status is hp.PlanStatus.COLLIDING
    assert "no collision-free trajectory" in result.message
    assert np.all(result.front.violation >= 1.0)
    assert np.all(result.front.clearance <= margin)
    assert result.clearance == result.front.clearance[result.selected]


# --- invalid input -----------------------------------------------------------------------------


@pytest.mark.parametrize("resolution", [0.0, -0.01, np.nan, np.inf, 1e-9, "0.02", True])
def test_checker_rejects_bad_resolution(resolution):
    with pytest.raises(InvalidInput, match=r"resolution must be a finite number >= 0.0001"):
        col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS, resolution=resolution)


@pytest.mark.parametrize(
    "links",
    [
        (*LINKS, LinkBox("beyond", 6, [0.05, 0.05, 0.05])),
        (LINKS[0], g.Box([0.1, 0.1, 0.1])),
    ],
    ids=["joint-out-of-range", "not-a-linkbox"],
)
def test_checker_rejects_bad_links(links):
    with pytest.raises(InvalidInput, match=r"links\[\d\] must be a LinkBox on a joint in 0\.\.5"):
        col.CollisionChecker(ROBOT, [NEAR_PATH], links)


def test_distances_reject_wrong_shapes():
    checker = col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS)
    with pytest.raises(InvalidInput, match=r"Q must have shape \(k, 6\)"):
        checker.distances(VIA[:, :5])
    with pytest.raises(InvalidInput, match=r"Q must have shape \(k, 6\)"):
        checker.distances(VIA[0])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"margin": -1.0},
        {"margin": np.nan},
        {"margin": np.inf},
        {"margin": "0.01"},
        {"collision_resolution": 0.0},
        {"collision_resolution": -0.01},
        {"collision_resolution": np.nan},
        {"collision_resolution": 1e-9},  # a 10-particle swarm took minutes to certify
        {"collision_resolution": True},
    ],
)
def test_planner_config_rejects_bad_collision_settings(kwargs):
    name, value = next(iter(kwargs.items()))
    with pytest.raises(InvalidInput, match=rf"{name} must be a finite number >= .*\(metres\), got"):
        hp.PlannerConfig(**kwargs)


def test_problem_rejects_negative_margin():
    checker = col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS)
    with pytest.raises(InvalidInput, match="margin must be a distance >= 0"):
        hp.TrajectoryProblem(VIA, LIMITS, collision=checker, margin=-0.1)


# --- library bugs found while writing these tests, now fixed ----------------------------------


def test_unbounded_prismatic_stroke_is_rejected():
    model = pin.Model()  # joint limits left at pinocchio's defaults
    jid = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "turn")
    model.addJoint(jid, pin.JointModelPX(), pin.SE3(np.eye(3), np.array([0.1, 0, 0])), "slide")
    robot = hp.Robot(model, "slider")
    links = (LinkBox("carriage", 1, [0.05, 0.05, 0.05]),)
    # Not calling clearance(): it does not terminate.
    with pytest.raises(InvalidInput, match="slide"):
        col.CollisionChecker(robot, [g.Sphere(0.05, [0.5, 0.0, 0.0])], links)


def test_distances_of_an_empty_batch_are_empty():
    checker = col.CollisionChecker(ROBOT, [NEAR_PATH], LINKS)
    found = checker.distances(np.zeros((0, ROBOT.dof)))
    assert found.distance.shape == (0,) and found.point_link.shape == (0, 3)


def test_a_pair_distance_depends_on_its_configuration_alone():
    # Each GJK call starts afresh: a batch, its reverse and its configurations one by one give
    # the same bits (so a batch split over workers cannot change a certificate), and the pairs
    # coal solves agree with the precise solve to GJK's tolerance.
    scene = list(paper.obstacle_scene("c")[1])
    checker = col.CollisionChecker(ROBOT, scene, LINKS, self_collision=True)
    Q = random_configurations(ROBOT, np.random.default_rng(7), 40)
    frames = checker.link_frames(Q)
    k = Q.shape[0]
    value, calls = checker.pair_distances(frames, np.full(k, np.inf), closest_only=False)
    assert calls.sum() > k
    back = k - 1 - np.arange(k)
    reversed_value, _ = checker.pair_distances(
        (frames[0][back], frames[1][back]), np.full(k, np.inf), closest_only=False
    )
    assert np.array_equal(reversed_value[back], value)
    for i in range(0, k, 7):
        one, _ = checker.pair_distances(
            (frames[0][i : i + 1], frames[1][i : i + 1]), np.full(1, np.inf), closest_only=False
        )
        assert np.array_equal(one[0], value[i])
    n_parts = len(checker.parts)
    for i, p in zip(*np.nonzero(value[:, : len(LINKS) * n_parts] < 0.3)):
        precise = checker.pair(Q[i], int(p // n_parts), int(p % n_parts)).distance
        assert abs(precise - value[i, p]) < 1e-5


def test_via_rejection_names_the_obstacle_by_its_index_in_the_input():
    far = g.Union([g.Sphere(0.01, [5.0, 5.0, 5.0]), g.Sphere(0.01, [6.0, 6.0, 6.0])])
    touching = g.Sphere(0.01, [0.0, 0.0, 0.0])  # inside the shoulder box in every configuration
    with pytest.raises(InvalidInput, match=r"obstacle 1\b"):
        hp.plan(VIA, [far, touching], limits=LIMITS, config=hp.PlannerConfig(swarm=SMALL_SWARM))


# --- self-collision (an option, off by default) -------------------------------------------------


def test_self_collision_is_off_by_default_and_certified_when_on():
    far = g.Sphere(0.05, [2.0, 2.0, 2.0])  # never near the arm: only self-collision matters
    plain = col.CollisionChecker(ROBOT, [far], LINKS)
    guarded = col.CollisionChecker(ROBOT, [far], LINKS, self_collision=True)
    assert plain.self_pairs == []
    # Neighbouring boxes along the chain are never paired.
    assert all(b - a >= 2 for a, b in guarded.self_pairs) and guarded.self_pairs
    rng = np.random.default_rng(11)
    H = rng.uniform(0.3, 3.0, size=(6, 5))
    via = paper.via().copy()
    via[1, 2] = np.deg2rad(50.0)  # the forearm folds close to the upper arm near via 1
    built = build_batch(H, via, np.zeros((2, 3, 6)), "free")
    found = guarded.clearance(built.coeffs, built.intervals)

    def both(Q: np.ndarray) -> np.ndarray:
        return np.minimum(guarded.distances(Q).distance, 0.5 * guarded.self_distances(Q))

    for i, h in enumerate(H):
        dense = dense_minimum(guarded, h, 2001, via=via, measure=both)
        assert found.certified[i] <= dense + 1e-9
        assert found.certified[i] >= dense - guarded.resolution
    assert plain.self_distances(via).tolist() == [np.inf] * len(via)


def test_via_in_self_collision_is_rejected():
    via = paper.via().copy()
    via[2, 2] = np.deg2rad(90.0)  # the forearm folded onto the upper arm
    checker = col.CollisionChecker(
        ROBOT, [g.Sphere(0.05, [2.0, 2.0, 2.0])], LINKS, self_collision=True
    )
    assert checker.self_distances(via[2:3])[0] <= 0  # folded onto itself: a real self-collision
    with pytest.raises(InvalidInput, match=r"via\[\d\].*self-collision"):
        hp.TrajectoryProblem(via, LIMITS, collision=checker)


def test_box_obstacles_bracket_from_their_own_side():
    # A table wider than the arm's reach and a small tilted box, against a brute-force coal loop:
    # the bracket holds the exact (signed) distance, also where a link box dips into the table,
    # and is far narrower than the table's bounding sphere alone would give (1.2 m wide).
    rng = np.random.default_rng(21)
    table = g.Box([1.6, 1.6, 0.04], [0.2, 0.1, -0.35])
    small = g.Box([0.08, 0.05, 0.1], [0.4, 0.3, 0.2], rot(rng))
    checker = col.CollisionChecker(ROBOT, [table, small], LINKS)
    Q = random_configurations(ROBOT, rng, 200)
    lower, upper = checker.bound_pairs(checker.link_frames(Q))
    exact = brute_force(ROBOT, LINKS, [table, small], Q).reshape(len(Q), -1)
    assert np.all(lower <= exact + 2e-6) and np.all(upper >= exact - 2e-6)
    assert np.any(exact < 0)  # some configurations put a link into the table
    width = (upper - lower).reshape(len(Q), len(LINKS), 2)[..., 0]
    outer = np.linalg.norm([0.8, 0.8, 0.02])
    assert np.median(width) < 0.3 * outer


def test_box_obstacles_separating_gap_bounds_coal_from_below_and_is_exact_face_to_face():
    # Random link boxes near a tilted box obstacle, against coal's box-box distance; then a
    # hand-worked case: two axis-aligned boxes side by side, 3 cm apart along x.
    rng = np.random.default_rng(8)
    obstacle = g.Box([0.1, 0.06, 0.12], [0.3, -0.2, 0.4], rot(rng))
    bounds = PairBounds(LINKS, [obstacle], [])
    k = 300
    rotations = Rotation.random(k * len(LINKS), random_state=11).as_matrix()
    rotations = rotations.reshape(k, len(LINKS), 3, 3)
    centres = obstacle.center + rng.uniform(-0.4, 0.4, (k, len(LINKS), 3))
    link = np.tile(np.arange(len(LINKS)), k)
    flat = bounds._separating_gap(
        rotations.reshape(-1, 3, 3), centres.reshape(-1, 3), link, np.zeros(link.size, int)
    )
    gap = flat.reshape(k, len(LINKS))
    apart = np.isfinite(gap)
    assert apart.mean() > 0.5
    exact = np.empty((k, len(LINKS)))
    shape = coal.Box(*obstacle.size)
    place = coal.Transform3s(obstacle.rotation, obstacle.center)
    for i in range(k):
        for b, box in enumerate(LINKS):
            result = coal.DistanceResult()
            exact[i, b] = coal.distance(
                coal.Box(*(2 * box.half_extents)),
                coal.Transform3s(rotations[i, b], centres[i, b]),
                shape,
                place,
                coal.DistanceRequest(),
                result,
            )
    assert np.all(gap[apart] <= exact[apart] + 1e-9)
    # Tight for the pairs within 10 cm: within 1 cm of coal in the median (the bounding
    # sphere's bound alone was 1.6 cm short on scene (c)), and the bracket takes it.
    near = apart & (exact < 0.1)
    lower = bounds((rotations, centres))[0]  # the bracket takes the larger of its bounds
    assert np.all(lower[near] >= gap[near])
    assert np.median(exact[near] - gap[near]) < 0.01
    # Face to face: the gap is the distance.
    side = g.Box([0.1, 0.1, 0.1], [0.0, 0.0, 0.0])
    link = LinkBox("l", 0, [0.02, 0.03, 0.04])
    pair = PairBounds([link], [side], [])
    at = np.array([[[0.05 + 0.03 + 0.02, 0.01, -0.02]]])
    got = pair._separating_gap(np.eye(3)[None], at[0], np.array([0]), np.array([0]))
    np.testing.assert_allclose(got[0], 0.03, rtol=0, atol=1e-15)


# --- many obstacles: the k-d tree broad phase -------------------------------------------------


def many_obstacles(rng: np.random.Generator, count: int) -> list:
    """Spheres, boxes and cylinders of 1-5 cm scattered through the PUMA 560's workspace."""
    out = []
    for i in range(count):
        centre = rng.uniform([-0.9, -0.9, -0.6], [0.9, 0.9, 0.9])
        size = rng.uniform(0.01, 0.05)
        if i % 3 == 0:
            out.append(g.Sphere(size, centre))
        elif i % 3 == 1:
            out.append(g.Box(rng.uniform(0.01, 0.1, 3), centre, rot(rng)))
        else:
            out.append(g.Cylinder(size, 2 * size, centre, rot(rng)))
    return out


def test_tree_broad_phase_brackets_every_pair_and_keeps_the_distances(monkeypatch):
    from hybridplan.collision import broadphase

    rng = np.random.default_rng(11)
    obstacles = many_obstacles(rng, 300)
    tree = col.CollisionChecker(ROBOT, obstacles, LINKS)
    assert tree._bounds.tree is not None
    monkeypatch.setattr(broadphase, "TREE_FROM", 10_000)
    dense = col.CollisionChecker(ROBOT, obstacles, LINKS)
    assert dense._bounds.tree is None
    Q = random_configurations(ROBOT, rng, 200)
    frames = tree.link_frames(Q)
    lower, upper = tree.bound_pairs(frames)
    exact, _ = dense.pair_distances(frames, np.full(len(Q), np.inf), closest_only=False)
    # Every pair's bracket holds the exact distance (GJK on every pair of the dense checker, to
    # its default tolerance of 1e-6 m).
    assert np.all(lower <= exact + 2e-6) and np.all(upper >= exact - 2e-6)
    # The bracket is exact-width only for the nearest obstacles: most pairs are left loose.
    assert np.mean(np.isinf(upper)) > 0.75
    # The minimum distance per configuration, and where, are those of the dense checker.
    a, b = tree.distances(Q), dense.distances(Q)
    np.testing.assert_allclose(a.distance, b.distance, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.link, b.link)
    np.testing.assert_array_equal(a.obstacle, b.obstacle)
    # So is the certified clearance of whole trajectories (both lower bounds of the truth).
    built = build_batch(H_BENCH, VIA, ZERO_BOUNDARY, "free")
    for stop in (np.inf, 0.0):
        got = tree.clearance(built.coeffs, built.intervals, stop_above=stop).certified
        ref = dense.clearance(built.coeffs, built.intervals, stop_above=stop).certified
        assert np.all((got > 0) == (ref > 0))
        if np.isinf(stop):
            dense_min = np.array([dense_minimum(dense, h, 2001) for h in H_BENCH])
            assert np.all(got <= dense_min + 1e-9)
            assert np.all(got >= dense_min - dense.resolution)


def test_pair_profiles_samples_within_the_spacing_and_exact_below_the_cap(near_path_checker):
    checker = near_path_checker
    built = build_batch(H_BENCH[:1], VIA, ZERO_BOUNDARY, "free")
    spacing, cap = 0.005, 0.05
    found = checker.pair_profiles(built.coeffs[0], spacing, cap)
    # Independent: every box corner moves at most the spacing between consecutive samples
    # (dense sampling between them), and the samples cover the motion end to end.
    n = found.x.size
    assert (found.span[0], found.x[0]) == (0, 0.0) and found.x[-1] == 1.0
    travel = 0.0
    for i in range(n - 1):
        if found.span[i + 1] == found.span[i]:
            xs = np.linspace(found.x[i], found.x[i + 1], 25)
            spans = np.full(xs.size, found.span[i])
        else:  # the last sample of a span and the first of the next
            assert found.x[i + 1] == 0.0 and found.span[i + 1] == found.span[i] + 1
            xs = np.linspace(found.x[i], 1.0, 25)
            spans = np.full(xs.size, found.span[i])
        Q = certificate.positions(built.coeffs, np.zeros(xs.size, int), spans, xs)
        fk = [ROBOT.forward_kinematics(q) for q in Q]
        for box in LINKS:
            corners = np.array([box.corners(f[box.joint]) for f in fk])
            path = np.linalg.norm(np.diff(corners, axis=0), axis=2).sum(axis=0).max()
            assert path <= spacing * (1 + 1e-9)
            travel = max(travel, path)
    assert travel > 0.3 * spacing  # not vacuously dense
    # Exact where below the cap: the checker's own distances at the sampled configurations.
    Q = certificate.positions(built.coeffs, np.zeros(n, int), found.span, found.x)
    low = found.distance.min(axis=(1, 2)) < cap
    assert low.any()
    np.testing.assert_allclose(
        found.distance.min(axis=(1, 2))[low], checker.distances(Q[low]).distance, atol=2e-6
    )
