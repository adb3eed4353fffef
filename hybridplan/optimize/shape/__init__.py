"""Shape freedom: the motion's shape between via-points becomes a decision variable.

- :mod:`.program`: the NLP of the jerk-step family (segment durations, node states, step jerks),
  built once per problem, and its exact check.
- :mod:`.exchange`: obstacles in that NLP (linearised signed distances, round by round, the
  fine certificate decides).
- :mod:`.front`: the solves that make the jerk-step family's front and the front of both
  families.

:func:`hybridplan.optimize.transcription.jerk_limited_min_time` uses the same NLP as the
yardstick of the physical limit.
"""

from ..transcription import JerkLimitedMotion, jerk_limited_min_time
from .front import Family, ShapeFront, ShapeSolve, shape_front
from .program import Objective, StepProgram

__all__ = [
    "Family",
    "JerkLimitedMotion",
    "Objective",
    "ShapeFront",
    "ShapeSolve",
    "StepProgram",
    "jerk_limited_min_time",
    "shape_front",
]
