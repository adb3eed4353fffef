"""What :func:`hybridplan.plan` returns: the front, the selection, how it went, and its inputs."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .config import PlannerConfig
from .errors import InvalidInput
from .inputs import PlanInputs
from .optimize.cmopso import History
from .optimize.diagnosis import Diagnosis
from .optimize.front import Front, Metrics, PlanStatus
from .optimize.problem import Evaluation, TrajectoryProblem
from .optimize.refine import Refinement
from .optimize.shape.front import ShapeFront
from .trajectory.spline import ViaPointSpline
from .trajectory.steps import Trajectory

if TYPE_CHECKING:
    from numpy.typing import ArrayLike


@dataclass(frozen=True, eq=False)
class PlanResult:
    """What :func:`hybridplan.plan` returns.

    ``status`` says how the plan ended (:class:`PlanStatus`: ``OK``, ``INFEASIBLE`` when no
    member satisfies every limit, ``COLLIDING`` when every member collides), ``message`` the
    same in words. ``trajectory`` is the selected member as a :class:`ViaPointSpline`;
    ``selected`` its index in ``front``, picked by ``config.select`` (the fuzzy knee by
    default, :class:`hybridplan.Selection`); ``selection_met`` is false when no feasible member
    met that rule's budget (the nearest was selected; ``message`` says so) or none is feasible;
    ``clearance`` its certified clearance (m). When no feasible member was found, ``selected``
    is the least violating member. ``timings`` are
    wall seconds per stage (``swarm`` and ``refinement`` apart).

    With refinement on, ``refinements`` holds one :class:`hybridplan.optimize.refine.Refinement`
    per Ipopt solve (before/after objectives, what was solved, why a result was kept or
    rejected), and ``swarm_front``/``swarm_metrics`` the front before refinement; otherwise they
    are empty.

    ``inputs`` is what the plan was made from (via-points, the limits actually used, robot and
    link boxes, obstacles, end conditions), ``config`` the configuration and ``problem`` the
    :class:`TrajectoryProblem` they made; :meth:`member` rebuilds any member of the front and
    :meth:`evaluate` checks members again exactly.

    With shape freedom (``PlannerConfig(shape=...)``), ``shape`` is the front of both families
    (:class:`hybridplan.optimize.shape.ShapeFront`: its ``members`` are trajectories, each
    member's ``family`` says which) and ``trajectory`` is its selected member, which may be a
    :class:`hybridplan.trajectory.steps.JerkStepTrajectory`; ``front``, ``selected``,
    ``metrics`` and :meth:`member` stay those of the paper family.

    When no feasible member was found, ``diagnosis`` says what stood in the way and what could
    help (:class:`hybridplan.Diagnosis`; also in ``message``); it is ``None`` otherwise.
    """

    status: PlanStatus
    message: str
    front: Front
    selected: int
    trajectory: Trajectory
    metrics: Metrics
    history: History
    timings: dict[str, float]
    evaluations: int
    clearance: float
    inputs: PlanInputs = field(repr=False)
    config: PlannerConfig = field(repr=False)
    problem: TrajectoryProblem = field(repr=False)
    refinements: tuple[Refinement, ...] = ()
    swarm_front: Front | None = field(repr=False, default=None)
    swarm_metrics: Metrics | None = None
    shape: ShapeFront | None = None
    diagnosis: Diagnosis | None = None
    selection_met: bool = True

    @property
    def success(self) -> bool:
        """Whether a feasible member was found (:attr:`PlanStatus.OK`)."""
        return self.status is PlanStatus.OK

    @property
    def seed(self) -> int:
        return self.config.seed

    def _index(self, i: object) -> int:
        m = len(self.front)
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not -m <= i < m:
            raise InvalidInput(f"member index must be an integer in [{-m}, {m}), got {i!r}")
        return int(i) % m

    def member(self, i: int) -> ViaPointSpline:
        """Member ``i`` of :attr:`front` as a trajectory (``member(selected)`` is
        :attr:`trajectory`)."""
        return self.problem.spline(self.front.intervals[self._index(i)])

    def evaluate(self, members: ArrayLike | None = None) -> Evaluation:
        """Objectives, exact limit excess, certified clearance and violation of the front's
        members ``members`` (indices; all by default), computed again from :attr:`inputs`."""
        index = np.arange(len(self.front))
        if members is not None:
            index = np.array([self._index(i) for i in np.atleast_1d(members).tolist()], int)
        return self.problem.evaluate(self.front.intervals[index])
