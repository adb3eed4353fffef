"""What a plan is made from: via-points, limits, robot, obstacles and end conditions, checked.

:class:`PlanInputs` is the task of :func:`hybridplan.plan` in the API's units (SI, radians),
with the limits actually used (the robot's position limits filled in where none were given).
A :class:`~hybridplan.PlanResult` keeps it, so any member of its front can be rebuilt and
checked again without the caller's own copies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._validation import as_float_array
from .collision import CollisionChecker, as_obstacles
from .config import BoundaryConditions, Limits, PlannerConfig
from .errors import InvalidInput
from .optimize.problem import TrajectoryProblem
from .robot import LinkBox, Robot, puma560


@dataclass(frozen=True, eq=False)
class PlanInputs:
    """The planning task, validated.

    Parameters
    ----------
    via : (n, dof) array_like
        Via-points in radians (metres for prismatic joints), ``n >= 2``.
    limits : Limits
        Kinematic limits (SI). ``position=None`` takes the robot's joint limits: :attr:`limits`
        then holds them and :attr:`position_from_robot` is true.
    robot : Robot, optional
        Defaults to :func:`hybridplan.puma560`; it carries the link boxes the obstacle
        distances are measured from (:attr:`Robot.links`).
    obstacles : obstacle or sequence of obstacles
        :mod:`hybridplan.collision.shapes` in metres, world frame at the robot base; kept as a
        tuple in the order given.
    boundary : BoundaryConditions, optional
        End velocity, acceleration and jerk; zero by default.
    """

    via: np.ndarray
    limits: Limits
    robot: Robot = field(default_factory=puma560)
    obstacles: tuple = ()
    boundary: BoundaryConditions = field(default_factory=BoundaryConditions)
    position_from_robot: bool = field(init=False, default=False)

    def __post_init__(self) -> None:
        robot = puma560() if self.robot is None else self.robot
        if not isinstance(robot, Robot):
            raise InvalidInput(f"robot must be a hybridplan.Robot, got {type(robot).__name__}")
        object.__setattr__(self, "robot", robot)
        if not isinstance(self.limits, Limits):
            raise InvalidInput(
                f"limits must be a hybridplan.Limits, got {type(self.limits).__name__}"
            )
        # Finiteness and the position limits are checked by the problem.
        via = as_float_array("via", self.via, finite=False)
        if via.ndim != 2 or via.shape[1] != robot.dof:
            raise InvalidInput(
                f"via has shape {via.shape} but the robot {robot.name} has {robot.dof} joints "
                f"(expected (n, {robot.dof}))"
            )
        object.__setattr__(self, "via", via)
        if self.limits.position is None:
            object.__setattr__(self, "limits", self.limits.with_position(robot.position_limits))
            object.__setattr__(self, "position_from_robot", True)
        obstacles = self.obstacles
        listed = tuple(obstacles) if isinstance(obstacles, Sequence) else (obstacles,)
        as_obstacles(listed)  # each item checked, with its index in the message
        object.__setattr__(self, "obstacles", listed)
        boundary = BoundaryConditions() if self.boundary is None else self.boundary
        if not isinstance(boundary, BoundaryConditions):
            raise InvalidInput(
                f"boundary must be a hybridplan.BoundaryConditions, got {type(boundary).__name__}"
            )
        boundary.as_array(robot.dof)  # checks every given end condition against the joints
        object.__setattr__(self, "boundary", boundary)

    @property
    def robot_name(self) -> str:
        return self.robot.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.robot.joint_names

    @property
    def links(self) -> tuple[LinkBox, ...]:
        """The robot's link boxes, the geometry the obstacle distances are measured from."""
        return self.robot.links

    def problem(self, config: PlannerConfig) -> TrajectoryProblem:
        """The :class:`TrajectoryProblem` of these inputs under ``config`` (interval bounds,
        virtual points, margin; a collision checker of ``config``'s resolution when there are
        obstacles)."""
        checker = None
        if self.obstacles:  # every obstacle has at least one convex part
            checker = CollisionChecker(
                self.robot,
                self.obstacles,
                resolution=config.collision_resolution,
                self_collision=config.self_collision,
            )
        return TrajectoryProblem(
            self.via,
            self.limits,
            config.interval_bounds,
            config.virtual_points,
            self.boundary,
            collision=checker,
            margin=config.margin,
        )
