"""Figures in the workspace: the tool path, the arm and obstacles in 3-D, and the clearance over
time (Figs. 11-16)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .._validation import as_float_array
from ..collision import Box, Capsule, CollisionChecker, ConvexHull, Cylinder, Sphere, as_obstacles
from ..collision.shapes import obstacle_owners
from ..errors import InvalidInput
from ..robot import LinkBox, Robot
from ..robot.links import box_corners
from ..trajectory.steps import Trajectory
from ._common import check_trajectory, figure

if TYPE_CHECKING:  # only for annotations; never imported at run time by this module's import
    from matplotlib.figure import Figure

    from ..collision.shapes import ConvexObstacle

# ---------------------------------------------------------------------------- Cartesian space


def _check_labelled(name: str, items: object) -> list[tuple[Trajectory, str]]:
    """``[(ViaPointSpline, label), ...]``, non-empty."""
    if not isinstance(items, Sequence) or isinstance(items, str) or not items:
        raise InvalidInput(
            f"{name} must be a non-empty sequence of (ViaPointSpline, label) pairs, got "
            f"{type(items).__name__}" + (" (empty)" if isinstance(items, Sequence) else "")
        )
    out = []
    for i, item in enumerate(items):
        ok = isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], str)
        if not ok or not isinstance(item[0], Trajectory):
            raise InvalidInput(
                f"{name}[{i}] must be a (ViaPointSpline, label) pair, got {item!r:.80}"
            )
        out.append(item)
    return out


def _check_robot(robot: object, dof: int | None = None) -> Robot:
    if not isinstance(robot, Robot):
        raise InvalidInput(f"robot must be a hybridplan Robot, got {type(robot).__name__}")
    if dof is not None and robot.dof != dof:
        raise InvalidInput(
            f"the trajectory has {dof} joints but the robot {robot.name} has {robot.dof}"
        )
    return robot


def _tool_positions(robot: Robot, trajectory: Trajectory, t: np.ndarray) -> np.ndarray:
    """World position ``(k, 3)`` (m) of the robot's last link frame at times ``t``."""
    return robot.forward_kinematics_batch(trajectory(t))[:, -1, :3, 3]


def _sample_times(trajectory: Trajectory, dt: float) -> np.ndarray:
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidInput(f"dt must be a positive number of seconds, got {dt}")
    count = max(int(np.ceil(trajectory.duration / dt)), 1)
    return np.linspace(0.0, trajectory.duration, count + 1)


def plot_cartesian(robot: Robot, trajectory: Trajectory, dt: float = 0.01) -> Figure:
    """x, y and z of the end effector over time, one panel each (paper Fig. 12).

    The end effector is the last of ``robot.link_frames`` (the tool frame by default), in the
    world frame, metres. Via-point times are dotted.
    """
    trajectory = check_trajectory("trajectory", trajectory)
    robot = _check_robot(robot, trajectory.dof)
    t = _sample_times(trajectory, dt)
    p = _tool_positions(robot, trajectory, t)
    at_via = _tool_positions(robot, trajectory, trajectory.via_times)
    fig = figure(8.0, 7.0)
    axes = fig.subplots(3, 1, sharex=True)
    for i, (ax, name) in enumerate(zip(axes, "xyz")):
        ax.plot(t, p[:, i], lw=1.6, color=f"C{i}", gid="cartesian", label=f"{name}(t)")
        ax.plot(
            trajectory.via_times,
            at_via[:, i],
            "o",
            ms=5,
            mfc="none",
            color="k",
            gid="via-point",
            label="at the via-points",
        )
        for tv in trajectory.via_times:
            ax.axvline(tv, ls=":", lw=1, color="0.3", gid="via-time")
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlim(0.0, trajectory.duration)
    axes[-1].set_xlabel("time t (s)")
    axes[0].set_title(
        f"End-effector position ({robot.link_frames[-1]} frame, world axes), "
        f"T = {trajectory.duration:.3f} s"
    )
    return fig


