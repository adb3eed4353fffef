"""The paper's benchmark (Zhang & Shi 2021, section 5), and what its reproduction scripts share.

- :mod:`.data`: via-points and limits as published (degrees), our obstacle scenes and the
  blocked-path scenes of shape freedom.
- :mod:`.reproduce`: the scripts' run options and configuration, text tables, summaries.
"""

from .data import (
    ACCELERATION_DEG,
    INTERVAL_BOUNDS,
    JERK_DEG,
    POSITION_DEG,
    SCENE_C_END_DEG,
    VELOCITY_DEG,
    VIA_DEG,
    blocked_scene,
    limits,
    obstacle_scene,
    via,
)

__all__ = [
    "ACCELERATION_DEG",
    "INTERVAL_BOUNDS",
    "JERK_DEG",
    "POSITION_DEG",
    "SCENE_C_END_DEG",
    "VELOCITY_DEG",
    "VIA_DEG",
    "blocked_scene",
    "limits",
    "obstacle_scene",
    "via",
]
