"""The front of both families: the paper family's members and the jerk-step family's solves.

:func:`shape_front` takes the paper family's front (swarm, refined or not) and adds the richer
family's: one minimum-time solve started from the paper front's fastest member (with obstacles,
one from each of five members spread over the faster half of its durations), then
``ShapeConfig.points`` jerk-minimising solves at time budgets spread evenly between that minimum
and the paper front's longest duration, each started from the previous solution slowed down to
its budget (a feasible start: slowing a motion keeps its path and lowers every derivative). Every
solve is checked exactly (:meth:`StepProgram.finish`); the feasible ones and the paper front's
feasible members are filtered together into one front, from which the fuzzy rule selects.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...config import Selection, ShapeConfig
from ...errors import InvalidInput
from ...trajectory.steps import JerkStepTrajectory, Trajectory
from ..front import Front
from ..pareto import front_mask, hypervolume_2d
from ..problem import TrajectoryProblem
from ..refine.records import SolveOutcome
from ..selection import select
from .exchange import StepExchange
from .program import Objective, StepProgram


class Family(enum.Enum):
    """Which family a member of :class:`ShapeFront` comes from."""

    PAPER = "paper"
    """The paper's quintic B-spline with two virtual points (:class:`ViaPointSpline`)."""
    JERK_STEP = "jerk-step"
    """The jerk-step family (:class:`JerkStepTrajectory`)."""


@dataclass(frozen=True)
class ShapeSolve:
    """One solve of the jerk-step family: what it minimised (``objective``, within ``budget``
    s for the jerk), how it ended, whether its exactly checked result is feasible and joined
    the candidates, its objectives (``nan`` without a usable point), its certified clearance
    (m, ``inf`` without obstacles) and cost (Ipopt iterations of the last round, exchange
    rounds, wall seconds)."""

    objective: Objective
    budget: float | None
    outcome: SolveOutcome
    feasible: bool
    duration: float
    jerk: float
    clearance: float
    iterations: int
    rounds: int
    seconds: float


@dataclass(frozen=True)
class ShapeFront:
    """The front of both families, sorted by duration.

    ``members`` are trajectories (each callable as ``member(t, nu)``, with ``duration``,
    ``via_times`` and ``sample``), ``family`` says which family each comes from,
    ``objectives`` ``(m, 2)`` (s, rad/s^3), ``violation`` ``(m,)`` (zero: only feasible
    members join, unless nothing is feasible, when the paper front's least violating member
    stands alone), ``clearance`` ``(m,)`` the certified clearance (m, ``inf`` without
    obstacles), ``membership`` the fuzzy membership and ``selected`` the member the plan's
    selection rule picks (``selection_met``: whether a feasible member met it).
    ``hypervolume`` is at the problem's reference point, like the paper front's.
    ``min_time`` is the jerk-step family's minimum time, ``paper_min_time`` the paper front's
    (both ``nan`` when that family has no feasible member). ``solves`` records every solve,
    ``steps`` the steps per segment, ``seconds`` the wall time (building the NLP included).
    """

    members: tuple[Trajectory, ...]
    family: tuple[Family, ...]
    objectives: np.ndarray
    violation: np.ndarray
    clearance: np.ndarray
    membership: np.ndarray
    selected: int
    hypervolume: float
    min_time: float
    paper_min_time: float
    solves: tuple[ShapeSolve, ...]
    steps: np.ndarray
    seconds: float
    selection_met: bool = True

    def __len__(self) -> int:
        return len(self.members)

    @property
    def trajectory(self) -> Trajectory:
        """The selected member."""
        return self.members[self.selected]


# With obstacles the minimum time has local minima (the path can pass an obstacle in more ways
# than one): the minimum-time solve starts from this many paper-front members, spread over the
# fastest _START_SHARE of its durations, and the budget solves go on from the best. Measured on
# the blocked sphere scene (seeds 0-2), the solves from the members of one front ended between
# 8.41 and 8.71 s; the best of the fastest member alone 8.57 / 8.63 / 8.41 s, of three over the
# fastest 30 % the same, of five over 50 % 8.52 / 8.42 / 8.41 s, for about 1 s more (a time
# solve from a feasible start takes 0.3-0.6 s).
_TIME_STARTS_WITH_OBSTACLES = 5
_START_SHARE = 0.5


def seconds_text(value: float) -> str:
    """A minimum time for messages: ``"8.4932 s"``, or ``"none feasible"`` for ``nan``."""
    return f"{value:.4f} s" if np.isfinite(value) else "none feasible"


def segment_steps(durations: np.ndarray, total: int) -> np.ndarray:
    """``total`` steps shared among segments in proportion to their ``durations`` (largest
    remainders first), at least 3 in the first and last segment (each holds a short end step)
    and 1 in every other."""
    floor = np.ones(len(durations), int)
    floor[[0, -1]] = 3
    spare = total - int(floor.sum())
    if spare < 0:
        raise InvalidInput(
            f"shape steps = {total} is too few for {len(durations)} segments: at least "
            f"{int(floor.sum())} are needed"
        )
    share = durations / durations.sum() * spare
    counts = floor + np.floor(share).astype(int)
    order = np.argsort(-(share - np.floor(share)), kind="stable")
    counts[order[: total - int(counts.sum())]] += 1
    return counts


