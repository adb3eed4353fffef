"""The motion to watch: a self-contained HTML animation of a plan (arm, obstacles, path, slider).

Written with plotly, which puts its JavaScript into the file (``include_plotlyjs=True``): the
page opens in any browser without a server or a network. meshcat's static HTML export (the
Pinocchio and Drake convention) needs a running meshcat server to record the scene from, a
second process per export; plotly is a plain Python package and the page is one figure: the
link boxes (what the certificate measures) and the skeleton through the joint origins per
frame, the obstacles and the end-effector path fixed, a time slider and play/pause buttons.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from ..collision import as_obstacles
from ..collision.shapes import obstacle_owners
from ..errors import InvalidInput
from ..robot import Robot
from ..trajectory.steps import Trajectory
from ._common import check_trajectory
from .workspace import _check_robot, _obstacle_outline

ARM_COLOR = "rgb(31,90,200)"
OBSTACLE_COLOR = "rgb(220,50,40)"
PATH_COLOR = "rgb(40,40,40)"

# Mostly ambient light: faces keep their colour (the arm blue, obstacles red) and still show
# their orientation.
_LIGHTING = {"ambient": 0.6, "diffuse": 0.5, "specular": 0.05, "fresnel": 0.0}


def animation_figure(
    robot: Robot,
    trajectory: Trajectory,
    obstacles: object = (),
    frames: int = 60,
    title: str | None = None,
) -> Any:
    """The plotly figure of :func:`write_animation` (a ``plotly.graph_objects.Figure``)."""
    import plotly.graph_objects as go

    trajectory = check_trajectory("trajectory", trajectory)
    robot = _check_robot(robot, trajectory.dof)
    if isinstance(frames, bool) or not isinstance(frames, int | np.integer) or frames < 2:
        raise InvalidInput(f"frames must be an integer >= 2, got {frames!r}")
    parts = as_obstacles(obstacles)
    owners = obstacle_owners(obstacles).tolist()
    times = np.linspace(0.0, trajectory.duration, int(frames))
    path_t = np.linspace(0.0, trajectory.duration, 400)
    tool = robot.forward_kinematics_batch(trajectory(path_t))[:, -1, :3, 3]
    poses = robot.forward_kinematics_batch(trajectory(times))

    def moving(pose: np.ndarray) -> list:
        """The traces that move: the link boxes (a robot may carry none) and the skeleton."""
        return ([_arm_mesh(robot, pose)] if robot.links else []) + [_skeleton(robot, pose)]

    data = moving(poses[0])
    animated = list(range(len(data)))
    data.append(
        go.Scatter3d(
            x=tool[:, 0],
            y=tool[:, 1],
            z=tool[:, 2],
            mode="lines",
            line={"color": PATH_COLOR, "width": 4},
            name="end-effector path",
        )
    )
    meshes = [_obstacle_mesh(part) for part in parts]
    for (vertices, triangles), owner in zip(meshes, owners, strict=True):
        data.append(_mesh(vertices, triangles, OBSTACLE_COLOR, 0.8, f"obstacle {owner}"))
    movie = [
        go.Frame(data=moving(pose), traces=animated, name=f"{t:.3f}")
        for t, pose in zip(times, poses, strict=True)
    ]
    every = np.concatenate([tool, poses[:, :, :3, 3].reshape(-1, 3), *(v for v, _ in meshes)])
    low, high = every.min(axis=0), every.max(axis=0)
    pad = 0.05 * float(np.max(high - low))
    step = {"frame": {"duration": 0, "redraw": True}, "mode": "immediate"}
    play = {"frame": {"duration": 1000 * trajectory.duration / frames, "redraw": True}}
    layout = go.Layout(
        title=title or f"{robot.name}: T = {trajectory.duration:.3f} s",
        scene={
            "aspectmode": "data",
            **{
                f"{axis}axis": {"range": [low[i] - pad, high[i] + pad], "title": f"{axis} (m)"}
                for i, axis in enumerate("xyz")
            },
        },
        sliders=[
            {
                "currentvalue": {"prefix": "t = ", "suffix": " s"},
                "steps": [
                    {"label": f"{t:.2f}", "method": "animate", "args": [[f"{t:.3f}"], step]}
                    for t in times
                ],
            }
        ],
        updatemenus=[
            {
                "type": "buttons",
                "showactive": False,
                "buttons": [
                    {"label": "play", "method": "animate", "args": [None, play]},
                    {"label": "pause", "method": "animate", "args": [[None], step]},
                ],
            }
        ],
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
    )
    return go.Figure(data=data, frames=movie, layout=layout)


def write_animation(
    path: str | PathLike[str],
    robot: Robot,
    trajectory: Trajectory,
    obstacles: object = (),
    frames: int = 60,
    title: str | None = None,
) -> Path:
    """Write a self-contained HTML animation of ``trajectory`` on ``robot`` among
    ``obstacles``: the link boxes (when the robot carries them) and the skeleton through the
    joint origins at ``frames`` evenly spaced times (a slider and play/pause buttons), the
    obstacles and the end-effector path. Returns the path."""
    figure = animation_figure(robot, trajectory, obstacles, frames, title)
    path = Path(path)
    path.write_text(figure.to_html(include_plotlyjs=True, full_html=True, auto_play=False))
    return path


def _arm_mesh(robot: Robot, poses: np.ndarray) -> Any:
    """All link boxes at one instant (their joint frames ``poses``) as one plotly mesh."""
    vertices, triangles, start = [], [], 0
    for box in robot.links:
        points, faces = box.surface(poses[box.joint])
        vertices.append(points)
        triangles.append(faces + start)
        start += points.shape[0]
    return _mesh(
        np.concatenate(vertices), np.concatenate(triangles), ARM_COLOR, 1.0, "arm (link boxes)"
    )


def _mesh(
    vertices: np.ndarray, triangles: np.ndarray, color: str, opacity: float, name: str
) -> Any:
    """One plotly triangle mesh, flat-shaded, in the legend as ``name``."""
    import plotly.graph_objects as go

    return go.Mesh3d(
        x=vertices[:, 0],
        y=vertices[:, 1],
        z=vertices[:, 2],
        i=triangles[:, 0],
        j=triangles[:, 1],
        k=triangles[:, 2],
        color=color,
        opacity=opacity,
        flatshading=True,
        lighting=_LIGHTING,
        name=name,
        showlegend=True,
    )


def _skeleton(robot: Robot, poses: np.ndarray) -> Any:
    """The polyline from the base through the joint origins to the tool frame."""
    import plotly.graph_objects as go

    points = np.vstack([np.zeros(3), poses[: robot.dof, :3, 3], poses[-1, :3, 3]])
    return go.Scatter3d(
        x=points[:, 0],
        y=points[:, 1],
        z=points[:, 2],
        mode="lines+markers",
        line={"color": "black", "width": 6},
        marker={"size": 3, "color": "black"},
        name="joints",
    )


def _obstacle_mesh(part: object) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(n, 3)`` and triangles ``(m, 3)`` of one convex obstacle part."""
    kind, outline = _obstacle_outline(part)  # type: ignore[arg-type]
    if kind == "polygons":
        vertices, triangles, start = [], [], 0
        for polygon in outline:  # a fan of triangles per convex polygon
            n = polygon.shape[0]
            vertices.append(polygon)
            triangles += [[start, start + a, start + a + 1] for a in range(1, n - 1)]
            start += n
        return np.concatenate(vertices), np.array(triangles)
    X, Y, Z = outline  # a grid: two triangles per cell
    rows, cols = X.shape
    index = np.arange(rows * cols).reshape(rows, cols)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    grid = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    return grid, np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
