"""Ipopt refinement of archive members (the hybrid stage) and a reference front.

A member with objectives ``(T_m, J_m)`` is polished by an epsilon-constraint solve over the
intervals ``h``: ``min S2 s.t. S1 <= T_m`` (budget ``"time"``) or ``min S1 s.t. S2 <= J_m``
(budget ``"jerk"``), within the interval bounds, the kinematic limits and the obstacle margin.
CasADi differentiates the symbolic spline (:mod:`hybridplan.symbolic`) exactly; the distances come
from coal through :class:`hybridplan.distance.DistanceCallback` with their own exact Jacobian.

Exact limits in a smooth NLP (an exchange loop). The largest value of a derivative over a span
is not a smooth function of ``h``, but its value at a local coordinate ``x`` is. Each round
imposes the limits at the critical points (span ends and stationary points,
:func:`hybridplan.limits.critical_points`) of the current iterate whose value reaches half its
band; at an interior point the value is taken one symbolic Newton step toward the moving
stationary point, so the constraint follows the peak to second order. After each solve the exact
check of :meth:`TrajectoryProblem.evaluate` decides, and a failed check starts a round with the
new iterate's critical points. The NLP's limits sit a relative ``1e-8`` inside the true ones so
that Ipopt's tolerance cannot leave the solution outside them.

Obstacles the same way: each round constrains every link-obstacle pair's local minima (in time)
along the current iterate, sampled a quarter of the collision resolution of arm motion apart,
with the points of earlier rounds, to at least a target a little above the margin. The exact
certificate of the result decides; where it falls short of the margin, the next round raises the
target by the shortfall.

A result is accepted only if the exact evaluation finds it feasible (or less violating than its
original) and weakly dominating the member it came from; otherwise the member is kept and the
outcome says why.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from .config import EpsilonForm, RefineConfig
from .distance import DistanceCallback
from .errors import InvalidInput
from .limits import critical_points, derivative_coeffs, horner
from .pareto import front_mask
from .problem import TrajectoryProblem
from .result import Evaluation
from .spline import N_COEFFS, Construction, build_batch
from .symbolic import spline_function

Minimise = Literal["time", "jerk"]

# The NLP's kinematic limits sit this fraction inside the true ones: more than Ipopt's tolerance,
# far less than any accuracy a user could notice.
_BACKOFF = 1e-8
# A critical point joins the working set when its value reaches this fraction of its band.
_ACTIVATION = 0.5
# Distance working set: samples every quarter resolution of arm motion, local minima below
# the target plus this band (m) are constrained.
_SAMPLES_PER_RESOLUTION = 4
_DISTANCE_BAND = 0.05
# A safety net per Ipopt solve (s); a healthy one takes milliseconds to a second.
_MAX_WALL_TIME = 20.0
# The first distance target sits this many collision resolutions above the margin; a round
# whose certificate falls short raises it by the shortfall.
_CLEARANCE_BACKOFF = 0.1


@dataclass(frozen=True)
class Refinement:
    """The outcome of refining one member.

    ``intervals`` ``(n_h,)`` s is the returned member: the refined one when ``accepted``, else
    the original. ``before``/``after`` ``(2,)`` are its objectives (s, rad/s^3) before and after,
    ``violation_before``/``violation_after`` the exact constraint violations. ``budget`` is the
    epsilon form used (``"time"``, ``"jerk"``, ``"none"`` for an anchor, which optimises one
    objective alone, or ``"gap"`` for a gap filler, a new member at a given duration).
    ``status`` is Ipopt's return status of the last round, ``iterations`` the Ipopt iterations
    over all ``rounds``, ``message`` what happened, ``seconds`` the wall time.
    """

    intervals: np.ndarray
    before: np.ndarray
    after: np.ndarray
    violation_before: float
    violation_after: float
    accepted: bool
    budget: str
    status: str
    iterations: int
    rounds: int
    message: str
    seconds: float


@dataclass(frozen=True)
class Solution:
    """One exchange-loop solve: the candidate ``intervals``, its exact ``evaluation`` (one row)
    and how it went."""

    intervals: np.ndarray
    evaluation: Evaluation
    feasible: bool
    status: str
    iterations: int
    rounds: int
    message: str


@dataclass(frozen=True)
class _LimitSet:
    """Critical points imposed in a round, ``(K,)`` each: span, joint, derivative order and local
    coordinate."""

    span: np.ndarray
    joint: np.ndarray
    order: np.ndarray
    x: np.ndarray
    curvature: np.ndarray  # the x-derivative of the derivative's slope there (0 at a flat point)


@dataclass(frozen=True)
class _DistanceSet:
    """Clearance minima imposed in a round, ``(K,)`` each, and the target distance (m)."""

    span: np.ndarray
    x: np.ndarray
    pairs: list[tuple[int, int]]
    target: float


class Refiner:
    """Ipopt solves on one :class:`TrajectoryProblem`; reuses the symbolic spline between calls.

    Parameters
    ----------
    problem : TrajectoryProblem
    config : RefineConfig, optional
    """

    def __init__(self, problem: TrajectoryProblem, config: RefineConfig | None = None) -> None:
        if not isinstance(problem, TrajectoryProblem):
            raise InvalidInput(f"problem must be a TrajectoryProblem, got {type(problem).__name__}")
        self.problem = problem
        self.config = RefineConfig() if config is None else config
        if not isinstance(self.config, RefineConfig):
            raise InvalidInput(f"config must be a RefineConfig, got {type(config).__name__}")
        n, dof = problem.via.shape
        self._h = ca.MX.sym("h", problem.n_var)
        boundary = problem._boundary.reshape(6, dof)
        out = spline_function(n, dof, problem.virtual_points)(
            self._h, ca.DM(problem.via), ca.DM(boundary)
        )
        self._coeffs, self._spans, self._duration, _, self._jerk = out
        self._n_spans = n + 1
        self._mid = 0.5 * (problem.band_upper + problem.band_lower)  # (4, dof)

    # ------------------------------------------------------------------ public

    def refine(self, h: object, budget: EpsilonForm | None = None) -> Refinement:
        """Refine one member ``h`` ``(n_h,)`` with the epsilon form ``budget`` (default: the
        configuration's). Never returns a worse member.

        A feasible member gets ``min S2 s.t. S1 <= T_m`` (``"time"``) or ``min S1 s.t.
        S2 <= J_m`` (``"jerk"``); an infeasible one gets the budgeted objective minimised without
        a bound (``min S1`` for ``"time"``: the fastest feasible trajectory near it), and is
        replaced if the result violates less.
        """
        start = time.perf_counter()
        budget = self.config.budget if budget is None else budget
        if budget not in ("time", "jerk"):
            raise InvalidInput(f"budget must be 'time' or 'jerk', got {budget!r}")
        h0 = self._member(h)
        first = self.problem.evaluate(h0[None])
        F0, cv0 = first.objectives[0], float(first.violation[0])
        if cv0 == 0:
            minimise: Minimise = "jerk" if budget == "time" else "time"
            limit = F0[0] if budget == "time" else F0[1]
        else:
            # An infeasible member is dominated by any feasible result (Definition 2); the
            # nearest repair keeps its spirit: the budgeted objective is minimised instead.
            minimise, limit = ("time" if budget == "time" else "jerk"), math.inf
        sol = self.solve(h0, minimise, limit)
        F1, cv1 = sol.evaluation.objectives[0], float(sol.evaluation.violation[0])
        if cv0 == 0:
            better = cv1 == 0 and bool(np.all(F1 <= F0))
            if cv1 > 0:
                why = "the result is infeasible"
            elif np.allclose(F1, F0, rtol=1e-9, atol=0.0):
                why = "the member is already optimal to the solver's tolerance"
            else:
                why = (
                    f"the result does not weakly dominate the member ((S1, S2) = "
                    f"({F1[0]:.7g}, {F1[1]:.7g}) vs ({F0[0]:.7g}, {F0[1]:.7g}))"
                )
        else:
            better = cv1 < cv0
            why = f"the result violates the constraints no less (cv {cv1:.3g} vs {cv0:.3g})"
        message = sol.message if better else f"kept the member: {why}; {sol.message}"
        return Refinement(
            intervals=sol.intervals if better else h0,
            before=F0,
            after=F1 if better else F0,
            violation_before=cv0,
            violation_after=cv1 if better else cv0,
            accepted=better,
            budget=budget,
            status=sol.status,
            iterations=sol.iterations,
            rounds=sol.rounds,
            message=message,
            seconds=time.perf_counter() - start,
        )

    def solve(self, h0: object, minimise: Minimise, budget: float = math.inf) -> Solution:
        """Minimise ``"time"`` (S1) or ``"jerk"`` (S2) from ``h0``, the other objective at most
        ``budget`` (``inf``: no bound), with the exact limits enforced by the exchange loop."""
        if minimise not in ("time", "jerk"):
            raise InvalidInput(f"minimise must be 'time' or 'jerk', got {minimise!r}")
        problem = self.problem
        start = self._member(h0)
        resolution = problem.collision.resolution if problem.collision else 0.0
        # Distances are held at sampled local minima, which move as h changes: the target's
        # head room over the margin absorbs that, and grows where a certificate falls short.
        target = problem.margin + _CLEARANCE_BACKOFF * resolution
        status, iterations = "", 0
        candidate, distances = start, None
        for round_ in range(1, self.config.max_rounds + 1):
            built = build_batch(
                candidate[None], problem.via, problem._boundary, problem.virtual_points
            )
            limits = self._limit_set(built)
            distances = self._distance_set(built, target, distances)
            solver, lbg, ubg = self._nlp(limits, distances, minimise, budget)
            sol = solver(x0=candidate, lbx=problem.lower, ubx=problem.upper, lbg=lbg, ubg=ubg)
            stats = solver.stats()
            status, iterations = str(stats["return_status"]), iterations + stats["iter_count"]
            raw = np.asarray(sol["x"], dtype=float).ravel()
            if not np.all(np.isfinite(raw)):
                message = f"Ipopt returned no usable point ({status}) in round {round_}"
                found = problem.evaluate(candidate[None])
                return Solution(candidate, found, False, status, iterations, round_, message)
            candidate, found = self._within_budget(raw, minimise, budget)
            if found.violation[0] == 0:
                message = f"Ipopt: {status}"
                return Solution(candidate, found, True, status, iterations, round_, message)
            if not stats["success"] and status != "Solved_To_Acceptable_Level":
                return Solution(
                    candidate,
                    found,
                    False,
                    status,
                    iterations,
                    round_,
                    f"Ipopt failed ({status}) in round {round_}",
                )
            if found.collision[0] > 0 and found.clearance[0] > target - resolution:
                # Clear at the constrained points, but the certificate fell short of the
                # margin: aim higher by the shortfall.
                shortfall = problem.margin - found.clearance[0]
                target += shortfall + _CLEARANCE_BACKOFF * resolution
        return Solution(
            candidate,
            found,
            False,
            status,
            iterations,
            self.config.max_rounds,
            f"the exact check still fails after {self.config.max_rounds} rounds "
            f"(cv = {found.violation[0]:.3g})",
        )

    # ------------------------------------------------------------------ the NLP of one round

    def _member(self, h: object) -> np.ndarray:
        problem = self.problem
        arr = np.asarray(h, dtype=float)
        if arr.shape != (problem.n_var,):
            raise InvalidInput(
                f"h must be one decision vector of shape ({problem.n_var},), got shape {arr.shape}"
            )
        arr = problem._check(arr[None])[0]
        slack = 1e-12 * problem.upper
        if np.any(arr < problem.lower - slack) or np.any(arr > problem.upper + slack):
            raise InvalidInput(
                f"h = {arr} s leaves the interval bounds [{problem.lower[0]}, {problem.upper[0]}]"
            )
        return np.clip(arr, problem.lower, problem.upper)

    def _within_budget(
        self, h: np.ndarray, minimise: Minimise, budget: float
    ) -> tuple[np.ndarray, Evaluation]:
        """Clip to the interval bounds and remove a budget overshoot of rounding size by uniform
        time scaling (``S1 -> c S1``, ``S2 -> c**-3 S2``), which the limit back-off absorbs.
        Returns the candidate and its exact evaluation."""
        problem = self.problem
        h = np.clip(h, problem.lower, problem.upper)
        found = problem.evaluate(h[None])
        F = found.objectives[0]
        if minimise == "jerk" and F[0] > budget:
            scaled = h * (budget / F[0]) * (1.0 - 1e-15)
        elif minimise == "time" and F[1] > budget:
            scaled = h * (F[1] / budget) ** (1.0 / 3.0) * (1.0 + 1e-15)
        else:
            return h, found
        if not np.all((scaled >= problem.lower) & (scaled <= problem.upper)):
            return h, found
        return scaled, problem.evaluate(scaled[None])

    def _limit_set(self, built: Construction) -> _LimitSet:
        """The critical points of one iterate (its spline ``built``, a batch of one) whose value
        reaches :data:`_ACTIVATION` of the band."""
        problem = self.problem
        local = np.moveaxis(built.coeffs[0], 1, -1)  # (S, dof, 6)
        spans = built.intervals[0]
        found: list[tuple[np.ndarray, ...]] = []
        for order, x in enumerate(p[0] for p in critical_points(built.coeffs)):  # (S, dof, K)
            poly = derivative_coeffs(local, order) / spans[:, None, None] ** order
            value = horner(poly, x)
            level = np.abs(value - self._mid[order][None, :, None])
            level /= problem.band_scale[order][None, :, None]
            # A missing root stands in as its piece's left end: keep only the span ends and
            # true stationary points, each once.
            slope_poly = derivative_coeffs(local, order + 1)
            slope = horner(slope_poly, x)
            scale = np.abs(slope_poly).sum(axis=-1, keepdims=True)
            stationary = (np.abs(slope) <= 1e-8 * scale) | (x == 0.0) | (x == 1.0)
            bend = horner(derivative_coeffs(local, order + 2), x)
            same = np.abs(x[..., :, None] - x[..., None, :]) <= 1e-12
            repeat = np.any(np.tril(same, -1), axis=-1)
            s, j, k = np.nonzero((level >= _ACTIVATION) & stationary & ~repeat)
            xs = x[s, j, k]
            # Right ends are the next span's left ends, or the end of the motion (fixed); the
            # start of the motion and the position at the real via-points are fixed too.
            drop = (xs == 1.0) | ((xs == 0.0) & (s == 0))
            if order == 0:
                drop |= (xs == 0.0) & (s >= 2) & (s <= self._n_spans - 2)
            ok = ~drop
            found.append((s[ok], j[ok], np.full(int(ok.sum()), order), xs[ok], bend[s, j, k][ok]))
        span, joint, order_, x, curvature = (np.concatenate(parts) for parts in zip(*found))
        return _LimitSet(span, joint, order_, x, curvature)

    def _distance_set(
        self, built: Construction, target: float, previous: _DistanceSet | None
    ) -> _DistanceSet | None:
        """Local minima (in time) of every pair's distance along one iterate (its spline
        ``built``) below ``target + band``, with the points of earlier rounds (a step can bring
        the arm close elsewhere)."""
        checker = self.problem.collision
        if checker is None:
            return None
        spacing = checker.resolution / _SAMPLES_PER_RESOLUTION
        profiles = checker.pair_profiles(built.coeffs[0], spacing, target + _DISTANCE_BAND)
        d = profiles.distance  # (k, L, O)
        edge = np.full((1,) + d.shape[1:], np.inf)
        before, after = np.concatenate([edge, d[:-1]]), np.concatenate([d[1:], edge])
        low = (d <= before) & (d <= after) & (d < target + _DISTANCE_BAND)
        sample, link, part = np.nonzero(low)
        points = {
            (int(profiles.span[i]), float(profiles.x[i]), int(b), int(o))
            for i, b, o in zip(sample.tolist(), link.tolist(), part.tolist())
        }
        if previous is not None:
            points |= {
                (int(s), float(x), b, o)
                for s, x, (b, o) in zip(previous.span, previous.x, previous.pairs)
            }
        ordered = sorted(points)
        return _DistanceSet(
            np.array([p[0] for p in ordered], int),
            np.array([p[1] for p in ordered]),
            [(p[2], p[3]) for p in ordered],
            target,
        )

    def _rows(self, span: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``W (K, 6 S)`` with ``W @ coeffs`` the positions at ``(span, x)``."""
        W = np.zeros((span.size, N_COEFFS * self._n_spans))
        for power in range(N_COEFFS):
            W[np.arange(span.size), power * self._n_spans + span] = x**power
        return W

    def _limit_values(self, limits: _LimitSet) -> ca.MX:
        """The working set's derivative values, normalised to ``[-1, 1]`` over their bands.

        At an interior critical point ``x0`` of ``p`` (derivative ``r`` on its span), the value is
        taken at ``x1(h) = x0 - p'(x0) / p''(x0)``, one symbolic Newton step toward the critical
        point of ``p`` for the intervals ``h`` Ipopt tries: equal to ``x0`` at the current
        iterate, it follows the peak as ``h`` moves (exactly for the jerk, a quadratic), which
        makes the constraint the peak itself to second order instead of the value at a fixed
        point (with a fixed point the rounds converged linearly, ~30x per round; with the step
        every member of the paper benchmark needs one round). Span ends stay fixed.
        """
        problem = self.problem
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
        half = problem.band_scale[order, limits.joint]
        return (values * per_time - ca.DM(mid)) / ca.DM(half)

    def _nlp(
        self,
        limits: _LimitSet,
        distances: _DistanceSet | None,
        minimise: Minimise,
        budget: float,
    ) -> tuple[ca.Function, np.ndarray, np.ndarray]:
        problem = self.problem
        parts, lower, upper = [], [], []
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
            rows = ca.DM(self._rows(distances.span, distances.x))
            configurations = ca.mtimes(rows, self._coeffs)  # (K, dof)
            callback = DistanceCallback(problem.collision, distances.pairs)
            parts.append(callback(ca.vec(configurations.T)))
            lower.append(np.full(len(distances.pairs), distances.target))
            upper.append(np.full(len(distances.pairs), np.inf))
        objective = self._jerk if minimise == "jerk" else self._duration
        g = ca.vertcat(*parts) if parts else ca.MX(0, 1)
        options = {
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
        return _Solver(solver, callback), np.concatenate(lower), np.concatenate(upper)


class _Solver:
    """An ``nlpsol`` together with the Python callback it calls."""

    def __init__(self, solver: ca.Function, callback: DistanceCallback | None) -> None:
        self.solver = solver
        self.callback = callback

    def __call__(self, **kwargs: object) -> dict:
        return self.solver(**kwargs)

    def stats(self) -> dict:
        return self.solver.stats()


def refine_front(
    refiner: Refiner,
    X: np.ndarray,
    F: np.ndarray,
    CV: np.ndarray,
    selected: int,
    callback: Callable[[Refinement], None] | None = None,
    run: RunJobs | None = None,
) -> tuple[np.ndarray, tuple[Refinement, ...]]:
    """Refine the members of a front ``X`` ``(m, n_h)`` (objectives ``F``, violations ``CV``)
    as ``refiner.config`` says: every member or only ``selected``, plus the two anchors.

    Returns the new member set (refined members in place of their originals, then the anchors
    and the gap fillers of ``config.fill_gaps``) and one :class:`Refinement` per solve in that
    order (anchors with ``budget == "none"``, gap fillers with ``budget == "gap"``, whose
    ``before`` is the left neighbour of the gap). ``callback`` gets each record as it is made.

    The member solves and the anchors do not depend on one another: ``run(refiner, jobs,
    callback)`` solves them (default :func:`run_serially`; :mod:`hybridplan.parallel` spreads
    them over workers) and returns their records in the order of ``jobs``. The gap fillers
    follow one at a time here, each placed by the front the solves before it left.
    """
    config = refiner.config
    run = run_serially if run is None else run
    chosen = range(X.shape[0]) if config.members == "all" else [selected]
    # The new member set and its exact objectives and violations, kept up to date from the
    # records (each carries the exact evaluation of what it returns).
    out, out_F, out_CV = X.copy(), F.copy(), CV.copy()
    records: list[Refinement] = []

    def note(record: Refinement, index: int | None = None) -> None:
        nonlocal out, out_F, out_CV
        records.append(record)
        if index is not None:
            out[index], out_F[index], out_CV[index] = (
                record.intervals,
                record.after,
                record.violation_after,
            )
        elif record.accepted:  # an added member
            out = np.vstack([out, record.intervals])
            out_F = np.vstack([out_F, record.after])
            out_CV = np.append(out_CV, record.violation_after)

    jobs: list[Job] = [("member", X[i]) for i in chosen]
    feasible = np.flatnonzero(CV == 0)
    if config.members == "all" and config.anchors and feasible.size:
        fastest = feasible[np.argmin(F[feasible, 0])]
        smoothest = feasible[np.argmin(F[feasible, 1])]
        for index, minimise in ((fastest, "time"), (smoothest, "jerk")):
            jobs.append(("anchor", X[index], F[index], float(CV[index]), minimise))
    done = run(refiner, jobs, callback)
    for i, record in zip(chosen, done):
        note(record, i)
    for record in done[len(chosen) :]:
        note(record)
    if config.members == "all":
        for _ in range(config.fill_gaps):
            record = _fill_gap(refiner, out, out_F, out_CV)
            if record is None:
                break
            note(record)
            if callback is not None:
                callback(record)
    return out, tuple(records)


# One solve of refine_front that does not depend on the others: ("member", h) refines the
# member h; ("anchor", h, objectives, violation, minimise) minimises one objective from it.
Job = tuple
RunJobs = Callable[[Refiner, Sequence[Job], Callable[[Refinement], None] | None], list[Refinement]]


def run_job(refiner: Refiner, job: Job) -> Refinement:
    """The :class:`Refinement` of one job of :func:`refine_front`."""
    kind, *args = job
    if kind == "member":
        return refiner.refine(*args)
    if kind == "anchor":
        return _anchor(refiner, *args)
    raise InvalidInput(f"a refinement job is ('member', ...) or ('anchor', ...), got {kind!r}")


def run_serially(
    refiner: Refiner,
    jobs: Sequence[Job],
    callback: Callable[[Refinement], None] | None = None,
) -> list[Refinement]:
    """Solve ``jobs`` one after the other here; ``callback`` gets each record as it is made."""
    done = []
    for job in jobs:
        done.append(run_job(refiner, job))
        if callback is not None:
            callback(done[-1])
    return done


def _fill_gap(refiner: Refiner, X: np.ndarray, F: np.ndarray, CV: np.ndarray) -> Refinement | None:
    """One solve at the middle duration of the widest gap of the feasible front of ``X``
    (objectives ``F``, violations ``CV``): the gap between neighbours ``(T1, J1)``,
    ``(T2, J2)`` leaves ``(T2 - T1)(J1 - J2)`` uncovered. ``None`` when fewer than two feasible
    members exist."""
    start = time.perf_counter()
    problem = refiner.problem
    ok = CV == 0
    keep = np.flatnonzero(ok)[front_mask(F[ok], CV[ok])]
    if keep.size < 2:
        return None
    keep = keep[np.argsort(F[keep, 0])]
    F = F[keep]
    area = np.diff(F[:, 0]) * -np.diff(F[:, 1])
    i = int(np.argmax(area))
    duration = 0.5 * (F[i, 0] + F[i + 1, 0])
    h = X[keep[i]]
    sol = refiner.solve(_scaled_to(problem, h, duration), "jerk", float(duration))
    where = f"at T = {duration:.6g} s between members at {F[i, 0]:.6g} and {F[i + 1, 0]:.6g} s"
    return _addition(
        h, F[i], 0.0, sol, "gap", f"gap filler {where}", f"no gap filler {where}", start
    )


def _anchor(
    refiner: Refiner, h: np.ndarray, before: np.ndarray, violation: float, minimise: Minimise
) -> Refinement:
    """One objective alone from the member ``h`` (objectives ``before``, violation
    ``violation``): a new front member if the exact check passes."""
    start = time.perf_counter()
    sol = refiner.solve(h, minimise)
    goal = "fastest" if minimise == "time" else "smoothest"
    return _addition(
        h,
        before,
        violation,
        sol,
        "none",
        f"{goal} trajectory",
        f"no {goal} anchor",
        start,
    )


def _addition(
    source: np.ndarray,
    before: np.ndarray,
    violation_before: float,
    sol: Solution,
    budget: str,
    found: str,
    missed: str,
    start: float,
) -> Refinement:
    """The record of a solve that adds a member (an anchor or a gap filler) rather than
    replacing one: accepted when the exact check passes; ``source`` the member it started from."""
    after = sol.evaluation
    ok = bool(after.violation[0] == 0)
    return Refinement(
        intervals=sol.intervals if ok else source,
        before=before,
        after=after.objectives[0] if ok else before,
        violation_before=violation_before,
        violation_after=float(after.violation[0]),
        accepted=ok,
        budget=budget,
        status=sol.status,
        iterations=sol.iterations,
        rounds=sol.rounds,
        message=f"{found if ok else missed}: {sol.message}",
        seconds=time.perf_counter() - start,
    )


@dataclass(frozen=True)
class ReferenceFront:
    """A deterministic epsilon-constraint front: ``intervals`` ``(P, n_h)`` s and
    ``objectives`` ``(P, 2)`` sorted by duration, every member feasible; the first is the
    fastest trajectory of the spline family, the last the smoothest. ``seconds`` wall time."""

    intervals: np.ndarray
    objectives: np.ndarray
    seconds: float

    def __len__(self) -> int:
        return int(self.objectives.shape[0])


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
    return _onto_limits(problem, np.clip(h, problem.lower, problem.upper))


def _onto_limits(problem: TrajectoryProblem, h: np.ndarray) -> np.ndarray:
    """``h`` scaled by its exact time scale, inside the interval bounds."""
    c = float(problem.evaluate(h[None]).time_scale[0])
    scaled = h * c * (1.0 + 1e-9) if math.isfinite(c) else h
    return np.clip(scaled, problem.lower, problem.upper)


def _scaled_to(problem: TrajectoryProblem, h: np.ndarray, duration: float) -> np.ndarray:
    return np.clip(h * duration / h.sum(), problem.lower, problem.upper)


def reference_front(
    problem: TrajectoryProblem, points: int = 40, config: RefineConfig | None = None
) -> ReferenceFront:
    """The front by a deterministic epsilon-constraint sweep (no swarm).

    The fastest trajectory comes from Ipopt started at :func:`travel_start` and at uniform
    intervals (both scaled onto the limits), the smoothest from the longest intervals; between
    them ``points - 2`` evenly spaced duration budgets ``T`` each get ``min S2 s.t. S1 <= T``
    from three starts (the previous budget's solution, the fastest and the uniform one, each
    scaled to ``T``); the best feasible result is kept and the set filtered for dominance.
    """
    if not isinstance(points, (int, np.integer)) or isinstance(points, bool) or points < 2:
        raise InvalidInput(f"points must be an integer >= 2, got {points!r}")
    start = time.perf_counter()
    refiner = Refiner(problem, config)
    uniform = _onto_limits(problem, np.full(problem.n_var, problem.upper.mean()))
    starts = [travel_start(problem), uniform]
    found_X, found_F = [], []

    def keep(sol: Solution) -> np.ndarray | None:
        if not sol.feasible:
            return None
        found_X.append(sol.intervals)
        found_F.append(sol.evaluation.objectives[0])
        return sol.intervals

    fast = [keep(refiner.solve(h, "time")) for h in starts]
    fast = [h for h in fast if h is not None]
    if not fast:
        raise InvalidInput("reference_front: no feasible fastest trajectory was found")
    fastest = min(fast, key=lambda h: h.sum())
    smoothest = keep(refiner.solve(problem.upper.copy(), "jerk"))
    t_low = fastest.sum()
    t_high = smoothest.sum() if smoothest is not None else problem.upper.sum()
    previous = fastest
    for duration in np.linspace(t_low, t_high, points)[1:-1]:
        best = None
        for h in (previous, fastest, starts[1]):
            sol = refiner.solve(_scaled_to(problem, h, duration), "jerk", float(duration))
            if sol.feasible:
                S2 = sol.evaluation.objectives[0, 1]
                if best is None or S2 < best[0]:
                    best = (S2, sol)
        if best is not None:
            previous = keep(best[1])
    X, F = np.array(found_X), np.array(found_F)
    mask = front_mask(F, np.zeros(len(F)))
    X, F = X[mask], F[mask]
    order = np.argsort(F[:, 0])
    return ReferenceFront(X[order], F[order], time.perf_counter() - start)
