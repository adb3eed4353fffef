"""What the figure modules share: figure creation, units, argument checks, saving."""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

import numpy as np

from ..config import Limits
from ..errors import InvalidInput
from ..optimize.front import Front
from ..trajectory.steps import Trajectory

if TYPE_CHECKING:  # only for annotations; never imported at run time by this module's import
    from matplotlib.figure import Figure

ORDER_NAMES = ("angle", "velocity", "acceleration", "jerk")


SI_UNITS = ("rad", "rad/s", "rad/s$^2$", "rad/s$^3$")


DEG_UNITS = ("deg", "deg/s", "deg/s$^2$", "deg/s$^3$")


def figure(width: float = 8.0, height: float = 5.0) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def angle_factor(deg: bool) -> float:
    return float(np.rad2deg(1.0)) if deg else 1.0


def check_front(front: object) -> Front:
    if not isinstance(front, Front):
        raise InvalidInput(f"front must be a hybridplan.Front, got {type(front).__name__}")
    return front


def check_selected(selected: object, m: int) -> int | None:
    if selected is None:
        return None
    if isinstance(selected, bool) or not isinstance(selected, (int, np.integer)):
        raise InvalidInput(f"selected must be a member index (int) or None, got {selected!r}")
    if not 0 <= selected < m:
        raise InvalidInput(
            f"selected must be in [0, {m - 1}] for a front of {m} members, got {selected}"
        )
    return int(selected)


def check_trajectory(name: str, trajectory: object) -> Trajectory:
    if not isinstance(trajectory, Trajectory):
        raise InvalidInput(
            f"{name} must be a hybridplan.ViaPointSpline or JerkStepTrajectory, got "
            f"{type(trajectory).__name__}"
        )
    return trajectory


def check_limits(limits: object, dof: int) -> Limits | None:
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
