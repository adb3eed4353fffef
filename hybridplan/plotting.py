"""Matplotlib figures of a front, its selection and a trajectory (Zhang & Shi 2021, Figs. 4-16).

Every function returns a :class:`matplotlib.figure.Figure`. Figures are made with the object
API (``Figure()``), not with ``pyplot``: no global figure registry, no backend to choose, and the
function works the same headless, in scripts and in notebooks (a Figure displays itself in
Jupyter). Matplotlib is imported inside the functions so that ``import hybridplan`` never pulls
it in.

Inputs are in SI units and radians, as everywhere in the API; ``deg=True`` converts angles for
display only (so ``S2`` in rad/s^3 is shown in deg/s^3, the paper's unit).

Lines carry a ``gid`` so callers and tests can tell them apart without looking at pixels:
``"front"``, ``"selected"``, ``"extra-front"``, ``"membership"``, ``"relative-gap"``,
``"joint"``, ``"via-point"``, ``"limit"``, ``"via-time"``, ``"virtual-time"``, ``"zero"``,
``"history"``; in the obstacle figures also ``"cartesian"``, ``"path"``, ``"obstacle"``, ``"arm"``,
``"clearance"``, ``"minimum"``, ``"certified"``, ``"margin"`` and ``"collision-zone"``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ._validation import as_float_array
from .collision import CollisionChecker
from .config import Limits
from .errors import InvalidInput
from .geometry import Box, Capsule, ConvexHull, Cylinder, LinkBox, Sphere, as_obstacles
from .pareto import relative_gaps
from .result import Front, History
from .robot import Robot
from .spline import TrajectorySamples, ViaPointSpline

if TYPE_CHECKING:  # only for annotations; never imported at run time by this module's import
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "plot_cartesian",
    "plot_clearance",
    "plot_front",
    "plot_history",
    "plot_joint_kinematics",
    "plot_joints",
    "plot_membership",
    "plot_path_3d",
    "plot_refinement",
    "plot_relative_gaps",
    "save_figure",
]

_ORDER_NAMES = ("angle", "velocity", "acceleration", "jerk")
_SI_UNITS = ("rad", "rad/s", "rad/s$^2$", "rad/s$^3$")
_DEG_UNITS = ("deg", "deg/s", "deg/s$^2$", "deg/s$^3$")


def _figure(width: float = 8.0, height: float = 5.0) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _angle_factor(deg: bool) -> float:
    return float(np.rad2deg(1.0)) if deg else 1.0


def _check_front(front: object) -> Front:
    if not isinstance(front, Front):
        raise InvalidInput(f"front must be a hybridplan.Front, got {type(front).__name__}")
    return front


def _check_selected(selected: object, m: int) -> int | None:
    if selected is None:
        return None
    if isinstance(selected, bool) or not isinstance(selected, (int, np.integer)):
        raise InvalidInput(f"selected must be a member index (int) or None, got {selected!r}")
    if not 0 <= selected < m:
        raise InvalidInput(
            f"selected must be in [0, {m - 1}] for a front of {m} members, got {selected}"
        )
    return int(selected)


def _extra_fronts(reference: object, labels: Sequence[str] | None) -> list[tuple[np.ndarray, str]]:
    """Normalise ``reference`` to a list of ``((k, 2) objectives, label)``."""
    if reference is None:
        if labels is not None:
            raise InvalidInput("labels were given but reference is None; pass the fronts to label")
        return []
    if isinstance(reference, np.ndarray):
        items: list = [reference]
    elif isinstance(reference, Sequence) and not isinstance(reference, str):
        items = list(reference)
    else:
        raise InvalidInput(
            "reference must be a (k, 2) array or a sequence of (k, 2) arrays or of "
            f"(objectives, label) pairs, got {type(reference).__name__}"
        )
    if labels is not None and len(labels) != len(items):
        raise InvalidInput(
            f"labels must have one entry per reference front ({len(items)}) but has {len(labels)}"
        )
    out = []
    for i, item in enumerate(items):
        if isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], str):
            objectives, label = item
        else:
            objectives, label = item, f"reference {i + 1}" if len(items) > 1 else "reference"
        if labels is not None:
            label = labels[i]
        out.append((as_float_array(f"reference[{i}]", objectives, (None, 2)), str(label)))
    return out


def _mark_selected(ax, x: float, y: float, label: str) -> None:
    """The selected member as a large star (one style for every figure)."""
    ax.plot([x], [y], "*", ms=16, color="C3", mec="k", zorder=5, gid="selected", label=label)


def plot_front(
    front: Front,
    selected: int | None = None,
    deg: bool = True,
    reference: object | None = None,
    labels: Sequence[str] | None = None,
    label: str = "front",
    title: str = "Pareto front of time-jerk optimisation",
) -> Figure:
    """The Pareto front, duration against jerk index (paper Fig. 4).

    Parameters
    ----------
    front : Front
        Objectives ``(m, 2)`` in s and rad/s^3. Infeasible members are drawn as grey crosses.
    selected : int, optional
        Index (0-based) of the member to highlight, e.g. ``PlanResult.selected``.
    deg : bool
        Show the jerk index in deg/s^3 instead of rad/s^3.
    reference : (k, 2) array_like, or sequence of arrays or of ``(objectives, label)`` pairs
        Extra fronts (s, rad/s^3) to overlay, e.g. a reference front or another run's front.
    labels : sequence of str, optional
        Labels of the extra fronts, one per entry of ``reference`` (overrides pair labels).
    label : str
        Legend label of ``front``, followed by its number of feasible members.
    title : str
        Axes title.
    """
    front = _check_front(front)
    sel = _check_selected(selected, len(front))
    extras = _extra_fronts(reference, labels)
    k = _angle_factor(deg)
    unit = _DEG_UNITS[3] if deg else _SI_UNITS[3]

    fig = _figure()
    ax = fig.add_subplot()
    F = front.objectives
    ok = front.violation == 0
    ax.plot(
        F[ok, 0],
        F[ok, 1] * k,
        "o-",
        ms=4,
        lw=1,
        color="C0",
        gid="front",
        label=f"{label} ({int(ok.sum())} feasible members)",
    )
    if np.any(~ok):
        ax.plot(
            F[~ok, 0],
            F[~ok, 1] * k,
            "x",
            color="0.6",
            gid="front",
            label=f"infeasible ({int((~ok).sum())})",
        )
    markers = "sD^v<>"
    for i, (objectives, extra_label) in enumerate(extras):
        order = np.argsort(objectives[:, 0], kind="stable")
        ax.plot(
            objectives[order, 0],
            objectives[order, 1] * k,
            markers[i % len(markers)] + "--",
            ms=4,
            lw=1,
            color=f"C{(i + 2) % 10}",
            gid="extra-front",
            label=extra_label,
        )
    if sel is not None:
        t, s2 = F[sel, 0], F[sel, 1] * k
        mark = f"selected: member {sel + 1} (T = {t:.3f} s, S2 = {s2:.4g} {unit})"
        _mark_selected(ax, t, s2, mark)
    ax.set_xlabel("S1: duration T (s)")
    ax.set_ylabel(f"S2: jerk index ({unit})")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return fig


def plot_refinement(result: object, title: str | None = None) -> Figure:
    """The refined front of a :class:`PlanResult` planned with refinement, the swarm's feasible
    members overlaid (what the Ipopt stage changed)."""
    swarm = getattr(result, "swarm_front", None)
    if not isinstance(swarm, Front):
        raise InvalidInput(
            "expected a PlanResult planned with refine='selected' or 'all' (swarm_front set), "
            f"got {type(result).__name__} without a swarm front"
        )
    return plot_front(
        result.front,
        result.selected,
        reference=[(swarm.objectives[swarm.violation == 0], "swarm front (before refinement)")],
        label="hybrid front, refined",
        title=title or "Pareto front before and after the Ipopt refinement",
    )


def plot_membership(front: Front, selected: int | None = None) -> Figure:
    """Normalised fuzzy membership of eq. (19) per member (paper Fig. 5).

    Members are numbered from 1 in order of increasing duration, as in the paper; infeasible
    members (membership ``nan``) leave gaps.
    """
    front = _check_front(front)
    m = len(front)
    sel = _check_selected(selected, m)
    fig = _figure()
    ax = fig.add_subplot()
    number = np.arange(1, m + 1)
    ax.plot(
        number,
        front.membership,
        "o-",
        ms=3,
        lw=1,
        color="C0",
        gid="membership",
        label="membership u(j)",
    )
    if sel is not None:
        u = front.membership[sel]
        _mark_selected(ax, sel + 1, u, f"selected: member {sel + 1} (u = {u:.3f})")
    ax.set_xlabel("member j (sorted by duration, from 1)")
    ax.set_ylabel("normalised fuzzy membership u(j) (-)")
    ax.set_title("Fuzzy membership of each member of the Pareto front")
    ax.set_xlim(0, m + 1)
    ax.set_ylim(-0.05, 1.1)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower center")
    return fig


def plot_relative_gaps(front: Front, deg: bool = True) -> Figure:
    """Relative gap ``(d_i - dbar) / dbar`` between consecutive feasible members (paper Fig. 6).

    ``d_i`` is the Euclidean distance between members ``i`` and ``i + 1`` in (s, jerk unit), so
    the picture depends on the jerk unit: ``deg=True`` measures it in deg/s^3 as the paper does.
    """
    front = _check_front(front)
    F = front.objectives[front.violation == 0].copy()
    F[:, 1] *= _angle_factor(deg)
    gaps = relative_gaps(F)
    unit = "s, deg/s$^3$" if deg else "s, rad/s$^3$"
    fig = _figure()
    ax = fig.add_subplot()
    number = np.arange(1, gaps.shape[0] + 1)
    ax.axhline(0.0, color="k", lw=0.8, gid="zero")
    ax.vlines(number, 0.0, gaps, color="C0", lw=1.5)
    ax.plot(
        number,
        gaps,
        "o",
        ms=4,
        color="C0",
        gid="relative-gap",
        label=f"{gaps.shape[0]} gaps between {F.shape[0]} feasible members",
    )
    ax.set_xlabel("gap i (between members i and i + 1, sorted by duration)")
    ax.set_ylabel(r"$(d_i - \bar d)\,/\,\bar d$ (-)")
    ax.set_title(f"Relative distance between consecutive members ({unit})")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right")
    return fig


def _limit_band(limits: Limits, order: int) -> tuple[np.ndarray, np.ndarray] | None:
    """``(lower, upper)`` per joint for derivative ``order``, or None without position limits."""
    if order == 0:
        if limits.position is None:
            return None
        return limits.position[:, 0], limits.position[:, 1]
    bound = (limits.velocity, limits.acceleration, limits.jerk)[order - 1]
    return -bound, bound


def plot_joints(
    trajectory: ViaPointSpline,
    limits: Limits | None = None,
    order: int = 0,
    deg: bool = True,
    dt: float = 0.01,
) -> Figure:
    """Every joint's angle, velocity, acceleration or jerk over time (paper Figs. 7-10).

    Parameters
    ----------
    trajectory : ViaPointSpline
    limits : Limits, optional
        Draws dashed lines at the lower and upper limit of every joint, in the joint's colour:
        ``±`` velocity, acceleration or jerk limit for ``order`` 1-3, the position limits for
        ``order`` 0 (when ``limits.position`` is set).
    order : {0, 1, 2, 3}
        Derivative shown: angle, velocity, acceleration or jerk.
    deg : bool
        Show degrees instead of radians.
    dt : float
        Sampling step in seconds (the end time is always included).
    """
    if not isinstance(trajectory, ViaPointSpline):
        raise InvalidInput(
            f"trajectory must be a hybridplan.ViaPointSpline, got {type(trajectory).__name__}"
        )
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 0 <= order <= 3:
        raise InvalidInput(f"order must be 0 (angle), 1, 2 or 3 (jerk), got {order!r}")
    if limits is not None:
        if not isinstance(limits, Limits):
            raise InvalidInput(
                f"limits must be a hybridplan.Limits or None, got {type(limits).__name__}"
            )
        if limits.dof != trajectory.dof:
            raise InvalidInput(
                f"limits are given for {limits.dof} joints but the trajectory has "
                f"{trajectory.dof} joints"
            )
    samples = trajectory.sample(dt)
    fig = _figure(9.0, 5.0)
    ax = fig.add_subplot()
    handles = _draw_joint_order(ax, trajectory, samples, limits, order, deg)
    name = _ORDER_NAMES[order]
    ax.set_title(f"Joint {name}, T = {trajectory.duration:.3f} s")
    ax.legend(handles=handles, loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    return fig


def _check_trajectory(name: str, trajectory: object) -> ViaPointSpline:
    if not isinstance(trajectory, ViaPointSpline):
        raise InvalidInput(
            f"{name} must be a hybridplan.ViaPointSpline, got {type(trajectory).__name__}"
        )
    return trajectory


def _check_limits(limits: object, dof: int) -> Limits | None:
    if limits is None:
        return None
    if not isinstance(limits, Limits):
        raise InvalidInput(
            f"limits must be a hybridplan.Limits or None, got {type(limits).__name__}"
        )
    if limits.dof != dof:
        raise InvalidInput(
            f"limits are given for {limits.dof} joints but the trajectory has {dof} joints"
        )
    return limits


def _draw_joint_order(
    ax: Axes,
    trajectory: ViaPointSpline,
    samples: TrajectorySamples,
    limits: Limits | None,
    order: int,
    deg: bool,
) -> list:
    """Draw derivative ``order`` of every joint, its limits and the knot times on ``ax``;
    returns the legend handles (the joints, then proxies for the dashed and dotted lines)."""
    from matplotlib.lines import Line2D

    k = _angle_factor(deg)
    unit = (_DEG_UNITS if deg else _SI_UNITS)[order]
    name = _ORDER_NAMES[order]
    values = (samples.position, samples.velocity, samples.acceleration, samples.jerk)[order] * k
    for j in range(trajectory.dof):
        ax.plot(samples.t, values[:, j], lw=1.5, color=f"C{j}", gid="joint", label=f"joint {j + 1}")
    if order == 0:
        for j in range(trajectory.dof):
            ax.plot(
                trajectory.via_times,
                trajectory.via[:, j] * k,
                "o",
                ms=5,
                mfc="none",
                color="k",
                gid="via-point",
                label="via-points" if j == 0 else "_nolegend_",
            )
    handles = list(ax.get_legend_handles_labels()[0])
    low, high = float(values.min()), float(values.max())
    band = None if limits is None else _limit_band(limits, order)
    if band is not None:
        lower, upper = band
        for j in range(trajectory.dof):
            for value in (lower[j], upper[j]):
                ax.axhline(value * k, ls="--", lw=1, color=f"C{j}", alpha=0.8, gid="limit")
        low, high = min(low, float(lower.min()) * k), max(high, float(upper.max()) * k)
        # A neutral proxy: the lines themselves are in each joint's colour.
        handles.append(Line2D([], [], ls="--", lw=1, color="0.4", label="limits (joint colour)"))
    for t in trajectory.via_times:
        ax.axvline(t, ls=":", lw=1, color="0.3", gid="via-time")
    # The virtual points only add knots; showing them explains where the spans change.
    virtual = trajectory.times[[1, -2]]
    for t in virtual:
        ax.axvline(t, ls="-.", lw=0.8, color="0.6", gid="virtual-time")
    handles.append(Line2D([], [], ls=":", lw=1, color="0.3", label="via-point times"))
    handles.append(Line2D([], [], ls="-.", lw=0.8, color="0.6", label="virtual-point times"))
    pad = 0.06 * (high - low) if high > low else 1.0
    ax.set_ylim(low - pad, high + pad)
    ax.set_xlim(0.0, trajectory.duration)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"joint {name} ({unit})")
    ax.grid(True, alpha=0.3)
    return handles


def plot_history(history: History, deg: bool = True) -> Figure:
    """Convergence of the swarm: repository size, feasible fraction and hypervolume per iteration.

    Iteration 0 is the initial population. The hypervolume is that of the repository's feasible
    members (s·rad/s^3, shown in s·deg/s^3 when ``deg``).
    """
    if not isinstance(history, History):
        raise InvalidInput(f"history must be a hybridplan.History, got {type(history).__name__}")
    k = _angle_factor(deg)
    it = np.arange(history.archive_size.shape[0])
    fig = _figure(8.0, 7.0)
    axes: list[Axes] = list(fig.subplots(3, 1, sharex=True))
    series = (
        (history.archive_size, "repository size (members)", "C0"),
        (100.0 * history.feasible_fraction, "feasible particles (% of swarm)", "C2"),
        (history.hypervolume * k, f"hypervolume (s·{'deg' if deg else 'rad'}/s$^3$)", "C3"),
    )
    for ax, (y, label, color) in zip(axes, series):
        ax.plot(it, y, "o-", ms=3, lw=1.2, color=color, gid="history")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[1].set_ylim(-5, 105)
    axes[-1].set_xlabel("iteration (0 = initial population)")
    axes[0].set_title("Swarm convergence")
    return fig


def plot_joint_kinematics(
    trajectory: ViaPointSpline,
    limits: Limits | None = None,
    deg: bool = True,
    dt: float = 0.01,
) -> Figure:
    """Joint angle, velocity, acceleration and jerk in a 2x2 grid (paper Figs. 13-16 together).

    Each panel is what :func:`plot_joints` draws for one order (axes in reading order: angle,
    velocity, acceleration, jerk), with one legend for the figure.

    Parameters
    ----------
    trajectory : ViaPointSpline
    limits : Limits, optional
        Dashed limit lines in each joint's colour (position limits when ``limits.position`` is
        set, ``±`` the velocity, acceleration and jerk limits).
    deg : bool
        Show degrees instead of radians.
    dt : float
        Sampling step in seconds.
    """
    trajectory = _check_trajectory("trajectory", trajectory)
    limits = _check_limits(limits, trajectory.dof)
    samples = trajectory.sample(dt)
    fig = _figure(12.0, 7.5)
    axes = fig.subplots(2, 2, sharex=True)
    handles: list = []
    for order, ax in enumerate(axes.ravel()):
        handles = _draw_joint_order(ax, trajectory, samples, limits, order, deg)
        ax.set_title(f"joint {_ORDER_NAMES[order]}")
    for ax in axes[0]:
        ax.set_xlabel("")
    fig.suptitle(f"Joint kinematics, T = {trajectory.duration:.3f} s")
    fig.legend(handles=handles, loc="outside right center", fontsize="small")
    return fig


# ---------------------------------------------------------------------------- Cartesian space


def _check_labelled(name: str, items: object) -> list[tuple[ViaPointSpline, str]]:
    """``[(ViaPointSpline, label), ...]``, non-empty."""
    if not isinstance(items, Sequence) or isinstance(items, str) or not items:
        raise InvalidInput(
            f"{name} must be a non-empty sequence of (ViaPointSpline, label) pairs, got "
            f"{type(items).__name__}" + (" (empty)" if isinstance(items, Sequence) else "")
        )
    out = []
    for i, item in enumerate(items):
        ok = isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], str)
        if not ok or not isinstance(item[0], ViaPointSpline):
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


def _tool_positions(robot: Robot, trajectory: ViaPointSpline, t: np.ndarray) -> np.ndarray:
    """World position ``(k, 3)`` (m) of the robot's last link frame at times ``t``."""
    return robot.forward_kinematics_batch(trajectory(t))[:, -1, :3, 3]