# ---------------------------------------------------------------------------- obstacles in 3-D

_OBSTACLE_COLORS = ("tab:red", "tab:purple", "tab:olive", "tab:cyan", "tab:pink", "tab:gray")


_BOX_EDGES = [(i, i ^ b) for i in range(8) for b in (1, 2, 4) if i < i ^ b]  # LinkBox.corners


_BOX_FACES = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]


def _revolved(profile_r: np.ndarray, profile_z: np.ndarray, pose: np.ndarray, n: int = 32):
    """A surface of revolution about the local z axis: ``(X, Y, Z)`` grids in the world."""
    u = np.linspace(0.0, 2.0 * np.pi, n)
    local = np.stack(
        [
            np.outer(profile_r, np.cos(u)),
            np.outer(profile_r, np.sin(u)),
            np.outer(profile_z, np.ones_like(u)),
        ],
        axis=-1,
    )
    world = local @ pose[:3, :3].T + pose[:3, 3]
    return world[..., 0], world[..., 1], world[..., 2]


def _obstacle_outline(part: ConvexObstacle) -> tuple[str, Sequence[np.ndarray]]:
    """``("surface", (X, Y, Z))`` or ``("polygons", list of (k, 3))`` describing one convex part."""
    pose = part.pose()
    if isinstance(part, Box):
        corners = box_corners(part.size / 2.0, pose)
        return "polygons", [corners[f] for f in _BOX_FACES]
    if isinstance(part, ConvexHull):
        from scipy.spatial import ConvexHull as _Hull

        hull = _Hull(part.points)
        return "polygons", [part.points[s] for s in hull.simplices]
    if isinstance(part, Sphere):
        v = np.linspace(0.0, np.pi, 17)
        return "surface", _revolved(part.radius * np.sin(v), -part.radius * np.cos(v), pose)
    if isinstance(part, Cylinder):
        # One closed profile: bottom cap centre -> rim -> top rim -> top cap centre.
        r, h = part.radius, part.length / 2.0
        return "surface", _revolved(np.array([0.0, r, r, 0.0]), np.array([-h, -h, h, h]), pose)
    if isinstance(part, Capsule):
        v = np.linspace(0.0, np.pi / 2, 9)
        r, h = part.radius, part.length / 2.0
        rho = np.concatenate([r * np.sin(v), r * np.cos(v)])
        z = np.concatenate([-h - r * np.cos(v), h + r * np.sin(v)])
        return "surface", _revolved(rho, z, pose)
    raise InvalidInput(
        f"obstacle parts must be Sphere, Box, Cylinder, Capsule or ConvexHull, got "
        f"{type(part).__name__}"
    )


def _describe(part: ConvexObstacle) -> str:
    c = ", ".join(f"{v:.3g}" for v in part.bounding_sphere()[0])
    if isinstance(part, Sphere):
        return f"sphere r = {part.radius:.3g} m at ({c})"
    if isinstance(part, Box):
        size = " x ".join(f"{v:.3g}" for v in part.size)
        return f"box {size} m at ({c})"
    if isinstance(part, Cylinder):
        return f"cylinder r = {part.radius:.3g} m, l = {part.length:.3g} m at ({c})"
    if isinstance(part, Capsule):
        return f"capsule r = {part.radius:.3g} m, l = {part.length:.3g} m at ({c})"
    return f"convex hull of {part.points.shape[0]} points"


def _draw_obstacle(ax, part: ConvexObstacle, color: str, label: str):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    kind, data = _obstacle_outline(part)
    if kind == "surface":
        X, Y, Z = data
        artist = ax.plot_surface(
            X, Y, Z, color=color, alpha=0.45, linewidth=0.3, edgecolor=color, shade=True
        )
        points = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    else:
        artist = Poly3DCollection(data, facecolor=color, edgecolor="k", linewidth=0.5, alpha=0.45)
        ax.add_collection3d(artist)
        points = np.concatenate(data)
    artist.set_gid("obstacle")
    artist.set_label(label)
    return points


