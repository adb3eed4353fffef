"""The obstacle-free benchmark of Zhang & Shi (2021), section 5.1, in one place.

Via-points of Gasparetto & Zanotto (2007) and the kinematic limits of the paper's Table IV, kept
in degrees as published; :func:`via` and :func:`limits` convert them to the API's radians. The
position limits and interval bounds are ours (the paper states neither; DESIGN.md explains why
the PUMA560's own joint range cannot be used).
"""

from __future__ import annotations

import numpy as np

from ..collision.shapes import Box, Cylinder, Sphere
from ..config import Limits
from ..errors import InvalidInput

VIA_DEG = np.array(
    [
        [-10.0, 20.0, 15.0, 150.0, 30.0, 120.0],
        [60.0, 50.0, 100.0, 100.0, 110.0, 60.0],
        [20.0, 120.0, -10.0, 40.0, 90.0, 100.0],
        [55.0, 35.0, 30.0, 10.0, 70.0, 25.0],
    ]
)
VIA_DEG.setflags(write=False)
VELOCITY_DEG = (100.0, 95.0, 100.0, 150.0, 130.0, 110.0)  # deg/s
ACCELERATION_DEG = (60.0, 60.0, 75.0, 70.0, 90.0, 80.0)  # deg/s^2
JERK_DEG = (60.0, 66.0, 85.0, 70.0, 75.0, 70.0)  # deg/s^3
POSITION_DEG = (180.0,) * 6  # |q| <= 180 deg, ours
INTERVAL_BOUNDS = (0.05, 5.0)  # s, each interval; ours


def via() -> np.ndarray:
    """The four via-points, ``(4, 6)`` in radians."""
    return np.deg2rad(VIA_DEG)


def limits() -> Limits:
    """Table IV's velocity, acceleration and jerk limits with ``|q| <= 180 deg``, in SI units."""
    return Limits.from_degrees(VELOCITY_DEG, ACCELERATION_DEG, JERK_DEG, position=POSITION_DEG)


# Scene (c) of section 5.2 ends here instead of at the fourth via-point (deg).
SCENE_C_END_DEG = (120.0, 60.0, 60.0, 100.0, 40.0, 90.0)


def obstacle_scene(name: str) -> tuple[np.ndarray, tuple]:
    """Via-points (rad) and obstacles of our versions of the paper's scenes (a), (b), (c).

    The paper's obstacle sizes and positions are not available. Ours sit where the obstacle-free
    optimum passes (so it collides) while every via configuration stays clear;
    ``examples/paper_obstacles.py`` verifies both and prints the margins.
    """
    wrist = Sphere(radius=0.06, center=np.array([-0.226, -0.362, -0.019]))
    scenes = {
        "a": (via(), (wrist,)),
        "b": (
            via(),
            (wrist, Box(size=np.array([0.1, 0.1, 0.1]), center=np.array([0.49, 0.11, 0.28]))),
        ),
        "c": (
            np.vstack([via()[:-1], np.deg2rad(SCENE_C_END_DEG)]),
            (
                Sphere(radius=0.06, center=np.array([-0.235, -0.32, -0.036])),
                Box(size=np.array([0.1, 0.1, 0.1]), center=np.array([0.44, 0.078, 0.359])),
                Cylinder(radius=0.04, length=0.2, center=np.array([-0.455, -0.274, -0.007])),
            ),
        ),
    }
    if name not in scenes:
        raise InvalidInput(f"scene must be one of {sorted(scenes)}, got {name!r}")
    return scenes[name]


def blocked_scene(name: str) -> tuple[np.ndarray, tuple]:
    """Via-points (rad) and obstacles of three scenes where timing alone finds nothing fast: an
    obstacle on the path of the paper family's fast members, so that shape freedom
    (``PlannerConfig(shape=...)``) is needed to plan them well.

    - ``"sphere"``: radius 4 cm where the wrist passes at 80 % of the fastest obstacle-free
      trajectory, 4.4 mm from the wrist box at via-point 2. Timing alone clears it only by
      slow detours (about 13.3 s, clearing by 2 mm, where shape freedom takes 8.4 s): the
      certificate's per-box motion bound proves those, the chain-wide one could not;
    - ``"near-via"``: radius 2.6 cm by the forearm's path 0.47 s before via-point 2, 5.7 mm
      from the forearm at that via configuration;
    - ``"mid-segment"``: radius 5 cm where the wrist passes in the middle of the segment from
      via-point 1 to via-point 2, at least 3.6 cm from every via configuration.

    ``benchmarks/bench_shape.py`` plans all three; the tests check that the paper family alone
    finds no collision-free member of the other two.
    """
    scenes = {
        "sphere": Sphere(radius=0.04, center=np.array([-0.084, -0.256, 0.553])),
        "near-via": Sphere(radius=0.026, center=np.array([-0.381, -0.396, 0.308])),
        "mid-segment": Sphere(radius=0.05, center=np.array([-0.105, -0.319, 0.026])),
    }
    if name not in scenes:
        raise InvalidInput(f"blocked scene must be one of {sorted(scenes)}, got {name!r}")
    return via(), (scenes[name],)
