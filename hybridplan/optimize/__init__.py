"""Optimisation: the problem, the swarm, the Pareto tools, the front and the refinement.

- :mod:`.problem`: :class:`TrajectoryProblem`, intervals to objectives and constraint violation.
- :mod:`.cmopso`: the constrained multi-objective particle swarm, pure kernels and the loop.
- :mod:`.pareto`: dominance, SP, Delta, hypervolume, fuzzy selection.
- :mod:`.front`: the returned front, its metrics and status (:func:`assemble`).
- :mod:`.refine`: the Ipopt refinement (the hybrid stage) and a reference front.
"""

from .cmopso import Archive, History, IterationInfo
from .front import AssembledFront, Front, Metrics, PlanStatus, assemble
from .problem import Evaluation, TrajectoryProblem

__all__ = [
    "Archive",
    "AssembledFront",
    "Evaluation",
    "Front",
    "History",
    "IterationInfo",
    "Metrics",
    "PlanStatus",
    "TrajectoryProblem",
    "assemble",
]
