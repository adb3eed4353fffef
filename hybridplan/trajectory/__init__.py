"""The trajectory: the quintic via-point B-spline of the intervals and its exact limits.

- :mod:`.spline`: one construction of the spline (numpy batch and CasADi), :class:`ViaPointSpline`.
- :mod:`.symbolic`: the same construction as CasADi expressions of the intervals.
- :mod:`.polynomial`: derivatives, evaluation and Bernstein bounds of stacked span polynomials.
- :mod:`.limits`: exact extrema, limit excess and time scale of piecewise quintics, vectorised.
- :mod:`.steps`: the jerk-step family (piecewise-constant jerk through the via-points), the
  richer family of shape freedom.
"""

from .limits import Extrema, LimitCheck, critical_points, extrema, limit_check
from .spline import TrajectorySamples, ViaPointSpline, build_batch, n_intervals
from .steps import JerkStepTrajectory

__all__ = [
    "Extrema",
    "JerkStepTrajectory",
    "LimitCheck",
    "TrajectorySamples",
    "ViaPointSpline",
    "build_batch",
    "critical_points",
    "extrema",
    "limit_check",
    "n_intervals",
]
