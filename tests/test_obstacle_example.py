"""The section 5.2 example runs, its scenes have the properties it claims, and the obstacle
figures draw what they promise.

Checks are of properties (files, artists, geometry of what is drawn, agreement with forward
kinematics and the collision checker), never of pixels or of numbers copied from a run.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import load_script

import hybridplan as hp
from hybridplan import paper, plotting
from hybridplan.collision import CollisionChecker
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
from hybridplan.plotting import workspace
from hybridplan.robot import puma560_link_boxes

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LIMITS = paper.limits()
ROBOT = hp.puma560()
LINKS = puma560_link_boxes()
FAST = hp.PlannerConfig(seed=1, swarm=hp.SwarmConfig(size=20, iterations=5, repository=20))


@pytest.fixture(scope="module")
def script():
    return load_script("paper_obstacles")


@pytest.fixture(scope="module")
def scene_a(script):
    scene = script.SCENES["a"]
    result = hp.plan(paper.via(), scene.obstacles, limits=LIMITS, config=FAST)
    free = hp.plan(paper.via(), limits=LIMITS, config=FAST)
    return scene, result, free


def _segments_3d(collection) -> list:
    # Line3DCollection keeps its world-coordinate segments privately (get_segments() returns
    # the 2-D projection, empty before the first draw); matplotlib has no public getter.
    return list(collection._segments3d)


def _artists(fig, gid: str, axis: int = 0) -> list:
    ax = fig.axes[axis]
    return [a for a in (*ax.lines, *ax.collections) if a.get_gid() == gid]


# ---------------------------------------------------------------------------- the example script


def test_paper_obstacles_runs_scene_a(tmp_path, capsys, script):
    out_dir = tmp_path / "figures"
    argv = ["--out", str(out_dir), "--swarm", "20", "--iterations", "5", "--repository", "20"]
    assert script.main([*argv, "--scenes", "a", "--refine", "selected"]) == 0
    for kind in ("path3d", "xyz", "joints", "clearance", "fronts_refined"):
        data = (out_dir / f"scene_a_{kind}.png").read_bytes()
        assert len(data) > len(PNG_SIGNATURE)
        assert data[:8] == PNG_SIGNATURE, kind
    assert not list(out_dir.glob("scene_b_*")), "only the requested scene is drawn"

    text = capsys.readouterr().out
    assert "Scene (a): one obstacle" in text
    assert "Scene (b)" not in text
    for line in (
        "verification of the scene design:",
        "obstacle-free optimum (T = ",
        "every obstacle cuts the free optimum's path:",
        "via configurations clear:",
        "planner: ",
        "duration range T (s)",
        "jerk index range S2 (deg/s^3)",
        "its certified clearance (mm)",
        "run time (s)",
        "Cost of avoiding the obstacles",
        "The paper gives no numbers for case (a)",
        "refinement: Ipopt, the selected member only (--refine selected",
        "scene_a_fronts_refined.png",
    ):
        assert line in text, line

    # The swarm's front against the refined one: the selected member alone is refined.
    comparison = text.split("Refinement of scene (a): the swarm's front and the hybrid", 1)[1]
    for row in ("hypervolume (s*rad/s^3)", "SP, normalised", "Delta, normalised"):
        assert row in comparison, row
    found = re.search(r"^\s*minimum time T \(s\)\s+(\S+)\s+(\S+)\s", comparison, re.MULTILINE)
    assert found and float(found[2]) <= float(found[1])
    for run in ("with the obstacles", "obstacle-free run"):
        assert re.search(rf"{run}: accepted [01] of 1 solve \(1 member\)", comparison), run

    assert script.main([*argv, "--scenes", "a", "--quiet", "--refine", "none"]) == 0
    assert capsys.readouterr().out == ""


def test_paper_obstacles_rejects_unknown_scene(tmp_path, script):
    with pytest.raises(SystemExit):
        script.main(["--out", str(tmp_path), "--scenes", "a,d"])


def test_scenes_are_designed_as_claimed(script):
    """Via configurations clear, and the obstacle-free optimum (default settings, as the scenes
    were designed) hits every obstacle of every scene."""
    free = {}
    for scene in script.SCENES.values():
        via = script._via(scene)
        assert len(scene.obstacles) == "abc".index(scene.key) + 1
        checker = CollisionChecker(ROBOT, scene.obstacles, LINKS)
        assert np.all(checker.distances(via).distance > 0.03), scene.key
        if scene.new_end not in free:
            free[scene.new_end] = hp.plan(via, limits=LIMITS).trajectory
        path = free[scene.new_end](np.linspace(0.0, free[scene.new_end].duration, 600))
        for obstacle in scene.obstacles:
            alone = CollisionChecker(ROBOT, [obstacle], LINKS)
            assert alone.distances(path).distance.min() < 0.0, (scene.key, obstacle)
    np.testing.assert_allclose(
        script._via(script.SCENES["c"])[-1], np.deg2rad(script.END_C_DEG), rtol=0, atol=0
    )


# ---------------------------------------------------------------------------- plotting


MIXED = [
    Sphere(0.05, (0.3, -0.3, 0.2)),
    Union(
        [
            Box((0.1, 0.2, 0.05), (-0.3, 0.2, 0.0)),
            Cylinder(
                0.04, 0.2, (0.0, 0.4, 0.3), rotation=np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
            ),
        ]
    ),
    Capsule(0.03, 0.1, (0.4, 0.4, -0.1)),
    ConvexHull([[0.5, 0, 0], [0.6, 0, 0], [0.5, 0.1, 0], [0.5, 0, 0.1]]),
]


def test_plot_path_3d_draws_paths_obstacles_and_arm(scene_a):
    _, result, free = scene_a
    pair = [(result.trajectory, "selected"), (free.trajectory, "free")]
    fig = plotting.plot_path_3d(ROBOT, LINKS, pair, MIXED, instants=4)
    assert len(_artists(fig, "obstacle")) == len(as_obstacles(MIXED)) == 5
    assert len(_artists(fig, "path")) == 2
    arms = _artists(fig, "arm")
    assert len(arms) == 4
    # 12 edges per link box plus the skeleton through base, joint origins and tool.
    assert len(_segments_3d(arms[0])) == 12 * len(LINKS) + ROBOT.dof + 1
    # The selected path is the tool frame's, and starts where forward kinematics puts it.
    path = _artists(fig, "path")[0]
    x, y, z = path.get_data_3d()
    start = ROBOT.forward_kinematics(paper.via()[0])[-1, :3, 3]
    np.testing.assert_allclose([x[0], y[0], z[0]], start, atol=1e-12)
    (via_marks,) = _artists(fig, "via-point")
    expected = ROBOT.forward_kinematics_batch(paper.via())[:, -1, :3, 3]
    np.testing.assert_allclose(np.column_stack(via_marks.get_data_3d()), expected, atol=1e-9)
    ax = fig.axes[0]
    assert "(m)" in ax.get_xlabel() and "(m)" in ax.get_zlabel()
    assert fig.legends


def test_plot_path_3d_arm_at_given_times():
    trajectory = hp.ViaPointSpline(paper.via(), np.ones(5))
    fig = plotting.plot_path_3d(ROBOT, LINKS, [(trajectory, "t")], [], instants=[2.5])
    (arm,) = _artists(fig, "arm")
    poses = ROBOT.forward_kinematics(trajectory(2.5))
    drawn = np.concatenate(_segments_3d(arm)[: 12 * len(LINKS)])
    corners = np.concatenate([box.corners(poses[box.joint]) for box in LINKS])
    # Every drawn edge end is a corner of a link box at t = 2.5 s.
    gap = np.linalg.norm(drawn[:, None, :] - corners[None, :, :], axis=-1).min(axis=1)
    assert gap.max() < 1e-9
    assert _artists(fig, "obstacle") == []
    with pytest.raises(InvalidInput, match="instants"):
        plotting.plot_path_3d(ROBOT, LINKS, [(trajectory, "t")], [], instants=[99.0])
    with pytest.raises(InvalidInput, match="trajectories"):
        plotting.plot_path_3d(ROBOT, LINKS, [trajectory], [])


@pytest.mark.parametrize("part", as_obstacles(MIXED), ids=lambda p: type(p).__name__)
def test_drawn_obstacles_lie_on_their_surface(part):
    kind, data = workspace._obstacle_outline(part)
    pose = part.pose()
    points = (
        np.stack([a.ravel() for a in data], axis=1) if kind == "surface" else np.concatenate(data)
    )
    local = (points - pose[:3, 3]) @ pose[:3, :3]  # world -> the part's own frame
    if isinstance(part, Sphere):
        np.testing.assert_allclose(np.linalg.norm(local, axis=1), part.radius)
    elif isinstance(part, Box):
        np.testing.assert_allclose(np.abs(local), np.broadcast_to(part.size / 2, local.shape))
    elif isinstance(part, Cylinder):
        rho = np.hypot(local[:, 0], local[:, 1])
        on_side = np.isclose(rho, part.radius)
        on_cap = np.isclose(np.abs(local[:, 2]), part.length / 2)
        assert np.all(on_side | on_cap) and np.all(rho <= part.radius + 1e-12)
        assert np.all(np.abs(local[:, 2]) <= part.length / 2 + 1e-12)
    elif isinstance(part, Capsule):
        nearest = np.clip(local[:, 2], -part.length / 2, part.length / 2)
        axis_point = np.column_stack([np.zeros((len(local), 2)), nearest])
        np.testing.assert_allclose(np.linalg.norm(local - axis_point, axis=1), part.radius)
    else:  # a convex hull: its triangles' vertices are the given points
        assert all(np.isclose(points[:, None], part.points[None]).all(-1).any(1))


def test_plot_cartesian_is_forward_kinematics(scene_a):
    trajectory = scene_a[1].trajectory
    fig = plotting.plot_cartesian(ROBOT, trajectory, dt=0.5)
    assert len(fig.axes) == 3
    for i, ax in enumerate(fig.axes):
        (line,) = [a for a in ax.lines if a.get_gid() == "cartesian"]
        t = np.asarray(line.get_xdata())
        assert t[0] == 0.0 and t[-1] == pytest.approx(trajectory.duration)
        expected = [ROBOT.forward_kinematics(trajectory(tk))[-1, i, 3] for tk in t[::5]]
        np.testing.assert_allclose(line.get_ydata()[::5], expected, atol=1e-12)
        assert f"{'xyz'[i]} (m)" == ax.get_ylabel()
    assert fig.axes[-1].get_xlabel() == "time t (s)"


def test_plot_clearance_curves_margin_and_certificate(scene_a):
    scene, result, free = scene_a
    checker = CollisionChecker(ROBOT, scene.obstacles, LINKS)
    pair = [(result.trajectory, "selected"), (free.trajectory, "free")]
    fig = plotting.plot_clearance(checker, pair, 0.01, certified=result.clearance, samples=200)
    assert len(fig.axes) == 2  # full range and zoom
    for axis in (0, 1):
        curves = _artists(fig, "clearance", axis)
        assert len(curves) == 2
        (margin,) = _artists(fig, "margin", axis)
        assert margin.get_ydata()[0] == pytest.approx(10.0)  # mm
        (mark,) = _artists(fig, "certified", axis)
        # The certificate bounds the whole motion, so every sample lies on or above it.
        assert np.min(curves[0].get_ydata()) >= mark.get_ydata()[0] - 1e-9
        assert len(_artists(fig, "minimum", axis)) == 2
    t = np.asarray(curves[0].get_xdata())
    assert t.size == 200
    expected = checker.distances(result.trajectory(t[::20])).distance * 1e3
    np.testing.assert_allclose(curves[0].get_ydata()[::20], expected)
    assert "(mm)" in fig.axes[0].get_ylabel()

    # The minimum's label names the pair closest there (found here pair by pair).
    (low,) = [a for a in _artists(fig, "minimum", 0) if a.get_color() == curves[0].get_color()]
    q = result.trajectory(np.array([low.get_xdata()[0]]))[0]
    table = [
        [checker.pair(q, b, o).distance for o in range(len(checker.parts))]
        for b in range(len(checker.links))
    ]
    b, o = np.unravel_index(np.argmin(table), np.shape(table))
    name = f"{checker.links[b].name!r}, obstacle {int(checker.owner[o])})"
    assert low.get_label().endswith(name)

    fig = plotting.plot_clearance(checker, pair, certified=[None, 0.0], samples=50)
    (mark,) = _artists(fig, "certified")
    assert mark.get_color() == curves[1].get_color()
    with pytest.raises(InvalidInput, match="certified"):
        plotting.plot_clearance(checker, pair, certified=[0.0])
    with pytest.raises(InvalidInput, match="checker"):
        plotting.plot_clearance(None, pair)
    with pytest.raises(InvalidInput, match="no obstacles"):
        plotting.plot_clearance(CollisionChecker(ROBOT, [], LINKS), pair)


def test_plot_joint_kinematics_four_panels_with_limits(scene_a):
    trajectory = scene_a[1].trajectory
    fig = plotting.plot_joint_kinematics(trajectory, LIMITS, dt=0.05)
    assert len(fig.axes) == 4
    bounds = (None, LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk)
    for order, ax in enumerate(fig.axes):
        joints = [a for a in ax.lines if a.get_gid() == "joint"]
        assert len(joints) == trajectory.dof
        t = np.asarray(joints[0].get_xdata())
        np.testing.assert_allclose(joints[0].get_ydata(), np.rad2deg(trajectory(t, order)[:, 0]))
        limits = [a for a in ax.lines if a.get_gid() == "limit"]
        assert len(limits) == 2 * trajectory.dof
        if bounds[order] is not None:
            levels = sorted(float(line.get_ydata()[0]) for line in limits)
            expected = sorted(np.rad2deg(np.concatenate([-bounds[order], bounds[order]])))
            np.testing.assert_allclose(levels, expected)
    assert fig.legends
    with pytest.raises(InvalidInput, match="5 joints"):
        plotting.plot_joint_kinematics(trajectory, hp.Limits([1.0] * 5, [1.0] * 5, [1.0] * 5))