def _instant_times(instants: object, duration: float) -> np.ndarray:
    if isinstance(instants, (int, np.integer)) and not isinstance(instants, bool):
        if instants < 0:
            raise InvalidInput(f"instants must be >= 0 or a sequence of times, got {instants}")
        return np.linspace(0.0, duration, int(instants))
    times = as_float_array("instants", instants, (None,))
    if np.any(times < 0) or np.any(times > duration):
        raise InvalidInput(
            f"instants must lie in [0, {duration}] s (the first trajectory), got values in "
            f"[{times.min()}, {times.max()}]"
        )
    return times


def plot_path_3d(
    robot: Robot,
    links: Sequence[LinkBox],
    trajectories: Sequence[tuple[Trajectory, str]],
    obstacles: object = (),
    instants: int | Sequence[float] = 5,
    dt: float = 0.02,
) -> Figure:
    """End-effector paths among the obstacles, with the arm drawn at a few instants (Fig. 11).

    Parameters
    ----------
    robot : Robot
        The end effector is the last of ``robot.link_frames`` (the tool frame by default).
    links : sequence of LinkBox
        Boxes drawn as wireframes (12 edges each; a box with rounded edges as the edges of its
        drawing polyhedron, :meth:`LinkBox.surface`) for the arm, together with a polyline
        through the joint origins.
    trajectories : sequence of (ViaPointSpline or JerkStepTrajectory, label)
        Paths drawn; the first one also gets the arm snapshots and the via-point markers (every
        trajectory of a plan goes through the same via-points).
    obstacles : obstacle or sequence of obstacles
        One artist per convex part (unions are split): spheres, cylinders and capsules as
        surfaces, boxes as their six faces, convex hulls as their triangles.
    instants : int or sequence of float
        How many evenly spaced instants (start and end included), or the times (s) of the
        first trajectory at which to draw the arm.
    dt : float
        Sampling step of the paths (s).

    Artists carry the gids ``"path"``, ``"via-point"``, ``"obstacle"`` and ``"arm"`` (one
    ``Line3DCollection`` per instant).
    """
    from matplotlib import colormaps
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    items = _check_labelled("trajectories", trajectories)
    dof = items[0][0].dof
    robot = _check_robot(robot, dof)
    links = tuple(links)
    for i, box in enumerate(links):
        if not isinstance(box, LinkBox) or not 0 <= box.joint < robot.dof:
            raise InvalidInput(
                f"links[{i}] must be a LinkBox on a joint in 0..{robot.dof - 1}, got {box!r:.80}"
            )
    parts = as_obstacles(obstacles)
    first = items[0][0]
    times = _instant_times(instants, first.duration)

    fig = figure(10.0, 8.0)
    ax = fig.add_subplot(projection="3d")
    cloud = [np.zeros((1, 3))]  # the base
    styles = ["-", "--", "-.", ":"]
    for i, (trajectory, label) in enumerate(items):
        p = _tool_positions(robot, trajectory, _sample_times(trajectory, dt))
        ax.plot(
            p[:, 0],
            p[:, 1],
            p[:, 2],
            styles[i % len(styles)],
            lw=2.2 if i == 0 else 1.6,
            color=f"C{i}" if i else "C0",
            gid="path",
            label=f"{label} (T = {trajectory.duration:.2f} s)",
        )
        cloud.append(p)
    at_via = _tool_positions(robot, first, first.via_times)
    ax.plot(
        at_via[:, 0],
        at_via[:, 1],
        at_via[:, 2],
        "o",
        ms=6,
        mfc="w",
        mec="k",
        gid="via-point",
        label="via-points (start, ..., end)",
    )
    colors = [_OBSTACLE_COLORS[i % len(_OBSTACLE_COLORS)] for i in range(len(parts))]
    owners = obstacle_owners(obstacles).tolist()
    for part, color, owner in zip(parts, colors, owners):
        cloud.append(_draw_obstacle(ax, part, color, f"obstacle {owner}: {_describe(part)}"))

    cmap = colormaps["viridis"]
    arm_colors: list[np.ndarray] = []
    for n, t in enumerate(times):
        poses = robot.forward_kinematics(first(t))
        segments = []
        for box in links:
            if box.core is None:
                corners = box.corners(poses[box.joint])
                segments += [corners[[a, b]] for a, b in _BOX_EDGES]
                cloud.append(corners)
            else:  # a rounded box: the edges of its drawing polyhedron
                points, faces = box.surface(poses[box.joint])
                edges = np.unique(np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), 1), axis=0)
                segments += list(points[edges])
                cloud.append(points)
        n_edges = len(segments)
        skeleton = np.vstack([np.zeros(3), poses[: robot.dof, :3, 3], poses[-1, :3, 3]])
        segments += [skeleton[j : j + 2] for j in range(skeleton.shape[0] - 1)]
        arm_color = np.array(cmap(0.85 * n / max(len(times) - 1, 1)))
        # Thin, faint box edges and a bold skeleton through the joint origins: the boxes show
        # the volume that is checked, the skeleton which instant a box belongs to.
        faint = np.r_[arm_color[:3], 0.4]
        segment_colors = [faint] * n_edges + [arm_color] * (len(segments) - n_edges)
        widths = [0.7] * n_edges + [2.4] * (len(segments) - n_edges)
        arm = Line3DCollection(segments, colors=segment_colors, linewidths=widths)
        arm.set_gid("arm")
        arm.set_label(f"arm at t = {t:.2f} s")
        ax.add_collection3d(arm)
        arm_colors.append(arm_color)

    points = np.concatenate(cloud)
    low, high = points.min(axis=0), points.max(axis=0)
    pad = 0.03 * float(np.max(high - low))
    low, high = low - pad, high + pad
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(tuple(high - low))  # equal scale on the three axes
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=28, azim=-50)
    ax.set_title("End-effector path and arm (link boxes) among the obstacles")
    handles, _ = ax.get_legend_handles_labels()
    # Surfaces and polygon collections have no legend handler of their own in 3-D, and an arm's
    # first segment is a faint box edge: stand-ins in the artists' colours.
    obstacle_colors, skeleton_colors = iter(colors), iter(arm_colors)
    for i, h in enumerate(handles):
        if h.get_gid() == "obstacle":
            handles[i] = Patch(facecolor=next(obstacle_colors), alpha=0.6, label=h.get_label())
        elif h.get_gid() == "arm":
            handles[i] = Line2D(
                [],
                [],
                # matplotlib takes an RGBA array as a colour; its stubs list tuples and strings.
                color=next(skeleton_colors),  # type: ignore[arg-type]
                lw=2.4,
                label=h.get_label(),
            )
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize="small")
    return fig