def _sample_times(trajectory: ViaPointSpline, dt: float) -> np.ndarray:
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidInput(f"dt must be a positive number of seconds, got {dt}")
    count = max(int(np.ceil(trajectory.duration / dt)), 1)
    return np.linspace(0.0, trajectory.duration, count + 1)


def plot_cartesian(robot: Robot, trajectory: ViaPointSpline, dt: float = 0.01) -> Figure:
    """x, y and z of the end effector over time, one panel each (paper Fig. 12).

    The end effector is the last of ``robot.link_frames`` (the tool frame by default), in the
    world frame, metres. Via-point times are dotted.
    """
    trajectory = _check_trajectory("trajectory", trajectory)
    robot = _check_robot(robot, trajectory.dof)
    t = _sample_times(trajectory, dt)
    p = _tool_positions(robot, trajectory, t)
    at_via = _tool_positions(robot, trajectory, trajectory.via_times)
    fig = _figure(8.0, 7.0)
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


def _box_corners(half: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """The 8 corners ``(8, 3)`` in :meth:`LinkBox.corners` order (index ``4 ix + 2 iy + iz``)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return (signs * half) @ pose[:3, :3].T + pose[:3, 3]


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


def _obstacle_outline(part: object) -> tuple[str, object]:
    """``("surface", (X, Y, Z))`` or ``("polygons", list of (k, 3))`` describing one convex part."""
    pose = part.pose()
    if isinstance(part, Box):
        corners = _box_corners(part.size / 2.0, pose)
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


def _describe(part: object) -> str:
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


def _draw_obstacle(ax, part: object, color: str, label: str):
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
    trajectories: Sequence[tuple[ViaPointSpline, str]],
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
        Boxes drawn as wireframes (12 edges each) for the arm, together with a polyline through
        the joint origins.
    trajectories : sequence of (ViaPointSpline, label)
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

    fig = _figure(10.0, 8.0)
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
    for i, (part, color) in enumerate(zip(parts, colors)):
        cloud.append(_draw_obstacle(ax, part, color, f"obstacle {i + 1}: {_describe(part)}"))

    cmap = colormaps["viridis"]
    arm_colors: list[np.ndarray] = []
    for n, t in enumerate(times):
        poses = robot.forward_kinematics(first(t))
        segments = []
        for box in links:
            corners = box.corners(poses[box.joint])
            segments += [corners[[a, b]] for a, b in _BOX_EDGES]
            cloud.append(corners)
        n_edges = len(segments)
        skeleton = np.vstack([np.zeros(3), poses[: robot.dof, :3, 3], poses[-1, :3, 3]])
        segments += [skeleton[j : j + 2] for j in range(skeleton.shape[0] - 1)]
        color = np.array(cmap(0.85 * n / max(len(times) - 1, 1)))
        # Thin, faint box edges and a bold skeleton through the joint origins: the boxes show
        # the volume that is checked, the skeleton which instant a box belongs to.
        faint = np.r_[color[:3], 0.4]
        segment_colors = [faint] * n_edges + [color] * (len(segments) - n_edges)
        widths = [0.7] * n_edges + [2.4] * (len(segments) - n_edges)
        arm = Line3DCollection(segments, colors=segment_colors, linewidths=widths)
        arm.set_gid("arm")
        arm.set_label(f"arm at t = {t:.2f} s")
        ax.add_collection3d(arm)
        arm_colors.append(color)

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
            handles[i] = Line2D([], [], color=next(skeleton_colors), lw=2.4, label=h.get_label())
    fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize="small")
    return fig


def plot_clearance(
    checker: CollisionChecker,
    trajectories: Sequence[tuple[ViaPointSpline, str]],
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
    trajectories : sequence of (ViaPointSpline, label)
    margin : float
        Required clearance (m), drawn as a horizontal line.
    certified : float or sequence of (float or None), optional
        Certified minimum clearance (m) over the continuous motion, e.g.
        ``PlanResult.clearance``: a float for the first trajectory, or one entry per trajectory
        (``None`` to skip one). Drawn as a dotted line in the trajectory's colour.
    samples : int
        Samples per trajectory, >= 2.

    Distances are shown in mm. Artists carry the gids ``"clearance"``, ``"minimum"``,
    ``"certified"``, ``"margin"`` and ``"collision-zone"``; both panels draw the same ones.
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

    curves = []
    for trajectory, label in items:
        t = np.linspace(0.0, trajectory.duration, int(samples))
        curves.append((t, checker.distances(trajectory(t)).distance * 1e3, label))
    lowest = min(float(d.min()) for _, d, _ in curves)
    for c in marks:
        if c is not None:
            lowest = min(lowest, 1e3 * c)

    fig = _figure(9.0, 7.0)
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
        for i, ((t, d, label), mark) in enumerate(zip(curves, marks)):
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
                label=f"  sampled minimum {d[k]:.1f} mm at t = {t[k]:.2f} s",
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


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> None:
    """Write ``fig`` as a PNG at 120 dpi and close it.

    Figures from this module are not registered with ``pyplot`` and are freed once unreferenced;
    a figure made with ``pyplot`` is closed there too.
    """
    from matplotlib.figure import Figure

    if not isinstance(fig, Figure):
        raise InvalidInput(f"fig must be a matplotlib Figure, got {type(fig).__name__}")
    fig.savefig(os.fspath(path), dpi=120, format="png")
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None and getattr(fig.canvas, "manager", None) is not None:
        pyplot.close(fig)
