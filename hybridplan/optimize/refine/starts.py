"""Where refinement solves start: intervals from the joints' travel, or scaled onto the limits."""

from __future__ import annotations

import math

import numpy as np

from ..problem import TrajectoryProblem


def travel_start(problem: TrajectoryProblem) -> np.ndarray:
    """Intervals proportional to each real interval's slowest joint at full speed (the first
    and last split evenly around their virtual points), scaled onto the limits."""
    via, speed = problem.via, problem.limits.velocity
    real = np.abs(np.diff(via, axis=0) / speed).max(axis=1) + 1e-3
    if problem.virtual_points == "free":
        first, last = real[0] / 2.0, real[-1] / 2.0
        h = np.concatenate([[first, first], real[1:-1], [last, last]])
    else:
        h = real
    return onto_limits(problem, np.clip(h, problem.lower, problem.upper))


def onto_limits(problem: TrajectoryProblem, h: np.ndarray) -> np.ndarray:
    """``h`` scaled by its exact time scale, inside the interval bounds."""
    found = problem.evaluate(h[None])
    c, margin = float(found.time_scale[0]), float(found.time_scale_margin[0])
    scaled = h * c * (1.0 + margin) if math.isfinite(c) else h
    return np.clip(scaled, problem.lower, problem.upper)


def scaled_to(problem: TrajectoryProblem, h: np.ndarray, duration: float) -> np.ndarray:
    """``h`` scaled uniformly to the duration ``duration``, inside the interval bounds."""
    return np.clip(h * duration / h.sum(), problem.lower, problem.upper)