def plot_clearance(
    checker: CollisionChecker,
    trajectories: Sequence[tuple[Trajectory, str]],
    margin: float = 0.0,
    certified: float | Sequence[float | None] | None = None,
    samples: int = 1000,
) -> Figure:
    """Minimum link-obstacle distance over time, full range and zoomed on the margin.

    Parameters
    ----------
    checker : CollisionChecker
        Its :meth:`~hybridplan.collision.CollisionChecker.distances` at ``samples`` evenly spaced
        times give the curves (exact at the samples; negative is a penetration depth).
    trajectories : sequence of (ViaPointSpline or JerkStepTrajectory, label)
    margin : float
        Required clearance (m), drawn as a horizontal line.
    certified : float or sequence of (float or None), optional
        Certified minimum clearance (m) over the continuous motion, e.g.
        ``PlanResult.clearance``: a float for the first trajectory, or one entry per trajectory
        (``None`` to skip one). Drawn as a dotted line in the trajectory's colour.
    samples : int
        Samples per trajectory, >= 2.

    Distances are shown in mm; each sampled minimum's label names its link box and obstacle
    (0-based, its index in the checker's obstacle list). Artists carry the gids
    ``"clearance"``, ``"minimum"``, ``"certified"``, ``"margin"`` and ``"collision-zone"``; both
    panels draw the same ones.
    """
    if not isinstance(checker, CollisionChecker):
        raise InvalidInput(
            f"checker must be a hybridplan.CollisionChecker, got {type(checker).__name__}"
        )
    if not checker.parts:
        raise InvalidInput("checker has no obstacles: there is no distance to plot")
    items = _check_labelled("trajectories", trajectories)
    margin = float(as_float_array("margin", margin, ()))
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise InvalidInput(f"samples must be an integer >= 2, got {samples!r}")
    if certified is None:
        marks: list = [None] * len(items)
    elif isinstance(certified, (int, float, np.floating)) and not isinstance(certified, bool):
        marks = [float(certified)] + [None] * (len(items) - 1)
    elif isinstance(certified, Sequence) and len(certified) == len(items):
        marks = [None if c is None else float(c) for c in certified]
    else:
        raise InvalidInput(
            "certified must be None, a float (for the first trajectory) or a sequence with one "
            f"entry per trajectory ({len(items)}), got {certified!r:.80}"
        )

    curves, closest = [], []
    for trajectory, label in items:
        t = np.linspace(0.0, trajectory.duration, int(samples))
        found = checker.distances(trajectory(t))
        curves.append((t, found.distance * 1e3, label))
        k = int(np.argmin(found.distance))
        # The pair at the sampled minimum: the link box, and the obstacle by its index in the
        # caller's list (0-based, as everywhere else).
        box = checker.links[int(found.link[k])]
        closest.append(f"{box.name!r}, obstacle {int(checker.owner[int(found.obstacle[k])])}")
    lowest = min(float(d.min()) for _, d, _ in curves)
    for c in marks:
        if c is not None:
            lowest = min(lowest, 1e3 * c)

    fig = figure(9.0, 7.0)
    axes = fig.subplots(2, 1, sharex=True, height_ratios=(1.0, 1.2))
    for panel, ax in enumerate(axes):
        ax.axhspan(
            min(lowest, 0.0) - 1e3,
            0.0,
            color="C3",
            alpha=0.08,
            gid="collision-zone",
            label="collision (distance < 0)",
        )
        ax.axhline(
            1e3 * margin,
            ls="--",
            lw=1.2,
            color="C3",
            gid="margin",
            label=f"margin {1e3 * margin:g} mm",
        )
        for i, ((t, d, label), mark, pair) in enumerate(zip(curves, marks, closest)):
            color = f"C{i}"
            ax.plot(t, d, lw=1.5, color=color, gid="clearance", label=label)
            k = int(np.argmin(d))
            ax.plot(
                [t[k]],
                [d[k]],
                "v",
                ms=8,
                color=color,
                mec="k",
                gid="minimum",
                label=f"  sampled minimum {d[k]:.1f} mm at t = {t[k]:.2f} s ({pair})",
            )
            if mark is not None:
                ax.axhline(
                    1e3 * mark,
                    ls=":",
                    lw=1.5,
                    color=color,
                    gid="certified",
                    label=f"  certified minimum {1e3 * mark:.1f} mm (whole motion)",
                )
        ax.grid(True, alpha=0.3)
        ax.set_ylabel("distance (mm)")
        if panel == 0:
            top = max(float(d.max()) for _, d, _ in curves)
            ax.set_ylim(min(lowest, 0.0) - 0.05 * (top - lowest), top * 1.05)
            ax.set_title("Minimum distance between the link boxes and the obstacles")
        else:
            low = min(lowest, 1e3 * margin) - 10.0
            ax.set_ylim(low, 1e3 * margin + max(40.0, 1e3 * margin - low))
            ax.set_title("zoom on the margin", fontsize="medium")
    axes[-1].set_xlabel("time t (s)")
    axes[-1].set_xlim(0.0, max(t[-1] for t, _, _ in curves))
    handles, _ = axes[0].get_legend_handles_labels()
    fig.legend(handles=handles, loc="outside right center", fontsize="small")
    return fig
