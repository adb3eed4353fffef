"""The jerk-step family: piecewise-constant jerk through the via-points, the shape-free family.

A motion of this family is given by its nodes ``t_0 < t_1 < ... < t_K``, the position, velocity
and acceleration at each node and one constant jerk per step. On step ``k`` of length ``dt_k``
and local time ``s = t - t_k``::

    q(t) = q_k + v_k s + a_k s^2 / 2 + j_k s^3 / 6

so position, velocity and acceleration are continuous (the family is C2) and the jerk may jump at
a node, as in the seven-segment profiles of industrial motion control. The via-points sit at
nodes; between two of them the motion's shape is free. Every quintic of the paper's family is a
limit of this family as the steps shrink, and the fastest motion within a jerk limit belongs to
it (its jerk is bang-bang), which is why the shape refinement searches it
(:mod:`hybridplan.optimize.shape`).

Each step is stored in the local Taylor form that :mod:`.limits` checks exactly
(``coeffs`` ``(K, 6, dof)``, the quartic and quintic terms zero), and evaluated through
``scipy.interpolate.PPoly``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PPoly

from ..errors import InvalidInput
from .spline import (
    MAX_SAMPLES,
    TrajectorySamples,
    ViaPointSpline,
    evaluation_times,
    sample_times,
)


@dataclass(frozen=True, eq=False)
class JerkStepTrajectory:
    """One motion of the jerk-step family, callable as ``trajectory(t, nu)``.

    Parameters
    ----------
    times : (K + 1,)
        Node times (s), strictly increasing from 0.
    position, velocity, acceleration : (K + 1, dof)
        The state at every node (rad, rad/s, rad/s^2).
    jerk : (K, dof)
        The constant jerk of every step (rad/s^3).
    via_index : (n,)
        The node of each via-point (first 0, last ``K``).
    """

    times: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    via_index: np.ndarray
    _ppoly: PPoly = field(init=False, repr=False)

    def __post_init__(self) -> None:
        k = self.jerk.shape[0]
        if (
            self.times.shape != (k + 1,)
            or self.via_index[0] != 0
            or self.via_index[-1] != k
            or np.any(np.diff(self.times) <= 0)
        ):
            raise InvalidInput(
                f"a jerk-step trajectory needs {k + 1} increasing node times starting at 0 and "
                f"via nodes from 0 to {k}; got {self.times.shape[0]} times and via nodes "
                f"{self.via_index.tolist()}"
            )
        c = np.stack(
            [self.jerk / 6.0, self.acceleration[:-1] / 2.0, self.velocity[:-1], self.position[:-1]]
        )
        object.__setattr__(self, "_ppoly", PPoly(c, self.times, extrapolate=False))

    @property
    def dof(self) -> int:
        return int(self.position.shape[1])

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def spans(self) -> np.ndarray:
        """``(K,)`` step lengths (s)."""
        return np.diff(self.times)

    @property
    def via(self) -> np.ndarray:
        """``(n, dof)`` the positions at the via nodes."""
        return self.position[self.via_index]

    @property
    def via_times(self) -> np.ndarray:
        return self.times[self.via_index]

    @property
    def coeffs(self) -> np.ndarray:
        """``(K, 6, dof)`` local Taylor coefficients in ``x = s / dt_k`` (the form of
        :func:`hybridplan.trajectory.limits.limit_check`)."""
        dt = self.spans[:, None]
        out = np.zeros((self.jerk.shape[0], 6, self.dof))
        out[:, 0] = self.position[:-1]
        out[:, 1] = self.velocity[:-1] * dt
        out[:, 2] = self.acceleration[:-1] * dt**2 / 2.0
        out[:, 3] = self.jerk * dt**3 / 6.0
        return out

    @property
    def jerk_rms(self) -> np.ndarray:
        """``(dof,)`` per joint ``sqrt(1/T int jerk^2)`` (rad/s^3), exact."""
        return np.sqrt((self.jerk**2 * self.spans[:, None]).sum(axis=0) / self.duration)

    @property
    def jerk_objective(self) -> float:
        """The paper's second objective: the sum over joints of :attr:`jerk_rms`."""
        return float(self.jerk_rms.sum())

    @property
    def continuity_error(self) -> float:
        """The largest jump of position, velocity or acceleration at a node (the solver's
        residual; zero in exact arithmetic)."""
        dt = self.spans[:, None]
        q, v, a, j = self.position, self.velocity, self.acceleration, self.jerk
        ends = (
            q[:-1] + dt * (v[:-1] + dt * (a[:-1] / 2 + dt * j / 6)),
            v[:-1] + dt * (a[:-1] + dt * j / 2),
            a[:-1] + dt * j,
        )
        return float(max(np.abs(e - x[1:]).max() for e, x in zip(ends, (q, v, a))))

    def scaled(self, factor: float) -> JerkStepTrajectory:
        """The same path ``factor`` times slower: derivative ``r`` divided by ``factor ** r``."""
        return JerkStepTrajectory(
            self.times * factor,
            self.position,
            self.velocity / factor,
            self.acceleration / factor**2,
            self.jerk / factor**3,
            self.via_index,
        )

    def __call__(self, t: object, nu: int = 0) -> np.ndarray:
        """Derivative ``nu`` (0..3) at times ``t``: ``(len(t), dof)`` (``(dof,)`` for scalar
        ``t``). At a node the step that starts there is used (so the jerk is right-continuous);
        times outside ``[0, duration]`` raise."""
        t_arr = evaluation_times(t, nu, 3, self.duration)
        return self._ppoly.derivative(nu)(t_arr) if nu else self._ppoly(t_arr)

    def sample(self, dt: float, max_samples: int = MAX_SAMPLES) -> TrajectorySamples:
        """Samples every ``dt`` seconds from 0, the end time always included (at most
        ``max_samples``)."""
        t = sample_times(self.duration, dt, max_samples)
        return TrajectorySamples(t, *(self(t, nu) for nu in range(4)))

    def to_ppoly(self) -> PPoly:
        """The trajectory as a ``scipy.interpolate.PPoly`` (cubic pieces, time in s)."""
        return PPoly(self._ppoly.c.copy(), self.times.copy(), extrapolate=False)


# A trajectory of either family: what plan() returns as PlanResult.trajectory and what the
# exports and figures take.
Trajectory = ViaPointSpline | JerkStepTrajectory
