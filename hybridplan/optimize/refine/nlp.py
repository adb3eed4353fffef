"""The NLP of one exchange round: the epsilon-constraint problem over the intervals ``h``.

CasADi differentiates the symbolic spline (:mod:`hybridplan.trajectory.symbolic`) exactly, so
the objectives, the budget and the limits at the working set's critical points come with exact
derivatives. The distances are either linearised in the configurations at the round's iterate
(value and coal's exact gradient there: :attr:`DistanceSet.gradient`) or come from coal at
every Ipopt iterate through :class:`hybridplan.collision.gradients.DistanceCallback` with their
own exact Jacobian. The exchange loop (:mod:`.exchange`) chooses the working sets and decides
with the exact check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ...collision.gradients import DistanceCallback
from ...config import RefineConfig
from ...trajectory.spline import N_COEFFS
from ...trajectory.symbolic import spline_function
from ..problem import TrajectoryProblem
from .records import Objective

# The NLP's kinematic limits sit this fraction inside the true ones: more than Ipopt's tolerance,
# far less than any accuracy a user could notice.
_BACKOFF = 1e-8
# A safety net per Ipopt solve (s); a healthy one takes milliseconds to a second.
_MAX_WALL_TIME = 20.0


@dataclass(frozen=True)
class LimitSet:
    """Critical points imposed in a round, ``(K,)`` each: span, joint, derivative order and local
    coordinate."""

    span: np.ndarray
    joint: np.ndarray
    order: np.ndarray
    x: np.ndarray
    curvature: np.ndarray  # the x-derivative of the derivative's slope there (0 at a flat point)


@dataclass(frozen=True)
class DistanceSet:
    """Clearance minima imposed in a round, ``(K,)`` each, and the least distance (m) the round
    allows at each (``bound``: the target, or less where the current iterate is closer).

    Where the round linearises the distances (a feasible iterate in its trust region): ``at``
    the iterate's configurations ``(K, dof)`` at the points, ``value`` its distances ``(K,)``
    there and ``gradient`` their gradients ``(K, dof)`` (m/rad); ``None``: coal is asked at every
    Ipopt iterate (a callback)."""

    span: np.ndarray
    x: np.ndarray
    pairs: list[tuple[int, int]]
    bound: np.ndarray
    at: np.ndarray | None = None
    value: np.ndarray | None = None
    gradient: np.ndarray | None = None


class EpsilonNLP:
    """Builds the NLP of each round on the symbolic spline of one :class:`TrajectoryProblem`
    (the spline is built once and reused by every round and solve)."""

    def __init__(self, problem: TrajectoryProblem, config: RefineConfig) -> None:
        self.problem = problem
        self.config = config
        n, dof = problem.via.shape
        self._h = ca.MX.sym("h", problem.n_var)
        boundary = problem.boundary_array.reshape(6, dof)
        out = spline_function(n, dof, problem.virtual_points)(
            self._h, ca.DM(problem.via), ca.DM(boundary)
        )
        self._coeffs, self._spans, self._duration, _, self._jerk = out
        self._n_spans = n + 1
        self._mid = problem.band_mid  # (4, dof)
        self._previous: ca.Function | None = None

    def rows(self, span: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``W (K, 6 S)`` with ``W @ coeffs`` the positions at ``(span, x)``."""
        W = np.zeros((span.size, N_COEFFS * self._n_spans))
        for power in range(N_COEFFS):
            W[np.arange(span.size), power * self._n_spans + span] = x**power
        return W

    def _limit_values(self, limits: LimitSet) -> ca.MX:
        """The working set's derivative values, normalised to ``[-1, 1]`` over their bands.

        At an interior critical point ``x0`` of ``p`` (derivative ``r`` on its span), the value is
        taken at ``x1(h) = x0 - p'(x0) / p''(x0)``, one symbolic Newton step toward the critical
        point of ``p`` for the intervals ``h`` Ipopt tries: equal to ``x0`` at the current
        iterate, it follows the peak as ``h`` moves (exactly for the jerk, a quadratic), which
        makes the constraint the peak itself to second order instead of the value at a fixed
        point (with a fixed point the rounds converged linearly, ~30x per round; with the step
        every member of the paper benchmark needs one round). Span ends stay fixed.
        """
        K, S = limits.span.size, self._n_spans
        order = limits.order
        # The slots' span coefficients b_0..b_5 as one (K, 6) block: entry power * S + span +
        # 6 S * joint of the column-major coefficient matrix.
        power = np.arange(N_COEFFS)
        index = power[None, :] * S + (limits.span + N_COEFFS * S * limits.joint)[:, None]
        block = ca.reshape(ca.vec(self._coeffs)[index.T.ravel().tolist()], K, N_COEFFS)

        def derivative(extra: int, x: ca.MX | ca.DM) -> ca.MX:
            """``d^(r + extra) q / dx^(r + extra)`` at ``x`` for every slot, by Horner's rule."""
            total = (order + extra)[:, None]
            falling = np.ones((K, N_COEFFS))
            for i in range(N_COEFFS):
                falling = np.where(i < total, falling * (power[None, :] - i), falling)
            out = ca.MX.zeros(K, 1)
            for exponent in range(N_COEFFS - 1, -1, -1):
                # The coefficient of x**exponent: falling factorial times b[exponent + total].
                weight = np.where(power[None, :] == exponent + total, falling, 0.0)
                if np.any(weight):
                    out = out * x + ca.sum2(block * ca.DM(weight))
                else:
                    out = out * x
            return out

        x0 = ca.DM(limits.x)
        # Newton only at interior points with a usable curvature (not at an inflection).
        interior = (limits.x > 0.0) & (limits.x < 1.0) & (np.abs(limits.curvature) > 1e-12)
        step = derivative(1, x0) / ca.if_else(ca.DM(interior), derivative(2, x0), 1.0)
        x = x0 - step * ca.DM(interior.astype(float))
        values = derivative(0, x)
        per_time = self._spans[limits.span.tolist()] ** ca.DM(-order.astype(float))
        mid = self._mid[order, limits.joint]
        half = self.problem.band_scale[order, limits.joint]
        return (values * per_time - ca.DM(mid)) / ca.DM(half)

    def distance_values(self, distances: DistanceSet) -> tuple[ca.MX, DistanceCallback | None]:
        """The distances ``(K, 1)`` a round constrains, as expressions of the intervals: their
        linearisation ``d0 + g . (q(h) - q0)`` where ``distances`` carries one, else coal's
        through a callback (returned too: it must outlive the solver)."""
        rows = ca.DM(self.rows(distances.span, distances.x))
        configurations = ca.mtimes(rows, self._coeffs)  # (K, dof)
        if distances.gradient is not None:
            assert distances.at is not None and distances.value is not None
            step = configurations - ca.DM(distances.at)
            return ca.DM(distances.value) + ca.sum2(ca.DM(distances.gradient) * step), None
        assert self.problem.collision is not None  # distance pairs come only from a checker
        callback = DistanceCallback(self.problem.collision, distances.pairs)
        return callback(ca.vec(configurations.T)), callback

    def build(
        self,
        limits: LimitSet,
        distances: DistanceSet | None,
        minimise: Objective,
        budget: float,
    ) -> tuple[RoundSolver, np.ndarray, np.ndarray]:
        """The solver of one round and its constraint bounds ``(lbg, ubg)``: minimise
        ``minimise`` with the other objective at most ``budget`` (``inf``: unbounded), the
        working set's limits inside their bands and its distances above their target."""
        parts: list[ca.MX] = []
        lower: list[np.ndarray | list[float]] = []
        upper: list[np.ndarray | list[float]] = []
        if limits.span.size:
            parts.append(self._limit_values(limits))
            lower.append(np.full(limits.span.size, -1.0 + _BACKOFF))
            upper.append(np.full(limits.span.size, 1.0 - _BACKOFF))
        if math.isfinite(budget):
            parts.append(self._duration if minimise == "jerk" else self._jerk)
            lower.append([-np.inf])
            upper.append([budget])
        callback = None
        if distances is not None and distances.pairs:
            values, callback = self.distance_values(distances)
            parts.append(values)
            lower.append(distances.bound)
            upper.append(np.full(len(distances.pairs), np.inf))
        objective = self._jerk if minimise == "jerk" else self._duration
        g = ca.vertcat(*parts) if parts else ca.MX(0, 1)
        options: dict[str, bool | int | float | str] = {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": self.config.tolerance,
            "ipopt.max_iter": self.config.max_iterations,
            # No relaxation of the bounds: the budget must hold to within the tolerance.
            "ipopt.bound_relax_factor": 0.0,
            "ipopt.max_wall_time": _MAX_WALL_TIME,
            # Quasi-Newton: coal's distances have no second derivatives, and without obstacles
            # it was measured as fast to converge as the exact Hessian over the paper
            # benchmark's front (11 vs 12 iterations), at a third less time.
            "ipopt.hessian_approximation": "limited-memory",
        }
        solver = ca.nlpsol("refine", "ipopt", {"x": self._h, "f": objective, "g": g}, options)
        # CasADi caches the spline's derivative functions only while a solver using them lives:
        # holding the previous solver until the next one is built saves ~0.1 s per build.
        self._previous = solver
        # CasADi holds no reference to a Python callback: keep it alive with the solver.
        return RoundSolver(solver, callback), np.concatenate(lower), np.concatenate(upper)


class RoundSolver:
    """An ``nlpsol`` together with the Python callback it calls."""

    def __init__(self, solver: ca.Function, callback: DistanceCallback | None) -> None:
        self.solver = solver
        self.callback = callback

    def __call__(self, **kwargs: np.ndarray | float) -> dict:
        return self.solver(**kwargs)

    def stats(self) -> dict:
        return self.solver.stats()
