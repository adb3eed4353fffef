"""hybridplan: time-jerk optimal trajectories through joint-space via-points.

A quintic B-spline through the via-points (Zhang & Shi, Robotica 2021), exact kinematic limits, a
constrained multi-objective particle swarm over the time intervals, an optional Ipopt refinement of
its members, optional shape freedom (the jerk-step family, whose shape between via-points is
free), and Pareto tools to measure the front and pick one trajectory.

The subpackages follow the pipeline: :mod:`.robot` (kinematics, link boxes) ->
:mod:`.trajectory` (the spline, exact limits) -> :mod:`.collision` (obstacles, certified
clearance) -> :mod:`.optimize` (problem, swarm, Pareto tools, refinement) -> :mod:`.execution`
(workers, many plans) and the edges :mod:`.io` (scenario files, export), :mod:`.plotting`,
:mod:`.paper`; :func:`plan` (:mod:`.planner`) wires them.
"""

from . import paper
from .collision import Box, Capsule, CollisionChecker, ConvexHull, Cylinder, Sphere, Union
from .config import (
    BoundaryConditions,
    Limits,
    PlannerConfig,
    RefineConfig,
    Selection,
    SelectRule,
    ShapeConfig,
    SwarmConfig,
)
from .errors import HybridplanError, InvalidInput, NotSupportedYet, OutputFailed, PlanningFailed
from .execution.many import TaskResult, plan_many
from .inputs import PlanInputs
from .io import Scenario, ScenarioError, load_scenario, parse_scenario
from .optimize import (
    Advice,
    Diagnosis,
    Evaluation,
    Front,
    History,
    Metrics,
    PlanStatus,
    TrajectoryProblem,
)
from .optimize.refine import (
    ReferenceFront,
    Refinement,
    Refiner,
    RefineReason,
    SolveKind,
    SolveOutcome,
    reference_front,
)
from .optimize.shape import Family, ShapeFront, ShapeSolve, jerk_limited_min_time
from .planner import plan
from .result import PlanResult
from .robot import LinkBox, Robot, puma560
from .trajectory import JerkStepTrajectory, TrajectorySamples, ViaPointSpline

__version__ = "0.1.0"

__all__ = [
    "Advice",
    "BoundaryConditions",
    "Box",
    "Capsule",
    "CollisionChecker",
    "ConvexHull",
    "Cylinder",
    "Diagnosis",
    "LinkBox",
    "Sphere",
    "Union",
    "Evaluation",
    "Family",
    "Front",
    "History",
    "HybridplanError",
    "InvalidInput",
    "JerkStepTrajectory",
    "Limits",
    "Metrics",
    "NotSupportedYet",
    "OutputFailed",
    "PlanInputs",
    "PlanResult",
    "PlanStatus",
    "PlannerConfig",
    "PlanningFailed",
    "ReferenceFront",
    "RefineConfig",
    "RefineReason",
    "Refinement",
    "Refiner",
    "Robot",
    "Scenario",
    "ScenarioError",
    "SelectRule",
    "Selection",
    "SolveKind",
    "ShapeConfig",
    "ShapeFront",
    "ShapeSolve",
    "SolveOutcome",
    "SwarmConfig",
    "TaskResult",
    "TrajectoryProblem",
    "TrajectorySamples",
    "ViaPointSpline",
    "jerk_limited_min_time",
    "load_scenario",
    "paper",
    "parse_scenario",
    "plan",
    "plan_many",
    "puma560",
    "reference_front",
]
