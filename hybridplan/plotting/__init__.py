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

- :mod:`.fronts`: fronts, the refinement, shape freedom's front of both families,
  memberships, relative gaps, the swarm's history.
- :mod:`.joints`: joint positions and derivatives against their limits.
- :mod:`.workspace`: the tool path, the arm among the obstacles, the clearance over time.
- :mod:`.animation`: the motion as a self-contained HTML page (plotly, not matplotlib).
"""

from ._common import save_figure
from .animation import animation_figure, write_animation
from .fronts import (
    plot_front,
    plot_history,
    plot_membership,
    plot_refinement,
    plot_relative_gaps,
    plot_shape_front,
)
from .joints import plot_joint_kinematics, plot_joints
from .workspace import plot_cartesian, plot_clearance, plot_path_3d

__all__ = [
    "animation_figure",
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
    "plot_shape_front",
    "save_figure",
    "write_animation",
]