def shape_front(
    problem: TrajectoryProblem,
    config: ShapeConfig,
    paper: Front,
    callback: Callable[[ShapeSolve], None] | None = None,
    selection: Selection | None = None,
) -> ShapeFront:
    """The jerk-step family's solves and the paper front, filtered into one front;
    ``callback`` is called with each :class:`ShapeSolve` as it ends; ``selection`` picks the
    selected member of both (default: the fuzzy knee)."""
    start = time.perf_counter()
    feasible = np.flatnonzero(paper.violation == 0)
    if feasible.size:
        order = feasible[np.argsort(paper.objectives[feasible, 0], kind="stable")]
        durations = paper.objectives[order, 0]
        count = 1 if problem.collision is None else _TIME_STARTS_WITH_OBSTACLES
        # With obstacles: the members nearest durations spread over the fastest share, the
        # fastest first (its segment durations share out the steps).
        wanted = np.linspace(0.0, _START_SHARE, count) * (durations[-1] - durations[0])
        near = np.abs(durations[None, :] - durations[0] - wanted[:, None]).argmin(axis=1)
        starts = list(dict.fromkeys(int(order[i]) for i in near))
    else:
        # Nothing feasible in the paper family (an obstacle on the path): bend its fastest and
        # its least violating member; every repair that succeeds joins the candidates.
        starts = sorted({int(np.argmin(paper.objectives[:, 0])), int(np.argmin(paper.violation))})
    start_members = [problem.spline(paper.intervals[i]) for i in starts]
    n, dof = problem.via.shape
    counts = segment_steps(np.diff(start_members[0].via_times), config.steps)
    program = StepProgram(
        problem.via,
        problem.limits,
        problem.boundary,
        counts,
        tolerance=config.tolerance_box(n, dof),
    )
    exchange = StepExchange(program, problem)
    solves: list[ShapeSolve] = []
    found: list[tuple[JerkStepTrajectory, float]] = []

    def record(objective: Objective, budget: float | None, x0: np.ndarray) -> None:
        attempt = exchange.solve(x0, objective, budget)
        out = attempt.solve
        traj = out.trajectory
        solves.append(
            ShapeSolve(
                objective,
                budget,
                out.outcome,
                attempt.feasible,
                np.nan if traj is None else traj.duration,
                np.nan if traj is None else traj.jerk_objective,
                attempt.clearance,
                out.iterations,
                attempt.rounds,
                attempt.seconds,
            )
        )
        if traj is not None and attempt.feasible:
            found.append((traj, attempt.clearance))
        if callback is not None:
            callback(solves[-1])

    for member in start_members:
        record(Objective.TIME, None, program.start(member))
    # The budgets reach the paper front's longest duration (its feasible members', else all).
    longest = float(paper.objectives[feasible if feasible.size else slice(None), 0].max())
    if found:
        previous = min(found, key=lambda f: f[0].duration)[0]
        t_min = previous.duration
        for budget in np.linspace(t_min, max(longest, t_min), config.points + 1)[1:]:
            x0 = program.start(previous.scaled(budget / previous.duration))
            before = len(found)
            record(Objective.JERK, float(budget), x0)
            if len(found) > before and found[-1][0].duration <= budget * (1 + 1e-6):
                previous = found[-1][0]
    members: list[Trajectory] = [problem.spline(paper.intervals[i]) for i in feasible]
    members += [f[0] for f in found]
    family = [Family.PAPER] * len(feasible) + [Family.JERK_STEP] * len(found)
    clearance = np.concatenate([paper.clearance[feasible], [f[1] for f in found]])
    cv = np.zeros(len(members))
    if not members:
        # Nothing feasible anywhere: the paper front's least violating member stands alone.
        least = int(np.argmin(paper.violation))
        members, family = [problem.spline(paper.intervals[least])], [Family.PAPER]
        cv, clearance = paper.violation[[least]], paper.clearance[[least]]
    F = np.array([[m.duration, m.jerk_objective] for m in members])
    order = np.lexsort((F[:, 1], F[:, 0]))
    keep = order[front_mask(F[order], cv[order])]
    F, cv = F[keep], cv[keep]
    choice = select(F, cv, selection)
    ok = cv == 0
    return ShapeFront(
        members=tuple(members[i] for i in keep),
        family=tuple(family[i] for i in keep),
        objectives=F,
        violation=cv,
        clearance=clearance[keep],
        membership=choice.membership,
        selected=choice.index,
        selection_met=choice.met,
        hypervolume=float(hypervolume_2d(F[ok], problem.reference_point)) if ok.any() else 0.0,
        min_time=min((f[0].duration for f in found), default=float("nan")),
        paper_min_time=(
            float(paper.objectives[feasible, 0].min()) if feasible.size else float("nan")
        ),
        solves=tuple(solves),
        steps=counts,
        seconds=time.perf_counter() - start,
    )
