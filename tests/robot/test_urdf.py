"""URDF robots: link boxes from the collision elements, the UR5, a scenario planned end to end."""

from __future__ import annotations

import json
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

import hybridplan as hp
from hybridplan.collision import CollisionChecker
from hybridplan.errors import InvalidInput
from hybridplan.io import export
from hybridplan.io.scenario import load_scenario
from hybridplan.robot import ARMS, example_robot, ur5
from hybridplan.robot.catalogue import arm_files, example_robot_data
from hybridplan.robot.urdf import CUT, enclosing_box, rounded_core, urdf_link_boxes

SCENARIO = "examples/scenarios/ur5_obstacles.toml"

URDF = """<?xml version="1.0"?>
<robot name="prims">
  <link name="base"/>
  <link name="a">
    <collision><origin xyz="0.1 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>
  </link>
  <link name="b">
    <collision><origin xyz="0.05 0.02 0" rpy="0.3 0 0.2"/>
      <geometry><box size="0.1 0.04 0.02"/></geometry></collision>
    <collision><origin xyz="0.12 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def inside(points: np.ndarray, box: hp.LinkBox, tol: float = 1e-9) -> bool:
    """Every point inside the box (its half extents in its frame) and, for a box with rounded
    edges, within its radius of its core."""
    local = np.abs((points - box.placement[:3, 3]) @ box.placement[:3, :3])
    ok = np.all(local <= box.half_extents + tol, axis=1)
    if box.core is not None:
        excess = np.maximum(local - box.core, 0.0)
        ok &= np.linalg.norm(excess, axis=1) <= box.radius + tol
    return bool(np.all(ok))


def test_enclosing_box_contains_its_points_and_beats_the_aligned_box():
    rng = np.random.default_rng(0)
    for _ in range(20):
        R = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        points = (rng.uniform(-1, 1, (200, 3)) * [0.3, 0.05, 0.02]) @ R.T + rng.normal(0, 1, 3)
        half, pose = enclosing_box(points)
        box = hp.LinkBox("b", 0, half, pose)
        assert inside(points, box)
        aligned = 0.5 * np.ptp(points, axis=0)
        assert np.prod(half) <= np.prod(aligned) * (1 + 1e-12)
        np.testing.assert_allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-12)
    with pytest.raises(InvalidInput, match="shape"):
        enclosing_box(np.zeros((0, 3)))


def test_rounded_core_holds_its_balls_and_cuts_the_corners():
    rng = np.random.default_rng(3)
    kept = 0
    for trial in range(12):
        R = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        # Round clouds (normal draws) leave the corners of their box empty.
        centres = (rng.normal(size=(150, 3)) * [0.2, 0.06, 0.03]) @ R.T + rng.normal(0, 1, 3)
        radii = np.zeros(150) if trial % 2 else rng.uniform(0.0, 0.02, 150)
        half, pose = enclosing_box(centres)
        half = half + radii.max()  # the box holds the balls
        core, radius = rounded_core(centres, half, pose, radii)
        if core is None:
            continue
        kept += 1
        # Every ball inside the rounded box: its centre within (radius - its own) of the core.
        local = (centres - pose[:3, 3]) @ pose[:3, :3]
        gap = np.linalg.norm(np.maximum(np.abs(local) - core, 0.0), axis=1)
        assert np.all(gap + radii <= radius + 1e-12)
        assert np.all(core <= half)
        # It cuts each corner of the box by at least CUT.
        assert np.linalg.norm(np.maximum(half - core, 0.0)) - radius >= CUT
    assert kept >= 10


def test_rounded_core_of_a_sphere_a_capsule_and_a_box():
    rng = np.random.default_rng(4)
    u = rng.normal(size=(400, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    # Points on a sphere of radius 0.1 m in its cube: the ball itself, cutting each corner of
    # the cube by (sqrt(3) - 1) 0.1 m.
    pose = np.eye(4)
    pose[:3, 3] = [0.3, -0.2, 0.5]
    core, radius = rounded_core(0.1 * u + pose[:3, 3], np.full(3, 0.1), pose)
    assert np.all(core < 2e-3) and 0.1 - 1e-5 <= radius <= 0.1 + 2e-3
    # A capsule (two balls of 0.05 m, 0.3 m apart along x) in its box is itself, to 0.5 mm
    # (at the optimum the balls touch the surface, where Ipopt converges slowly).
    ends = np.array([[-0.15, 0, 0], [0.15, 0, 0.0]])
    core, radius = rounded_core(ends, [0.2, 0.05, 0.05], np.eye(4), np.full(2, 0.05))
    assert 0.05 <= radius < 0.05 + 5e-4 and abs(np.sum(core) - 0.15) < 5e-4
    # A box's own corners leave nothing to cut.
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    assert rounded_core(corners * [0.2, 0.1, 0.05], [0.2, 0.1, 0.05], np.eye(4)) == (None, 0.0)
    with pytest.raises(InvalidInput, match="shape"):
        rounded_core(np.zeros((0, 3)), np.ones(3), np.eye(4))
    with pytest.raises(InvalidInput, match="radii"):
        rounded_core(np.zeros((2, 3)), np.ones(3), np.eye(4), [-1.0, 0.0])
    with pytest.raises(InvalidInput, match="half must be 3 positive numbers"):
        rounded_core(np.zeros((2, 3)), [1.0, 0.0, 1.0], np.eye(4))


@pytest.mark.parametrize("geometry", ["boxes", "rounded"])
def test_primitive_collision_elements_are_enclosed(tmp_path, geometry):
    path = tmp_path / "prims.urdf"
    path.write_text(URDF)
    robot = hp.Robot.from_urdf(path)
    boxes = urdf_link_boxes(robot, path, geometry=geometry)
    assert [b.joint for b in boxes] == [0, 1, 1]
    # Surface points of each element, computed here from the URDF's numbers, in joint frames.
    rng = np.random.default_rng(1)
    u = rng.normal(size=(2000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    angle = rng.uniform(0, 2 * np.pi, 2000)
    along = rng.uniform(-0.1, 0.1, 2000)
    cylinder = np.stack([0.03 * np.cos(angle), 0.03 * np.sin(angle), along], axis=1)
    R = pin.rpy.rpyToMatrix(0, 1.5707963, 0)
    assert inside(cylinder @ R.T + [0.1, 0, 0], boxes[0])
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    box_points = corners * [0.05, 0.02, 0.01] @ pin.rpy.rpyToMatrix(0.3, 0, 0.2).T
    assert inside(box_points + [0.05, 0.02, 0], boxes[1])
    assert inside(0.025 * u + [0.12, 0, 0], boxes[2])
    # Tight: a box is no larger than its element's own bounding box in any direction.
    assert np.all(boxes[2].half_extents <= 0.025 + 1e-9)
    if geometry == "rounded":
        # The cylinder's and the sphere's boxes lose their corners; the box element's stays.
        for box in (boxes[0], boxes[2]):
            corner = box.placement[:3, :3] @ box.half_extents + box.placement[:3, 3]
            assert box.core is not None and not inside(corner[None], box)
        assert boxes[1].core is None
    else:
        assert all(b.core is None for b in boxes)
    with pytest.raises(InvalidInput, match="geometry must be one of"):
        urdf_link_boxes(robot, path, geometry="hulls")


def test_a_urdf_robot_carries_its_boxes_only_when_asked(tmp_path):
    path = tmp_path / "prims.urdf"
    path.write_text(URDF)
    assert hp.Robot.from_urdf(path).links == ()  # kinematic only by default
    robot = hp.Robot.from_urdf(path, collision=True)
    expected = urdf_link_boxes(hp.Robot.from_urdf(path), path)
    assert [b.name for b in robot.links] == [b.name for b in expected]
    for box, other in zip(robot.links, expected):
        np.testing.assert_array_equal(box.half_extents, other.half_extents)
        np.testing.assert_array_equal(box.placement, other.placement)
    with pytest.raises(InvalidInput, match="collision must be True or False"):
        hp.Robot.from_urdf(path, collision="yes")


@pytest.mark.parametrize("geometry", ["boxes", "rounded"])
@pytest.mark.parametrize("name", sorted(ARMS))
def test_catalogue_link_boxes_enclose_every_collision_mesh_vertex(name, geometry):
    robot = example_robot(name, geometry=geometry)
    boxes = robot.links
    urdf, _ = arm_files(name)
    # The URDF's own collision geometry on the same (locked) model, loaded here by Pinocchio.
    elements = pin.buildGeomFromUrdf(
        robot.model,
        str(urdf),
        pin.GeometryType.COLLISION,
        package_dirs=[str(example_robot_data())],
    )
    moving = [g for g in elements.geometryObjects if g.parentJoint > 0]
    assert len(moving) == len(boxes)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    for element, box in zip(moving, boxes):
        shape = element.geometry
        if isinstance(shape, coal.Box):  # the UR5's ee_link and the Panda's finger pads
            vertices = corners * np.asarray(shape.halfSide)
        elif isinstance(shape, coal.Cylinder):  # the z1's: its two rims, densely
            angle = np.linspace(0.0, 2.0 * np.pi, 721)
            rim = shape.radius * np.column_stack([np.cos(angle), np.sin(angle)])
            vertices = np.vstack(
                [np.column_stack([rim, np.full(angle.size, z)]) for z in (-1, 1)]
            ) * [1.0, 1.0, shape.halfLength]
        else:
            vertices = np.asarray(shape.vertices()) * element.meshScale
        M = element.placement.homogeneous
        assert inside(vertices @ M[:3, :3].T + M[:3, 3], box, tol=1e-7), box.name
        assert box.joint == element.parentJoint - 1
    if geometry == "rounded":  # the curved links lose their boxes' corners
        assert sum(b.core is not None for b in boxes) >= len(boxes) // 2


def test_the_catalogue_arms_load_whole():
    panda = example_robot("panda")
    # The fingers are locked: 7 joints, the finger boxes ride on the last one.
    assert panda.dof == 7 and panda.joint_names[-1] == "panda_joint7"
    assert {box.link for box in panda.links} >= {"panda_leftfinger", "panda_rightfinger"}
    assert frozenset({"panda_link0", "panda_link1"}) in panda.disabled_pairs
    kinova = example_robot("kinova")
    assert [j.continuous for j in kinova.joints] == [True, False, False, True, False, True]
    assert ur5().dof == 6 and ur5().name == "ur5"
    with pytest.raises(InvalidInput, match="unknown arm 'iiwa'.*panda"):
        example_robot("iiwa")


def test_ur5_scenario_plans_end_to_end_with_certified_clearance():
    scenario = load_scenario(SCENARIO)
    assert scenario.robot.name == "ur5" and scenario.obstacles
    checker = CollisionChecker(scenario.robot, scenario.obstacles)
    assert np.all(checker.distances(scenario.via).distance > 0)  # the scene is plannable
    config = hp.PlannerConfig(
        swarm=hp.SwarmConfig(size=20, iterations=8, repository=20),
        interval_bounds=scenario.config.interval_bounds,
        refine="none",
    )
    free = hp.plan(scenario.via, limits=scenario.limits, robot=scenario.robot, config=config)
    t = np.linspace(0, free.trajectory.duration, 1500)
    assert checker.distances(free.trajectory(t)).distance.min() < 0  # the obstacles matter
    result = hp.plan(
        scenario.via,
        scenario.obstacles,
        limits=scenario.limits,
        robot=scenario.robot,
        config=config,
    )
    assert result.success
    ok = np.flatnonzero(result.front.violation == 0)
    assert ok.size
    problem = hp.TrajectoryProblem(scenario.via, scenario.limits, config.interval_bounds)
    for i in ok[:: max(ok.size // 4, 1)]:
        spline = problem.spline(result.front.intervals[i])
        t = np.linspace(0, spline.duration, 3000)
        dense = checker.distances(spline(t)).distance.min()
        assert dense >= result.front.clearance[i] - 1e-12 >= -1e-12


PANDA_DEFAULT = np.array([0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398])  # its SRDF's


def test_panda_self_collision_at_its_standard_pose_needs_and_takes_its_srdf():
    via = np.array(
        [
            PANDA_DEFAULT,
            PANDA_DEFAULT + [0.8, 0.3, 0.0, 0.4, 0.0, -0.2, 0.0],
            PANDA_DEFAULT + [-0.6, 0.2, 0.3, 0.3, 0.2, 0.1, 0.0],
        ]
    )
    limits = hp.Limits([2.0] * 7, [8.0] * 7, [40.0] * 7)
    far = [hp.Sphere(0.05, [2.0, 2.0, 2.0])]
    swarm = hp.SwarmConfig(size=30, iterations=10, repository=30)
    config = hp.PlannerConfig(seed=0, self_collision=True, swarm=swarm)
    urdf, _ = arm_files("panda")
    plain = hp.Robot.from_urdf(
        urdf, [example_robot_data()], collision=True, lock={"panda_finger_joint1": 0.0}
    )
    # Without the SRDF, the boxes of links 5 and 7 overlap at the standard pose: refused, with
    # the boxes, the links and the way out named.
    with pytest.raises(InvalidInput, match=r"via\[0\] puts link boxes 'panda_link5_0'.*SRDF"):
        hp.plan(via, far, limits=limits, robot=plain, config=config)
    result = hp.plan(via, far, limits=limits, robot=example_robot("panda"), config=config)
    feasible = result.front.violation == 0
    assert feasible.any() and np.all(result.front.clearance[feasible] >= 0)


PANDA_SCENARIO = """
[scenario]
units = "deg"
[robot]
{robot}
[[via]]
q = {start}
[[via]]
q = {end}
[limits]
velocity = {velocity}
acceleration = {acceleration}
jerk = {jerk}
"""


def test_scenario_robot_lock_and_srdf(tmp_path):
    def load(robot: str, dof: int = 7) -> hp.Robot:
        path = tmp_path / "panda.toml"
        start = [0, -45, 0, -135, 0, 90, 45][:dof]
        end = [40, -30, 0, -120, 0, 90, 45][:dof]
        text = PANDA_SCENARIO.format(
            robot=robot,
            start=start,
            end=end,
            velocity=[100] * dof,
            acceleration=[300] * dof,
            jerk=[2000] * dof,
        )
        path.write_text(text)
        return load_scenario(path).robot

    opened = load('model = "panda"\nlock = { panda_finger_joint1 = 0.04 }')
    closed = load('model = "panda"')
    assert opened.dof == closed.dof == 7 and opened.disabled_pairs == closed.disabled_pairs
    # The finger link rides 0.04 m further out along the hand's y axis when opened.
    q = np.zeros(7)
    finger = [
        (r.model, r.model.createData(), r.model.getFrameId("panda_leftfinger"))
        for r in (opened, closed)
    ]
    where = []
    for model, data, frame in finger:
        pin.framesForwardKinematics(model, data, q)
        where.append(data.oMf[frame].translation.copy())
    assert np.linalg.norm(where[0] - where[1]) == pytest.approx(0.04, abs=1e-12)
    urdf, srdf = arm_files("panda")
    share = example_robot_data()
    # A URDF of one's own: lock in the file's units (deg) for a revolute joint.
    own = load(
        f'urdf = "{urdf}"\npackage_dirs = ["{share}"]\nsrdf = "{srdf}"\n'
        "lock = { panda_finger_joint1 = 0.0, panda_joint7 = 45 }",
        dof=6,
    )
    assert own.dof == 6 and own.joint_names[-1] == "panda_joint6" and own.disabled_pairs
    assert len(own.links) == len(closed.links)
    # Joint 7 locked at 45 deg: the hand's pose equals the 7-joint arm's at q7 = pi / 4.
    seven = closed.forward_kinematics(np.r_[np.zeros(6), np.pi / 4])[-1]
    np.testing.assert_allclose(own.forward_kinematics(np.zeros(6))[-1], seven, atol=1e-12)
    with pytest.raises(InvalidInput, match=r"robot\.lock\.panda_joint9: the URDF has no such"):
        load(f'urdf = "{urdf}"\nlock = {{ panda_joint9 = 0.0 }}')
    with pytest.raises(InvalidInput, match=r"robot\.srdf: file not found"):
        load(f'urdf = "{urdf}"\nsrdf = "missing.srdf"')


def coal_obstacle(part) -> tuple[object, coal.Transform3s]:
    """A coal shape and its pose from an obstacle's parameters."""
    if isinstance(part, hp.Sphere):
        return coal.Sphere(part.radius), coal.Transform3s(np.eye(3), np.asarray(part.center))
    assert isinstance(part, hp.Box)
    return coal.Box(*part.size), coal.Transform3s(part.rotation, np.asarray(part.center))


