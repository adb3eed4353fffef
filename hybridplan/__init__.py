"""hybridplan: time-jerk optimal trajectories through joint-space via-points.

A quintic B-spline through the via-points (Zhang & Shi, Robotica 2021), exact kinematic limits, a
constrained multi-objective particle swarm over the time intervals, an optional Ipopt refinement of
its members, and Pareto tools to measure the front and pick one trajectory.
"""

from .collision import CollisionChecker
from .config import BoundaryConditions, Limits, PlannerConfig, RefineConfig, SwarmConfig
from .errors import HybridplanError, InvalidInput, NotSupportedYet, PlanningFailed
from .geometry import Box, Capsule, ConvexHull, Cylinder, LinkBox, Sphere, Union
from .parallel import TaskResult, plan_many
from .planner import plan
from .problem import TrajectoryProblem
from .refine import ReferenceFront, Refinement, Refiner, reference_front
from .result import Evaluation, Front, History, Metrics, PlanResult
from .robot import Robot, puma560
from .scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from .spline import TrajectorySamples, ViaPointSpline

__version__ = "0.1.0"

__all__ = [
    "BoundaryConditions",
    "Box",
    "Capsule",
    "CollisionChecker",
    "ConvexHull",
    "Cylinder",
    "LinkBox",
    "Sphere",
    "Union",
    "Evaluation",
    "Front",
    "History",
    "HybridplanError",
    "InvalidInput",
    "Limits",
    "Metrics",
    "NotSupportedYet",
    "PlanResult",
    "PlannerConfig",
    "PlanningFailed",
    "ReferenceFront",
    "RefineConfig",
    "Refinement",
    "Refiner",
    "Robot",
    "Scenario",
    "ScenarioError",
    "SwarmConfig",
    "TaskResult",
    "TrajectoryProblem",
    "TrajectorySamples",
    "ViaPointSpline",
    "load_scenario",
    "parse_scenario",
    "plan",
    "plan_many",
    "puma560",
    "reference_front",
]
