"""The NLP of one exchange round: the epsilon-constraint problem over the intervals ``h``.

CasADi differentiates the symbolic spline (:mod:`hybridplan.trajectory.symbolic`) exactly, so
the objectives, the budget and the limits at the working set's critical points come with exact
derivatives. The distances are either linearised in the configurations at the round's iterate
(value and coal's exact gradient there: :attr:`DistanceSet.gradient`) or come from coal at
every Ipopt iterate through :class:`hybridplan.collision.gradients.DistanceCallback` with their
own exact Jacobian. A round with linearised distances is solved on a graph built once for its
working sets' sizes, the sets as its parameters, by CasADi's SQP (:func:`_sqp_options`); any
other round builds its own NLP for Ipopt. The
exchange loop (:mod:`.exchange`) chooses the working sets and decides with the exact check.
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

    @property
    def newton(self) -> np.ndarray:
        """``(K,)`` mask of the points whose value is taken one Newton step on: interior points
        with a usable curvature (not at an inflection)."""
        return (self.x > 0.0) & (self.x < 1.0) & (np.abs(self.curvature) > 1e-12)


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
        # The graphs of linearised rounds, by their rows (limits, distances).
        self._graphs: dict[tuple[int, int], _LinearisedGraph] = {}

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
        interior = limits.newton
        step = derivative(1, x0) / ca.if_else(ca.DM(interior), derivative(2, x0), 1.0)
        x = x0 - step * ca.DM(interior.astype(float))
        values = derivative(0, x)
        per_time = self._spans[limits.span.tolist()] ** ca.DM(-order.astype(float))
        mid = self._mid[order, limits.joint]
        half = self.problem.band_scale[order, limits.joint]
        return (values * per_time - ca.DM(mid)) / ca.DM(half)

    def build(
        self,
        limits: LimitSet,
        distances: DistanceSet | None,
        minimise: Objective,
        budget: float,
    ) -> tuple[RoundSolver, np.ndarray, np.ndarray]:
        """The solver of one round and its constraint bounds ``(lbg, ubg)``: minimise
        ``minimise`` with the other objective at most ``budget`` (``inf``: unbounded), the
        working set's limits inside their bands and its distances above their target.

        A round with linearised distances (:attr:`DistanceSet.gradient`) takes a graph built
        once for its working sets' sizes (:meth:`_linearised`); any other builds its own."""
        if distances is not None and distances.pairs and distances.gradient is not None:
            return self._linearised(limits, distances, minimise, budget)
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
            rows = ca.DM(self.rows(distances.span, distances.x))
            configurations = ca.mtimes(rows, self._coeffs)  # (K, dof)
            assert self.problem.collision is not None  # distance pairs come only from a checker
            callback = DistanceCallback(self.problem.collision, distances.pairs)
            parts.append(callback(ca.vec(configurations.T)))
            lower.append(distances.bound)
            upper.append(np.full(len(distances.pairs), np.inf))
        objective = self._jerk if minimise == "jerk" else self._duration
        g = ca.vertcat(*parts) if parts else ca.MX(0, 1)
        solver = ca.nlpsol(
            "refine", "ipopt", {"x": self._h, "f": objective, "g": g}, self._options()
        )
        # CasADi caches the spline's derivative functions only while a solver using them lives:
        # holding the previous solver until the next one is built saves ~0.1 s per build.
        self._previous = solver
        # CasADi holds no reference to a Python callback: keep it alive with the solver.
        return RoundSolver(solver, callback), np.concatenate(lower), np.concatenate(upper)

    def _options(self) -> dict[str, bool | int | float | str]:
        return {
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
            # benchmark's front (11 vs 12 iterations), at a third less time (and with
            # linearised distances the exact Hessian was 1.2 times slower).
            "ipopt.hessian_approximation": "limited-memory",
        }

    def _linearised(
        self, limits: LimitSet, distances: DistanceSet, minimise: Objective, budget: float
    ) -> tuple[RoundSolver, np.ndarray, np.ndarray]:
        """:meth:`build` for linearised distances: the graph of the working sets' sizes, each
        rounded up to a multiple of :data:`_ROWS`, with the round's sets as its parameters (the
        rows beyond them are free and constant)."""
        k_lim = -(-max(limits.span.size, 1) // _ROWS) * _ROWS
        k_dist = -(-len(distances.pairs) // _ROWS) * _ROWS
        graph = self._graphs.get((k_lim, k_dist))
        if graph is None:
            graph = self._graphs[(k_lim, k_dist)] = _LinearisedGraph(self, k_lim, k_dist)
        p, lbg, ubg = graph.parameters(limits, distances, minimise, budget)
        return RoundSolver(graph.solver, None, p, graph), lbg, ubg


def _sqp_options(config: RefineConfig) -> dict:
    """CasADi's SQP for the linearised rounds: a damped BFGS Hessian and DAQP's dense
    active-set QPs (feasible to ``config.tolerance``), which suit their size (5-12 intervals,
    20-80 rows) better than an interior point method. Replayed on the 414 linearised rounds of
    scene (c)'s ``refine="all"`` (seed 0): 6.7 ms a round against Ipopt's 24.8 ms, 2,321
    iterations against 4,046, the objective below Ipopt's in every round (by 5e-11 relative, the
    median) with the rows held to 2e-11. qpOASES was as fast but prints its licence on every
    solver it builds, and ended two rounds 1 % above Ipopt."""
    return {
        "qpsol": "daqp",
        "qpsol_options": {"daqp": {"primal_tol": config.tolerance}, "error_on_fail": False},
        "hessian_approximation": "limited-memory",
        "tol_pr": config.tolerance,
        "tol_du": config.tolerance,
        "max_iter": min(config.max_iterations, _SQP_MAX_ITERATIONS),
        # Its line search may try a point where a limit row's Newton step divides by a bend
        # gone to zero; it steps back from the NaN on its own (and a failed solve goes to
        # Ipopt, RoundSolver), so CasADi need not print a warning for each.
        "show_eval_warnings": False,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "print_time": False,
        "error_on_fail": False,
    }


# How the SQP ends when its step has shrunk to rounding size at the point it returns (it cannot
# get closer): taken as solved, like Ipopt's "acceptable" level; the exact check decides.
SQP_STALLED = "Search_Direction_Becomes_Too_Small"


def solved(stats: dict) -> bool:
    """Whether a round's solver (Ipopt or the SQP; its ``stats()``) counts as having solved
    the round: success, Ipopt's acceptable level, or the SQP stalled at rounding size."""
    return bool(stats["success"]) or stats["return_status"] in (
        "Solved_To_Acceptable_Level",
        SQP_STALLED,
    )


# The SQP's iterations per round. Its solved rounds took at most 40 on scenes (b) and (c)
# (99 % at most 15); three of scene (b)'s rounds (3,300 rows, the points of many refused steps)
# ran to 300 without converging, 8.5 s, and a round the SQP does not solve goes to Ipopt.
_SQP_MAX_ITERATIONS = 50


# (6, 6): p! / (p - t)! at row p, column t (0 where t > p).
_FALLING = np.array([[float(math.perm(p, t)) for t in range(N_COEFFS)] for p in range(N_COEFFS)])
# A linearised round's graph has room for a multiple of this many limit and distance rows.
# Measured on scene (c) (seed 0, refine="all", 574 rounds): 75.3 s with one NLP built per
# round, 64.7 s with the shared graphs (the same front); 4, 8, 16 or 32 rows made no difference
# beyond the noise on 16 of its members.
_ROWS = 16


class _LinearisedGraph:
    """The NLP of a round with at most ``k_lim`` limit rows and ``k_dist`` linearised distance
    rows, every one of them given by parameters: built once, solved by every such round.

    The same NLP as :meth:`EpsilonNLP.build` builds: a limit row selects its span and joint's
    Taylor coefficients ``b`` (one-hot over span x joint), shifts them by its derivative order
    with the falling factorials (``c_e = (e + r)! / e! b_{e + r}``), takes the value at one
    Newton step from ``x0`` (the first two derivatives there as weights on ``b``), divides by
    its span's length to the power ``r`` and normalises by its band; the objective and the
    budget row weigh the duration and the jerk; a distance row is ``d0 + g . (W c - q0)``.
    """

    def __init__(self, nlp: EpsilonNLP, k_lim: int, k_dist: int) -> None:
        self.k_lim, self.k_dist = k_lim, k_dist
        S = self.n_spans = nlp._n_spans
        dof = nlp.problem.dof
        self.names = ["select", "shift", "slope", "bend", "x0", "interior", "spans", "order"]
        self.names += ["mid", "half", "weights", "rows", "at", "gradient", "value"]
        self.shapes = {
            "select": (k_lim, S * dof),
            "shift": (k_lim, N_COEFFS * N_COEFFS),  # column e * 6 + p: weight of b_p in c_e
            "slope": (k_lim, N_COEFFS),
            "bend": (k_lim, N_COEFFS),
            "x0": (k_lim, 1),
            "interior": (k_lim, 1),
            "spans": (k_lim, S),
            "order": (k_lim, 4),  # one-hot over the derivative order 0..3
            "mid": (k_lim, 1),
            "half": (k_lim, 1),
            "weights": (4, 1),  # objective: duration, jerk; budget row: duration, jerk
            "rows": (k_dist, N_COEFFS * S),
            "at": (k_dist, dof),
            "gradient": (k_dist, dof),
            "value": (k_dist, 1),
        }
        coeffs = nlp._coeffs  # (6 S, dof): row power * S + span
        # (S dof, 6): row span + S joint, column power.
        B = ca.horzcat(*[ca.vec(coeffs[p * S : (p + 1) * S, :]) for p in range(N_COEFFS)])
        P = {name: ca.MX.sym(name, *self.shapes[name]) for name in self.names}
        b = ca.mtimes(P["select"], B)  # (k_lim, 6)
        c = [ca.sum2(b * P["shift"][:, e * N_COEFFS : (e + 1) * N_COEFFS]) for e in range(6)]
        slope, bend = ca.sum2(b * P["slope"]), ca.sum2(b * P["bend"])
        interior = P["interior"]
        x = P["x0"] - interior * slope / (interior * bend + (1.0 - interior))
        value = c[-1]
        for e in range(N_COEFFS - 2, -1, -1):
            value = value * x + c[e]
        inv = 1.0 / ca.mtimes(P["spans"], nlp._spans)
        order = P["order"]
        per_time = order[:, 0] + inv * (order[:, 1] + inv * (order[:, 2] + inv * order[:, 3]))
        limit_rows = (value * per_time - P["mid"]) / P["half"]
        w = P["weights"]
        objective = w[0] * nlp._duration + w[1] * nlp._jerk
        budget_row = w[2] * nlp._duration + w[3] * nlp._jerk
        q = ca.mtimes(P["rows"], coeffs)  # (k_dist, dof)
        distance_rows = P["value"] + ca.sum2(P["gradient"] * (q - P["at"]))
        g = ca.vertcat(limit_rows, budget_row, distance_rows)
        p = ca.vertcat(*[ca.vec(P[name]) for name in self.names])
        problem = {"x": nlp._h, "p": p, "f": objective, "g": g}
        self.solver = ca.nlpsol("refine_linearised", "sqpmethod", problem, _sqp_options(nlp.config))
        self._problem, self._ipopt_options = problem, nlp._options()
        self._ipopt: ca.Function | None = None
        # The objective and the constraints of the intervals and the parameters.
        self.function = ca.Function("round", [nlp._h, p], [objective, g])
        self.mid_band, self.half_band = nlp._mid, nlp.problem.band_scale
        self.rows = nlp.rows

    @property
    def ipopt(self) -> ca.Function:
        """Ipopt on the same NLP, built when first asked for (:class:`RoundSolver`)."""
        if self._ipopt is None:
            self._ipopt = ca.nlpsol("refine_fallback", "ipopt", self._problem, self._ipopt_options)
        return self._ipopt

    def parameters(
        self, limits: LimitSet, distances: DistanceSet, minimise: Objective, budget: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The parameter vector of one round and its ``(lbg, ubg)``."""
        S, k = self.n_spans, limits.span.size
        values = {name: np.zeros(shape) for name, shape in self.shapes.items()}
        rows = np.arange(k)
        order = limits.order
        values["select"][rows, limits.span + S * limits.joint] = 1.0
        power = np.arange(N_COEFFS)
        for e in range(N_COEFFS):
            p = e + order  # the coefficient that becomes c_e, with (e + r)! / e!
            ok = p < N_COEFFS
            values["shift"][rows[ok], e * N_COEFFS + p[ok]] = _FALLING[p[ok], order[ok]]
        x0 = limits.x
        for name, extra in (("slope", 1), ("bend", 2)):
            # d^(r + extra) / dx^(r + extra) of sum_p b_p x^p at x0, as weights on b_p.
            total = (order + extra)[:, None]
            exponent = np.maximum(power[None, :] - total, 0)
            falling = _FALLING[power[None, :], np.minimum(total, N_COEFFS - 1)]
            values[name][:k] = np.where(
                power[None, :] >= total, falling * x0[:, None] ** exponent, 0.0
            )
        values["x0"][:k, 0] = x0
        values["interior"][:k, 0] = limits.newton
        values["spans"][rows, limits.span] = 1.0
        values["spans"][k:, 0] = 1.0  # free rows: any span, order 0
        values["order"][rows, order] = 1.0
        values["order"][k:, 0] = 1.0
        values["mid"][:k, 0] = self.mid_band[order, limits.joint]
        values["half"][:, 0] = 1.0
        values["half"][:k, 0] = self.half_band[order, limits.joint]
        jerk = minimise == "jerk"
        values["weights"][:, 0] = [0.0, 1.0, 1.0, 0.0] if jerk else [1.0, 0.0, 0.0, 1.0]
        n = len(distances.pairs)
        values["rows"][:n] = self.rows(distances.span, distances.x)
        values["at"][:n] = distances.at
        values["gradient"][:n] = distances.gradient
        values["value"][:n, 0] = distances.value
        p = np.concatenate([values[name].ravel(order="F") for name in self.names])
        free_lim = np.full(self.k_lim - k, np.inf)
        free_dist = np.full(self.k_dist - n, np.inf)
        lbg = np.concatenate(
            [np.full(k, -1.0 + _BACKOFF), -free_lim, [-np.inf], distances.bound, -free_dist]
        )
        # The SQP ends on its active rows (within its tolerance, either side), and a budget
        # overshot with an interval at its lower bound cannot be scaled away
        # (ExchangeLoop._within_budget): the budget row sits _BACKOFF inside, like the limits.
        inner = budget * (1.0 - _BACKOFF)
        ubg = np.concatenate(
            [np.full(k, 1.0 - _BACKOFF), free_lim, [inner], np.full(n, np.inf), free_dist]
        )
        return p, lbg, ubg


class RoundSolver:
    """An ``nlpsol`` together with the Python callback it calls and its parameters.

    A linearised round (``graph`` given) is solved by the graph's SQP, and again by Ipopt from
    the same start where the SQP ends neither solved nor stalled at rounding size (out of
    iterations, or its QPs' sensitivities not regular): on scene (b), seed 0,
    ``refine="all"``, 3 of 792 rounds (one and two)."""

    def __init__(
        self,
        solver: ca.Function,
        callback: DistanceCallback | None,
        parameters: np.ndarray | None = None,
        graph: _LinearisedGraph | None = None,
    ) -> None:
        self.solver = solver
        self.callback = callback
        self.parameters = parameters
        self.graph = graph
        self._last = solver

    def __call__(self, **kwargs: np.ndarray | float) -> dict:
        if self.parameters is not None:
            kwargs["p"] = self.parameters
        self._last = self.solver
        out = self.solver(**kwargs)
        if self.graph is not None and not solved(self.solver.stats()):
            self._last = self.graph.ipopt
            out = self._last(**kwargs)
        return out

    def stats(self) -> dict:
        """The statistics of the solver whose point the last call returned."""
        return self._last.stats()
