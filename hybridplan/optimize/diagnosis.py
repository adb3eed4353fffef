"""Why a plan found no feasible member, and what would help: :class:`Diagnosis`.

A plan that fails says so as soon as it is clear (the swarm stops once
:attr:`hybridplan.SwarmConfig.give_up` of its iterations have passed with no feasible member)
and names what is in the way: the least violating member's closest link and obstacle, when on
the motion that happens, the via-point nearest that moment, and the changes that could help
(:class:`Advice`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from .front import Front, PlanStatus
from .problem import TrajectoryProblem


class Advice(enum.Enum):
    """A change to the inputs or the configuration that could make a failing plan succeed."""

    SHAPE_FREEDOM = "shape freedom, PlannerConfig(shape=ShapeConfig()), to bend the path"
    """Only the timing of one family of paths is searched: the jerk-step family bends it."""
    SMALLER_MARGIN = "a smaller margin"
    """The members would clear the obstacles, but not by the margin asked for."""
    FINER_RESOLUTION = "a finer collision_resolution (the certificate is conservative this close)"
    """The certified clearance is within the certificate's slack of zero (half the resolution it
    reached there, at most the fine certificate's 1 mm): the true one may be positive."""
    MOVE_VIA_POINT = "moving the nearest via-point away from the obstacle, or adding one beside it"
    """Every trajectory passes through the via-points: the path near them is nearly fixed."""
    WIDER_INTERVAL_BOUNDS = "wider interval_bounds (a longer largest interval)"
    """Every member violates a limit even at the longest intervals allowed."""


@dataclass(frozen=True)
class Diagnosis:
    """What stood in the way of a plan that found no feasible member.

    ``gave_up`` says whether the swarm stopped early (after ``iterations`` of ``planned``);
    ``clearance`` is the certified clearance (m) of the least violating member, and ``link``,
    ``obstacle`` (0-based, in the order the obstacles were given), ``time`` (s) and
    ``nearest_via`` (0-based) where its closest approach is (``None`` without obstacles or when
    it clears them); ``advice`` what could help, most specific first.
    """

    status: PlanStatus
    gave_up: bool
    iterations: int
    planned: int
    clearance: float
    link: str | None
    obstacle: int | None
    time: float | None
    nearest_via: int | None
    advice: tuple[Advice, ...]

    def text(self) -> str:
        """The diagnosis in one sentence, for the plan's message."""
        parts = []
        if self.gave_up:
            parts.append(
                f"the swarm stopped after {self.iterations} of {self.planned} iterations with "
                "no feasible member"
            )
        if self.link is not None and self.time is not None:
            parts.append(
                f"closest approach: link {self.link!r} to obstacle {self.obstacle} at "
                f"t = {self.time:.3g} s, nearest via-point {self.nearest_via}"
            )
        if self.advice:
            parts.append("what may help: " + "; ".join(a.value for a in self.advice))
        return "; ".join(parts)


def diagnose(
    problem: TrajectoryProblem,
    front: Front,
    selected: int,
    status: PlanStatus,
    gave_up: bool,
    iterations: tuple[int, int],
    shape_on: bool,
    resolution: float,
) -> Diagnosis:
    """The :class:`Diagnosis` of a plan whose ``front`` has no feasible member; ``selected`` is
    its least violating member, ``iterations`` the swarm's (run, planned)."""
    clearance = float(front.clearance[selected])
    link = obstacle = time = nearest = None
    checker = problem.collision
    colliding = checker is not None and clearance <= problem.margin
    if colliding:
        assert checker is not None  # for the type checker: colliding needs a checker
        spline = problem.spline(front.intervals[selected])
        found = checker.clearance(spline.coeffs[None], spline.intervals[None])
        time = float(found.time[0])
        at = checker.distances(spline([time]))
        link = checker.links[int(at.link[0])].name
        obstacle = int(checker.owner[int(at.obstacle[0])])
        nearest = int(np.argmin(np.abs(spline.via_times - time)))
    advice = []
    if colliding:
        if not shape_on:
            advice.append(Advice.SHAPE_FREEDOM)
        # Near the margin the certificate resolved to problem.fine (or finer: the resolution).
        if clearance > -0.5 * min(resolution, problem.fine.resolution):
            advice.append(Advice.FINER_RESOLUTION)
        if problem.margin > 0 and clearance > 0:
            advice.append(Advice.SMALLER_MARGIN)
        advice.append(Advice.MOVE_VIA_POINT)
    if status is PlanStatus.INFEASIBLE or not colliding:
        advice.append(Advice.WIDER_INTERVAL_BOUNDS)
    return Diagnosis(
        status, gave_up, *iterations, clearance, link, obstacle, time, nearest, tuple(advice)
    )
