"""The jerk-limited minimum time through via-points, by direct transcription: a yardstick.

Every smooth trajectory family (the paper's quintic B-spline, or any richer one) is a
jerk-limited motion, so the fastest jerk-limited motion through the same via-points, in order,
with the same limits, bounds how fast a family can get. This module computes it the way optimal
control does: per joint a triple integrator (position, velocity, acceleration) driven by a
piecewise-constant jerk, ``steps`` equal steps per segment between consecutive via-points,
integrated exactly from step to step, the segment durations free, the total time minimised by
Ipopt through CasADi.

What it is and is not:

- It is the NLP of the planner's jerk-step family (:class:`.shape.program.StepProgram`) with
  equal steps and no end-jerk steps, so its result passes the same exact check: jerk and
  acceleration hold exactly at the nodes, velocity at the nodes and midpoints, and what the
  velocity exceeds between them is removed by the exact time scale.
- The end jerk is left free: a zero jerk at an instant constrains no piecewise-constant motion,
  and leaving it out keeps the value a bound for families that do impose it.
- Equal steps per segment quantise the switching instants; the value converges from above as
  ``steps`` grows (measured in ``benchmarks/bench_shape.py``).

No library we depend on computes this (Drake solves a B-spline relaxation, Ruckig the
single-segment problem without via-points in between), so the transcription is written here;
CasADi supplies the exact derivatives and the sparse Ipopt solve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_float_array, check_int
from ..config import BoundaryConditions, Limits
from ..errors import InvalidInput
from ..trajectory.limits import limit_check
from ..trajectory.spline import ViaPointSpline
from ..trajectory.steps import JerkStepTrajectory
from .refine.records import SolveOutcome
from .shape.program import Objective, StepProgram


@dataclass(frozen=True)
class JerkLimitedMotion:
    """The result of :func:`jerk_limited_min_time`: the fastest ``trajectory`` found (exactly
    checked: where the velocity between nodes exceeded its limit, slowed down by the exact time
    scale), how Ipopt ended, its iterations and wall seconds."""

    trajectory: JerkStepTrajectory
    outcome: SolveOutcome
    iterations: int
    seconds: float

    @property
    def duration(self) -> float:
        return self.trajectory.duration


def _start(via: np.ndarray, limits: Limits, boundary: BoundaryConditions) -> ViaPointSpline:
    """A feasible start: the paper family's spline with equal intervals, time-scaled to just meet
    the limits (exactly, :func:`limit_check`)."""
    n, dof = via.shape
    spline = ViaPointSpline(via, np.ones(n + 1), boundary=boundary)
    lower, upper = limits.bands()
    check = limit_check(spline.coeffs[None], spline.intervals[None], lower, upper)
    scale = float(check.time_scale[0])
    if not np.isfinite(scale):
        raise InvalidInput(
            "the start trajectory leaves the position limits between via-points; the "
            "transcription needs a start inside them (closer via-points or wider limits)"
        )
    return ViaPointSpline(via, np.ones(n + 1) * scale * 1.001, boundary=boundary)


def jerk_limited_min_time(
    via: object,
    limits: Limits,
    *,
    steps: int = 300,
    boundary: BoundaryConditions | None = None,
    max_iter: int = 3000,
) -> JerkLimitedMotion:
    """The minimum time of a jerk-limited motion through ``via`` (in order) within ``limits``.

    Parameters
    ----------
    via : (n, dof) array_like
        Via-points (rad), ``n >= 2``; every one is met exactly at a node.
    limits : Limits
        Velocity, acceleration and jerk limits and, when set, position bounds (at the nodes).
    steps : int
        Equal steps per segment (between consecutive via-points).
    boundary : BoundaryConditions, optional
        Start and end velocity and acceleration (zero by default); the end jerks are free.
    max_iter : int
        Ipopt's iteration limit.
    """
    via_arr = as_float_array("via", via, (None, limits.dof))
    n = via_arr.shape[0]
    if n < 2:
        raise InvalidInput(f"via needs at least 2 via-points (rows), got {n}")
    steps = check_int("steps", steps, 1, 100_000)
    boundary = boundary if boundary is not None else BoundaryConditions()
    program = StepProgram(
        via_arr, limits, boundary, np.full(n - 1, steps), end_steps=False, max_iter=max_iter
    )
    out = program.solve(program.start(_start(via_arr, limits, boundary)), Objective.TIME)
    if out.trajectory is None:
        raise InvalidInput("Ipopt returned no usable point for the transcription")
    return JerkLimitedMotion(out.trajectory, out.outcome, out.iterations, out.seconds)
