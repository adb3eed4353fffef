"""The front a plan returns: its members sorted and filtered, measured, one of them selected.

:func:`assemble` turns a member set (the swarm's repository, or the refined set) into a
:class:`Front` with exact objectives, extrema and certified clearances, its quality
:class:`Metrics` (SP, Delta, hypervolume) and the fuzzy selection, and says how the plan went
(:class:`PlanStatus`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..config import Selection
from ..trajectory.limits import Extrema
from .pareto import front_mask, hypervolume_2d, spacing, spread
from .problem import TrajectoryProblem
from .selection import select


class PlanStatus(enum.Enum):
    """How a plan ended: a program tests this, a person reads ``PlanResult.message``."""

    OK = "ok"
    """At least one member satisfies every limit and clears every obstacle by the margin."""
    INFEASIBLE = "infeasible"
    """No member is feasible: each violates a limit (some may also collide)."""
    COLLIDING = "colliding"
    """No member is feasible and every member collides (or comes closer than the margin)."""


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
    :func:`hybridplan.optimize.pareto.spacing` on converted objectives to compare (the paper
    example does).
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
class AssembledFront:
    """What :func:`assemble` makes of a member set: the front, the index of the selected
    member, the front's metrics, the status and a one-line message."""

    front: Front
    selected: int
    metrics: Metrics
    status: PlanStatus
    message: str
    selection_met: bool = True


def assemble(
    problem: TrajectoryProblem, X: np.ndarray, selection: Selection | None = None
) -> AssembledFront:
    """Sort a member set ``X`` into a :class:`Front` by duration, select and measure.

    The members are evaluated once more, so the returned objectives and violations come from the
    exact evaluator even for candidates that entered the repository through the scaling law.
    ``selection`` picks the selected member (default: the fuzzy knee, :mod:`.selection`).
    The status is :attr:`PlanStatus.OK` when a member is feasible, else
    :attr:`PlanStatus.COLLIDING` when every member collides and :attr:`PlanStatus.INFEASIBLE`
    otherwise.
    """
    final = problem.evaluate(X)
    order = np.lexsort((final.objectives[:, 1], final.objectives[:, 0]))
    # A member can turn out dominated once evaluated exactly (a time-scaled copy right at a
    # limit or at the margin, where rounding decides): filter again under Definition 2, and
    # keep one of members equal to rounding.
    keep = order[front_mask(final.objectives[order], final.violation[order])]
    X, final = X[keep], final.take(keep)
    F, CV = final.objectives, final.violation
    choice = select(F, CV, selection)
    # Both certificates are valid lower bounds; the swarm's may be the larger where its first
    # grid happened to settle an interval early.
    clearance = np.maximum(problem.certified_clearance(X), final.clearance)
    front = Front(X, F, CV, choice.membership, problem.extrema(X), clearance)
    feasible = CV == 0
    Ff = F[feasible]
    ref = problem.reference_point
    if Ff.shape[0]:
        hv = hypervolume_2d(Ff, ref)
        box = (ref[0] - problem.lower.sum()) * ref[1]
        sp_res = spread(Ff)
        sp_norm = spread(Ff, normalize=True)
        metrics = Metrics(
            sp=spacing(Ff),
            sp_normalized=spacing(Ff, normalize=True),
            delta=sp_res.delta,
            delta_normalized=sp_norm.delta,
            delta_with_reference=sp_res.with_reference,
            hypervolume=float(hv),
            hypervolume_normalized=float(hv / box),
            reference_point=ref,
            min_time=float(Ff[:, 0].min()),
            max_time=float(Ff[:, 0].max()),
            min_jerk=float(Ff[:, 1].min()),
            max_jerk=float(Ff[:, 1].max()),
        )
        status = PlanStatus.OK
        n_ok = int(feasible.sum())
        message = (
            f"{n_ok} feasible members on the front; selected index {choice.index}, "
            f"{choice.message} (T = {F[choice.index, 0]:.4g} s, S2 = {F[choice.index, 1]:.4g} "
            "rad/s^3)"
        )
    else:
        nan = float("nan")
        metrics = Metrics(nan, nan, nan, nan, False, 0.0, 0.0, ref, nan, nan, nan, nan)
        status = PlanStatus.COLLIDING if np.all(final.collision > 0) else PlanStatus.INFEASIBLE
        reason = (
            "no collision-free trajectory found"
            if status is PlanStatus.COLLIDING
            else "no feasible trajectory found: every member violates a limit or collides"
        )
        message = (
            f"{reason}; the least violating member (cv = {CV[choice.index]:.3g}, certified "
            f"clearance {clearance[choice.index]:.4g} m) is returned as selected, infeasible"
        )
    return AssembledFront(front, choice.index, metrics, status, message, choice.met)
