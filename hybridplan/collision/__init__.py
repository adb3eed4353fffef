"""Collision: obstacle shapes, distances to the robot's link boxes, clearance over the motion.

- :mod:`.shapes`: convex obstacles and their unions.
- :mod:`.kinematics`: the link boxes' frames for whole batches of configurations.
- :mod:`.broadphase`: vectorised bounds on every pair's distance.
- :mod:`.narrowphase`: GJK (coal) for the pairs the bounds leave open.
- :mod:`.certificate`: clearance certified over the continuous motion.
- :mod:`.checker`: :class:`CollisionChecker`, which wires them.
- :mod:`.gradients`: distances with exact gradients as a CasADi callback, for the refinement.
"""

from .certificate import Clearance, Profiles
from .checker import CollisionChecker, Distances, PairDistance
from .shapes import Box, Capsule, ConvexHull, Cylinder, Sphere, Union, as_obstacles

__all__ = [
    "Box",
    "Capsule",
    "Clearance",
    "CollisionChecker",
    "ConvexHull",
    "Cylinder",
    "Distances",
    "PairDistance",
    "Profiles",
    "Sphere",
    "Union",
    "as_obstacles",
]
