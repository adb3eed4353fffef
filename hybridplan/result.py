"""Result dataclasses shared by the stages: Evaluation, Front, Metrics, History, PlanResult."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from .errors import InvalidInput
from .limits import Extrema
from .spline import ViaPointSpline


@dataclass(frozen=True)
class Evaluation:
    """Objectives and constraint violation of a batch of candidates.

    Attributes
    ----------
    objectives : (m, 2)
        ``(S1, S2)``: duration (s) and summed RMS jerk (rad/s^3).
    violation : (m,)
        ``cv`` of eq. (2) with fixed scales: the sum over joints and derivative orders of the
        excess over the limit divided by the half-width of the allowed band (the limit itself for
        velocity, acceleration and jerk). ``0`` means feasible.
    excess : (m, 4, dof)
        The scaled excess per derivative order (position, velocity, acceleration, jerk) and joint.
    time_scale : (m,)
        The smallest factor on every interval that meets the velocity, acceleration and jerk
        limits exactly (``< 1``: the candidate could run faster; ``inf``: it leaves the position
        limits, which no time scaling repairs). See :func:`hybridplan.limits.limit_check`.
    clearance : (m,)
        Certified minimum distance (m) between the arm and the obstacles over the whole motion
        (``inf`` without obstacles), refined only as far as needed to decide the margin.
    collision : (m,)
        The collision term ``lambda(d)`` of eq. (2) included in ``violation``: 0 when the
        certified clearance exceeds the margin, else ``1 + (margin - clearance) / 0.1 m``.
    """

    objectives: np.ndarray
    violation: np.ndarray
    excess: np.ndarray
    time_scale: np.ndarray
    clearance: np.ndarray
    collision: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        return self.violation == 0.0

    def take(self, index: np.ndarray) -> Evaluation:
        """The evaluation of the candidates ``index`` (indices or a boolean mask), in that order."""
        return Evaluation(*(getattr(self, f.name)[index] for f in fields(self)))

    @staticmethod
    def concatenate(parts: Sequence[Evaluation]) -> Evaluation:
        """The evaluations of consecutive batches as one, rows in the order given."""
        if not parts:
            raise InvalidInput("concatenate needs at least one Evaluation")
        return Evaluation(
            *(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Evaluation))
        )


@dataclass(frozen=True)
class History:
    """Per-iteration record of the swarm, iteration 0 being the initial population.

    ``hypervolume`` is that of the repository's feasible members with respect to
    :attr:`Metrics.reference_point` (0 while none is feasible).
    """

    archive_size: np.ndarray
    feasible_fraction: np.ndarray
    hypervolume: np.ndarray
    evaluations: np.ndarray


@dataclass(frozen=True)
class Front:
    """The returned Pareto front, sorted by duration.

    ``intervals`` ``(m, n_h)`` s, ``objectives`` ``(m, 2)`` (s, rad/s^3), ``violation`` ``(m,)``,
    ``membership`` ``(m,)`` the normalised fuzzy membership of eq. (19) (``nan`` for infeasible
    members), ``extrema`` the exact extrema of every member, ``clearance`` ``(m,)`` the certified
    minimum distance to the obstacles over each member's whole motion (m; ``inf`` without
    obstacles).
    """

    intervals: np.ndarray
    objectives: np.ndarray
    violation: np.ndarray
    membership: np.ndarray
    extrema: Extrema
    clearance: np.ndarray

    def __len__(self) -> int:
        return int(self.objectives.shape[0])


@dataclass(frozen=True)
class Metrics:
    """Front quality.

    ``sp``/``delta`` are eqs. (16)-(17) in raw SI objective units (s and rad/s^3). The paper
    reports them with the jerk in deg/s^3, which changes the raw values: recompute with
    :func:`hybridplan.pareto.spacing` on converted objectives to compare (the paper example does).
    The ``_normalized`` ones use objectives scaled to ``[0, 1]`` over the front.
    ``delta_with_reference`` says whether ``d_f``/``d_l`` were measured against a reference
    front (otherwise they are 0). ``hypervolume`` is in s·rad/s^3
    with respect to ``reference_point``; ``hypervolume_normalized`` divides by the area of the box
    between the ideal point ``(sum of lower interval bounds, 0)`` and the reference point.
    """

    sp: float
    sp_normalized: float
    delta: float
    delta_normalized: float
    delta_with_reference: bool
    hypervolume: float
    hypervolume_normalized: float
    reference_point: np.ndarray
    min_time: float
    max_time: float
    min_jerk: float
    max_jerk: float


@dataclass(frozen=True)
class PlanResult:
    """What :func:`hybridplan.plan` returns.

    ``trajectory`` is the selected member as a :class:`ViaPointSpline`; ``selected`` its index in
    ``front``; ``clearance`` its certified clearance (m). When no feasible member was found
    ``success`` is false, ``selected`` is the least violating member and ``message`` says so.
    ``timings`` are wall seconds per stage (``swarm`` and ``refinement`` apart).

    With refinement on, ``refinements`` holds one :class:`hybridplan.refine.Refinement` per
    Ipopt solve (before/after objectives, Ipopt status, why a result was kept or rejected), and
    ``swarm_front``/``swarm_metrics`` the front before refinement; otherwise they are empty.
    """

    front: Front
    selected: int
    trajectory: ViaPointSpline
    metrics: Metrics
    history: History
    timings: dict[str, float]
    success: bool
    message: str
    evaluations: int
    seed: int
    clearance: float = float("inf")
    config: object = field(repr=False, default=None)
    refinements: tuple = ()
    swarm_front: Front | None = field(repr=False, default=None)
    swarm_metrics: Metrics | None = None
