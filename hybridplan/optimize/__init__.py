"""Optimisation: the problem, the swarm, the Pareto tools, the front and the refinement.

- :mod:`.problem`: :class:`TrajectoryProblem`, intervals to objectives and constraint violation.
- :mod:`.cmopso`: the constrained multi-objective particle swarm, pure kernels and the loop.
- :mod:`.pareto`: dominance, SP, Delta, hypervolume, fuzzy selection.
- :mod:`.front`: the returned front, its metrics and status (:func:`assemble`).
- :mod:`.diagnosis`: why a plan found no feasible member and what would help.
- :mod:`.refine`: the Ipopt refinement (the hybrid stage) and a reference front.
"""

from .cmopso import Archive, History, IterationInfo
from .diagnosis import Advice, Diagnosis
from .front import AssembledFront, Front, Metrics, PlanStatus, assemble
from .problem import Evaluation, TrajectoryProblem

__all__ = [
    "Advice",
    "Archive",
    "AssembledFront",
    "Diagnosis",
    "Evaluation",
    "Front",
    "History",
    "IterationInfo",
    "Metrics",
    "PlanStatus",
    "TrajectoryProblem",
    "assemble",
]
