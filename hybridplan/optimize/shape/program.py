"""The NLP of the jerk-step family: segment durations and the motion's shape, solved by Ipopt.

Decision variables: the duration ``h_i`` of each segment between consecutive via-points, the
state (position, velocity, acceleration) at every node and the constant jerk of every step
(:class:`hybridplan.trajectory.steps.JerkStepTrajectory`). Segment ``i`` is cut into steps at
fixed fractions of ``h_i`` (its ``grid``), so the variables are the durations and the shape, and
the constraints are:

- exact integration of the constant jerk from node to node (the only equality constraints);
- jerk and acceleration limits as bounds on node variables: exact, since jerk is constant and
  acceleration linear on a step; velocity and position at every node and the velocity also at
  every step's midpoint (velocity is quadratic on a step; what is left between the samples is
  caught by the exact check of :meth:`StepProgram.finish`);
- via-points as bounds on their nodes: fixed, or inside a box of half-widths ``tolerance``
  (the first and last always fixed); end velocity and acceleration fixed; with ``end_steps``
  the first and last step hold the end jerk (a short step, ``END_FRACTION`` of its segment).

The graph is built once per problem and reused for every start (the minimum-time solve and
every budget): between solves only the start point, the objective's weights, the time budget
and the linearised distance rows' normals and offsets change (parameters); it is rebuilt when
the set of distance rows changes (:meth:`StepProgram.use_rows`). Every solve after a graph's
first is warm-started from the previous solve's multipliers (Ipopt's ``warm_start_init_point``):
the next budget, or the next round of the same objective, starts close to its solution.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ...config import BoundaryConditions, Limits
from ...trajectory.limits import limit_check
from ...trajectory.steps import JerkStepTrajectory
from ..problem import TIME_SCALE_MARGIN
from ..refine.records import SolveOutcome

# The time budget of a minimum-time solve: no motion comes near it.
_NO_BUDGET = 1e12
# Keeps the square root of a joint's jerk integral differentiable where a joint never jerks.
_RMS_FLOOR = 1e-12

# The share of the first and last segment taken by the step that holds the end jerk.
END_FRACTION = 0.005

# Ipopt's warm start (every solve after the first of a graph starts from the previous solve's
# multipliers): the barrier parameter it starts at, and how far it pushes the start inside the
# bounds. Measured on the blocked mid-segment scene (seed 0): the shape stage 12.7 -> 6.0 s,
# Ipopt iterations of a budget solve 14-85 -> 6-9, the same front to 1e-9 s. A smaller barrier
# start (1e-6, 1e-8) made the solves from a new start (the first of each kind) slower.
_WARM_MU = 1e-4
_WARM_PUSH = 1e-6


class Objective(enum.Enum):
    """What a :class:`StepProgram` solve minimises."""

    TIME = "time"
    """The total duration."""
    JERK = "jerk"
    """The summed RMS jerk, with the total duration at most a budget."""


@dataclass(frozen=True)
class StepSolve:
    """One solve: the exactly checked ``trajectory`` (``None`` when no usable point came back),
    how it ended (``outcome``), whether it meets every limit (``feasible``), the time scale the
    exact check applied (``scale`` >= 1, 1 when the solver's point already met every limit),
    Ipopt's iterations, the wall ``seconds`` and the solver's point ``x`` (a start for the
    next solve)."""

    trajectory: JerkStepTrajectory | None
    outcome: SolveOutcome
    feasible: bool
    scale: float
    iterations: int
    seconds: float
    x: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class DistanceRows:
    """Linearised distance constraints of a :class:`StepProgram`: row ``i`` holds the
    configuration at local coordinate ``x[i]`` of step ``step[i]``. Its constraint is
    ``normal[i] . q + offset[i] >= 0`` with ``normal`` ``(P, dof)`` and ``offset`` ``(P,)``
    passed at each solve (:meth:`StepProgram.solve`), the structure fixed when the rows are
    set (:meth:`StepProgram.use_rows`)."""

    step: np.ndarray
    x: np.ndarray


def segment_grid(counts: np.ndarray, end_steps: bool) -> list[np.ndarray]:
    """Per segment the step lengths as fractions of its duration: ``counts[i]`` equal steps,
    with ``end_steps`` the first step of the first segment and the last of the last one
    ``END_FRACTION`` long."""
    grid = []
    last = len(counts) - 1
    for i, c in enumerate(counts):
        short = (i == 0) + (i == last) if end_steps else 0
        if c <= short:
            raise ValueError(f"segment {i} needs more than {short} steps, got {c}")
        w = np.full(int(c), (1.0 - short * END_FRACTION) / (c - short))
        if end_steps and i == 0:
            w[0] = END_FRACTION
        if end_steps and i == last:
            w[-1] = END_FRACTION
        grid.append(w)
    return grid


class StepProgram:
    """The jerk-step NLP through ``via`` within ``limits``, built once.

    Parameters
    ----------
    via : (n, dof)
    limits : Limits
    boundary : BoundaryConditions
    counts : (n - 1,) ints
        Steps per segment.
    end_steps : bool
        Hold the end jerk on a short first and last step (the planner's family); without, the
        end jerks are free (the yardstick of :mod:`hybridplan.optimize.transcription`).
    tolerance : (n, dof), optional
        Half-widths of the box each via-point may be passed in (zero rows at both ends).
    tol, max_iter, max_seconds : float, int, float
        Ipopt's tolerance, iteration limit and wall-time limit per solve.
    """

    def __init__(
        self,
        via: np.ndarray,
        limits: Limits,
        boundary: BoundaryConditions,
        counts: np.ndarray,
        *,
        end_steps: bool = True,
        tolerance: np.ndarray | None = None,
        tol: float = 1e-9,
        max_iter: int = 500,
        max_seconds: float = 10.0,
    ) -> None:
        n, dof = via.shape
        self.via, self.limits, self.dof = via, limits, dof
        self.grid = segment_grid(np.asarray(counts, int), end_steps)
        self.counts = np.array([len(w) for w in self.grid])
        k = int(self.counts.sum())
        self.k = k
        self.via_index = np.concatenate([[0], np.cumsum(self.counts)])
        self.owner = np.repeat(np.arange(n - 1), self.counts)
        self.fraction = np.concatenate(self.grid)
        self.lower, self.upper = limits.bands()

        h = ca.SX.sym("h", n - 1)
        q = ca.SX.sym("q", dof, k + 1)
        v = ca.SX.sym("v", dof, k + 1)
        a = ca.SX.sym("a", dof, k + 1)
        j = ca.SX.sym("j", dof, k)
        budget = ca.SX.sym("budget")
        # Step lengths (1, K): each a fixed fraction of its own segment's duration.
        step = ca.reshape(h[self.owner.tolist()], 1, k) * ca.DM(self.fraction[None, :])
        dt = ca.repmat(step, dof, 1)
        q0, v0, a0 = q[:, :-1], v[:, :-1], a[:, :-1]
        dynamics = ca.vertcat(
            ca.vec(q[:, 1:] - (q0 + dt * (v0 + dt * (a0 / 2 + dt * j / 6)))),
            ca.vec(v[:, 1:] - (v0 + dt * (a0 + dt * j / 2))),
            ca.vec(a[:, 1:] - (a0 + dt * j)),
        )
        midpoint = ca.vec(v0 + dt * (a0 / 2 + dt * j / 8))
        total = ca.sum1(h)
        x = ca.vertcat(h, ca.vec(q), ca.vec(v), ca.vec(a), ca.vec(j))
        self._sizes = [n - 1, dof * (k + 1), dof * (k + 1), dof * (k + 1), dof * k]

        vel = np.tile(limits.velocity, k)
        self._x, self._budget, self._total = x, budget, total
        self._g = ca.vertcat(dynamics, midpoint)
        self._lbg = np.concatenate([np.zeros(dynamics.numel()), -vel])
        self._ubg = np.concatenate([np.zeros(dynamics.numel()), vel])
        self._states = (q, v, a, j, step)
        # Each joint's running jerk integral as one more state per node (e_0 = 0, e_{k+1} =
        # e_k + j_k^2 dt_k): a sum over all steps in one constraint row makes CasADi's Hessian
        # several times slower to build (4.1 s against 0.8 s at 300 steps).
        running = ca.SX.sym("energy", dof, k + 1)
        self._energy = running
        self._energy_dynamics = ca.vec(running[:, 1:] - (running[:, :-1] + dt * j * j))
        energy = running[:, k]
        # fmax: an iterate may hold a slightly negative running integral; the root stays real.
        self._rms = ca.sqrt(ca.fmax(energy, 0.0) / total + _RMS_FLOOR)
        self._options: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.tol": tol,
            "ipopt.max_iter": max_iter,
            "ipopt.max_wall_time": max_seconds,
            # Bounds as given: a via-point's box must hold exactly, not to Ipopt's 1e-8.
            "ipopt.bound_relax_factor": 0.0,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": _WARM_MU,
            "ipopt.warm_start_bound_push": _WARM_PUSH,
            "ipopt.warm_start_slack_bound_push": _WARM_PUSH,
            "ipopt.warm_start_mult_bound_push": _WARM_PUSH,
        }
        self._solver_cache: tuple[ca.Function, np.ndarray, np.ndarray] | None = None
        # The bound and constraint multipliers of the last solve of the current graph.
        self._multipliers: tuple[np.ndarray, np.ndarray] | None = None
        self._rows: DistanceRows | None = None
        self._bounds(via, boundary.as_array(dof), end_steps, tolerance)

    def configurations(self, step: np.ndarray, x: np.ndarray) -> ca.SX:
        """The joint positions at local coordinates ``x`` of steps ``step`` (both ``(P,)``) as
        expressions of the variables, ``(dof, P)``."""
        q, v, a, j, length = self._states
        cols = step.tolist()
        s = ca.repmat(length[:, cols] * ca.DM(x[None, :]), self.dof, 1)
        return q[:, cols] + s * (v[:, cols] + s * (a[:, cols] / 2 + s * j[:, cols] / 6))

    def use_rows(self, rows: DistanceRows | None) -> None:
        """Constrain linearised distances at ``rows`` in every later solve (``None``: none)."""
        self._rows = rows
        self._solver_cache = None
        self._multipliers = None

    def _solver(self) -> tuple[ca.Function, np.ndarray, np.ndarray]:
        """The nlpsol with the current distance rows and its ``g`` bounds, built once per set
        of rows for both objectives: it minimises ``w_time T + w_jerk S2`` with the total time
        at most the budget, the weights and the budget parameters (then each row's normal and
        offset)."""
        if self._solver_cache is not None:
            return self._solver_cache
        g, lbg, ubg = self._g, self._lbg, self._ubg
        rows = self._rows
        weights = ca.SX.sym("weights", 2)
        p = [weights, self._budget]
        if rows is not None:
            count = rows.step.size
            normal = ca.SX.sym("normal", self.dof, count)
            offset = ca.SX.sym("offset", 1, count)
            value = ca.sum1(normal * self.configurations(rows.step, rows.x)) + offset
            g = ca.vertcat(g, value.T)
            lbg = np.concatenate([lbg, np.zeros(count)])
            ubg = np.concatenate([ubg, np.full(count, np.inf)])
            p += [ca.vec(normal), offset.T]
        g = ca.vertcat(g, self._total - self._budget, self._energy_dynamics)
        lbg = np.concatenate([lbg, [-np.inf], np.zeros(self._energy_dynamics.numel())])
        ubg = np.concatenate([ubg, [0.0], np.zeros(self._energy_dynamics.numel())])
        nlp = {
            "x": ca.vertcat(self._x, ca.vec(self._energy)),
            "f": weights[0] * self._total + weights[1] * ca.sum1(self._rms),
            "g": g,
            "p": ca.vertcat(*p),
        }
        solver = ca.nlpsol("steps", "ipopt", nlp, self._options)
        self._solver_cache = (solver, lbg, ubg)
        return self._solver_cache

    def _bounds(
        self, via: np.ndarray, ends: np.ndarray, end_steps: bool, tolerance: np.ndarray | None
    ) -> None:
        n, k = via.shape[0], self.k
        lo = [np.tile(self.lower[r][:, None], (1, k + 1)) for r in range(3)]
        hi = [np.tile(self.upper[r][:, None], (1, k + 1)) for r in range(3)]
        width = np.zeros_like(via) if tolerance is None else tolerance
        for i, node in enumerate(self.via_index):
            lo[0][:, node] = via[i] - width[i]
            hi[0][:, node] = via[i] + width[i]
        for side, node in ((0, 0), (1, k)):
            for r in (1, 2):
                lo[r][:, node] = hi[r][:, node] = ends[side, r - 1]
        jlo = np.tile(self.lower[3][:, None], (1, k))
        jhi = np.tile(self.upper[3][:, None], (1, k))
        if end_steps:
            for side, step in ((0, 0), (1, k - 1)):
                jlo[:, step] = jhi[:, step] = ends[side, 2]
        # Segments at least a millisecond: the step fractions stay well defined.
        self.lbx = np.concatenate([np.full(n - 1, 1e-3)] + [b.ravel(order="F") for b in lo + [jlo]])
        self.ubx = np.concatenate(
            [np.full(n - 1, np.inf)] + [b.ravel(order="F") for b in hi + [jhi]]
        )
        # With the running jerk integrals: e_0 = 0, the rest unbounded (a sum of squares needs
        # no bound, and a bound at the first, jerk-free step would sit degenerate at zero).
        e_low, e_high = np.zeros(self.dof * (k + 1)), np.zeros(self.dof * (k + 1))
        e_low[self.dof :], e_high[self.dof :] = -np.inf, np.inf
        self._all_lbx = np.concatenate([self.lbx, e_low])
        self._all_ubx = np.concatenate([self.ubx, e_high])

    def node_times(self, via_times: np.ndarray) -> np.ndarray:
        """``(K + 1,)`` node times for via-points passed at ``via_times``."""
        seg = np.diff(via_times)
        steps = seg[self.owner] * self.fraction
        return np.concatenate([[via_times[0]], via_times[0] + np.cumsum(steps)])

    def start(self, trajectory: object) -> np.ndarray:
        """A start point from any trajectory through the same via-points that is callable as
        ``trajectory(t, nu)`` and has ``via_times`` (a paper-family member, a jerk-step motion):
        its states sampled at the nodes, the jerk of each step from the acceleration's change,
        clipped to the jerk bounds."""
        via_times = np.array(trajectory.via_times, dtype=np.float64)  # type: ignore[attr-defined]
        times = self.node_times(via_times)
        times = np.clip(times, 0.0, via_times[-1])
        states = [np.asarray(trajectory(times, nu)) for nu in range(3)]  # type: ignore[operator]
        jerk = np.diff(states[2], axis=0) / np.diff(times)[:, None]
        x0 = np.concatenate(
            [np.diff(via_times)]
            + [s.T.ravel(order="F") for s in states]
            + [jerk.T.ravel(order="F")]
        )
        return np.clip(x0, self.lbx, self.ubx)

    def unpack(self, x: np.ndarray) -> JerkStepTrajectory:
        """The motion of a variable vector ``x``."""
        parts = np.split(x, np.cumsum(self._sizes)[:-1])
        h = parts[0]
        k, dof = self.k, self.dof
        pos, vel, acc = (p.reshape(k + 1, dof) for p in parts[1:4])
        jerk = parts[4].reshape(k, dof)
        times = self.node_times(np.concatenate([[0.0], np.cumsum(h)]))
        return JerkStepTrajectory(times, pos, vel, acc, jerk, self.via_index.copy())

    def solve(
        self,
        x0: np.ndarray,
        objective: Objective,
        budget: float | None = None,
        linearised: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> StepSolve:
        """Minimise ``objective`` from ``x0`` (with :attr:`Objective.JERK`, the total time at most
        ``budget`` s), with the distance rows' ``linearised`` normals ``(P, dof)`` and offsets
        ``(P,)`` when rows are set, then :meth:`finish`."""
        solver, lbg, ubg = self._solver()
        if objective is Objective.JERK and budget is None:
            raise ValueError("a jerk solve needs a time budget")
        weights = [1.0, 0.0] if objective is Objective.TIME else [0.0, 1.0]
        # No budget for the time: a bound far beyond any motion.
        p = [np.array(weights + [_NO_BUDGET if budget is None else budget])]
        if self._rows is not None:
            if linearised is None:
                raise ValueError("distance rows are set: their linearisation is needed")
            p += [linearised[0].ravel(), linearised[1]]
        start_motion = self.unpack(x0)
        running = np.cumsum(start_motion.jerk**2 * start_motion.spans[:, None], axis=0)
        energy0 = np.vstack([np.zeros((1, self.dof)), running]).ravel()  # column-major (dof, K+1)
        # Zero multipliers where no solve of this graph came before (its first solve).
        lam_x, lam_g = self._multipliers or (np.zeros(self._all_lbx.size), np.zeros(lbg.size))
        start = time.perf_counter()
        sol = solver(
            x0=np.concatenate([x0, energy0]),
            p=np.concatenate(p),
            lbx=self._all_lbx,
            ubx=self._all_ubx,
            lbg=lbg,
            ubg=ubg,
            lam_x0=lam_x,
            lam_g0=lam_g,
        )
        stats = solver.stats()
        seconds = time.perf_counter() - start
        x = np.asarray(sol["x"]).ravel()[: self.lbx.size]
        multipliers = (np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())
        finite = bool(np.all(np.isfinite(x)))
        # The next solve starts from these only when they are usable.
        usable = finite and all(np.all(np.isfinite(m)) for m in multipliers)
        self._multipliers = multipliers if usable else None
        if not finite:
            return StepSolve(None, SolveOutcome.NO_USABLE_POINT, False, 1.0, 0, seconds, x0)
        outcome = SolveOutcome.CONVERGED if stats["success"] else SolveOutcome.SOLVER_FAILED
        traj, feasible, scale = self.finish(self.unpack(x))
        return StepSolve(traj, outcome, feasible, scale, int(stats["iter_count"]), seconds, x)

    def finish(self, trajectory: JerkStepTrajectory) -> tuple[JerkStepTrajectory, bool, float]:
        """The exact check (:func:`limit_check` on every step): a motion that exceeds a
        velocity, acceleration or jerk limit anywhere (the solver's tolerance, the velocity
        between the samples) is slowed down by the exact time scale plus a margin, which keeps
        its path and via-points; one that leaves the position band is reported infeasible."""
        check = limit_check(trajectory.coeffs[None], trajectory.spans[None], self.lower, self.upper)
        if check.excess[0, 0].max() > 0 or not np.isfinite(check.time_scale[0]):
            return trajectory, False, 1.0
        scale = float(check.time_scale[0])
        if scale <= 1.0:
            return trajectory, True, 1.0
        factor = scale * (1.0 + max(TIME_SCALE_MARGIN, 2.0 * float(check.time_scale_error[0])))
        return trajectory.scaled(factor), True, factor