@pytest.mark.parametrize(
    ("name", "geometry"),
    [
        ("panda_table", "boxes"),
        ("xarm7_table", "boxes"),
        ("kinova_table", "boxes"),
        ("panda_table", "rounded"),
    ],
)
def test_real_arm_scenes_plan_certified_and_pass_an_independent_check(name, geometry, tmp_path):
    text = Path(f"examples/scenarios/{name}.toml").read_text()
    if geometry != "boxes":  # the same scene with its links' box edges rounded off
        text = text.replace("[robot]\n", f'[robot]\ngeometry = "{geometry}"\n', 1)
    (tmp_path / "scene.toml").write_text(text)
    scenario = load_scenario(tmp_path / "scene.toml")
    assert all((b.core is None) == (geometry == "boxes") for b in scenario.robot.links[:7])
    robot, limits = scenario.robot, scenario.limits
    swarm = hp.SwarmConfig(size=30, iterations=15, repository=30)
    config = hp.PlannerConfig(seed=0, swarm=swarm)
    result = hp.plan(**{**scenario.plan_arguments(), "config": config})
    assert result.success and np.all(result.front.clearance >= 0.0)
    # Strict JSON, a continuous joint's unbounded position limits as null.
    inputs = json.loads(json.dumps(export.result_dict(result), allow_nan=False))["inputs"]
    continuous = [j.continuous for j in robot.joints]
    assert inputs["joint_kinds"] == ["continuous" if c else "revolute" for c in continuous]
    assert [row == [None, None] for row in inputs["limits"]["position"]] == continuous
    # The CSV, read back, checked by finite differences: the via-points met, every derivative
    # within its limit (a difference quotient is an average of the derivative it stands for).
    rate = 1000.0
    csv_path = tmp_path / "trajectory.csv"
    export.write_csv(csv_path, result.trajectory, rate, "rad", robot.joint_names)
    rows = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    t, q = rows[:, 0], rows[:, 1 : 1 + robot.dof]
    via = scenario.via
    dt = 1.0 / rate
    np.testing.assert_allclose(np.diff(t)[:-1], dt, rtol=0, atol=1e-9)
    np.testing.assert_allclose(q[0], via[0], atol=1e-12)
    np.testing.assert_allclose(q[-1], via[-1], atol=1e-9)
    for target in via[1:-1]:  # passed within half a sample step at full speed
        assert np.abs(q - target).max(axis=1).min() <= 0.5 * dt * limits.velocity.max()
    uniform = slice(None, -1)  # the last step may be shorter than dt
    qd = np.diff(q[uniform], axis=0) / dt
    qdd = np.diff(q[uniform], 2, axis=0) / dt**2
    qddd = np.diff(q[uniform], 3, axis=0) / dt**3
    for value, limit in ((qd, limits.velocity), (qdd, limits.acceleration), (qddd, limits.jerk)):
        assert np.all(np.abs(value) <= limit * (1 + 1e-6) + 1e-9)
    assert np.abs(qd).max(axis=0).max() > 0.1 * limits.velocity.min()  # not a trivial motion
    # The clearance between the URDF's own collision meshes and the obstacles, densely sampled,
    # is never below the certified clearance of the boxes enclosing them.
    urdf, _ = arm_files(robot.name)
    geometry = pin.buildGeomFromUrdf(
        robot.model, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(example_robot_data())]
    )
    data, gdata = robot.model.createData(), geometry.createData()
    moving = [i for i, g in enumerate(geometry.geometryObjects) if g.parentJoint > 0]
    obstacles = [coal_obstacle(p) for p in scenario.obstacles]
    request, closest = coal.DistanceRequest(), np.inf
    for qk in result.trajectory(np.linspace(0.0, result.trajectory.duration, 400)):
        pin.updateGeometryPlacements(
            robot.model, data, geometry, gdata, robot.pinocchio_configuration(qk)
        )
        for i in moving:
            shape = geometry.geometryObjects[i].geometry
            pose = coal.Transform3s(gdata.oMg[i].rotation, gdata.oMg[i].translation)
            for obstacle, where in obstacles:
                found = coal.DistanceResult()
                coal.distance(shape, pose, obstacle, where, request, found)
                closest = min(closest, found.min_distance)
    assert closest >= result.clearance - 1e-9
    assert closest < 0.1  # the obstacles are in the way: the arm passes within 10 cm
