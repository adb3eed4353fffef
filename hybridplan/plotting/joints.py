"""Figures of joint trajectories: positions and derivatives against their limits (Figs. 9-10)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..config import Limits
from ..errors import InvalidInput
from ..trajectory.spline import TrajectorySamples, ViaPointSpline
from ..trajectory.steps import Trajectory
from ._common import (
    DEG_UNITS,
    ORDER_NAMES,
    SI_UNITS,
    angle_factor,
    check_limits,
    check_trajectory,
    figure,
)

if TYPE_CHECKING:  # only for annotations; never imported at run time by this module's import
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def _limit_band(limits: Limits, order: int) -> tuple[np.ndarray, np.ndarray] | None:
    """``(lower, upper)`` per joint for derivative ``order``, or None without position limits."""
    if order == 0:
        if limits.position is None:
            return None
        return limits.position[:, 0], limits.position[:, 1]
    bound = (limits.velocity, limits.acceleration, limits.jerk)[order - 1]
    return -bound, bound


def plot_joints(
    trajectory: Trajectory,
    limits: Limits | None = None,
    order: int = 0,
    deg: bool = True,
    dt: float = 0.01,
    joint_names: Sequence[str] | None = None,
    prismatic: Sequence[bool] | None = None,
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
    joint_names : sequence of str, optional
        Legend labels (for example ``Robot.joint_names``); ``joint 1`` ... by default.
    prismatic : sequence of bool, optional
        Which joints are prismatic (``Robot.prismatic``): shown in metres whatever ``deg``.

    The axis spans the curves. Limits far beyond them (a jerk limit the motion uses a
    fraction of) stay off the axis, and a note in the panel says how much of its limit the
    motion uses, so the curves are not squashed flat.
    """
    check_trajectory("trajectory", trajectory)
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
    labels = _joint_labels(joint_names, prismatic, trajectory.dof)
    samples = trajectory.sample(dt)
    fig = figure(9.0, 5.0)
    ax = fig.add_subplot()
    handles = _draw_joint_order(ax, trajectory, samples, limits, order, deg, labels)
    name = ORDER_NAMES[order]
    ax.set_title(f"Joint {name}, T = {trajectory.duration:.3f} s")
    ax.legend(handles=handles, loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    return fig


def _joint_labels(
    names: Sequence[str] | None, prismatic: Sequence[bool] | None, dof: int
) -> tuple[list[str], np.ndarray]:
    """The legend labels and the prismatic flags ``(dof,)``, checked."""
    if names is None:
        labels = [f"joint {j + 1}" for j in range(dof)]
    else:
        labels = [str(n) for n in names]
        if len(labels) != dof:
            raise InvalidInput(f"joint_names has {len(labels)} names for {dof} joints")
    flags = np.zeros(dof, bool) if prismatic is None else np.asarray(prismatic, dtype=bool)
    if flags.shape != (dof,):
        raise InvalidInput(f"prismatic must have one flag per joint ({dof}), got {flags.shape}")
    return labels, flags


# A limit stays on the axis when the motion reaches at least this fraction of it.
_SHOWN_FROM = 0.25


def _draw_joint_order(
    ax: Axes,
    trajectory: Trajectory,
    samples: TrajectorySamples,
    limits: Limits | None,
    order: int,
    deg: bool,
    labels: tuple[list[str], np.ndarray],
) -> list:
    """Draw derivative ``order`` of every joint, its limits and the knot times on ``ax``;
    returns the legend handles (the joints, then proxies for the dashed and dotted lines)."""
    from matplotlib.lines import Line2D

    names, prismatic = labels
    # Per joint: angles in degrees when asked, a prismatic joint's positions in metres.
    k = np.where(prismatic, 1.0, angle_factor(deg))
    units = DEG_UNITS if deg else SI_UNITS
    unit = units[order]
    if prismatic.any():
        unit = f"{unit}; prismatic m{SI_UNITS[order].removeprefix('rad')}"
    name = ORDER_NAMES[order]
    values = (samples.position, samples.velocity, samples.acceleration, samples.jerk)[order] * k
    for j in range(trajectory.dof):
        ax.plot(samples.t, values[:, j], lw=1.5, color=f"C{j}", gid="joint", label=names[j])
    if order == 0:
        for j in range(trajectory.dof):
            ax.plot(
                trajectory.via_times,
                trajectory.via[:, j] * k[j],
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
        lower, upper = band[0] * k, band[1] * k
        for j in range(trajectory.dof):
            for value in (lower[j], upper[j]):
                if np.isfinite(value):
                    ax.axhline(value, ls="--", lw=1, color=f"C{j}", alpha=0.8, gid="limit")
        finite = np.isfinite(lower) & np.isfinite(upper)
        if order == 0:
            span = max(high - low, 1e-12)
            shown = bool(np.all(high - lower[finite] <= 2 * span)) and bool(
                np.all(upper[finite] - low <= 2 * span)
            )
            note = "position limits beyond the axis"
        else:
            use = float(np.max(np.abs(values).max(axis=0) / upper))
            shown = use >= _SHOWN_FROM
            note = f"limits beyond the axis: the motion uses {100 * use:.2g} % of them"
        if shown:
            if finite.any():
                low = min(low, float(lower[finite].min()))
                high = max(high, float(upper[finite].max()))
        else:
            ax.text(
                0.99,
                0.97,
                note,
                transform=ax.transAxes,
                ha="right",
                va="top",
                fontsize="small",
                color="0.3",
                gid="limit-note",
            )
        # A neutral proxy: the lines themselves are in each joint's colour.
        handles.append(Line2D([], [], ls="--", lw=1, color="0.4", label="limits (joint colour)"))
    for t in trajectory.via_times:
        ax.axvline(t, ls=":", lw=1, color="0.3", gid="via-time")
    handles.append(Line2D([], [], ls=":", lw=1, color="0.3", label="via-point times"))
    if isinstance(trajectory, ViaPointSpline):
        # The virtual points only add knots; showing them explains where the spans change (a
        # jerk-step motion has none).
        for t in trajectory.times[[1, -2]]:
            ax.axvline(t, ls="-.", lw=0.8, color="0.6", gid="virtual-time")
        handles.append(Line2D([], [], ls="-.", lw=0.8, color="0.6", label="virtual-point times"))
    pad = 0.06 * (high - low) if high > low else 1.0
    ax.set_ylim(low - pad, high + pad)
    ax.set_xlim(0.0, trajectory.duration)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"joint {name} ({unit})")
    ax.grid(True, alpha=0.3)
    return handles


def plot_joint_kinematics(
    trajectory: Trajectory,
    limits: Limits | None = None,
    deg: bool = True,
    dt: float = 0.01,
    joint_names: Sequence[str] | None = None,
    prismatic: Sequence[bool] | None = None,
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
    joint_names, prismatic : optional
        Legend labels and the prismatic joints (metres), as for :func:`plot_joints`.
    """
    trajectory = check_trajectory("trajectory", trajectory)
    limits = check_limits(limits, trajectory.dof)
    labels = _joint_labels(joint_names, prismatic, trajectory.dof)
    samples = trajectory.sample(dt)
    fig = figure(12.0, 7.5)
    axes = fig.subplots(2, 2, sharex=True)
    handles: list = []
    for order, ax in enumerate(axes.ravel()):
        handles = _draw_joint_order(ax, trajectory, samples, limits, order, deg, labels)
        ax.set_title(f"joint {ORDER_NAMES[order]}")
    for ax in axes[0]:
        ax.set_xlabel("")
    fig.suptitle(f"Joint kinematics, T = {trajectory.duration:.3f} s")
    fig.legend(handles=handles, loc="outside right center", fontsize="small")
    return fig
